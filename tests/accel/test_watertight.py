"""No leaks: a closed mesh hit from inside by many rays reports no miss with the watertight traversal.

Rays start inside a closed icosphere (20 480 triangles), half of them aimed exactly at vertices and
edge midpoints, the other half in random directions. Vertices are snapped to a dyadic grid so that
the stored edges p1 − p0 are exact and shared edges stay bitwise shared (see
``raylab.bench.accel.snap_dyadic``). 1e6 rays take a few seconds on one core.
"""
import time

import numpy as np
import pytest

from raylab.accel.bvh import scene_from_triangles, trace, trace_occluded
from raylab.bench.accel import snap_dyadic, sphere_mesh


@pytest.fixture(scope="module")
def closed_sphere():
    v = snap_dyadic(sphere_mesh(20480))
    return v, scene_from_triangles(v)


def _rays(v, n, seed):
    rng = np.random.default_rng(seed)
    verts = np.unique(v.reshape(-1, 3), axis=0)
    mids = 0.5 * (v[:, [0, 1, 2]] + v[:, [1, 2, 0]]).reshape(-1, 3)
    targets = np.concatenate([verts, mids])
    O = rng.uniform(-0.5, 0.5, (n, 3)) * rng.random((n, 1)) ** 2
    D = rng.normal(size=(n, 3))
    aim = np.arange(n) % 2 == 0
    D[aim] = targets[rng.integers(0, targets.shape[0], aim.sum())] - O[aim]
    O[aim & (np.arange(n) % 4 == 0)] = 0.0
    D[aim & (np.arange(n) % 4 == 0)] = targets[rng.integers(0, targets.shape[0], (aim & (np.arange(n) % 4 == 0)).sum())]
    return O, D


@pytest.mark.slow
def test_million_rays_from_inside_never_leak(closed_sphere):
    v, scene = closed_sphere
    O, D = _rays(v, 1_000_000, seed=1)
    t0 = time.perf_counter()
    prim, t, _, _ = trace(scene, O, D, watertight=True)
    elapsed = time.perf_counter() - t0
    assert (prim < 0).sum() == 0, f"{int((prim < 0).sum())} of 1e6 rays leaked"
    # every hit lies on the unit sphere's polyhedral approximation
    p = O + t[:, None] * D
    r = np.linalg.norm(p, axis=1)
    assert r.max() <= 1.0 + 1e-8 and r.min() > 0.99
    assert elapsed < 60.0


def test_occluded_watertight_never_leaks(closed_sphere):
    v, scene = closed_sphere
    O, D = _rays(v, 200_000, seed=2)
    assert trace_occluded(scene, O, D, 0.0, np.inf, watertight=True).all()


def test_moller_trumbore_is_not_watertight(closed_sphere):
    """The reason for the watertight variant: MT misses some rays through exact vertices."""
    v, scene = closed_sphere
    O, D = _rays(v, 200_000, seed=3)
    prim, _, _, _ = trace(scene, O, D)
    assert (prim < 0).sum() > 0
