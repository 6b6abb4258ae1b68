"""Orthonormal frames: closed forms, then orthonormality to 1e-12 over millions of normals."""
import numpy as np
import pytest

from raylab._jit import njit
from raylab.core.frame import get_perpendicular, onb_array, onb_duff, onb_gram_schmidt
from raylab.core.rng import uniform_array
from raylab.sampling.warp import warp_sample


def test01_closed_forms():
    s, t = onb_duff((0.0, 0.0, 1.0))
    assert s == (1.0, 0.0, 0.0) and t == (0.0, 1.0, 0.0)
    s, t = onb_duff((0.0, 0.0, -1.0))
    assert s == (1.0, 0.0, 0.0) and t == (0.0, -1.0, 0.0)
    # the lecture's GetPerpendicular: cross with the least aligned axis
    assert get_perpendicular((0.0, 0.0, 1.0)) == (0.0, 1.0, 0.0)       # n × x
    assert get_perpendicular((1.0, 0.0, 0.0)) == (0.0, 0.0, 1.0)       # n × y
    p = get_perpendicular((0.6, 0.0, 0.8))                             # y least aligned
    assert np.allclose(p, np.cross((0.6, 0.0, 0.8), (0, 1, 0)))


@njit
def _max_errors(normals, method):
    """Max deviation from orthonormality and right-handedness over all normals."""
    worst = 0.0
    for i in range(normals.shape[0]):
        n = (normals[i, 0], normals[i, 1], normals[i, 2])
        if method == 0:
            s, t = onb_duff(n)
        else:
            s, t = onb_gram_schmidt(n)
        e = max(abs(s[0] * s[0] + s[1] * s[1] + s[2] * s[2] - 1.0),
                abs(t[0] * t[0] + t[1] * t[1] + t[2] * t[2] - 1.0))
        e = max(e, abs(s[0] * t[0] + s[1] * t[1] + s[2] * t[2]))
        e = max(e, abs(s[0] * n[0] + s[1] * n[1] + s[2] * n[2]))
        e = max(e, abs(t[0] * n[0] + t[1] * n[1] + t[2] * n[2]))
        # s × t = n (right-handed)
        cx = s[1] * t[2] - s[2] * t[1]
        cy = s[2] * t[0] - s[0] * t[2]
        cz = s[0] * t[1] - s[1] * t[0]
        e = max(e, abs(cx - n[0]) + abs(cy - n[1]) + abs(cz - n[2]))
        if not e <= 1e300:          # NaN
            return np.inf
        worst = max(worst, e)
    return worst


def _adversarial():
    rows = []
    for axis in range(3):
        for sgn in (1.0, -1.0):
            for zero in (0.0, -0.0):
                v = np.full(3, zero)
                v[axis] = sgn
                rows.append(v)
    eps = np.concatenate([10.0 ** -np.arange(1, 324, dtype=np.float64), [5e-324, 2.2e-308, 1e-310]])
    for e in eps:
        for sz in (1.0, -1.0):
            for base in ((e, 0.0, sz), (0.0, e, sz), (e, e, sz), (-e, e, sz), (e, -e, sz),
                         (sz, e, 0.0), (sz, 0.0, e), (0.0, sz, e), (e, sz, e)):
                rows.append(base)
    # GetPerpendicular ties: |x| = |y| = |z| and within the lecture's 1e-5 slack
    for d in (0.0, 1e-6, 1e-5, 2e-5, -1e-6):
        for sx in (1, -1):
            for sy in (1, -1):
                for sz in (1, -1):
                    rows.append((sx * (1 + d), sy * 1.0, sz * (1 - d)))
                    rows.append((sx * 1.0, sy * (1 + d), sz * 1.0))
    a = np.array(rows, dtype=np.float64)
    return a / np.linalg.norm(a, axis=1)[:, None]


def test02_adversarial_normals_are_exact_to_1e12():
    a = _adversarial()
    assert a.shape[0] > 5000
    assert np.all(np.abs(np.linalg.norm(a, axis=1) - 1.0) < 1e-15)
    for method in (0, 1):
        assert _max_errors(a, method) < 1e-12, method


def test03_millions_of_random_normals():
    u = uniform_array(77, 2_000_000, 2)
    n = warp_sample("uniform_sphere", u)
    # also clustered near the poles, where Frisvad's original method breaks down
    z = 1.0 - 10.0 ** (-16.0 * u[:500_000, 0])
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = 2 * np.pi * u[:500_000, 1]
    poles = np.column_stack([r * np.cos(phi), r * np.sin(phi), z])
    n = np.concatenate([n, poles, -poles])
    n /= np.linalg.norm(n, axis=1)[:, None]
    for method in (0, 1):
        assert _max_errors(n, method) < 1e-12, method


def test04_vectorised_entry_point_matches_kernels():
    n = _adversarial()[::7]
    for method, fn in (("duff", onb_duff), ("gram_schmidt", onb_gram_schmidt)):
        s, t = onb_array(n, method)
        for i in range(0, n.shape[0], 50):
            si, ti = fn(tuple(n[i]))
            assert np.array_equal(s[i], si) and np.array_equal(t[i], ti)
    with pytest.raises(ValueError, match="method"):
        onb_array(n, "frisvad")
    with pytest.raises(ValueError, match="shape"):
        onb_array(np.zeros((3, 2)))
