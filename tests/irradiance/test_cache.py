"""The irradiance cache's pieces against brute force (lecture §16).

1. A record's irradiance and both gradients against Lambert's exact irradiance from a
   rectangular emitter and its finite differences (Ward & Heckbert's formulas, signs included);
2. Ward's weight against its formula, and the "in front" test;
3. the octree lookup returns exactly what testing every record returns, with and without
   gradients, on random records on the faces of a cube, radii over 1.7 decades;
4. serial insertion keeps a candidate only where the records before it do not cover it, and
   survives growing its arrays.
"""
import math

import numpy as np
import pytest

from raylab.irradiance import (IrradianceCache, cell_direction, interpolate, interpolate_brute, record_from_samples,
                               strata, ward_weight)

# ---- 1. a record against Lambert's formula --------------------------------------------------

RECT = np.array([[-0.3, -0.5, 1.0], [1.5, -0.5, 1.0], [1.5, 0.8, 1.0], [-0.3, 0.8, 1.0]])
"""An emitter of radiance 1 facing down at height 1, off-centre in x and y, over a black
ceiling at height 2 (so every ray hits something at a finite distance)."""


def lambert_irradiance(p, n):
    """Irradiance at p (normal n) from the polygon RECT of unit radiance: E = ½ Σ Θₑ (γₑ·n)."""
    u = [(v - p) / np.linalg.norm(v - p) for v in RECT]
    total = 0.0
    for i in range(len(u)):
        a, b = u[i], u[(i + 1) % len(u)]
        c = np.cross(a, b)
        total += math.acos(np.clip(a @ b, -1.0, 1.0)) * (c / np.linalg.norm(c)) @ n
    return abs(total) / 2.0


def record_over_plane(M, N, rng):
    """A record at the origin (normal +z) from M×N cells traced analytically against RECT."""
    MN = M * N
    L = np.zeros((MN, 3))
    dist = np.zeros(MN)
    st, ct, ph = np.zeros(MN), np.zeros(MN), np.zeros(MN)
    for j in range(M):
        for k in range(N):
            i = j * N + k
            d, st[i], ct[i], ph[i] = cell_direction.py_func(j, k, M, N, rng.random(), rng.random())
            t = 1.0 / d[2]
            hx, hy = t * d[0], t * d[1]
            if RECT[0, 0] <= hx <= RECT[1, 0] and RECT[0, 1] <= hy <= RECT[2, 1]:
                L[i] = 1.0
                dist[i] = t
            else:
                dist[i] = 2.0 * t        # the black ceiling
    gr = np.zeros((3, 3))
    gt = np.zeros((3, 3))
    E, R = record_from_samples(L, dist, st, ct, ph, M, N, (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), gr, gt)
    return E[0], gr[0], gt[0], R


def test_record_matches_lambert_and_its_finite_differences():
    """Mean of 40 independent records (30 × 94 cells) within 5 standard errors plus 1 % of the
    exact E, ∂E/∂x, ∂E/∂y (translation in the tangent plane) and ∂E/∂α about x and y (turning
    the normal); Ward & Heckbert's gradient has a small discretisation bias (0.5 % at this
    resolution) that the 1 % covers. A sign error, a swapped axis or cos θ for cos² θ is off
    by 10 % to 200 %."""
    p = np.zeros(3)
    n = np.array([0.0, 0.0, 1.0])
    h = 1e-5
    E0 = lambert_irradiance(p, n)
    dE_dx = [(lambert_irradiance(p + h * e, n) - lambert_irradiance(p - h * e, n)) / (2 * h) for e in np.eye(3)[:2]]

    def turned(axis, angle):
        return n * math.cos(angle) + np.cross(axis, n) * math.sin(angle)
    dE_da = [(lambert_irradiance(p, turned(a, h)) - lambert_irradiance(p, turned(a, -h))) / (2 * h)
             for a in np.eye(3)[:2]]
    rng = np.random.default_rng(11)
    rows = []
    for _ in range(40):
        E, gr, gt, R = record_over_plane(30, 94, rng)
        assert gr[2] == 0.0 and gt[2] == 0.0       # both gradients lie in the tangent plane
        rows.append([E, gt[0], gt[1], gr[0], gr[1]])
    rows = np.array(rows)
    mean = rows.mean(axis=0)
    se = rows.std(axis=0, ddof=1) / math.sqrt(len(rows))
    exact = np.array([E0, dE_dx[0], dE_dx[1], dE_da[0], dE_da[1]])
    assert np.all(np.abs(exact) > 0.1), exact      # every component is tested for something
    assert np.all(np.abs(mean - exact) <= 5 * se + 0.01 * np.abs(exact)), (mean, exact, se)


def test_harmonic_mean_distance_and_strata():
    """R = MN / Σ 1/r (Ward 1988); a ray that escapes adds nothing to the sum; N ≈ πM."""
    M, N = strata(256)
    assert M * N <= 256 and abs(N / M - math.pi) < 1.0
    MN = M * N
    dist = np.full(MN, 2.0)
    dist[::2] = np.inf
    st, ct, ph = np.full(MN, 0.5), np.full(MN, math.sqrt(0.75)), np.zeros(MN)
    E, R = record_from_samples(np.ones((MN, 3)), dist, st, ct, ph, M, N, (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0),
                               np.zeros((3, 3)), np.zeros((3, 3)))
    assert R == pytest.approx(MN / (np.isfinite(dist).sum() / 2.0))
    assert E[0] == pytest.approx(math.pi)           # E = π/(MN) Σ L for L = 1: the unit sky
    with pytest.raises(ValueError):
        strata(2)
    # a ray that hits at distance 0 (a record in a corner, far from the origin where the origin's
    # offset reaches the next wall) makes R = 0, which the integrator clamps, and no infinite
    # gradient: before, its 1/0 times a zero radiance difference put NaN into the image
    L = np.zeros((MN, 3))
    L[1::3] = 1.0
    dist = np.full(MN, 2.0)
    dist[5] = 0.0
    gr, gt = np.zeros((3, 3)), np.zeros((3, 3))
    E, R = record_from_samples(L, dist, st, ct, ph, M, N, (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), gr, gt)
    assert R == 0.0 and np.all(np.isfinite(gt)) and np.all(np.isfinite(gr)) and np.any(gt != 0.0)


# ---- 2. Ward's weight -----------------------------------------------------------------------

def test_ward_weight_formula_and_front_test():
    w = ward_weight.py_func
    n = (0.0, 0.0, 1.0)
    assert w((0.3, 0.0, 0.0), n, (0.0, 0.0, 0.0), n, 2.0) == pytest.approx(1.0 / 0.15)
    tilted = (math.sin(0.4), 0.0, math.cos(0.4))
    assert w((0.0, 0.0, 0.0), n, (0.0, 0.0, 0.0), tilted, 1.0) == pytest.approx(1.0 / math.sqrt(1 - math.cos(0.4)))
    # a record 0.5 R above p (along the normals) is in front of it: unusable
    assert w((0.0, 0.0, 0.0), n, (0.0, 0.0, 0.5), n, 1.0) == 0.0
    assert w((0.0, 0.0, 0.0), n, (0.0, 0.0, -0.5), n, 1.0) == pytest.approx(2.0)   # behind: usable
    assert w((0.0, 0.0, 0.0), n, (0.0, 0.0, 0.0), n, 1.0) > 1e9                      # at the record


# ---- 3. octree against brute force ----------------------------------------------------------

def _random_cache(rng, n_rec, a, capacity=8):
    """Candidates on the six faces of [-1, 1]³ (records lie on surfaces), normals facing in,
    radii log-uniform over [0.02, 1], random E and gradients."""
    cache = IrradianceCache((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0), a, capacity=capacity)
    p = rng.uniform(-1, 1, (n_rec, 3))
    axis = rng.integers(0, 3, n_rec)
    side = rng.choice([-1.0, 1.0], n_rec)
    p[np.arange(n_rec), axis] = side
    nrm = np.zeros((n_rec, 3))
    nrm[np.arange(n_rec), axis] = -side
    E = rng.uniform(0.1, 2.0, (n_rec, 3))
    R = np.exp(rng.uniform(math.log(0.02), math.log(1.0), n_rec))
    gr = rng.normal(size=(n_rec, 3, 3))
    gt = rng.normal(size=(n_rec, 3, 3))
    return cache, (p, nrm, E, R, gr, gt)


def test_octree_lookup_equals_brute_force():
    rng = np.random.default_rng(5)
    a = 0.3
    cache, cand = _random_cache(rng, 6000, a)
    kept = cache.insert(*cand)
    assert kept == len(cache) and 100 < kept < 6000      # some were covered by earlier ones
    # queries near the faces (some just outside the cube), normals tilted from the faces'
    q, qn = cand[0][:4000] + rng.normal(scale=0.05, size=(4000, 3)), cand[1][:4000] + rng.normal(scale=0.3, size=(4000, 3))
    qn /= np.linalg.norm(qn, axis=1, keepdims=True)
    c = cache.arrays
    found_any = 0
    tested_octree = 0
    for grad in (0, 1):
        for x, nn in zip(q, qn):
            f1, e1, w1, t1 = interpolate(c, tuple(x), tuple(nn), a, grad)
            f2, e2, w2, t2 = interpolate_brute(c, tuple(x), tuple(nn), a, grad)
            assert f1 == f2
            if f1:
                found_any += 1
                np.testing.assert_allclose(e1, e2, rtol=1e-12, atol=1e-14)
                assert w1 == pytest.approx(w2, rel=1e-12)
            tested_octree += t1
    assert found_any > 1000
    assert tested_octree < 0.1 * 2 * len(q) * len(cache)   # the octree tests a small fraction


def test_insertion_skips_covered_candidates_and_grows():
    """Two candidates at the same point: the second is covered by the first and dropped; 500
    candidates inserted from capacity 8 (several doublings) give the same cache as from a large
    capacity."""
    rng = np.random.default_rng(9)
    small, cand = _random_cache(rng, 500, 0.2, capacity=8)
    big = IrradianceCache((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0), 0.2, capacity=4096)
    assert small.insert(*cand) == big.insert(*cand)
    rs, rb = small.records(), big.records()
    for k in rs:
        np.testing.assert_array_equal(rs[k], rb[k])
    twin = IrradianceCache((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0), 0.2)
    pair = tuple(np.repeat(v[:1], 2, axis=0) for v in cand)
    assert twin.insert(*pair) == 1
