"""The photon kd-tree (Lecture §14): the heap is left-balanced and a kd-tree, and k-NN / radius
queries return exactly the neighbours of brute force and of scipy's cKDTree."""
import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from raylab.photons.kdtree import (STACK, balance, balance_py, knn, knn_batch, left_size, locate_photons_py,
                                   locate_trace, radius_batch, radius_search)


# ---- point sets (float32, so cKDTree on the float64 copy sees the same numbers) ------------------

def uniform(n, seed=0):
    return np.random.default_rng(seed).random((n, 3)).astype(np.float32)


def blobs(n, seed=1):
    rng = np.random.default_rng(seed)
    c = rng.random((5, 3))
    return (c[rng.integers(0, 5, n)] + 0.02 * rng.normal(size=(n, 3))).astype(np.float32)


def duplicates(n, seed=2):
    """Few distinct points, each repeated many times (exact distance ties everywhere)."""
    rng = np.random.default_rng(seed)
    base = rng.random((max(1, n // 20), 3)).astype(np.float32)
    return base[rng.integers(0, base.shape[0], n)]


def plane(n, seed=3):
    """Points on the plane z = 0.5 on a coarse grid: a photon map is a 2-D manifold (and ties)."""
    rng = np.random.default_rng(seed)
    p = np.empty((n, 3), np.float32)
    p[:, :2] = rng.integers(0, 64, (n, 2)) / 64.0
    p[:, 2] = 0.5
    return p


SETS = {"uniform": uniform, "blobs": blobs, "duplicates": duplicates, "plane": plane}


def queries(points, m=60, seed=9):
    """Queries inside the cloud (jittered points), in its box, and far outside it."""
    rng = np.random.default_rng(seed)
    lo, hi = points.min(0).astype(np.float64), points.max(0).astype(np.float64)
    inside = points[rng.integers(0, points.shape[0], m // 3)] + 0.01 * rng.normal(size=(m // 3, 3))
    exact = points[rng.integers(0, points.shape[0], m // 6)].astype(np.float64)    # on a point
    box = rng.uniform(lo, hi, (m // 3, 3))
    outside = hi + 1.0 + rng.random((m - 2 * (m // 3) - m // 6, 3))
    return np.concatenate([inside, exact, box, outside])


def brute_d2(points, q):
    p = points.astype(np.float64)
    dx, dy, dz = q[0] - p[:, 0], q[1] - p[:, 1], q[2] - p[:, 2]
    return dx * dx + dy * dy + dz * dz


def check_knn_row(d2, idx, ref_d2, k, max_d2=math.inf):
    """d2/idx of one query against brute force: the same sorted distances exactly, the same rows
    where the k-th distance is not tied, and rows that really have the distances they claim."""
    order = np.lexsort((np.arange(ref_d2.size), ref_d2))
    within = ref_d2[order] < max_d2
    want = order[within][:k]
    got = idx[idx >= 0]
    assert got.size == want.size
    np.testing.assert_array_equal(d2[:got.size], ref_d2[want])
    np.testing.assert_array_equal(ref_d2[got], d2[:got.size])       # each row has its distance
    assert np.unique(got).size == got.size
    if got.size:
        cut = d2[got.size - 1]
        # every point strictly closer than the k-th distance is in the result
        assert set(np.flatnonzero(ref_d2 < cut)) <= set(got.tolist())


# ---- 1. the heap ------------------------------------------------------------------------------

def test01_left_size_makes_complete_subtrees():
    for n in range(1, 300):
        m = left_size(n)
        # left subtree complete: its size is the size of the subtree rooted at slot 2 of an n-node heap
        size, lvl = 0, 2
        width = 1
        while lvl <= n:
            size += min(width, n - lvl + 1)
            lvl, width = 2 * lvl, 2 * width
        assert m == size, n


def subtree_slots(n, p):
    out, stack = [], [p]
    while stack:
        s = stack.pop()
        if s <= n:
            out.append(s)
            stack += [2 * s, 2 * s + 1]
    return out


def check_heap(tree, points):
    n = tree.n
    assert tree.pos.shape == (n + 1, 3) and tree.pos.dtype == np.float32
    assert tree.axis.dtype == np.int8 and tree.index.dtype == np.int32
    # every slot 1..N is filled, each input row exactly once
    np.testing.assert_array_equal(np.sort(tree.index[1:]), np.arange(n))
    np.testing.assert_array_equal(tree.pos[1:], points.astype(np.float32)[tree.index[1:]])
    for p in range(1, n + 1):
        if 2 * p > n:
            assert tree.axis[p] == -1
            continue
        a = tree.axis[p]
        split = tree.pos[p, a]
        left = tree.pos[subtree_slots(n, 2 * p)]
        right = tree.pos[subtree_slots(n, 2 * p + 1)] if 2 * p + 1 <= n else tree.pos[:0]
        assert np.all(left[:, a] <= split) and np.all(right[:, a] >= split)
        box = tree.pos[subtree_slots(n, p)]
        ext = box.max(0) - box.min(0)
        assert ext[a] == ext.max() and np.argmax(ext) == a      # the largest, first on ties


@pytest.mark.parametrize("name", sorted(SETS))
def test02_heap_is_left_balanced_kd_tree(name):
    for n in list(range(1, 201)) + [1000, 4097]:
        pts = SETS[name](n)
        check_heap(balance(pts), pts)


def test03_large_heap_and_float64_input():
    pts = np.random.default_rng(5).normal(size=(200_003, 3))
    tree = balance(pts)
    n = tree.n
    np.testing.assert_array_equal(np.sort(tree.index[1:]), np.arange(n))
    # the kd invariant at every interior node against its two children's subtree bounds, vectorised
    # per level: a node's split value bounds its direct children (a necessary condition checked at scale)
    p = np.arange(1, n // 2 + 1)
    a = tree.axis[p].astype(np.int64)
    assert np.all(a >= 0)
    assert np.all(tree.pos[2 * p, a] <= tree.pos[p, a])
    r = p[2 * p + 1 <= n]
    assert np.all(tree.pos[2 * r + 1, tree.axis[r]] >= tree.pos[r, tree.axis[r]])
    assert np.all(tree.axis[n // 2 + 1:] == -1)


def test04_build_is_deterministic():
    pts = blobs(5000)
    a, b = balance(pts), balance(pts.copy())
    for x, y in zip(a[:3], b[:3]):
        np.testing.assert_array_equal(x, y)


def test05_literal_balance_builds_the_same_heap():
    for n in (1, 2, 3, 10, 77, 500):
        pts = uniform(n, seed=n)          # distinct coordinates: the heap is unique
        tree = balance(pts)
        pos, axis, index = balance_py(pts)
        np.testing.assert_array_equal(tree.pos, pos)
        np.testing.assert_array_equal(tree.axis, axis)
        np.testing.assert_array_equal(tree.index, index)


def test06_degenerate_inputs():
    t0 = balance(np.zeros((0, 3)))
    assert t0.n == 0
    hd, hi = np.empty(3), np.empty(3, np.int64)
    assert knn(t0, 0.0, 0.0, 0.0, 3, np.inf, hd, hi) == (0, 0.0)
    assert radius_search(t0, 0.0, 0.0, 0.0, 1.0, np.empty(4, np.int64), np.empty(STACK, np.int64)) == 0
    with pytest.raises(ValueError):
        balance(np.zeros((4, 2)))
    with pytest.raises(ValueError):
        balance(np.array([[0.0, np.nan, 0.0]]))


# ---- 2. k nearest ------------------------------------------------------------------------------

@pytest.mark.parametrize("name", sorted(SETS))
@pytest.mark.parametrize("n", [1, 7, 300, 3000])
def test10_knn_matches_brute_force_and_ckdtree(name, n):
    pts = SETS[name](n)
    tree = balance(pts)
    Q = queries(pts)
    ck = cKDTree(pts.astype(np.float64))
    for k in (1, 5, 50, n + 3):
        d2, idx = knn_batch(tree, Q, k)
        assert d2.shape == idx.shape == (Q.shape[0], k)
        cd, ci = ck.query(Q, k=k, workers=1)
        cd, ci = cd.reshape(Q.shape[0], -1), ci.reshape(Q.shape[0], -1)
        for q in range(Q.shape[0]):
            ref = brute_d2(pts, Q[q])
            check_knn_row(d2[q], idx[q], ref, k)
            valid = ci[q] < n
            np.testing.assert_allclose(np.sqrt(d2[q][idx[q] >= 0]), cd[q][valid], rtol=1e-12, atol=0)
            kk = min(k, n)
            srt = np.sort(ref)
            if kk == n or srt[kk - 1] < srt[kk]:          # no tie at the k-th: the set is unique
                want = set(np.flatnonzero(ref <= srt[kk - 1]).tolist())
                assert set(idx[q][idx[q] >= 0].tolist()) == want == set(ci[q][valid].tolist())


@pytest.mark.parametrize("name", ["uniform", "plane", "duplicates"])
def test11_knn_with_max_distance(name):
    pts = SETS[name](2000)
    tree = balance(pts)
    Q = queries(pts)
    ck = cKDTree(pts.astype(np.float64))
    for r in (0.0, 0.01, 0.05, 0.2):
        d2, idx = knn_batch(tree, Q, 20, max_d2=r * r)
        _, ci = ck.query(Q, k=20, distance_upper_bound=r, workers=1)
        for q in range(Q.shape[0]):
            ref = brute_d2(pts, Q[q])
            check_knn_row(d2[q], idx[q], ref, 20, r * r)
            assert (idx[q] >= 0).sum() == (ci[q] < pts.shape[0]).sum()


def test12_knn_scalar_kernel_heap_contract():
    pts = blobs(4000)
    tree = balance(pts)
    hd, hi = np.empty(16), np.empty(16, np.int64)
    for q in queries(pts):
        count, far = knn(tree, q[0], q[1], q[2], 16, np.inf, hd, hi)
        assert count == 16
        assert far == hd[0] == hd[:count].max()                     # max heap: the root is the farthest
        for i in range(1, count):
            assert hd[(i - 1) // 2] >= hd[i]
        ref = brute_d2(pts, q)
        np.testing.assert_array_equal(ref[hi[:count]], hd[:count])   # input rows, their distances


def test13_literal_locate_photons_agrees():
    for name in sorted(SETS):
        pts = SETS[name](400)
        tree = balance(pts)
        Q = queries(pts, m=24)
        for k in (1, 8, 40):
            d2, idx = knn_batch(tree, Q, k)
            for q in range(Q.shape[0]):
                lit = locate_photons_py(tree, Q[q], k)
                np.testing.assert_array_equal(d2[q][:len(lit)], [d for d, _ in lit])
                if name in ("uniform", "blobs"):       # no ties: the same rows
                    assert idx[q].tolist() == [r for _, r in lit]
        # and on the literal tree (the same heap for distinct points; ties may split differently)
        lit_tree = balance_py(pts)
        for q in Q[:5]:
            a, b = locate_photons_py(lit_tree, q, 8), locate_photons_py(tree, q, 8)
            assert [d for d, _ in a] == [d for d, _ in b]
            if name in ("uniform", "blobs"):
                assert a == b


# ---- 3. radius ---------------------------------------------------------------------------------

@pytest.mark.parametrize("name", sorted(SETS))
def test20_radius_matches_brute_force_and_ckdtree(name):
    pts = SETS[name](3000)
    tree = balance(pts)
    Q = queries(pts)
    ck = cKDTree(pts.astype(np.float64))
    for r in (0.0, 1.0 / 64, 0.03, 0.1, 0.5):
        off, idx = radius_batch(tree, Q, r)
        cb = ck.query_ball_point(Q, r, workers=1)
        for q in range(Q.shape[0]):
            got = idx[off[q]:off[q + 1]].tolist()
            assert got == sorted(cb[q])
            assert got == np.flatnonzero(brute_d2(pts, Q[q]) <= r * r).tolist()


def test21_radius_reports_total_count_when_buffer_is_short():
    pts = plane(3000)
    tree = balance(pts)
    stack = np.empty(STACK, np.int64)
    q = pts[17].astype(np.float64)
    r2 = 0.05 ** 2
    want = np.flatnonzero(brute_d2(pts, q) <= r2)
    small = np.full(5, -7, np.int64)
    total = radius_search(tree, q[0], q[1], q[2], r2, small, stack)
    assert total == want.size > 5
    assert set(small.tolist()) <= set(want.tolist())
    big = np.empty(total, np.int64)
    assert radius_search(tree, q[0], q[1], q[2], r2, big, stack) == total
    assert sorted(big.tolist()) == want.tolist()


# ---- 4. the lecture's trace ----------------------------------------------------------------------

def test30_locate_trace_tells_the_search():
    rng = np.random.default_rng(4)
    pts = rng.random((40, 2)).astype(np.float32)
    q = (0.4, 0.6)
    ev = locate_trace(pts, q, 4)
    assert ev[0]["event"] == "tree" and ev[1] == {"event": "visit", "slot": 1, "row": int(ev[0]["index"][1]),
                                                  "depth": 0}
    kinds = {e["event"] for e in ev}
    assert {"visit", "near", "far", "prune", "insert", "shrink"} <= kinds
    final = [e for e in ev if e["event"] == "insert"][-1]["heap"]
    d = ((pts.astype(np.float64) - q) ** 2).sum(1)
    assert [r for _, r in final] == np.argsort(d, kind="stable")[:4].tolist()
    visited = sum(e["event"] == "visit" for e in ev)
    assert visited < 40                         # pruning skipped part of the tree


def test31_batches_do_not_depend_on_the_thread_count():
    import numba

    from raylab._jit import set_threads
    pts = blobs(20000)
    tree = balance(pts)
    Q = queries(pts, m=3000)
    try:
        set_threads(1)
        a = knn_batch(tree, Q, 10), radius_batch(tree, Q, 0.02)
        set_threads(numba.config.NUMBA_NUM_THREADS)
        b = knn_batch(tree, Q, 10), radius_batch(tree, Q, 0.02)
    finally:
        set_threads(None)
    for x, y in zip(a, b):
        for u, v in zip(x, y):
            np.testing.assert_array_equal(u, v)
