"""Primitive dispatch (triangles, spheres, SDF objects), surface data, areas and bounds."""
import math

import numpy as np
import pytest

from raylab._jit import njit
from raylab.accel.bvh import intersect, scene_from_triangles
from raylab.geometry.primitives import (intersect_prim, intersect_prim_watertight, prim_area, prim_bounds,
                                        scene_prim_bounds, surface_at)


@njit
def _hit_and_surface(scene, prim, o, d, watertight):
    if watertight:
        h, t, b1, b2 = intersect_prim_watertight(scene, prim, o, d, 0.0, np.inf)
    else:
        h, t, b1, b2 = intersect_prim(scene, prim, o, d, 0.0, np.inf)
    p, ng, ns, uv = surface_at(scene, prim, o, d, t, b1, b2)
    return h, t, b1, b2, p, ng, ns, uv


@njit
def _area(scene, prim):
    return prim_area(scene, prim)


def _scene(with_sdf=False):
    tri = np.array([[[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]]])
    sdfs = None
    if with_sdf:
        import raylab.geometry.sdf as sdf   # a project module: fail, not skip, if it breaks
        sdfs = [sdf.translate(sdf.sphere(0.5), (0.0, 0.0, 5.0)).encode()]
    s = scene_from_triangles(tri, spheres=[((5.0, 0.0, 0.0), 1.0)], sdfs=sdfs, reorder=False)
    # give the triangle vertex normals and uvs to interpolate
    n = np.array([[[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [0.0, 0.6, 0.8]]])
    uv = np.array([[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]])
    return s._replace(tri_n=n, tri_uv=uv)


def test_triangle_dispatch_and_surface():
    s = _scene()
    for wt in (False, True):
        h, t, b1, b2, p, ng, ns, uv = _hit_and_surface(s, 0, (0.5, 0.5, 3.0), (0.0, 0.0, -1.0), wt)
        assert h and t == pytest.approx(3.0) and b1 == pytest.approx(0.25) and b2 == pytest.approx(0.25)
        assert np.allclose(p, (0.5, 0.5, 0.0)) and np.allclose(ng, (0, 0, 1))
        want = 0.5 * np.array([0, 0, 1.0]) + 0.25 * np.array([0.6, 0, 0.8]) + 0.25 * np.array([0, 0.6, 0.8])
        assert np.allclose(ns, want / np.linalg.norm(want)) and np.allclose(uv, (0.25, 0.25))
    # from below: ng stays the stored normal (not flipped toward the ray)
    h, t, b1, b2, p, ng, ns, uv = _hit_and_surface(s, 0, (0.5, 0.5, -3.0), (0.0, 0.0, 1.0), False)
    assert h and np.allclose(ng, (0, 0, 1)) and np.dot(ns, ng) > 0
    h, *_ = _hit_and_surface(s, 0, (3.0, 3.0, 3.0), (0.0, 0.0, -1.0), False)
    assert not h


def test_shading_normal_on_the_side_of_ng():
    s = _scene()
    s = s._replace(tri_ng=-s.tri_ng)         # a flipped mesh: ng negated, vertex normals not
    h, t, b1, b2, p, ng, ns, uv = _hit_and_surface(s, 0, (0.5, 0.5, 3.0), (0.0, 0.0, -1.0), False)
    assert np.allclose(ng, (0, 0, -1)) and np.dot(ns, ng) > 0.9


def test_sphere_dispatch_and_surface():
    s = _scene()
    h, t, b1, b2, p, ng, ns, uv = _hit_and_surface(s, 1, (5.0, 0.0, 4.0), (0.0, 0.0, -1.0), False)
    assert h and t == pytest.approx(3.0) and b1 == 0.0
    assert np.allclose(p, (5, 0, 1)) and np.allclose(ng, (0, 0, 1)) and np.allclose(ns, ng)
    assert uv[1] == pytest.approx(0.0, abs=1e-12)
    s2 = s._replace(sph_flip=np.ones(1, np.int8))
    *_, ng2, ns2, _ = _hit_and_surface(s2, 1, (5.0, 0.0, 4.0), (0.0, 0.0, -1.0), False)
    assert np.allclose(ng2, (0, 0, -1))


def test_sdf_dispatch_and_surface():
    s = _scene(with_sdf=True)
    h, t, b1, b2, p, ng, ns, uv = _hit_and_surface(s, 2, (0.0, 0.0, 9.0), (0.0, 0.0, -1.0), False)
    assert h and t == pytest.approx(3.5, abs=1e-4)
    assert np.allclose(ng, (0, 0, 1), atol=1e-4) and uv == (0.0, 0.0)


def test_areas():
    s = _scene()
    assert _area(s, 0) == pytest.approx(2.0)
    assert _area(s, 1) == pytest.approx(4 * math.pi)


def test_prim_bounds_contain_primitives_and_validate(np_rng):
    v = np_rng.normal(size=(200, 3, 3)) * 1e5
    p0 = v[:, 0]
    lo, hi = prim_bounds(p0, v[:, 1] - p0, v[:, 2] - p0, sph_c=[[1, 2, 3]], sph_r=[0.5],
                         sdf_lo=[[0, 0, 0]], sdf_hi=[[1, 1, 1]])
    assert lo.shape == (202, 3)
    # the boxes contain the triangle Möller–Trumbore sees: vertices p0, p0 + e1, p0 + e2 in exact arithmetic
    from fractions import Fraction
    e1 = v[:, 1] - p0
    e2 = v[:, 2] - p0
    for i in range(200):
        for k in range(3):
            pts = [Fraction(p0[i, k]), Fraction(p0[i, k]) + Fraction(e1[i, k]), Fraction(p0[i, k]) + Fraction(e2[i, k])]
            assert Fraction(lo[i, k]) < min(pts) and max(pts) < Fraction(hi[i, k])
    assert np.allclose(lo[200], [0.5, 1.5, 2.5]) and np.allclose(hi[201], [1, 1, 1])
    s = _scene()
    slo, shi = scene_prim_bounds(s)
    assert slo.shape == (2, 3)
    with pytest.raises(ValueError, match="tri_p0"):
        prim_bounds(np.zeros((2, 2)), np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="NaN"):
        prim_bounds(np.full((1, 3), np.nan), np.zeros((1, 3)), np.zeros((1, 3)))
    with pytest.raises(ValueError, match="sph_r"):
        prim_bounds(np.zeros((1, 3)), np.ones((1, 3)), np.ones((1, 3)), sph_c=[[0, 0, 0]], sph_r=[-1.0])


def test_triangle_interpolation_at_asymmetric_barycentrics():
    """At b = (0.35, 0.15, 0.5) every vertex gets a different weight, so exchanging b1 and b2
    (or b0 with either) in the normal or uv interpolation changes the result (at b1 = b2 it
    cannot: ``test_triangle_dispatch_and_surface``)."""
    s = _scene()
    uvs = np.array([[[0.1, 0.2], [0.9, 0.3], [0.4, 0.8]]])
    s = s._replace(tri_uv=uvs)
    n = s.tri_n[0]
    for wt in (False, True):
        h, t, b1, b2, p, ng, ns, uv = _hit_and_surface(s, 0, (0.3, 1.0, 3.0), (0.0, 0.0, -1.0), wt)
        assert h and b1 == pytest.approx(0.15) and b2 == pytest.approx(0.5)
        b = np.array([0.35, 0.15, 0.5])
        want_n = b @ n
        assert np.allclose(ns, want_n / np.linalg.norm(want_n), atol=1e-12, rtol=0), (ns, want_n)
        assert np.allclose(uv, b @ uvs[0], atol=1e-12, rtol=0), (uv, b @ uvs[0])
        assert np.allclose(p, (0.3, 1.0, 0.0), atol=1e-12)


@njit
def _nearest_surface(scene, o, d):
    prim, t, b1, b2 = intersect(scene, o, d, 0.0, np.inf)
    p, ng, ns, uv = surface_at(scene, prim, o, d, t, b1, b2)
    return prim, p, ng, ns


def _icosphere(subdivisions=3):
    import trimesh
    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    v = np.asarray(m.vertices, np.float64)
    v /= np.linalg.norm(v, axis=1)[:, None]
    return v, np.asarray(m.faces, np.int64)


def test_tessellated_sphere_vertex_normals_are_the_sphere_normals():
    """An icosphere whose vertex normals are its (unit) vertex positions: on a flat triangle
    Σ b_i n_i = Σ b_i v_i = p, so the interpolated shading normal is exactly p/|p|, the normal of
    the analytic sphere through the hit's direction, at any barycentrics. A swapped or
    misweighted interpolation tilts it by up to an edge's angle (~0.1 rad here)."""
    v, f = _icosphere(3)
    s = scene_from_triangles(v[f], reorder=True)
    # unit-sphere vertices: each vertex's normal is its position (p0, p0 + e1, p0 + e2)
    p0, e1, e2 = s.tri_p0, s.tri_e1, s.tri_e2
    tri_n = np.stack([p0, p0 + e1, p0 + e2], axis=1)
    tri_n /= np.linalg.norm(tri_n, axis=2)[..., None]
    s = s._replace(tri_n=np.ascontiguousarray(tri_n))
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(400):
        o = rng.normal(size=3)
        o *= 3.0 / np.linalg.norm(o)
        target = rng.uniform(-0.6, 0.6, 3)
        d = target - o
        d /= np.linalg.norm(d)
        prim, p, ng, ns = _nearest_surface(s, tuple(o), tuple(d))
        assert prim >= 0
        want = np.asarray(p) / np.linalg.norm(p)
        worst = max(worst, float(np.max(np.abs(np.asarray(ns) - want))))
    assert worst < 1e-9, worst
