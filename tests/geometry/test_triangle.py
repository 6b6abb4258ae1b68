"""Ray–triangle tests (Lecture §2): Möller–Trumbore, Baldwin–Weber, watertight, vs exact rationals."""
import math
from fractions import Fraction

import numpy as np
import pytest

from raylab.geometry.triangle import (METHODS, RAY_CASES, TriangleSoup, bw_matrix, bw_precompute,
                                      bw_precompute_many, closest_hits, intersect_pairs, intersect_triangle_bw,
                                      intersect_triangle_exact, intersect_triangle_mt,
                                      intersect_triangle_watertight, make_triangle_soup, ray_cases,
                                      relative_error_t, shared_edge_rays, triangle_condition,
                                      triangle_reference)

INF = math.inf


def _one(method, o, d, p0, p1, p2, tmin=0.0, tmax=INF):
    """One ray against one triangle through the scalar kernel of ``method``."""
    o, d, p0, p1, p2 = (tuple(float(x) for x in v) for v in (o, d, p0, p1, p2))
    if method == "mt":
        e1 = tuple(a - b for a, b in zip(p1, p0))
        e2 = tuple(a - b for a, b in zip(p2, p0))
        return intersect_triangle_mt(o, d, p0, e1, e2, tmin, tmax)
    if method == "bw":
        return intersect_triangle_bw(o, d, bw_matrix(p0, p1, p2), tmin, tmax)
    return intersect_triangle_watertight(o, d, p0, p1, p2, tmin, tmax)


# ---- 1. closed forms -------------------------------------------------------------------------------

# a triangle whose normal (-4, -8, 16) has a power-of-two largest component, so that every method,
# Baldwin-Weber's divisions included, is exact on dyadic rays
TRI = ((0.0, 0.0, 0.0), (4.0, 0.0, 1.0), (0.0, 4.0, 2.0))


@pytest.mark.parametrize("method", METHODS)
def test_centre_hit_closed_form(method):
    p0, p1, p2 = TRI
    # point with b1 = 1/4, b2 = 1/2: (1, 2, 1.25); come from above along -z, direction of length 2
    hit, t, b1, b2 = _one(method, (1.0, 2.0, 5.25), (0.0, 0.0, -2.0), p0, p1, p2)
    assert hit and (t, b1, b2) == (2.0, 0.25, 0.5)
    # same point from below (back face: all tests are two-sided)
    hit, t, b1, b2 = _one(method, (1.0, 2.0, -2.75), (0.0, 0.0, 1.0), p0, p1, p2)
    assert hit and (t, b1, b2) == (4.0, 0.25, 0.5)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("point,b", [
    ((2.0, 0.0, 0.5), (0.5, 0.0)),      # edge p0-p1
    ((0.0, 1.0, 0.5), (0.0, 0.25)),     # edge p0-p2
    ((1.0, 3.0, 1.75), (0.25, 0.75)),   # edge p1-p2
    ((0.0, 0.0, 0.0), (0.0, 0.0)),      # vertex p0
    ((4.0, 0.0, 1.0), (1.0, 0.0)),      # vertex p1
    ((0.0, 4.0, 2.0), (0.0, 1.0)),      # vertex p2
])
@pytest.mark.parametrize("v", [(0.0, 0.0, 1.0), (0.5, -0.25, 2.0), (-1.0, 0.75, -0.5)])
def test_exact_edge_and_vertex_hits(method, point, b, v):
    """Rays that pass exactly through an edge or a vertex hit (edges are inside)."""
    o = tuple(p + 4 * q for p, q in zip(point, v))
    d = tuple(-q for q in v)
    ref = intersect_triangle_exact(o, d, *TRI)
    assert ref.hit and ref.t == 4 and (ref.b1, ref.b2) == b
    hit, t, b1, b2 = _one(method, o, d, *TRI)
    # exact up to the final reciprocal 1/det (MT, watertight), which is rounded unless det is 2^k
    assert hit and t == pytest.approx(4.0, rel=4e-16) and (b1, b2) == pytest.approx(b, abs=2e-16)


@pytest.mark.parametrize("method", METHODS)
def test_t_range_is_inclusive(method):
    o, d = (1.0, 2.0, 5.25), (0.0, 0.0, -1.0)
    assert _one(method, o, d, *TRI, tmin=4.0, tmax=4.0)[0]
    assert not _one(method, o, d, *TRI, tmin=0.0, tmax=3.9999999)[0]
    assert not _one(method, o, d, *TRI, tmin=4.0000001)[0]
    assert not _one(method, (1.0, 2.0, -1.0), d, *TRI)[0]          # triangle behind the origin


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("name,o,d,tri", [
    ("outside p0-p1", (2.0, -0.5, 5.0), (0.0, 0.0, -1.0), TRI),
    ("outside p0-p2", (-0.5, 2.0, 5.0), (0.0, 0.0, -1.0), TRI),
    ("outside p1-p2", (3.0, 3.0, 5.0), (0.0, 0.0, -1.0), TRI),
    ("parallel above", (0.5, 0.5, 3.0), (1.0, 0.0, 0.0), ((0, 0, 1.0), (1, 0, 1.0), (0, 1, 1.0))),
    ("in the plane", (-1.0, 0.25, 1.0), (1.0, 0.0, 0.0), ((0, 0, 1.0), (1, 0, 1.0), (0, 1, 1.0))),
    ("in a tilted plane", (-4.0, 0.0, -1.0), (4.0, 0.0, 1.0), TRI),
    ("collinear vertices", (1.0, 1.0, 5.0), (0.0, 0.0, -1.0), ((0, 0, 0.0), (1, 1, 0.0), (2, 2, 0.0))),
    ("coincident vertices", (0.0, 0.0, 5.0), (0.0, 0.0, -1.0), ((0, 0, 0.0), (0, 0, 0.0), (1, 0, 0.0))),
    ("nan direction", (1.0, 2.0, 5.0), (0.0, math.nan, -1.0), TRI),
    ("zero direction", (1.0, 2.0, 5.0), (0.0, 0.0, 0.0), TRI),
])
def test_misses(method, name, o, d, tri):
    hit, t, b1, b2 = _one(method, o, d, *tri)
    assert not hit and t == INF
    if all(math.isfinite(x) for x in d):
        assert not intersect_triangle_exact(o, d, *tri).hit


def test_exact_reference_rational_answer():
    r = intersect_triangle_exact((0.0, 0.0, 1.0), (1.0, 1.0, -3.0), (0, 0, 0), (1, 0, 0), (0, 1, 0))
    assert r.hit and r.t == Fraction(1, 3) and r.b1 == r.b2 == Fraction(1, 3)
    r = intersect_triangle_exact((0.0, 0.0, 1.0), (0.1, 0.2, -1.0), (0, 0, 0), (1, 0, 0), (0, 1, 0))
    assert r.t == 1 and r.b1 == Fraction(0.1) and r.b2 == Fraction(0.2)   # the floats' exact values
    assert intersect_triangle_exact((0, 0, 1.0), (1, 0, 0.0), (0, 0, 0), (1, 0, 0), (0, 1, 0)).parallel
    with pytest.raises(ValueError, match="finite"):
        intersect_triangle_exact((0, 0, math.inf), (1, 0, 0), (0, 0, 0), (1, 0, 0), (0, 1, 0))


# ---- 2. Baldwin-Weber precompute ---------------------------------------------------------------------

def test_bw_matrix_maps_triangle_to_unit_triangle():
    rng = np.random.default_rng(11)
    tris = rng.normal(size=(300, 3, 3)) * 3
    tris[:100] *= 1e-6
    tris[100:200] *= 1e6
    m = bw_precompute_many(tris)
    assert m.shape == (300, 12)
    M = m.reshape(-1, 3, 4)
    for i in range(len(tris)):
        p0, p1, p2 = tris[i]
        n = np.cross(p1 - p0, p2 - p0)
        k = int(np.argmax(np.abs(n)))
        for p, expect in [(p0, (0, 0, 0)), (p1, (1, 0, 0)), (p2, (0, 1, 0)), (p0 + np.eye(3)[k], (0, 0, 1))]:
            scale = np.abs(M[i, :, :3]) @ np.abs(p) + np.abs(M[i, :, 3])   # rounding is relative to this
            assert np.all(np.abs(M[i, :, :3] @ p + M[i, :, 3] - expect) <= 1e-14 * scale + 1e-15)
        assert M[i, 2, k] == 1.0 and M[i, 0, k] == 0.0 and M[i, 1, k] == 0.0   # the free axis
    np.testing.assert_array_equal(bw_precompute(*tris[7]), m[7])
    np.testing.assert_array_equal(np.array(bw_matrix(*(tuple(v) for v in tris[7]))), m[7])


def test_bw_degenerate_triangle_never_hits():
    m = bw_precompute((0, 0, 0), (1, 1, 1), (2, 2, 2))
    assert np.isnan(m).all()
    assert not intersect_triangle_bw((1.0, 1.0, 5.0), (0.0, 0.0, -1.0), m, 0.0, INF)[0]
    with pytest.raises(ValueError, match=r"\(T, 3, 3\)"):
        bw_precompute_many(np.zeros((4, 3)))


# ---- 3. against the exact reference on random and adversarial rays -----------------------------------

def _rays_through(rng, tris, bary, spread):
    """Rays from random origins (distance ~ spread) through the points with the given barycentrics."""
    p0, p1, p2 = tris[:, 0], tris[:, 1], tris[:, 2]
    pt = p0 + bary[:, :1] * (p1 - p0) + bary[:, 1:] * (p2 - p0)
    o = pt + rng.normal(size=pt.shape) * spread
    return o, pt - o


EPS = 2.0 ** -52
C = 32      # measured worst cases are <= 8 (see triangle_condition); 4x headroom


def _bounds(method, o, d, tris):
    """Per-ray error bounds for t (relative) and for b1, b2 (absolute), from the condition number."""
    p0 = tris[:, 0]
    kappa = triangle_condition(o, d, p0, tris[:, 1], tris[:, 2])
    ell = np.minimum(np.linalg.norm(tris[:, 1] - p0, axis=1), np.linalg.norm(tris[:, 2] - p0, axis=1))
    f_o = 1 + np.linalg.norm(o - p0, axis=1) / ell      # T = o - p0 cancels for far origins
    f_p = 1 + np.linalg.norm(p0, axis=1) / ell          # BW's matrix offsets for far triangles
    if method == "bw":
        return C * EPS * kappa * f_p, C * EPS * kappa * f_o * f_p ** 2
    return C * EPS * kappa, C * EPS * kappa * f_o


def test_ray_cases_kinds():
    with pytest.raises(ValueError, match="unknown ray case"):
        ray_cases("sideways")
    o, d, tris = ray_cases("grazing-1e-8", n=50, seed=1)
    kappa = triangle_condition(o, d, tris[:, 0], tris[:, 1], tris[:, 2])
    assert kappa.min() > 1e7                               # grazing: kappa ~ 1/cos
    o, d, tris = ray_cases("far-triangles", n=50, seed=1)
    assert np.abs(tris).min() > 9e4


@pytest.fixture(scope="module", params=RAY_CASES)
def case(request):
    o, d, tris = ray_cases(request.param, n=1500, seed=100 + RAY_CASES.index(request.param))
    ref = triangle_reference(o, d, tris[:, 0], tris[:, 1], tris[:, 2])
    return request.param, o, d, tris, ref


@pytest.mark.parametrize("method", METHODS)
def test_against_exact_reference(case, method):
    """Errors within C·ε·κ of the exact answer; decisions differ only within that of an edge."""
    name, o, d, tris, ref = case
    bound_t, bound_b = _bounds(method, o, d, tris)
    hit, t, b1, b2 = intersect_pairs(method, o, d, tris[:, 0], tris[:, 1], tris[:, 2])
    assert not ref.parallel.any()
    wrong = hit != ref.hit
    assert np.all(np.abs(ref.margin[wrong]) <= bound_b[wrong])
    if name in ("edges", "vertices"):
        assert wrong.sum() > 0.05 * len(o)                 # the coin flips are real ...
        assert np.abs(ref.margin[wrong]).max() < 1e-11     # ... and all within rounding of the boundary
    both = hit & ref.hit
    assert both.sum() > 0.05 * len(o)
    rel = relative_error_t(np.where(both, t, np.nan), ref)
    assert np.all(rel[both] <= bound_t[both])
    assert np.all(np.abs(b1 - ref.b1)[both] <= bound_b[both])
    assert np.all(np.abs(b2 - ref.b2)[both] <= bound_b[both])
    assert np.all(t[~hit] == INF)          # misses report t = inf
    if name == "grazing-1e-12":
        assert np.nanmax(rel) > 1e-6                        # the failure mode is real: ~eps/cos


def test_bw_loses_digits_far_from_the_origin():
    """BW's documented failure mode, measured against MT on the same rays (1e5 away, unit size)."""
    o, d, tris = ray_cases("far-triangles", n=1500, seed=5)
    ref = triangle_reference(o, d, tris[:, 0], tris[:, 1], tris[:, 2])
    err = {}
    for m in ("mt", "bw"):
        hit, t, _, _ = intersect_pairs(m, o, d, tris[:, 0], tris[:, 1], tris[:, 2])
        err[m] = np.nanmax(relative_error_t(np.where(hit & ref.hit, t, np.nan), ref))
    assert err["mt"] < 1e-11 and err["bw"] > 1e3 * err["mt"]


# ---- 4. properties ---------------------------------------------------------------------------------

@pytest.mark.parametrize("method", METHODS)
def test_rays_through_interior_points_hit(method):
    rng = np.random.default_rng(21)
    n = 20000
    tris = rng.normal(size=(n, 3, 3)) * rng.uniform(0.01, 10, (n, 1, 1))
    bary = rng.dirichlet([1, 1, 1], n)
    bary = bary[bary.min(axis=1) > 1e-6]
    tris = tris[: len(bary)]
    pt = np.einsum("nk,nkj->nj", bary, tris)
    o = pt + rng.normal(size=pt.shape) * 5
    d = pt - o                                                # t = 1 at the aimed point
    hit, t, b1, b2 = intersect_pairs(method, o, d, tris[:, 0], tris[:, 1], tris[:, 2])
    assert hit.all()
    assert np.abs(t - 1).max() < 1e-9
    assert np.abs(b1 - bary[:, 1]).max() < 1e-8 and np.abs(b2 - bary[:, 2]).max() < 1e-8
    assert b1.min() >= 0 and b2.min() >= 0 and (b1 + b2).max() <= 1 + 1e-15
    # the reported (t, b) describe the same point
    hp = o + t[:, None] * d
    bp = tris[:, 0] + b1[:, None] * (tris[:, 1] - tris[:, 0]) + b2[:, None] * (tris[:, 2] - tris[:, 0])
    assert np.abs(hp - bp).max() < 1e-8 * np.abs(tris).max()


def test_methods_agree_away_from_edges():
    rng = np.random.default_rng(22)
    n = 20000
    tris = rng.normal(size=(n, 3, 3))
    o, d = _rays_through(rng, tris, rng.uniform(-0.5, 1.5, (n, 2)), 4.0)
    res = {m: intersect_pairs(m, o, d, tris[:, 0], tris[:, 1], tris[:, 2]) for m in METHODS}
    h0, t0 = res["mt"][:2]
    assert 0.1 < h0.mean() < 0.5
    for m in ("bw", "watertight"):
        h, t = res[m][:2]
        assert (h != h0).sum() <= 2          # coincidences within rounding of an edge only
        both = h & h0
        assert np.abs(t[both] - t0[both]).max() < 1e-10 * np.abs(t0[both]).max()


def test_jitted_matches_python():
    rng = np.random.default_rng(23)
    tris = rng.normal(size=(200, 3, 3))
    o, d = _rays_through(rng, tris, rng.uniform(-0.2, 1.2, (200, 2)), 3.0)
    for i in range(200):
        args = (tuple(o[i]), tuple(d[i]), tuple(tris[i, 0]), tuple(tris[i, 1] - tris[i, 0]),
                tuple(tris[i, 2] - tris[i, 0]), 0.0, INF)
        assert intersect_triangle_mt(*args) == intersect_triangle_mt.py_func(*args)
        wargs = (tuple(o[i]), tuple(d[i]), *(tuple(v) for v in tris[i]), 0.0, INF)
        assert intersect_triangle_watertight(*wargs) == intersect_triangle_watertight.py_func(*wargs)


# ---- 5. watertightness -------------------------------------------------------------------------------

def _shared_edge_leaks(method, n=4000, seed=31):
    """Rays aimed at a shared edge (from a non-silhouette side) that hit neither triangle."""
    o, d, ta, tb = shared_edge_rays(n, seed)
    assert (triangle_reference(o, d, ta[:, 0], ta[:, 1], ta[:, 2]).hit
            | triangle_reference(o, d, tb[:, 0], tb[:, 1], tb[:, 2]).hit).all()   # exactly, no gap
    ha = intersect_pairs(method, o, d, ta[:, 0], ta[:, 1], ta[:, 2])[0]
    hb = intersect_pairs(method, o, d, tb[:, 0], tb[:, 1], tb[:, 2])[0]
    return int((~(ha | hb)).sum()), len(o)


def test_watertight_has_no_leaks_on_shared_edges():
    leaks, total = _shared_edge_leaks("watertight")
    assert total > 1000 and leaks == 0


def test_watertight_closed_mesh_from_inside():
    """From inside a closed octahedron every ray aimed at a vertex or an edge hits a face."""
    rng = np.random.default_rng(32)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    verts = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float) @ q.T * 1.7 + 0.3
    faces = [(0, 2, 4), (2, 1, 4), (1, 3, 4), (3, 0, 4), (2, 0, 5), (1, 2, 5), (3, 1, 5), (0, 3, 5)]
    soup = make_triangle_soup(verts[np.array(faces)])
    edges = {tuple(sorted((f[i], f[(i + 1) % 3]))) for f in faces for i in range(3)}
    targets = [verts[i] for i in range(6)]
    for i, j in edges:
        targets += [verts[i] + s * (verts[j] - verts[i]) for s in rng.uniform(0, 1, 200)]
    targets = np.array(targets)
    o = 0.3 + rng.normal(size=targets.shape) * 0.2          # random points inside
    d = targets - o
    prim, t, _, _ = closest_hits(soup, o, d, "watertight")
    assert (prim >= 0).all()
    assert np.abs(t - 1).max() < 1e-12


# ---- 6. batch entry points -----------------------------------------------------------------------------

@pytest.mark.parametrize("method", METHODS)
def test_closest_hits_is_min_over_triangles(method):
    rng = np.random.default_rng(41)
    tris = rng.uniform(-1, 1, (30, 3, 3)) * 0.5 + rng.uniform(-1, 1, (30, 1, 3))
    soup = make_triangle_soup(tris)
    assert isinstance(soup, TriangleSoup) and soup.bw.shape == (30, 12)
    n = 500
    o = np.tile([0.0, 0.0, -4.0], (n, 1))
    d = np.c_[rng.uniform(-0.4, 0.4, (n, 2)), np.ones(n)]
    prim, t, b1, b2 = closest_hits(soup, o, d, method)
    all_t = np.stack([intersect_pairs(method, o, d, *(tris[j, k] for k in range(3)))[1] for j in range(30)], 1)
    np.testing.assert_array_equal(t, all_t.min(axis=1))
    hit = np.isfinite(t)
    assert 0.1 < hit.mean() < 0.95
    assert np.all(prim[~hit] == -1) and np.all(t[hit] == all_t[hit, prim[hit]])
    prim2, t2, _, _ = closest_hits(soup, o, d, method, tmax=4.0)
    assert np.all(t2[np.isfinite(t2)] <= 4.0) and np.all(prim2[t > 4.0] == -1)


def test_batch_input_errors():
    with pytest.raises(ValueError, match="unknown triangle test"):
        intersect_pairs("plucker", np.zeros((1, 3)), np.ones((1, 3)), *TRI)
    with pytest.raises(ValueError, match="last axis of 3"):
        intersect_pairs("mt", np.zeros((1, 2)), np.ones((1, 3)), *TRI)
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        intersect_pairs("mt", np.zeros((2, 2, 3)), np.ones((2, 2, 3)), *TRI)
    with pytest.raises(ValueError, match="origins"):
        closest_hits(np.array([TRI]), np.zeros((3, 3)), np.ones((2, 3)))
