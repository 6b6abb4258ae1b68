"""Acceleration structures (Lecture §6): BVH (the renderer's), kd-tree and uniform grid, brute force.

* :mod:`raylab.accel.bvh` — binned-SAH BVH over all primitives of a scene; ``intersect`` /
  ``occluded`` (and watertight variants) are what integrators call per ray.
* :mod:`raylab.accel.kdtree`, :mod:`raylab.accel.grid` — the lecture's alternatives over triangle
  arrays, behind the same ``build_* / intersect_* / trace_*`` pattern, for comparisons.
* :mod:`raylab.accel.brute` — every ray against every primitive: the reference in tests.
* :mod:`raylab.accel.aabb` — the robust, NaN-free slab test and stack-allocated traversal stacks.
"""
from raylab.accel.brute import intersect_brute, occluded_brute, trace_brute, trace_occluded_brute
from raylab.accel.bvh import (BVH, attach_bvh, build_bvh, bvh_stats, intersect, intersect_watertight, occluded,
                              occluded_watertight, reorder_prims, scene_from_triangles, trace, trace_occluded)
from raylab.accel.grid import Grid, build_grid, grid_stats, intersect_grid, trace_grid
from raylab.accel.kdtree import KDTree, build_kdtree, intersect_kdtree, kdtree_stats, trace_kdtree

__all__ = ["BVH", "build_bvh", "attach_bvh", "reorder_prims", "scene_from_triangles", "bvh_stats", "intersect",
           "occluded", "intersect_watertight", "occluded_watertight", "trace", "trace_occluded",
           "KDTree", "build_kdtree", "intersect_kdtree", "trace_kdtree", "kdtree_stats",
           "Grid", "build_grid", "intersect_grid", "trace_grid", "grid_stats",
           "intersect_brute", "occluded_brute", "trace_brute", "trace_occluded_brute"]
