"""Stand-alone sphere-tracing renders of one SDF object for Lecture §5.

The lecture's pictures of distance-aided ray marching need no BVH, materials or integrator:
one SDF program (a whole little scene as a union) seen through a :class:`~raylab.camera.Camera`.
This module renders

* :func:`march_image`: per pixel the march's outcome, hit distance and **number of steps**
  (the heat map of where sphere tracing is slow: silhouettes and grazing floors), with the
  stopping rule's parameters as arguments so the benchmark can sweep them;
* :func:`shade`: a Lambert image lit by a spherical light with one of five shadow models:
  ``"none"``, ``"hard"`` (one shadow ray to the light's centre), ``"soft"`` (Quilez's
  ``min k h / t`` from the same single march, :func:`~raylab.geometry.sdf.soft_shadow`),
  ``"smooth"`` (its two-sided variant, :func:`~raylab.geometry.sdf.soft_shadow_smooth`) and
  ``"area"`` (the true visibility of the spherical light, ``n_area`` shadow rays per pixel
  distributed uniformly, and stratified, over the light's cone: the reference the cheap
  estimates are compared with). The cheap estimates get the light's size from the geometry: ``k = 1 / tan(alpha)``
  and ``w = tan(alpha)`` with ``alpha = asin(R / d)`` the light's angular radius at the
  shaded point, so all five describe the same light.

Shading is ``albedo * (ambient + I cos(theta) / d^2 * V)`` with ``V`` the visibility of the
chosen model (the cosine is taken at the light's centre; for the small lights used here the
variation over the light is negligible). Missed pixels show a constant background.

Examples
--------
>>> from raylab.demos import sdf_render
>>> from raylab.camera import look_at
>>> cam = look_at((0, 2, -6), (0, 0, 0), (0, 1, 0), 40, 160, 120)
>>> res = sdf_render.march_image(sdf_render.demo_scene(), cam)      # doctest: +SKIP
>>> res.steps.max()                                                  # doctest: +SKIP
"""
import math
import time
from typing import NamedTuple

import numpy as np
from numba import prange

from raylab._jit import njit, pjit
from raylab.camera import generate_ray
from raylab.core.frame import onb_duff
from raylab.core.rng import uniform01
from raylab.geometry import sdf
from raylab.geometry.sdf import (H_EPS_ABS, H_EPS_REL, H_MAX_STEPS, H_OMEGA, STATUS_HIT, ray_box,
                                 sdf_normal, sdf_scratch, soft_shadow, soft_shadow_smooth, sphere_trace)
from raylab.geometry.sdf.builder import _as_row

SHADOW_MODES = {"none": 0, "hard": 1, "soft": 2, "smooth": 3, "area": 4}


class MarchResult(NamedTuple):
    """Per-pixel outcome of :func:`march_image` (arrays of shape (H, W))."""
    status: np.ndarray   # int8 STATUS_* of raylab.geometry.sdf
    t: np.ndarray        # hit distance (inf where no hit)
    steps: np.ndarray    # SDF evaluations spent by the march
    elapsed: float       # seconds (kernel only, compile excluded when warm)


class ShadeResult(NamedTuple):
    """Output of :func:`shade`."""
    image: np.ndarray       # (H, W, 3) linear RGB
    visibility: np.ndarray  # (H, W) light visibility of the chosen model (NaN where the ray missed)
    hit: np.ndarray         # (H, W) bool
    steps: np.ndarray       # (H, W) SDF evaluations (primary march + shadow rays)
    elapsed: float


def _row_box(obj, lo, hi):
    if isinstance(obj, sdf.SDF):
        row, lo2, hi2 = obj.encode()
        return row, (lo2 if lo is None else np.asarray(lo, float)), (hi2 if hi is None else np.asarray(hi, float))
    if lo is None or hi is None:
        raise ValueError("sdf_render: pass lo and hi with an encoded row (or pass an SDF)")
    row, _, _ = _as_row(obj)
    return row, np.asarray(lo, float).reshape(3), np.asarray(hi, float).reshape(3)


@njit
def _march_pixel(code, lo, hi, cam, i, eps_rel, eps_abs, max_steps, omega):
    W = cam.width
    y = i // W
    x = i - y * W
    o, d = generate_ray(cam, x + 0.5, y + 0.5)
    ok, t0, t1 = ray_box(o, d, (lo[0], lo[1], lo[2]), (hi[0], hi[1], hi[2]), 0.0, math.inf)
    if not ok:
        return 0, math.inf, 0
    vs, ps = sdf_scratch()
    info = np.zeros(8)
    st, t, k = sphere_trace(code, o, d, t0, t1, 0.0, eps_rel, eps_abs, max_steps, omega, False,
                            0.0, 0.0, vs, ps, info)
    return st, (t if st == STATUS_HIT else math.inf), k


@pjit
def _march_kernel(code, lo, hi, cam, eps_rel, eps_abs, max_steps, omega, status, tt, steps):
    # the per-pixel body is its own function: parfors cannot analyse tuple-returning inlined calls
    for i in prange(cam.width * cam.height):
        st, t, k = _march_pixel(code, lo, hi, cam, i, eps_rel, eps_abs, max_steps, omega)
        status[i] = st
        tt[i] = t
        steps[i] = k


def march_image(obj, cam, lo=None, hi=None, eps_rel=None, eps_abs=None, max_steps=None, omega=None):
    """Sphere-trace one ray through each pixel centre (Lecture §5, [Hart96]).

    Parameters
    ----------
    obj : SDF or float64[K]
        The object (encoded with default settings) or an encoded row with ``lo``, ``hi``.
    cam : Camera
    eps_rel, eps_abs, max_steps, omega : optional
        Override the row's stopping rule (``eps(t) = eps_abs + eps_rel t``, step bound,
        over-relaxation).

    Returns
    -------
    MarchResult
    """
    row, lo, hi = _row_box(obj, lo, hi)
    er = float(row[H_EPS_REL] if eps_rel is None else eps_rel)
    ea = float(row[H_EPS_ABS] if eps_abs is None else eps_abs)
    ms = int(row[H_MAX_STEPS] if max_steps is None else max_steps)
    om = float(row[H_OMEGA] if omega is None else omega)
    if not (er >= 0 and ea > 0 and ms >= 1 and 1.0 <= om < 2.0):
        raise ValueError(f"march_image: need eps_rel >= 0, eps_abs > 0, max_steps >= 1, 1 <= omega < 2; "
                         f"got {er}, {ea}, {ms}, {om}")
    n = cam.width * cam.height
    status = np.zeros(n, np.int8)
    tt = np.empty(n)
    steps = np.zeros(n, np.int64)
    t0 = time.perf_counter()
    _march_kernel(row, lo, hi, cam, er, ea, ms, om, status, tt, steps)
    el = time.perf_counter() - t0
    shp = (cam.height, cam.width)
    return MarchResult(status.reshape(shp), tt.reshape(shp), steps.reshape(shp), el)


@njit
def _occluded(code, lo, hi, o, d, tmax, vs, ps, info):
    ok, t0, t1 = ray_box(o, d, lo, hi, 0.0, tmax)
    if not ok:
        return False, 0
    st, t, k = sphere_trace(code, o, d, t0, t1, 0.0, code[H_EPS_REL], code[H_EPS_ABS],
                            int(code[H_MAX_STEPS]), 1.0, False, 0.0, 0.0, vs, ps, info)
    return st == STATUS_HIT, k


@njit
def _shade_pixel(code, lo, hi, cam, light_p, light_r, intensity, albedo, ambient, background, tint,
                 mode, k_fixed, n_area, seed, img, vis, hitmask, steps, i):
    W = cam.width
    lo3 = (lo[0], lo[1], lo[2])
    hi3 = (hi[0], hi[1], hi[2])
    y = i // W
    x = i - y * W
    o, d = generate_ray(cam, x + 0.5, y + 0.5)
    vs, ps = sdf_scratch()
    info = np.zeros(8)
    ok, t0, t1 = ray_box(o, d, lo3, hi3, 0.0, math.inf)
    st = 0
    k_steps = 0
    t = 0.0
    if ok:
        st, t, k_steps = sphere_trace(code, o, d, t0, t1, 0.0, code[H_EPS_REL], code[H_EPS_ABS],
                                      int(code[H_MAX_STEPS]), code[H_OMEGA], False, 0.0, 0.0, vs, ps, info)
    if st != STATUS_HIT:
        img[i, 0] = background[0]
        img[i, 1] = background[1]
        img[i, 2] = background[2]
        vis[i] = math.nan
        hitmask[i] = False
        steps[i] = k_steps
        return
    hitmask[i] = True
    p = (o[0] + d[0] * t, o[1] + d[1] * t, o[2] + d[2] * t)
    nrm = sdf_normal(code, p, vs, ps)
    # leave the surface by a few hit tolerances so shadow rays start outside it
    delta = 4.0 * (code[H_EPS_ABS] + code[H_EPS_REL] * t)
    ps_ = (p[0] + nrm[0] * delta, p[1] + nrm[1] * delta, p[2] + nrm[2] * delta)
    lx = light_p[0] - ps_[0]
    ly = light_p[1] - ps_[1]
    lz = light_p[2] - ps_[2]
    dist = math.sqrt(lx * lx + ly * ly + lz * lz)
    wl = (lx / dist, ly / dist, lz / dist)
    cos_t = nrm[0] * wl[0] + nrm[1] * wl[1] + nrm[2] * wl[2]
    sin_a = min(light_r / dist, 1.0)
    cos_a = math.sqrt(max(0.0, 1.0 - sin_a * sin_a))
    v = 1.0
    if cos_t <= 0.0:
        v = 0.0
    elif mode == 1:
        occ, kk = _occluded(code, lo3, hi3, ps_, wl, dist - light_r, vs, ps, info)
        k_steps += kk
        v = 0.0 if occ else 1.0
    elif mode == 2:
        kk_ = k_fixed if k_fixed > 0.0 else cos_a / max(sin_a, 1e-12)
        v, kk = soft_shadow(code, ps_, wl, delta, dist - light_r, kk_, int(code[H_MAX_STEPS]), vs, ps)
        k_steps += kk
    elif mode == 3:
        w = sin_a / max(cos_a, 1e-12)
        v, kk = soft_shadow_smooth(code, ps_, wl, delta, dist - light_r, w, 2.0 * delta, 0.25 * dist,
                                   int(code[H_MAX_STEPS]), vs, ps)
        k_steps += kk
    elif mode == 4:
        s_ax, t_ax = onb_duff(wl)
        n_vis = 0
        side = int(math.sqrt(n_area) + 0.5)
        strat = side * side == n_area
        for j in range(n_area):
            # uniform over the cone of directions toward the spherical light [PBRT4 §6.2.3],
            # jittered on a side x side grid when n_area is a square
            u1 = uniform01(seed, i, j, 0)
            u2 = uniform01(seed, i, j, 1)
            if strat:
                u1 = (j % side + u1) / side
                u2 = (j // side + u2) / side
            ct = 1.0 - u1 * (1.0 - cos_a)
            st_ = math.sqrt(max(0.0, 1.0 - ct * ct))
            ph = 2.0 * math.pi * u2
            lx_ = st_ * math.cos(ph)
            ly_ = st_ * math.sin(ph)
            dj = (s_ax[0] * lx_ + t_ax[0] * ly_ + wl[0] * ct,
                  s_ax[1] * lx_ + t_ax[1] * ly_ + wl[1] * ct,
                  s_ax[2] * lx_ + t_ax[2] * ly_ + wl[2] * ct)
            occ, kk = _occluded(code, lo3, hi3, ps_, dj, dist - light_r, vs, ps, info)
            k_steps += kk
            if not occ:
                n_vis += 1
        v = n_vis / n_area
    vis[i] = v
    steps[i] = k_steps
    e = ambient + intensity * max(cos_t, 0.0) / (dist * dist) * v
    a = 1.0
    if tint:
        # radial colour ramp for fractals: the depth of a point in the set shows as hue
        r = math.sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2])
        a = min(max((r - 0.6) / 0.6, 0.0), 1.0)
        img[i, 0] = e * (albedo[0] * a + 0.9 * (1.0 - a))
        img[i, 1] = e * (albedo[1] * a + 0.35 * (1.0 - a))
        img[i, 2] = e * (albedo[2] * a + 0.15 * (1.0 - a))
    else:
        img[i, 0] = e * albedo[0]
        img[i, 1] = e * albedo[1]
        img[i, 2] = e * albedo[2]


@pjit
def _shade_kernel(code, lo, hi, cam, light_p, light_r, intensity, albedo, ambient, background, tint,
                  mode, k_fixed, n_area, seed, img, vis, hitmask, steps):
    for i in prange(cam.width * cam.height):
        _shade_pixel(code, lo, hi, cam, light_p, light_r, intensity, albedo, ambient, background, tint,
                     mode, k_fixed, n_area, seed, img, vis, hitmask, steps, i)


def shade(obj, cam, light_pos=(3.0, 6.0, -2.0), light_radius=0.5, intensity=40.0, shadow="soft",
          k=None, n_area=64, seed=0, albedo=(0.75, 0.75, 0.75), ambient=0.04,
          background=(0.55, 0.65, 0.8), tint=False, lo=None, hi=None):
    """Lambert image of an SDF lit by a spherical light with the chosen shadow model.

    Parameters
    ----------
    obj : SDF or float64[K]
        The object (or an encoded row with ``lo``, ``hi``).
    cam : Camera
    light_pos, light_radius, intensity : light centre, radius (> 0 for the soft models),
        and its intensity ``I`` (irradiance ``I cos / d^2`` when unoccluded).
    shadow : {"none", "hard", "soft", "smooth", "area"}
        The shadow model (module docstring).
    k : float, optional
        Fixed penumbra factor of ``"soft"`` (default: ``1 / tan(alpha)`` per point).
    n_area : int
        Shadow rays per pixel of ``"area"`` (stratified on a square grid when it is a square).
    seed : int
        Seed of the ``"area"`` light samples (counter-based, thread-count independent).

    Returns
    -------
    ShadeResult
    """
    if shadow not in SHADOW_MODES:
        raise ValueError(f"shade: shadow must be one of {sorted(SHADOW_MODES)}, got {shadow!r}")
    mode = SHADOW_MODES[shadow]
    light_pos = np.asarray(light_pos, float).reshape(3)
    light_radius = float(light_radius)
    if not (light_radius >= 0 and math.isfinite(light_radius)) or (mode >= 2 and light_radius == 0):
        raise ValueError(f"shade: light_radius must be >= 0 (> 0 for shadow={shadow!r}), got {light_radius}")
    if mode == 4 and (int(n_area) != n_area or n_area < 1):
        raise ValueError(f"shade: n_area must be a positive integer, got {n_area!r}")
    if k is not None and not k > 0:
        raise ValueError(f"shade: k must be > 0, got {k!r}")
    row, lo, hi = _row_box(obj, lo, hi)
    n = cam.width * cam.height
    img = np.zeros((n, 3))
    vis = np.zeros(n)
    hitmask = np.zeros(n, np.bool_)
    steps = np.zeros(n, np.int64)
    t0 = time.perf_counter()
    _shade_kernel(row, lo, hi, cam, light_pos, light_radius, float(intensity), np.asarray(albedo, float),
                  float(ambient), np.asarray(background, float), bool(tint), mode,
                  0.0 if k is None else float(k), int(n_area), int(seed), img, vis, hitmask, steps)
    el = time.perf_counter() - t0
    H, W = cam.height, cam.width
    return ShadeResult(img.reshape(H, W, 3), vis.reshape(H, W), hitmask.reshape(H, W), steps.reshape(H, W), el)


def march_points(obj, o, d, omega=1.0, max_points=200, lo=None, hi=None):
    """The sequence of points one march visits (for drawing Hart's unbounding spheres).

    Re-runs :func:`~raylab.geometry.sdf.sphere_trace` with step bounds 2, 3, ... and records
    where each stops, so the drawing shows exactly what the kernel does (including the
    over-relaxation fallback when ``omega > 1``).

    Returns
    -------
    ts : (K,) float64
        Ray parameters of the visited points (the last is the hit, or the exit when it misses).
    radii : (K,) float64
        ``|f|`` at those points (the radii of the unbounding spheres).
    status : int
        Final ``STATUS_*``.
    """
    row, lo, hi = _row_box(obj, lo, hi)
    o = tuple(float(x) for x in o)
    dn = np.asarray(d, float)
    d = tuple(dn / np.linalg.norm(dn))
    ok, t0, t1 = ray_box(o, d, tuple(lo), tuple(hi), 0.0, math.inf)
    if not ok:
        return np.zeros(0), np.zeros(0), sdf.STATUS_MISS
    vs, ps = sdf_scratch()
    info = np.zeros(8)
    ts = []
    status = sdf.STATUS_MAX_STEPS
    for k in range(2, max_points + 2):
        status, t, _ = sphere_trace(row, o, d, t0, t1, 0.0, row[H_EPS_REL], row[H_EPS_ABS], k, float(omega),
                                    False, 0.0, 0.0, vs, ps, info)
        ts.append(t)
        if status != sdf.STATUS_MAX_STEPS:
            break
    ts = np.array(ts)
    pts = np.asarray(o) + ts[:, None] * np.asarray(d)
    return ts, np.abs(sdf.sdf_eval_points(row, pts)), status


def sweep_stopping_rule(obj, cam, eps_rels=(0.0, 1e-4, 1e-3, 1e-2), max_steps=(32, 64, 128, 256, 1024),
                        omegas=(1.0,), eps_abs=None, repeats=1, lo=None, hi=None):
    """Marching cost against the stopping rule: one :func:`march_image` per combination.

    Parameters
    ----------
    eps_rels, max_steps, omegas : sequences
        Values of the relative epsilon, the step bound and the over-relaxation factor.
    repeats : int
        Timing repeats per combination (the minimum is kept).

    Returns
    -------
    list of dict
        One row per combination: ``eps_rel``, ``max_steps``, ``omega``, ``mean_steps`` (per
        pixel), ``hit_fraction``, ``max_steps_fraction`` (pixels that ran out of steps),
        ``ns_per_pixel`` and ``ns_per_step`` (wall time of the parallel kernel).
    """
    row, lo, hi = _row_box(obj, lo, hi)
    march_image(row, cam, lo, hi, max_steps=2)          # compile outside the timings
    out = []
    for er in eps_rels:
        for ms in max_steps:
            for om in omegas:
                best = math.inf
                for _ in range(max(1, int(repeats))):
                    r = march_image(row, cam, lo, hi, eps_rel=er, eps_abs=eps_abs, max_steps=ms, omega=om)
                    best = min(best, r.elapsed)
                npx = r.steps.size
                out.append({"eps_rel": float(er), "max_steps": int(ms), "omega": float(om),
                            "mean_steps": float(r.steps.mean()),
                            "hit_fraction": float(np.mean(r.status == STATUS_HIT)),
                            "max_steps_fraction": float(np.mean(r.status == sdf.STATUS_MAX_STEPS)),
                            "ns_per_pixel": 1e9 * best / npx,
                            "ns_per_step": 1e9 * best / max(1, int(r.steps.sum()))})
    return out


def demo_scene():
    """The lecture's little SDF scene: a floor, a torus, a rounded box smoothly merged with a
    sphere, a capsule and a row of repeated spheres; all in one union program."""
    floor = sdf.plane((0, 1, 0), -1.0) & sdf.box((6.0, 3.0, 6.0))
    torus = sdf.translate(sdf.rotate(sdf.torus(0.7, 0.22), (1, 0, 0), 70), (-1.6, -0.1, 0.4))
    blob = sdf.translate(sdf.smooth_union(sdf.rounded_box((0.5, 0.5, 0.5), 0.1),
                                          sdf.translate(sdf.sphere(0.45), (0.0, 0.55, 0.0)), 0.3), (0.4, -0.5, 0.0))
    pill = sdf.capsule((1.6, -0.75, -0.6), (2.3, 0.4, 0.3), 0.25)
    beads = sdf.translate(sdf.repeat(sdf.sphere(0.16), (0.45, 0.0, 0.0), count=4), (0.0, -0.84, -1.3))
    return sdf.union(floor, torus, blob, pill, beads)


def demo_camera(width=320, height=200):
    """The camera the lecture looks at :func:`demo_scene` through."""
    from raylab.camera import look_at
    return look_at((0.5, 1.6, -6.0), (0.2, -0.4, 0.0), (0.0, 1.0, 0.0), 45.0, width, height)


def mandelbulb_camera(width=256, height=256):
    """A three-quarter view of the Mandelbulb in :func:`~raylab.geometry.sdf.mandelbulb`."""
    from raylab.camera import look_at
    return look_at((1.7, 1.3, -2.2), (0.0, -0.05, 0.0), (0.0, 1.0, 0.0), 40.0, width, height)


__all__ = ["MarchResult", "ShadeResult", "SHADOW_MODES", "march_image", "march_points", "shade", "sweep_stopping_rule", "demo_scene",
           "demo_camera", "mandelbulb_camera"]
