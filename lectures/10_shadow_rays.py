"""Lecture §10, "Добавляем теневые лучи": path tracing with shadow rays (Algorithm 4).

Algorithm 3 (``pt-cosine``) finds light only when a cosine-sampled ray happens to hit the lamp,
which for the Cornell box's small ceiling light is rare: most paths carry nothing and a few carry
a lot. Algorithm 4 (``pt-nee``) sends, at every diffuse vertex, a shadow ray to a point sampled on
the light, with the estimator Le·f·cosθ·cosθ'/(p_A·R²) — the slide's
``light.area · cosTheta1 · cosTheta2 / (π R²)`` — and stops counting lamps that sampled rays
run into, since the shadow rays already did. A path costs about twice as many rays, so the slide
compares PT at 64 paths per pixel with PT + shadow rays at 32 at about the same time (Fig. 1.35).

Then "куда делись каустики?": on a glass ball under a small light (``caustic``), the light
focused on the floor arrives along light → glass → glass → floor. The shadow ray from the floor
is blocked by the glass and the sampled ray that does reach the lamp is no longer counted, so
the caustic disappears; ``pt-mis`` (Lecture §11) counts both strategies and brings it back.

The script prints, for each render: seconds, samples/s, relMSE against the Mitsuba reference
(``shared/refs``, when present) and the mean brightness of the caustic.

Fig. 1.35 is rendered at an equal *time budget* (``render(..., time=T)``), not at hand-picked
spp, with the σ/μ map of each image beside it so the noise can be seen.

Algorithm 4 is also written out in plain Python (``raylab.literal.path.trace_path_shadow``); the
script renders it next to ``pt-nee``, checks that they agree and prints the speed ratio.

On the slide (boxes in the output, ``10_literal.png``):

* ``if m.IsLight then return Black`` also blackens the lamp seen from the camera: a literal
  Algorithm 4 renders the lamp black (fixed: return the emittance at depth 0);
* cosTheta1, cosTheta2 need max(0, ·), else points behind the lamp get negative light;
* the integral under the algorithm has ‖x − x′‖, not ‖x − x′‖²;
* ``light.area`` is 1/p_A: the light point has a density per unit area, p_A = 1/A.

Run: ``python lectures/10_shadow_rays.py [--fast] [--out DIR] [--seed S]``.
Writes ``10_literal.png``, ``10_shadow_rays.png`` (Fig. 1.35 at equal time) and ``10_caustics.png``.
"""
# %% [markdown]
# # Lecture §10: shadow rays (Algorithm 4)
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
# ## Algorithm 4, literally, then pt-nee

# %%
def literal_shadow_rays(plt, out, fast, seed):
    """The slide's Algorithm 4 in plain Python, as printed and corrected, against pt-nee."""
    from raylab.image import tonemap_srgb
    from raylab.literal.path import mitsuba_max_depth, render_literal
    from raylab.literal.scene import box_scene, to_raylab
    from raylab.literal.timing import on_the_slide
    from raylab.render import render

    w, h = (24, 18) if fast else (64, 48)
    spp, depth = (8, 3) if fast else (32, 4)
    scene = box_scene()
    t0 = time.perf_counter()
    lit, se = render_literal(scene, w, h, spp, "shadow", depth, seed=seed)
    t_lit = time.perf_counter() - t0
    slide, _ = render_literal(scene, w, h, spp, "shadow", depth, seed=seed, slide=True)
    frozen = to_raylab(scene, w, h, mitsuba_max_depth("shadow", depth))
    render(frozen, integrator="pt-nee", spp=1, seed=seed, progress=False)            # compile outside the timing
    r = render(frozen, integrator="pt-nee", spp=spp * 16, seed=seed, progress=False)
    # a pixel's three channels come from one path: image_mean_and_se counts them once
    (m_lit, s_lit), (m_k, s_k) = image_mean_and_se(lit, se), image_mean_and_se(r.image, r.stderr)
    z = (m_lit - m_k) / math.hypot(s_lit, s_k)
    ratio = (t_lit / (w * h * spp)) / (r.elapsed / r.samples)
    print(f"  literal Algorithm 4: {t_lit:.2f} s for {spp} spp; pt-nee {r.elapsed:.3f} s for {spp * 16} spp; image "
          f"means {lit.mean():.4f} vs {r.image.mean():.4f} (z = {z:+.2f}); kernel {ratio:.0f}x faster per sample")
    assert abs(z) < 5, f"literal Algorithm 4 and pt-nee disagree (z = {z:.2f})"
    lamp = lit.max(axis=2) > 0.9 * max(scene.light.material.emittance)
    on_the_slide("Algorithm 4", [
        "'if m.IsLight then return Black' also blackens the camera ray that sees the lamp:",
        f"  as printed the lamp's pixels average {slide[lamp].mean():.3f}, corrected {lit[lamp].mean():.3f} (Le = 12).",
        f"cosTheta1, cosTheta2 need max(0, .): as printed the minimum pixel is {slide.min():.3f} (negative light).",
        "The integral under it needs ||x - x'||^2: d(omega) = cos(theta') dA' / ||x - x'||^2.",
        "light.area is 1/p_A: p_A = 1/A is a density per unit area, not per steradian."])
    assert lamp.any() and slide[lamp].mean() < 0.2 * lit[lamp].mean() and slide.min() < 0.0 <= lit.min()
    fig, axes = plt.subplots(1, 3, figsize=(10, 3.4))
    for ax, img, title in ((axes[0], slide, "Algorithm 4 as printed\n(lamp black, no max(0, cos))"),
                           (axes[1], lit, f"literal Algorithm 4, corrected\nplain Python, {spp} spp"),
                           (axes[2], r.image, f"pt-nee (Numba), {spp * 16} spp\n{ratio:.0f}× faster per sample")):
        ax.imshow(tonemap_srgb(np.maximum(img, 0.0)))
        ax.set_title(title, fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    neg = slide.min(axis=2) < 0
    axes[0].contour(neg, levels=[0.5], colors="cyan", linewidths=0.8)
    axes[0].set_xlabel("cyan: negative light", fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "10_literal.png", dpi=90)
    plt.close(fig)
    return ratio


# %%
def _reference(name, size):
    from raylab.bench.references import find_shared_reference
    ref = find_shared_reference(name)
    return None if ref is None else ref.at_resolution(size, size)


# %%
def main(argv=None):
    args, out, plt = lecture_args(
        "Lecture §10: shadow rays (Fig. 1.35) and the lost caustics",
        argv,
        default_out=ROOT / "figures",
    )

    from raylab.bench.metrics import relmse
    from raylab.camera import project
    from raylab.image import tonemap_srgb
    from raylab.render import render

    ratio = literal_shadow_rays(plt, out, args.fast, args.seed)

    size = 64 if args.fast else 256
    budget = 1.0 if args.fast else 20.0
    print(f"§10 shadow rays: cornell {size}x{size}; PT vs PT + shadow rays at an equal time budget of {budget:g} s")

    # ---- Fig. 1.35: Algorithm 3 and Algorithm 4 at the same time budget ----
    ref = _reference("cornell", size)
    runs = [("pt-cosine", "PT (Alg. 3)"), ("pt-nee", "PT + shadow rays (Alg. 4)")]
    res = {}
    for name, label in runs:
        render("cornell", integrator=name, spp=1, width=16, height=16, seed=args.seed, progress=False)   # compile
        r = render("cornell", integrator=name, time=budget, width=size, height=size, seed=args.seed, progress=False)
        e = relmse(r.image, ref.image) if ref is not None else float("nan")
        res[name] = (r, e)
        print(f"  {label:28s}: {r.elapsed:6.2f} s, {r.samples / r.image.shape[0] / r.image.shape[1]:6.1f} spp, "
              f"{r.samples / r.elapsed / 1e6:5.2f} M samples/s, relMSE {e:.4g}, mean σ/μ {r.rel_error:.3f}")
    (r_pt, e_pt), (r_nee, e_nee) = res["pt-cosine"], res["pt-nee"]
    print(f"  at equal time, shadow rays give {r_pt.rel_error / r_nee.rel_error:.1f}x lower mean σ/μ"
          + (f" and {e_pt / e_nee:.1f}x lower relMSE" if ref is not None else ""))
    assert r_nee.rel_error < r_pt.rel_error, "shadow rays should be less noisy at equal time"

    fig, axes = plt.subplots(2, 2, figsize=(8.4, 8.2))
    for k, (name, label) in enumerate(runs):
        r, e = res[name]
        axes[0, k].imshow(tonemap_srgb(r.image))
        extra = f", relMSE {e:.3g}" if ref is not None else ""
        spp = r.samples / r.image.shape[0] / r.image.shape[1]
        axes[0, k].set_title(f"{label}\n{spp:.0f} spp in {r.elapsed:.1f} s{extra}", fontsize=9)
        rel = np.where(r.image > 0, r.stderr / np.maximum(r.image, 1e-12), 0.0).mean(axis=2)
        im = axes[1, k].imshow(rel, cmap="magma", vmin=0, vmax=0.5)
        axes[1, k].set_title(f"σ/μ per pixel (mean {r.rel_error:.3f})", fontsize=9)
        fig.colorbar(im, ax=axes[1, k], shrink=0.75, label="relative standard error σ/μ")
    for a in axes.flat:
        a.axis("off")
    fig.suptitle(f"Fig. 1.35: path tracing without and with shadow rays, {budget:g} s each", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    fig.savefig(out / "10_shadow_rays.png", dpi=90)
    plt.close(fig)

    # ---- where did the caustics go? ----
    csize = 64 if args.fast else 128
    cspp = 64 if args.fast else 512
    from raylab.scene import load
    scene = load("caustic", width=csize, height=csize)
    # a ball lens focuses the light on the line from the light's centre through the ball's centre
    c, s = np.array([-1.0, 2.2, -1.0]), np.array([0.0, 0.5, 0.0])
    focus = s + (s - c) * (s[1] / (c[1] - s[1]))
    ok, fx, fy = project(scene.camera, tuple(focus))
    yy, xx = np.mgrid[0:csize, 0:csize] + 0.5
    mask = (xx - fx) ** 2 + (yy - fy) ** 2 <= (1.5 * csize / 32) ** 2
    cref = _reference("caustic", csize)
    imgs = []
    for name, label in (("pt-nee", "PT + shadow rays (Alg. 4)"), ("pt-mis", "PT + MIS (§11)")):
        r = render(scene, integrator=name, spp=cspp, seed=args.seed, progress=False)
        b = float(r.image[mask].mean())
        imgs.append((label, r, b))
        print(f"  caustic, {label:26s}: caustic brightness {b:.4f} ({r.elapsed:.1f} s)")
    assert imgs[0][2] < 0.2 * imgs[1][2], "pt-nee should lose the caustic that pt-mis finds"
    if cref is not None:
        imgs.append(("Mitsuba 3 reference", None, float(cref.image[mask].mean())))
        print(f"  caustic, Mitsuba reference          : caustic brightness {imgs[-1][2]:.4f}")
    fig, axes = plt.subplots(1, len(imgs), figsize=(3.4 * len(imgs), 3.8))
    for ax, (label, r, b) in zip(axes, imgs):
        ax.imshow(tonemap_srgb(r.image if r is not None else cref.image))
        ax.add_patch(plt.Circle((fx - 0.5, fy - 0.5), 1.5 * csize / 32, fill=False, color="tab:red", lw=1))
        ax.set_title(f"{label}\ncaustic (red circle) = {b:.3f}", fontsize=9)
        ax.axis("off")
    fig.suptitle("Where did the caustics go? Shadow rays cannot pass the glass; MIS brings them back", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.9))
    fig.savefig(out / "10_caustics.png", dpi=100)
    plt.close(fig)
    print(f"  kernel / literal speed ratio (Algorithm 4, per sample): {ratio:.0f}x")
    print(f"  wrote {out / '10_literal.png'}, {out / '10_shadow_rays.png'} and {out / '10_caustics.png'}")


# %%
if __name__ == "__main__":
    main()
