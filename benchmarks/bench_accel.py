"""BVH benchmark: build rate and closest-hit throughput on icospheres from 1 280 to 1 310 720 triangles.

Usage::

    python benchmarks/bench_accel.py                         # 1.3k, 20k, 330k, 1.31M triangles, 1 and 2 threads
    python benchmarks/bench_accel.py --sizes 1280 20480 --rays 200000 --width 512
    python benchmarks/bench_accel.py --no-embree --json out.json

What it measures (``raylab.bench.accel.bench_bvh``, also ``raylab bench-accel``)
--------------------------------------------------------------------------------
* build: ``raylab.accel.bvh.build_bvh`` (binned SAH, 16 bins, one thread) on the triangle boxes
  plus its collapse into the BVH4 the queries traverse (``raylab.accel.wide.collapse_bvh4``), in
  seconds and million triangles per second;
* closest hit (``raylab.accel.bvh.trace``, BVH4, Möller–Trumbore): ``--width``² coherent camera
  rays from a pinhole whose view the sphere fills, and ``--rays`` incoherent rays with random
  origins in the bounding box and uniform directions, in Mrays/s on each thread count of
  ``--threads``; and, on one thread, the same rays through the binary tree
  (``raylab.accel.bvh.trace_binary``): the baseline of the wide layout in the same run;
* with ``embreex`` installed (``pip install embreex``; optional), Embree 4's build time and
  single-ray throughput (one thread, ``rtcIntersect1`` through Python) on the same rays in the same
  run, and raylab's 1-thread throughput as a ratio to it.

Times are the best of ``--reps`` wall-clock runs after a warm-up (compilation excluded). The
machine is shared: run it alone for stable numbers.
"""
from raylab.bench.accel import main

if __name__ == "__main__":
    main()
