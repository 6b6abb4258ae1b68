"""Eye rays: the pinhole camera with Mitsuba 3's conventions, and the lecture's two variants.

Lecture §1 ("Генерация лучей") gives two ways to make the primary ray through pixel (x, y):

* ``EyeRayDir`` builds the camera-space direction straight from the field of view
  (:func:`eye_ray_dir`);
* ``EyeRayDir2`` un-projects the pixel's normalised device coordinates with the inverse
  view-projection matrix (:func:`eye_ray_dir2`, matrices from :func:`look_at_matrix` and
  :func:`perspective_matrix`, the OpenGL ``gluLookAt`` / ``gluPerspective`` ones).

raylab itself renders through :class:`Camera`, a look-at pinhole camera that follows
Mitsuba 3's ``perspective`` sensor, because the scenes and the reference images in
``shared/`` come from Mitsuba:

* ``lookat`` builds camera-to-world with columns (left = normalize(cross(up, dir)),
  cross(dir, left), dir); the image's right is ``-left``, so the image is not mirrored:
  column 0 is the viewer's left and row 0 the top;
* ``fov`` is the full angle along ``fov_axis`` ("x" by default, or "y", "diagonal",
  "smaller", "larger"), and tan(fov_y/2) = tan(fov_x/2)·H/W (square pixels);
* the ray through film position (fx, fy) (pixels, row 0 at the top) has direction
  ∝ (2fx/W − 1)·tan(fov_x/2)·right + (1 − 2fy/H)·tan(fov_y/2)·up + forward and starts on the
  near clip plane (distance ``near`` along ``forward``), as Mitsuba's rays do.

How the lecture's variants map onto :class:`Camera` (tested to 1e-12 in
``tests/camera/test_camera.py``): both return the direction in OpenGL camera space
(x right, y up, looking down −z), and both send pixel row ``y`` to camera-space
y = (y + ½ − h/2), i.e. their row index counts from the *bottom* of the image (OpenGL's
framebuffer order; ``EyeRayDir2`` gets there with its ``pos.y *= -1``). In raylab's
top-down rows the same ray is ``generate_ray(cam, x + ½, H − (y + ½))`` for a camera at the
origin looking down −z with up +y. ``EyeRayDir`` divides by ``w`` where the pinhole formula
has ``w/2``, so its ``fov`` argument is not the field of view it renders: the true one is
2·atan(tan(fov/2)/2) horizontally (53.13° for the lecture's 90°), see :func:`eye_ray_dir_fov`.
"""
import math
from typing import NamedTuple

import numpy as np

from raylab._jit import njit

FOV_AXES = ("x", "y", "diagonal", "smaller", "larger")


class Camera(NamedTuple):
    """A pinhole camera (Mitsuba's ``perspective`` sensor without depth of field).

    ``right``, ``up``, ``forward`` are unit float64 (3,) arrays: the image's right, the image's
    up and the viewing direction, an orthonormal right-handed-as-Mitsuba frame
    (right = cross(forward, up)). ``tan_half_x`` / ``tan_half_y`` are tan of half the
    horizontal / vertical field of view; ``near`` / ``far`` the clip distances along
    ``forward``. Make one with :func:`look_at`.
    """
    origin: np.ndarray
    right: np.ndarray
    up: np.ndarray
    forward: np.ndarray
    tan_half_x: float
    tan_half_y: float
    width: int
    height: int
    near: float
    far: float


def _vec3(name, v):
    a = np.asarray(v, dtype=np.float64)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"look_at: {name} must be 3 finite numbers, got {v!r}")
    return a


def fov_x_degrees(fov_deg, width, height, fov_axis="x"):
    """Horizontal field of view (degrees) of a ``fov_deg`` field of view along ``fov_axis``.

    Mitsuba 3's ``parse_fov`` (``src/render/sensor.cpp``): "smaller" / "larger" pick "y" / "x"
    by the aspect ratio W/H; "y" gives 2·atan(tan(fov/2)·W/H); "diagonal" gives
    2·atan(w/2) with w = 2·tan(fov/2)/sqrt(1 + (H/W)²).
    """
    fov = float(fov_deg)
    if not 0.0 < fov < 180.0:
        raise ValueError(f"fov must be in (0, 180) degrees, got {fov_deg!r}")
    axis = str(fov_axis).lower()
    if axis not in FOV_AXES:
        raise ValueError(f"fov_axis must be one of {', '.join(FOV_AXES)}; got {fov_axis!r}")
    aspect = width / height
    if axis == "smaller":
        axis = "y" if aspect > 1 else "x"
    elif axis == "larger":
        axis = "x" if aspect > 1 else "y"
    t = math.tan(math.radians(fov) / 2)
    if axis == "x":
        return fov
    if axis == "y":
        return math.degrees(2 * math.atan(t * aspect))
    diagonal_w = 2 * t / math.sqrt(1 + 1 / (aspect * aspect))
    return math.degrees(2 * math.atan(diagonal_w / 2))


def look_at(origin, target, up, fov_deg, width, height, fov_axis="x", near=0.01, far=1e4):
    """A pinhole :class:`Camera` at ``origin`` looking at ``target`` (Mitsuba ``lookat``).

    Parameters
    ----------
    origin, target, up : array_like (3,)
        Eye position, a point it looks at, and the up hint (need not be orthogonal to the
        view direction, must not be parallel to it).
    fov_deg : float
        Full field of view in degrees along ``fov_axis``, in (0, 180).
    width, height : int
        Image size in pixels.
    fov_axis : {"x", "y", "diagonal", "smaller", "larger"}
        Mitsuba's ``fov_axis``, see :func:`fov_x_degrees`.
    near, far : float
        Clip distances along the view direction, 0 < near < far; rays start on the near plane.

    Notes
    -----
    Mitsuba's ``Transform4f::look_at``: dir = normalize(target − origin),
    left = normalize(cross(up, dir)), new_up = cross(dir, left); raylab stores
    right = −left so that the film x axis grows to the viewer's right and the image is not
    mirrored (``shared/refs/README.md``, conventions 2–4).
    """
    o = _vec3("origin", origin)
    tg = _vec3("target", target)
    u = _vec3("up", up)
    if isinstance(width, bool) or isinstance(height, bool) or int(width) != width or int(height) != height \
            or int(width) < 1 or int(height) < 1:
        raise ValueError(f"look_at: width and height must be positive integers, got {width!r} x {height!r}")
    width, height = int(width), int(height)
    near, far = float(near), float(far)
    if not (0.0 < near < far) or not math.isfinite(near) or math.isnan(far):
        raise ValueError(f"look_at: need 0 < near < far, got near={near!r}, far={far!r}")
    dv = tg - o
    dist = float(np.linalg.norm(dv))
    if not dist > 0.0:
        raise ValueError(f"look_at: origin and target coincide ({o.tolist()})")
    fwd = dv / dist
    left = np.cross(u, fwd)
    ln = float(np.linalg.norm(left))
    if not ln > 1e-12 * float(np.linalg.norm(u)):
        raise ValueError(f"look_at: up {u.tolist()} is zero or parallel to the view direction {fwd.tolist()}")
    left = left / ln
    new_up = np.cross(fwd, left)
    fov_x = fov_x_degrees(fov_deg, width, height, fov_axis)
    tx = math.tan(math.radians(fov_x) / 2)
    ty = tx * height / width
    return Camera(o.copy(), -left, new_up, fwd, tx, ty, width, height, near, far)


@njit(inline="always")
def generate_ray(cam, fx, fy):
    """The primary ray through film position (fx, fy), in pixels (row 0 at the top).

    Returns ``(o, d)``: ``d`` is the unit direction
    normalize((2fx/W − 1)·tan_half_x·right + (1 − 2fy/H)·tan_half_y·up + forward) and ``o``
    the point where the ray crosses the near clip plane, origin + d·near/dot(d, forward)
    (Mitsuba's ``perspective`` ``sample_ray``; Lecture §1).

    Notes
    -----
    With the un-normalised direction c (whose forward component is exactly 1),
    d·near/dot(d, forward) = c·near, so the origin needs no division.
    """
    x = (2.0 * fx / cam.width - 1.0) * cam.tan_half_x
    y = (1.0 - 2.0 * fy / cam.height) * cam.tan_half_y
    r = cam.right
    u = cam.up
    f = cam.forward
    cx = x * r[0] + y * u[0] + f[0]
    cy = x * r[1] + y * u[1] + f[1]
    cz = x * r[2] + y * u[2] + f[2]
    inv = 1.0 / math.sqrt(cx * cx + cy * cy + cz * cz)
    o = (cam.origin[0] + cx * cam.near, cam.origin[1] + cy * cam.near, cam.origin[2] + cz * cam.near)
    return o, (cx * inv, cy * inv, cz * inv)


@njit(inline="always")
def camera_tmax(cam, d):
    """Ray parameter at which a camera ray (from :func:`generate_ray`) reaches the far plane."""
    f = cam.forward
    return (cam.far - cam.near) / (d[0] * f[0] + d[1] * f[1] + d[2] * f[2])


@njit
def project(cam, p):
    """Film position of the world point ``p``: the inverse of :func:`generate_ray`.

    Returns ``(ok, fx, fy)``. ``ok`` is True when ``p`` lies in the view frustum: between
    the near and far planes (near ≤ dot(p − origin, forward) ≤ far, as Mitsuba's
    ``sample_direction`` requires) and on the film, 0 ≤ fx < W, 0 ≤ fy < H. For points in front
    of the camera (fx, fy) are returned even when off the film; for points behind it they are
    (−1, −1). Used to splat light-tracing contributions (Lecture §12).
    """
    vx = p[0] - cam.origin[0]
    vy = p[1] - cam.origin[1]
    vz = p[2] - cam.origin[2]
    f = cam.forward
    z = vx * f[0] + vy * f[1] + vz * f[2]
    if not z > 0.0:
        return False, -1.0, -1.0
    r = cam.right
    u = cam.up
    x = (vx * r[0] + vy * r[1] + vz * r[2]) / (z * cam.tan_half_x)
    y = (vx * u[0] + vy * u[1] + vz * u[2]) / (z * cam.tan_half_y)
    fx = 0.5 * (x + 1.0) * cam.width
    fy = 0.5 * (1.0 - y) * cam.height
    ok = z >= cam.near and z <= cam.far and fx >= 0.0 and fx < cam.width and fy >= 0.0 and fy < cam.height
    return ok, fx, fy


@njit
def pixel_importance(cam, d):
    """Importance W_e of the pixel that the unit direction ``d`` (away from the eye) falls into.

    A pixel's value is the mean radiance over its patch of the film plane at unit distance,
    whose area is A_pix = 4·tan_half_x·tan_half_y/(W·H). Since dA_film = dω/cos³θ,
    pixel = ∫ W_e(ω) L(ω) cos θ dω with W_e = 1/(A_pix·cos⁴θ) (θ the angle to ``forward``),
    normalised so that ∫_pixel W_e cos θ dω = 1. This is what a light tracer multiplies by the
    geometry term to the eye (pbrt-v4 ``PerspectiveCamera::We``; Veach 1997 §10). Returns 0
    behind the camera; off-film directions are the caller's test (:func:`project`).
    """
    f = cam.forward
    c = d[0] * f[0] + d[1] * f[1] + d[2] * f[2]
    if not c > 0.0:
        return 0.0
    a_pix = 4.0 * cam.tan_half_x * cam.tan_half_y / (cam.width * cam.height)
    c2 = c * c
    return 1.0 / (a_pix * c2 * c2)


@njit
def camera_pdf_dir(cam, d):
    """Solid-angle density of the direction of :func:`generate_ray` at a uniform film position.

    With (fx, fy) uniform over the whole film [0, W)×[0, H), the unit direction ``d`` of the
    primary ray has density p(ω) = 1/(A_film·cos³θ) per steradian, A_film = 4·tan_half_x·tan_half_y
    the film's area on the plane at unit distance and θ the angle between ``d`` and ``forward``;
    0 behind the camera or where ``d`` misses the film. Per pixel (fx, fy uniform in one pixel)
    the density is W·H times this.

    Notes
    -----
    A film point at unit distance along ``forward`` with offset (x, y) lies at distance
    r = 1/cos θ from the eye and is seen at angle θ from its own normal ``forward``, so
    dω = cos θ dA_film / r² = cos³θ dA_film and p(ω) = p(A_film)/cos³θ (Lecture §12; the camera
    side of the s = 0, t ≥ 2 strategies of BDPT).

    References
    ----------
    .. [1] E. Veach, PhD thesis, Stanford, 1997, §10.
    .. [2] M. Pharr, W. Jakob, G. Humphreys, pbrt-v4, ``PerspectiveCamera::PDF_We``.
    """
    f = cam.forward
    c = d[0] * f[0] + d[1] * f[1] + d[2] * f[2]
    if not c > 0.0:
        return 0.0
    # ---- film position of d (the test of project, without the near/far planes) ----
    r = cam.right
    u = cam.up
    x = (d[0] * r[0] + d[1] * r[1] + d[2] * r[2]) / (c * cam.tan_half_x)
    y = (d[0] * u[0] + d[1] * u[1] + d[2] * u[2]) / (c * cam.tan_half_y)
    fx = 0.5 * (x + 1.0) * cam.width
    fy = 0.5 * (1.0 - y) * cam.height
    if not (fx >= 0.0 and fx < cam.width and fy >= 0.0 and fy < cam.height):
        return 0.0
    a_film = 4.0 * cam.tan_half_x * cam.tan_half_y
    return 1.0 / (a_film * c * c * c)


@njit
def sample_camera_connection(cam, p):
    """Connect the scene point ``p`` to the pinhole eye (light tracing, BDPT t = 1).

    Returns
    -------
    ok : bool
        False when ``p`` is behind the camera, off the film, closer to the eye than the near
        plane or beyond the far plane (the test of :func:`project`), or at the eye.
    fx, fy : float
        Film position of ``p`` (as :func:`project`); the splat goes to pixel (int(fx), int(fy)).
    wi : 3-tuple
        Unit direction from ``p`` towards ``cam.origin``.
    dist : float
        |cam.origin − p|.
    t_vis : float
        Length of the segment from ``p`` along ``wi`` that must be unoccluded: dist − near/cos θ.
        Camera rays start on the near plane, so geometry between the eye and the near plane is
        clipped and does not block the connection (Mitsuba's convention).
    importance : float
        W_e(−wi)·cos θ/dist² (:func:`pixel_importance` times the camera half of the geometry
        term), θ the angle between −wi and ``forward``.

    Notes
    -----
    A light sub-path with throughput ``beta`` that reaches ``p`` contributes
    beta·f(p, wo → wi)·|cos θ_p|·importance to its pixel, f·|cos θ_p| the BSDF and cosine at
    ``p`` towards the eye; the pixel is the mean of these splats over the N light paths traced
    (Lecture §12). This is pbrt-v4's ``PerspectiveCamera::SampleWi`` for a pinhole (the lens
    area is a delta, so pdf = 1 and no lens cosine).

    References
    ----------
    .. [1] E. Veach, PhD thesis, Stanford, 1997, §10.2 (light tracing) and §10.3.
    .. [2] M. Pharr, W. Jakob, G. Humphreys, pbrt-v4, ``PerspectiveCamera::SampleWi``.
    """
    fail = (False, -1.0, -1.0, (0.0, 0.0, 1.0), 0.0, 0.0, 0.0)
    ok, fx, fy = project(cam, p)
    if not ok:
        return fail
    vx = cam.origin[0] - p[0]
    vy = cam.origin[1] - p[1]
    vz = cam.origin[2] - p[2]
    dist = math.sqrt(vx * vx + vy * vy + vz * vz)
    if not dist > 0.0:
        return fail
    inv = 1.0 / dist
    wi = (vx * inv, vy * inv, vz * inv)
    d = (-wi[0], -wi[1], -wi[2])
    f = cam.forward
    cos_cam = d[0] * f[0] + d[1] * f[1] + d[2] * f[2]
    if not cos_cam > 0.0:
        return fail
    # ---- the ray from the eye starts on the near plane [Mitsuba perspective sample_direction] ----
    t_vis = dist - cam.near / cos_cam
    importance = pixel_importance(cam, d) * cos_cam * inv * inv
    return True, fx, fy, wi, dist, t_vis, importance


@njit
def camera_pdf_dir_batch(cam, d):
    """:func:`camera_pdf_dir` for each row of the (N, 3) array ``d`` (tests, plots)."""
    out = np.zeros(d.shape[0])
    for i in range(d.shape[0]):
        out[i] = camera_pdf_dir(cam, (d[i, 0], d[i, 1], d[i, 2]))
    return out


@njit
def sample_camera_connection_batch(cam, P):
    """:func:`sample_camera_connection` for each row of the (N, 3) array ``P``.

    Returns ok (N,), fx (N,), fy (N,), wi (N, 3), dist (N,), t_vis (N,), importance (N,).
    """
    n = P.shape[0]
    ok = np.zeros(n, dtype=np.bool_)
    fx = np.full(n, -1.0)
    fy = np.full(n, -1.0)
    wi = np.zeros((n, 3))
    dist = np.zeros(n)
    t_vis = np.zeros(n)
    imp = np.zeros(n)
    for i in range(n):
        o, x, y, w, dd, tv, im = sample_camera_connection(cam, (P[i, 0], P[i, 1], P[i, 2]))
        ok[i] = o
        fx[i] = x
        fy[i] = y
        for k in range(3):
            wi[i, k] = w[k]
        dist[i] = dd
        t_vis[i] = tv
        imp[i] = im
    return ok, fx, fy, wi, dist, t_vis, imp


@njit
def _camera_rays_kernel(cam, fx, fy, o, d):
    for i in range(fx.shape[0]):
        oi, di = generate_ray(cam, fx[i], fy[i])
        for k in range(3):
            o[i, k] = oi[k]
            d[i, k] = di[k]


def camera_rays(cam, fx, fy):
    """Vectorised :func:`generate_ray`: origins and directions for arrays of film positions.

    ``fx`` and ``fy`` broadcast against each other; returns ``(o, d)`` of shape
    ``broadcast_shape + (3,)``. For tests and lecture scripts (the renderer calls
    :func:`generate_ray` inside its kernels).
    """
    fx, fy = np.broadcast_arrays(np.asarray(fx, dtype=np.float64), np.asarray(fy, dtype=np.float64))
    shape = fx.shape
    fxf = np.ascontiguousarray(fx).reshape(-1)
    fyf = np.ascontiguousarray(fy).reshape(-1)
    o = np.empty((fxf.size, 3))
    d = np.empty((fxf.size, 3))
    _camera_rays_kernel(cam, fxf, fyf, o, d)
    return o.reshape(shape + (3,)), d.reshape(shape + (3,))


def pixel_centers(cam):
    """Film positions of every pixel centre: ``(fx, fy)``, each (H, W), fx = x + ½, fy = y + ½."""
    fy, fx = np.mgrid[0:cam.height, 0:cam.width].astype(np.float64) + 0.5
    return fx, fy


# ---- the lecture's EyeRayDir: direction from the field of view -------------------------------------

@njit
def eye_ray_dir(x, y, w, h, fov=math.pi / 2):
    """The lecture's ``EyeRayDir``: camera-space direction of the ray through pixel (x, y).

    Exactly the lecture's code (§1), with its hard-coded ``fov = π/2`` as a default argument::

        ray_dir = (x + 0.5 − w/2,  y + 0.5 − h/2,  −w / tan(fov/2));  return normalize(ray_dir)

    Notes
    -----
    OpenGL camera space: x right, y up, looking down −z. Row ``y`` grows *upwards*
    (y = 0 is the bottom row, OpenGL framebuffer order). Because the formula divides ``w``
    (not w/2) by tan(fov/2), the horizontal half-angle it renders is atan(tan(fov/2)/2), not
    fov/2: see :func:`eye_ray_dir_fov`. The same ray in raylab's camera is
    ``generate_ray(cam, x + 0.5, h − (y + 0.5))`` with ``look_at((0,0,0), (0,0,−1), (0,1,0),
    eye_ray_dir_fov(fov, w, h)[0], w, h)``.
    """
    dx = x + 0.5 - (w / 2.0)
    dy = y + 0.5 - (h / 2.0)
    dz = -w / math.tan(fov / 2.0)
    inv = 1.0 / math.sqrt(dx * dx + dy * dy + dz * dz)
    return (dx * inv, dy * inv, dz * inv)


def eye_ray_dir_fov(fov, w, h):
    """The field of view :func:`eye_ray_dir` really renders: ``(fov_x_deg, fov_y_deg)``.

    Its image-plane distance is w/tan(fov/2), so tan(fov_x/2) = (w/2)/(w/tan(fov/2)) =
    tan(fov/2)/2 and tan(fov_y/2) = tan(fov/2)·h/(2w). ``fov`` in radians, as in the lecture.
    """
    t = math.tan(fov / 2.0) / 2.0
    return math.degrees(2 * math.atan(t)), math.degrees(2 * math.atan(t * h / w))


# ---- the lecture's EyeRayDir2: inverse view-projection ---------------------------------------------

def look_at_matrix(eye, target, up):
    """OpenGL view matrix (``gluLookAt``), world → camera, column-vector convention (4, 4).

    f = normalize(target − eye), s = normalize(cross(f, up)), u = cross(s, f); rows
    (s, −s·eye), (u, −u·eye), (−f, f·eye), (0, 0, 0, 1). The camera looks down −z.
    """
    eye = np.asarray(eye, np.float64)
    f = np.asarray(target, np.float64) - eye
    f = f / np.linalg.norm(f)
    s = np.cross(f, np.asarray(up, np.float64))
    n = np.linalg.norm(s)
    if not n > 0:
        raise ValueError("look_at_matrix: up is parallel to the view direction")
    s = s / n
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[0, 3], m[1, 3], m[2, 3] = -s @ eye, -u @ eye, f @ eye
    return m


def perspective_matrix(fovy_deg, aspect, near, far):
    """OpenGL projection matrix (``gluPerspective``), camera → clip space (4, 4).

    With g = 1/tan(fovy/2): diag(g/aspect, g, (far+near)/(near−far)), [2,3] = 2·far·near/(near−far),
    [3,2] = −1; NDC x, y, z in [−1, 1], z = −1 on the near plane.
    """
    g = 1.0 / math.tan(math.radians(fovy_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = g / aspect
    m[1, 1] = g
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def view_proj_inv(view, proj):
    """``g_mViewProjInv`` of the lecture: (mView·mProj)⁻¹ in its row-vector notation, which is
    (proj @ view)⁻¹ for column vectors (clip = proj @ view @ world)."""
    return np.linalg.inv(np.asarray(proj, np.float64) @ np.asarray(view, np.float64))


@njit
def eye_ray_dir2(x, y, w, h, vp_inv):
    """The lecture's ``EyeRayDir2``: the ray direction from the inverse view-projection matrix.

    Exactly the lecture's code (§1)::

        pos = (2(x + 0.5)/w − 1,  −2(y + 0.5)/h + 1,  0,  1)
        pos = g_mViewProjInv · pos;  pos /= pos.w;  pos.y *= −1;  return normalize(pos.xyz)

    ``vp_inv`` is a (4, 4) float64 matrix acting on column vectors (:func:`view_proj_inv`).

    Notes
    -----
    The un-projected point lies on the NDC z = 0 plane; taking it as a direction assumes the eye
    is at the world origin, and the final y flip commutes with the view only for rotations about
    the y axis. So the function is exact (it matches :func:`generate_ray` to ~1e-15) for a view
    matrix that is the identity or a yaw about +y at the origin — how the lecture uses it, with
    the camera-to-world transform applied to the ray afterwards. For a general view, un-project
    two depths and subtract instead. Rows count from the bottom, like :func:`eye_ray_dir`.
    """
    px = 2.0 * (x + 0.5) / w - 1.0
    py = -2.0 * (y + 0.5) / h + 1.0
    pz = 0.0
    pw = 1.0
    qx = vp_inv[0, 0] * px + vp_inv[0, 1] * py + vp_inv[0, 2] * pz + vp_inv[0, 3] * pw
    qy = vp_inv[1, 0] * px + vp_inv[1, 1] * py + vp_inv[1, 2] * pz + vp_inv[1, 3] * pw
    qz = vp_inv[2, 0] * px + vp_inv[2, 1] * py + vp_inv[2, 2] * pz + vp_inv[2, 3] * pw
    qw = vp_inv[3, 0] * px + vp_inv[3, 1] * py + vp_inv[3, 2] * pz + vp_inv[3, 3] * pw
    qx /= qw
    qy /= qw
    qz /= qw
    qy *= -1.0
    inv = 1.0 / math.sqrt(qx * qx + qy * qy + qz * qz)
    return (qx * inv, qy * inv, qz * inv)


@njit
def _eye_ray_dir_image(w, h, fov, out):
    for y in range(h):
        for x in range(w):
            d = eye_ray_dir(float(x), float(y), float(w), float(h), fov)
            for k in range(3):
                out[y, x, k] = d[k]


@njit
def _eye_ray_dir2_image(w, h, vp_inv, out):
    for y in range(h):
        for x in range(w):
            d = eye_ray_dir2(float(x), float(y), float(w), float(h), vp_inv)
            for k in range(3):
                out[y, x, k] = d[k]


def eye_ray_dir_image(w, h, fov=math.pi / 2):
    """:func:`eye_ray_dir` for every pixel: (h, w, 3), ``out[y, x]`` for the lecture's row y."""
    out = np.empty((int(h), int(w), 3))
    _eye_ray_dir_image(int(w), int(h), float(fov), out)
    return out


def eye_ray_dir2_image(w, h, vp_inv):
    """:func:`eye_ray_dir2` for every pixel: (h, w, 3), ``out[y, x]`` for the lecture's row y."""
    vp = np.ascontiguousarray(vp_inv, dtype=np.float64)
    if vp.shape != (4, 4):
        raise ValueError(f"eye_ray_dir2_image: vp_inv must be 4x4, got shape {vp.shape}")
    out = np.empty((int(h), int(w), 3))
    _eye_ray_dir2_image(int(w), int(h), vp, out)
    return out
