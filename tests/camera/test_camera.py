"""Eye rays (Lecture §1): the Mitsuba-convention pinhole camera and the lecture's two variants."""
import math

import numpy as np
import pytest

from raylab.camera import (Camera, camera_rays, camera_tmax, eye_ray_dir, eye_ray_dir2, eye_ray_dir2_image,
                           eye_ray_dir_fov, eye_ray_dir_image, fov_x_degrees, generate_ray, look_at,
                           look_at_matrix, perspective_matrix, pixel_centers, pixel_importance, project,
                           view_proj_inv)


def _mitsuba_fov_x(fov, axis, w, h):
    """Mitsuba 3 parse_fov (src/render/sensor.cpp), transcribed independently."""
    aspect = w / h
    if axis == "smaller":
        axis = "y" if aspect > 1 else "x"
    if axis == "larger":
        axis = "x" if aspect > 1 else "y"
    if axis == "x":
        return fov
    if axis == "y":
        return np.rad2deg(2 * np.arctan(np.tan(0.5 * np.deg2rad(fov)) * aspect))
    diagonal = 2 * np.tan(0.5 * np.deg2rad(fov))
    width = diagonal / np.sqrt(1 + 1 / (aspect * aspect))
    return np.rad2deg(2 * np.arctan(width * 0.5))


# ---- 1. construction and Mitsuba's conventions ------------------------------------------------------

def test_look_at_frame_is_mitsubas():
    o, tg, up = np.array([1.0, 2.0, 3.0]), np.array([-0.5, 0.3, 0.1]), np.array([0.2, 1.0, 0.1])
    cam = look_at(o, tg, up, 45.0, 64, 48)
    assert isinstance(cam, Camera)
    d = (tg - o) / np.linalg.norm(tg - o)
    left = np.cross(up, d)
    left /= np.linalg.norm(left)
    np.testing.assert_allclose(cam.forward, d, atol=1e-15)
    np.testing.assert_allclose(cam.right, -left, atol=1e-15)       # image right = -Mitsuba's camera +x
    np.testing.assert_allclose(cam.up, np.cross(d, left), atol=1e-15)
    frame = np.stack([cam.right, cam.up, cam.forward])
    np.testing.assert_allclose(frame @ frame.T, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(np.cross(cam.forward, cam.up), cam.right, atol=1e-15)


def test_image_not_mirrored_cbox_camera():
    """cbox.xml's camera: the red wall at x = -1 is on the left, the ceiling at the top."""
    cam = look_at((0, 0, 3.94), (0, 0, 0), (0, 1, 0), 39.3077, 256, 256)
    ok, fx, fy = project(cam, (-1.0, 0.0, 0.0))
    assert ok and fx < 128 and abs(fy - 128) < 1e-9
    ok, fx, fy = project(cam, (0.0, 0.9, 0.0))
    assert ok and fy < 128 and abs(fx - 128) < 1e-9
    _, d = generate_ray(cam, 0.5, 0.5)          # top-left pixel looks left and up
    assert d[0] < 0 and d[1] > 0 and d[2] < 0


@pytest.mark.parametrize("w,h", [(64, 48), (48, 64), (50, 50)])
@pytest.mark.parametrize("axis", ["x", "y", "diagonal", "smaller", "larger"])
def test_fov_axis_matches_mitsuba(axis, w, h):
    fov = 37.5
    cam = look_at((0, 0, 0), (0, 0, -1), (0, 1, 0), fov, w, h, fov_axis=axis)
    fx = _mitsuba_fov_x(fov, axis, w, h)
    assert fov_x_degrees(fov, w, h, axis) == pytest.approx(fx, rel=1e-14)
    assert cam.tan_half_x == pytest.approx(math.tan(math.radians(fx) / 2), rel=1e-13)
    assert cam.tan_half_y == pytest.approx(cam.tan_half_x * h / w, rel=1e-15)   # square pixels
    t = math.tan(math.radians(fov) / 2)
    resolved = {"smaller": "y" if w > h else "x", "larger": "x" if w > h else "y"}.get(axis, axis)
    expect = {"x": cam.tan_half_x, "y": cam.tan_half_y, "diagonal": math.hypot(cam.tan_half_x, cam.tan_half_y)}
    assert expect[resolved] == pytest.approx(t, rel=1e-13)


@pytest.mark.parametrize("kwargs,match", [
    (dict(fov_deg=0.0), "fov"), (dict(fov_deg=180.0), "fov"), (dict(width=0), "width"),
    (dict(height=2.5), "width and height"), (dict(fov_axis="z"), "fov_axis"), (dict(near=0.0), "near"),
    (dict(near=2.0, far=1.0), "near"), (dict(up=(0, 0, 1)), "parallel"), (dict(target=(0, 0, 5)), "coincide"),
    (dict(origin=(0, np.nan, 5)), "origin"),
])
def test_look_at_rejects_bad_input(kwargs, match):
    args = dict(origin=(0, 0, 5), target=(0, 0, 0), up=(0, 1, 0), fov_deg=40.0, width=100, height=50)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        look_at(**args)


# ---- 2. generate_ray, project ----------------------------------------------------------------------

@pytest.fixture(scope="module")
def cam():
    return look_at((0.3, 1.6, 3.8), (0.1, 0.35, 0.0), (0, 1, 0), 40.0, 96, 64, near=0.05)


def test_generate_ray_formula(cam):
    rng = np.random.default_rng(3)
    fx = rng.uniform(0, cam.width, 500)
    fy = rng.uniform(0, cam.height, 500)
    o, d = camera_rays(cam, fx, fy)
    c = (((2 * fx / cam.width - 1) * cam.tan_half_x)[:, None] * cam.right
         + ((1 - 2 * fy / cam.height) * cam.tan_half_y)[:, None] * cam.up + cam.forward)
    np.testing.assert_allclose(d, c / np.linalg.norm(c, axis=1, keepdims=True), atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-15)
    # origins on the near plane, on the line through the eye
    np.testing.assert_allclose((o - cam.origin) @ cam.forward, cam.near, rtol=1e-13)
    np.testing.assert_allclose(o, cam.origin + d * (cam.near / (d @ cam.forward))[:, None], atol=1e-15)
    # far plane
    tmax = np.array([camera_tmax(cam, tuple(di)) for di in d])
    np.testing.assert_allclose(((o + d * tmax[:, None]) - cam.origin) @ cam.forward, cam.far, rtol=1e-12)


def test_generate_ray_centre_and_corners(cam):
    _, d = generate_ray(cam, cam.width / 2, cam.height / 2)
    np.testing.assert_allclose(d, cam.forward, atol=1e-15)
    corners = [(0, 0, -1, 1), (cam.width, 0, 1, 1), (0, cam.height, -1, -1), (cam.width, cam.height, 1, -1)]
    for fx, fy, sx, sy in corners:
        _, d = generate_ray(cam, float(fx), float(fy))
        d = np.array(d) / (np.array(d) @ cam.forward)
        np.testing.assert_allclose(d @ cam.right, sx * cam.tan_half_x, rtol=1e-13)
        np.testing.assert_allclose(d @ cam.up, sy * cam.tan_half_y, rtol=1e-13)


def test_camera_rays_matches_scalar_and_broadcasts(cam):
    fx, fy = pixel_centers(cam)
    assert fx.shape == (cam.height, cam.width) and fx[0, 0] == 0.5 and fy[-1, 0] == cam.height - 0.5
    o, d = camera_rays(cam, fx, fy)
    assert o.shape == d.shape == (cam.height, cam.width, 3)
    for y, x in [(0, 0), (5, 17), (cam.height - 1, cam.width - 1)]:
        oi, di = generate_ray(cam, fx[y, x], fy[y, x])
        assert tuple(o[y, x]) == oi and tuple(d[y, x]) == di
        oi, di = generate_ray.py_func(cam, fx[y, x], fy[y, x])
        np.testing.assert_allclose(d[y, x], di, atol=1e-16)
    o2, d2 = camera_rays(cam, fx[0], 3.25)
    assert d2.shape == (cam.width, 3)


def test_project_inverts_generate_ray(cam):
    rng = np.random.default_rng(4)
    fx = rng.uniform(0, cam.width, 2000)
    fy = rng.uniform(0, cam.height, 2000)
    t = 10 ** rng.uniform(-1.5, 3, 2000)
    o, d = camera_rays(cam, fx, fy)
    p = o + d * t[:, None]
    for i in range(len(fx)):
        ok, gx, gy = project(cam, tuple(p[i]))
        assert ok
        assert abs(gx - fx[i]) < 1e-9 and abs(gy - fy[i]) < 1e-9


def test_project_rejects_outside_frustum(cam):
    behind = cam.origin - cam.forward
    assert project(cam, tuple(behind)) == (False, -1.0, -1.0)
    inside_near = cam.origin + 0.5 * cam.near * cam.forward
    assert not project(cam, tuple(inside_near))[0]
    beyond_far = cam.origin + 2 * cam.far * cam.forward
    assert not project(cam, tuple(beyond_far))[0]
    off_right = cam.origin + cam.forward + 1.01 * cam.tan_half_x * cam.right
    ok, fx, fy = project(cam, tuple(off_right))
    assert not ok and fx > cam.width and abs(fy - cam.height / 2) < 1e-9


@pytest.mark.statistical
def test_pixel_importance_normalised(cam):
    """∫ W_e cos θ dω over an 8×8-pixel corner block is 64.

    Directions uniform in a cone around the block (independent of W_e's formula); at the corner
    cos θ ≈ 0.93, so a wrong power of cos θ would be off by ≥ 7%, while the estimate's relative
    standard error is ≈ 0.85% and the test allows 6 standard errors (5%; false failure < 1e-8).
    """
    rng = np.random.default_rng(5)
    n = 40_000
    _, a = generate_ray(cam, 4.0, 4.0)
    a = np.array(a)
    s_ax = np.cross(a, cam.up)
    s_ax /= np.linalg.norm(s_ax)
    t_ax = np.cross(a, s_ax)
    cos_max = math.cos(0.06)
    z = rng.uniform(cos_max, 1, n)
    phi = rng.uniform(0, 2 * np.pi, n)
    r = np.sqrt(1 - z * z)
    w = (r * np.cos(phi))[:, None] * s_ax + (r * np.sin(phi))[:, None] * t_ax + z[:, None] * a
    pdf = 1 / (2 * np.pi * (1 - cos_max))
    f = np.zeros(n)
    for i in range(n):
        wi = tuple(w[i])
        ok, fx, fy = project(cam, tuple(cam.origin + wi))
        if ok and fx < 8 and fy < 8:
            f[i] = pixel_importance(cam, wi) * (w[i] @ cam.forward) / pdf
    est, se = f.mean(), f.std() / math.sqrt(n)
    assert abs(est - 64) < 6 * se, (est, se)
    assert se / 64 < 0.01
    assert pixel_importance(cam, tuple(-cam.forward)) == 0.0


# ---- 3. the lecture's EyeRayDir and EyeRayDir2 agree with look_at -----------------------------------

def _lecture_rows_to_film(w, h):
    """Pixel centres of the lecture's rows (counted from the bottom) in raylab film coordinates."""
    x, y = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    return x, h - y


@pytest.mark.parametrize("w,h,fov", [(37, 23, math.pi / 2), (64, 64, 1.0), (20, 45, 2.5)])
def test_eye_ray_dir_agrees_with_look_at(w, h, fov):
    fov_x, fov_y = eye_ray_dir_fov(fov, w, h)
    cam = look_at((0, 0, 0), (0, 0, -1), (0, 1, 0), fov_x, w, h)
    assert cam.tan_half_y == pytest.approx(math.tan(math.radians(fov_y) / 2), rel=1e-13)
    _, d = camera_rays(cam, *_lecture_rows_to_film(w, h))
    a = eye_ray_dir_image(w, h, fov)
    assert np.abs(a - d).max() < 1e-12
    assert eye_ray_dir(3.0, 4.0, float(w), float(h), fov) == tuple(a[4, 3])


def test_eye_ray_dir_default_fov_is_lecture():
    """The lecture hard-codes fov = π/2; that renders 2·atan(1/2) = 53.13° horizontally."""
    assert eye_ray_dir(0.0, 0.0, 8.0, 8.0) == eye_ray_dir(0.0, 0.0, 8.0, 8.0, math.pi / 2)
    assert eye_ray_dir_fov(math.pi / 2, 8, 8)[0] == pytest.approx(math.degrees(2 * math.atan(0.5)), rel=1e-15)


@pytest.mark.parametrize("w,h,fov", [(37, 23, math.pi / 2), (64, 48, 1.2)])
def test_eye_ray_dir2_agrees_with_eye_ray_dir_and_look_at(w, h, fov):
    fov_x, fov_y = eye_ray_dir_fov(fov, w, h)
    cam = look_at((0, 0, 0), (0, 0, -1), (0, 1, 0), fov_x, w, h)
    view = look_at_matrix((0, 0, 0), (0, 0, -1), (0, 1, 0))
    np.testing.assert_array_equal(view, np.eye(4))
    vp = view_proj_inv(view, perspective_matrix(fov_y, w / h, 0.01, 1e4))
    b = eye_ray_dir2_image(w, h, vp)
    _, d = camera_rays(cam, *_lecture_rows_to_film(w, h))
    assert np.abs(b - d).max() < 1e-12
    assert np.abs(b - eye_ray_dir_image(w, h, fov)).max() < 1e-12
    assert eye_ray_dir2(2.0, 5.0, float(w), float(h), vp) == tuple(b[5, 2])


def test_eye_ray_dir2_with_yaw_view_matches_rotated_camera():
    """With a view that rotates about +y (eye at the origin) the lecture's y flip commutes."""
    w, h, fov_y = 40, 30, 50.0
    yaw = 0.7
    target = (math.sin(yaw), 0.0, -math.cos(yaw))
    vp = view_proj_inv(look_at_matrix((0, 0, 0), target, (0, 1, 0)), perspective_matrix(fov_y, w / h, 0.1, 100))
    cam = look_at((0, 0, 0), target, (0, 1, 0), fov_y, w, h, fov_axis="y")
    _, d = camera_rays(cam, *_lecture_rows_to_film(w, h))
    assert np.abs(eye_ray_dir2_image(w, h, vp) - d).max() < 1e-12


def test_perspective_matrix_maps_near_far():
    p = perspective_matrix(60.0, 1.5, 0.1, 50.0)
    for z, ndc in [(-0.1, -1.0), (-50.0, 1.0)]:
        c = p @ np.array([0.0, 0.0, z, 1.0])
        assert c[2] / c[3] == pytest.approx(ndc, abs=1e-12)
    c = p @ np.array([math.tan(math.radians(30)) * 1.5, math.tan(math.radians(30)), -1.0, 1.0])
    np.testing.assert_allclose(c[:2] / c[3], [1.0, 1.0], atol=1e-14)
    with pytest.raises(ValueError, match="4x4"):
        eye_ray_dir2_image(4, 4, np.eye(3))


def test_pixel_jitter_covers_the_pixel_uniformly():
    """``camera_sample`` (the renderer's primary rays): the film positions of a pixel's samples,
    recovered by projecting a point of each ray, are uniform over the pixel square in both axes
    and independent (chi-square on an 8×8 grid of sub-cells, 4096 samples, p > 1e-6). One
    dimension used for both x and y puts every sample on the diagonal."""
    from scipy import stats as st

    from raylab.camera import look_at, project
    from raylab.integrators.common import camera_sample
    from raylab.sampling.sampler import make_sampler
    cam = look_at((0.0, 1.0, 5.0), (0.2, 0.5, 0.0), (0.0, 1.0, 0.0), 40.0, 16, 12)
    smp = make_sampler("independent", seed=5, spp=4096)
    pixel = 5 * 16 + 7                                   # (x, y) = (7, 5)
    xy = np.empty((4096, 2))
    for i in range(4096):
        o, d = camera_sample(cam, smp, pixel, i)
        ok, fx, fy = project(cam, tuple(np.asarray(o) + 3.0 * np.asarray(d)))
        assert ok
        xy[i] = fx - 7.0, fy - 5.0
    assert np.all((xy > -1e-9) & (xy < 1.0 + 1e-9))
    h, _, _ = np.histogram2d(xy[:, 0], xy[:, 1], bins=8, range=((0, 1), (0, 1)))
    p = st.chisquare(h.ravel()).pvalue
    assert p > 1e-6, (p, h)
