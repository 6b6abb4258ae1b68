"""The precision grid: the Cornell box at scales {1e-5, 1e-3, 1, 1e3} × offsets {0, 1e3, 1e5, 1e7}
rendered by every radiance method, each image mean over the unit box's (``raylab.bench.precision``).

    PYTHONPATH=. python benchmarks/bench_precision.py [--integrator NAME ...] [--size 32] [--spp 32]
        [--out figures/precision_grid.md]

Prints each cell as it is rendered and writes the tables (✗: off by more than 2 % and 5 se).
Needs ``../shared/scenes/cbox.xml``.
"""
import argparse
import pathlib
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--integrator", action="append", help="a method (repeatable); default: every radiance method")
    p.add_argument("--size", type=int, default=32)
    p.add_argument("--spp", type=int, default=32)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--out", default=str(ROOT / "figures" / "precision_grid.md"))
    args = p.parse_args(argv)

    from raylab.bench.precision import cbox_path, grid_markdown, precision_grid
    from raylab.bench.suite import radiance_integrators
    if cbox_path() is None:
        print("bench_precision: shared/scenes/cbox.xml not found", file=sys.stderr)
        return 2
    integrators = args.integrator or radiance_integrators()
    t0 = time.perf_counter()

    def show(integ, scale, offset, ratio, se):
        print(f"{integ:14s} scale {scale:<6g} offset {offset:<6g} ratio {ratio:.4f} ± {se:.4f}", flush=True)

    grid = precision_grid(integrators, size=args.size, spp=args.spp, seed=args.seed, progress=show)
    text = (f"# The precision grid\n\n`python benchmarks/bench_precision.py --size {args.size} --spp {args.spp} "
            f"--seed {args.seed}`: the Cornell box scaled and moved, each image mean over the unit box's at the "
            f"same seed ({time.perf_counter() - t0:.0f} s).\n\n" + grid_markdown(grid))
    pathlib.Path(args.out).write_text(text)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
