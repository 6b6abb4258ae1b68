"""``raylab bench``: the command-line face of :mod:`raylab.bench`."""
import pathlib
import sys

from raylab._argtypes import OneLineParser, positive_float, positive_int
from raylab.bench.suite import SUITES


def add_parser(subparsers):
    """Register ``bench`` on the main CLI's subparsers; the handler is ``args.func(args)``."""
    p = subparsers.add_parser(
        "bench", help="error against time for integrators × scenes × budgets, with plots",
        description="Render scenes with several integrators at several budgets, measure error against "
                    "a reference (RMSE, relMSE, the render's own σ) and write CSV/JSON, an efficiency "
                    "table and plots. Suites: " + ", ".join(f"{k} ({', '.join(v['scenes'])})" for k, v in SUITES.items()))
    p.add_argument("--suite", choices=sorted(SUITES), default="default", help="preset scenes and budgets")
    p.add_argument("--scene", action="append", help="built-in name or Mitsuba XML (repeatable; overrides the suite)")
    p.add_argument("--integrator", action="append", help="integrator name (repeatable; default: every unbiased one)")
    p.add_argument("--spp", type=positive_int, action="append", help="a samples-per-pixel budget (repeatable)")
    p.add_argument("--time", type=positive_float, action="append", help="a time budget in seconds (repeatable)")
    p.add_argument("--seeds", type=positive_int, help="number of seeds per point (spread reported)")
    p.add_argument("--scale", type=positive_int,
                   help="render at film size / SCALE (compared with the block-mean reference)")
    p.add_argument("--reference", help="reference image (EXR/PFM/NPY) instead of the automatic shared/refs lookup")
    p.add_argument("--reference-se", help="standard-error image of --reference")
    p.add_argument("--make-reference", action="store_true", help="render and cache a long reference when none is found")
    p.add_argument("--reference-spp", type=positive_int, help="spp of a --make-reference render (default 4096)")
    p.add_argument("--sampler", default="independent", help="sample generator: independent, stratified, halton, sobol")
    p.add_argument("--threads", type=positive_int, help="Numba threads")
    p.add_argument("--mitsuba", action="store_true", help="also run Mitsuba 3 (if installed) at the same spp: llvm_ad_rgb when LLVM 19 is "
                   "found, else scalar_rgb, or $RAYLAB_MITSUBA_VARIANT; the log says which")
    p.add_argument("--out", default="figures", help="output folder for CSV/JSON/tables/plots (default figures/)")
    p.add_argument("--prefix", default="bench", help="file name prefix of the outputs")
    p.add_argument("--dask", metavar="ADDRESS", help="run every (scene, integrator, budget, seed) as a task on this Dask "
                   "scheduler (needs 'distributed'); references are made locally first")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=run)
    return p


def add_accel_parser(subparsers):
    """Register ``bench-accel``: BVH build and ray throughput; its options are those of
    ``raylab.bench.accel.main`` (``raylab bench-accel --help``), passed through unparsed."""
    p = subparsers.add_parser("bench-accel", add_help=False, prefix_chars="\0",
                              help="BVH build rate and closest-hit Mrays/s against mesh size (--help for options)")
    p.add_argument("args", nargs="*")
    p.set_defaults(func=run_accel)
    return p


def _run_main(main, argv):
    """Run a benchmark's own ``main(argv)``; its argparse exit (``--help``, a bad option: one line
    already printed) becomes the return status instead of a SystemExit."""
    try:
        main(argv)
    except SystemExit as e:
        sys.stdout.flush()
        return e.code if isinstance(e.code, int) else (0 if e.code is None else 2)
    return 0


def run_accel(args):
    from raylab.bench.accel import main as accel_main
    return _run_main(accel_main, args.args)


def add_knn_parser(subparsers):
    """Register ``bench-knn``: photon kd-tree build, k-NN and layout gather speed against cKDTree;
    its options are those of ``raylab.bench.knn.main`` (``raylab bench-knn --help``), passed through."""
    p = subparsers.add_parser("bench-knn", add_help=False, prefix_chars="\0",
                              help="photon kd-tree build and k-NN queries/s against scipy's cKDTree (--help for options)")
    p.add_argument("args", nargs="*")
    p.set_defaults(func=run_knn)
    return p


def run_knn(args):
    from raylab.bench.knn import main as knn_main
    return _run_main(knn_main, args.args)


def add_ic_parser(subparsers):
    """Register ``bench-ic``: irradiance-cache lookups (octree against brute force) and the time
    each method needs to reach a relMSE; options of ``raylab.bench.irradiance.main``, passed through."""
    p = subparsers.add_parser("bench-ic", add_help=False, prefix_chars="\0",
                              help="irradiance cache: octree lookups/s and time to a relMSE against pt-mis "
                                   "(--help for options)")
    p.add_argument("args", nargs="*")
    p.set_defaults(func=run_ic)
    return p


def run_ic(args):
    from raylab.bench.irradiance import main as ic_main
    return _run_main(ic_main, args.args)


def run(args):
    from raylab.bench.plots import efficiency_table, write_outputs
    from raylab.bench.suite import radiance_integrators, run_bench, suite_seconds
    suite = dict(SUITES[args.suite])
    spp = args.spp if args.spp or args.time else suite["spp"]
    times = args.time if args.spp or args.time else suite["times"]
    seeds = list(range(args.seeds)) if args.seeds else suite["seeds"]
    scenes = args.scene or suite["scenes"]
    integrators = args.integrator or suite["integrators"]
    if integrators == "radiance":
        integrators = radiance_integrators()
    bar = None
    if times and integrators and not isinstance(integrators, str):
        seconds = suite_seconds(dict(scenes=scenes, times=times, seeds=seeds), len(integrators))
        if not args.quiet:
            print(f"[bench] suite {args.suite}: {len(scenes)} scenes × {len(integrators)} integrators × "
                  f"{len(times)} budgets × {len(seeds)} seeds = {seconds / 60:.0f} min of rendering, plus "
                  f"compiling and any reference not yet cached", flush=True)
            from tqdm import tqdm
            bar = tqdm(total=seconds, desc=f"suite {args.suite}", unit="s", file=sys.stderr, dynamic_ncols=True)
    try:
        result = run_bench(
            scenes=scenes, integrators=integrators, spp=spp, times=times, seeds=seeds,
            scale=args.scale or suite["scale"], reference=args.reference, reference_se=args.reference_se,
            make_ref=args.make_reference or suite.get("make_ref", False) or bool(suite.get("refs")),
            ref_spp=args.reference_spp, ref_time=None if args.reference_spp else suite.get("ref_time"),
            ref_integrator=suite.get("ref_integrator", "pt-mis"), refs=suite.get("refs"), sampler=args.sampler,
            threads=args.threads, mitsuba=args.mitsuba, progress=False, bar=bar, dask=args.dask,
            log=(lambda *a: None) if args.quiet or bar is not None else print)
    finally:
        if bar is not None:
            bar.close()
    out = pathlib.Path(args.out)
    paths = write_outputs(result, out, prefix=args.prefix)
    print(efficiency_table(result))
    if suite.get("report") == "lecture18":
        from raylab.bench.lecture18 import report
        paths += report(result, out, prefix=f"{args.prefix}_lecture18")[1]
    for p in paths:
        print(f"wrote {p}")
    return 0


def main(argv=None):
    parser = OneLineParser(prog="raylab-bench")
    sub = parser.add_subparsers(dest="command", required=True)
    add_parser(sub)
    args = parser.parse_args(["bench", *(argv or [])])
    return args.func(args)
