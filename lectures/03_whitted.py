"""Lecture §3, "Whitted-style ray tracing": shading, shadows, soft shadows, reflection, refraction.

The slides build Whitted's ray tracer step by step, and so does this script (all renders are the
``whitted`` integrator, ``raylab.integrators.whitted``):

1. **Shading** ``color += l/(R*R)`` with a shadow ray to the point light — ``max_depth=2``
   (camera segment + the shadow ray): mirror and glass are black, shadows are hard.
2. **Reflections/refractions**: the camera ray is split at the mirror and at the glass into
   the reflected and the refracted ray with Fresnel weights, recursively (an explicit stack, no
   recursion) — ``max_depth`` 3, 4 and 8 show how deep the ray tree must go through a glass ball.
3. **Soft shadows** ("мягкие тени") from the Cornell box's area light: ``shadow_rays`` samples on
   the light per shaded point; 1 ray gives a noisy penumbra, 16 a smooth one, at a cost.
   The sky of the ``spheres`` scene is switched off (black): Whitted's model lights with point
   lights only, and a sky as a light source would need random shadow rays (§10). So these
   renders are deterministic — the only variation between samples is the pixel jitter
   (anti-aliasing at edges); the script asserts that the median pixel has zero variance.
4. What Whitted leaves out: next to ``pt-mis`` on the same box with a mirror and a glass ball,
   the Whitted image has black shadows, no colour bleeding and no caustic.

Run: ``python lectures/03_whitted.py [--fast] [--out DIR] [--seed S]``.
Writes ``03_whitted.png`` (steps 1–2), ``03_soft_shadows.png`` (3, with the σ/μ map of each
image: the noise of 1 vs 16 shadow rays) and ``03_whitted_vs_pt.png`` (4).
"""
# %% [markdown]
# # Lecture §3: Whitted ray tracing
# Run as a script, or open as a notebook (jupytext percent format).

# %%
import pathlib

import numpy as np

from raylab.lecture import lecture_args

ROOT = pathlib.Path(__file__).resolve().parents[1]


# %%
def main(argv=None):
    args, out, plt = lecture_args("Lecture §3: Whitted ray tracing", argv, default_out=ROOT / "figures")

    from raylab.image import tonemap_srgb
    from raylab.render import render

    w, h = (96, 72) if args.fast else (320, 240)
    spp = 4 if args.fast else 16

    # ---- 1-2. shading, then reflection and refraction at growing depth ----
    from raylab.scene.builtin import build_builtin
    print(f"§3 Whitted: spheres {w}x{h}, {spp} spp (a point light; the sky switched off: deterministic)")
    sc = build_builtin("spheres", width=w, height=h)
    sc.set_environment(0.0)
    spheres = sc.freeze()
    steps = [(2, "shading + shadow rays (depth 2)"), (3, "one reflection/refraction (depth 3)"),
             (4, "depth 4"), (8, "depth 8: through the glass ball")]
    imgs = []
    for depth, label in steps:
        r = render(spheres, integrator="whitted", spp=spp, max_depth=depth, seed=args.seed, progress=False)
        imgs.append((label, r))
        rel = (r.stderr / np.maximum(r.image, 1e-12)).max(axis=2)
        noisy = float(np.mean(rel > 0.01))
        print(f"  {label:38s}: {r.elapsed:5.2f} s, {r.samples / r.elapsed / 1e6:5.2f} M camera rays/s, "
              f"σ/μ > 1% in {noisy:.1%} of the pixels (edges, hit by the pixel jitter), median σ/μ {np.median(rel):.1e}")
        assert np.median(rel) < 5e-3 and noisy < 0.3, "Whitted without a sky should be deterministic but for edges"
    fig, axes = plt.subplots(2, 2, figsize=(8, 6.3))
    for ax, (label, r) in zip(axes.ravel(), imgs):
        ax.imshow(tonemap_srgb(r.image))
        ax.set_title(label, fontsize=9)
        ax.axis("off")
    fig.suptitle("Whitted ray tracing: shading, then the reflected and refracted rays", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(out / "03_whitted.png", dpi=100)
    plt.close(fig)

    # ---- 3. soft shadows ----
    size = 64 if args.fast else 192
    rays = (1, 4) if args.fast else (1, 4, 16)
    soft = []
    for n in rays:
        r = render("cornell", integrator="whitted", spp=spp, width=size, height=size, shadow_rays=n,
                   seed=args.seed, progress=False)
        noise = float(np.median(r.stderr[r.stderr > 0] / np.maximum(r.image[r.stderr > 0], 1e-6)))
        soft.append((n, r, noise))
        print(f"  soft shadows, {n:2d} shadow rays per light: {r.elapsed:5.2f} s, median relative se {noise:.3f}")
    assert soft[-1][2] < soft[0][2], "more shadow rays should mean less noise"
    fig, axes = plt.subplots(2, len(soft), figsize=(3.3 * len(soft), 6.6))
    for k, (n, r, noise) in enumerate(soft):
        ax = axes[0, k]
        ax.imshow(tonemap_srgb(r.image))
        ax.set_title(f"{n} shadow ray{'s' if n > 1 else ''} per point, {spp} spp\n{r.elapsed:.2f} s, "
                     f"median σ/mean {noise:.3f}", fontsize=9)
        ax.axis("off")
        rel = np.where(r.image > 0, r.stderr / np.maximum(r.image, 1e-12), 0.0).mean(axis=2)
        im = axes[1, k].imshow(rel, cmap="magma", vmin=0, vmax=0.5)
        axes[1, k].set_title("σ/μ per pixel", fontsize=9)
        axes[1, k].axis("off")
        fig.colorbar(im, ax=axes[1, k], shrink=0.8, label="relative standard error σ/μ")
    fig.suptitle("Soft shadows: the visible fraction of the area light", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(out / "03_soft_shadows.png", dpi=90)
    plt.close(fig)

    # ---- 4. Whitted vs path tracing ----
    rw = render("cornell-spheres", integrator="whitted", spp=spp, width=size, height=size, seed=args.seed,
                progress=False)
    rp = render("cornell-spheres", integrator="pt-mis", spp=16 if args.fast else 256, width=size, height=size,
                seed=args.seed, progress=False)
    print(f"  cornell-spheres: whitted {rw.elapsed:.2f} s, mean {rw.image.mean():.4f}; "
          f"pt-mis {rp.elapsed:.2f} s, mean {rp.image.mean():.4f} "
          f"(Whitted misses {1 - rw.image.mean() / rp.image.mean():.0%} of the light: all indirect diffuse)")
    assert rw.image.mean() < 0.9 * rp.image.mean(), "Whitted should miss the indirect light"
    fig, axes = plt.subplots(1, 2, figsize=(7.5, 4))
    for ax, (label, r) in zip(axes, (("Whitted", rw), ("path tracing (pt-mis)", rp))):
        ax.imshow(tonemap_srgb(r.image))
        ax.set_title(f"{label}, {r.elapsed:.1f} s", fontsize=9)
        ax.axis("off")
    fig.suptitle("No indirect light, no colour bleeding, no caustics: what Whitted leaves out", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    fig.savefig(out / "03_whitted_vs_pt.png", dpi=100)
    plt.close(fig)
    print(f"  wrote {out / '03_whitted.png'}, {out / '03_soft_shadows.png'}, {out / '03_whitted_vs_pt.png'}")


# %%
if __name__ == "__main__":
    main()
