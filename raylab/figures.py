"""Rebuild the committed lecture figures: ``python -m raylab.figures``.

Runs every ``lectures/NN_*.py`` of this checkout with its default (full) settings and a fixed
seed, one script at a time, writing into ``figures/``; prints each script's time and the total.
The scripts assert the claims they print, so a rebuild that finishes has also checked them.

    python -m raylab.figures                  # every lecture, seed 0, into figures/
    python -m raylab.figures 01 08 10         # only these lectures
    python -m raylab.figures --fast --out /tmp/figs   # the quick mode of tests/test_lectures.py

The ``figures/bench_*`` files come from the benchmark suite instead (``raylab bench``, see the
README's "Measured" section). Needs a source checkout: the lecture scripts are not installed with
the package.
"""
import argparse
import os
import pathlib
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]

# Scripts whose committed figures come from a longer run than their default: lecture 18's table
# in the README is its --full run (every method, about 40 minutes).
COMMITTED_ARGS = {"18": ["--full"]}


def lecture_scripts(root=ROOT):
    """The ``lectures/NN_*.py`` scripts of the checkout at ``root``, in order."""
    return sorted((pathlib.Path(root) / "lectures").glob("[0-9][0-9]_*.py"))


def run(only=(), out=None, seed=0, fast=False, root=ROOT, stream=sys.stdout):
    """Run the selected lecture scripts; returns ``[(script name, seconds, return code)]``."""
    scripts = lecture_scripts(root)
    if not scripts:
        raise SystemExit(f"no lecture scripts under {root / 'lectures'} (raylab.figures needs a source checkout)")
    if only:
        wanted = {str(k).zfill(2) for k in only}
        unknown = wanted - {p.name[:2] for p in scripts}
        if unknown:
            raise SystemExit(f"no lecture script numbered {', '.join(sorted(unknown))}")
        scripts = [p for p in scripts if p.name[:2] in wanted]
    out = pathlib.Path(out) if out is not None else pathlib.Path(root) / "figures"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(root), os.environ.get("PYTHONPATH")])))
    results = []
    t_all = time.perf_counter()
    for p in scripts:
        cmd = [sys.executable, str(p), "--out", str(out), "--seed", str(seed)] + \
            (["--fast"] if fast else COMMITTED_ARGS.get(p.name[:2], []))
        print(f"==> {p.name}", file=stream, flush=True)
        t0 = time.perf_counter()
        rc = subprocess.call(cmd, cwd=root, env=env)
        dt = time.perf_counter() - t0
        results.append((p.name, dt, rc))
        print(f"<== {p.name}: {dt:.0f} s{'' if rc == 0 else f', FAILED (exit {rc})'}", file=stream, flush=True)
    total = time.perf_counter() - t_all
    print("\nfigures rebuilt:" if all(r[2] == 0 for r in results) else "\nsome scripts failed:", file=stream)
    for name, dt, rc in results:
        print(f"  {name:32s} {dt:7.0f} s  {'ok' if rc == 0 else 'FAILED'}", file=stream)
    print(f"  {'total':32s} {total:7.0f} s ({total / 60:.1f} min)", file=stream)
    return results


def main(argv=None):
    ap = argparse.ArgumentParser(description="Rebuild the lecture figures (runs lectures/NN_*.py).")
    ap.add_argument("only", nargs="*", help="lecture numbers to run (default: all)")
    ap.add_argument("--out", default=None, help="output folder (default: the checkout's figures/)")
    ap.add_argument("--seed", type=int, default=0, help="seed passed to every script (default 0)")
    ap.add_argument("--fast", action="store_true", help="the scripts' quick mode")
    args = ap.parse_args(argv)
    results = run(args.only, args.out, args.seed, args.fast)
    return 0 if all(r[2] == 0 for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
