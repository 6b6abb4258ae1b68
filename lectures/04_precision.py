"""Lecture §4, "Проблема точности": shadow acne, why a fixed ε does not cure it, and the fix.

A hit point computed in floating point lies a few ulps off the surface, on a random side. A
shadow ray started there (tmin = 0) hits the surface it leaves for about half of the shading
points: black speckles, "shadow acne". Moving the origin by a fixed ε along the normal only works
at one scale: at 1e5 from the origin the error of the hit point (~1e-11) is larger than an ε
tuned for small scenes (1e-12), and in a 1e-3-sized scene an ε that suits unit scenes (1e-4) is
larger than the gap under an object, so its contact shadow leaks away. Wächter & Binder's offset
(``raylab.geometry.offset.offset_ray_origin``) moves the origin by a fixed number of *ulps* of each
coordinate and so scales with the error itself: no acne and no leaks at either scale.

The scene (``acne_scene``): a tilted, tessellated plane with a sphere resting on it and a point
light, once at ~1e5 from the origin (unit size) and once at 1e-3 size near the origin. Every
shading point's shadow-ray answer is checked against the analytic visibility (``acne_fraction``).

Run: ``python lectures/04_precision.py [--fast] [--out DIR] [--seed S]``.
Writes ``04_acne.png`` (images for each spawning method and scale, with the measured acne and
leak fractions, and for each the error map against the analytic visibility: red = acne, a lit
point reported in shadow; blue = leak, a shadowed point reported lit — the ε = 1e-4 leak under
the small sphere shows as the blue ring of its contact shadow), ``04_offset_scale.png`` (offset
size against |p| for the robust offset and for fixed ε) and ``04_precision_grid.png``: the whole
renderer on the Cornell box at scales 1e-5…1e3 and offsets 0…1e7 (``raylab.bench.precision``;
it needs ``../shared``). Asserted: every cell is within 5 standard errors of the unit box, and
the scale alone changes an image mean by < 0.1 % — except for lt and BDPT, whose light
sub-paths' roulette follows the light's power and so the scene's units (1.4 % and 0.5 % at
scale 1e-3: unbiased, heavy-tailed).
"""
# %% [markdown]
# # Lecture §4: the precision problem
# Run as a script, or open as a notebook (jupytext percent format).

# %%
import pathlib

import numpy as np

from raylab.lecture import lecture_args

ROOT = pathlib.Path(__file__).resolve().parents[1]

METHODS = [("none", 0.0, "no offset (tmin = 0)"), ("epsilon", 1e-12, "fixed ε = 1e-12"),
           ("epsilon", 1e-4, "fixed ε = 1e-4"), ("robust", 0.0, "Wächter & Binder")]


# %%
def main(argv=None):
    args, out, plt = lecture_args(
        "Lecture §4: self-intersection and ray offsets",
        argv,
        default_out=ROOT / "figures",
        seed_help="tilt of the test plane",
    )

    from raylab.demos.acne import acne_fraction, acne_scene, shade_point_light, true_visibility
    from raylab.geometry.offset import offset_origins

    w, h = (96, 72) if args.fast else (320, 240)
    rng = np.random.default_rng(args.seed)
    tilt = tuple(rng.uniform(0.2, 0.6, 2))
    scenes = [("unit scene at 1e5 from the origin", acne_scene(1.0, (1e5, -7e4, 3e4), width=w, height=h, tilt=tilt)),
              ("1e-3-sized scene at the origin", acne_scene(1e-3, (0.0, 0.0, 0.0), width=w, height=h, tilt=tilt))]

    print("§4 shadow acne: fraction of lit points reported in shadow (acne) and of shadowed points "
          "reported lit (leak)")
    fig, axes = plt.subplots(2 * len(scenes), len(METHODS), figsize=(3.2 * len(METHODS), 2.9 * 2 * len(scenes)))
    from matplotlib.colors import ListedColormap
    err_cmap = ListedColormap(["#f2f2f2", "#d62728", "#1f77b4", "#bbbbbb"])   # right, acne, leak, undecidable
    measured = {}
    for r, (title, a) in enumerate(scenes):
        print(f"  {title}:")
        for c, (mode, eps, label) in enumerate(METHODS):
            res = acne_fraction(a, mode, eps)
            print(f"    {label:22s} acne {100 * res['acne']:6.2f} %   leak {100 * res['leak']:6.2f} %"
                  f"   ({res['n_lit']} lit, {res['n_shadow']} shadowed points)")
            img = res["image"]
            measured[r, label] = res
            ax = axes[2 * r, c]
            ax.imshow(np.clip(img / np.percentile(img[img > 0], 99), 0, 1) ** (1 / 2.2), cmap="gray", vmin=0, vmax=1)
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(f"{label}\nacne {100 * res['acne']:.1f}%, leak {100 * res['leak']:.1f}%", fontsize=8)
            if c == 0:
                ax.set_ylabel(title, fontsize=8)
            # the error map against the analytic visibility
            _, prim, shadowed, P = shade_point_light(a, mode, eps)
            lit, ok = true_visibility(a, P, prim)
            code = np.where(~ok | (prim < 0), 3, np.where(lit & shadowed, 1, np.where(~lit & ~shadowed, 2, 0)))
            ax = axes[2 * r + 1, c]
            ax.imshow(code.reshape(img.shape[:2]), cmap=err_cmap, vmin=-0.5, vmax=3.5, interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title("error map: red acne, blue leak", fontsize=8)
    fig.suptitle("Shadow rays from computed hit points (Lecture §4); error maps against the analytic visibility",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    # the claims: no offset gives acne at both scales; eps = 1e-4 leaks in the small scene; the robust offset neither
    assert measured[0, "no offset (tmin = 0)"]["acne"] > 0.05 and measured[1, "no offset (tmin = 0)"]["acne"] > 0.05
    assert measured[1, "fixed ε = 1e-4"]["leak"] > 0.01 and measured[0, "fixed ε = 1e-12"]["acne"] > 0.01
    assert all(measured[r, "Wächter & Binder"]["acne"] < 1e-3 and measured[r, "Wächter & Binder"]["leak"] < 1e-3
               for r in range(len(scenes)))
    fig.savefig(out / "04_acne.png", dpi=90)
    plt.close(fig)

    # how far each method moves the origin, against the size of the coordinates
    mags = np.logspace(-6, 7, 14 if args.fast else 60)
    n = np.array([0.36, 0.48, 0.8])
    P = mags[:, None] * np.array([0.8, -0.6, 0.3])
    d_robust = np.linalg.norm(offset_origins(P, n, n) - P, axis=1)
    ulp = np.spacing(mags)
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    ax.loglog(mags, d_robust, "o-", ms=3, label="Wächter & Binder offset")
    ax.loglog(mags, 8 * ulp, "--", label="≈ error of a computed hit point (8 ulp)")
    for eps in (1e-12, 1e-4):
        ax.axhline(eps, color="gray", lw=0.8, ls=":")
        ax.text(mags[0], eps * 1.4, f"fixed ε = {eps:g}", fontsize=7, color="gray")
    ax.set_xlabel("|p| (coordinate magnitude)")
    ax.set_ylabel("origin offset along the normal")
    ax.set_title("The robust offset follows the rounding error", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "04_offset_scale.png", dpi=90)
    plt.close(fig)
    print(f"  wrote {out / '04_acne.png'} and {out / '04_offset_scale.png'}")
    precision_grid_figure(plt, out, args.fast, args.seed)


# %% [markdown]
# ## The whole renderer at every scale: the Cornell box scaled and moved

# %%
def precision_grid_figure(plt, out, fast, seed):
    """The Cornell box at scales 1e-5…1e3 and offsets 0…1e7 rendered by path tracers with and
    without shadow rays, each image mean over the unit box's (``raylab.bench.precision``)."""
    from raylab.bench.precision import OFFSETS, SCALES, cbox_path, precision_grid
    if cbox_path() is None:
        print("  precision grid: skipped (shared/scenes/cbox.xml not found)")
        return
    methods = ("pt-nee", "pt-mis") if fast else ("pt-cosine", "pt-nee", "pt-mis", "lt", "bdpt")
    size, spp = (16, 16) if fast else (32, 64)
    grid = precision_grid(methods, size=size, spp=spp, seed=seed)
    fig, axes = plt.subplots(1, len(methods), figsize=(3.2 * len(methods), 3.2), squeeze=False)
    for ax, m in zip(axes[0], methods):
        dev = np.array([[100.0 * (grid[m][(sc, o)][0] - 1.0) for o in OFFSETS] for sc in SCALES])
        im = ax.imshow(dev, cmap="RdBu", vmin=-5, vmax=5)
        for i in range(len(SCALES)):
            for j in range(len(OFFSETS)):
                ax.text(j, i, f"{dev[i, j]:+.1f}", ha="center", va="center", fontsize=7)
        ax.set_xticks(range(len(OFFSETS)), [f"{o:g}" for o in OFFSETS])
        ax.set_yticks(range(len(SCALES)), [f"{sc:g}" for sc in SCALES])
        ax.set_xlabel("offset from the origin")
        ax.set_title(m, fontsize=9)
    axes[0, 0].set_ylabel("scale")
    fig.colorbar(im, ax=axes[0].tolist(), fraction=0.02, pad=0.02, label="image mean vs the unit box (%)")
    fig.suptitle(f"The Cornell box scaled and moved ({size}², {spp} spp, same seed): every cell within "
                 f"the renders' noise", fontsize=9)
    fig.savefig(out / "04_precision_grid.png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    for m in methods:
        worst = max(abs(r - 1.0) / se for r, se in grid[m].values() if se > 0)
        print(f"  precision grid, {m}: largest |ratio − 1| = {worst:.2f} standard errors of the ratio")
        # far from the origin the renders differ only where rounding flips a decision: within noise
        assert worst < 5.0, f"{m}: the scaled box does not render like the unit box"
        if m not in ("lt", "bdpt"):
            # lt and bdpt roulette their light sub-paths on the light's power, so on the scene's units
            # (raylab.integrators.subpath.random_walk): unbiased, but 1.4 % / 0.5 % off at scale 1e-3
            assert all(abs(grid[m][(sc, 0.0)][0] - 1.0) < 1e-3 for sc in SCALES), f"{m}: the scale alone changed the image"
    print(f"  wrote {out / '04_precision_grid.png'}")


# %%
if __name__ == "__main__":
    main()
