"""Bounding volume hierarchy: binned SAH build and stack traversal (Lecture §6).

The lecture's summary of acceleration structures: irregular subdivisions beat regular ones,
trees should be unbalanced (built by cost, not by count), and the BVH is the most practical.
This is that BVH.

Build — :func:`build_bvh`
    Binned surface area heuristic (Wald 2007): for a node with primitives of centroid bounds C,
    each axis is cut into ``n_bins`` equal bins of C, every primitive is dropped in the bin of its
    centroid (one pass, growing each bin's box and count), and the ``n_bins − 1`` planes between
    bins are scored with the SAH of MacDonald & Booth,

        cost = c_trav + c_isect · (A_L·N_L + A_R·N_R) / A,

    (A = surface areas, N = counts). The cheapest plane splits the node unless making a leaf
    (cost c_isect·N) is cheaper and N ≤ ``max_leaf``. The build is iterative (an explicit task
    stack over a working array of primitive boxes that is partitioned in place, so every pass
    streams through memory), writes nodes in depth-first order, and runs in Numba.

Layout — :class:`BVH` (the ``bvh_*`` fields of :class:`~raylab.scene.arrays.SceneArrays`)
    Node i has box ``lo[i], hi[i]``. Interior node: ``count[i] == 0``, left child ``i + 1``,
    right child ``offset[i]``, split axis ``axis[i]``. Leaf: ``count[i] > 0`` primitives
    ``prims[offset[i] : offset[i] + count[i]]``. The depth is at most :data:`MAX_DEPTH`, so the
    traversal stack of :data:`STACK_SIZE` entries can not overflow.

Traversal — :func:`intersect`, :func:`occluded`
    The queries traverse the same tree collapsed into 4-wide nodes (``SceneArrays.bvh4_node``,
    :mod:`raylab.accel.wide`): half the depth, the four child boxes of a node tested in one SIMD
    sequence, 1.2–1.8× faster than traversing the binary nodes (which :func:`trace_binary` still
    does, as the baseline). Iterative, with a fixed stack on the machine stack (no allocation per
    ray): the children hit are visited near to far, the farther ones pushed with their entry
    distance, and popped entries farther than the closest hit so far are skipped.
    :func:`occluded` returns at the first hit. :func:`intersect_watertight` /
    :func:`occluded_watertight` use the watertight triangle test instead of Möller–Trumbore (no
    leaks through shared edges; about 1.5× slower). Triangles and spheres are intersected in the
    leaves; SDF objects (few, and sphere-traced with the Numba runtime) are tested after the BVH
    pass against their boxes, with the closest hit so far as tmax.

Batch queries — :func:`trace`, :func:`trace_occluded`
    Parallel over chunks of :data:`CHUNK` rays (bands of :data:`TILE` rows for rays given as an
    image). A chunk whose consecutive rays are alike (:func:`_chunk_coherent`: camera rays in
    pixel order) is traced in packets (:func:`~raylab.accel.wide.traverse4_packet`: 4×4 rays of
    an image, else 8 consecutive rays); any other chunk, in a scene too big for the caches
    (:data:`STREAM_MIN_BYTES`), 16 rays at a time, interleaved
    (:func:`~raylab.accel.wide.traverse4_stream`); else one ray at a time. ``mode`` forces one
    way, like Embree's coherent / incoherent query flags; :mod:`raylab.accel.wide` has the
    measurements. Rays are validated in one pass first (NaN, inf, zero directions; the error
    names the first bad ray).

Cost of a query in Numba (``raylab bench-accel``): the queries are compiled without the Numba
runtime (``_nrt=False``) because a function taking the SceneArrays tuple would otherwise
incref/decref its ~30 arrays on every call (3–5× the cost of the traversal), and the traversal
kernel receives raw data pointers instead of arrays because Numba passes a NamedTuple of arrays
by value, field by field (~250 machine words; 20–30 %). The scene's arrays must therefore be
C-contiguous (the scene builder's are).

Memory order. The leaves reference primitives through ``prims``. When the primitives are stored
in leaf order (:func:`reorder_prims`; :func:`scene_from_triangles` applies it) a leaf's triangles
are consecutive ids and the BVH4 reads them without that indirection (~6 % on a million
triangles). The scene builder keeps each shape's triangles contiguous instead (shape records and
emitters refer to id ranges), so its leaves go through ``prims``.

References
----------
.. [1] I. Wald, "On fast Construction of SAH-based Bounding Volume Hierarchies", IEEE/EG
       Symposium on Interactive Ray Tracing, 2007.
.. [2] J. D. MacDonald, K. S. Booth, "Heuristics for ray tracing using space subdivision",
       The Visual Computer 6(3), 1990.
.. [3] M. Pharr, W. Jakob, G. Humphreys, PBRT 4th ed., §7.3 (BVHAggregate).
.. [4] T. Ize, "Robust BVH Ray Traversal", JCGT 2(2), 2013.
.. [5] I. Wald, C. Benthin, S. Boulos, "Getting Rid of Packets — Efficient SIMD Single-Ray
       Traversal using Multi-branching BVHs", IEEE Symposium on Interactive Ray Tracing 2008.
"""
import math

import numpy as np
from numba import int64, prange, uint64
from numba.extending import overload

from raylab._jit import njit, pjit
from raylab.accel.aabb import ray_box_flat, ray_box_tuple, safe_inv_dir, zero_mask
from raylab.accel.layout import BVH, MAX_DEPTH
from raylab.accel.wide import ROW, collapse_bvh4, hit_prim, traverse4, traverse4_packet, traverse4_stream
from raylab.core.intrinsics import data_ptr, data_ptr_f32, stack_f64, stack_i32, stack_i64
from raylab.geometry.primitives import intersect_sdf_view, prim_bounds, sdf_view
from raylab.scene.arrays import (EM_NPARAM, MAT_DIFFUSE, MAT_NPARAM, SceneArrays, SceneArraysNoSDF, material_lobes,
                                 scene_arrays, skips_sdf)

STACK_SIZE = 64
"""Entries of the binary traversal stack (> MAX_DEPTH: each level pushes at most one node)."""


# ---- build ---------------------------------------------------------------------------------------

@njit(inline="always")
def _half_area(x0, y0, z0, x1, y1, z1):
    dx = x1 - x0
    dy = y1 - y0
    dz = z1 - z0
    return dx * dy + dy * dz + dz * dx


@njit(inline="always")
def _bin_add(bcf, bbf, b, w0, w1, w2, w3, w4, w5):
    bcf[b] += 1
    o = 6 * b
    bbf[o] = min(bbf[o], w0)
    bbf[o + 1] = min(bbf[o + 1], w1)
    bbf[o + 2] = min(bbf[o + 2], w2)
    bbf[o + 3] = max(bbf[o + 3], w3)
    bbf[o + 4] = max(bbf[o + 4], w4)
    bbf[o + 5] = max(bbf[o + 5], w5)


@njit
def _build_kernel(plo, phi, max_leaf, n_bins, c_trav, c_isect, all_axes, max_depth, all_axes_max, W, idx, nlo, nhi,
                  noff, ncnt, nax):
    P = plo.shape[0]
    B = n_bins
    # W: working rows [0:3] box min, [3:6] box max, [6:9] centroid, partitioned in place with idx
    inf = np.inf
    rb = np.array([inf, inf, inf, -inf, -inf, -inf])
    rc = np.array([inf, inf, inf, -inf, -inf, -inf])
    for j in range(P):
        idx[j] = j
        for k in range(3):
            a = plo[j, k]
            b = phi[j, k]
            c = 0.5 * (a + b)
            W[j, k] = a
            W[j, 3 + k] = b
            W[j, 6 + k] = c
            rb[k] = min(rb[k], a)
            rb[3 + k] = max(rb[3 + k], b)
            rc[k] = min(rc[k], c)
            rc[3 + k] = max(rc[3 + k], c)


    cap = max_depth + 2
    t_start = np.empty(cap, np.int64)
    t_end = np.empty(cap, np.int64)
    t_parent = np.empty(cap, np.int64)
    t_depth = np.empty(cap, np.int64)
    t_box = np.empty((cap, 6))
    t_cbox = np.empty((cap, 6))

    bcnt = np.zeros((3, B), np.int64)
    bbox = np.empty((3, B, 6))
    bcf = bcnt.reshape(3 * B)      # flat views for the binning pass
    bbf = bbox.reshape(3 * B * 6)
    Wf = W.reshape(P * 9)
    r_area = np.empty(B)
    r_cnt = np.empty(B, np.int64)
    scale = np.zeros(3)
    cb_l = np.empty(6)
    cb_r = np.empty(6)
    cc_l = np.empty(6)
    cc_r = np.empty(6)

    sp = 0
    t_start[0] = 0
    t_end[0] = P
    t_parent[0] = -1
    t_depth[0] = 0
    for k in range(6):   # element-wise: a slice copy compiles NumPy's shape-check error path (1.4 s)
        t_box[0, k] = rb[k]
        t_cbox[0, k] = rc[k]
    sp = 1
    n_nodes = 0
    while sp > 0:
        sp -= 1
        start = t_start[sp]
        end = t_end[sp]
        parent = t_parent[sp]
        depth = t_depth[sp]
        node = n_nodes
        n_nodes += 1
        if parent >= 0:
            noff[parent] = node
        for k in range(3):
            nlo[node, k] = t_box[sp, k]
            nhi[node, k] = t_box[sp, 3 + k]
        cmin0 = t_cbox[sp, 0]
        cmin1 = t_cbox[sp, 1]
        cmin2 = t_cbox[sp, 2]
        n = end - start
        bx0 = t_box[sp, 0]
        by0 = t_box[sp, 1]
        bz0 = t_box[sp, 2]
        bx1 = t_box[sp, 3]
        by1 = t_box[sp, 4]
        bz1 = t_box[sp, 5]

        if n == 1 or depth >= max_depth:
            noff[node] = start
            ncnt[node] = n
            continue

        # ---- bin centroids [Wald 2007, §3] ----
        # small nodes get fewer bins: initialising and sweeping B bins per node would otherwise
        # cost more than binning their few primitives (the tree has ~P/2 such nodes)
        NB = min(B, max(4, n))
        best_axis = -1
        ext_max = -1.0
        for a in range(3):
            ext = t_cbox[sp, 3 + a] - t_cbox[sp, a]
            if ext > ext_max:
                ext_max = ext
                best_axis = a
        for a in range(3):
            ext = t_cbox[sp, 3 + a] - t_cbox[sp, a]
            use = ext > 0.0 and ((all_axes and n <= all_axes_max) or a == best_axis)
            scale[a] = NB * (1.0 - 1e-9) / ext if use else 0.0
            for b in range(NB):
                bcnt[a, b] = 0
                bbox[a, b, 0] = inf
                bbox[a, b, 1] = inf
                bbox[a, b, 2] = inf
                bbox[a, b, 3] = -inf
                bbox[a, b, 4] = -inf
                bbox[a, b, 5] = -inf
        s0 = scale[0]
        s1 = scale[1]
        s2 = scale[2]
        best_cost = inf
        best_split = -1
        best_axis = -1
        if ext_max > 0.0:
            # one pass over the primitives for all binned axes (scale 0: axis not binned)
            for j in range(start, end):
                r = j * 9
                w0 = Wf[r]
                w1 = Wf[r + 1]
                w2 = Wf[r + 2]
                w3 = Wf[r + 3]
                w4 = Wf[r + 4]
                w5 = Wf[r + 5]
                if s0 > 0.0:
                    b = min(max(int((Wf[r + 6] - cmin0) * s0), 0), NB - 1)
                    _bin_add(bcf, bbf, b, w0, w1, w2, w3, w4, w5)
                if s1 > 0.0:
                    b = min(max(int((Wf[r + 7] - cmin1) * s1), 0), NB - 1) + B
                    _bin_add(bcf, bbf, b, w0, w1, w2, w3, w4, w5)
                if s2 > 0.0:
                    b = min(max(int((Wf[r + 8] - cmin2) * s2), 0), NB - 1) + 2 * B
                    _bin_add(bcf, bbf, b, w0, w1, w2, w3, w4, w5)

            # ---- SAH sweep over the B-1 planes of each axis [MacDonald & Booth 1990] ----
            area = _half_area(bx0, by0, bz0, bx1, by1, bz1)
            inv_area = 1.0 / area if area > 0.0 else 0.0
            for a in range(3):
                if scale[a] == 0.0:
                    continue
                x0 = inf
                y0 = inf
                z0 = inf
                x1 = -inf
                y1 = -inf
                z1 = -inf
                cnt = 0
                for b in range(NB - 1, 0, -1):
                    cnt += bcnt[a, b]
                    x0 = min(x0, bbox[a, b, 0])
                    y0 = min(y0, bbox[a, b, 1])
                    z0 = min(z0, bbox[a, b, 2])
                    x1 = max(x1, bbox[a, b, 3])
                    y1 = max(y1, bbox[a, b, 4])
                    z1 = max(z1, bbox[a, b, 5])
                    r_cnt[b] = cnt
                    r_area[b] = _half_area(x0, y0, z0, x1, y1, z1) if cnt > 0 else 0.0
                x0 = inf
                y0 = inf
                z0 = inf
                x1 = -inf
                y1 = -inf
                z1 = -inf
                cnt = 0
                for b in range(1, NB):
                    cnt += bcnt[a, b - 1]
                    x0 = min(x0, bbox[a, b - 1, 0])
                    y0 = min(y0, bbox[a, b - 1, 1])
                    z0 = min(z0, bbox[a, b - 1, 2])
                    x1 = max(x1, bbox[a, b - 1, 3])
                    y1 = max(y1, bbox[a, b - 1, 4])
                    z1 = max(z1, bbox[a, b - 1, 5])
                    if cnt == 0 or r_cnt[b] == 0:
                        continue
                    al = _half_area(x0, y0, z0, x1, y1, z1)
                    if inv_area > 0.0:
                        cost = c_trav + c_isect * (al * cnt + r_area[b] * r_cnt[b]) * inv_area
                    else:
                        cost = c_trav + c_isect * n
                    if cost < best_cost:
                        best_cost = cost
                        best_split = b
                        best_axis = a

        have_boxes = False
        if best_axis < 0:
            # all centroids coincide: SAH cannot separate them
            if n <= max_leaf:
                noff[node] = start
                ncnt[node] = n
                continue
            mid = start + n // 2
            split_axis = 0
        else:
            if n <= max_leaf and c_isect * n <= best_cost:
                noff[node] = start
                ncnt[node] = n
                continue
            # ---- partition: centroid bin < best_split goes left; children's boxes on the way ----
            split_axis = best_axis
            sa = scale[best_axis]
            cm = t_cbox[sp, best_axis]
            for q in range(3):
                cb_l[q] = inf
                cb_l[3 + q] = -inf
                cb_r[q] = inf
                cb_r[3 + q] = -inf
                cc_l[q] = inf
                cc_l[3 + q] = -inf
                cc_r[q] = inf
                cc_r[3 + q] = -inf
            i = start
            k = end - 1
            while i <= k:
                b = int((W[i, 6 + best_axis] - cm) * sa)
                if b >= NB:
                    b = NB - 1
                elif b < 0:
                    b = 0
                if b < best_split:
                    for q in range(3):
                        cb_l[q] = min(cb_l[q], W[i, q])
                        cb_l[3 + q] = max(cb_l[3 + q], W[i, 3 + q])
                        cc_l[q] = min(cc_l[q], W[i, 6 + q])
                        cc_l[3 + q] = max(cc_l[3 + q], W[i, 6 + q])
                    i += 1
                else:
                    for q in range(3):
                        cb_r[q] = min(cb_r[q], W[i, q])
                        cb_r[3 + q] = max(cb_r[3 + q], W[i, 3 + q])
                        cc_r[q] = min(cc_r[q], W[i, 6 + q])
                        cc_r[3 + q] = max(cc_r[3 + q], W[i, 6 + q])
                    for q in range(9):
                        tmp = W[i, q]
                        W[i, q] = W[k, q]
                        W[k, q] = tmp
                    ti = idx[i]
                    idx[i] = idx[k]
                    idx[k] = ti
                    k -= 1
            mid = i
            have_boxes = mid != start and mid != end
            if not have_boxes:  # cannot happen with consistent binning; be safe
                mid = start + n // 2

        # ---- child tasks: right pushed first so that the left child is node + 1 ----
        nax[node] = split_axis
        ncnt[node] = 0
        for side in range(2):
            if side == 0:
                a0 = mid
                a1 = end
                par = node
            else:
                a0 = start
                a1 = mid
                par = -1
            if have_boxes:
                for q in range(6):
                    t_box[sp, q] = cb_r[q] if side == 0 else cb_l[q]
                    t_cbox[sp, q] = cc_r[q] if side == 0 else cc_l[q]
            else:
                for q in range(3):
                    t_box[sp, q] = inf
                    t_box[sp, 3 + q] = -inf
                    t_cbox[sp, q] = inf
                    t_cbox[sp, 3 + q] = -inf
                for j in range(a0, a1):
                    for q in range(3):
                        t_box[sp, q] = min(t_box[sp, q], W[j, q])
                        t_box[sp, 3 + q] = max(t_box[sp, 3 + q], W[j, 3 + q])
                        t_cbox[sp, q] = min(t_cbox[sp, q], W[j, 6 + q])
                        t_cbox[sp, 3 + q] = max(t_cbox[sp, 3 + q], W[j, 6 + q])
            t_start[sp] = a0
            t_end[sp] = a1
            t_parent[sp] = par
            t_depth[sp] = depth + 1
            sp += 1
    # views, not copies: the unused tails of the 2P-1-node arrays were never touched, so they hold
    # no memory, and copying ~100 MB for a million triangles cost a tenth of the build
    return nlo[:n_nodes], nhi[:n_nodes], noff[:n_nodes], ncnt[:n_nodes], nax[:n_nodes], idx


def _as_boxes(lo, hi):
    lo = np.ascontiguousarray(lo, dtype=np.float64)
    hi = np.ascontiguousarray(hi, dtype=np.float64)
    if lo.ndim != 2 or lo.shape[1] != 3 or lo.shape != hi.shape:
        raise ValueError(f"build: lo and hi must both have shape (P, 3), got {lo.shape} and {hi.shape}")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise ValueError("build: primitive bounds contain NaN or inf")
    if np.any(lo > hi):
        raise ValueError("build: some primitive boxes have lo > hi")
    return lo, hi


def build_bvh(lo, hi, max_leaf=4, n_bins=16, c_trav=1.0, c_isect=1.0, all_axes=True, all_axes_max=1 << 16):
    """Build a BVH over P primitive boxes with the binned SAH (Wald 2007).

    Parameters
    ----------
    lo, hi : (P, 3) array_like
        Primitive boxes (e.g. :func:`raylab.geometry.primitives.prim_bounds`), P >= 1.
    max_leaf : int
        A node with at most this many primitives becomes a leaf when the SAH says a leaf is
        cheaper than the best split; larger nodes are always split (except below
        :data:`MAX_DEPTH`, or when all their centroids coincide and cannot be separated).
    n_bins : int
        Bins per axis (Wald: 16–32 are as good as a full sweep for practical scenes).
    c_trav, c_isect : float
        SAH costs of a traversal step and of one primitive test.
    all_axes : bool
        Bin all three axes (default) or only the axis of largest centroid extent (Wald's cheaper
        variant; ~2× faster build, slightly worse trees).
    all_axes_max : int
        Nodes with more primitives than this bin only the axis of largest centroid extent even
        when ``all_axes``: near the root the SAH picks that axis anyway (on the 1.31 M-triangle
        sphere the SAH cost is unchanged, 50.53 vs 50.56), and it saves a sixth of the build.

    Returns
    -------
    BVH
        Flattened depth-first nodes; ``prims`` lists primitive ids in leaf order.

    Notes
    -----
    Cost is O(P log P); 1.31 M triangles build in well under a second on one core
    (``benchmarks/bench_accel.py``).
    """
    lo, hi = _as_boxes(lo, hi)
    if lo.shape[0] == 0:
        raise ValueError("build_bvh: no primitives")
    max_leaf = int(max_leaf)
    n_bins = int(n_bins)
    if max_leaf < 1:
        raise ValueError(f"build_bvh: max_leaf must be >= 1, got {max_leaf}")
    if not 2 <= n_bins <= 256:
        raise ValueError(f"build_bvh: n_bins must be in [2, 256], got {n_bins}")
    if not (c_trav >= 0 and c_isect > 0):
        raise ValueError(f"build_bvh: need c_trav >= 0 and c_isect > 0, got {c_trav}, {c_isect}")
    # the big arrays come from NumPy, which backs them with huge pages (madvise); the kernel's own
    # allocations would take 4 KB pages, whose first-touch faults cost ~4 % of the build
    P = lo.shape[0]
    m = 2 * P - 1
    nlo, nhi, off, cnt, ax, prims = _build_kernel(lo, hi, max_leaf, n_bins, float(c_trav), float(c_isect),
                                                  bool(all_axes), MAX_DEPTH, int(all_axes_max), np.empty((P, 9)),
                                                  np.empty(P, np.int32), np.empty((m, 3)), np.empty((m, 3)),
                                                  np.zeros(m, np.int32), np.zeros(m, np.int32), np.zeros(m, np.int32))
    return BVH(nlo, nhi, off, cnt, ax, prims)


def reorder_prims(bvh, n_tri, n_sph=0, n_sdf=0):
    """Permutation that stores the primitives in the BVH's leaf order (for memory locality).

    Returns ``(perm, bvh2)``: new primitive ``j`` is old primitive ``perm[j]`` (so every
    per-primitive array ``a`` becomes ``a[perm]`` — for triangles ``tri_p0[perm[:n_tri]]`` etc.,
    for spheres ``sph_c[perm[n_tri:n_tri+n_sph] - n_tri]``), and ``bvh2`` is the same tree with
    ``prims`` renumbered. Each kind keeps its id block (triangles first), so the permutation only
    reorders within a block. Arrays that *store* primitive ids (``em_prim``) map old → new with
    ``np.argsort(perm)``.
    """
    P = int(n_tri) + int(n_sph) + int(n_sdf)
    prims = np.asarray(bvh.prims)
    if prims.shape != (P,) or P == 0:
        raise ValueError(f"reorder_prims: the BVH has {prims.shape[0]} prims, expected {P}")
    perm = np.empty(P, np.int64)
    for lo_id, hi_id in ((0, n_tri), (n_tri, n_tri + n_sph), (n_tri + n_sph, P)):
        sel = prims[(prims >= lo_id) & (prims < hi_id)]
        if sel.shape[0] != hi_id - lo_id:
            raise ValueError("reorder_prims: bvh.prims is not a permutation of the primitive ids")
        perm[lo_id:hi_id] = sel
    inv = np.empty(P, np.int64)
    inv[perm] = np.arange(P)
    return perm, bvh._replace(prims=inv[prims].astype(np.int32))


def attach_bvh(scene, bvh):
    """``scene`` with its ``bvh_*`` fields replaced by ``bvh`` (a :class:`BVH`) and ``bvh4_node``
    by its collapse (:func:`raylab.accel.wide.collapse_bvh4`), which the queries traverse."""
    return scene._replace(bvh_lo=bvh.lo, bvh_hi=bvh.hi, bvh_offset=bvh.offset, bvh_count=bvh.count,
                          bvh_axis=bvh.axis, bvh_prims=bvh.prims, bvh4_node=collapse_bvh4(bvh, scene.tri_p0.shape[0]))


def scene_from_triangles(v, spheres=None, max_leaf=4, n_bins=16, reorder=True, albedo=0.5, sdfs=None):
    """A minimal :class:`SceneArrays` holding only triangles (and optional spheres / SDFs), with its BVH.

    For tests, benchmarks and lecture experiments on bare geometry: one diffuse material, no
    emitters, flat shading normals, zero uvs. Scenes with materials and lights come from
    :mod:`raylab.scene` (which builds its BVH with :func:`build_bvh` as well).

    Parameters
    ----------
    v : (T, 3, 3) array_like
        Triangle vertices.
    spheres : sequence of (centre (3,), radius), optional
    sdfs : sequence of encoded SDF objects ``(row, lo, hi)``, optional
        As returned by ``raylab.geometry.sdf.<shape>(...).encode()``.
    max_leaf, n_bins : int
        Passed to :func:`build_bvh`.
    reorder : bool
        Store the primitives in leaf order (:func:`reorder_prims`). With ``reorder=True`` the
        triangle rows are permuted, so triangle ``prim`` is ``v[perm[prim]]``; the permutation is
        returned in no field, so pass ``reorder=False`` when ids must match ``v``.
    albedo : float
        Reflectance of the single diffuse material.
    """
    v = np.ascontiguousarray(v, dtype=np.float64)
    if v.ndim != 3 or v.shape[1:] != (3, 3):
        raise ValueError(f"scene_from_triangles: v must have shape (T, 3, 3), got {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError("scene_from_triangles: vertices contain NaN or inf")
    if spheres is None:
        spheres = []
    sph_c = np.array([np.asarray(c, np.float64) for c, _ in spheres], np.float64).reshape(-1, 3)
    sph_r = np.array([float(r) for _, r in spheres], np.float64)
    n_tri = v.shape[0]
    n_sph = sph_c.shape[0]
    if sdfs:
        from raylab.geometry.sdf import stack_rows
        sdf_code = stack_rows([r for r, _, _ in sdfs])
        sdf_lo = np.array([np.asarray(a, np.float64) for _, a, _ in sdfs]).reshape(-1, 3)
        sdf_hi = np.array([np.asarray(b, np.float64) for _, _, b in sdfs]).reshape(-1, 3)
    else:
        sdf_code, sdf_lo, sdf_hi = np.zeros((0, 1)), np.zeros((0, 3)), np.zeros((0, 3))
    n_sdf = sdf_code.shape[0]
    P = n_tri + n_sph + n_sdf
    if P == 0:
        raise ValueError("scene_from_triangles: no primitives")
    p0 = np.ascontiguousarray(v[:, 0])
    e1 = np.ascontiguousarray(v[:, 1] - v[:, 0])
    e2 = np.ascontiguousarray(v[:, 2] - v[:, 0])
    lo, hi = prim_bounds(p0, e1, e2, sph_c, sph_r, sdf_lo, sdf_hi)
    bvh = build_bvh(lo, hi, max_leaf=max_leaf, n_bins=n_bins)
    if reorder:
        perm, bvh = reorder_prims(bvh, n_tri, n_sph, n_sdf)
        tp = perm[:n_tri]
        p0, e1, e2 = p0[tp], e1[tp], e2[tp]
        sp_ = perm[n_tri:n_tri + n_sph] - n_tri
        sph_c, sph_r = sph_c[sp_], sph_r[sp_]
        sd_ = perm[n_tri + n_sph:] - n_tri - n_sph
        sdf_code, sdf_lo, sdf_hi = sdf_code[sd_], sdf_lo[sd_], sdf_hi[sd_]
    n = np.cross(e1, e2)
    ln = np.linalg.norm(n, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        ng = np.where(ln > 0, n / np.where(ln > 0, ln, 1.0), np.array([0.0, 0.0, 1.0]))
    ng = np.ascontiguousarray(ng)
    mat_param = np.zeros((1, MAT_NPARAM))
    mat_param[0, 0:3] = albedo
    blo = lo.min(axis=0)
    bhi = hi.max(axis=0)
    scene = scene_arrays(
        tri_p0=np.ascontiguousarray(p0), tri_e1=np.ascontiguousarray(e1), tri_e2=np.ascontiguousarray(e2),
        tri_ng=ng, tri_n=np.ascontiguousarray(np.repeat(ng[:, None, :], 3, axis=1)),
        tri_uv=np.zeros((n_tri, 3, 2)),
        sph_c=np.ascontiguousarray(sph_c), sph_r=np.ascontiguousarray(sph_r), sph_flip=np.zeros(n_sph, np.int8),
        sdf_code=np.ascontiguousarray(sdf_code), sdf_lo=np.ascontiguousarray(sdf_lo),
        sdf_hi=np.ascontiguousarray(sdf_hi),
        prim_mat=np.zeros(P, np.int32), prim_light=np.full(P, -1, np.int32),
        mat_type=np.array([MAT_DIFFUSE], np.int32), mat_flags=np.zeros(1, np.int32), mat_param=mat_param,
        mat_lobes=material_lobes([MAT_DIFFUSE], mat_param),
        em_type=np.zeros(0, np.int32), em_prim=np.zeros(0, np.int32), em_param=np.zeros((0, EM_NPARAM)),
        em_cdf=np.zeros(1), em_pmf=np.zeros(0), env_em=np.int64(-1),
        bounds_lo=blo, bounds_hi=bhi,
        bvh_lo=bvh.lo, bvh_hi=bvh.hi, bvh_offset=bvh.offset, bvh_count=bvh.count, bvh_axis=bvh.axis,
        bvh_prims=bvh.prims, bvh4_node=collapse_bvh4(bvh, n_tri))
    return scene


# ---- traversal -----------------------------------------------------------------------------------
# The queries are compiled with ``_nrt=False``: a Numba function that takes the SceneArrays tuple
# increfs each of its ~30 arrays on entry and decrefs them on exit (atomic operations through a
# non-inlined runtime call), and the refcount pruning pass only removes those pairs when nothing
# between them can raise or touch the runtime. Measured on the 5k-triangle sphere, this bookkeeping
# made a closest-hit query 3-5x slower than the traversal itself. Without the runtime the
# traversal must not allocate, hence the stacks on the machine stack (raylab.core.intrinsics.stack_i32/stack_f64).

@njit(_nrt=False)
def _traverse2(plo, phi, poff, pcnt, pprims, pp0, pe1, pe2, psc, psr, nt, ns, o, d, tmin, tmax,
          any_hit, watertight):
    """Binary-tree stack traversal over raw pointers (flags: compile-time); the baseline of
    :func:`trace_binary`. The queries traverse the BVH4 (:func:`raylab.accel.wide.traverse4`).

    Indices are unsigned: no negative-index wraparound in the inner loop. SDF primitives are
    skipped here and tested by :func:`_sdf_closest` (they are few and need the Numba runtime).
    """
    one = uint64(1)
    three = uint64(3)
    best_t = tmax
    best_prim = -1
    bb1 = 0.0
    bb2 = 0.0
    inv = safe_inv_dir(d)
    zm = zero_mask(d)
    h, t0 = ray_box_flat(plo, phi, uint64(0), o, inv, zm, tmin, tmax)
    if not h:
        return -1, np.inf, 0.0, 0.0
    stack_n = stack_i32(64)
    stack_t = stack_f64(64)
    sp = 0
    node = uint64(0)
    while True:
        c = pcnt[node]
        if c > 0:
            first = uint64(poff[node])
            for j in range(first, first + uint64(c)):
                prim = uint64(pprims[j])
                hit, t, u, v = hit_prim(prim, pp0, pe1, pe2, psc, psr, nt, ns, o, d, tmin, best_t, watertight)
                if hit:
                    if any_hit:
                        return int64(prim), t, u, v
                    best_t = t
                    best_prim = int64(prim)
                    bb1 = u
                    bb2 = v
        else:
            left = node + one
            right = uint64(poff[node])
            hl, tl = ray_box_flat(plo, phi, left * three, o, inv, zm, tmin, best_t)
            hr, tr = ray_box_flat(plo, phi, right * three, o, inv, zm, tmin, best_t)
            if hl:
                if hr:
                    # visit the nearer child first, remember the other with its entry distance
                    if tr < tl:
                        node = right
                        stack_n[sp] = left
                        stack_t[sp] = tl
                    else:
                        node = left
                        stack_n[sp] = right
                        stack_t[sp] = tr
                    sp += 1
                else:
                    node = left
                continue
            elif hr:
                node = right
                continue
        # pop the next node that can still hold a closer hit
        found = False
        while sp > 0:
            sp -= 1
            if stack_t[sp] <= best_t:
                node = uint64(stack_n[sp])
                found = True
                break
        if not found:
            break
    if best_prim < 0:
        return -1, np.inf, 0.0, 0.0
    return best_prim, best_t, bb1, bb2


@njit(_nrt=False)
def _sdf_closest(sdf, base, o, d, tmin, tmax, prim, t, b1, b2, any_hit):
    """Test the SDF objects (ids base + k) after the BVH pass, keeping the closest hit."""
    inv = safe_inv_dir(d)
    zm = zero_mask(d)
    for k in range(sdf.sdf_code.shape[0]):
        if any_hit and prim >= 0:
            break
        hb, ta, tb = ray_box_tuple((sdf.sdf_lo[k, 0], sdf.sdf_lo[k, 1], sdf.sdf_lo[k, 2]),
                                   (sdf.sdf_hi[k, 0], sdf.sdf_hi[k, 1], sdf.sdf_hi[k, 2]), o, inv, zm, tmin, t)
        if not hb:
            continue
        h, tk = intersect_sdf_view(sdf, k, o, d, tmin, t)
        if h:
            prim = base + k
            t = tk
            b1 = 0.0
            b2 = 0.0
    return prim, t, b1, b2


@njit(inline="always")
def _run(scene, o, d, tmin, tmax, any_hit, watertight):
    # The traversal gets one pointer per array: a SceneArrays argument is passed by value, field
    # by field (~250 machine words), and even 13 array arguments cost 15-20 % of a query.
    nt = scene.tri_p0.shape[0]
    ns = scene.sph_c.shape[0]
    if scene.bvh4_node.shape[0] == 0:
        prim, t, b1, b2 = -1, np.inf, 0.0, 0.0
    else:
        prim, t, b1, b2 = traverse4(data_ptr(scene.bvh4_node), data_ptr_f32(scene.bvh4_node),
                                    data_ptr(scene.bvh_prims), data_ptr(scene.tri_p0), data_ptr(scene.tri_e1),
                                    data_ptr(scene.tri_e2), data_ptr(scene.sph_c), data_ptr(scene.sph_r), uint64(nt),
                                    uint64(ns), o, d, tmin, tmax, bool(any_hit), bool(watertight))
    # bool(): the flags reach traverse4 as run-time values, so closest-hit, any-hit and the
    # watertight variants share one compiled traversal (3 s of compiling each; the run time was
    # unchanged, cbox pt-mis 0.69 against 0.67 M samples/s on one thread).
    return _sdf_pass(scene, nt + ns, o, d, tmin, tmax, prim, t, b1, b2, any_hit)


def _sdf_pass(scene, base, o, d, tmin, tmax, prim, t, b1, b2, any_hit):
    """The SDF objects after the BVH pass (``_run``); a :class:`SceneArraysNoSDF` compiles none of it."""
    if scene.sdf_code.shape[0] > 0 and not (any_hit and prim >= 0):
        prim, t, b1, b2 = _sdf_closest(sdf_view(scene), base, o, d, tmin, t if prim >= 0 else tmax,
                                       prim, t, b1, b2, any_hit)
        if prim < 0:
            t = np.inf
    return prim, t, b1, b2


@overload(_sdf_pass, inline="always")
def _ov_sdf_pass(scene, base, o, d, tmin, tmax, prim, t, b1, b2, any_hit):
    if skips_sdf(scene):
        return lambda scene, base, o, d, tmin, tmax, prim, t, b1, b2, any_hit: (prim, t, b1, b2)
    return _sdf_pass


@njit(_nrt=False)
def intersect(scene, o, d, tmin, tmax):
    """Closest hit of the ray o + t·d, t in [tmin, tmax], with the scene (BVH traversal, §6).

    Returns
    -------
    (prim, t, b1, b2)
        ``prim = -1`` and ``t = inf`` on a miss; ``b1, b2`` triangle barycentrics (0 for
        spheres and SDFs). Feed them to :func:`raylab.geometry.primitives.surface_at`.
    """
    return _run(scene, o, d, tmin, tmax, False, False)


@njit(_nrt=False)
def occluded(scene, o, d, tmin, tmax):
    """True if anything intersects the ray for t in [tmin, tmax] (any hit, early exit; shadow rays)."""
    prim, t, b1, b2 = _run(scene, o, d, tmin, tmax, True, False)
    return prim >= 0


@njit(_nrt=False)
def intersect_watertight(scene, o, d, tmin, tmax):
    """:func:`intersect` with the watertight triangle test (Woop et al. 2013): no leaks."""
    return _run(scene, o, d, tmin, tmax, False, True)


@njit(_nrt=False)
def occluded_watertight(scene, o, d, tmin, tmax):
    """:func:`occluded` with the watertight triangle test."""
    prim, t, b1, b2 = _run(scene, o, d, tmin, tmax, True, True)
    return prim >= 0


# ---- batch queries (tests, benchmarks, lectures) --------------------------------------------------

CHUNK = 1024
"""Rays per work item of the batch queries (:func:`trace`), each traversed one way (``mode``)."""
COHERENT_DIR = 0.05
COHERENT_ORG = 0.01
"""A chunk is coherent when consecutive rays differ on average by less than COHERENT_DIR in
unit direction (L1) and COHERENT_ORG·(scene extent) in origin (L1): camera rays in pixel order
(~1e-3 at 1024²) are, random or bounced rays (~1) are not."""
STREAM_MIN_BYTES = 4 << 20
"""Interleave incoherent rays only in scenes whose BVH4 and triangles take at least this much
memory (twice this machine's 2 MB L2 per core): in a scene that stays in cache there are no
misses to overlap, and interleaving cost 15–20 % on random rays at 1 280 triangles (0.2 MB) and
broke even at 20 480 (2.2 MB; ``raylab bench-accel``)."""


@njit(_nrt=False)
def _chunk_coherent(O, D, lo, hi, extent):
    """Mean L1 change of unit direction and origin between consecutive rays of [lo, hi) against
    COHERENT_DIR and COHERENT_ORG·extent."""
    if hi - lo < 2:
        return True
    dd = 0.0
    do = 0.0
    ip = 1.0 / math.sqrt(D[lo, 0] * D[lo, 0] + D[lo, 1] * D[lo, 1] + D[lo, 2] * D[lo, 2])
    for i in range(lo + 1, hi):
        ic = 1.0 / math.sqrt(D[i, 0] * D[i, 0] + D[i, 1] * D[i, 1] + D[i, 2] * D[i, 2])
        for a in range(3):
            dd += abs(D[i, a] * ic - D[i - 1, a] * ip)
            do += abs(O[i, a] - O[i - 1, a])
        ip = ic
    m = hi - lo - 1
    return dd < COHERENT_DIR * m and do < COHERENT_ORG * extent * m


MODES = {"auto": -1, "single": 0, "packet": 1, "stream": 2}
"""Traversal modes of the batch queries (:func:`trace`)."""
STRIP = 8
"""Rays per packet when the rays come as a flat list (consecutive rays; 8 measured best)."""
TILE = 4
"""Packets of TILE × TILE rays when the rays come as an image (H, W, 3)."""


@njit(_nrt=False)
def _trace_single(scene, O, D, tmin, tmax, i, prim, t, b1, b2, any_hit, watertight):
    prim[i], t[i], b1[i], b2[i] = _run(scene, (O[i, 0], O[i, 1], O[i, 2]), (D[i, 0], D[i, 1], D[i, 2]), tmin[i],
                                       tmax[i], any_hit, watertight)


@njit(_nrt=False)
def _trace_packet(scene, O, D, tmin, tmax, idx, n, prim, t, b1, b2, any_hit, watertight):
    ok = traverse4_packet(data_ptr(scene.bvh4_node), data_ptr_f32(scene.bvh4_node), data_ptr(scene.bvh_prims),
                          data_ptr(scene.tri_p0), data_ptr(scene.tri_e1), data_ptr(scene.tri_e2),
                          data_ptr(scene.sph_c), data_ptr(scene.sph_r), uint64(scene.tri_p0.shape[0]),
                          uint64(scene.sph_c.shape[0]), O, D, tmin, tmax, idx, n, prim, t, b1, b2, watertight)
    if not ok:     # mixed direction signs (rays around an axis): one at a time
        for j in range(n):
            _trace_single(scene, O, D, tmin, tmax, idx[j], prim, t, b1, b2, any_hit, watertight)


@pjit
def _chunk_modes(O, D, size, mode, extent, big, bvh_only, any_hit):
    """The traversal of each chunk of ``size`` rays (MODES values; ``mode`` −1: chosen here)."""
    n = O.shape[0]
    out = np.empty((n + size - 1) // size, np.int8)
    for c in prange(out.shape[0]):
        how = mode
        if how < 0:
            how = 1 if _chunk_coherent(O, D, c * size, min(n, (c + 1) * size), extent) else (2 if big else 0)
        # the interleaved and packet traversals have no SDF pass (_run tests SDF objects after the
        # BVH), the packets no any-hit queries: those chunks take the one-ray path
        if not bvh_only or (how == 1 and any_hit):
            how = 0
        out[c] = how
    return out


# One kernel per traversal, each run over its chunks: a first query compiles only the
# traversals it uses (all three in one kernel took 50 s to compile cold).

@pjit
def _batch_single(scene, O, D, tmin, tmax, prim, t, b1, b2, any_hit, watertight, chunks, size):
    n = O.shape[0]
    for j in prange(chunks.shape[0]):
        for i in range(chunks[j] * size, min(n, (chunks[j] + 1) * size)):
            _trace_single(scene, O, D, tmin, tmax, i, prim, t, b1, b2, any_hit, watertight)


@njit(inline="always")
def trace_stream(scene, O, D, tmin, tmax, lo, hi, prim, t, b1, b2, any_hit, watertight):
    """Rays ``lo … hi − 1`` of ``O``, ``D`` (N, 3), ``tmin``, ``tmax`` (N,) through
    :func:`~raylab.accel.wide.traverse4_stream` (interleaved, the hits of :func:`intersect` /
    :func:`occluded` for any-hit), into ``prim, t, b1, b2``. The BVH's primitives only: a scene
    with SDF objects needs :func:`intersect`."""
    traverse4_stream(data_ptr(scene.bvh4_node), data_ptr_f32(scene.bvh4_node), data_ptr(scene.bvh_prims),
                     data_ptr(scene.tri_p0), data_ptr(scene.tri_e1), data_ptr(scene.tri_e2),
                     data_ptr(scene.sph_c), data_ptr(scene.sph_r), uint64(scene.tri_p0.shape[0]),
                     uint64(scene.sph_c.shape[0]), O, D, tmin, tmax, lo, hi, prim, t, b1, b2, any_hit, watertight)


@pjit
def _batch_stream(scene, O, D, tmin, tmax, prim, t, b1, b2, any_hit, watertight, chunks, size):
    n = O.shape[0]
    for j in prange(chunks.shape[0]):
        trace_stream(scene, O, D, tmin, tmax, chunks[j] * size, min(n, (chunks[j] + 1) * size), prim, t, b1, b2,
                     any_hit, watertight)


@pjit
def _batch_packet(scene, O, D, tmin, tmax, prim, t, b1, b2, any_hit, watertight, chunks, size, width):
    # packets of TILE × TILE rays of a band of TILE image rows (width > 0), else of STRIP
    # consecutive rays
    n = O.shape[0]
    for j in prange(chunks.shape[0]):
        lo = chunks[j] * size
        hi = min(n, lo + size)
        idx = stack_i64(16)   # PACKET
        if width > 0:
            rows = (hi - lo) // width
            for x0 in range(0, width, TILE):
                k = int64(0)
                for y in range(rows):
                    for x in range(x0, min(width, x0 + TILE)):
                        idx[k] = lo + y * width + x
                        k += 1
                _trace_packet(scene, O, D, tmin, tmax, idx, k, prim, t, b1, b2, any_hit, watertight)
        else:
            for p0 in range(lo, hi, STRIP):
                k = int64(min(STRIP, hi - p0))
                for q in range(k):
                    idx[q] = p0 + q
                _trace_packet(scene, O, D, tmin, tmax, idx, k, prim, t, b1, b2, any_hit, watertight)


@pjit
def _trace_kernel_binary(scene, O, D, tmin, tmax, prim, t, b1, b2):
    nt = uint64(scene.tri_p0.shape[0])
    ns = uint64(scene.sph_c.shape[0])
    for i in prange(O.shape[0]):
        p, ti, u, v = _traverse2(data_ptr(scene.bvh_lo), data_ptr(scene.bvh_hi), data_ptr(scene.bvh_offset),
                                 data_ptr(scene.bvh_count), data_ptr(scene.bvh_prims), data_ptr(scene.tri_p0),
                                 data_ptr(scene.tri_e1), data_ptr(scene.tri_e2), data_ptr(scene.sph_c),
                                 data_ptr(scene.sph_r), nt, ns, (O[i, 0], O[i, 1], O[i, 2]),
                                 (D[i, 0], D[i, 1], D[i, 2]), tmin[i], tmax[i], False, False)
        prim[i] = p
        t[i] = ti
        b1[i] = u
        b2[i] = v


def empty_hits(n):
    """Output arrays ``(prim, t, b1, b2)`` of a batch closest-hit query of ``n`` rays."""
    return np.empty(n, np.int64), np.empty(n), np.empty(n), np.empty(n)


@njit
def _first_bad_ray(O, D, tmin, tmax):
    """``(kind, ray)`` of the first invalid ray, kind 0 when all are valid: 1 a NaN/inf origin
    or direction, 2 a zero direction, 3 a NaN tmin/tmax (one pass instead of five NumPy ones:
    the checks cost a third of a query of a small scene)."""
    for i in range(O.shape[0]):
        zero = True
        for a in range(3):
            if not (np.isfinite(O[i, a]) and np.isfinite(D[i, a])):
                return 1, i
            zero = zero and D[i, a] == 0.0
        if zero:
            return 2, i
        if np.isnan(tmin[i]) or np.isnan(tmax[i]):
            return 3, i
    return 0, -1


def as_rays(o, d, tmin=0.0, tmax=np.inf, name="trace"):
    """Validate and broadcast ray arrays: returns contiguous (N, 3) O, D and (N,) tmin, tmax."""
    O = np.asarray(o, dtype=np.float64)
    D = np.asarray(d, dtype=np.float64)
    if O.shape[-1:] != (3,) or D.shape[-1:] != (3,):
        raise ValueError(f"{name}: ray origins and directions need a last axis of size 3, got {O.shape}, {D.shape}")
    O, D = np.broadcast_arrays(O.reshape(-1, 3), D.reshape(-1, 3))
    n = O.shape[0]
    O = np.ascontiguousarray(O)
    D = np.ascontiguousarray(D)
    # one per ray, also when given in the rays' image shape (H, W)
    tmin = np.ascontiguousarray(np.broadcast_to(np.ravel(np.asarray(tmin, np.float64)), (n,)))
    tmax = np.ascontiguousarray(np.broadcast_to(np.ravel(np.asarray(tmax, np.float64)), (n,)))
    kind, i = _first_bad_ray(O, D, tmin, tmax)
    if kind:
        what = {1: "origin/direction contains NaN or inf", 2: "direction is zero", 3: "tmin/tmax is NaN"}[kind]
        raise ValueError(f"{name}: ray {i}: {what} (o = {O[i].tolist()}, d = {D[i].tolist()}, "
                         f"tmin = {tmin[i]}, tmax = {tmax[i]})")
    return O, D, tmin, tmax


_TRAVERSED = ("bvh4_node", "bvh_lo", "bvh_hi", "bvh_offset", "bvh_count", "bvh_prims", "tri_p0", "tri_e1", "tri_e2",
              "sph_c", "sph_r")


def check_scene_arrays(scene):
    """Raise ValueError unless the arrays the traversal reads by pointer are C-contiguous and consistent."""
    if not isinstance(scene, SceneArrays):
        raise ValueError(f"expected a SceneArrays, got {type(scene).__name__}")
    if isinstance(scene, SceneArraysNoSDF) and scene.sdf_code.shape[0]:
        raise ValueError(f"a SceneArraysNoSDF holds {scene.sdf_code.shape[0]} SDF objects, which its kernels skip; "
                         "expected raylab.scene.arrays.scene_arrays(...) or SceneArrays(...)")
    for f in _TRAVERSED:
        a = getattr(scene, f)
        if not isinstance(a, np.ndarray) or not a.flags.c_contiguous:
            raise ValueError(f"SceneArrays.{f} must be a C-contiguous numpy array (np.ascontiguousarray)")
    n = scene.bvh_lo.shape[0]
    if scene.bvh_hi.shape != (n, 3) or scene.bvh_offset.shape != (n,) or scene.bvh_count.shape != (n,):
        raise ValueError("SceneArrays.bvh_* arrays have inconsistent shapes")
    if scene.bvh4_node.dtype != np.int32 or scene.bvh4_node.ndim != 2 or scene.bvh4_node.shape[1] != ROW:
        raise ValueError(f"SceneArrays.bvh4_node must be int32 (N, {ROW}) rows of raylab.accel.wide.collapse_bvh4")
    if (scene.bvh4_node.shape[0] == 0) != (n == 0):
        raise ValueError("SceneArrays.bvh4_node does not match the binary BVH (attach_bvh sets both)")
    P = scene.tri_p0.shape[0] + scene.sph_c.shape[0] + scene.sdf_code.shape[0]
    if scene.bvh_prims.shape != (P if n else scene.bvh_prims.shape[0],):
        raise ValueError(f"SceneArrays.bvh_prims has {scene.bvh_prims.shape[0]} entries for {P} primitives")


def _batch(scene, o, d, tmin, tmax, watertight, mode, any_hit, name):
    check_scene_arrays(scene)
    if mode not in MODES:
        raise ValueError(f"{name}: mode must be one of {sorted(MODES)}, got {mode!r}")
    # rays as an image (H, W, 3): square packets, work items of TILE rows (at least 8 of them, so
    # that the threads have work to share; a flatter image is taken as a list)
    shape = np.broadcast_shapes(np.shape(o), np.shape(d))
    width = shape[1] if len(shape) == 3 and shape[0] >= 8 * TILE else 0
    O, D, t0, t1 = as_rays(o, d, tmin, tmax, name)
    prim, t, b1, b2 = empty_hits(O.shape[0])
    extent = float(np.max(scene.bounds_hi - scene.bounds_lo)) if scene.bvh4_node.shape[0] else 0.0
    big = scene.bvh4_node.nbytes + 3 * scene.tri_p0.nbytes >= STREAM_MIN_BYTES
    # bands of TILE image rows, else CHUNK consecutive rays
    size = TILE * width if width > 0 else CHUNK
    bvh_only = scene.sdf_code.shape[0] == 0 and scene.bvh4_node.shape[0] > 0
    modes = _chunk_modes(O, D, size, MODES[mode], extent if np.isfinite(extent) else 0.0, big, bvh_only, any_hit)
    args = (scene, O, D, t0, t1, prim, t, b1, b2, any_hit, bool(watertight))
    for how, kernel in ((0, _batch_single), (1, _batch_packet), (2, _batch_stream)):
        chunks = np.flatnonzero(modes == how)
        if chunks.size:
            kernel(*args, chunks, size, *((width,) if how == 1 else ()))
    return prim, t, b1, b2


def trace(scene, o, d, tmin=0.0, tmax=np.inf, watertight=False, mode="auto"):
    """Closest hits of many rays (parallel over rays): returns ``(prim, t, b1, b2)`` arrays of
    one entry per ray (flattened).

    ``o``, ``d`` are (N, 3), or an image of rays (H, W, 3), or broadcastable; ``tmin``/``tmax``
    scalars or one per ray. ``prim = -1`` and ``t = inf`` for misses. ``watertight=True`` uses
    :func:`intersect_watertight`.

    ``mode`` says how each chunk of rays is traversed (the closest hits are the same in every
    mode; a different primitive may be reported among ones hit at exactly the same t):

    * ``"single"``: one ray at a time (:func:`intersect`, what the renderer does per path);
    * ``"packet"``: coherent rays in packets (:func:`~raylab.accel.wide.traverse4_packet`):
      4×4 rays of an image (at least 32 rows), else 8 consecutive rays;
    * ``"stream"``: 16 rays interleaved (:func:`~raylab.accel.wide.traverse4_stream`), for
      incoherent rays in a scene bigger than the caches, whose traversal waits on memory;
    * ``"auto"``: packets for chunks whose consecutive rays are alike (:data:`COHERENT_DIR`:
      camera rays in pixel order), else ``stream`` in a big scene (:data:`STREAM_MIN_BYTES`),
      else ``single`` — like Embree's coherent / incoherent query flags, but chosen per chunk.
    """
    return _batch(scene, o, d, tmin, tmax, watertight, mode, False, "trace")


def trace_binary(scene, o, d, tmin=0.0, tmax=np.inf):
    """:func:`trace` through the binary tree (``bvh_*``) instead of the BVH4: the baseline the
    wide layout is measured against (``raylab bench-accel``). Triangles and spheres only."""
    check_scene_arrays(scene)
    if scene.bvh_lo.shape[0] == 0 or scene.n_sdf:
        raise ValueError("trace_binary: needs a non-empty scene without SDF objects")
    O, D, t0, t1 = as_rays(o, d, tmin, tmax, "trace_binary")
    prim, t, b1, b2 = empty_hits(O.shape[0])
    _trace_kernel_binary(scene, O, D, t0, t1, prim, t, b1, b2)
    return prim, t, b1, b2


def trace_occluded(scene, o, d, tmin=0.0, tmax=np.inf, watertight=False, mode="auto"):
    """Any-hit (:func:`occluded`) of many rays: a bool array, one entry per ray; ``mode`` as in
    :func:`trace` (packets are not used for any-hit queries: ``"packet"`` traces one ray at a
    time)."""
    return _batch(scene, o, d, tmin, tmax, watertight, mode, True, "trace_occluded")[0] >= 0


def bvh_stats(bvh):
    """Node count, leaf count, depth, mean/max leaf size and the SAH cost (c_trav = c_isect = 1)."""
    lo, hi, off, cnt = bvh.lo, bvh.hi, bvh.offset, bvh.count
    n = lo.shape[0]
    depth = np.zeros(n, np.int64)
    for i in range(n):
        if cnt[i] == 0:
            depth[i + 1] = depth[i] + 1
            depth[off[i]] = depth[i] + 1
    ext = hi - lo
    area = ext[:, 0] * ext[:, 1] + ext[:, 1] * ext[:, 2] + ext[:, 2] * ext[:, 0]
    a0 = area[0] if area[0] > 0 else 1.0
    leaf = cnt > 0
    sah = float((area[~leaf].sum() + (area[leaf] * cnt[leaf]).sum()) / a0)
    return {"nodes": int(n), "leaves": int(leaf.sum()), "depth": int(depth.max()),
            "mean_leaf": float(cnt[leaf].mean()), "max_leaf": int(cnt[leaf].max()), "sah_cost": sah}
