"""BVH: build invariants, then closest-hit and any-hit queries against brute force (Lecture §6).

Brute force uses the same primitive tests, so a correct traversal finds a hit exactly when brute
force does, at the same t; only where several primitives are hit within an ulp or two (rays through
shared edges and vertices) may the two pick different ones, because Möller–Trumbore's range test
tt <= tmax·det depends on the order in which the candidates are tested.
"""
import numpy as np
import pytest

from raylab.accel.brute import trace_brute, trace_occluded_brute
from raylab.accel.bvh import (BVH, MAX_DEPTH, attach_bvh, build_bvh, bvh_stats, reorder_prims, scene_from_triangles,
                              trace, trace_occluded)
from raylab.bench.accel import box_rays, clustered_soup, lattice_rays, lattice_soup, random_soup, snap_dyadic, sphere_mesh
from raylab.geometry.primitives import prim_bounds, scene_prim_bounds
from raylab.testing.scenes import prim_distance


def _bvh_of(scene):
    return BVH(scene.bvh_lo, scene.bvh_hi, scene.bvh_offset, scene.bvh_count, scene.bvh_axis, scene.bvh_prims)


def _check_structure(bvh, lo, hi):
    n = bvh.lo.shape[0]
    P = lo.shape[0]
    assert n <= 2 * P - 1
    # every primitive exactly once, in leaf ranges that tile prims
    assert np.array_equal(np.sort(bvh.prims), np.arange(P))
    leaf = bvh.count > 0
    starts = bvh.offset[leaf]
    order = np.argsort(starts)
    ends = (starts + bvh.count[leaf])[order]
    assert starts[order][0] == 0 and ends[-1] == P and np.array_equal(starts[order][1:], ends[:-1])
    depth = np.zeros(n, int)
    for i in range(n):
        if bvh.count[i] == 0:
            left, right = i + 1, bvh.offset[i]
            assert i < left < right < n
            depth[left] = depth[right] = depth[i] + 1
            for c in (left, right):   # children inside the parent
                assert np.all(bvh.lo[c] >= bvh.lo[i]) and np.all(bvh.hi[c] <= bvh.hi[i])
        else:
            ids = bvh.prims[bvh.offset[i]:bvh.offset[i] + bvh.count[i]]
            assert np.all(lo[ids] >= bvh.lo[i]) and np.all(hi[ids] <= bvh.hi[i])
    assert depth.max() <= MAX_DEPTH
    # depth-first: a node's subtree is the contiguous index range [i, next sibling)
    return depth


def _agree(scene, O, D, tmin=0.0, tmax=np.inf, watertight=False, max_ties=0.01):
    p, t, b1, b2 = trace(scene, O, D, tmin, tmax, watertight=watertight)
    pb, tb, _, _ = trace_brute(scene, O, D, tmin, tmax, watertight=watertight)
    assert np.array_equal(p >= 0, pb >= 0), f"{int(((p >= 0) != (pb >= 0)).sum())} rays differ in hit/miss"
    hit = p >= 0
    assert np.all(np.isinf(t[~hit]))
    # identical t, except for near-ties between primitives (a few ulps)
    assert np.allclose(t[hit], tb[hit], rtol=1e-13, atol=0.0), f"max diff {np.abs(t - tb)[hit].max()}"
    same = (p == pb) | ~hit
    assert (~same).mean() <= max_ties
    assert (t[hit] != tb[hit]).mean() <= max_ties
    # where the two report different primitives, the BVH's is a closest hit too (a tie)
    for i in np.flatnonzero(~same):
        ti = prim_distance(scene, int(p[i]), O[i], D[i], float(np.broadcast_to(tmin, t.shape)[i]),
                     float(np.broadcast_to(tmax, t.shape)[i]), watertight)
        assert ti == t[i] and np.isclose(ti, tb[i], rtol=1e-13, atol=0.0), (i, p[i], pb[i], ti, tb[i])
    return p, t


def test_build_single_and_identical_prims():
    lo = np.zeros((1, 3))
    bvh = build_bvh(lo, lo + 1)
    assert bvh.lo.shape == (1, 3) and bvh.count[0] == 1 and bvh.prims[0] == 0
    # 50 identical boxes: centroids coincide, forced splits still give a valid tree
    lo = np.zeros((50, 3))
    bvh = build_bvh(lo, lo + 1, max_leaf=4)
    _check_structure(bvh, lo, lo + 1)
    assert bvh.count.max() <= 4


@pytest.mark.parametrize("bad", [np.zeros((0, 3)), np.zeros((3, 2)), np.array([[0, 0, np.nan]])])
def test_build_rejects_bad_input(bad):
    with pytest.raises(ValueError, match="build"):
        build_bvh(bad, bad)


def test_build_rejects_inverted_boxes_and_params():
    lo = np.zeros((4, 3))
    with pytest.raises(ValueError, match="lo > hi"):
        build_bvh(lo, lo - 1)
    with pytest.raises(ValueError, match="max_leaf"):
        build_bvh(lo, lo + 1, max_leaf=0)
    with pytest.raises(ValueError, match="n_bins"):
        build_bvh(lo, lo + 1, n_bins=1)


@pytest.mark.parametrize("gen", [random_soup, clustered_soup])
def test_structure_invariants(gen):
    v = gen(3000, seed=2)
    p0 = v[:, 0]
    lo, hi = prim_bounds(p0, v[:, 1] - p0, v[:, 2] - p0)
    for all_axes in (True, False):
        bvh = build_bvh(lo, hi, all_axes=all_axes)
        _check_structure(bvh, lo, hi)
    st = bvh_stats(bvh)
    assert st["max_leaf"] <= 4 and st["sah_cost"] > 0


def test_sah_beats_balanced_on_clustered_scene():
    """The lecture's "trees should be unbalanced": SAH cost well below a tree with one leaf per prim count."""
    v = clustered_soup(4000, seed=5)
    p0 = v[:, 0]
    lo, hi = prim_bounds(p0, v[:, 1] - p0, v[:, 2] - p0)
    st = bvh_stats(build_bvh(lo, hi))
    # lower bound of any tree with leaves of <= 4 prims: the root's own cost (1) + leaves >= N/4 area-weighted
    assert st["sah_cost"] < 0.05 * 4000


def test_reorder_prims_is_consistent():
    v = random_soup(500, seed=3)
    spheres = [((0.1 * i, 0.0, 0.0), 0.05) for i in range(7)]
    a = scene_from_triangles(v, spheres=spheres, reorder=False)
    bvh = _bvh_of(a)
    perm, bvh2 = reorder_prims(bvh, 500, 7)
    assert np.array_equal(np.sort(perm[:500]), np.arange(500))
    assert np.array_equal(np.sort(perm[500:]), 500 + np.arange(7))
    # leaf order is now the identity within each id block
    tri_order = bvh2.prims[bvh2.prims < 500]
    assert np.array_equal(tri_order, np.arange(500))
    b = scene_from_triangles(v, spheres=spheres, reorder=True)
    O, D = box_rays([-1.2] * 3, [1.2] * 3, 3000, seed=4)
    pa, ta, _, _ = trace(a, O, D)
    pb, tb, _, _ = trace(b, O, D)
    assert np.array_equal(ta, tb)
    inv = np.argsort(perm)
    hit = pa >= 0
    assert np.array_equal(inv[pa[hit]], pb[hit])
    with pytest.raises(ValueError, match="reorder_prims"):
        reorder_prims(bvh, 400, 7)


def test_scene_from_triangles_validates():
    with pytest.raises(ValueError, match=r"\(T, 3, 3\)"):
        scene_from_triangles(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="NaN"):
        scene_from_triangles(np.full((2, 3, 3), np.nan))
    s = scene_from_triangles(random_soup(10))
    assert np.allclose(np.linalg.norm(s.tri_ng, axis=1), 1.0)
    lo, hi = scene_prim_bounds(s)
    assert np.all(lo >= s.bounds_lo) and np.all(hi <= s.bounds_hi)


@pytest.mark.parametrize("gen,seed", [(random_soup, 11), (clustered_soup, 12)])
def test_random_scenes_match_brute_force(gen, seed):
    v = gen(2500, seed=seed)
    scene = scene_from_triangles(v)
    lo, hi = v.reshape(-1, 3).min(0), v.reshape(-1, 3).max(0)
    O_in, D_in = box_rays(lo, hi, 4000, seed=seed)          # origins inside the bounds
    O_out = np.random.default_rng(seed).normal(size=(2000, 3)) * 4.0
    D_out = -O_out + np.random.default_rng(seed + 1).normal(size=(2000, 3))
    O = np.concatenate([O_in, O_out])
    D = np.concatenate([D_in, D_out])
    p, t = _agree(scene, O, D)
    assert 0.2 < (p >= 0).mean() < 0.99
    # any-hit on segments of random length
    tmax = np.random.default_rng(seed).uniform(0, 2, O.shape[0])
    assert np.array_equal(trace_occluded(scene, O, D, 0.0, tmax), trace_occluded_brute(scene, O, D, 0.0, tmax))
    # a nonzero tmin skips the nearest hits
    _agree(scene, O, D, tmin=0.3)


def test_rays_grazing_node_boxes():
    """Rays lying in a face plane of a node box (zero direction component along its normal)."""
    v = random_soup(1500, seed=21)
    scene = scene_from_triangles(v)
    rng = np.random.default_rng(22)
    nodes = rng.integers(0, scene.bvh_lo.shape[0], 3000)
    ax = rng.integers(0, 3, 3000)
    side = rng.integers(0, 2, 3000)
    O = rng.uniform(scene.bvh_lo[nodes], scene.bvh_hi[nodes])
    plane = np.where(side == 1, scene.bvh_hi[nodes, ax], scene.bvh_lo[nodes, ax])
    O[np.arange(3000), ax] = plane
    D = rng.normal(size=(3000, 3))
    D[np.arange(3000), ax] = 0.0
    O = O - 3.0 * D     # start outside the box, travelling along its face
    p, t = _agree(scene, O, D)
    assert (p >= 0).sum() > 100


def test_lattice_rays_along_axes():
    """Axis-aligned triangles on an integer lattice hit by axis-aligned and diagonal lattice rays:
    boxes of zero thickness, rays in the triangles' planes, through their edges and vertices."""
    v = lattice_soup(600, seed=31)
    scene = scene_from_triangles(v)
    O, D = lattice_rays(6000, seed=32)
    # many lattice rays meet two triangles at exactly the same t (coplanar or edge-sharing);
    # which one is reported depends on the visiting order, and _agree checks that it is a tie
    p, t = _agree(scene, O, D, max_ties=0.05)
    assert (p >= 0).sum() > 300
    assert np.array_equal(trace_occluded(scene, O, D, 0.0, 3.0), trace_occluded_brute(scene, O, D, 0.0, 3.0))


def test_closed_mesh_edges_and_vertices():
    """Rays from inside an icosphere aimed exactly at its vertices and edge midpoints."""
    v = snap_dyadic(sphere_mesh(320))
    scene = scene_from_triangles(v)
    verts = np.unique(v.reshape(-1, 3), axis=0)
    mids = 0.5 * (v[:, [0, 1, 2]] + v[:, [1, 2, 0]]).reshape(-1, 3)
    targets = np.concatenate([verts, mids])
    rng = np.random.default_rng(41)
    O = np.concatenate([np.zeros((targets.shape[0], 3)), rng.uniform(-0.3, 0.3, (targets.shape[0], 3))])
    T = np.concatenate([targets, targets])
    p, t = _agree(scene, O, T - O, max_ties=0.25)
    # Möller–Trumbore leaks through exact vertices (a few % of these rays miss the closed
    # surface); the watertight test does not, in the BVH as in brute force
    pw, tw = _agree(scene, O, T - O, watertight=True, max_ties=0.25)
    assert (pw >= 0).all()


def test_spheres_and_sdf_prims_dispatch():
    import raylab.geometry.sdf as sdf       # a project module: fail, not skip, if it breaks
    v = sphere_mesh(320) * 0.5
    enc = sdf.translate(sdf.sphere(0.4), (1.5, 0.0, 0.0)).encode()
    scene = scene_from_triangles(v, spheres=[((-1.5, 0.0, 0.0), 0.4)], sdfs=[enc])
    rng = np.random.default_rng(51)
    O = rng.uniform(-3, 3, (3000, 3))
    D = -O + 0.3 * rng.normal(size=(3000, 3))
    p, t = _agree(scene, O, D)
    nt = v.shape[0]
    assert (p == nt).sum() > 30 and (p == nt + 1).sum() > 30 and ((p >= 0) & (p < nt)).sum() > 300
    assert np.array_equal(trace_occluded(scene, O, D, 0.0, 2.0), trace_occluded_brute(scene, O, D, 0.0, 2.0))
    # the interleaved traversal has no SDF pass: a scene with SDF objects traces one ray at a time
    assert np.array_equal(trace(scene, O, D, mode="stream")[1], t)


def test_scenes_without_sdf_objects_have_a_type_of_their_own():
    """A scene without SDF objects is a SceneArraysNoSDF, whose kernels compile without the SDF
    code; the same arrays as a plain SceneArrays (SDF branches compiled in) hit the same
    primitives at the same t, bit for bit."""
    import raylab.geometry.sdf as sdf
    from raylab.scene.arrays import SceneArrays, SceneArraysNoSDF
    v = sphere_mesh(320) * 0.5
    lean = scene_from_triangles(v, spheres=[((-1.5, 0.0, 0.0), 0.4)])
    assert type(lean) is SceneArraysNoSDF
    enc = sdf.translate(sdf.sphere(0.4), (1.5, 0.0, 0.0)).encode()
    assert type(scene_from_triangles(v, sdfs=[enc])) is SceneArrays
    full = SceneArrays(*lean)
    rng = np.random.default_rng(52)
    O = rng.uniform(-3, 3, (3000, 3))
    D = -O + 0.3 * rng.normal(size=(3000, 3))
    for a, b in zip(trace(lean, O, D, mode="single"), trace(full, O, D, mode="single")):
        assert np.array_equal(a, b)
    assert np.array_equal(trace_occluded(lean, O, D, 0.0, 2.0), trace_occluded(full, O, D, 0.0, 2.0))
    with pytest.raises(ValueError, match="SceneArraysNoSDF holds 1 SDF objects"):
        trace(lean._replace(sdf_code=np.zeros((1, lean.sdf_code.shape[1]))), O, D)


def test_trace_rejects_bad_rays():
    scene = scene_from_triangles(random_soup(10))
    with pytest.raises(ValueError, match="last axis"):
        trace(scene, np.zeros((3, 2)), np.ones((3, 2)))
    with pytest.raises(ValueError, match="zero"):
        trace(scene, np.zeros((3, 3)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="NaN"):
        trace_occluded(scene, np.full((1, 3), np.nan), np.ones((1, 3)))
    with pytest.raises(ValueError, match="C-contiguous"):
        trace(scene._replace(tri_p0=np.asfortranarray(np.tile(scene.tri_p0, (1, 2)))[:, :3]), np.zeros((1, 3)),
              np.ones((1, 3)))


def test_attach_bvh_replaces_fields():
    v = random_soup(50, seed=7)
    s = scene_from_triangles(v, reorder=False)
    lo, hi = scene_prim_bounds(s)
    bvh = build_bvh(lo, hi, max_leaf=1)
    s2 = attach_bvh(s, bvh)
    assert s2.bvh_count.max() == 1 and s2.bvh_lo is bvh.lo
    O, D = box_rays([-1] * 3, [1] * 3, 500, seed=8)
    assert np.array_equal(trace(s2, O, D)[1], trace(s, O, D)[1])


def test_bench_bvh_runs_small():
    from raylab.bench.accel import bench_bvh, format_table
    rows = bench_bvh([80], threads=(1,), width=16, n_random=200, reps=1, embree=False, progress=None)
    r = rows[0]
    assert r["tris"] == 80 and r["build_s"] > 0 and r["coherent_1t"] > 0 and r["random_1t"] > 0
    assert 0.3 < r["coherent_hit"] <= 1.0
    assert "tris" in format_table(rows).splitlines()[0]


def test_agrees_with_embree_when_installed():
    """Same hits as Embree (float32) on a sphere, away from edges: the benchmark compares equal work.
    ``embreex`` comes with the peers extra (CI installs it): without it this test fails."""
    from embreex import rtcore_scene as rtcs
    from embreex.mesh_construction import TriangleMesh
    v = sphere_mesh(5120)
    scene = scene_from_triangles(v, reorder=False)
    O, D = box_rays([-1.0] * 3, [1.0] * 3, 5000, seed=9)
    p, t, _, _ = trace(scene, O, D)
    es = rtcs.EmbreeScene()
    TriangleMesh(es, v.astype(np.float32))
    ids = np.asarray(es.run(O.astype(np.float32), D.astype(np.float32)))
    assert (ids == p).mean() > 0.995
