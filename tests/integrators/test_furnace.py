"""Furnace tests: scenes whose radiance is known in closed form, for every per-pixel unbiased
integrator of the registry (the iterative ones get the same furnaces, tested with batch means, in
``test_light_transport.py``).

* **White furnace** (built-in ``furnace-env``): a convex one-sided Lambertian sphere of albedo a
  under a constant environment L. A ray leaving the sphere never meets it again, so every pixel
  that sees only the sphere is a·L and every pixel that sees only the sky is L; with a = 1 the
  sphere disappears into the background (Mitsuba/pbrt's white-furnace test).
* **Closed furnace** (built-in ``furnace`` and a cube built here): the camera inside a closed
  surface that emits Le and reflects with albedo ρ everywhere. Then L = Le·Σ_{i<k} ρ^i for paths
  of at most k segments, L = Le/(1 − ρ) unlimited — which also checks Mitsuba's max_depth
  convention (1 = directly visible emitters only, 2 = direct light, ...) and that Russian
  roulette adds no bias.

Each render is compared with the exact value using its own standard-error image: a pixel-wise
Student-t test (samples per pixel − 1 degrees of freedom, Šidák-corrected to a total false-failure
probability of 1e-6 per render) and a z-test of the image mean.
"""
import math
import warnings

import numpy as np
import pytest
from scipy import stats

from raylab.camera import camera_rays
from raylab.integrators import registry
from raylab.materials.params import diffuse
from raylab.render import render
from raylab.scene import Scene, SceneWarning, load
from raylab.testing.stats import assert_mean_close, sidak_alpha

PT = registry.names(unbiased=True, kind="pixel")     # iterative methods: test_light_transport.py
ALPHA = 1e-6


def _t_crit(n_tests, spp):
    return float(stats.t.isf(0.5 * sidak_alpha(ALPHA, n_tests), spp - 1))


def assert_pixels_equal(res, mask, expected, what):
    """Every masked pixel (all channels) equals ``expected`` within its own standard error.

    If no pixel has any variance the estimator is deterministic there and must be exact. A few
    zero-variance pixels among noisy ones happen when Russian roulette ends all of a pixel's
    paths at the same depth; their (unknowable) se is replaced by the median se of the others,
    which for these homogeneous scenes is the same quantity.
    """
    x = res.image[mask]
    se = res.stderr[mask].copy()
    spp = int(res.spp[mask].min())
    zero = se == 0.0
    if zero.all():
        assert np.allclose(x, expected, rtol=1e-9, atol=1e-12), \
            f"{what}: zero-variance estimate {x.mean():.8g} != {expected}"
        return
    se[zero] = np.median(se[~zero])
    t = np.abs(x - expected) / se
    crit = _t_crit(t.size, spp)
    assert t.max() <= crit, f"{what}: max |t| = {t.max():.2f} > {crit:.2f} (mean {x.mean():.5f} vs {expected})"
    mean_se = math.sqrt(float(np.sum(se ** 2))) / x.size
    assert_mean_close(float(x.mean()), mean_se, expected, alpha=ALPHA, what=f"{what} image mean")


def _sphere_masks(frozen):
    """(on_sphere, on_sky) pixel masks of furnace-env's unit sphere at the origin: a pixel counts
    when all four corner rays hit the sphere (convex disc: the whole pixel does), resp. pass it
    by more than 5 %."""
    cam = frozen.camera
    fy, fx = np.mgrid[0:cam.height + 1, 0:cam.width + 1].astype(np.float64)
    o, d = camera_rays(cam, fx, fy)
    # distance of the ray's line from the origin (the sphere's centre)
    t = -np.sum(o * d, axis=-1)
    dist = np.linalg.norm(o + t[..., None] * d, axis=-1)
    hit = (dist < 1.0) & (t > 0)
    miss = dist > 1.05
    corners = lambda a: a[:-1, :-1] & a[1:, :-1] & a[:-1, 1:] & a[1:, 1:]
    return corners(hit), corners(miss)


# ---- white furnace ----------------------------------------------------------------------------

@pytest.mark.statistical
@pytest.mark.parametrize("integrator", PT)
@pytest.mark.parametrize("albedo", [1.0, 0.5])
def test_white_furnace_sphere(integrator, albedo):
    fr = load("furnace-env", albedo=albedo, radiance=1.0, width=24, height=24)
    on, sky = _sphere_masks(fr)
    assert on.sum() > 50 and sky.sum() > 50
    res = render(fr, integrator=integrator, spp=64, seed=3, progress=False)
    assert res.bad_samples == 0
    assert_pixels_equal(res, on, albedo * 1.0, f"{integrator}, sphere a={albedo}")
    assert np.all(res.image[sky] == 1.0), f"{integrator}: sky pixels must be exactly the environment"


def test_white_furnace_cosine_is_exact():
    """Cosine sampling of a Lambertian sphere under a constant sky has zero variance: the
    estimator f·cos/pdf = a and the escaping ray sees L, so every sample is exactly a·L."""
    fr = load("furnace-env", albedo=0.7, radiance=2.0, width=16, height=16)
    on, _ = _sphere_masks(fr)
    res = render(fr, integrator="pt-cosine", spp=8, seed=1, progress=False)
    assert np.allclose(res.image[on], 1.4, rtol=1e-12)
    assert np.all(res.stderr[on] < 1e-12)


# ---- closed furnaces --------------------------------------------------------------------------

def _furnace_value(le, rho, max_depth):
    if max_depth < 0:
        return le / (1.0 - rho)
    return le * (1.0 - rho ** max_depth) / (1.0 - rho)


@pytest.mark.statistical
@pytest.mark.parametrize("integrator", PT)
@pytest.mark.parametrize("max_depth", [1, 2, 3, -1])
def test_closed_sphere_furnace(integrator, max_depth):
    le, rho = 0.5, 0.5
    fr = load("furnace", albedo=rho, emission=le, width=12, height=12)
    res = render(fr, integrator=integrator, spp=64, seed=5, max_depth=max_depth, progress=False)
    mask = np.ones(res.image.shape[:2], bool)
    assert_pixels_equal(res, mask, _furnace_value(le, rho, max_depth), f"{integrator} max_depth={max_depth}")


def _cube_furnace(rho, le, width=12, height=12):
    s = Scene("cube-furnace", width=width, height=height)
    s.add_cube(material=diffuse(rho), emission=le, flip_normals=True)
    s.look_at((0.1, -0.2, 0.3), (0.5, 0.1, -1.0), fov=100.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SceneWarning)      # "camera inside a closed object": intended
        return s.freeze()


@pytest.mark.statistical
@pytest.mark.parametrize("integrator", PT)
def test_closed_cube_furnace_with_roulette_from_depth_1(integrator):
    """Twelve emitting triangles (each its own NEE row), Russian roulette from the first bounce."""
    le, rho = 0.3, 0.7
    fr = _cube_furnace(rho, le)
    res = render(fr, integrator=integrator, spp=64, seed=9, rr_depth=1, progress=False)
    mask = np.ones(res.image.shape[:2], bool)
    assert_pixels_equal(res, mask, le / (1.0 - rho), f"{integrator} cube furnace")


def test_max_depth_one_sees_only_emission():
    """max_depth = 1: only the camera segment, so the closed furnace is exactly Le."""
    fr = _cube_furnace(0.7, 0.3)
    for name in PT:
        res = render(fr, integrator=name, spp=4, max_depth=1, progress=False)
        assert np.allclose(res.image, 0.3, rtol=1e-12), name


def test_bad_depth_options_are_clear_errors():
    fr = _cube_furnace(0.5, 0.5, 4, 4)
    with pytest.raises(ValueError, match="max_depth"):
        render(fr, integrator="pt-mis", spp=1, max_depth=-2, progress=False)
    with pytest.raises(ValueError, match="rr_depth"):
        render(fr, integrator="pt-mis", spp=1, rr_depth=0, progress=False)
    with pytest.raises(ValueError, match="no option"):
        render(fr, integrator="pt-nee", spp=1, progress=False, shadow_rays=3)
