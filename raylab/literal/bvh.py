"""Lecture §6, "trees should be unbalanced": a balanced (median-split) BVH, the baseline for SAH.

The lecture's advice is to build trees by cost (the surface area heuristic), not by count.
:func:`build_bvh_median` is the count-based tree: every node is split at the median centroid
along its widest axis, so both children get half the primitives whatever the geometry. It
returns the same flat :class:`raylab.accel.layout.BVH` as the fast SAH builder
:func:`raylab.accel.bvh.build_bvh`, so both are traversed by the same kernel
(:func:`raylab.accel.bvh.attach_bvh` + :func:`raylab.accel.bvh.trace_binary`), and
:func:`sah_cost` scores any such tree. ``lectures/06_acceleration.py`` compares them.
"""
import numpy as np

from raylab.accel.layout import BVH


def _half_area(lo, hi):
    e = np.maximum(hi - lo, 0.0)
    return e[0] * e[1] + e[1] * e[2] + e[2] * e[0]


def build_bvh_median(lo, hi, max_leaf=4):
    """Balanced BVH over primitive boxes (P, 3): median split of the centroids on the widest axis.

    Nodes are written depth first (left child = i + 1, right child = ``offset[i]``; leaves hold
    ``count`` primitives from ``prims[offset:offset+count]``), as :class:`raylab.accel.layout.BVH`.
    """
    lo = np.asarray(lo, np.float64)
    hi = np.asarray(hi, np.float64)
    cen = 0.5 * (lo + hi)
    nodes_lo, nodes_hi, offset, count, axis = [], [], [], [], []
    prims = []

    def build(ids):
        i = len(nodes_lo)
        nodes_lo.append(lo[ids].min(axis=0))
        nodes_hi.append(hi[ids].max(axis=0))
        offset.append(0)
        count.append(0)
        axis.append(0)
        c = cen[ids]
        ext = c.max(axis=0) - c.min(axis=0)
        if len(ids) <= max_leaf or not ext.max() > 0.0:
            offset[i] = len(prims)
            count[i] = len(ids)
            prims.extend(ids.tolist())
            return i
        a = int(np.argmax(ext))
        half = len(ids) // 2
        order = np.argpartition(c[:, a], half)           # the median: half the primitives on each side
        axis[i] = a
        build(ids[order[:half]])
        offset[i] = build(ids[order[half:]])
        return i

    build(np.arange(lo.shape[0]))
    return BVH(np.array(nodes_lo), np.array(nodes_hi), np.array(offset, np.int32), np.array(count, np.int32),
               np.array(axis, np.int32), np.array(prims, np.int32))


def sah_cost(bvh, c_trav=1.0, c_isect=1.0):
    """Expected cost of a random ray through the tree (MacDonald & Booth):
    Σ_interior c_trav·A(n)/A(root) + Σ_leaf c_isect·N(n)·A(n)/A(root), A the surface area."""
    a = np.array([_half_area(l, h) for l, h in zip(bvh.lo, bvh.hi)])
    a /= a[0]
    leaf = bvh.count > 0
    return float(c_trav * a[~leaf].sum() + c_isect * (a[leaf] * bvh.count[leaf]).sum())


def depth_of_leaves(bvh):
    """Depth of every leaf (root = 0): a balanced tree has them all within one level."""
    depth = np.zeros(len(bvh.lo), np.int64)
    out = []
    for i in range(len(bvh.lo)):
        if bvh.count[i] > 0:
            out.append(depth[i])
        else:
            depth[i + 1] = depth[i] + 1
            depth[bvh.offset[i]] = depth[i] + 1
    return np.array(out)
