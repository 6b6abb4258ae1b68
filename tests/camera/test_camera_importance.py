"""Camera importance for light tracing and BDPT (Lecture §12): ``camera_pdf_dir`` (the density of
primary-ray directions) and ``sample_camera_connection`` (connecting a scene point to the eye).

Cheapest first: (1) round trips and closed forms; (2) chi-square tests that primary-ray
directions follow ``camera_pdf_dir``, with a wrong pdf that must fail; (3) z-tests of the
normalisations ∫ camera_pdf_dir dω = 1 and ∫_pixel W_e cos θ dω = 1; (4) light-tracing
consistency: the splat weight integrated over a pixel's footprint on a plane is exactly 1, and a
light tracer's image of an emissive rectangle equals its radiance where it covers a pixel.

Statistical assertions share DEFAULT_ALPHA (1e-6) Šidák-corrected over N_Z z-tests, and the
chi-square tests DEFAULT_CHI2_ALPHA (1e-5) over N_CHI2.
"""
import math

import numpy as np
import pytest

from raylab.camera import (camera_pdf_dir, camera_pdf_dir_batch, camera_rays, generate_ray, look_at,
                           pixel_importance, project, sample_camera_connection, sample_camera_connection_batch)
from raylab.testing.chi2 import DEFAULT_CHI2_ALPHA, ChiSquareTest, SphericalDomain
from raylab.testing.stats import DEFAULT_ALPHA, assert_mean_close, sidak_alpha

N_Z = 4 + 2 * 24          # normalisations (4) + light tracer pixels (at most 24 per film, 2 films)
ALPHA = sidak_alpha(DEFAULT_ALPHA, N_Z)
N_CHI2 = 2
W, H = 48, 32


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def wide_camera(fov=90.0, w=W, h=H):
    """Looks along +x with up +z: the frustum straddles the equator of the (cos θ, φ) bins and the
    film's vertical edges are the meridians φ = ±fov/2 (cell boundaries for res 32)."""
    return look_at((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0), fov, w, h)


def oblique_camera():
    return look_at((0.3, -0.2, 1.5), (-0.4, 0.5, -0.3), (0.1, 0.2, 1.0), 70.0, 40, 24, near=0.05, far=50.0)


# ---------------------------------------------------------------- 1. round trips and closed forms

@pytest.mark.parametrize("make", [wide_camera, oblique_camera])
def test_connection_round_trips_generate_ray(make):
    cam = make()
    rng = np.random.default_rng(1)
    fx = rng.random(2000) * cam.width
    fy = rng.random(2000) * cam.height
    o, d = camera_rays(cam, fx, fy)
    t = rng.uniform(0.0, 20.0, 2000)
    P = o + d * t[:, None]                       # points along the camera rays, from the near plane on
    ok, gx, gy, wi, dist, t_vis, imp = sample_camera_connection_batch(cam, np.ascontiguousarray(P))
    assert ok.all()
    np.testing.assert_allclose(gx, fx, rtol=0, atol=1e-9 * cam.width)
    np.testing.assert_allclose(gy, fy, rtol=0, atol=1e-9 * cam.height)
    np.testing.assert_allclose(wi, -d, atol=1e-12)
    np.testing.assert_allclose(dist, np.linalg.norm(P - cam.origin, axis=1), rtol=1e-13)
    np.testing.assert_allclose(t_vis, t, rtol=1e-9, atol=1e-12)   # the segment p -> near plane
    cos = d @ cam.forward
    a_pix = 4 * cam.tan_half_x * cam.tan_half_y / (cam.width * cam.height)
    np.testing.assert_allclose(imp, 1.0 / (a_pix * cos ** 3 * dist ** 2), rtol=1e-12)
    for i in range(0, 2000, 97):                 # the scalar kernels agree with project and pixel_importance
        p = tuple(P[i])
        r = sample_camera_connection(cam, p)
        okp, px, py = project(cam, p)
        assert r[0] and okp and r[1] == px and r[2] == py
        di = tuple(-x for x in r[3])
        assert r[6] == pytest.approx(pixel_importance(cam, di) * cos[i] / r[4] ** 2, rel=1e-14)


def test_connection_rejects_points_outside_the_frustum():
    cam = oblique_camera()
    o, f, r, u = cam.origin, cam.forward, cam.right, cam.up
    bad = {
        "behind": o - 2.0 * f,
        "beside the eye": o + r,
        "off the film (right)": o + 2.0 * f + 2.0 * (cam.tan_half_x * 1.01) * r,
        "off the film (top)": o + 2.0 * f + 2.0 * (cam.tan_half_y * 1.01) * u,
        "inside the near plane": o + 0.5 * cam.near * f,
        "beyond the far plane": o + 1.01 * cam.far * f,
        "the eye itself": o.copy(),
    }
    for what, p in bad.items():
        res = sample_camera_connection(cam, tuple(p))
        assert not res[0], what
        assert res[6] == 0.0, what
    assert sample_camera_connection(cam, tuple(o + 1.01 * cam.near * f))[0]
    assert sample_camera_connection(cam, tuple(o + 0.99 * cam.far * f))[0]


def test_camera_pdf_dir_closed_forms():
    cam = wide_camera()
    A = 4 * cam.tan_half_x * cam.tan_half_y
    assert camera_pdf_dir(cam, tuple(cam.forward)) == pytest.approx(1.0 / A, rel=1e-15)
    assert camera_pdf_dir(cam, tuple(-cam.forward)) == 0.0
    assert camera_pdf_dir(cam, tuple(cam.right)) == 0.0
    assert camera_pdf_dir(cam, tuple(unit(cam.forward + 1.01 * cam.tan_half_x * cam.right))) == 0.0
    assert camera_pdf_dir(cam, tuple(unit(cam.forward - 1.01 * cam.tan_half_y * cam.up))) == 0.0
    # on the film, per pixel: W·H·p(ω) = W_e·cos θ (both are 1/(A_pix cos³θ))
    rng = np.random.default_rng(2)
    fx, fy = rng.random(500) * W, rng.random(500) * H
    _, d = camera_rays(cam, fx, fy)
    cos = d @ cam.forward
    pdf = camera_pdf_dir_batch(cam, np.ascontiguousarray(d))
    np.testing.assert_allclose(pdf, 1.0 / (A * cos ** 3), rtol=1e-13)
    we = np.array([pixel_importance(cam, tuple(x)) for x in d])
    np.testing.assert_allclose(W * H * pdf, we * cos, rtol=1e-13)
    assert camera_pdf_dir(cam, generate_ray(cam, 0.0, 0.0)[1]) > 0.0     # the film's corner is on it


# ---------------------------------------------------------------- 2. chi-square: directions follow camera_pdf_dir

def _film_directions(cam):
    def sample(u):
        _, d = camera_rays(cam, u[:, 0] * cam.width, u[:, 1] * cam.height)
        return d
    return sample


def _camera_chi2(cam, pdf, seed):
    return ChiSquareTest(SphericalDomain(), _film_directions(cam), pdf, sample_dim=2, sample_count=400_000,
                         res=32, seed=seed, max_levels=4)


@pytest.mark.statistical
@pytest.mark.parametrize("fov,w,h,seed", [(90.0, W, H, 3), (110.0, 24, 40, 4)])
def test_primary_ray_directions_follow_camera_pdf_dir(fov, w, h, seed):
    cam = wide_camera(fov, w, h)
    t = _camera_chi2(cam, lambda d: camera_pdf_dir_batch(cam, np.ascontiguousarray(d)), seed)
    assert t.run(alpha=DEFAULT_CHI2_ALPHA, test_count=N_CHI2), t.message
    assert abs(t.pdf_integral - 1.0) < 1e-3


@pytest.mark.statistical
@pytest.mark.parametrize("normalise", [False, True])
def test_wrong_camera_pdf_fails(normalise):
    """Negative control: 1/(A cos²θ) instead of 1/(A cos³θ), also rescaled to integrate to 1 (so
    the shape, not only the normalisation, is what the test catches)."""
    cam = wide_camera()
    g = (np.arange(2000) + 0.5) / 2000
    x = (2 * g - 1) * cam.tan_half_x
    y = (2 * g - 1) * cam.tan_half_y
    mean_cos = np.mean(1.0 / np.sqrt(1.0 + x[:, None] ** 2 + y[None, :] ** 2))   # ∫ cos²-pdf dω
    scale = 1.0 / mean_cos if normalise else 1.0

    def wrong(d):
        d = np.ascontiguousarray(d)
        return scale * camera_pdf_dir_batch(cam, d) * (d @ cam.forward)

    t = _camera_chi2(cam, wrong, seed=5)
    t.extra_levels = 0          # (many cells disagree: no point refining them)
    assert not t.run(alpha=DEFAULT_CHI2_ALPHA, test_count=N_CHI2), t.message


# ---------------------------------------------------------------- 3. normalisations (z-tests)

def _cap_directions(axis, cos_max, n, seed):
    """Uniform directions in the cap θ <= θmax around ``axis``, and the cap's solid angle."""
    rng = np.random.default_rng(seed)
    u = rng.random((n, 2))
    c = 1.0 - u[:, 0] * (1.0 - cos_max)
    s = np.sqrt(np.maximum(0.0, 1.0 - c * c))
    phi = 2 * np.pi * u[:, 1]
    a = unit(axis)
    t1 = unit(np.cross(a, [0.0, 0.0, 1.0]) if abs(a[2]) < 0.9 else np.cross(a, [1.0, 0.0, 0.0]))
    t2 = np.cross(a, t1)
    d = (s * np.cos(phi))[:, None] * t1 + (s * np.sin(phi))[:, None] * t2 + c[:, None] * a
    return np.ascontiguousarray(d), 2 * np.pi * (1.0 - cos_max)


@pytest.mark.statistical
@pytest.mark.parametrize("make", [wide_camera, oblique_camera])
def test_camera_pdf_dir_integrates_to_one(make):
    cam = make()
    corner = math.hypot(cam.tan_half_x, cam.tan_half_y)
    cos_max = math.cos(1.05 * math.atan(corner))          # a cap holding the whole frustum
    d, omega = _cap_directions(cam.forward, cos_max, 200_000, seed=6)
    est = camera_pdf_dir_batch(cam, d) * omega
    assert (est == 0).any() and (est > 0).any()
    assert_mean_close(est, expected=1.0, alpha=ALPHA, what="∫ camera_pdf_dir dω")


@pytest.mark.statistical
@pytest.mark.parametrize("pixel", [(24, 16), (1, 30)])
def test_pixel_importance_is_normalised(pixel):
    """∫_pixel W_e cos θ dω = 1 (a pixel is the mean radiance over its footprint), by uniform
    directions in a cap just containing the pixel, with the pixel test of sample_camera_connection."""
    cam = wide_camera()
    px, py = pixel
    _, centre = generate_ray(cam, px + 0.5, py + 0.5)
    _, corners = camera_rays(cam, px + np.array([0.0, 1.0, 0.0, 1.0]), py + np.array([0.0, 0.0, 1.0, 1.0]))
    cos_max = math.cos(1.1 * math.acos(min(corners @ np.asarray(centre))))
    d, omega = _cap_directions(centre, cos_max, 200_000, seed=7 + px)
    cos = d @ cam.forward
    ok, fx, fy, wi, dist, t_vis, imp = sample_camera_connection_batch(cam, np.ascontiguousarray(cam.origin + d / cos[:, None]))
    inside = ok & (np.floor(fx) == px) & (np.floor(fy) == py)
    assert 0.2 < inside.mean() < 0.95
    we = np.array([pixel_importance(cam, tuple(x)) for x in d])
    np.testing.assert_allclose(imp[inside] * dist[inside] ** 2, we[inside] * cos[inside], rtol=1e-12)
    est = np.where(inside, we * cos, 0.0) * omega
    assert_mean_close(est, expected=1.0, alpha=ALPHA, what=f"∫_pixel{pixel} W_e cos θ dω")


# ---------------------------------------------------------------- 4. light-tracing consistency

def _footprint_integral(cam, px, py, q, nq, order=8, h=1e-4):
    """∫ importance·|cos θ_l| dA over the footprint of pixel (px, py) on the plane through q with
    normal nq, by Gauss-Legendre in film coordinates and a finite-difference Jacobian film -> plane.
    Checks every node connects back into the pixel."""
    g, wg = np.polynomial.legendre.leggauss(order)
    a = 0.5 * (g + 1.0)
    wa = 0.5 * wg
    A, B = np.meshgrid(a, a, indexing="ij")
    wts = np.outer(wa, wa).ravel()

    def plane_point(fa, fb):
        _, d = camera_rays(cam, px + fa, py + fb)
        t = ((q - cam.origin) @ nq) / (d @ nq)
        return cam.origin + d * t[..., None]

    X = plane_point(A.ravel(), B.ravel())
    Xa = (plane_point(A.ravel() + h, B.ravel()) - plane_point(A.ravel() - h, B.ravel())) / (2 * h)
    Xb = (plane_point(A.ravel(), B.ravel() + h) - plane_point(A.ravel(), B.ravel() - h)) / (2 * h)
    jac = np.linalg.norm(np.cross(Xa, Xb), axis=1)
    ok, fx, fy, wi, dist, t_vis, imp = sample_camera_connection_batch(cam, np.ascontiguousarray(X))
    assert ok.all()
    assert np.all(np.floor(fx) == px) and np.all(np.floor(fy) == py)
    return float(np.sum(wts * imp * np.abs(wi @ nq) * jac))


@pytest.mark.parametrize("make", [wide_camera, oblique_camera])
@pytest.mark.parametrize("pixel", [(0, 0), (13, 7), (20, 21)])
def test_splat_weight_integrates_to_one_over_a_pixel_footprint(make, pixel):
    """A Lambertian emitter of radiance L filling the view makes every pixel L (what a path tracer
    sees). The light tracer's expected splat to the pixel is ∫_footprint L |cos θ_l| importance dA,
    which must therefore be L: exactly, on a plane parallel to the film (the integrand is the
    constant 1/(A_pix Z²) on a footprint of area A_pix Z²), and to quadrature accuracy on a
    tilted plane."""
    cam = make()
    px, py = pixel
    Z = 3.7
    q = cam.origin + Z * cam.forward
    # parallel plane: importance·cos_l is constant = 1/(A_pix Z²)
    a_pix = 4 * cam.tan_half_x * cam.tan_half_y / (cam.width * cam.height)
    rng = np.random.default_rng(11)
    _, d = camera_rays(cam, px + rng.random(64), py + rng.random(64))
    X = cam.origin + d * (Z / (d @ cam.forward))[:, None]
    ok, fx, fy, wi, dist, t_vis, imp = sample_camera_connection_batch(cam, np.ascontiguousarray(X))
    assert ok.all()
    np.testing.assert_allclose(-imp * (wi @ cam.forward) * a_pix * Z * Z, 1.0, rtol=1e-12)
    assert _footprint_integral(cam, px, py, q, -cam.forward) == pytest.approx(1.0, rel=1e-7)
    # tilted plane facing the camera
    nq = unit(-cam.forward + 0.6 * cam.right - 0.4 * cam.up)
    assert _footprint_integral(cam, px, py, q, nq) == pytest.approx(1.0, rel=1e-6)


def test_point_light_splat():
    """A point light of intensity I seen directly: the light tracer adds I·importance to its pixel,
    which is the pixel integral ∫ W_e L cos θ dω of the delta radiance L = (I/d²) δ(ω − ω_p):
    I·W_e(ω_p) cos θ/d² = I/(A_pix cos³θ d²)."""
    cam = oblique_camera()
    I = 2.5
    _, d = generate_ray(cam, 31.25, 4.5)
    p = cam.origin + 4.0 * np.asarray(d)
    ok, fx, fy, wi, dist, t_vis, imp = sample_camera_connection(cam, tuple(p))
    assert ok and int(fx) == 31 and int(fy) == 4
    cos = float(np.asarray(d) @ cam.forward)
    a_pix = 4 * cam.tan_half_x * cam.tan_half_y / (cam.width * cam.height)
    assert I * imp == pytest.approx(I / (a_pix * cos ** 3 * 16.0), rel=1e-12)


def _light_traced_rectangle(cam, L, n_paths, seed):
    """Light-trace an emissive rectangle (s = 1, t = 1: a point on the light connected to the eye):
    each path adds Le·|cos θ_l|·importance/pdf_a to its pixel; returns (per-path splats (n, H·W),
    the scene arrays)."""
    from raylab.lights.sample import emission_pdf_batch, sample_emission_batch
    from raylab.scene.builder import Scene
    s = Scene(width=cam.width, height=cam.height)
    s.add_rectangle(to_world=np.diag([1.5, 1.0, 1.0, 1.0]), emission=L)
    s.set_camera(cam)
    sc = s.freeze(build_accel=False).arrays
    rng = np.random.default_rng(seed)
    ok, e, P, N, Wd, Le, pa, pw = sample_emission_batch(sc, rng.random((n_paths, 5)))
    assert ok.all()
    pdf_a = np.zeros(n_paths)
    for k in np.unique(e):
        sel = e == k
        pdf_a[sel] = emission_pdf_batch(sc, int(k), np.ascontiguousarray(P[sel]), np.ascontiguousarray(N[sel]),
                                        np.ascontiguousarray(Wd[sel]))[0]
    okc, fx, fy, wi, dist, t_vis, imp = sample_camera_connection_batch(cam, np.ascontiguousarray(P))
    cos_l = np.einsum("ij,ij->i", N, wi)
    contrib = np.where(okc & (cos_l > 0), Le[:, 0] * np.maximum(cos_l, 0.0) * imp / pdf_a, 0.0)
    pix = np.where(okc, np.floor(fy).astype(int) * cam.width + np.floor(fx).astype(int), 0)
    return contrib, pix, sc


@pytest.mark.statistical
@pytest.mark.parametrize("cam_args,seed", [(((0.5, 0.3, 2.2), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), 75.0, 8, 6), 12),
                                           (((-1.0, -0.8, 1.0), (0.2, 0.1, 0.0), (0.0, 0.0, 1.0), 90.0, 6, 5), 13)])
def test_light_tracer_sees_the_radiance_of_an_emissive_rectangle(cam_args, seed):
    """End to end with emission_pdf: every pixel the rectangle covers completely reads L (z-test
    per pixel), which is what a path tracer renders there."""
    cam = look_at(*cam_args)
    L = 1.7
    n = 400_000
    contrib, pix, sc = _light_traced_rectangle(cam, L, n, seed)
    # which pixels the rectangle [-1.5, 1.5] x [-1, 1] (z = 0, facing +z) covers: all 4 corners' rays hit it
    fy, fx = np.mgrid[0:cam.height + 1, 0:cam.width + 1].astype(float)
    o, d = camera_rays(cam, fx, fy)
    t = -o[..., 2] / d[..., 2]
    hit = (t > 0) & (np.abs(o[..., 0] + t * d[..., 0]) < 1.5) & (np.abs(o[..., 1] + t * d[..., 1]) < 1.0) \
        & (o[..., 2] > 0)
    full = hit[:-1, :-1] & hit[1:, :-1] & hit[:-1, 1:] & hit[1:, 1:]
    assert 4 <= full.sum() <= 24 and not full.all()
    for k in np.flatnonzero(full.ravel()):
        assert_mean_close(np.where(pix == k, contrib, 0.0), expected=L, alpha=ALPHA, what=f"pixel {k}")
