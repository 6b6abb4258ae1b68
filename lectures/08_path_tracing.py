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

Run: ``python lectures/08_path_tracing.py [--fast] [--out DIR] [--seed S]``.
Writes ``08_uniform_vs_cosine.png``, ``08_phong_lobe.png``, ``08_lobe_selection.png``.
"""
import math
import pathlib

import numpy as np

from raylab.lecture import lecture_args

ROOT = pathlib.Path(__file__).resolve().parents[1]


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
    fig, axes = plt.subplots(1, 2, figsize=(8, 4.3))
    for ax, (label, r, e) in zip(axes, runs):
        ax.imshow(tonemap_srgb(r.image))
        ax.set_title(f"{label}\n{spp} spp" + (f", relMSE {e:.3g}" if ref is not None else ""), fontsize=9)
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(out / "08_uniform_vs_cosine.png", dpi=100)
    plt.close(fig)

    # ---- 2. the Phong lobe ----
    n = 20_000 if args.fast else 200_000
    u = rng.random((n, 2))
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    c = np.linspace(0.0, 1.0, 200)
    for e, col in ((1.0, "tab:blue"), (10.0, "tab:orange"), (100.0, "tab:green")):
        w = warp_sample("phong_lobe", u, e=e)
        axes[0].hist(w[:, 2], bins=60, range=(0, 1), density=True, histtype="step", color=col, label=f"e = {e:g}")
        axes[0].plot(c, (e + 1.0) * c ** e, "--", color=col, lw=0.8)
    axes[0].set_xlabel("cos α (angle to the lobe axis)")
    axes[0].set_ylabel("density")
    axes[0].set_title("cos α = (1 − r₂)^{1/(e+1)}: histogram vs (e+1)·cosᵉα", fontsize=9)
    axes[0].legend(fontsize=8)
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
    fig.savefig(out / "08_phong_lobe.png", dpi=100)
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
    z = (a.image.mean() - b.image.mean()) / math.sqrt(np.sum(a.stderr ** 2 + b.stderr ** 2)) * a.image.size
    print(f"  Cornell box with a lecture-material sphere (kd + mirror ks): image mean pt-cosine {a.image.mean():.4f}, "
          f"pt-mis {b.image.mean():.4f} (z = {z:+.2f})")
    axes[1].imshow(np.concatenate([tonemap_srgb(a.image), tonemap_srgb(b.image)], axis=1))
    axes[1].set_title(f"lecture material: pt-cosine {spp2} spp | pt-mis {spp2 // 4} spp", fontsize=9)
    axes[1].axis("off")
    fig.tight_layout()
    fig.savefig(out / "08_lobe_selection.png", dpi=100)
    plt.close(fig)
    print(f"  wrote {out / '08_uniform_vs_cosine.png'}, {out / '08_phong_lobe.png'}, {out / '08_lobe_selection.png'}")


if __name__ == "__main__":
    main()
