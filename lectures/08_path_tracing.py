"""Lecture §8, "Трассировка путей": Algorithms 2 and 3, the Phong lobe and lobe selection.

1. **Algorithm 2** (``pt-uniform``): ``newRay.D ← RandomUnitVectorInHemisphereOf(hit.norm)``,
   ``BRDF ← m.reflectance · cosθ`` — uniform directions, so every bounce multiplies by
   f·cosθ/(1/2π) = 2ρ·cosθ. **Algorithm 3** (``pt-cosine``): ``RandomCosineVectorOf`` — directions
   with pdf cosθ/π, so the cosine cancels and the bounce multiplies by ρ alone. Same image in
   expectation (both are checked against Mitsuba in ``tests/integrators/test_path_agreement.py``),
   less noise for Algorithm 3: the script prints relMSE and the mean per-pixel variance.
2. **The Phong lobe** (``MapSampleToCosineDistribution`` with power e): cosθ = (1 − r₂)^{1/(e+1)}
   gives pdf (e+1)/(2π)·cosᵉα about the lobe's axis; the histogram of cos α matches
   (e+1)·cosᵉα. About a grazing axis part of the lobe lies below the surface; the lecture's
   ``invSign`` fold (rotate such samples by π about the frame's y axis) moves most of them back
   up, though not all, and it changes the density (``raylab.sampling.warp.phong_lobe_lecture_pdf``).
3. **Lobe selection by max RGB** ("Добавляем цвет"): with P = max(k.r, k.g, k.b) for kd, ks, kt,
   the lobe is chosen with probability P/Σ and its colour divided by P/Σ — no extra
   multiplication by kd, ks, kt. The mean sampled weight equals the directional albedo
   ∫ f·cos dω computed by brute force; multiplying once more by the lobe's colour (a common bug)
   darkens and tints it.
4. A Cornell box with a sphere of the lecture's material rendered with Algorithm 3's lobe
   selection (``pt-cosine``) and with ``pt-mis``: the same image.

The slides' algorithms are also written out in plain Python (``raylab.literal``): ``TracePath``
of Algorithms 2 and 3 (``raylab.literal.path``), ``MapSamplesToSphere``, ``GetPerpendicular``
(``raylab.literal.sampling``) and both lobe rules, scalar and max RGB (``raylab.literal.lobes``).
The script runs each, then its Numba kernel, checks that they agree and prints the speed ratio.

On the slides (each shown by the code, boxes in the output):

* Algorithm 2's ``BRDF ← m.reflectance · cosθ`` drops 1/pdf = 2π (and the 1/π of the BRDF):
  each bounce is 2× too dark (``08_literal.png``, third panel);
* ``MapSampleToCosineDistribution`` with e = 0 is the uniform lobe, not a mirror. raylab's
  lecture material keeps ``exponent=0`` = mirror (the limit e → ∞): we fixed the text (the
  docstring of ``raylab.materials.params.lecture``), not the code (``08_phong_lobe.png``);
* the fixed helper vector (1.04, 2.93, −0.6234) breaks the frame near it; Gram–Schmidt with
  ``GetPerpendicular`` does not (``08_frames.png``);
* "no need to multiply by kd, ks, kt" holds only when kd + ks + kt = 1 (``08_lobe_choice.png``).

Run: ``python lectures/08_path_tracing.py [--fast] [--out DIR] [--seed S]``.
Writes ``08_literal.png``, ``08_uniform_vs_cosine.png``, ``08_phong_lobe.png``, ``08_frames.png``,
``08_lobe_choice.png``, ``08_lobe_selection.png``.
"""
# %% [markdown]
# # Lecture §8: path tracing
# Run as a script, or open as a notebook (jupytext percent format).

# %%
import math
import pathlib
import time

import numpy as np

from raylab.lecture import lecture_args
from raylab.testing.stats import image_mean_and_se

ROOT = pathlib.Path(__file__).resolve().parents[1]


# %% [markdown]
# ## TracePath, literally (Algorithms 2 and 3), then the kernels

# %%
def literal_trace_path(plt, out, fast, seed):
    """The slides' TracePath in plain Python against pt-uniform / pt-cosine on the same box scene."""
    from raylab.image import tonemap_srgb
    from raylab.literal.path import mitsuba_max_depth, render_literal
    from raylab.literal.scene import box_scene, to_raylab
    from raylab.literal.timing import on_the_slide
    from raylab.render import render

    w, h = (24, 18) if fast else (64, 48)
    spp, depth = (16, 4) if fast else (64, 5)
    scene = box_scene(emission=4.0, lamp=1.0)
    rows = []
    for alg, integ, label in (("uniform", "pt-uniform", "Algorithm 2 (uniform)"),
                              ("cosine", "pt-cosine", "Algorithm 3 (cosine)")):
        t0 = time.perf_counter()
        lit, se = render_literal(scene, w, h, spp, alg, depth, seed=seed)
        t_lit = time.perf_counter() - t0
        frozen = to_raylab(scene, w, h, mitsuba_max_depth(alg, depth))
        render(frozen, integrator=integ, spp=1, seed=seed, progress=False)           # compile outside the timing
        r = render(frozen, integrator=integ, spp=spp * 16, seed=seed, progress=False)
        # a pixel's three channels come from one path: image_mean_and_se counts them once
        (m_lit, s_lit), (m_k, s_k) = image_mean_and_se(lit, se), image_mean_and_se(r.image, r.stderr)
        z = (m_lit - m_k) / math.hypot(s_lit, s_k)
        ratio = (t_lit / (w * h * spp)) / (r.elapsed / r.samples)
        print(f"  literal {label}: {t_lit:.2f} s for {spp} spp; {integ}: {r.elapsed:.3f} s for {spp * 16} spp; "
              f"image means {lit.mean():.4f} vs {r.image.mean():.4f} (z = {z:+.2f}); kernel {ratio:.0f}x faster per sample")
        assert abs(z) < 5, f"literal {label} and {integ} disagree (z = {z:.2f})"
        rows.append((label, lit, r, ratio))
    slide, _ = render_literal(scene, w, h, spp, "uniform", depth, seed=seed, slide=True)
    on_the_slide("Algorithm 2's BRDF", [
        "BRDF <- m.reflectance * cosTheta drops 1/pdf = 2 pi and the BRDF's 1/pi: f cos/p = 2 rho cos.",
        f"As printed: image mean {slide.mean():.4f} instead of {rows[0][1].mean():.4f} (each bounce 2x too dark).",
        "raylab.literal.path.trace_path_uniform(slide=True) is the printed version."])
    assert slide.mean() < 0.9 * rows[0][1].mean()
    fig, axes = plt.subplots(2, 3, figsize=(10, 5.6))
    for k, (label, lit, r, ratio) in enumerate(rows):
        axes[k, 0].imshow(tonemap_srgb(lit))
        axes[k, 0].set_title(f"literal {label}\nplain Python, {spp} spp", fontsize=9)
        axes[k, 1].imshow(tonemap_srgb(r.image))
        axes[k, 1].set_title(f"{r.integrator} (Numba), {spp * 16} spp\n{ratio:.0f}× faster per sample", fontsize=9)
    axes[0, 2].imshow(tonemap_srgb(slide))
    axes[0, 2].set_title("Algorithm 2 as printed\n(BRDF = ρ·cosθ: no 1/pdf)", fontsize=9)
    diff = rows[1][1].mean(axis=2) - rows[1][2].image.mean(axis=2)
    im = axes[1, 2].imshow(diff, cmap="RdBu_r", vmin=-np.abs(diff).max(), vmax=np.abs(diff).max())
    axes[1, 2].set_title("Algorithm 3: literal − kernel\n(noise only)", fontsize=9)
    fig.colorbar(im, ax=axes[1, 2], shrink=0.8, label="radiance difference")
    for a in axes.flat:
        a.set_xticks([])
        a.set_yticks([])
    fig.tight_layout()
    fig.savefig(out / "08_literal.png", dpi=90)
    plt.close(fig)
    return [r[3] for r in rows]


# %% [markdown]
# ## MapSamplesToSphere and the frame: the fixed helper vector against GetPerpendicular

# %%
def literal_samplers_and_frames(plt, out, fast, seed):
    """MapSamplesToSphere literal vs kernel (speed), and why the slide's fixed helper vector fails."""
    from raylab.literal.sampling import HELPER, frame_error, map_samples_to_sphere
    from raylab.literal.timing import on_the_slide, speed_ratio
    from raylab.sampling.warp import warp_sample

    u = np.random.default_rng(seed).random((20_000 if fast else 200_000, 2))
    tl, tf, ratio, lit, ker = speed_ratio(lambda: np.array([map_samples_to_sphere(a, b) for a, b in u]),
                                          lambda: warp_sample("uniform_sphere", u), 3)
    err = float(np.abs(lit - ker).max())
    print(f"  MapSamplesToSphere, {len(u)} samples: literal {tl * 1e3:.0f} ms, kernel {tf * 1e3:.2f} ms "
          f"({ratio:.0f}x), max |difference| {err:.1e}")
    assert err < 1e-15
    # directions at angle alpha from the helper vector
    h = np.array(HELPER) / np.linalg.norm(HELPER)
    p = np.cross(h, [0.0, 0.0, 1.0])
    p /= np.linalg.norm(p)
    alpha = np.logspace(-8, np.log10(math.pi / 2), 60 if fast else 300)
    dirs = np.cos(alpha)[:, None] * h + np.sin(alpha)[:, None] * p
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    errs = {}
    for method, col, label in (("fixed-helper", "tab:red", "slide: nx = normalize(cross(d, (1.04, 2.93, −0.6234)))"),
                               ("gram-schmidt", "tab:blue", "GetPerpendicular (Gram–Schmidt)")):
        for dtype, ls in ((np.float32, "-"), (np.float64, "--")):
            e = frame_error(dirs, method, dtype)
            errs[method, dtype] = e
            ax.loglog(np.degrees(alpha), np.maximum(np.nan_to_num(e, nan=1.0), 1e-18), ls, color=col,
                      label=f"{label}, {np.dtype(dtype).name}")
    ax.set_xlabel("angle between the lobe axis and the helper vector (degrees)")
    ax.set_ylabel("frame error max |nᵢ·nⱼ|, | |nx| − 1 |")
    ax.set_title("Why a fixed helper vector fails near it (NaN drawn at 1, 0 at 1e-18)", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "08_frames.png", dpi=90)
    plt.close(fig)
    near = alpha < 1e-4
    worst = float(np.nanmax(np.nan_to_num(errs["fixed-helper", np.float32][near], nan=1.0)))
    best = float(np.max(errs["gram-schmidt", np.float32]))
    on_the_slide("the fixed helper vector", [
        "nx = normalize(cross(ny, float3(1.04, 2.93, -0.6234))) has length |h| sin(alpha):",
        f"within 1e-4 rad of the helper the float32 frame is off by up to {worst:.1e};",
        f"GetPerpendicular's frame stays within {best:.1e} everywhere (08_frames.png)."])
    assert worst > 1e-3 and best < 1e-6
    return ratio


# %% [markdown]
# ## Lobe choice: the scalar kd/ks/kt rule and the max-RGB rule, with transmission

# %%
def literal_lobe_choice(plt, out, fast, seed):
    """Both slide rules in plain Python, against the lecture material's kernel, with kt > 0."""
    import warnings

    from raylab.literal.lobes import (DIFFUSE, SPECULAR, TRANSMISSION, choose_lobe_max_rgb, choose_lobe_scalar,
                                      sample_lecture_material)
    from raylab.literal.timing import on_the_slide, speed_ratio
    from raylab.materials.bsdf import bsdf_sample_batch
    from raylab.materials.params import lecture
    from raylab.scene import Scene

    kd, ks, kt, eta = (0.5, 0.3, 0.1), (0.2, 0.2, 0.25), (0.25, 0.4, 0.3), 1.5
    s = Scene("lobes")
    s.add_sphere((0, 0, 0), 1.0, material=lecture(kd, ks, 0.0, kt, eta))
    s.look_at((0, 0, 3), (0, 0, 0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # no emitters: only the material is used here
        arrays = s.freeze().arrays
    m = int(arrays.prim_mat[0])
    n = 20_000 if fast else 200_000
    u = np.random.default_rng(seed).random((n, 3))
    wo, nrm = (math.sin(0.5), 0.0, math.cos(0.5)), (0.0, 0.0, 1.0)
    tl, tf, ratio, lit, ker = speed_ratio(
        lambda: [sample_lecture_material(kd, ks, kt, eta, wo, *row, radiance=False) for row in u],
        lambda: bsdf_sample_batch(arrays, m, wo, nrm, nrm, u, 1), 2)       # mode 1: no 1/η² (importance)
    ok, wi, weight, _, delta, _ = ker
    lobes = np.array([x[0] for x in lit])
    w_lit = np.array([x[2] for x in lit])
    kind = np.where(~delta, DIFFUSE, np.where(wi[:, 2] > 0, SPECULAR, TRANSMISSION))
    same = float(np.mean(kind == lobes))
    werr = float(np.abs(w_lit - weight).max())
    print(f"  lobe choice by max RGB with kt = {kt}: literal and kernel choose the same lobe for {same:.2%} of "
          f"{n} samples, max |Δweight| {werr:.1e}; literal {tl * 1e3:.0f} ms, kernel {tf * 1e3:.1f} ms ({ratio:.0f}x)")
    assert same == 1.0 and werr < 1e-12
    # the mean weight: max RGB (coloured), the scalar rule for grey k's with weight Σ and the slide's 1
    albedo = np.add(np.add(kd, ks), kt)
    kg = (0.3, 0.2, 0.1)                                   # grey kd, ks, kt: Σ = 0.6
    sc_right = np.mean([choose_lobe_scalar(*kg, x)[1] for x in u[:, 0]])
    sc_slide = np.mean([choose_lobe_scalar(*kg, x, slide=True)[1] for x in u[:, 0]])
    rgb = np.mean([choose_lobe_max_rgb(kd, ks, kt, x)[1] for x in u[:, 0]], axis=0)
    on_the_slide("'no need to multiply by kd, ks, kt'", [
        f"grey kd, ks, kt = {kg} (sum 0.6): the slide's weight 1 gives albedo {sc_slide:.3f}, not 0.6;",
        f"weight sum = kd/(kd/sum) gives {sc_right:.3f}. Max RGB (coloured): mean weight {np.round(rgb, 3)}",
        f"= kd + ks + kt = {np.round(albedo, 3)} (the rule divides the lobe's colour by P/sum)."])
    se = weight.std(axis=0, ddof=1) / math.sqrt(n)
    assert np.all(np.abs(weight.mean(axis=0) - albedo) < 5 * se) and abs(sc_right - 0.6) < 1e-12 and sc_slide == 1.0
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    names = [DIFFUSE, SPECULAR, TRANSMISSION]
    p = np.array([max(kd), max(ks), max(kt)])
    x = np.arange(3)
    axes[0].bar(x - 0.2, p / p.sum(), 0.4, label="max-RGB rule: P/Σ")
    axes[0].bar(x + 0.2, [np.mean(kind == k) for k in names], 0.4, label=f"kernel, frequency of {n} samples")
    axes[0].set_xticks(x, names)
    axes[0].set_ylabel("probability of the lobe")
    axes[0].set_title(f"kd={kd}, ks={ks} (mirror), kt={kt} (η={eta})", fontsize=9)
    axes[0].legend(fontsize=8)
    cols = ("tab:red", "tab:green", "tab:blue")
    axes[1].bar(x - 0.2, albedo, 0.4, color=cols, alpha=0.4, label="kd + ks + kt")
    axes[1].bar(x + 0.2, weight.mean(axis=0), 0.4, color=cols, label="kernel: mean weight")
    axes[1].axhline(0.6, color="k", lw=1, ls="--", label="grey Σ = 0.6: scalar rule, weight Σ")
    axes[1].axhline(sc_slide, color="k", lw=1, ls=":", label="grey: the slide's weight 1")
    axes[1].set_xticks(x, ["r", "g", "b"])
    axes[1].set_ylabel("directional albedo (mean weight)")
    axes[1].set_ylim(0, 1.4)
    axes[1].set_title("E[weight] = kd + ks + kt per channel", fontsize=9)
    axes[1].legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(out / "08_lobe_choice.png", dpi=90)
    plt.close(fig)
    return ratio


# %%
def main(argv=None):
    args, out, plt = lecture_args(
        "Lecture §8: path tracing (Algorithms 2, 3), Phong lobe, lobe selection",
        argv,
        default_out=ROOT / "figures",
        fast_help="small images, fewer samples (seconds)",
    )

    from raylab.bench.metrics import relmse
    from raylab.bench.references import find_shared_reference
    from raylab.image import tonemap_srgb
    from raylab.materials.bsdf import bsdf_eval_batch, bsdf_sample_batch
    from raylab.materials.params import lecture
    from raylab.render import render
    from raylab.sampling.warp import lecture_lobe_frame, warp_sample
    from raylab.scene import Scene
    from raylab.scene.builtin import build_builtin

    rng = np.random.default_rng(args.seed)
    size = 64 if args.fast else 256
    spp = 16 if args.fast else 64

    # ---- 0. the slides' algorithms, literally, against the kernels ----
    print("§8 the slides' algorithms in plain Python (raylab.literal) against the Numba kernels:")
    ratios = literal_trace_path(plt, out, args.fast, args.seed)
    ratios.append(literal_samplers_and_frames(plt, out, args.fast, args.seed))
    ratios.append(literal_lobe_choice(plt, out, args.fast, args.seed))

    # ---- 1. Algorithm 2 vs Algorithm 3 ----
    ref = find_shared_reference("cornell")
    ref = ref.at_resolution(size, size) if ref is not None else None
    print(f"§8 path tracing: cornell {size}x{size}, {spp} spp")
    runs = []
    for name, label in (("pt-uniform", "Algorithm 2: uniform hemisphere"), ("pt-cosine", "Algorithm 3: cosine")):
        r = render("cornell", integrator=name, spp=spp, width=size, height=size, seed=args.seed, progress=False)
        e = relmse(r.image, ref.image) if ref is not None else float("nan")
        var = float(np.mean(r.stderr ** 2) * spp)
        runs.append((label, r, e))
        print(f"  {label:32s}: {r.elapsed:5.2f} s, relMSE {e:.4g}, mean per-sample variance {var:.4g}")
    var2, var3 = (float(np.mean(r_.stderr ** 2) * spp) for _, r_, _ in runs)
    assert var3 < var2, "Algorithm 3 should have a lower per-sample variance than Algorithm 2"
    if ref is not None:
        assert runs[1][2] < runs[0][2], "Algorithm 3 should have a lower relMSE than Algorithm 2"
    fig, axes = plt.subplots(2, 2, figsize=(8, 8))
    for k, (label, r, e) in enumerate(runs):
        axes[0, k].imshow(tonemap_srgb(r.image))
        axes[0, k].set_title(f"{label}\n{spp} spp" + (f", relMSE {e:.3g}" if ref is not None else ""), fontsize=9)
        rel = np.where(r.image > 0, r.stderr / np.maximum(r.image, 1e-12), 0.0).mean(axis=2)
        im = axes[1, k].imshow(rel, cmap="magma", vmin=0, vmax=1.0)
        axes[1, k].set_title(f"σ/μ per pixel (mean {r.rel_error:.3f})", fontsize=9)
        fig.colorbar(im, ax=axes[1, k], shrink=0.8, label="relative standard error σ/μ")
    for a in axes.flat:
        a.axis("off")
    fig.tight_layout()
    fig.savefig(out / "08_uniform_vs_cosine.png", dpi=100)
    plt.close(fig)

    # ---- 2. the Phong lobe ----
    n = 20_000 if args.fast else 200_000
    u = rng.random((n, 2))
    from raylab.literal.sampling import map_sample_to_cosine_distribution
    from raylab.literal.timing import on_the_slide
    fig, axes = plt.subplots(1, 3, figsize=(13.5, 3.6))
    for e, col in ((0.0, "tab:purple"), (1.0, "tab:blue"), (10.0, "tab:orange"), (100.0, "tab:green")):
        w = warp_sample("phong_lobe", u, e=e)
        # 25 bins of equal probability (edges at quantiles of cos^(e+1)): every bin expects n/25 samples,
        # so the ratio histogram / pdf is equally readable for e = 0 and e = 100
        edges = np.linspace(0.0, 1.0, 26) ** (1.0 / (e + 1.0))
        hist, _ = np.histogram(w[:, 2], bins=edges)
        expected = n * np.diff(edges ** (e + 1.0))
        axes[0].plot(0.5 * (edges[1:] + edges[:-1]), hist / expected, "o-", ms=2.5, color=col, label=f"e = {e:g}")
    axes[0].axhline(1.0, color="k", lw=0.8)
    axes[0].set_ylim(0.85, 1.15)
    axes[0].set_xlabel("cos α (angle to the lobe axis)")
    axes[0].set_ylabel("samples per bin / expected from (e+1)·cosᵉα")
    axes[0].set_title("cos α = (1 − r₂)^{1/(e+1)}: histogram over the pdf ≈ 1\n(25 equal-probability bins per e)",
                      fontsize=9)
    axes[0].legend(fontsize=8)
    lit0 = np.array([map_sample_to_cosine_distribution(a, b, 0.0) for a, b in u[:5000]])
    axes[2].hist(lit0[:, 2], bins=20, range=(0, 1), density=True, histtype="step", color="tab:purple",
                 label="slide, e = 0: cos α uniform")
    axes[2].axvline(1.0, color="tab:red", lw=2, label="raylab exponent=0: mirror (cos α = 1)")
    axes[2].set_xlabel("cos α")
    axes[2].set_ylabel("density")
    axes[2].set_title("The Phong exponent 0: the slide's uniform lobe\nvs raylab's mirror convention",
                      fontsize=9)
    axes[2].legend(fontsize=7, loc="upper left")
    on_the_slide("the Phong exponent 0", [
        f"MapSampleToCosineDistribution with e = 0: cos(alpha) = 1 - r2, mean {lit0[:, 2].mean():.3f} (uniform lobe).",
        "raylab's lecture(..., exponent=0) is the mirror (e -> inf). We kept the code and fixed the text:",
        "raylab.materials.params.lecture's docstring now says so (08_phong_lobe.png, right)."])
    assert abs(lit0[:, 2].mean() - 0.5) < 0.02
    # the lecture's frame for a lobe about a grazing mirror direction: the invSign reflection
    nrm = np.array([0.0, 0.0, 1.0])
    axis = np.array([math.sin(math.radians(80)), 0.0, math.cos(math.radians(80))])
    w = warp_sample("phong_lobe_lecture", u[:4000], e=5.0, direction=tuple(axis), normal=tuple(nrm))
    below = float(np.mean(w @ nrm < 0))
    fx_, fy_, fz_ = (np.array(v) for v in lecture_lobe_frame(tuple(axis)))
    d = warp_sample("phong_lobe", u[:4000], e=5.0)
    unfolded = d[:, :1] * fx_ + d[:, 1:2] * fy_ + d[:, 2:3] * fz_
    below0 = float(np.mean(unfolded @ nrm < 0))
    axes[1].scatter(w[:, 0], w[:, 2], s=1, alpha=0.3)
    axes[1].axhline(0.0, color="k", lw=0.8)
    axes[1].set_xlabel("x")
    axes[1].set_ylabel("z (surface normal)")
    axes[1].set_aspect("equal")
    axes[1].set_title(f"lobe e = 5 about a direction 80° from the normal: below the\n"
                      f"surface {below0:.1%} of the samples, {below:.1%} after the invSign fold", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "08_phong_lobe.png", dpi=90)
    plt.close(fig)
    print(f"  Phong lobe e=5 about an axis 80° from the normal: {below0:.2%} of the samples below the surface, "
          f"{below:.2%} after the lecture's invSign fold")

    # ---- 3. lobe selection by max RGB ----
    kd, ks, kt = (0.6, 0.25, 0.1), (0.3, 0.3, 0.3), (0.0, 0.0, 0.0)
    s = Scene("lobes")
    s.add_sphere((0, 0, 0), 1.0, material=lecture(kd, ks, 20.0, kt))
    s.look_at((0, 0, 3), (0, 0, 0))
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # no emitters: only the material is used here
        arrays = s.freeze().arrays
    m = int(arrays.prim_mat[0])
    ng = ns = (0.0, 0.0, 1.0)
    angles = [0.0, 30.0, 60.0, 80.0] if not args.fast else [0.0, 60.0]
    rows = []
    for ang in angles:
        wo = (math.sin(math.radians(ang)), 0.0, math.cos(math.radians(ang)))
        ok, wi, weight, pdf, delta, _ = bsdf_sample_batch(arrays, m, wo, ng, ns, rng.random((n, 3)), 0)
        sampled = weight.mean(axis=0)
        # wrong: multiply the selected lobe's weight by its colour once more (ks is grey and kd is
        # not, so a diffuse-lobe sample is recognised by its non-grey weight)
        diffuse_lobe = ~delta & (np.abs(weight[:, 0] - weight[:, 2]) > 1e-9)
        wrong = np.where(diffuse_lobe[:, None], weight * np.array(kd), weight * np.array(ks)).mean(axis=0)
        # brute force: uniform hemisphere, f·cos/(1/2π)
        uu = rng.random((n, 2))
        z = uu[:, 0]
        phi = 2 * math.pi * uu[:, 1]
        r = np.sqrt(1 - z * z)
        wis = np.column_stack([r * np.cos(phi), r * np.sin(phi), z])
        brute = (bsdf_eval_batch(arrays, m, wo, wis, ng, ns, 0) * 2 * math.pi).mean(axis=0)
        rows.append((ang, sampled, brute, wrong))
        print(f"  wo at {ang:4.0f}°: mean sampled weight {np.round(sampled, 4)}  brute force ∫f cos {np.round(brute, 4)}"
              f"  (× colour again: {np.round(wrong, 4)})")
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    x = np.arange(len(rows))
    for k, col in enumerate(("tab:red", "tab:green", "tab:blue")):
        axes[0].plot(x, [r_[2][k] for r_ in rows], "o-", color=col, label="brute force ∫ f cos dω" if k == 0 else None)
        axes[0].plot(x, [r_[1][k] for r_ in rows], "x--", color=col, ms=9,
                     label="mean weight, lobe chosen by max RGB" if k == 0 else None)
        axes[0].plot(x, [r_[3][k] for r_ in rows], "s:", color=col, label="× kd / ks once more (wrong)" if k == 0 else None)
    axes[0].set_xticks(x, [f"{r_[0]:.0f}°" for r_ in rows])
    axes[0].set_xlabel("angle of wo")
    axes[0].set_ylabel("directional albedo per channel")
    axes[0].set_title(f"kd={kd}, ks={ks}, e=20: Pd={max(kd)}, Ps={max(ks)}", fontsize=9)
    axes[0].legend(fontsize=7)

    # ---- 4. the lecture's material in a Cornell box ----
    sc = build_builtin("cornell", width=size // 2, height=size // 2)
    sc.add_sphere((0.3, -0.6, 0.45), 0.3, material=lecture((0.1, 0.35, 0.6), (0.35, 0.35, 0.35), 0.0, (0.0, 0.0, 0.0)),
                  name="lecture sphere")
    frozen = sc.freeze()
    spp2 = 32 if args.fast else 256
    a = render(frozen, integrator="pt-cosine", spp=spp2, seed=args.seed, progress=False)
    b = render(frozen, integrator="pt-mis", spp=spp2 // 4, seed=args.seed + 1, progress=False)
    (ma, sa), (mb, sb) = image_mean_and_se(a.image, a.stderr), image_mean_and_se(b.image, b.stderr)
    z = (ma - mb) / math.hypot(sa, sb)
    print(f"  Cornell box with a lecture-material sphere (kd + mirror ks): image mean pt-cosine {a.image.mean():.4f}, "
          f"pt-mis {b.image.mean():.4f} (z = {z:+.2f})")
    axes[1].imshow(np.concatenate([tonemap_srgb(a.image), tonemap_srgb(b.image)], axis=1))
    axes[1].set_title(f"lecture material: pt-cosine {spp2} spp | pt-mis {spp2 // 4} spp", fontsize=9)
    axes[1].axis("off")
    fig.tight_layout()
    fig.savefig(out / "08_lobe_selection.png", dpi=100)
    plt.close(fig)
    print(f"  kernel / literal speed ratios: TracePath Alg. 2 {ratios[0]:.0f}x, Alg. 3 {ratios[1]:.0f}x per sample, "
          f"MapSamplesToSphere {ratios[2]:.0f}x, lobe sampling {ratios[3]:.0f}x")
    print(f"  wrote {out / '08_literal.png'}, {out / '08_uniform_vs_cosine.png'}, {out / '08_phong_lobe.png'}, "
          f"{out / '08_frames.png'}, {out / '08_lobe_choice.png'}, {out / '08_lobe_selection.png'}")


# %%
if __name__ == "__main__":
    main()
