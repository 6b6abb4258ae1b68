"""The shadow-acne experiment of Lecture §4 ("Проблема точности"): spawning rules compared at any scale.

:func:`acne_scene` builds a tilted tessellated plane with a sphere resting on it at any scale and
position, :func:`shade_point_light` shades camera hits with a point light and one shadow ray
spawned by one of the :data:`SPAWN_MODES` (the spawning kernels are in
:mod:`raylab.geometry.offset`), and :func:`acne_fraction` counts the shading points whose
visibility disagrees with the analytic answer. ``lectures/04_precision.py`` and
``tests/geometry/test_offset.py`` use it.
"""
import math
from typing import NamedTuple

import numpy as np
from numba import prange

from raylab._jit import pjit
from raylab.accel.bvh import intersect, occluded
from raylab.geometry.offset import offset_ray_origin, offset_ray_origin_eps
from raylab.geometry.primitives import surface_at

SPAWN_NONE = 0      # start the shadow ray at the computed hit point, tmin = 0 (acne)
SPAWN_EPSILON = 1   # start at p + ε·n (fixed ε: right at one scale only)
SPAWN_ROBUST = 2    # Wächter & Binder offset (scale-aware)
SPAWN_MODES = {"none": SPAWN_NONE, "epsilon": SPAWN_EPSILON, "robust": SPAWN_ROBUST}


class AcneScene(NamedTuple):
    """A tilted plane with a sphere resting on it, a point light above and a camera (see :func:`acne_scene`)."""
    scene: object          # SceneArrays: the plane's triangles and the sphere
    origins: np.ndarray    # (H*W, 3) camera ray origins
    dirs: np.ndarray       # (H*W, 3) unit directions
    width: int
    height: int
    light: np.ndarray      # (3,) point light position
    normal: np.ndarray     # (3,) plane normal (the side of the light)
    point: np.ndarray      # (3,) a point on the plane (its centre)
    sph_c: np.ndarray      # (3,) sphere centre
    sph_r: float
    scale: float


def _rotation(a, b):
    ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
    rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    rz = np.array([[cb, -sb, 0], [sb, cb, 0], [0, 0, 1]])
    return rz @ rx


def acne_scene(scale=1.0, center=(0.0, 0.0, 0.0), n=24, width=128, height=96, gap=0.0, tilt=(0.31, 0.47)):
    """The lecture's precision test scene at any scale and distance from the origin.

    A square of side 2·scale, tessellated into 2·n² triangles and tilted by ``tilt`` (so vertex
    coordinates are not exactly representable), centred at ``center``; a sphere of radius
    0.35·scale resting on it (``gap``·scale above); a point light at 2.5·scale above the plane,
    off to the side; a pinhole camera looking at the sphere from above and in front.

    Returns
    -------
    AcneScene
    """
    from raylab.accel.bvh import scene_from_triangles
    from raylab.camera import camera_rays, look_at

    s = float(scale)
    if not (s > 0 and math.isfinite(s)):
        raise ValueError(f"acne_scene: scale must be positive, got {scale}")
    c = np.asarray(center, np.float64).reshape(3)
    R = _rotation(*tilt)
    g = np.linspace(-1.0, 1.0, n + 1)
    X, Y = np.meshgrid(g, g, indexing="ij")
    pts = np.stack([X, Y, np.zeros_like(X)], axis=-1) * s
    pts = pts @ R.T + c
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    i, j = i.ravel(), j.ravel()
    v00, v10, v01, v11 = pts[i, j], pts[i + 1, j], pts[i, j + 1], pts[i + 1, j + 1]
    tris = np.concatenate([np.stack([v00, v10, v11], 1), np.stack([v00, v11, v01], 1)])
    normal = R @ np.array([0.0, 0.0, 1.0])
    r = 0.35 * s
    sc = c + normal * (r + gap * s) + (R @ np.array([0.2, -0.1, 0.0])) * s
    light = c + (R @ np.array([-0.9, 0.6, 2.5])) * s
    scene = scene_from_triangles(tris, spheres=[(sc, r)])
    eye = c + (R @ np.array([0.3, -2.9, 2.3])) * s
    target = c + (R @ np.array([-0.15, 0.15, 0.2])) * s
    up = R @ np.array([0.0, 0.0, 1.0])
    cam = look_at(eye, target, up, 50.0, width, height, near=1e-3 * s, far=1e3 * s)
    fx, fy = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    O, D = camera_rays(cam, fx.ravel(), fy.ravel())
    return AcneScene(scene, np.ascontiguousarray(O.reshape(-1, 3)), np.ascontiguousarray(D.reshape(-1, 3)),
                     width, height, light, normal, c, sc, r, s)


@pjit
def _shade_kernel(scene, O, D, light, intensity, mode, eps, L, hit, shadowed, P):
    for i in prange(O.shape[0]):
        o = (O[i, 0], O[i, 1], O[i, 2])
        d = (D[i, 0], D[i, 1], D[i, 2])
        prim, t, b1, b2 = intersect(scene, o, d, 0.0, np.inf)
        L[i] = 0.0
        hit[i] = prim
        shadowed[i] = False
        if prim < 0:
            for k in range(3):
                P[i, k] = np.nan
            continue
        p, ng, ns, uv = surface_at(scene, prim, o, d, t, b1, b2)
        for k in range(3):
            P[i, k] = p[k]
        # face the viewer: the side of the surface the camera ray arrived from
        if ng[0] * d[0] + ng[1] * d[1] + ng[2] * d[2] > 0.0:
            ng = (-ng[0], -ng[1], -ng[2])
        lx = light[0] - p[0]
        ly = light[1] - p[1]
        lz = light[2] - p[2]
        dist = math.sqrt(lx * lx + ly * ly + lz * lz)
        wi = (lx / dist, ly / dist, lz / dist)
        cos = ng[0] * wi[0] + ng[1] * wi[1] + ng[2] * wi[2]
        if cos <= 0.0:
            shadowed[i] = True   # facing away: in its own shadow, correctly
            continue
        if mode == 0:
            ps = p
        elif mode == 1:
            ps = offset_ray_origin_eps(p, ng, wi, eps)
        else:
            ps = offset_ray_origin(p, ng, wi)
        tl = math.sqrt((light[0] - ps[0]) ** 2 + (light[1] - ps[1]) ** 2 + (light[2] - ps[2]) ** 2)
        if occluded(scene, ps, wi, 0.0, tl * (1.0 - 1e-9)):
            shadowed[i] = True
            continue
        L[i] = intensity * cos / (dist * dist) * scene.mat_param[0, 0] / math.pi


def shade_point_light(acne, mode="robust", eps=1e-4, intensity=None):
    """Direct light from the point light with one shadow ray per camera hit (Lecture §3–4).

    Parameters
    ----------
    acne : AcneScene
    mode : {"none", "epsilon", "robust"}
        How the shadow ray is spawned: at the hit point with tmin = 0, at p + ε·n, or with
        :func:`offset_ray_origin`.
    eps : float
        ε for ``mode="epsilon"`` (absolute, world units).
    intensity : float, optional
        Light intensity; default scale² so that the image brightness is scale-free.

    Returns
    -------
    image : (H, W) float64 radiance
    prim : (H*W,) hit primitive per pixel (-1: background)
    shadowed : (H*W,) bool, the shadow ray was blocked (or the surface faces away)
    points : (H*W, 3) hit points (NaN for the background)
    """
    if mode not in SPAWN_MODES:
        raise ValueError(f"shade_point_light: mode must be one of {sorted(SPAWN_MODES)}, got {mode!r}")
    if not (eps >= 0 and math.isfinite(eps)):
        raise ValueError(f"shade_point_light: eps must be finite and >= 0, got {eps}")
    if intensity is None:
        intensity = 4.0 * acne.scale ** 2
    n = acne.origins.shape[0]
    L = np.empty(n)
    prim = np.empty(n, np.int64)
    shadowed = np.empty(n, np.bool_)
    P = np.empty((n, 3))
    _shade_kernel(acne.scene, acne.origins, acne.dirs, np.asarray(acne.light, np.float64), float(intensity),
                  SPAWN_MODES[mode], float(eps), L, prim, shadowed, P)
    return L.reshape(acne.height, acne.width), prim, shadowed, P


def true_visibility(acne, points, prim):
    """Analytic visibility of the light from each hit point: (lit, decidable) bool arrays.

    Plane points are lit when the segment to the light misses the sphere, sphere points when they
    face the light (the plane can not shadow them: light and sphere are on the same side).
    Points within a relative 1e-6 of a shadow boundary are not decidable and are left out.
    """
    n_tri = acne.scene.tri_p0.shape[0]
    hit = prim >= 0
    lit = np.zeros(prim.shape, bool)
    ok = np.zeros(prim.shape, bool)
    p = points[hit]
    Lp = acne.light - p
    dist = np.linalg.norm(Lp, axis=1)
    w = Lp / dist[:, None]
    on_sphere = prim[hit] >= n_tri
    # plane points: distance of the sphere centre from the segment p -> light
    f = acne.sph_c - p
    tproj = np.clip(np.einsum("ij,ij->i", f, w), 0.0, dist)
    closest = p + w * tproj[:, None]
    sep = np.linalg.norm(acne.sph_c - closest, axis=1) / acne.sph_r - 1.0
    lit_plane = sep > 0
    ok_plane = np.abs(sep) > 1e-6
    # sphere points: facing the light
    nrm = (p - acne.sph_c) / acne.sph_r
    cosl = np.einsum("ij,ij->i", nrm, w)
    lit_sph = cosl > 0
    ok_sph = np.abs(cosl) > 1e-6
    lit[hit] = np.where(on_sphere, lit_sph, lit_plane)
    ok[hit] = np.where(on_sphere, ok_sph, ok_plane)
    return lit, ok


def acne_fraction(acne, mode="robust", eps=1e-4):
    """Wrong shadow-ray answers for one spawning mode, against :func:`true_visibility`.

    Returns a dict: ``acne`` = fraction of truly lit shading points reported in shadow
    (self-shadowing), ``leak`` = fraction of truly shadowed points reported lit (light leaking
    past an occluder closer than ε), ``n_lit``, ``n_shadow`` = decidable points of each kind,
    and ``image``.
    """
    img, prim, shadowed, P = shade_point_light(acne, mode, eps)
    lit, ok = true_visibility(acne, P, prim)
    lit_pts = ok & lit
    sh_pts = ok & ~lit
    acne_f = float((shadowed & lit_pts).sum() / max(lit_pts.sum(), 1))
    leak_f = float((~shadowed & sh_pts).sum() / max(sh_pts.sum(), 1))
    return {"acne": acne_f, "leak": leak_f, "n_lit": int(lit_pts.sum()), "n_shadow": int(sh_pts.sum()),
            "image": img}

