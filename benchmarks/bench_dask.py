"""Scale-out on Dask: the speed-up of a split render from 1 to 2 local workers, and the overhead
per task (``raylab.cluster``).

    PYTHONPATH=. python benchmarks/bench_dask.py [--scene cornell] [--spp 64] [--size 128] [--tasks 8]

Each worker is a process with one thread, so two workers use the two cores this project's
machines have; the baseline is a local ``raylab.render`` on one thread in this process, the same
samples. Every worker renders a probe first, so Numba's compile (or cache load) is not timed.
Prints wall seconds, the speed-up against one worker and the local render, the image's agreement
with the local render, and the round-trip seconds of an empty task.
"""
import argparse
import time

import numpy as np


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scene", default="cornell")
    p.add_argument("--integrator", default="pt-mis")
    p.add_argument("--spp", type=int, default=64)
    p.add_argument("--size", type=int, default=128)
    p.add_argument("--tasks", type=int, default=8)
    args = p.parse_args(argv)

    from distributed import Client, LocalCluster

    from raylab import cluster
    from raylab.render import render

    kw = dict(width=args.size, height=args.size, threads=1)
    render(args.scene, integrator=args.integrator, spp=1, width=8, height=8, progress=False)
    t0 = time.perf_counter()
    local = render(args.scene, integrator=args.integrator, spp=args.spp, seed=0, progress=False, **kw)
    t_local = time.perf_counter() - t0
    print(f"local, 1 thread: {t_local:.2f} s wall ({local.elapsed:.2f} s rendering)")
    walls = {}
    for n in (1, 2):
        with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None) as lc, \
                Client(lc) as client:
            cluster.render(args.scene, args.integrator, spp=n, seed=0, dask=client, tasks=n, width=8, height=8)
            res = cluster.render(args.scene, args.integrator, spp=args.spp, seed=0, dask=client, tasks=args.tasks, **kw)
            walls[n] = res.wall
            diff = float(np.max(np.abs(res.image - local.image)))
            per_task = cluster.overhead(client)
            print(f"{n} worker(s), {res.tasks} tasks: {res.wall:.2f} s wall, max |cluster − local| = {diff:.2e}, "
                  f"empty-task round trip {1e3 * per_task:.1f} ms")
    print(f"speed-up 1 → 2 workers: {walls[1] / walls[2]:.2f}×; 2 workers against the local 1-thread render: "
          f"{t_local / walls[2]:.2f}×")


if __name__ == "__main__":
    main()
