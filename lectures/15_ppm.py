"""Lecture §14 (continued), "Прогрессивные фотонные карты (PPM)" — numbered §15 in raylab's lecture map.

A photon map with a fixed k or radius stays biased however many photons are traced; progressive
photon mapping shrinks the gather radius as photons accumulate, so bias and noise both vanish.
The slides' claims, each measured on the caustic scene (a glass ball focusing a small lamp):

1. **"Image 1 / 10 / 100 / 1000"**: the same render after 1, 10, 100 and 1000 iterations of
   ``sppm`` (a new eye pass and a new photon pass each). The slides trace 2 M photons per pass;
   here a pass has one photon path per pixel (pbrt-v4's default, printed below) so that 1000
   iterations take about a minute.
2. **The two radius rules.** Hachisuka's local statistics r²ᵢ₊₁/r²ᵢ = (Nᵢ + αMᵢ)/(Nᵢ + Mᵢ)
   (``radius="local"``) against Knaus & Zwicker's sequence without local statistics
   r²ᵢ₊₁/r²ᵢ = (i + α)/(i + 1) (``radius="global"``): relMSE against Mitsuba's reference as the
   iterations grow, on log-log axes with the fitted slope, and the effect of α (0.3, 2/3, 0.9) on
   the global rule (Knaus & Zwicker: variance falls as i^-α, squared bias as i^-2(1-α), so α = 2/3
   balances them at MSE ∝ i^-2/3). The per-pixel radius map of the local rule shows where it
   shrank fastest: where photons are dense (the caustic, the lit floor).
3. **PT + PPM for caustics** (``pt-ppm``: path tracing for everything but the caustic paths,
   which come from a caustic-only progressive photon map) against ``pt-mis`` and ``sppm`` at
   equal time, with relMSE on the whole image and on the caustic.

Asserted (every mode): with the iterations, sppm's median radius shrinks and its relMSE falls (on
the image and on the caustic), and every relMSE curve of claim 2 falls (ends and fitted slope);
α = 0.3 converges more slowly than 2/3; the global rule's radius is r0·√∏(i + α)/(i + 1) in every
pixel, the local rule's never exceeds r0 and is smallest in the caustic. Printed only: which of
local/global and α = 2/3/0.9 is lower at these few iterations, and the equal-time ranking of
claim 3. That ranking used to be asserted: PT + PPM beat path tracing 4.2–7.0× on the image and
5.6–8.8× on the caustic (seeds 1–5, ``--fast``) while ``pt-mis`` traced 1.5 M samples/s here.
Since pt-mis passes the scene by value once per pixel rather than once per sample (README,
"Compile time"), it traces 5.4 M samples/s, pt-ppm went from 437 to 761 iterations in 1.5 s, and
on this scene, whose area light path tracing reaches through the glass, pt-mis now has the
lower error at 1.5 s (relMSE 0.0048 against 0.0093; on the caustic 0.040 against 0.055, seed 1).
The slide's point stands for caustics path tracing cannot sample (a point light seen through
glass); this scene no longer shows it at equal time.

Run: ``python lectures/15_ppm.py [--fast] [--out DIR] [--seed S]`` (about 2.5 minutes on 2 cores
after the Numba cache is warm; ``--fast`` about 15 s). The equal-time comparison of claim 3 counts
iterations per second, so on a shared machine its ratios move with the load (printed with the
iterations each method got). Writes ``15_iterations.png``,
``15_radius_rules.png`` and ``15_equal_time.png``.
"""
import math
import pathlib

import numpy as np

from raylab.lecture import lecture_args

ROOT = pathlib.Path(__file__).resolve().parents[1]


def caustic_box(cam, size):
    """Pixel slices of a box around the caustic of the caustic scene's ball (lamp → ball centre → floor)."""
    from raylab.camera import project
    c, s = np.array([-1.0, 2.2, -1.0]), np.array([0.0, 0.5, 0.0])
    focus = s + (s - c) * (s[1] / (c[1] - s[1]))
    _, fx, fy = project(cam, tuple(focus))
    h = max(size // 10, 3)
    return slice(int(fy) - h, int(fy) + h), slice(int(fx) - h, int(fx) + h)


def _image_row(axes, panels, ref, cs, ev, box):
    """Images on the top row (with their relMSE), the caustic crop ``cs`` below each."""
    import matplotlib.pyplot as plt

    from raylab.bench.metrics import relmse
    from raylab.image import tonemap_srgb
    for j, (t, img) in enumerate(panels):
        e = f"\nrelMSE {relmse(img, ref):.4f}" if ref is not None and img is not ref else ""
        axes[0, j].imshow(tonemap_srgb(img))
        if box:
            axes[0, j].add_patch(plt.Rectangle((cs[1].start - 0.5, cs[0].start - 0.5), cs[1].stop - cs[1].start,
                                               cs[0].stop - cs[0].start, fill=False, color="tab:red", lw=1))
        axes[0, j].set_title(t + e, fontsize=9)
        axes[1, j].imshow(tonemap_srgb(img[cs], ev), interpolation="nearest")
        axes[1, j].set_title(f"the caustic ({'red box, ' if box else ''}{ev:+.1f} EV)", fontsize=8)


def main(argv=None):
    args, out, plt = lecture_args("Lecture §15: progressive photon mapping", argv, default_out=ROOT / "figures")

    from raylab.bench.metrics import relmse
    from raylab.bench.references import find_shared_reference
    from raylab.image import tonemap_srgb
    from raylab.integrators.photon import scene_radius
    from raylab.render import render
    from raylab.scene import load
    from raylab.testing.stats import loglog_slope

    fast = args.fast
    ref_full = find_shared_reference("caustic")

    def reference(size):
        return None if ref_full is None else ref_full.at_resolution(size, size).image

    # ---- 1. Image 1 / 10 / 100 / 1000 ----
    size = 64 if fast else 128
    steps = (1, 4, 16, 64) if fast else (1, 10, 100, 1000)
    photons = size * size
    scene = load("caustic", width=size, height=size)
    ref = reference(size)
    cs = caustic_box(scene.camera, size)
    print(f"§15 claim 1: sppm on the caustic scene {size}x{size}, {photons} photon paths per iteration (the slide: "
          f"2 000 000), iterations {', '.join(map(str, steps))}")
    lum = np.array([0.2126, 0.7152, 0.0722])
    ev = -math.log2(max(float(((ref if ref is not None else np.ones((size, size, 3)))[cs] @ lum).max()), 1e-6))
    seq = {}
    for n in steps:
        r = render(scene, integrator="sppm", spp=n, seed=args.seed, progress=False, photons=photons)
        seq[n] = r
        err = ""
        if ref is not None:
            err = f"; relMSE {relmse(r.image, ref):.4f}, on the caustic {relmse(r.image[cs], ref[cs]):.4f}"
        rad = r.extras["radius"]
        print(f"  {n:5d} iterations ({n * photons / 1e6:7.3f} M photons) in {r.elapsed:6.1f} s, median radius "
              f"{np.median(rad):.5f}{err}")
    # fixed iteration counts, so independent of the load: over seeds 1-3 every step cut the relMSE at least
    # 2.2x (whole image and caustic) and the median radius at least 1.14x
    med = [float(np.median(seq[n].extras["radius"])) for n in steps]
    assert all(a > b for a, b in zip(med, med[1:])), f"the radius should shrink with the iterations ({med})"
    if ref is not None:
        for where, sl in (("the image", (slice(None), slice(None))), ("the caustic", cs)):
            es = [relmse(seq[n].image[sl], ref[sl]) for n in steps]
            assert all(a > b for a, b in zip(es, es[1:])), f"sppm's relMSE on {where} should fall ({es})"
    fig, axes = plt.subplots(2, len(steps) + 1, figsize=(3.0 * (len(steps) + 1), 6.2))
    for ax in axes.ravel():
        ax.axis("off")
    panels = [(f"Image {n}", seq[n].image) for n in steps] + ([("Mitsuba 3 reference", ref)] if ref is not None else [])
    _image_row(axes, panels, ref, cs, ev, box=True)
    fig.suptitle(f"SPPM, {photons} photons per iteration: the radius shrinks, the caustic sharpens and the noise "
                 f"fades", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "15_iterations.png", dpi=100)
    plt.close(fig)

    # ---- 2. the radius rules and alpha ----
    csize = 32 if fast else 64
    counts = (1, 2, 4, 8, 16) if fast else (1, 2, 4, 8, 16, 32, 64, 128, 256)
    fit = 1 if fast else 3                          # the fit starts at counts[fit] iterations
    cref = reference(csize)
    curves = {}
    variants = (("local", 2 / 3), ("global", 2 / 3), ("global", 0.3), ("global", 0.9))
    print(f"§15 claim 2: relMSE vs iterations, sppm {csize}x{csize}, {csize * csize} photon paths per iteration, "
          f"iterations {', '.join(map(str, counts))}")
    last = None
    final = {}
    for rule, alpha in variants:
        errs = []
        for n in counts:
            r = render("caustic", integrator="sppm", spp=n, width=csize, height=csize, seed=args.seed, progress=False,
                       photons=csize * csize, radius=rule, alpha=alpha)
            final[rule, alpha] = r
            if cref is not None:
                errs.append(relmse(r.image, cref))
            if (rule, alpha) == ("local", 2 / 3):
                last = r
        if cref is not None:
            curves[rule, alpha] = errs
            slope = loglog_slope(counts[fit:], errs[fit:])
            print(f"  radius={rule:6s} alpha={alpha:.3f}: relMSE " + ", ".join(f"{e:.4f}" for e in errs)
                  + f"; fitted slope (from {counts[fit]} iterations) {slope:+.2f}")
            # the curve is noisy point to point (seeds 2 and 4: the local rule rose from 8 to 16 iterations),
            # so its ends and its slope: the last relMSE was at most 0.46x the first over seeds 1-15 (alpha 0.3
            # the slowest), the slopes -0.31 to -0.94 over seeds 1-5
            assert errs[-1] < 0.8 * errs[0] and slope < 0, \
                f"radius={rule}, alpha={alpha:.2f}: the relMSE should fall with the iterations ({errs})"
    if cref is not None:
        e = {v: curves[v][-1] for v in curves}
        print(f"  after {counts[-1]} iterations: local / global relMSE {e['local', 2 / 3] / e['global', 2 / 3]:.2f}; "
              f"global alpha 0.3 / 2/3 {e['global', 0.3] / e['global', 2 / 3]:.2f}, 0.9 / 2/3 "
              f"{e['global', 0.9] / e['global', 2 / 3]:.2f} (Knaus-Zwicker's asymptotic slope is -2/3 at "
              f"alpha = 2/3, -alpha below it and -2(1-alpha) above)")
        # the same photons for every alpha (the same seed): alpha = 0.3 shrinks the radius too fast (its
        # variance falls only as i^-0.3), 1.36x to 2.48x the error of 2/3 over seeds 1-15. Which of 2/3 and 0.9, local and global is lower after
        # 16 iterations is printed only: the asymptotic order is not reached at --fast's counts
        assert e["global", 0.3] > e["global", 2 / 3], "alpha = 0.3 should converge more slowly than 2/3"
    for (rule, alpha), r in final.items():       # the radius sequence itself, exact up to float rounding
        r0c = 0.01 * scene_radius(load("caustic").arrays)
        rc = r.extras["radius"]
        if rule == "global":
            want = r0c * math.sqrt(np.prod([(i + alpha) / (i + 1) for i in range(1, counts[-1] + 1)]))
            assert np.allclose(rc, want, rtol=1e-9), \
                f"global rule, alpha={alpha:.2f}: r should be r0·sqrt(prod (i + α)/(i + 1)) in every pixel"
        else:
            assert rc.max() <= r0c * (1 + 1e-9), "the local rule should never grow the radius"
    rad = seq[steps[-1]].extras["radius"]
    r0 = 0.01 * scene_radius(scene.arrays)        # sppm's initial radius (relative 0.01)
    k = np.prod([(i + 2 / 3) / (i + 1) for i in range(1, steps[-1] + 1)])   # the radius after the last update
    iy, ix = np.unravel_index(np.argmin(rad), rad.shape)
    inside = cs[0].start <= iy < cs[0].stop and cs[1].start <= ix < cs[1].stop
    box = np.zeros(rad.shape, bool)
    box[cs] = True
    print(f"  local rule, radius map after {steps[-1]} iterations ({size}x{size}): min {rad.min() / r0:.3f}, median "
          f"{np.median(rad) / r0:.3f}, max {rad.max() / r0:.3f} of r0 = {r0:.4f} (the global rule: "
          f"{math.sqrt(k):.3f} r0 in every pixel); median in the caustic box {np.median(rad[cs]) / r0:.3f} r0, "
          f"the smallest radius at pixel ({iy}, {ix}), {'inside' if inside else 'outside'} the caustic box "
          f"(the smallest outside it {rad[~box].min() / r0:.3f} r0)")
    assert rad.max() <= r0 * (1 + 1e-9), "the local rule should never grow the radius"
    assert inside, "the local rule should shrink the radius fastest where photons are densest: the caustic"
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.0))
    if cref is not None:
        ax = axes[0]
        for (rule, alpha), errs in curves.items():
            ls = "-" if rule == "local" else "--"
            ax.loglog(counts, errs, ls, marker="o", ms=3,
                      label=f"{rule}, α={alpha:.2f} (slope {loglog_slope(counts[fit:], errs[fit:]):+.2f})")
        n = np.array(counts, float)
        ax.loglog(n, curves["global", 2 / 3][fit] * (n / counts[fit]) ** (-2 / 3), ":", color="0.5", label="∝ i^-2/3")
        ax.set_xlabel("iterations")
        ax.set_ylabel("relMSE vs Mitsuba reference")
        ax.legend(fontsize=7)
        ax.set_title(f"sppm {csize}x{csize}, caustic scene", fontsize=9)
    else:
        axes[0].axis("off")
    im = axes[1].imshow(rad / r0, cmap="viridis")
    fig.colorbar(im, ax=axes[1], fraction=0.046)
    axes[1].add_patch(plt.Rectangle((cs[1].start - 0.5, cs[0].start - 0.5), cs[1].stop - cs[1].start,
                                    cs[0].stop - cs[0].start, fill=False, color="tab:red", lw=1))
    axes[1].set_title(f"local rule: radius / r0 after {steps[-1]} iterations\n(red: the caustic)", fontsize=9)
    axes[1].axis("off")
    axes[2].imshow(tonemap_srgb(last.image))
    axes[2].set_title(f"local rule, {counts[-1]} iterations, {csize}x{csize}", fontsize=9)
    axes[2].axis("off")
    fig.tight_layout()
    fig.savefig(out / "15_radius_rules.png", dpi=100)
    plt.close(fig)

    # ---- 3. PT + PPM for caustics, equal time ----
    budget = 1.5 if fast else 8.0
    methods = (("pt-mis", "path tracing (PT + MIS)"), ("sppm", "SPPM"), ("pt-ppm", "PT + PPM for caustics"))
    print(f"§15 claim 3: equal time on the caustic scene {size}x{size}, {budget:g} s per method")
    runs = {}
    for name, label in methods:
        r = render(scene, integrator=name, time=budget, seed=args.seed, progress=False)
        runs[name] = r
        err = ""
        if ref is not None:
            err = f": relMSE {relmse(r.image, ref):.4f}, on the caustic {relmse(r.image[cs], ref[cs]):.4f}"
        print(f"  {label:24s} {r.spp.min():5d} spp/iterations{err}")
    if ref is not None:
        e = {n: relmse(runs[n].image, ref) for n, _ in methods}
        ec = {n: relmse(runs[n].image[cs], ref[cs]) for n, _ in methods}
        print(f"  relMSE ratios: pt-mis / pt-ppm {e['pt-mis'] / e['pt-ppm']:.2f} (caustic {ec['pt-mis'] / ec['pt-ppm']:.2f}), "
              f"sppm / pt-ppm {e['sppm'] / e['pt-ppm']:.2f} (caustic {ec['sppm'] / ec['pt-ppm']:.2f})")
        best = min(e, key=e.get)
        best_c = min(ec, key=ec.get)
        print(f"  lowest relMSE on the whole image: {best}; on the caustic: {best_c}")
        # printed only: the ranking moved when pt-mis got 3.6x faster on this scene (module docstring)
    fig, axes = plt.subplots(2, len(methods) + 1, figsize=(3.0 * (len(methods) + 1), 6.2))
    for ax in axes.ravel():
        ax.axis("off")
    panels = [(label, runs[n].image) for n, label in methods] + ([("Mitsuba 3 reference", ref)] if ref is not None
                                                                  else [])
    _image_row(axes, panels, ref, cs, ev, box=False)
    fig.suptitle(f"Equal time ({budget:g} s each): PT + PPM keeps the path tracer's image and takes the caustic from "
                 f"the photons", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "15_equal_time.png", dpi=100)
    plt.close(fig)
    print(f"  wrote {out / '15_iterations.png'}, {out / '15_radius_rules.png'} and {out / '15_equal_time.png'}")


if __name__ == "__main__":
    main()
