"""The BVH4 the queries traverse (raylab.accel.wide): structure, the SIMD slab test, and agreement
with the binary tree it is collapsed from. Agreement with brute force is tested in test_bvh.py
(every ``trace`` there goes through the BVH4)."""
import numba
import numpy as np
import pytest

from raylab.accel.aabb import ray_box, ray_box4, safe_inv_dir, zero_mask
from raylab.accel.bvh import CHUNK, _chunk_coherent, scene_from_triangles, trace, trace_binary, trace_occluded
from raylab.accel.wide import CHILD, COUNT, bvh4_stats
from raylab.bench.accel import box_rays, pinhole_rays, random_soup, sphere_mesh
from raylab.core.intrinsics import data_ptr
from raylab.testing.scenes import prim_distance
from raylab.geometry.primitives import scene_prim_bounds


def _slot_box(nodes, row, k):
    """(lo, hi) float64 of slot k of a node row, None for an unused slot."""
    b = nodes[row, :24].view(np.float32).reshape(3, 2, 4)[:, :, k].astype(np.float64)
    return None if not b[0, 0] <= b[0, 1] else (b[:, 0], b[:, 1])


def _slot_prims(nodes, prims, row, k):
    """Primitive ids below slot k of node ``row``."""
    c, n = int(nodes[row, CHILD + k]), int(nodes[row, COUNT + k])
    if n > 0:
        return list(range(c, c + n))
    if n < 0:
        return prims[c:c - n].tolist()
    return [p for j in range(4) if _slot_box(nodes, c, j) is not None for p in _slot_prims(nodes, prims, c, j)]


@pytest.mark.parametrize("reorder", [False, True])
def test_collapse_covers_every_prim_once_inside_its_boxes(reorder):
    s = scene_from_triangles(random_soup(2000, seed=3), spheres=[((0.0, 0.0, 0.0), 0.3), ((0.5, 0.2, 0.1), 0.1)],
                             reorder=reorder)
    nodes = s.bvh4_node
    assert nodes.dtype == np.int32 and nodes.shape[1] == 32
    assert nodes.ctypes.data % 128 == 0      # a node row is exactly two cache lines
    root = [p for k in range(4) if _slot_box(nodes, 0, k) is not None for p in _slot_prims(nodes, s.bvh_prims, 0, k)]
    assert sorted(root) == list(range(s.n_prim))
    # every float32 child box contains the float64 boxes of the primitives below it
    lo, hi = scene_prim_bounds(s)
    for row in range(nodes.shape[0]):
        for k in range(4):
            box = _slot_box(nodes, row, k)
            if box is not None:
                ids = np.array(_slot_prims(nodes, s.bvh_prims, row, k))
                assert np.all(lo[ids] >= box[0]) and np.all(hi[ids] <= box[1])
    st = bvh4_stats(nodes)
    assert st["children_per_node"] > 3.0
    # with the triangles stored in leaf order every triangle leaf is read without bvh_prims
    if reorder:
        assert st["direct_leaf_fraction"] > 0.99


def test_single_leaf_tree():
    s = scene_from_triangles(random_soup(3, seed=1), max_leaf=4)
    assert s.bvh4_node.shape[0] == 1
    rng = np.random.default_rng(2)
    O = np.zeros((300, 3)) + [0.0, 0.0, -5.0]
    D = rng.normal(size=(300, 3)) * 0.2 + [0.0, 0.0, 1.0]
    p, t, _, _ = trace(s, O, D)
    assert (p >= 0).any() and np.array_equal(t, trace_binary(s, O, D)[1])


@pytest.mark.parametrize("make_rays", ["coherent", "random"])
def test_same_hits_as_the_binary_tree(make_rays):
    v = sphere_mesh(5120)
    s = scene_from_triangles(v)
    lo, hi = v.reshape(-1, 3).min(0), v.reshape(-1, 3).max(0)
    O, D = pinhole_rays(v, 96) if make_rays == "coherent" else box_rays(lo, hi, 20000, seed=5)
    p, t, b1, b2 = trace(s, O, D)
    p2, t2, c1, c2 = trace_binary(s, O, D)
    assert np.array_equal(t, t2)
    same = p == p2
    assert same.mean() > 0.995     # the rest are exact ties on shared edges
    assert np.array_equal(b1[same], c1[same]) and np.array_equal(b2[same], c2[same])


@numba.njit(cache=False)
def _box4_and_scalar(lo, hi, O, D, tmin, tmax):
    """Masks and entry distances of ray_box4 and of the scalar ray_box on the same 4 boxes per ray."""
    n = O.shape[0]
    m4 = np.zeros(n, np.int64)
    t4 = np.zeros((n, 4))
    m1 = np.zeros(n, np.int64)
    t1 = np.zeros((n, 4))
    row = np.empty(24, np.float32)
    for i in range(n):
        for a in range(3):
            for k in range(4):
                row[8 * a + k] = lo[i, k, a]
                row[8 * a + 4 + k] = hi[i, k, a]
        o = (O[i, 0], O[i, 1], O[i, 2])
        d = (D[i, 0], D[i, 1], D[i, 2])
        inv = safe_inv_dir(d)
        nx = np.uint64(0) if inv[0] >= 0.0 else np.uint64(4)
        ny = np.uint64(8) if inv[1] >= 0.0 else np.uint64(12)
        nz = np.uint64(16) if inv[2] >= 0.0 else np.uint64(20)
        far = (np.uint64(4) - nx, np.uint64(20) - ny, np.uint64(36) - nz)
        m, tv = ray_box4(data_ptr(row), np.uint64(0), (nx, ny, nz), far, o, inv, tmin, tmax)
        m4[i] = m
        for k in range(4):
            t4[i, k] = tv[k]
            h, t = ray_box(lo[i].astype(np.float64), hi[i].astype(np.float64), k, o, inv, zero_mask(d), tmin, tmax)
            if h:
                m1[i] |= 1 << k
            t1[i, k] = t
    return m4, t4, m1, t1


def test_ray_box4_equals_the_scalar_slab_test():
    """Same hits and entry distances as ray_box, including boxes grazed along a face and rays
    starting on a face, inside or behind the box."""
    rng = np.random.default_rng(7)
    n = 20000
    c = rng.uniform(-2, 2, (n, 4, 3))
    e = rng.uniform(0.0, 1.0, (n, 4, 3)) * (rng.random((n, 4, 3)) < 0.9)   # some flat boxes
    lo = (c - e).astype(np.float32)
    hi = (c + e).astype(np.float32)
    O = rng.uniform(-3, 3, (n, 3))
    D = c[np.arange(n), rng.integers(0, 4, n)] - O + 0.3 * rng.normal(size=(n, 3))   # aimed at one box
    # a third of the rays start exactly on a face plane of box 0
    face = rng.random(n) < 0.33
    ax = rng.integers(0, 3, n)
    O[face, ax[face]] = lo[face, 0, ax[face]]
    m4, t4, m1, t1 = _box4_and_scalar(lo, hi, O, D, 0.0, 5.0)
    assert np.array_equal(m4, m1)
    bits = (m1[:, None] >> np.arange(4)) & 1 == 1
    assert np.array_equal(t4[bits], t1[bits])
    assert 0.1 < bits.mean() < 0.9
    flat = np.any(e == 0.0, axis=2)
    assert bits[flat].sum() > 1000 and bits[face, 0].sum() > 300


def _modes(scene, O, D, tmin, tmax, **kw):
    """trace / trace_occluded one ray at a time (mode="single") and interleaved (mode="stream")."""
    one = trace(scene, O, D, tmin, tmax, mode="single", **kw)
    many = trace(scene, O, D, tmin, tmax, mode="stream", **kw)
    occ = [trace_occluded(scene, O, D, tmin, tmax, mode=m, **kw) for m in ("single", "stream")]
    return one, many, occ


@pytest.mark.parametrize("watertight", [False, True])
@pytest.mark.parametrize("reorder", [False, True])
def test_interleaved_traversal_gives_the_same_hits(watertight, reorder):
    """traverse4_stream (16 rays in flight) answers every ray exactly as traverse4 does, bit for
    bit: random and coherent rays, rays along the axes (the scalar box test), per-ray
    tmin/tmax, spheres, indirect leaves (reorder=False) and a batch that is not a multiple of the
    slot or chunk size."""
    v = sphere_mesh(5120)
    s = scene_from_triangles(np.concatenate([v, random_soup(500, seed=4)]), reorder=reorder,
                             spheres=[((0.2, 0.1, 0.0), 0.3), ((-0.4, 0.3, 0.2), 0.2)])
    rng = np.random.default_rng(11)
    Or, Dr = box_rays(-np.ones(3), np.ones(3), 3001, seed=9)
    Oc, Dc = pinhole_rays(v, 40)
    Oa = rng.uniform(-1, 1, (700, 3))
    Da = np.zeros((700, 3))
    Da[np.arange(700), rng.integers(0, 3, 700)] = rng.choice([-1.0, 1.0], 700)
    O = np.concatenate([Or, Oc, Oa])
    D = np.concatenate([Dr, Dc, Da])
    n = O.shape[0]
    tmin = rng.uniform(0.0, 0.2, n)
    tmax = np.where(rng.random(n) < 0.3, rng.uniform(0.2, 1.0, n), np.inf)
    one, many, occ = _modes(s, O, D, tmin, tmax, watertight=watertight)
    for a, b in zip(one, many):
        assert np.array_equal(a, b)
    assert np.array_equal(occ[0], occ[1]) and np.array_equal(occ[0], one[0] >= 0)
    assert 0.3 < (one[0] >= 0).mean() < 0.99 and (one[0] >= s.tri_p0.shape[0]).any()   # spheres hit too
    # the automatic choice keeps the hits as well
    auto = trace(s, O, D, tmin, tmax, watertight=watertight)
    assert all(np.array_equal(a, b) for a, b in zip(one, auto))


def test_coherence_is_detected_per_chunk():
    """Camera rays in pixel order count as coherent, random rays as incoherent (bvh.trace picks the
    traversal by it)."""
    v = sphere_mesh(1280)
    O, D = pinhole_rays(v, 64)
    R = box_rays(-np.ones(3), np.ones(3), 4096)
    coh = [_chunk_coherent(O, D, lo, min(O.shape[0], lo + CHUNK), 2.0) for lo in range(0, O.shape[0], CHUNK)]
    rnd = [_chunk_coherent(*R, lo, lo + CHUNK, 2.0) for lo in range(0, 4096, CHUNK)]
    assert all(coh) and not any(rnd)
    with pytest.raises(ValueError, match="mode must be"):
        trace(scene_from_triangles(v), O, D, mode="yes")


@pytest.mark.parametrize("watertight", [False, True])
@pytest.mark.parametrize("image", [False, True])
def test_packets_give_the_closest_hits(watertight, image):
    """traverse4_packet (4×4 rays of an image, or 8 consecutive rays) finds every ray's closest
    hit: the same t as one ray at a time, and where it reports another primitive, that one is
    hit at that same t (a tie on a shared edge). Camera rays over a mesh, spheres and a soup,
    with per-ray tmin/tmax; packets that straddle a change of direction sign (the image's
    centre lines) take the one-ray path."""
    v = sphere_mesh(20480)
    s = scene_from_triangles(np.concatenate([v, random_soup(300, seed=6, size=0.05)]),
                             spheres=[((0.43, 0.27, 1.37), 0.15)])     # between the camera and the mesh
    O, D = pinhole_rays(v, 96, direction=(0.1, 0.2, 1.0))
    rng = np.random.default_rng(12)
    n = O.shape[0]
    tmin = rng.uniform(0.0, 0.5, n)
    tmax = np.where(rng.random(n) < 0.2, rng.uniform(1.0, 3.0, n), np.inf)
    ref = trace(s, O, D, tmin, tmax, watertight=watertight, mode="single")
    shape = (96, 96, 3) if image else (n, 3)
    got = trace(s, O.reshape(shape), D.reshape(shape), tmin, tmax, watertight=watertight, mode="packet")
    assert np.array_equal(got[1], ref[1])
    hit = ref[0] >= 0
    assert 0.3 < hit.mean() < 0.95 and (ref[0] >= s.n_tri).any()
    same = got[0] == ref[0]
    assert same.mean() > 0.99
    assert np.array_equal(got[2][same], ref[2][same]) and np.array_equal(got[3][same], ref[3][same])
    for i in np.flatnonzero(~same):
        assert prim_distance(s, int(got[0][i]), O[i], D[i], tmin[i], tmax[i], watertight) == ref[1][i]
    # the automatic choice takes packets for these coherent rays
    auto = trace(s, O.reshape(shape), D.reshape(shape), tmin, tmax, watertight=watertight)
    assert np.array_equal(auto[1], ref[1])
