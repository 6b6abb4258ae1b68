"""Whitted ray tracing (Lecture §3): direct light with shadows, mirror and glass splitting.

Cheapest first: option errors, then closed forms (a point light over a Lambertian floor; an
emitter seen through a thin pane and in a mirror), then agreement with the path tracers where
both estimate the same thing (direct light only on the Cornell box; light seen through a glass
ball, where every path is camera → specular* → light).
"""
import math
import warnings

import numpy as np
import pytest

from raylab.bench.metrics import block_mean, block_se
from raylab.camera import camera_rays
from raylab.materials.fresnel import thin_reflectance
from raylab.materials.params import conductor, diffuse, dielectric, thindielectric
from raylab.render import render
from raylab.scene import Scene, SceneWarning
from raylab.scene.transform import rotate, scale, translate

Z_MAX = 5.5


def _freeze(s):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SceneWarning)
        return s.freeze()


# ---- options ----------------------------------------------------------------------------------

def test_bad_options_are_clear_errors():
    with pytest.raises(ValueError, match="shadow_rays"):
        render("cornell", integrator="whitted", spp=1, width=4, height=4, shadow_rays=0, progress=False)
    with pytest.raises(ValueError, match="min_weight"):
        render("cornell", integrator="whitted", spp=1, width=4, height=4, min_weight=2.0, progress=False)
    with pytest.raises(ValueError, match="max_depth"):
        render("cornell", integrator="whitted", spp=1, width=4, height=4, max_depth=0, progress=False)
    with pytest.raises(ValueError, match="no option"):
        render("cornell", integrator="whitted", spp=1, width=4, height=4, rays=3, progress=False)


# ---- closed forms -----------------------------------------------------------------------------

def test_point_light_over_a_lambertian_floor():
    """Lecture §3 "color += l/(R*R)": radiance ρ/π · I cosθ / R² at every floor point, per channel
    (a coloured floor under a coloured light, so a channel mix-up fails)."""
    rho, I, h = np.array([0.6, 0.4, 0.2]), np.array([5.0, 3.0, 6.0]), 1.5
    s = Scene("floor", width=16, height=16)
    s.add_rectangle(rotate((1, 0, 0), -90) @ scale(20.0), material=diffuse(tuple(rho)))
    s.add_point_light((0.3, h, -0.2), tuple(I))
    s.look_at((0.0, 3.0, 2.0), (0.0, 0.0, 0.0), fov=50.0)
    fr = _freeze(s)
    res = render(fr, integrator="whitted", spp=64, seed=2, progress=False)
    # expected pixel value: the radiance averaged over the pixel footprint (16×16 sub-samples);
    # the only randomness left is the pixel jitter, which the render's own se measures
    cam = fr.camera
    k = 16
    fy, fx = np.mgrid[0:cam.height * k, 0:cam.width * k].astype(np.float64)
    o, d = camera_rays(cam, (fx + 0.5) / k, (fy + 0.5) / k)
    t = -o[..., 1] / d[..., 1]
    p = o + t[..., None] * d
    v = np.array([0.3, h, -0.2]) - p
    r2 = np.sum(v * v, axis=-1)
    L = (v[..., 1] / np.sqrt(r2)) / r2
    expected = (L.reshape(cam.height, k, cam.width, k).mean(axis=(1, 3)))[..., None] * (rho / math.pi * I)
    err = np.abs(res.image - expected)
    assert np.all(err <= 6.0 * res.stderr + 2e-3 * expected), (err / (res.stderr + 1e-300)).max()


def _emitter_behind(s, le=1.0):
    """A large emitter facing the camera at z = -2 (camera on +z looking down -z)."""
    s.add_rectangle(translate((0.0, 0.0, -2.0)) @ scale(10.0), material=diffuse(0.0), emission=le)


def test_thin_pane_transmits_one_minus_r():
    eta = 1.5
    s = Scene("pane", width=8, height=8)
    _emitter_behind(s, 2.0)
    s.add_rectangle(scale(3.0), material=thindielectric(eta, 1.0))
    s.look_at((0.0, 0.0, 3.0), (0.0, 0.0, 0.0), fov=2.0)
    res = render(_freeze(s), integrator="whitted", spp=4, progress=False, min_weight=0.0)
    T = 1.0 - thin_reflectance(1.0, eta)
    assert np.allclose(res.image, 2.0 * T, rtol=1e-6), (res.image.mean(), 2.0 * T)


def test_mirror_reflects_the_emitter():
    s = Scene("mirror", width=8, height=8)
    # mirror at z = 0 facing +z; the camera looks at it from behind an emitter that faces it
    s.add_rectangle(scale(3.0), material=conductor((0.8, 0.5, 0.2)))
    s.add_rectangle(translate((0.0, 0.0, 2.0)) @ rotate((1, 0, 0), 180) @ scale(10.0),
                    material=diffuse(0.0), emission=1.5)
    s.look_at((0.0, 0.0, 1.0), (0.0, 0.0, 0.0), fov=2.0)
    res = render(_freeze(s), integrator="whitted", spp=2, progress=False)
    assert np.allclose(res.image, 1.5 * np.array([0.8, 0.5, 0.2]), rtol=1e-9)
    # max_depth counts segments: 2 reach the emitter via the mirror, 1 stops at the mirror (black)
    res2 = render(_freeze(s), integrator="whitted", spp=2, max_depth=2, progress=False)
    assert np.allclose(res2.image, res.image)
    res1 = render(_freeze(s), integrator="whitted", spp=2, max_depth=1, progress=False)
    assert np.all(res1.image == 0.0)


# ---- agreement with the path tracers ----------------------------------------------------------

def _block_z(a, b, k=2):
    """z-scores of 2×2 block means; blocks that are deterministic in both renders (no variance,
    e.g. the light itself or the black background) must be equal and are left out."""
    x, sx = block_mean(a.image, k), block_se(a.stderr, k)
    y, sy = block_mean(b.image, k), block_se(b.stderr, k)
    var = sx ** 2 + sy ** 2
    exact = var == 0.0
    assert np.allclose(x[exact], y[exact], rtol=1e-9, atol=1e-12)
    return (x - y)[~exact] / np.sqrt(var[~exact])


@pytest.mark.statistical
def test_direct_light_equals_pt_mis_depth_two_on_the_cornell_box():
    """Without delta materials, Whitted is the direct-light estimator pt-mis computes at max_depth=2."""
    w = render("cornell", integrator="whitted", spp=64, width=16, height=16, seed=3, progress=False)
    p = render("cornell", integrator="pt-mis", spp=256, width=16, height=16, seed=4, max_depth=2, progress=False)
    z = _block_z(w, p)
    assert np.abs(z).max() < Z_MAX and 0.4 < np.mean(z * z) < 2.2, (np.abs(z).max(), np.mean(z * z))


@pytest.mark.statistical
def test_glass_ball_splitting_equals_path_tracing():
    """Camera → glass ball → emitter: Whitted's deterministic split of every refraction and
    internal reflection sums the same paths that pt-cosine samples one at a time."""
    s = Scene("ball", width=16, height=16, max_depth=8)
    _emitter_behind(s, 1.0)
    s.add_rectangle(rotate((1, 0, 0), -90) @ translate((0, 0, -1.0)) @ scale(10.0), material=diffuse(0.0),
                    emission=(0.2, 0.4, 0.8))          # a coloured floor-light, seen reflected in the ball
    s.add_sphere((0.0, 0.0, 0.0), 0.8, material=dielectric(1.5, 1.0))
    s.look_at((0.0, 0.3, 3.0), (0.0, 0.0, 0.0), fov=40.0)
    fr = _freeze(s)
    w = render(fr, integrator="whitted", spp=64, seed=5, min_weight=0.0, progress=False)
    p = render(fr, integrator="pt-cosine", spp=1024, seed=6, progress=False)
    z = _block_z(w, p)
    assert np.abs(z).max() < Z_MAX and np.mean(z * z) < 2.2, (np.abs(z).max(), np.mean(z * z))


def test_soft_shadows_get_smoother_with_more_shadow_rays():
    """Lecture §3 soft shadows: more shadow rays per area light, less noise, the same image."""
    kw = dict(integrator="whitted", spp=4, width=64, height=64, seed=1, progress=False)
    r1 = render("cornell", shadow_rays=1, **kw)
    r8 = render("cornell", shadow_rays=8, **kw)
    # measured: median se ratio 0.53 (1/sqrt(8) = 0.35 without the pixel jitter's share)
    assert np.median(r8.stderr) < 0.7 * np.median(r1.stderr)
    assert abs(r8.image.mean() / r1.image.mean() - 1.0) < 0.02
