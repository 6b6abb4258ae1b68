"""Renderer benchmark: samples per second, thread scaling 1 → 2, compile time cold vs cached.

Usage::

    python benchmarks/bench_render.py                       # AOV integrators on cornell, 128², 16 spp
    python benchmarks/bench_render.py --integrators ao,pt-mis --size 256 --spp 32
    python benchmarks/bench_render.py --no-compile          # skip the cold/cached subprocesses
    python benchmarks/bench_render.py --json out.json

What it measures
----------------
* **samples/s** of each integrator at 1 and at 2 threads (rendering time only: the first call,
  which compiles or loads the kernels, is reported apart as ``compile_time``), best of
  ``--repeat`` runs, and the speed-up. The issue's target is ≥ 1.8× on 2 cores.
* **compile time**: a fresh Python process with an empty ``NUMBA_CACHE_DIR`` renders one
  sample per pixel (cold: every kernel, the scene loader's included, is compiled and written to
  the cache), then a second process with the same cache directory does it again (cached). For
  each it reports the import time, the scene-load time, the first-pass time (``compile_time``)
  and the process wall time.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
import raylab.render as R
from raylab.scene import load
t1 = time.perf_counter()
scene = load(sys.argv[1])
t2 = time.perf_counter()
r = R.render(scene, integrator=sys.argv[2], spp=1, width=int(sys.argv[3]), height=int(sys.argv[3]),
             progress=False)
t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "load_s": t2 - t1, "compile_s": r.compile_time,
                  "render_s": r.elapsed, "first_render_total_s": t3 - t2}))
"""


def compile_times(scene, integrator, size):
    """Cold and cached first-render times of ``integrator`` in fresh processes."""
    out = {}
    with tempfile.TemporaryDirectory(prefix="raylab-numba-cache-") as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ("cold", "cached"):
            t0 = time.perf_counter()
            proc = subprocess.run([sys.executable, "-c", CHILD, scene, integrator, str(size)], env=env,
                                  capture_output=True, text=True)
            wall = time.perf_counter() - t0
            if proc.returncode != 0:
                raise SystemExit(f"compile-time child failed:\n{proc.stderr[-3000:]}")
            rec = json.loads(proc.stdout.strip().splitlines()[-1])
            rec["process_wall_s"] = wall
            out[label] = rec
    return out


def throughput(scene, integrator, spp, size, threads, repeat, seed=0):
    """Best samples/s of ``repeat`` renders (rendering time only)."""
    from raylab.render import render
    best = None
    for _ in range(repeat):
        r = render(scene, integrator=integrator, spp=spp, width=size, height=size, threads=threads,
                   seed=seed, progress=False)
        rate = r.samples / r.elapsed
        if best is None or rate > best["samples_per_s"]:
            best = {"samples_per_s": rate, "elapsed_s": r.elapsed, "samples": r.samples,
                    "compile_s": r.compile_time, "passes": r.passes}
    return best


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", default="cornell", help="built-in name or Mitsuba XML (default cornell)")
    ap.add_argument("--integrators", default="normals,albedo,depth,ao", help="comma-separated names")
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--size", type=int, default=128, help="image width = height")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-compile", action="store_true", help="skip the cold/cached compile measurement")
    ap.add_argument("--compile-integrator", default="ao",
                    help="integrator(s) of the compile measurement, comma-separated (each in fresh processes)")
    ap.add_argument("--json", help="also write the results here")
    args = ap.parse_args(argv)

    import numba
    from raylab.scene import load
    scene = load(args.scene)
    max_threads = numba.config.NUMBA_NUM_THREADS
    results = {"scene": args.scene, "size": args.size, "spp": args.spp, "threads_available": max_threads,
               "integrators": {}}
    print(f"{args.scene} {args.size}x{args.size}, {args.spp} spp, best of {args.repeat}")
    print(f"{'integrator':<12} {'1 thread':>14} {'2 threads':>14} {'speed-up':>9}")
    for name in args.integrators.split(","):
        name = name.strip()
        one = throughput(scene, name, args.spp, args.size, 1, args.repeat)
        two = throughput(scene, name, args.spp, args.size, min(2, max_threads), args.repeat)
        speedup = two["samples_per_s"] / one["samples_per_s"]
        results["integrators"][name] = {"threads_1": one, "threads_2": two, "speedup": speedup}
        print(f"{name:<12} {one['samples_per_s'] / 1e6:>10.3f} M/s {two['samples_per_s'] / 1e6:>10.3f} M/s "
              f"{speedup:>8.2f}x")

    if not args.no_compile:
        results["compile"] = {}
        for name in args.compile_integrator.split(","):
            ct = compile_times(args.scene, name.strip(), 64)
            results["compile"][name.strip()] = ct
            print(f"\nfirst render of {args.scene} with {name.strip()} in a fresh process "
                  f"(NUMBA_CACHE_DIR fresh, then reused):")
            for label, rec in ct.items():
                print(f"  {label:<6}: import {rec['import_s']:.2f} s, scene load {rec['load_s']:.2f} s, "
                      f"first pass (compile/cache) {rec['compile_s']:.2f} s, process {rec['process_wall_s']:.2f} s",
                      flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=2)
        print(f"wrote {args.json}")
    return results


if __name__ == "__main__":
    main()
