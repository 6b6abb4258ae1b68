"""Lecture §16, "Кэш освещённости" (irradiance cache) and the lecture's combined method.

Indirect diffuse light changes slowly across a surface, so Ward's irradiance cache computes it
at a few points and interpolates (Algorithm 5 of the slide: use the records valid at p, else
sample the hemisphere, compute E and its gradients, store a record). The slides' claims, each
shown on the Cornell box or the caustic scene against Mitsuba 3's references:

1. **Record placement**: the records ``ic`` made, as dots over the image: sparse on open walls,
   dense in the corners and along the boxes' edges, where the harmonic mean distance R of the
   record's rays is small (Ward's weight wᵢ = 1/(‖p − pᵢ‖/Rᵢ + √(1 − n·nᵢ)) falls off faster).
2. **The accuracy a**: a = 0.4, 0.2, 0.1 — fewer records and blotches at large a; the error
   falls as a shrinks (and as the rays per record grow).
3. **Gradients** (Ward & Heckbert 1992): the same records interpolated with and without the
   rotational and translational gradients; the error with them is lower.
4. **Final gathering** (``ic-fg``): records whose rays read a global photon map at their first
   hit instead of tracing a path each — the same cache at a fraction of the rays.
5. **"(PT + PM + FG + IC) + PPM for caustics"** (``pm-fg-ic-ppm``) against path tracing
   (``pt-mis``) at equal time on the caustic scene.

Asserted (every mode): fewer records than pixels, and denser where R is small (the rank correlation
of R and the distance to the nearest other record); a smaller a makes more records and a = 0.4 has
the largest error; gradients lower the error at a = 0.4 and 0.2 (the same records); ic-fg computes
its records with under half the rays at about ic's error. Printed only: a = 0.2 against 0.1 and
the gradients at a = 0.1 (differences of 1-2%), and claim 5, the combined method against path
tracing at equal time (it wins, but by 1.5x to 3.3x in --fast runs: too close for a timing-dependent
check on a shared machine).

Run: ``python lectures/16_irradiance_cache.py [--fast] [--out DIR] [--seed S]`` (about 3 minutes
on 2 cores once the Numba cache is warm, 10 with other jobs running; ``--fast`` about 30 s). Writes
``16_records.png``, ``16_accuracy.png`` and ``16_equal_time.png``.
"""
import pathlib

import numpy as np

from raylab.lecture import lecture_args

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main(argv=None):
    args, out, plt = lecture_args("Lecture §16: irradiance cache, final gathering, the combined method", argv,
                                  default_out=ROOT / "figures")

    from raylab.bench.metrics import relmse
    from raylab.bench.references import find_shared_reference
    from raylab.camera import project
    from raylab.image import tonemap_srgb
    from raylab.render import render
    from raylab.scene import load

    fast = args.fast
    size = 64 if fast else 128
    spp = 16 if fast else 64

    def reference(name):
        ref = find_shared_reference(name)
        return None if ref is None else ref.at_resolution(size, size).image

    def err(img, ref):
        return f"relMSE {relmse(img, ref):.2e}" if ref is not None else ""

    cbox = load("cornell", width=size, height=size)
    ref = reference("cornell")

    # ---- 1. record placement ----
    r1 = render(cbox, integrator="ic", spp=spp, seed=args.seed, progress=False, a=0.15)
    rec = r1.extras["cache"]
    pts = np.array([project(cbox.camera, tuple(p))[1:] for p in rec["p"]])
    R = rec["R"]
    print(f"§16 claim 1: ic on the Cornell box {size}x{size}, {spp} iterations: {r1.extras['records']} records "
          f"({r1.extras['candidates']} candidates computed, {r1.extras['record_rays'] / 1e6:.1f} M rays for them); "
          f"R from {R.min():.3f} to {R.max():.3f} (median {np.median(R):.3f}) — {err(r1.image, ref)}")
    # dense where R is small: the distance from each record to its nearest other record grows with R
    from scipy.spatial import cKDTree
    spacing = cKDTree(np.asarray(rec["p"])).query(np.asarray(rec["p"]), k=2)[0][:, 1]
    rank = np.corrcoef(np.argsort(np.argsort(R)), np.argsort(np.argsort(spacing)))[0, 1]
    print(f"  {r1.extras['records']} records for {size * size} pixels; rank correlation of R and the distance to the "
          f"nearest other record {rank:+.2f} (records are dense where R is small)")
    # seeds 1-6 (--fast): 1380-1395 records for 4096 pixels, rank correlation +0.75 to +0.77
    assert r1.extras["records"] < size * size, "the irradiance cache should need fewer records than pixels"
    assert rank > 0.4, f"records should be dense where R is small (rank correlation {rank:.2f})"
    fig, axes = plt.subplots(1, 2, figsize=(10, 5))
    axes[0].imshow(tonemap_srgb(r1.image))
    axes[0].set_title(f"ic, a = 0.15, {spp} iterations\n{err(r1.image, ref)}", fontsize=9)
    axes[1].imshow(tonemap_srgb(r1.image) * 0.35)
    sc = axes[1].scatter(pts[:, 0] - 0.5, pts[:, 1] - 0.5, c=np.log10(R), s=4, cmap="plasma")
    fig.colorbar(sc, ax=axes[1], fraction=0.046, label="log10 R (harmonic mean distance)")
    axes[1].set_title(f"{len(R)} records: dense in corners and along edges (small R)", fontsize=9)
    for ax in axes:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(out / "16_records.png", dpi=100)
    plt.close(fig)

    # ---- 2. accuracy a, 3. gradients, 4. final gathering ----
    rows = []
    for a in (0.4, 0.2, 0.1):
        for grad in (True, False):
            r = render(cbox, integrator="ic", spp=spp, seed=args.seed, progress=False, a=a, gradients=grad)
            rows.append((f"ic a={a} {'with' if grad else 'without'} gradients", a, grad, r))
    r_fg = render(cbox, integrator="ic-fg", spp=spp, seed=args.seed, progress=False, a=0.2,
                  photons=50_000 if fast else 200_000)
    rows.append(("ic-fg a=0.2 (final gathering)", 0.2, True, r_fg))
    print("§16 claims 2-4: the accuracy a, gradients and final gathering (same records with and without gradients)")
    for label, a, grad, r in rows:
        print(f"  {label:34s} {r.extras['records']:5d} records, {r.extras['record_rays'] / 1e6:6.2f} M rays for "
              f"them, {r.elapsed:5.1f} s; {err(r.image, ref)}")
    if ref is not None:
        e = {(a, g): relmse(r.image, ref) for _, a, g, r in rows[:-1]}
        print("  relMSE without / with gradients: " + ", ".join(f"a={a}: {e[a, False] / e[a, True]:.2f}"
                                                               for a in (0.4, 0.2, 0.1)))
        print(f"  ic-fg / ic (a = 0.2): relMSE {relmse(r_fg.image, ref) / e[0.2, True]:.2f}, rays for the records "
              f"{r_fg.extras['record_rays'] / rows[2][3].extras['record_rays']:.2f}")
        # the same seed, so the same paths: the comparisons are paired and vary little between seeds. Over seeds
        # 1-6 (--fast): relMSE a=0.4 / a=0.1 1.08-1.15 with gradients, 1.28-1.49 without (a=0.2 / a=0.1 only
        # 1.01-1.02: printed only); without / with gradients 1.14-1.30 at a=0.4, 1.02-1.035 at a=0.2 (at a=0.1,
        # 1.00-1.01, the records are so dense that the gradients hardly matter: printed only); ic-fg / ic 0.98-1.00
        for g in (True, False):
            assert e[0.4, g] > max(e[0.2, g], e[0.1, g]), \
                f"the error should fall as a shrinks ({'with' if g else 'without'} gradients)"
        for a in (0.4, 0.2):
            assert e[a, False] > e[a, True], f"gradients should lower the error (a = {a})"
        assert relmse(r_fg.image, ref) < 1.25 * e[0.2, True], "final gathering should give the same cache's quality"
    recs = [r.extras["records"] for _, a, g, r in rows[:-1] if g]
    assert recs[0] < recs[1] < recs[2], f"a smaller a should make more records ({recs})"
    # 0.15-0.16 over seeds 1-3
    assert r_fg.extras["record_rays"] < 0.5 * rows[2][3].extras["record_rays"], \
        "final gathering should compute the records with a fraction of the rays"
    fig, axes = plt.subplots(2, 4, figsize=(13, 6.8))
    shown = [rows[0], rows[1], rows[4], rows[6]]
    for j, (label, a, grad, r) in enumerate(shown):
        axes[0, j].imshow(tonemap_srgb(r.image))
        axes[0, j].set_title(f"{label}\n{r.extras['records']} records, {err(r.image, ref)}", fontsize=8)
        if ref is not None:
            d = np.abs(r.image - ref).mean(axis=2) / (ref.mean(axis=2) + 0.05)
            im = axes[1, j].imshow(d, cmap="magma", vmin=0.0, vmax=0.3)
            fig.colorbar(im, ax=axes[1, j], fraction=0.046, label="|error| / (ref + 0.05)")
            axes[1, j].set_title("error map: blotches, not noise", fontsize=8)
    for ax in axes.ravel():
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(out / "16_accuracy.png", dpi=100)
    plt.close(fig)

    # ---- 5. the combined method against path tracing at equal time ----
    budget = 3.0 if fast else 20.0
    caustic = load("caustic", width=size, height=size)
    cref = None if find_shared_reference("caustic") is None else \
        find_shared_reference("caustic").at_resolution(size, size).image
    print(f"§16 claim 5: equal time on the caustic scene {size}x{size}, {budget:g} s per method")
    runs = {}
    for name, label in (("pt-mis", "path tracing (PT + MIS)"), ("pm-fg-ic-ppm", "(PT + PM + FG + IC) + PPM")):
        runs[name] = render(caustic, integrator=name, time=budget, seed=args.seed, progress=False)
        print(f"  {label:28s} {runs[name].spp.min():5d} spp/iterations, {err(runs[name].image, cref)}")
    if cref is not None:
        ratio = relmse(runs["pt-mis"].image, cref) / relmse(runs["pm-fg-ic-ppm"].image, cref)
        print(f"  relMSE pt-mis / pm-fg-ic-ppm at equal time: {ratio:.2f}")
        # printed only: 1.45x to 3.3x over two runs each of seeds 1-3 (--fast), too small a margin for an equal-time check on a
        # loaded machine (the combined method gets ~36 iterations in 3 s, its photon passes a fixed cost each)
    fig, axes = plt.subplots(1, 3, figsize=(12, 4.3))
    panels = [("path tracing", runs["pt-mis"].image), ("(PT + PM + FG + IC) + PPM", runs["pm-fg-ic-ppm"].image)]
    if cref is not None:
        panels.append(("Mitsuba 3 reference", cref))
    for ax, (t, img) in zip(axes, panels):
        ax.imshow(tonemap_srgb(img))
        ax.set_title(t + (f"\n{err(img, cref)}" if cref is not None and img is not cref else ""), fontsize=9)
    for ax in axes:
        ax.axis("off")
    fig.suptitle(f"equal time, {budget:g} s each", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "16_equal_time.png", dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    main()
