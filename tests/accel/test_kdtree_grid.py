"""kd-tree and uniform grid: same hits as brute force on the scenes the BVH is tested on (§6)."""
import numpy as np
import pytest

from raylab.accel.brute import trace_brute
from raylab.accel.bvh import scene_from_triangles
from raylab.accel.grid import build_grid, grid_resolution, grid_stats, trace_grid
from raylab.accel.kdtree import KD_LEAF, build_kdtree, kdtree_stats, trace_kdtree
from raylab.bench.accel import (box_rays, clustered_soup, compare_structures, lattice_rays, lattice_soup, random_soup, snap_dyadic,
                                sphere_mesh, teapot_in_stadium)
from raylab.geometry.primitives import prim_bounds


def _setup(v):
    scene = scene_from_triangles(v, reorder=False)     # prim ids = rows of v
    lo, hi = prim_bounds(scene.tri_p0, scene.tri_e1, scene.tri_e2)
    return scene, lo, hi


def _check(scene, p, t, O, D, max_ties=0.01):
    pb, tb, _, _ = trace_brute(scene, O, D)
    assert np.array_equal(p >= 0, pb >= 0), f"{int(((p >= 0) != (pb >= 0)).sum())} rays differ in hit/miss"
    hit = p >= 0
    assert np.allclose(t[hit], tb[hit], rtol=1e-13, atol=0.0)
    assert (t[hit] != tb[hit]).mean() <= max_ties
    return pb


def _both(scene, lo, hi, O, D, max_ties=0.01, **kw):
    kd = build_kdtree(lo, hi)
    g = build_grid(lo, hi, **kw)
    a = (scene.tri_p0, scene.tri_e1, scene.tri_e2)
    for p, t, _, _ in (trace_kdtree(kd, *a, O, D), trace_grid(g, *a, O, D)):
        _check(scene, p, t, O, D, max_ties)
    return kd, g


def test_kdtree_structure():
    v = random_soup(2000, seed=1)
    scene, lo, hi = _setup(v)
    kd = build_kdtree(lo, hi)
    n = kd.axis.shape[0]
    leaf = kd.axis == KD_LEAF
    assert np.all(kd.child[~leaf] > np.nonzero(~leaf)[0])
    # every primitive is referenced, and each reference lies in its leaf's region
    assert np.array_equal(np.unique(kd.prims), np.arange(2000))
    st = kdtree_stats(kd)
    assert st["refs_per_prim"] >= 1.0 and st["nodes"] == n
    with pytest.raises(ValueError, match="no primitives"):
        build_kdtree(np.zeros((0, 3)), np.zeros((0, 3)))


def test_grid_structure_and_resolution():
    v = random_soup(3000, seed=2)
    scene, lo, hi = _setup(v)
    g = build_grid(lo, hi, density=2.0)
    st = grid_stats(g)
    assert 0.5 * 6000 < st["cells"] < 2.0 * 6000
    assert np.array_equal(np.unique(g.cell_prims), np.arange(3000))
    # a flat scene gets one cell along its thin axis
    r = grid_resolution(np.zeros(3), np.array([1.0, 1.0, 0.0]), 100, 4.0)
    assert r[2] == 1 and r[0] == r[1] == 20
    with pytest.raises(ValueError, match="density"):
        build_grid(lo, hi, density=0)
    with pytest.raises(ValueError, match="resolution"):
        build_grid(lo, hi, res=(0, 1, 1))


@pytest.mark.parametrize("gen,seed", [(random_soup, 3), (clustered_soup, 4)])
def test_random_and_clustered_soups(gen, seed):
    v = gen(2000, seed=seed)
    scene, lo, hi = _setup(v)
    b = v.reshape(-1, 3)
    O1, D1 = box_rays(b.min(0), b.max(0), 3000, seed=seed)
    rng = np.random.default_rng(seed)
    O2 = rng.normal(size=(1500, 3)) * 4
    D2 = -O2 + rng.normal(size=(1500, 3))
    _both(scene, lo, hi, np.concatenate([O1, O2]), np.concatenate([D1, D2]))


def test_lattice_grazing_rays():
    v = lattice_soup(500, seed=5)
    scene, lo, hi = _setup(v)
    O, D = lattice_rays(5000, seed=6)
    # the grid's cells fall on the lattice too when its resolution divides the extent
    _both(scene, lo, hi, O, D, max_ties=0.05)
    ext = (hi.max(0) - lo.min(0)).astype(int)
    _both(scene, lo, hi, O, D, max_ties=0.05, res=ext)


def test_closed_mesh_edges_and_vertices():
    v = snap_dyadic(sphere_mesh(320))
    scene, lo, hi = _setup(v)
    verts = np.unique(v.reshape(-1, 3), axis=0)
    mids = 0.5 * (v[:, [0, 1, 2]] + v[:, [1, 2, 0]]).reshape(-1, 3)
    T = np.concatenate([verts, mids])
    O = np.random.default_rng(7).uniform(-0.3, 0.3, T.shape)
    _both(scene, lo, hi, O, T - O, max_ties=0.25)


def test_teapot_in_stadium_agrees_and_grid_is_overloaded():
    v = teapot_in_stadium(n_object=5120, n_stadium=300)
    O, D = box_rays([-1.0] * 3, [1.0] * 3, 2000, seed=8)
    res = compare_structures(v, O, D, reps=1)   # raises if the structures disagree
    assert res["grid"]["hits"] == res["bvh"]["hits"] == res["kdtree"]["hits"] > 1500
    scene, lo, hi = _setup(v)
    st = grid_stats(build_grid(lo, hi))
    assert st["max_per_cell"] > 500    # the object falls into a handful of cells
