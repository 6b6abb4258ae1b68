"""Lecture §18, the closing table: "functionality / speed / simplicity, IMHO", measured.

The lecture rates five methods on three 0–10 scales:

    PT without shadow rays                    10 / 2 / 10
    PT + LT                                    8 / 8 / 8
    PPM alone                                 10 / 5 / 5
    PT + PPM for caustics                     10 / 8 / 5
    (PT + PM + FG + IC) + PPM for caustics    10 / 10 / 2

This script measures the three (the rules are in ``raylab.bench.lecture18``'s docstring) and
prints them beside the lecture's:

1. **Functionality**: every method on one small scene per light-transport effect — diffuse
   interreflection (Cornell box), glossy reflection of small lights (Veach's MIS scene),
   caustics seen directly, caustics seen in a mirror (SDS paths), light through a narrow gap,
   a point light — at two equal-time budgets; an effect is rendered when the error keeps
   falling with time, and missing when it stalls (a path class the method cannot sample, or
   a bias).
2. **Speed**: the equal-time relMSE on the three Mitsuba reference scenes, on a log scale.
3. **Simplicity**: the code lines of each method's own modules (the common core excluded),
   counted from the source, and the options it takes.

Then the rows where the lecture and the measurement disagree, with the reason the measurement
gives. Figures: ``18_summary.png`` (the three scales, lecture beside measured),
``18_summary_grid.png`` (every method × every effect at equal time),
``18_summary_error_vs_time.png`` and the table ``18_summary.md``.

Run: ``python lectures/18_summary.py [--fast | --full] [--out DIR] [--seed S]``. The default
measures the lecture's five methods and ``pt-mis`` at 1 s and 4 s per render on 64×64 images
(about 4 minutes on 2 cores with a warm Numba cache, plus about 8 minutes the first time, for
the three references raylab renders itself); ``--full`` runs ``raylab bench --suite lecture18``'s
plan — every radiance method at 2 s and 8 s with longer references (about 40 minutes, an hour
the first time; the README's table comes from it); ``--fast`` (the tests) takes about a minute.
"""
import pathlib

from raylab.lecture import lecture_args

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main(argv=None):
    args, out, plt = lecture_args("Lecture §18: the closing table, measured", argv, default_out=ROOT / "figures",
                                  extra=[("--full", dict(action="store_true",
                                                         help="every radiance method, 2 s / 8 s, long references "
                                                              "(about 40 minutes)")),
                                         ("--save", dict(metavar="FILE", help="also pickle the measurements here")),
                                         ("--load", dict(metavar="FILE", help="score and plot a --save'd run "
                                                                              "instead of rendering"))])
    import math
    import pickle

    from tqdm import tqdm

    from raylab.bench import lecture18 as L
    from raylab.bench.plots import write_outputs
    from raylab.bench.suite import SUITES, radiance_integrators, run_bench, suite_seconds

    suite = dict(SUITES["lecture18"])
    lecture_methods = [m for _, m, _ in L.LECTURE_ROWS]
    if args.full:
        methods, times, scale, refs = radiance_integrators(), suite["times"], suite["scale"], suite["refs"]
    else:
        methods = lecture_methods + ([] if args.fast else ["pt-mis"])
        times, scale = ((0.25, 1.0), 16) if args.fast else ((1.0, 4.0), 4)
        ref_time = 10.0 if args.fast else 120.0
        refs = {s: dict(spec, time=ref_time, full=False) for s, spec in suite["refs"].items()}
    scenes = [e.scene for e in L.EFFECTS]
    seconds = suite_seconds(dict(scenes=scenes, times=times, seeds=[args.seed]), len(methods))
    print(f"§18: {len(methods)} methods × {len(scenes)} effect scenes × budgets {list(times)} s = "
          f"{seconds / 60:.1f} min of rendering (plus compiling, and references the first time)", flush=True)
    if args.load:
        with open(args.load, "rb") as f:
            result = pickle.load(f)
        times = sorted({p["budget"] for p in result.points})
    else:
        bar = tqdm(total=seconds, desc="§18 suite", unit="s", dynamic_ncols=True, disable=args.fast)
        try:
            result = run_bench(scenes, methods, times=list(times), seeds=[args.seed], scale=scale, make_ref=True,
                               refs=refs, bar=bar, log=lambda *a: None, progress=False)
        finally:
            bar.close()
    if args.save:
        with open(args.save, "wb") as f:
            pickle.dump(result, f)
    if args.full:
        write_outputs(result, out, prefix="lecture18")
    sc, paths = L.report(result, out, prefix="18_summary", log=lambda *a: None)

    # ---- the table, beside the lecture's ----
    m = sc["methods"]
    print("\n§18: the lecture's ratings (functionality / speed / simplicity) and the measured ones")
    print(f"{'':56s} {'lecture':>12s} {'measured':>12s}   effects  relMSE     lines options")
    for row, name, rating in L.LECTURE_ROWS:
        r = m[name]
        meas = " / ".join("–" if not math.isfinite(v) else f"{v:.0f}"
                          for v in (r["functionality"], r["speed"], r["simplicity"]))
        print(f"{row + ' (' + name + ')':56s} {' / '.join(map(str, rating)):>12s} {meas:>12s}   "
              f"{len(r['renders'])}/{len(sc['effects'])}      {r['speed_relmse']:.2e} {r['lines']:6d} {r['options']:4d}")
    labels = {e.key: e.label for e in L.EFFECTS}
    print("\n§18: effects each method misses (its error stalls between the two budgets):")
    for name in sorted(m):
        print(f"  {name:14s} " + (", ".join(labels[e] for e in m[name]["misses"]) or "none"))
    notes = L.disagreements(sc)
    print("\n§18: where the measurement and the lecture disagree (3 points or more):")
    for n in notes or ["nowhere"]:
        print("  " + n)
    for p in paths:
        print(f"wrote {p}")

    # ---- the claims that hold at any budget, checked ----
    v = sc["verdicts"]
    point_img = result.images[("cornell-point", "pt-cosine", f"time={times[-1]:g}")]
    assert point_img.max() == 0.0, "PT without shadow rays never hits a point light: its image must be black"
    assert not v[("pt-cosine", "point")]["ok"], "PT without shadow rays cannot render a point light: its error must stall"
    lines = {name: m[name]["lines"] for name in lecture_methods}
    assert min(lines, key=lines.get) == "pt-cosine" and max(lines, key=lines.get) == "pm-fg-ic-ppm", lines
    checked = "PT without shadow rays misses the point light; it is the simplest and the combined method the " \
              "most complex of the five"
    if not args.fast:   # at 16×16 and 1 s the photon passes' fixed cost decides, not the estimator
        caustic_pt, caustic_ppm = v[("pt-cosine", "caustic")]["long"], v[("pt-ppm", "caustic")]["long"]
        assert caustic_ppm < caustic_pt, \
            f"PT + PPM must beat PT on the caustic at equal time ({caustic_ppm} vs {caustic_pt})"
        checked += "; PT + PPM beats PT on the caustic at equal time"
    print(f"§18 checks: {checked}")


if __name__ == "__main__":
    main()
