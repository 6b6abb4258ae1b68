"""kd-tree with a binned SAH build and a robust stack traversal (Lecture §6).

A kd-tree splits space, not primitives: each interior node cuts its box with an axis-aligned
plane, and a primitive that straddles the plane is referenced by both children. Compared with the
BVH, traversal needs no box tests (one plane distance per node, children in front-to-back order by
construction) and can stop as soon as a hit lies before the current cell's exit, but the tree
holds duplicate references and is costlier to build and to update.

Build — :func:`build_kdtree`
    Surface area heuristic over ``n_bins`` candidate planes per axis (binned over primitive box
    extents, no split clipping): N_L(x) counts boxes starting before x and N_R(x) boxes ending
    after it; cost = c_trav + c_isect·(A_L·N_L + A_R·N_R)/A, reduced by ``empty_bonus`` when a side is
    empty (cutting off empty space is what makes kd-trees fast). Leaves when no plane beats
    c_isect·N or the depth reaches 8 + 1.3·log2(N) (pbrt). Boxes touching a plane go to both sides.

Layout — :class:`KDTree`
    Depth-first. Node i: ``axis[i]`` in 0..2 for an interior node (split position ``split[i]``,
    below child i + 1, above child ``child[i]``); ``axis[i] == 3`` for a leaf holding
    ``prims[child[i] : child[i] + count[i]]``.

Traversal — :func:`intersect_kdtree`
    The ray is clipped to the root box, then each interior node splits the current interval
    [t0, t1] at t_split; the far child is pushed with [t_split, t1]. A popped node whose t0 lies
    beyond the closest hit so far ends the search. The interval ends are widened by a few ulps so
    rounding can not skip the cell that holds the nearest hit.

References
----------
.. [1] V. Havran, "Heuristic Ray Shooting Algorithms", PhD thesis, CTU Prague, 2000.
.. [2] I. Wald, V. Havran, "On building fast kd-trees for ray tracing, and on doing that in
       O(N log N)", IEEE Symposium on Interactive Ray Tracing, 2006.
.. [3] M. Pharr, W. Jakob, G. Humphreys, PBRT 3rd ed., §4.4 (KdTreeAccel).
"""
import math
from typing import NamedTuple

import numpy as np
from numba import prange

from raylab._jit import njit, pjit
from raylab.accel.aabb import ray_box_tuple, safe_inv_dir, zero_mask
from raylab.accel.bvh import _as_boxes, as_rays, empty_hits
from raylab.core.intrinsics import stack_f64, stack_i32
from raylab.geometry.triangle import intersect_triangle_mt

KD_LEAF = 3
KD_STACK = 128
_WIDEN = 8.0 * 2.0 ** -53   # relative widening of traversal intervals


class KDTree(NamedTuple):
    """Flattened kd-tree (see the module docstring)."""
    split: np.ndarray   # (N,) float64 split position (interior)
    axis: np.ndarray    # (N,) int32 0..2 interior, 3 leaf
    child: np.ndarray   # (N,) int32 interior: above child; leaf: first index into prims
    count: np.ndarray   # (N,) int32 leaf: number of prim references
    prims: np.ndarray   # (R,) int32 primitive references (with duplicates)
    lo: np.ndarray      # (3,) root box
    hi: np.ndarray      # (3,)


@njit
def _grow_i32(a, need):
    n = a.shape[0]
    while n < need:
        n *= 2
    b = np.empty(n, np.int32)
    b[:a.shape[0]] = a
    return b


@njit
def _build_kd_kernel(plo, phi, n_bins, c_trav, c_isect, empty_bonus, max_leaf, max_depth):
    P = plo.shape[0]
    B = n_bins
    rlo = np.empty(3)
    rhi = np.empty(3)
    for k in range(3):
        rlo[k] = plo[:, k].min()
        rhi[k] = phi[:, k].max()
    pool = np.empty(max(4 * P, 16), np.int32)
    for j in range(P):
        pool[j] = j
    out = np.empty(max(2 * P, 16), np.int32)
    n_out = 0
    cap = 4 * P + 16
    split = np.empty(cap)
    axis = np.empty(cap, np.int32)
    child = np.empty(cap, np.int32)
    count = np.zeros(cap, np.int32)
    S = max_depth + 2
    t_a = np.empty(S, np.int64)
    t_b = np.empty(S, np.int64)
    t_par = np.empty(S, np.int64)
    t_dep = np.empty(S, np.int64)
    t_box = np.empty((S, 6))
    nstart = np.zeros(B, np.int64)
    nend = np.zeros(B, np.int64)
    t_a[0] = 0
    t_b[0] = P
    t_par[0] = -1
    t_dep[0] = 0
    for k in range(3):
        t_box[0, k] = rlo[k]
        t_box[0, 3 + k] = rhi[k]
    sp = 1
    n_nodes = 0
    while sp > 0:
        sp -= 1
        a = t_a[sp]
        b = t_b[sp]
        par = t_par[sp]
        depth = t_dep[sp]
        bl = (t_box[sp, 0], t_box[sp, 1], t_box[sp, 2])
        bh = (t_box[sp, 3], t_box[sp, 4], t_box[sp, 5])
        if n_nodes >= split.shape[0]:
            m = split.shape[0] * 2
            s2 = np.empty(m)
            s2[:n_nodes] = split[:n_nodes]
            split = s2
            a2 = np.empty(m, np.int32)
            a2[:n_nodes] = axis[:n_nodes]
            axis = a2
            c2 = np.empty(m, np.int32)
            c2[:n_nodes] = child[:n_nodes]
            child = c2
            k2 = np.zeros(m, np.int32)
            k2[:n_nodes] = count[:n_nodes]
            count = k2
        node = n_nodes
        n_nodes += 1
        if par >= 0:
            child[par] = node
        n = b - a
        ex = bh[0] - bl[0]
        ey = bh[1] - bl[1]
        ez = bh[2] - bl[2]
        area = ex * ey + ey * ez + ez * ex
        best_cost = c_isect * n
        best_axis = -1
        best_x = 0.0
        if n > max_leaf and depth < max_depth and area > 0.0:
            for ax in range(3):
                w = bh[ax] - bl[ax]
                if not w > 0.0:
                    continue
                inv_w = B / w
                for q in range(B):
                    nstart[q] = 0
                    nend[q] = 0
                for j in range(a, b):
                    p = pool[j]
                    s = int((plo[p, ax] - bl[ax]) * inv_w)
                    e = int((phi[p, ax] - bl[ax]) * inv_w)
                    s = min(max(s, 0), B - 1)
                    e = min(max(e, 0), B - 1)
                    nstart[s] += 1
                    nend[e] += 1
                o1 = (ax + 1) % 3
                o2 = (ax + 2) % 3
                d1 = bh[o1] - bl[o1]
                d2 = bh[o2] - bl[o2]
                nl = 0
                nr = n
                for q in range(1, B):
                    nl += nstart[q - 1]
                    nr -= nend[q - 1]
                    x = bl[ax] + q * (w / B)
                    wl = x - bl[ax]
                    wr = bh[ax] - x
                    al = wl * (d1 + d2) + d1 * d2
                    ar = wr * (d1 + d2) + d1 * d2
                    bonus = empty_bonus if (nl == 0 or nr == 0) else 0.0
                    cost = c_trav + c_isect * (1.0 - bonus) * (al * nl + ar * nr) / area
                    if cost < best_cost:
                        best_cost = cost
                        best_axis = ax
                        best_x = x
        if best_axis < 0:
            axis[node] = KD_LEAF
            if n_out + n > out.shape[0]:
                out = _grow_i32(out, n_out + n)
            child[node] = n_out
            count[node] = n
            for j in range(a, b):
                out[n_out] = pool[j]
                n_out += 1
            continue
        # ---- distribute references: touching the plane counts for both sides ----
        if b + 2 * n > pool.shape[0]:
            pool = _grow_i32(pool, b + 2 * n)
        ax = best_axis
        nl = 0
        for j in range(a, b):
            p = pool[j]
            if plo[p, ax] <= best_x:
                pool[b + nl] = p
                nl += 1
        nr = 0
        for j in range(a, b):
            p = pool[j]
            if phi[p, ax] >= best_x:
                pool[b + nl + nr] = p
                nr += 1
        # right refs go low, left refs on top (the left child is processed first)
        for j in range(nr):
            pool[a + j] = pool[b + nl + j]
        for j in range(nl):
            pool[a + nr + j] = pool[b + j]
        axis[node] = ax
        split[node] = best_x
        count[node] = 0
        # push above (right) child first, then below (left) so that left = node + 1
        t_a[sp] = a
        t_b[sp] = a + nr
        t_par[sp] = node
        t_dep[sp] = depth + 1
        for k in range(3):
            t_box[sp, k] = bl[k]
            t_box[sp, 3 + k] = bh[k]
        t_box[sp, ax] = best_x
        sp += 1
        t_a[sp] = a + nr
        t_b[sp] = a + nr + nl
        t_par[sp] = -1
        t_dep[sp] = depth + 1
        for k in range(3):
            t_box[sp, k] = bl[k]
            t_box[sp, 3 + k] = bh[k]
        t_box[sp, 3 + ax] = best_x
        sp += 1
    return (split[:n_nodes].copy(), axis[:n_nodes].copy(), child[:n_nodes].copy(), count[:n_nodes].copy(),
            out[:n_out].copy(), rlo, rhi)


def build_kdtree(lo, hi, n_bins=32, c_trav=1.0, c_isect=1.5, empty_bonus=0.2, max_leaf=2, max_depth=None):
    """Build a kd-tree over P primitive boxes with a binned SAH (no split clipping).

    Parameters
    ----------
    lo, hi : (P, 3) array_like
        Primitive boxes (:func:`raylab.geometry.primitives.prim_bounds`).
    n_bins : int
        Candidate planes per axis + 1.
    c_trav, c_isect, empty_bonus : float
        SAH constants: cost of a traversal step, of a triangle test, and the fraction by which a
        split that cuts off empty space is discounted (pbrt uses 1, 80, 0.5 for its kernels; the
        defaults here match the relative costs of raylab's kernels).
    max_leaf : int
        Nodes with at most this many references become leaves without trying a split.
    max_depth : int, optional
        Default 8 + 1.3·log2(P) (pbrt).
    """
    lo, hi = _as_boxes(lo, hi)
    P = lo.shape[0]
    if P == 0:
        raise ValueError("build_kdtree: no primitives")
    if not 2 <= int(n_bins) <= 1024:
        raise ValueError(f"build_kdtree: n_bins must be in [2, 1024], got {n_bins}")
    if max_depth is None:
        max_depth = int(round(8 + 1.3 * math.log2(P))) if P > 1 else 1
    max_depth = min(int(max_depth), KD_STACK - 2)
    res = _build_kd_kernel(lo, hi, int(n_bins), float(c_trav), float(c_isect), float(empty_bonus),
                           int(max_leaf), max_depth)
    return KDTree(*res)


@njit(_nrt=False)
def intersect_kdtree(kd, p0, e1, e2, o, d, tmin, tmax):
    """Closest hit of the ray with the triangles (p0, e1, e2 arrays) through the kd-tree ``kd``.

    Returns ``(prim, t, b1, b2)``, ``prim = -1`` and ``t = inf`` on a miss (Möller–Trumbore, §2).
    """
    inv = safe_inv_dir(d)
    hit, t0, t1 = ray_box_tuple((kd.lo[0], kd.lo[1], kd.lo[2]), (kd.hi[0], kd.hi[1], kd.hi[2]),
                                o, inv, zero_mask(d), tmin, tmax)
    if not hit:
        return -1, np.inf, 0.0, 0.0
    st_n = stack_i32(128)
    st_t0 = stack_f64(128)
    st_t1 = stack_f64(128)
    sp = 0
    node = 0
    best_t = tmax
    best = -1
    bb1 = 0.0
    bb2 = 0.0
    while True:
        if best_t < t0:
            break
        ax = kd.axis[node]
        if ax != 3:
            s = kd.split[node]
            oa = o[ax]
            tsplit = (s - oa) * inv[ax]
            below_first = oa < s or (oa == s and d[ax] <= 0.0)
            if below_first:
                first = node + 1
                second = kd.child[node]
            else:
                first = kd.child[node]
                second = node + 1
            lo_s = tsplit - abs(tsplit) * _WIDEN
            hi_s = tsplit + abs(tsplit) * _WIDEN
            if lo_s > t1 or hi_s <= 0.0:
                node = first
            elif hi_s < t0:
                node = second
            else:
                st_n[sp] = second
                st_t0[sp] = max(t0, lo_s)
                st_t1[sp] = t1
                sp += 1
                node = first
                t1 = min(t1, hi_s)
            continue
        first = kd.child[node]
        for j in range(first, first + kd.count[node]):
            p = kd.prims[j]
            h, t, u, v = intersect_triangle_mt(o, d, (p0[p, 0], p0[p, 1], p0[p, 2]), (e1[p, 0], e1[p, 1], e1[p, 2]),
                                               (e2[p, 0], e2[p, 1], e2[p, 2]), tmin, best_t)
            if h:
                best_t = t
                best = p
                bb1 = u
                bb2 = v
        if sp == 0:
            break
        sp -= 1
        node = st_n[sp]
        t0 = st_t0[sp]
        t1 = st_t1[sp]
    if best < 0:
        return -1, np.inf, 0.0, 0.0
    return best, best_t, bb1, bb2


@pjit
def _kd_kernel(kd, p0, e1, e2, O, D, tmin, tmax, prim, t, b1, b2):
    for i in prange(O.shape[0]):
        p, ti, u, v = intersect_kdtree(kd, p0, e1, e2, (O[i, 0], O[i, 1], O[i, 2]), (D[i, 0], D[i, 1], D[i, 2]),
                                       tmin[i], tmax[i])
        prim[i] = p
        t[i] = ti
        b1[i] = u
        b2[i] = v


def _tri_arrays(p0, e1, e2):
    arrs = [np.ascontiguousarray(a, dtype=np.float64) for a in (p0, e1, e2)]
    if any(a.ndim != 2 or a.shape[1] != 3 for a in arrs) or not (arrs[0].shape == arrs[1].shape == arrs[2].shape):
        raise ValueError("triangle arrays p0, e1, e2 must all have shape (T, 3)")
    return arrs


def trace_kdtree(kd, p0, e1, e2, o, d, tmin=0.0, tmax=np.inf):
    """Closest hits of many rays through the kd-tree: ``(prim, t, b1, b2)`` arrays."""
    p0, e1, e2 = _tri_arrays(p0, e1, e2)
    if kd.prims.shape[0] and int(kd.prims.max()) >= p0.shape[0]:
        raise ValueError("trace_kdtree: the tree references more triangles than given")
    O, D, t0, t1 = as_rays(o, d, tmin, tmax, "trace_kdtree")
    prim, t, b1, b2 = empty_hits(O.shape[0])
    _kd_kernel(kd, p0, e1, e2, O, D, t0, t1, prim, t, b1, b2)
    return prim, t, b1, b2


def kdtree_stats(kd):
    """Nodes, leaves, references per primitive, mean leaf size and depth of a :class:`KDTree`."""
    n = kd.axis.shape[0]
    depth = np.zeros(n, np.int64)
    for i in range(n):
        if kd.axis[i] != KD_LEAF:
            depth[i + 1] = depth[i] + 1
            depth[kd.child[i]] = depth[i] + 1
    leaf = kd.axis == KD_LEAF
    n_prims = int(kd.prims.max()) + 1 if kd.prims.shape[0] else 0
    return {"nodes": int(n), "leaves": int(leaf.sum()), "refs": int(kd.prims.shape[0]),
            "refs_per_prim": float(kd.prims.shape[0] / max(n_prims, 1)),
            "mean_leaf": float(kd.count[leaf].mean()), "depth": int(depth.max())}
