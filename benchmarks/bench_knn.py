"""Photon-store benchmark (Lecture §14): the left-balanced kd-tree against scipy's cKDTree.

Usage::

    python benchmarks/bench_knn.py                              # 1 M photons on a Cornell box, 100 k queries, k = 50
    python benchmarks/bench_knn.py --points 200000 --queries 20000 --k 50
    python benchmarks/bench_knn.py --scene cloud --json out.json

What it measures (``raylab.bench.knn.bench_knn``, also ``raylab bench-knn``), on one thread
--------------------------------------------------------------------------------------------
* build: ``raylab.photons.kdtree.balance`` against ``scipy.spatial.cKDTree(points)``;
* k-NN: queries per second of ``raylab.photons.kdtree.knn`` in a jitted gather loop against
  ``cKDTree.query(q, k, workers=1)`` on the same points and queries;
* gather: the radiance estimate over the k nearest on each photon layout (float32 40 B, Jensen's
  20 B, 24 B with encodeNormal; ``raylab.photons.layouts.gather``), decode included, with bytes
  per photon and the estimate's error against the float32 layout; and the CPU model.

Times are the best of ``--reps`` wall-clock runs after a warm-up (compilation excluded). The
machine is shared: run it alone for stable numbers.
"""
from raylab.bench.knn import main

if __name__ == "__main__":
    main()
