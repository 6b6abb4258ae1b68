"""Path tracers under point, spot and directional lights (delta lights: no BSDF-sampled ray can
hit them, so their shadow rays must carry the full weight, never an MIS weight).

Cheapest first: closed forms on an open Lambertian floor, where the only randomness is the
pixel jitter (one light: the shadow ray is deterministic), then a point-lit Cornell box where
``pt-mis`` must agree with light tracing (``lt``, which reaches the point light from the other
end and shares no next-event code with the path tracer) in 8×8 blocks.

The closed forms, for a floor of albedo ρ at y = 0 (Mitsuba's conventions):

* point light of intensity I at q: L = ρ/π · I cos θ / R², R = |q − p|, cos θ = (q − p)_y / R;
* spot light: the same times Mitsuba's falloff, 1 inside the beam width, linear in the angle
  down to 0 at the cutoff angle;
* directional light of irradiance E travelling along −ω: L = ρ/π · E (ω · n).

Thresholds: per pixel |x − L̄| ≤ 8 se + 2e-3 L̄ with L̄ the pixel's exact footprint average (the
jitter is the only noise, which the render's se measures: a smooth bounded function of the
jitter, so t with spp − 1 = 31 degrees of freedom, P(|t| > 8) ≈ 5e-9 per pixel, < 4e-6 per
render of 768 pixel-channels; 2e-3 covers the 16×16 quadrature of the footprint). An MIS weight on the delta light's shadow ray, w = 1/(1 + (cos/π / pmf)²),
darkens the floor by 1–9 %: tens of se and well beyond 2e-3.
"""
import math
import warnings

import numpy as np
import pytest

from raylab.bench.metrics import block_mean, block_se
from raylab.camera import camera_rays
from raylab.materials.params import diffuse
from raylab.render import render
from raylab.scene import Scene, SceneWarning, load
from raylab.scene.transform import rotate, scale

RHO = np.array([0.7, 0.5, 0.3])
NEE = ["pt-nee", "pt-mis"]


def _freeze(s):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SceneWarning)
        return s.freeze()


def _floor_scene(add_light):
    s = Scene("floor", width=16, height=16)
    s.add_rectangle(rotate((1, 0, 0), -90) @ scale(20.0), material=diffuse(tuple(RHO)))
    add_light(s)
    s.look_at((0.0, 3.0, 2.0), (0.0, 0.0, 0.0), fov=50.0)
    return _freeze(s)


def _floor_points(fr, k=16):
    """Hit points on y = 0 of k×k sub-pixel rays per pixel, shape (H·k, W·k, 3)."""
    cam = fr.camera
    fy, fx = np.mgrid[0:cam.height * k, 0:cam.width * k].astype(np.float64)
    o, d = camera_rays(cam, (fx + 0.5) / k, (fy + 0.5) / k)
    t = -o[..., 1] / d[..., 1]
    return o + t[..., None] * d


def _footprint_mean(fr, L, k=16):
    cam = fr.camera
    return L.reshape(cam.height, k, cam.width, k, -1).mean(axis=(1, 3))


def _check_closed_form(res, expected, what):
    assert res.bad_samples == 0
    err = np.abs(res.image - expected)
    tol = 8.0 * res.stderr + 2e-3 * expected + 1e-12
    worst = np.unravel_index(np.argmax(err / tol), err.shape)
    assert np.all(err <= tol), (f"{what}: pixel {worst}: {res.image[worst]:.6g} vs exact {expected[worst]:.6g} "
                                f"(se {res.stderr[worst]:.2g}); image mean ratio "
                                f"{res.image.sum() / expected.sum():.5f}")


I_RGB = (5.0, 4.0, 2.5)


def _point_radiance(p, q, I):
    v = np.asarray(q) - p
    r2 = np.sum(v * v, axis=-1)
    cos = v[..., 1] / np.sqrt(r2)
    return (RHO / math.pi * np.asarray(I))[None, None, :] * (cos / r2)[..., None]


@pytest.mark.parametrize("integrator", NEE)
def test_point_light_floor(integrator):
    q = (0.3, 1.5, -0.2)
    fr = _floor_scene(lambda s: s.add_point_light(q, I_RGB))
    res = render(fr, integrator=integrator, spp=32, seed=2, progress=False)
    expected = _footprint_mean(fr, _point_radiance(_floor_points(fr), q, I_RGB))
    _check_closed_form(res, expected, f"{integrator}, point light")


def _spot_falloff(cos_theta, cutoff, beam):
    theta = np.arccos(np.clip(cos_theta, -1.0, 1.0))
    return np.clip((cutoff - theta) / (cutoff - beam), 0.0, 1.0)


@pytest.mark.parametrize("integrator", NEE)
def test_spot_light_floor(integrator):
    q, target, cut, beam = (0.2, 2.0, 0.1), (0.0, 0.0, 0.0), 35.0, 20.0
    fr = _floor_scene(lambda s: s.add_spot_light(q, target, I_RGB, cutoff_angle=cut, beam_width=beam))
    p = _floor_points(fr)
    axis = np.asarray(target) - np.asarray(q)
    axis /= np.linalg.norm(axis)
    to_p = p - np.asarray(q)
    cos_axis = np.sum(to_p * axis, axis=-1) / np.linalg.norm(to_p, axis=-1)
    fall = _spot_falloff(cos_axis, math.radians(cut), math.radians(beam))
    expected = _footprint_mean(fr, _point_radiance(p, q, I_RGB) * fall[..., None])
    # pixels the cutoff cone's edge crosses are left out (32 jittered samples may all miss a
    # sliver of light there); the others are either fully lit or fully dark
    lit = _footprint_mean(fr, (fall > 0.0)[..., None].astype(float))[..., 0]
    inside, outside = lit == 1.0, lit == 0.0
    assert inside.sum() > 40 and outside.sum() > 20            # the cone ends inside the image
    res = render(fr, integrator=integrator, spp=32, seed=4, progress=False)
    _check_closed_form(res, np.where(inside[..., None], expected, res.image), f"{integrator}, spot light")
    assert np.all(res.image[outside] == 0.0)                   # no light outside the cutoff


@pytest.mark.parametrize("integrator", NEE)
def test_directional_light_floor(integrator):
    w = np.array([0.3, -1.0, 0.2])
    w /= np.linalg.norm(w)
    E = (2.0, 1.5, 1.0)
    fr = _floor_scene(lambda s: s.add_directional_light(tuple(w), E))
    res = render(fr, integrator=integrator, spp=8, seed=6, progress=False)
    expected = np.broadcast_to(RHO / math.pi * np.asarray(E) * (-w[1]), res.image.shape)
    _check_closed_form(res, expected, f"{integrator}, directional light")


# ---- a point-lit Cornell box against light tracing -------------------------------------------

BLOCKS = 8
Z_MAX = 5.5


@pytest.mark.statistical
def test_point_lit_cornell_box_pt_mis_agrees_with_light_tracing():
    """The Cornell box's walls lit by a point light under the ceiling: pt-mis (NEE + BSDF
    sampling with MIS; the point light only through shadow rays) against light tracing, which
    connects light-path vertices to the camera, over 8×8 blocks and the whole image: every
    |z| ≤ 5.5 (false failure ≲ 200·3.8e-8 for normal block means; each block pools ≥ 4096
    samples). The MIS-weighted shadow ray makes pt-mis ≈ 5 % too dark: |global z| ≈ 9 or more."""
    fr = load("cornell-point", width=32, height=32)
    a = render(fr, integrator="pt-mis", spp=256, seed=21, progress=False)
    b = render(fr, integrator="lt", spp=256, seed=22, progress=False)
    k = 32 // BLOCKS
    x, sx = block_mean(a.image, k), block_se(a.stderr, k)
    y, sy = block_mean(b.image, k), block_se(b.stderr, k)
    z = (x - y) / np.sqrt(sx ** 2 + sy ** 2)
    zg = (x.sum((0, 1)) - y.sum((0, 1))) / np.sqrt((sx ** 2).sum((0, 1)) + (sy ** 2).sum((0, 1)))
    msg = f"block max |z| {np.abs(z).max():.2f}, global z {np.round(zg, 2)}, ratio {x.sum() / y.sum():.4f}"
    assert np.all(np.abs(zg) <= Z_MAX), msg
    assert np.all(np.abs(z) <= Z_MAX), msg
    assert np.all(sx > 0) and np.all(sy > 0)


# ---- a tessellated sphere with vertex normals renders like the analytic sphere ---------------

def _lit_sphere(mesh):
    s = Scene("sphere", width=32, height=32)
    m = diffuse(0.8)
    if mesh:
        import trimesh
        ico = trimesh.creation.icosphere(subdivisions=4, radius=1.0)
        v = np.asarray(ico.vertices, np.float64)
        v /= np.linalg.norm(v, axis=1)[:, None]
        s.add_mesh(v, np.asarray(ico.faces), normals=v, material=m)
    else:
        s.add_sphere((0.0, 0.0, 0.0), 1.0, m)
    # light travelling along the view direction: every visible point is lit, no terminator
    s.add_directional_light((0.2, -0.3, -1.0), 3.0)
    s.look_at((0.0, 0.0, 4.0), (0.0, 0.0, 0.0), fov=35.0)
    return _freeze(s)


def test_tessellated_sphere_with_vertex_normals_renders_like_the_analytic_sphere():
    """Direct light ρ/π · E (n_s · ω) on an icosphere (5 120 triangles) whose vertex normals are
    the sphere's: the interpolated shading normal is the analytic one, so the two images agree
    on the pixels well inside the disc up to the facets' small offset of the hit points (< 1 %
    here); faceted or mis-interpolated normals are off by 5–10 % there."""
    a = render(_lit_sphere(True), integrator="pt-nee", spp=16, seed=8, max_depth=2, progress=False)
    b = render(_lit_sphere(False), integrator="pt-nee", spp=16, seed=8, max_depth=2, progress=False)
    inner = b.image[..., 0] > 0.25 * b.image[..., 0].max()
    # keep only pixels whose 3×3 neighbourhood is inside the disc too (no silhouette pixels)
    pad = np.pad(inner, 1)
    inner = np.all([pad[1 + dy:33 + dy, 1 + dx:33 + dx] for dy in (-1, 0, 1) for dx in (-1, 0, 1)], axis=0)
    assert inner.sum() > 150
    rel = np.abs(a.image[inner] / b.image[inner] - 1.0)
    assert rel.max() < 0.01 and rel.mean() < 0.003, (rel.max(), rel.mean())
