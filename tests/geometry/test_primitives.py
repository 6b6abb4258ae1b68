"""Primitive dispatch (triangles, spheres, SDF objects), surface data, areas and bounds."""
import math

import numpy as np
import pytest

from raylab._jit import njit
from raylab.accel.bvh import scene_from_triangles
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
        sdf = pytest.importorskip("raylab.geometry.sdf")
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
