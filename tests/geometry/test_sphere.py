"""Ray–sphere (Ray Tracing Gems ch. 7 formulation), surface frame, uv and area."""
import math
from fractions import Fraction

import numpy as np
import pytest

from raylab._jit import njit
from raylab.geometry.sphere import intersect_sphere, sphere_area, sphere_surface


@njit
def _batch(O, D, c, r, tmin, tmax, hit, t):
    for i in range(O.shape[0]):
        h, ti = intersect_sphere((O[i, 0], O[i, 1], O[i, 2]), (D[i, 0], D[i, 1], D[i, 2]),
                                 (c[0], c[1], c[2]), r, tmin, tmax)
        hit[i] = h
        t[i] = ti


def _run(O, D, c, r, tmin=0.0, tmax=np.inf):
    O = np.atleast_2d(np.asarray(O, float))
    D = np.atleast_2d(np.asarray(D, float))
    hit = np.empty(O.shape[0], bool)
    t = np.empty(O.shape[0])
    _batch(O, D, np.asarray(c, float), float(r), tmin, tmax, hit, t)
    return hit, t


def test_axis_ray_closed_form():
    hit, t = _run([0, 0, -5], [0, 0, 1], [0, 0, 0], 2.0)
    assert hit[0] and t[0] == 3.0
    hit, t = _run([0, 0, -5], [0, 0, 2], [0, 0, 0], 2.0)      # unnormalised direction
    assert hit[0] and t[0] == 1.5
    hit, t = _run([0, 0, 0], [0, 0, 1], [0, 0, 0], 2.0)      # from inside: the exit
    assert hit[0] and t[0] == 2.0
    hit, t = _run([0, 0, -5], [0, 0, -1], [0, 0, 0], 2.0)    # behind
    assert not hit[0]
    hit, t = _run([0, 2.0001, -5], [0, 0, 1], [0, 0, 0], 2.0)  # just outside
    assert not hit[0]
    hit, t = _run([0, 0, -5], [0, 0, 1], [0, 0, 0], 2.0, tmin=3.5, tmax=10)  # entry excluded -> exit
    assert hit[0] and t[0] == 7.0


def test_random_rays_match_exact_roots(np_rng):
    c = np.array([0.3, -0.2, 0.5])
    r = 0.7
    O = np_rng.uniform(-3, 3, (2000, 3))
    D = (c + np_rng.normal(size=(2000, 3)) * 0.5) - O
    hit, t = _run(O, D, c, r)
    f = O - c
    a = (D * D).sum(1)
    b = (f * D).sum(1)
    cc = (f * f).sum(1) - r * r
    disc = b * b - a * cc
    expect = disc >= 0
    # reference roots in long double-ish via numpy float64 on the well-conditioned formula
    t0 = (-b - np.sqrt(np.maximum(disc, 0))) / a
    t1 = (-b + np.sqrt(np.maximum(disc, 0))) / a
    ref = np.where(t0 >= 0, t0, t1)
    ok = expect & (ref >= 0) & (np.abs(disc) > 1e-9)
    assert np.array_equal(hit[ok], np.ones(ok.sum(), bool))
    assert np.allclose(t[ok], ref[ok], rtol=1e-10)
    miss = ~expect & (disc < -1e-9)
    assert not hit[miss].any()


def test_far_small_sphere_keeps_precision():
    """RTG ch. 7: the textbook quadratic loses a small sphere seen from far away; this one does not."""
    r = 1e-4
    c = np.array([1e5 + 0.25, 0.0, 0.0])
    offs = np.linspace(-0.9, 0.9, 41) * r
    O = np.zeros((41, 3))
    D = np.stack([np.full(41, c[0]), offs, np.zeros(41)], 1)   # aim at points across the disk
    D /= np.linalg.norm(D, axis=1, keepdims=True)
    hit, t = _run(O, D, c, r)
    assert hit.all()
    dist = np.linalg.norm(O + t[:, None] * D - c, axis=1)
    assert np.all(np.abs(dist - r) < 1e-3 * r)
    # the textbook discriminant b^2 - 4ac cancels catastrophically here
    f = O - c
    b = 2 * (f * D).sum(1)
    cc = (f * f).sum(1) - r * r
    disc = b * b - 4 * cc
    with np.errstate(invalid="ignore"):
        tt = (-b - np.sqrt(disc)) / 2
        dt = np.abs(np.linalg.norm(O + tt[:, None] * D - c, axis=1) - r)
    bad = ~(disc >= 0) | ~(dt < 1e-2 * r)
    assert bad.mean() > 0.2


def test_tangent_and_grazing():
    hit, t = _run([-5, 1.0, 0], [1, 0, 0], [0, 0, 0], 1.0)
    assert hit[0] and abs(t[0] - 5.0) < 1e-6
    hit, t = _run([-5, 1.0 + 1e-12, 0], [1, 0, 0], [0, 0, 0], 1.0)
    assert not hit[0]


def test_surface_point_normal_uv_and_flip():
    @njit
    def surf(c, r, flip, o, d, t):
        return sphere_surface(c, r, flip, o, d, t)
    c = (1.0, 2.0, 3.0)
    p, n, uv = surf(c, 2.0, False, (1.0, 2.0, -5.0), (0.0, 0.0, 1.0), 6.0)
    assert np.allclose(p, (1, 2, 1)) and np.allclose(n, (0, 0, -1)) and np.isclose(uv[1], 1.0)
    p, n, uv = surf(c, 2.0, True, (1.0, 2.0, -5.0), (0.0, 0.0, 1.0), 6.0)
    assert np.allclose(n, (0, 0, 1))
    # Mitsuba: u = atan2(y, x)/(2 pi) in [0, 1), v = acos(z)/pi
    for ang in np.linspace(-3, 3, 13):
        x, y = math.cos(ang), math.sin(ang)
        p, n, uv = surf((0.0, 0.0, 0.0), 1.0, False, (0.0, 0.0, 0.0), (x, y, 0.0), 1.0)
        assert 0 <= uv[0] < 1 and np.isclose(uv[0], (ang % (2 * math.pi)) / (2 * math.pi))
        assert np.isclose(uv[1], 0.5)
    # re-projection: the point lies on the sphere to an ulp even for a sloppy t
    p, n, uv = surf(c, 2.0, False, (1.0, 2.0, -5.0), (0.0, 0.0, 1.0), 6.0 + 1e-9)
    assert abs(np.linalg.norm(np.subtract(p, c)) - 2.0) < 1e-15


def test_area():
    assert sphere_area(2.0) == pytest.approx(16 * math.pi)
    assert Fraction(sphere_area(1.0)) == Fraction(4 * math.pi)
