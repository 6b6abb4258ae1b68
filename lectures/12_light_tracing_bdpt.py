"""Lecture §12, "Light Tracing" and "Двунаправленная трассировка путей (BDPT)".

Three claims of the slides, each measured:

1. **Where each method wins (equal time, the caustic scene).** A path tracer (``pt-mis``) finds
   the caustic under the glass ball only when a path from the floor happens to leave through the
   ball towards the small lamp; light tracing (``lt``) sends paths from the lamp through the ball
   to the floor and connects every vertex to the eye, so the caustic is where it is best. But the
   eye cannot be reached through a specular bounce, so light tracing renders the ball itself — seen
   only through refraction and reflection — black. BDPT combines every way of joining a camera and
   a light sub-path with MIS, and the lecture's "PT + LT" (``pt-lt``) the two of them alone: both
   keep the caustic of light tracing and the ball of path tracing. The script prints relMSE
   against Mitsuba's reference on the whole image, on the caustic and on the ball.
2. **The (s, t) pyramid.** A path of k segments can be made by k + 1 strategies: s vertices from
   the light and t = k + 1 − s from the camera (s = 0: the camera path hits the lamp; s = 1: a
   shadow ray; t = 1: light tracing). Without MIS each strategy alone estimates all paths of its
   length, each with its own noise (the rows of the pyramid look alike, the noise differs); with
   the power heuristic every strategy keeps the paths it samples best, and the row sums to the
   image.
3. **Parallelism (§17), deterministically.** Light paths splat to any pixel. Here the pixels of an
   iteration are cut into fixed chunks (one 16×16 tile); a thread traces a chunk, writes its
   pixels' own estimates, and records its splats; the records are added in chunk order. The image
   is therefore bit-identical at 1 and 2 threads (checked below), with no atomics.

Asserted (every mode): light tracing renders the glass ball black (< 5% of PT's brightness), PT,
PT + LT and BDPT render it (within 25% of the reference); PT + LT and BDPT beat PT on the caustic at
equal time, and LT beats PT on it at a fixed cost (32 LT iterations against 96 PT samples per pixel,
about the same time, so that the check does not depend on the machine's load); with MIS the
strategy images sum to the image (to rounding); each strategy alone estimates its row's sum
(within 40% at 32 iterations: noise); the (1, 1) strategy is empty; BDPT is bit-identical at 1 and
2 threads. The claims against the reference are checked when ``shared/refs`` has it. The thread
speed-up is printed only: it depends on the machine's load.

Run: ``python lectures/12_light_tracing_bdpt.py [--fast] [--out DIR] [--seed S]`` (about 2 minutes
on 2 cores; ``--fast`` about 30 s). Writes ``12_equal_time.png`` and ``12_pyramid.png``.
"""
import pathlib

import numpy as np

from raylab.lecture import lecture_args

ROOT = pathlib.Path(__file__).resolve().parents[1]
METHODS = (("pt-mis", "path tracing (PT + MIS)"), ("lt", "light tracing (LT)"), ("pt-lt", "PT + LT"),
           ("bdpt", "BDPT"))


def _masks(scene, size):
    """(caustic, ball) pixel masks of the caustic scene: a disc around the focus of the ball lens
    on the floor, and the pixels whose centre ray hits the glass ball."""
    from raylab.camera import camera_rays, pixel_centers, project
    c, s, r = np.array([-1.0, 2.2, -1.0]), np.array([0.0, 0.5, 0.0]), 0.5
    focus = s + (s - c) * (s[1] / (c[1] - s[1]))
    ok, fx, fy = project(scene.camera, tuple(focus))
    yy, xx = np.mgrid[0:size, 0:size] + 0.5
    caustic = (xx - fx) ** 2 + (yy - fy) ** 2 <= (1.5 * size / 32) ** 2
    o, d = camera_rays(scene.camera, *pixel_centers(scene.camera))
    t = np.sum((s - o) * d, axis=-1)
    ball = np.linalg.norm(o + t[..., None] * d - s, axis=-1) < 0.97 * r
    return caustic & ~ball, ball


def main(argv=None):
    args, out, plt = lecture_args("Lecture §12: light tracing, BDPT and PT + LT", argv, default_out=ROOT / "figures")

    from raylab.bench.metrics import relmse
    from raylab.bench.references import find_shared_reference
    from raylab.image import tonemap_srgb
    from raylab.render import render
    from raylab.scene import load

    size = 64 if args.fast else 128
    budget = 1.5 if args.fast else 8.0
    scene = load("caustic", width=size, height=size)
    ref = find_shared_reference("caustic")
    ref = None if ref is None else ref.at_resolution(size, size).image
    caustic, ball = _masks(scene, size)
    print(f"§12 claim 1: caustic scene {size}x{size}, {budget:g} s per method (2 threads)")

    # ---- 1. equal time ----
    runs = {}
    for name, label in METHODS:
        r = render(scene, integrator=name, time=budget, seed=args.seed, progress=False)
        runs[name] = r
        if ref is not None:
            e = relmse(r.image, ref)
            ec = relmse(r.image[caustic], ref[caustic])
            eb = relmse(r.image[ball], ref[ball])
            print(f"  {label:24s} {r.spp.min():4d} spp/iterations: relMSE {e:.3e} (caustic {ec:.3e}, glass ball "
                  f"{eb:.3e}); ball brightness {r.image[ball].mean():.3f} vs reference {ref[ball].mean():.3f}")
    if ref is not None:
        e = {n: relmse(runs[n].image[caustic], ref[caustic]) for n, _ in METHODS}
        print(f"  on the caustic, LT's relMSE is {e['pt-mis'] / e['lt']:.1f}x lower than PT's, PT + LT's "
              f"{e['pt-mis'] / e['pt-lt']:.1f}x, BDPT's {e['pt-mis'] / e['bdpt']:.1f}x; on the ball LT reads "
              f"{runs['lt'].image[ball].mean():.3f} (black: no light path reaches the eye through glass)")
        # equal time: PT + LT and BDPT beat PT on the caustic by 16.8x or more over seeds 1-5 in --fast
        # mode, asserted as they are; LT's iteration count swings with the machine's load (6 to 275 in
        # 1.5 s over the same seeds, 63 typical) and its ratio fell to 2.7x when it got 6, so LT's win
        # is asserted at a fixed cost below instead
        for n in ("pt-lt", "bdpt"):
            assert e[n] < e["pt-mis"], f"{n} should beat PT on the caustic at equal time ({e[n]:.3g} vs {e['pt-mis']:.3g})"
        # the ball's mean over its 376 pixels: within 4.6% of the reference over seeds 1-5 (LT: 0.5%); the
        # tolerance leaves room for a run that gets few iterations on a loaded machine
        for n in ("pt-mis", "pt-lt", "bdpt"):
            b = runs[n].image[ball].mean()
            assert abs(b / ref[ball].mean() - 1) < 0.25, f"{n} should render the glass ball ({b:.3f} vs {ref[ball].mean():.3f})"
        # the same at a fixed cost: an LT iteration costs about 3 PT samples (63 vs 175 per 1.5 s on an
        # idle machine), so LT at 32 iterations against PT at 96 spp, independent of the load
        lt = render(scene, integrator="lt", spp=32, seed=args.seed, progress=False)
        pt = render(scene, integrator="pt-mis", spp=96, seed=args.seed, progress=False)
        el, ep = relmse(lt.image[caustic], ref[caustic]), relmse(pt.image[caustic], ref[caustic])
        print(f"  at a fixed cost (LT 32 iterations in {lt.elapsed:.2f} s, PT 96 spp in {pt.elapsed:.2f} s): LT's "
              f"caustic relMSE is {ep / el:.1f}x lower than PT's")
        # 7.8x to 85x over seeds 1-8
        assert el < ep, f"light tracing should beat PT on the caustic ({el:.3g} vs {ep:.3g})"
    # timing-independent: no light sub-path reaches the eye through the glass (LT's ball pixels only
    # catch a little floor at the ball's rim: at most 0.5% of PT's brightness over seeds 1-5)
    lt_ball, pt_ball = runs["lt"].image[ball].mean(), runs["pt-mis"].image[ball].mean()
    assert lt_ball < 0.05 * pt_ball, f"light tracing should render the glass ball black ({lt_ball:.4f} vs PT {pt_ball:.4f})"

    fig, axes = plt.subplots(2, len(METHODS) + 1, figsize=(3.0 * (len(METHODS) + 1), 6.2))
    cy, cx = np.argwhere(caustic).mean(0).astype(int)
    h = max(4, size // 8)
    panels = [(label, runs[n].image) for n, label in METHODS] + ([("Mitsuba 3 reference", ref)] if ref is not None
                                                                  else [])
    for j, (label, img) in enumerate(panels):
        ax = axes[0, j]
        ax.imshow(tonemap_srgb(img))
        ax.add_patch(plt.Rectangle((cx - h - 0.5, cy - h - 0.5), 2 * h, 2 * h, fill=False, color="tab:red", lw=1))
        err = f"\nrelMSE {relmse(img, ref):.3g}" if ref is not None and img is not ref else ""
        ax.set_title(f"{label}{err}", fontsize=9)
        ax.axis("off")
        axes[1, j].imshow(tonemap_srgb(img[max(cy - h, 0):cy + h, max(cx - h, 0):cx + h]), interpolation="nearest")
        axes[1, j].set_title("the caustic (red box)", fontsize=8)
        axes[1, j].axis("off")
    for j in range(len(panels), axes.shape[1]):
        axes[0, j].axis("off")
        axes[1, j].axis("off")
    fig.suptitle(f"Equal time ({budget:g} s each): LT wins on the caustic, loses the glass ball; PT + LT and BDPT "
                 f"keep both", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "12_equal_time.png", dpi=100)
    plt.close(fig)

    # ---- 2. the (s, t) pyramid, without and with MIS ----
    psize = 48 if args.fast else 96
    piter = 32 if args.fast else 128
    K = 4
    print(f"§12 claim 2: the (s, t) pyramid of the Cornell box, paths of 1..{K} segments, {psize}x{psize}, "
          f"{piter} iterations")
    pyr = {}
    for mis in (False, True):
        # light_fraction=1: Veach's BDPT, one light sub-path per camera sample, so that every strategy of
        # the pyramid is sampled once per path (the default, a quarter, is the faster estimator)
        r = render("cornell", integrator="bdpt", spp=piter, width=psize, height=psize, max_depth=K, seed=args.seed,
                   progress=False, pyramid=K, mis=mis, light_fraction=1.0)
        pyr[mis] = (r, r.extras["pyramid"])
    r_mis, p_mis = pyr[True]
    total = sum(p_mis.values())
    print(f"  with MIS the strategy images sum to the image: max difference {np.abs(total - r_mis.image).max():.2e}")
    assert np.abs(total - r_mis.image).max() <= 1e-9 * max(r_mis.image.max(), 1.0), \
        "with MIS the strategy images should sum to the image"
    dev = 0.0
    for k in range(1, K + 1):
        raw = "  ".join(f"({s},{k + 1 - s}) {pyr[False][1][(s, k + 1 - s)].mean():.4f}" for s in range(k + 1))
        row = sum(p_mis[(s, k + 1 - s)] for s in range(k + 1)).mean()
        print(f"  {k} segments, each strategy alone: {raw}   (the MIS row sums to {row:.4f})")
        for s in range(k + 1):
            if (s, k) != (1, 1):
                dev = max(dev, abs(pyr[False][1][(s, k + 1 - s)].mean() / row - 1))
    print(f"  each strategy alone estimates its row: largest difference from the MIS row sum {100 * dev:.1f}%")
    # pure noise at 32 iterations (at 256 all agree within 6%): at most 13% over seeds 1-8
    assert dev < 0.4, f"each strategy alone should estimate all paths of its length (off by {100 * dev:.0f}%)"
    assert not pyr[False][1][(1, 1)].any() and not p_mis[(1, 1)].any(), "(s, t) = (1, 1) is unused"
    fig, axes = plt.subplots(2 * K, K + 1, figsize=(1.9 * (K + 1), 1.9 * 2 * K))
    for mis in (False, True):
        _, p = pyr[mis]
        for k in range(1, K + 1):
            row = (k - 1) + (K if mis else 0)
            scale = max(float(np.percentile(sum(p[(s, k + 1 - s)] for s in range(k + 1)), 99)), 1e-6)
            for s in range(K + 1):
                ax = axes[row, s]
                ax.axis("off")
                if s <= k:
                    # one exposure per row: a strategy alone estimates the whole row sum / (k + 1)
                    ax.imshow(tonemap_srgb(p[(s, k + 1 - s)] / scale * (1.0 if mis else k + 1.0)))
                    ax.set_title(f"s={s}, t={k + 1 - s}" + (" (unused)" if (s, k) == (1, 1) else ""), fontsize=7)
            axes[row, 0].text(-0.1, 0.5, f"{'MIS' if mis else 'no MIS'}\nk={k}", transform=axes[row, 0].transAxes,
                              ha="right", va="center", fontsize=8)
    fig.suptitle("BDPT's (s, t) strategies, Cornell box: alone (top, each a full estimate) and power-heuristic "
                 "weighted (bottom, rows sum to the image)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "12_pyramid.png", dpi=90)
    plt.close(fig)

    # ---- 3. deterministic parallel splatting ----
    a = render("cornell", integrator="bdpt", spp=4, width=psize, height=psize, seed=args.seed, threads=1,
               progress=False)
    b = render("cornell", integrator="bdpt", spp=4, width=psize, height=psize, seed=args.seed, threads=2,
               progress=False)
    print(f"§17 for BDPT: 1 thread {a.elapsed:.2f} s, 2 threads {b.elapsed:.2f} s ({a.elapsed / b.elapsed:.2f}x); "
          f"images bit-identical: {np.array_equal(a.image, b.image)}")
    assert np.array_equal(a.image, b.image), "BDPT's splats should be bit-identical at 1 and 2 threads"
    # the speed-up is printed only: it depends on the machine's load
    print(f"  wrote {out / '12_equal_time.png'} and {out / '12_pyramid.png'}")


if __name__ == "__main__":
    main()
