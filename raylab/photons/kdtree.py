"""The photon map's kd-tree: left-balanced, stored as an implicit heap (Lecture §14).

The slide's two procedures, in the order a photon map uses them:

``balance(points)``
    Find the bounding box of the points; the split dimension is the box's largest; take the
    median in that dimension; the points below go to the left subtree, those above to the right;
    the median is the node. Recurse. The tree is stored as a heap: the root in slot 1, the
    children of slot p in 2p and 2p + 1, no pointers. The "median" is the element of rank
    ``left_size(n)`` (not n/2): then every subtree is a complete binary tree filled from the
    left, and slots 1..N are all used for any N (Jensen's *left-balanced* tree [1]_ §6.3, [2]_).

``locate_photons(p)``
    If p has children: δ = signed distance from the query to p's splitting plane; search the
    child on the query's side first and the other only if δ² < d²; then the photon in p itself:
    if its squared distance is below d², insert it into a max-heap of the k nearest; once the
    heap is full, d² is the squared distance of the heap's root (the farthest of the k).

Here :func:`knn` is that search made iterative (an explicit stack of deferred far children on
the machine stack, no recursion and no allocation) and :func:`radius_search` is the
fixed-radius query of the same traversal. ``balance_py`` / ``locate_photons_py`` are the slide
transcribed literally into Python (tests check the jitted versions against them) and
:func:`locate_trace` records a 2-D search step by step for the lecture script.

Layout — :class:`PhotonTree`
    ``pos`` (N+1, 3) float32 positions in heap order (slot 0 unused), ``axis`` (N+1,) int8 split
    axis of each interior slot (-1 for leaves and slot 0), ``index`` (N+1,) int32 the input row of
    each slot (-1 in slot 0), ``n`` = N. A slot p is interior when 2p ≤ N; its right child exists
    when 2p + 1 ≤ N (in a left-balanced heap only slot N // 2 can miss it).

Exactness
    Positions are stored as float32 (the photon record's precision); distances are computed in
    float64 from them, as dx·dx + dy·dy + dz·dz with dx = q_x − p_x. The prune test is exact: a
    point on the far side of a plane has a squared distance ≥ δ² also in floating point (the
    subtraction and the square are monotone). So the k nearest and the radius sets are exactly
    those of brute force on the float32 points. k-NN keeps points with d² strictly below the
    bound (``max_d2``, then the heap root), like ``cKDTree.query(distance_upper_bound=…)``; the
    radius query keeps d² ≤ r², like ``cKDTree.query_ball_point``.

Measured
    ``raylab bench-knn`` (1 M photons on the surfaces of a Cornell box, 100 k queries on the same
    surfaces, k = 50, one thread, AMD EPYC, a shared machine, two runs): build 0.30 s against
    ``cKDTree(points)`` 0.52–0.54 s; k-NN in a jitted gather loop 140–146 k queries/s against
    ``cKDTree.query(q, k=50, workers=1)`` 67–69 k (2.1×); with the queries in Morton order
    175 k against 136 k (1.3×); the radius query (r = median k-th neighbour distance) 392–413 k
    against 115–127 k queries/s of ``query_ball_point(..., return_length=True)``. A uniform
    cloud in the unit cube (``--scene cloud``): k-NN 108 k against 47 k queries/s. About 200 nodes
    are visited per query; prefetching the next two levels gave 1.3×.

References
----------
.. [1] H. W. Jensen, "Realistic Image Synthesis Using Photon Mapping", A K Peters, 2001, §6.3
       and appendix B (the photon map implementation).
.. [2] H. W. Jensen, "Global illumination using photon maps", Rendering Techniques '96.
.. [3] J. L. Bentley, "Multidimensional binary search trees used for associative searching",
       CACM 18(9), 1975.
"""
import heapq
import math
from typing import NamedTuple

import numpy as np
from numba import prange

from raylab._jit import njit, pjit
from raylab.core.intrinsics import data_ptr, prefetch, stack_f64, stack_i32

STACK = 64          # depth bound of a heap of up to 2^63 photons: one deferred child per level


class PhotonTree(NamedTuple):
    """Left-balanced kd-tree as an implicit heap (see the module docstring)."""
    pos: np.ndarray     # (N+1, 3) float32, heap order, slot 0 unused
    axis: np.ndarray    # (N+1,) int8 split axis of interior slots, -1 for leaves
    index: np.ndarray   # (N+1,) int32 input row of each slot
    n: int              # N


# ---- balance ---------------------------------------------------------------------------------------

@njit(_nrt=False)
def left_size(n):
    """Size of the left subtree of a left-balanced (complete, filled from the left) tree of n nodes.

    With 2^h ≤ n < 2^(h+1) the levels 0..h−1 are full and the last level holds
    L = n − (2^h − 1) nodes; the left subtree gets 2^(h−1) − 1 nodes of the full levels and the
    first min(L, 2^(h−1)) of the last one.
    """
    if n <= 1:
        return 0
    h = 0
    while (2 << h) <= n:
        h += 1
    half = 1 << (h - 1)
    last = n - ((1 << h) - 1)
    return half - 1 + min(last, half)


@njit
def _swap(c, idx, i, j):
    for a in range(3):
        t = c[a, i]
        c[a, i] = c[a, j]
        c[a, j] = t
    t = idx[i]
    idx[i] = idx[j]
    idx[j] = t


@njit
def _select(c, idx, ax, lo, hi, kth):
    """nth_element: reorder columns lo..hi−1 of (c, idx) so that column kth holds the element of
    that rank along axis ``ax``, the ones before it ≤ it and the ones after ≥ it.

    Quickselect with a median-of-three pivot and Hoare partitioning (equal keys are swapped,
    so duplicates split evenly); after 2·log2(n) + 8 rounds without finishing it sorts the rest
    (introselect's guard against O(n²)). Deterministic: a function of the input order.
    """
    key = c[ax]
    left = lo
    right = hi - 1
    rounds = 0
    limit = 2 * int(math.log2(hi - lo + 1)) + 8
    while right > left:
        rounds += 1
        if rounds > limit:
            order = np.argsort(key[left:right + 1], kind="mergesort")
            cc = c[:, left:right + 1].copy()
            ii = idx[left:right + 1].copy()
            for t in range(order.shape[0]):
                for a in range(3):
                    c[a, left + t] = cc[a, order[t]]
                idx[left + t] = ii[order[t]]
            return
        mid = (left + right) >> 1
        # median of three into key[mid]
        if key[mid] < key[left]:
            _swap(c, idx, mid, left)
        if key[right] < key[left]:
            _swap(c, idx, right, left)
        if key[right] < key[mid]:
            _swap(c, idx, right, mid)
        pivot = key[mid]
        i = left
        j = right
        while i <= j:
            while key[i] < pivot:
                i += 1
            while key[j] > pivot:
                j -= 1
            if i <= j:
                _swap(c, idx, i, j)
                i += 1
                j -= 1
        # now [left..j] ≤ pivot, [i..right] ≥ pivot, and j < t < i equals the pivot
        if kth <= j:
            right = j
        elif kth >= i:
            left = i
        else:
            return


@njit
def _balance_kernel(points):
    N = points.shape[0]
    c = np.empty((3, N), np.float32)          # coordinates, permuted in place (sequential access)
    idx = np.empty(N, np.int32)
    for i in range(N):
        for a in range(3):
            c[a, i] = points[i, a]
        idx[i] = i
    pos = np.zeros((N + 1, 3), np.float32)
    axis = np.full(N + 1, -1, np.int8)
    index = np.full(N + 1, -1, np.int32)
    if N == 0:
        return pos, axis, index
    st_slot = np.empty(4 * STACK, np.int64)
    st_lo = np.empty(4 * STACK, np.int64)
    st_hi = np.empty(4 * STACK, np.int64)
    st_slot[0] = 1
    st_lo[0] = 0
    st_hi[0] = N
    sp = 1
    while sp > 0:
        sp -= 1
        p = st_slot[sp]
        lo = st_lo[sp]
        hi = st_hi[sp]
        n = hi - lo
        if n == 1:
            m = lo
        else:
            # Find the bounding box; split dimension = the box's largest
            blo0 = bhi0 = c[0, lo]
            blo1 = bhi1 = c[1, lo]
            blo2 = bhi2 = c[2, lo]
            for i in range(lo + 1, hi):
                x = c[0, i]
                y = c[1, i]
                z = c[2, i]
                blo0 = min(blo0, x)
                bhi0 = max(bhi0, x)
                blo1 = min(blo1, y)
                bhi1 = max(bhi1, y)
                blo2 = min(blo2, z)
                bhi2 = max(bhi2, z)
            e0 = bhi0 - blo0
            e1 = bhi1 - blo1
            e2 = bhi2 - blo2
            ax = 0
            if e1 > e0:
                ax = 1
            if e2 > max(e0, e1):
                ax = 2
            # Median in that dimension (the rank that keeps the heap left-balanced)
            m = lo + left_size(n)
            _select(c, idx, ax, lo, hi, m)
            axis[p] = ax
            # s2 = above -> node.right, s1 = below -> node.left
            if m + 1 < hi:
                st_slot[sp] = 2 * p + 1
                st_lo[sp] = m + 1
                st_hi[sp] = hi
                sp += 1
            st_slot[sp] = 2 * p
            st_lo[sp] = lo
            st_hi[sp] = m
            sp += 1
        for a in range(3):
            pos[p, a] = c[a, m]
        index[p] = idx[m]
    return pos, axis, index


def balance(points):
    """Build the left-balanced kd-tree of ``points`` (N, 3) as an implicit heap.

    Parameters
    ----------
    points : (N, 3) float32 or float64 array; stored rounded to float32.

    Returns
    -------
    PhotonTree
        ``pos`` (N+1, 3) float32, ``axis`` (N+1,) int8, ``index`` (N+1,) int32, ``n``.

    Notes
    -----
    Iterative (explicit stack), one O(n) selection per node, O(N log N) in all; a pure function
    of the input (same points in the same order give the same heap). Lecture §14, the slide's
    ``balance``; [Jensen01 §6.3].
    """
    pts = np.asarray(points)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"balance: points must have shape (N, 3), got {pts.shape}")
    if pts.dtype not in (np.float32, np.float64):
        pts = pts.astype(np.float64)
    pts = np.ascontiguousarray(pts)
    if not np.all(np.isfinite(pts)):
        raise ValueError("balance: points must be finite")
    pos, axis, index = _balance_kernel(pts)
    return PhotonTree(pos, axis, index, int(pts.shape[0]))


# ---- the max-heap of the k nearest -----------------------------------------------------------------

@njit(_nrt=False, inline="always")
def _sift_down(hd, hs, count, i):
    """Restore the max-heap property below entry i (entries 0..count−1)."""
    d = hd[i]
    s = hs[i]
    while True:
        c = 2 * i + 1
        if c >= count:
            break
        if c + 1 < count and hd[c + 1] > hd[c]:
            c += 1
        if hd[c] <= d:
            break
        hd[i] = hd[c]
        hs[i] = hs[c]
        i = c
    hd[i] = d
    hs[i] = s


@njit(_nrt=False)
def _heapify(hd, hs, count):
    for i in range(count // 2 - 1, -1, -1):
        _sift_down(hd, hs, count, i)


@njit(_nrt=False, inline="always")
def _prefetch_rows(ptr, start, count):
    """Prefetch the cache lines of ptr[start : start + count] (float32: 16 per 64-byte line)."""
    for off in range(0, count, 16):
        prefetch(ptr, start + off)
    prefetch(ptr, start + count - 1)


# ---- locate_photons --------------------------------------------------------------------------------

@njit(_nrt=False)
def locate_slots(pos, axis, n, qx, qy, qz, k, max_d2, heap_d2, heap_slot):
    """The k-NN search on any C-contiguous (N+1, W ≥ 3) float32 position array in heap order:
    heap SLOTS out.

    The kernel behind :func:`knn` and the layout gathers (a photon record viewed as float32
    words has its position in words 0..2). Returns ``(count, d2_farthest)``; see :func:`knn`.
    Each visit prefetches the rows of its grandchildren and great-grandchildren (4p…4p+3,
    8p…8p+7, every cache line of them): the deep levels of a heap of a million photons are
    cache misses, and fetching them two levels ahead measured 1.3× more queries per second
    (1 M photons, k = 50; every line rather than the first and last: +4 % on the tree's 12-byte
    rows, +12 % on the 40-byte float32 records).
    """
    if n < 1 or k < 1:
        return 0, 0.0
    ptr = data_ptr(pos)
    W = pos.shape[1]
    st_p = stack_i32(64)
    st_d = stack_f64(64)
    sp = 0
    count = 0
    d2max = max_d2
    p = 1
    while True:
        # visit p, then go down its near side, deferring the far side
        while True:
            if 4 * p <= n:                     # the next two levels' cache lines, ahead of the descent
                _prefetch_rows(ptr, 4 * p * W, 4 * W)
                if 8 * p <= n:
                    _prefetch_rows(ptr, 8 * p * W, 8 * W)
            dx = qx - np.float64(pos[p, 0])
            dy = qy - np.float64(pos[p, 1])
            dz = qz - np.float64(pos[p, 2])
            c = 2 * p
            near = n + 1
            if c <= n:
                a = axis[p]
                delta = dx if a == 0 else (dy if a == 1 else dz)   # query − plane: δ < 0 is the left side
                if delta < 0.0:
                    near = c
                    far = c + 1
                else:
                    near = c + 1
                    far = c
                dd = delta * delta
                if far <= n and dd < d2max:                        # far side only if δ² < d²
                    st_p[sp] = far
                    st_d[sp] = dd
                    sp += 1
            # the photon of node p: insert into the max heap h if δ² < d²
            d2 = dx * dx + dy * dy + dz * dz
            if d2 < d2max:
                if count < k:                  # filling: append, heapify once full
                    heap_d2[count] = d2
                    heap_slot[count] = p
                    count += 1
                    if count == k:
                        _heapify(heap_d2, heap_slot, k)
                        d2max = heap_d2[0]
                else:                          # replace the farthest; d² = the new root's
                    heap_d2[0] = d2
                    heap_slot[0] = p
                    _sift_down(heap_d2, heap_slot, k, 0)
                    d2max = heap_d2[0]
            if near > n:
                break
            p = near
        # the deepest deferred far side that can still hold something closer than d²
        found = False
        while sp > 0:
            sp -= 1
            if st_d[sp] < d2max:
                p = st_p[sp]
                found = True
                break
        if not found:
            break
    if count == 0:
        return 0, 0.0
    if count < k:
        _heapify(heap_d2, heap_slot, count)
    return count, heap_d2[0]


@njit(_nrt=False)
def knn(tree, qx, qy, qz, k, max_d2, heap_d2, heap_idx):
    """The k nearest points of the tree to (qx, qy, qz) with squared distance < ``max_d2``.

    Parameters
    ----------
    tree : PhotonTree
    qx, qy, qz : float, the query point (float64 arithmetic)
    k : int ≥ 1
    max_d2 : float, squared search radius bound (``np.inf`` for none); strict: d² < max_d2
    heap_d2 : float64[≥ k] scratch; on return ``heap_d2[:count]`` the squared distances
    heap_idx : int64[≥ k] scratch; on return ``heap_idx[:count]`` the input rows (``tree.index``)

    Returns
    -------
    (count, d2_farthest) : the number found (≤ k) and the largest of their squared distances
        (0.0 when none). The entries are in max-heap order: entry 0 is the farthest, the rest
        unsorted (:func:`knn_batch` sorts them).

    Notes
    -----
    Allocates nothing (``_nrt=False``): the stack of deferred far children lives on the
    machine stack. Between points at exactly the same distance the traversal order decides
    which are kept; it is deterministic. Lecture §14, ``locate_photons``; [Jensen01 §6.3].
    """
    count, d2f = locate_slots(tree.pos, tree.axis, tree.n, qx, qy, qz, k, max_d2, heap_d2, heap_idx)
    index = tree.index
    for i in range(count):
        heap_idx[i] = index[heap_idx[i]]
    return count, d2f


@njit(_nrt=False)
def radius_search(tree, qx, qy, qz, r2, out_idx, stack):
    """All points with squared distance ≤ ``r2`` from (qx, qy, qz), like ``cKDTree.query_ball_point``.

    Writes the input rows of the first ``len(out_idx)`` found (in traversal order) to
    ``out_idx`` and returns the TOTAL number found, so a caller whose buffer was too small can
    grow it and ask again. ``stack`` is int64 scratch of length ≥ 64 (the tree depth bound).
    Allocates nothing.
    """
    n = tree.n
    if n < 1:
        return 0
    pos = tree.pos
    axis = tree.axis
    index = tree.index
    cap = out_idx.shape[0]
    ptr = data_ptr(pos)
    W = 3
    count = 0
    sp = 0
    stack[0] = 1
    sp = 1
    while sp > 0:
        sp -= 1
        p = stack[sp]
        while True:
            if 4 * p <= n:                     # the next two levels' cache lines, ahead of the descent
                _prefetch_rows(ptr, 4 * p * W, 4 * W)
                if 8 * p <= n:
                    _prefetch_rows(ptr, 8 * p * W, 8 * W)
            dx = qx - np.float64(pos[p, 0])
            dy = qy - np.float64(pos[p, 1])
            dz = qz - np.float64(pos[p, 2])
            c = 2 * p
            near = n + 1
            if c <= n:
                a = axis[p]
                delta = dx if a == 0 else (dy if a == 1 else dz)
                if delta < 0.0:
                    near = c
                    far = c + 1
                else:
                    near = c + 1
                    far = c
                if far <= n and delta * delta <= r2:
                    stack[sp] = far
                    sp += 1
            if dx * dx + dy * dy + dz * dz <= r2:
                if count < cap:
                    out_idx[count] = index[p]
                count += 1
            if near > n:
                break
            p = near
    return count


# ---- batch drivers (tests, benchmarks) ---------------------------------------------------------

@njit(_nrt=False)
def _sort_pairs(d, i, m):
    """Insertion sort of the first m (d, i) pairs by d, then i: a deterministic order for ties."""
    for a in range(1, m):
        x = d[a]
        y = i[a]
        b = a - 1
        while b >= 0 and (d[b] > x or (d[b] == x and i[b] > y)):
            d[b + 1] = d[b]
            i[b + 1] = i[b]
            b -= 1
        d[b + 1] = x
        i[b + 1] = y


_CHUNK = 256


@pjit
def _knn_batch_kernel(tree, Q, k, max_d2, D2, IDX):
    M = Q.shape[0]
    n_chunks = (M + _CHUNK - 1) // _CHUNK
    for ch in prange(n_chunks):
        hd = np.empty(k)
        hi = np.empty(k, np.int64)
        for q in range(ch * _CHUNK, min(M, (ch + 1) * _CHUNK)):
            cnt, _ = knn(tree, Q[q, 0], Q[q, 1], Q[q, 2], k, max_d2, hd, hi)
            _sort_pairs(hd, hi, cnt)
            for j in range(cnt):
                D2[q, j] = hd[j]
                IDX[q, j] = hi[j]
            for j in range(cnt, k):
                D2[q, j] = np.inf
                IDX[q, j] = -1


def _as_queries(queries):
    q = np.ascontiguousarray(np.asarray(queries, np.float64))
    if q.ndim == 1:
        q = q.reshape(1, -1)
    if q.ndim != 2 or q.shape[1] != 3:
        raise ValueError(f"queries must have shape (M, 3), got {np.shape(queries)}")
    return q


def knn_batch(tree, queries, k, max_d2=np.inf):
    """k nearest neighbours of each query: ``(d2, idx)``, both (M, k), sorted by d² then row.

    Missing neighbours (fewer than k points within ``max_d2``) are ``inf`` / ``-1``. Parallel
    over chunks of queries; the result does not depend on the thread count.
    """
    q = _as_queries(queries)
    k = int(k)
    if k < 1:
        raise ValueError(f"knn_batch: k must be >= 1, got {k}")
    D2 = np.empty((q.shape[0], k))
    IDX = np.empty((q.shape[0], k), np.int64)
    _knn_batch_kernel(tree, q, k, float(max_d2), D2, IDX)
    return D2, IDX


@pjit
def _radius_count_kernel(tree, Q, r2, counts):
    M = Q.shape[0]
    n_chunks = (M + _CHUNK - 1) // _CHUNK
    for ch in prange(n_chunks):
        stack = np.empty(STACK, np.int64)
        none = np.empty(0, np.int64)
        for q in range(ch * _CHUNK, min(M, (ch + 1) * _CHUNK)):
            counts[q] = radius_search(tree, Q[q, 0], Q[q, 1], Q[q, 2], r2, none, stack)


@pjit
def _radius_fill_kernel(tree, Q, r2, offsets, idx):
    M = Q.shape[0]
    n_chunks = (M + _CHUNK - 1) // _CHUNK
    for ch in prange(n_chunks):
        stack = np.empty(STACK, np.int64)
        for q in range(ch * _CHUNK, min(M, (ch + 1) * _CHUNK)):
            seg = idx[offsets[q]:offsets[q + 1]]
            radius_search(tree, Q[q, 0], Q[q, 1], Q[q, 2], r2, seg, stack)
            seg.sort()


def radius_batch(tree, queries, r):
    """All points within distance ``r`` (d² ≤ r²) of each query, as CSR ``(offsets, idx)``.

    The rows of query q are ``idx[offsets[q]:offsets[q + 1]]``, sorted ascending (the same sets
    as ``cKDTree.query_ball_point(queries, r)``). Two passes: count, then fill.
    """
    q = _as_queries(queries)
    r2 = float(r) * float(r)
    counts = np.empty(q.shape[0], np.int64)
    _radius_count_kernel(tree, q, r2, counts)
    offsets = np.zeros(q.shape[0] + 1, np.int64)
    np.cumsum(counts, out=offsets[1:])
    idx = np.empty(int(offsets[-1]), np.int64)
    _radius_fill_kernel(tree, q, r2, offsets, idx)
    return offsets, idx


# ---- the slide, literally (plain Python: tests and the lecture script) --------------------------

def balance_py(points):
    """The slide's recursive ``balance``, in plain Python, for points of any dimension D.

    Returns ``(pos (N+1, D) float32, axis (N+1,) int8, index (N+1,) int32)`` in heap order. With
    distinct coordinates it builds exactly the heap of :func:`balance` (the left and right sets
    of every node are the same; only ties can be split differently).
    """
    pts = np.asarray(points, np.float32)
    N, D = pts.shape
    pos = np.zeros((N + 1, D), np.float32)
    axis = np.full(N + 1, -1, np.int8)
    index = np.full(N + 1, -1, np.int32)

    def balance_rec(rows, p):
        # find the bounding box; split dimension = the box's largest
        box = pts[rows]
        dim = int(np.argmax(box.max(0) - box.min(0)))
        # median in that dimension (rank left_size(n): the heap stays left-balanced)
        rows = sorted(rows, key=lambda r: pts[r, dim])
        m = left_size.py_func(len(rows))
        s1, node, s2 = rows[:m], rows[m], rows[m + 1:]      # below, the median, above
        pos[p] = pts[node]
        index[p] = node
        if s1:
            axis[p] = dim
            balance_rec(s1, 2 * p)        # node.left = balance(s1)
        if s2:
            balance_rec(s2, 2 * p + 1)    # node.right = balance(s2)

    if N:
        balance_rec(list(range(N)), 1)
    return pos, axis, index


def locate_photons_py(tree, q, k, max_d2=math.inf):
    """The slide's recursive ``locate_photons`` in plain Python.

    ``tree`` is a :class:`PhotonTree` or the ``(pos, axis, index)`` of :func:`balance_py`
    (any dimension). Returns the list of ``(d2, row)`` of the k nearest with d² < ``max_d2``,
    sorted by d² then row.
    """
    pos, axis, index = tree[0], tree[1], tree[2]
    n = pos.shape[0] - 1
    q = [float(v) for v in q]
    h = []                          # max heap of (−d², slot) (heapq is a min heap)
    d2 = [max_d2]                   # the search bound, shrinking once h is full

    def locate(p):
        if 2 * p <= n:              # p has children
            a = axis[p]
            delta = q[a] - float(pos[p, a])       # signed distance to the splitting plane
            if delta < 0:
                locate(2 * p)
                if delta * delta < d2[0] and 2 * p + 1 <= n:
                    locate(2 * p + 1)
            else:
                if 2 * p + 1 <= n:
                    locate(2 * p + 1)
                if delta * delta < d2[0]:
                    locate(2 * p)
        # squared distance from photon p to x
        dist2 = 0.0
        for a in range(len(q)):
            d = q[a] - float(pos[p, a])
            dist2 += d * d          # d * d, not d ** 2: libm's pow may round differently
        if dist2 < d2[0]:           # insert into the max heap h
            if len(h) < k:
                heapq.heappush(h, (-dist2, p))
            else:
                heapq.heapreplace(h, (-dist2, p))
            if len(h) == k:         # d² = squared distance to the photon in the root of h
                d2[0] = -h[0][0]

    if n >= 1:
        locate(1)
    return sorted((-nd, int(index[p])) for nd, p in h)


def locate_trace(points2d, q, k):
    """Record a k-NN search on a 2-D point set step by step, for drawing it in the lecture.

    Builds the tree with :func:`balance_py` and runs the slide's ``locate_photons`` on it.
    Returns a list of events (dicts), in the order they happen:

    * ``{"event": "visit", "slot": p, "row": r, "depth": d}`` — the search enters node p;
    * ``{"event": "near", "slot": c, "delta": δ}`` / ``{"event": "far", "slot": c, "delta": δ,
      "d2": d²}`` — it goes to the query's side of p's plane / to the other side (δ² < d²);
    * ``{"event": "prune", "slot": c, "delta": δ, "d2": d²}`` — the other side is skipped
      (δ² ≥ d²: nothing there can be closer than the k-th so far);
    * ``{"event": "insert", "slot": p, "row": r, "dist2": δ², "heap": [(d², row), ...]}`` — the
      photon goes into the max heap (``heap`` sorted, after the insertion), or ``"reject"``;
    * ``{"event": "shrink", "d2": d²}`` — the heap is full and the bound is now its root's d².

    The first event is ``{"event": "tree", "pos", "axis", "index"}`` so a script can draw the
    splitting lines.
    """
    pos, axis, index = balance_py(np.asarray(points2d, np.float32))
    n = pos.shape[0] - 1
    q = [float(v) for v in q]
    events = [{"event": "tree", "pos": pos, "axis": axis, "index": index}]
    h = []
    d2 = [math.inf]

    def locate(p, depth):
        events.append({"event": "visit", "slot": p, "row": int(index[p]), "depth": depth})
        if 2 * p <= n:
            a = axis[p]
            delta = q[a] - float(pos[p, a])
            near, far = (2 * p, 2 * p + 1) if delta < 0 else (2 * p + 1, 2 * p)
            for child, kind in ((near, "near"), (far, "far")):
                if child > n:
                    continue
                if kind == "far" and not delta * delta < d2[0]:
                    events.append({"event": "prune", "slot": child, "delta": delta, "d2": d2[0]})
                    continue
                events.append({"event": kind, "slot": child, "delta": delta, "d2": d2[0]})
                locate(child, depth + 1)
        dist2 = 0.0
        for a in range(len(q)):
            d = q[a] - float(pos[p, a])
            dist2 += d * d
        if dist2 < d2[0]:
            if len(h) < k:
                heapq.heappush(h, (-dist2, p))
            else:
                heapq.heapreplace(h, (-dist2, p))
            events.append({"event": "insert", "slot": p, "row": int(index[p]), "dist2": dist2,
                           "heap": sorted((-nd, int(index[s])) for nd, s in h)})
            if len(h) == k:
                d2[0] = -h[0][0]
                events.append({"event": "shrink", "d2": d2[0]})
        else:
            events.append({"event": "reject", "slot": p, "row": int(index[p]), "dist2": dist2})

    if n >= 1:
        locate(1, 0)
    return events
