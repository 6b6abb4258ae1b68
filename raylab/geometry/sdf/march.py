"""Sphere tracing of an encoded SDF row: the stopping rule, over-relaxation, hit refinement, the scene
primitive queries and soft shadows (stopping rule in :mod:`raylab.geometry.sdf`) [Hart96; Keinert14].
"""
import math

import numpy as np

from raylab._jit import njit
from raylab.geometry.sdf.encoding import (H_DEBUG, H_EPS_ABS, H_EPS_REL, H_LIP_TOL, H_MAX_STEPS, H_OMEGA, H_SLACK,
                                          H_VIOL_COUNT, H_VIOL_P, H_VIOL_RATIO, STATUS_HIT, STATUS_MAX_STEPS,
                                          STATUS_MISS, STATUS_NOT_BOUND)
from raylab.geometry.sdf.evaluate import sdf_eval, sdf_normal, sdf_scratch


# =========================================================================================
# Sphere tracing
# =========================================================================================

@njit
def _record_violation(code, p, ratio):
    # benign race between threads: any non-zero count means "not a bound"
    if code[H_VIOL_COUNT] == 0.0:
        code[H_VIOL_P] = p[0]
        code[H_VIOL_P + 1] = p[1]
        code[H_VIOL_P + 2] = p[2]
    code[H_VIOL_COUNT] += 1.0
    if ratio > code[H_VIOL_RATIO]:
        code[H_VIOL_RATIO] = ratio


@njit
def _step_ok(code, o, d, sign, t_prev, f_prev, t, f, lip_tol, slack, eps_abs, eps_rel, vs, ps, info):
    """Debug check of one step from ``t_prev`` (side-corrected value ``f_prev > 0``) to ``t``.

    A bound can fall by at most the distance travelled, so at three points inside the safe
    ball (distance ``s <= f_prev``) and at the new point the value must satisfy
    ``f(q) >= f_prev - s (1 + lip_tol) - slack * eps(t_q)``; a smaller value means the step
    could have overshot the surface by more than the hit tolerance (Lecture §5, [Hart96] §2).
    Writes the offending point, its ``t``, both values and the worst ratio into ``info``."""
    worst = 0.0
    ok = True
    for j in range(4):
        if j < 3:
            s = min(f_prev, t - t_prev) * (j + 1) / 4.0
            tq = t_prev + s
            q = (o[0] + d[0] * tq, o[1] + d[1] * tq, o[2] + d[2] * tq)
            g = sign * sdf_eval(code, q, vs, ps)
        else:
            s = t - t_prev
            tq = t
            q = (o[0] + d[0] * tq, o[1] + d[1] * tq, o[2] + d[2] * tq)
            g = f
        if not s > 0.0:
            continue
        drop = f_prev - g
        ratio = drop / s
        allowed = s * (1.0 + lip_tol) + slack * (eps_abs + eps_rel * tq) + 1e-12 * (1.0 + abs(tq))
        if drop > allowed or not (g == g):
            if ok or ratio > worst:
                info[0] = q[0]
                info[1] = q[1]
                info[2] = q[2]
                info[3] = tq
                info[4] = f_prev
                info[5] = g
            ok = False
        worst = max(worst, ratio)
    info[6] = max(info[6], worst)
    return ok


@njit
def sphere_trace(code, o, d, t0, t1, t_origin, eps_rel, eps_abs, max_steps, omega, debug,
                 lip_tol, slack, vs, ps, info):
    """March the ray ``o + t d`` (unit ``d``) over ``[t0, t1]`` against the SDF program.

    Parameters
    ----------
    code : float64[K]
        Encoded SDF row.
    o, d : 3-tuples
        Ray origin and unit direction.
    t0, t1 : float
        The interval to search (usually the ray interval clipped to the object's box).
    t_origin : float
        The ray's own start ``tmin``: if ``|f(o + t_origin d)| < eps`` the ray starts on the
        surface and marches off it before hits count.
    eps_rel, eps_abs : float
        Hit tolerance ``eps(t) = eps_abs + eps_rel * t``.
    max_steps : int
        Step bound (SDF evaluations of the main loop).
    omega : float
        Over-relaxation factor (1 = plain sphere tracing) [Keinert14].
    debug : bool
        Check every step for an overshoot (:func:`_step_ok`).
    lip_tol, slack : float
        Relative tolerance of that check and its absolute slack in units of ``eps(t)``.
    vs, ps : scratch stacks (:func:`sdf_scratch`).
    info : float64[8]
        Debug output: offending point (0:3), its t (3), f before (4) and at it (5), worst
        ratio seen (6).

    Returns
    -------
    (status, t, steps)
        ``status`` is ``STATUS_HIT``, ``STATUS_MISS``, ``STATUS_MAX_STEPS`` or (debug only)
        ``STATUS_NOT_BOUND``; ``t`` the hit distance; ``steps`` the SDF evaluations spent.

    Notes
    -----
    The stopping rule and the over-relaxation fallback are documented in the module
    docstring (Lecture §5; [Hart96] Alg. 1; [Keinert14] Alg. 1).
    """
    steps = 0
    # ---- does the ray start on the surface? ----
    e_org = eps_abs + eps_rel * t_origin
    f_org = sdf_eval(code, (o[0] + d[0] * t_origin, o[1] + d[1] * t_origin, o[2] + d[2] * t_origin), vs, ps)
    steps += 1
    armed = True
    sign = 1.0
    if abs(f_org) < e_org:
        armed = False
        # the side the ray heads into decides whether we march outside or inside
        tau = t_origin + 4.0 * e_org
        f_tau = sdf_eval(code, (o[0] + d[0] * tau, o[1] + d[1] * tau, o[2] + d[2] * tau), vs, ps)
        steps += 1
        sign = 1.0 if f_tau >= 0.0 else -1.0
    elif f_org < 0.0:
        sign = -1.0
    t = t0
    t_prev = t0
    r_prev = 0.0
    f_prev = 0.0
    step = 0.0
    om = omega
    have_prev = False
    while steps < max_steps:
        if om <= 1.0 and t > t1:
            return STATUS_MISS, t, steps
        f = sign * sdf_eval(code, (o[0] + d[0] * t, o[1] + d[1] * t, o[2] + d[2] * t), vs, ps)
        steps += 1
        if not (f == f):
            # NaN from the distance function: nothing sensible to march on
            if debug:
                info[0] = o[0] + d[0] * t
                info[1] = o[1] + d[1] * t
                info[2] = o[2] + d[2] * t
                info[3] = t
                info[4] = f_prev
                info[5] = f
                info[6] = math.inf
                return STATUS_NOT_BOUND, t, steps
            return STATUS_MISS, t, steps
        e = eps_abs + eps_rel * t
        if not armed:
            if f >= e:
                armed = True
            elif f < -e:
                # we were wrong about the side (or crossed at grazing incidence): swap sides
                sign = -sign
                f = -f
                armed = f >= e
            if not armed:
                t += max(f, e)
                continue
            have_prev = False
        r = abs(f)
        # ---- over-relaxation safety: the unbounding spheres must overlap [Keinert14] ----
        if have_prev and om > 1.0 and r + r_prev < step:
            t = t_prev + r_prev
            step = r_prev
            om = 1.0
            continue
        if debug and have_prev:
            if not _step_ok(code, o, d, sign, t_prev, f_prev, t, f, lip_tol, slack, eps_abs, eps_rel, vs, ps, info):
                return STATUS_NOT_BOUND, t, steps
        if t > t1:
            return STATUS_MISS, t, steps
        if f < e:
            return STATUS_HIT, _refine_hit(code, o, d, t, sign * f, t0, t1, e, vs, ps), steps
        t_prev = t
        r_prev = r
        f_prev = f
        have_prev = True
        step = om * f
        t += step
    return STATUS_MAX_STEPS, t, steps


@njit
def _refine_hit(code, o, d, t, f, t0, t1, e, vs, ps):
    """At most two Newton steps on ``g(t) = f(o + t d)`` with ``g'`` from a central difference
    of step ``e``; a step is kept only if it stays within ``100 e`` (incidence down to
    ~0.6 degrees) and in ``[t0, t1]`` and reduces ``|g|`` (so kinks and fractals keep the
    march's own hit)."""
    for _ in range(2):
        if f == 0.0:
            break
        gp = (sdf_eval(code, (o[0] + d[0] * (t + e), o[1] + d[1] * (t + e), o[2] + d[2] * (t + e)), vs, ps)
              - sdf_eval(code, (o[0] + d[0] * (t - e), o[1] + d[1] * (t - e), o[2] + d[2] * (t - e)), vs, ps)) / (2.0 * e)
        if not abs(gp) > 1e-3:
            break
        dt = -f / gp
        if abs(dt) > 100.0 * e or t + dt < t0 or t + dt > t1:
            break
        tn = t + dt
        fn = sdf_eval(code, (o[0] + d[0] * tn, o[1] + d[1] * tn, o[2] + d[2] * tn), vs, ps)
        if not abs(fn) < abs(f):
            break
        t = tn
        f = fn
    return t


@njit(inline="always")
def ray_box(o, d, lo, hi, tmin, tmax):
    """Slab test: clip ``[tmin, tmax]`` to the box ``[lo, hi]``; returns (ok, t0, t1)."""
    t0 = tmin
    t1 = tmax
    for a in range(3):
        if d[a] == 0.0:
            if o[a] < lo[a] or o[a] > hi[a]:
                return False, t0, t1
        else:
            inv = 1.0 / d[a]
            ta = (lo[a] - o[a]) * inv
            tb = (hi[a] - o[a]) * inv
            if ta > tb:
                ta, tb = tb, ta
            t0 = max(t0, ta)
            t1 = min(t1, tb)
    return t0 <= t1, t0, t1


@njit
def sdf_intersect(code, lo, hi, o, d, tmin, tmax, vs, ps, info):
    """Intersect a ray with an encoded SDF object clipped to its box ``[lo, hi]``.

    Uses the row's own marching parameters (header words 3-6, 9-10). ``d`` need not be unit:
    the march runs on the unit direction and ``t`` is returned in the ray's parametrisation.

    Returns
    -------
    (status, t, steps)
        As :func:`sphere_trace`. In debug mode (header word 9) a violation is also recorded in
        the row (words 11-15) for :func:`raise_on_violations`.
    """
    ln = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    du = (d[0] / ln, d[1] / ln, d[2] / ln)
    ok, t0, t1 = ray_box(o, du, lo, hi, tmin * ln, tmax * ln)
    if not ok:
        return STATUS_MISS, tmax, 0
    debug = code[H_DEBUG] != 0.0
    status, t, steps = sphere_trace(code, o, du, t0, t1, tmin * ln, code[H_EPS_REL], code[H_EPS_ABS],
                                    int(code[H_MAX_STEPS]), code[H_OMEGA], debug, code[H_LIP_TOL],
                                    code[H_SLACK], vs, ps, info)
    if status == STATUS_NOT_BOUND:
        _record_violation(code, (info[0], info[1], info[2]), info[6])
    return status, t / ln, steps


@njit
def intersect_sdf_prim(scene, k, o, d, tmin, tmax):
    """Ray vs SDF object ``k`` of the scene (``scene.sdf_code[k]`` clipped to
    ``scene.sdf_lo[k]``, ``scene.sdf_hi[k]``) by sphere tracing (Lecture §5, [Hart96]).

    Returns
    -------
    (hit, t)
        ``hit`` is False on a miss, on reaching the step bound, and (debug rows) when the
        distance function is caught not being a bound (recorded in the row for
        :func:`raise_on_violations`).
    """
    vs, ps = sdf_scratch()
    info = np.zeros(8)
    code = scene.sdf_code[k]
    lo = (scene.sdf_lo[k, 0], scene.sdf_lo[k, 1], scene.sdf_lo[k, 2])
    hi = (scene.sdf_hi[k, 0], scene.sdf_hi[k, 1], scene.sdf_hi[k, 2])
    status, t, _ = sdf_intersect(code, lo, hi, o, d, tmin, tmax, vs, ps, info)
    return status == STATUS_HIT, t


@njit
def sdf_prim_normal(scene, k, p):
    """Outward unit normal of SDF object ``k`` at ``p`` (normalised gradient, Lecture §5)."""
    vs, ps = sdf_scratch()
    return sdf_normal(scene.sdf_code[k], p, vs, ps)


# =========================================================================================
# Soft shadows from the marched distance  [Quilez, "soft shadows in raymarched SDFs"]
# =========================================================================================

@njit
def soft_shadow(code, o, d, tmin, tmax, k, max_steps, vs, ps):
    """Cheap penumbra estimate along a shadow ray: ``min_i clamp(k h_i / t_i, 0, 1)``.

    Sphere-traces from ``o`` toward the light (unit ``d``) over ``[tmin, tmax]``; at each step
    the ratio ``h/t`` of the distance to the nearest surface and the distance travelled is the
    tangent of the angle by which the ray clears that surface, so a light of angular radius
    ``~1/k`` is visible by about ``k h / t`` [Quilez]. Returns 0 when the ray hits, 1 when it
    clears everything by more than ``1/k``. Only the outer half of a penumbra is darkened
    (points inside the geometric shadow are black), unlike a true area light.

    Returns
    -------
    (visibility, steps)
    """
    res = 1.0
    t = tmin
    steps = 0
    e_abs = code[H_EPS_ABS]
    e_rel = code[H_EPS_REL]
    while steps < max_steps and t < tmax:
        h = sdf_eval(code, (o[0] + d[0] * t, o[1] + d[1] * t, o[2] + d[2] * t), vs, ps)
        steps += 1
        if h < e_abs + e_rel * t:
            return 0.0, steps
        res = min(res, k * h / t)
        t += h
    return min(max(res, 0.0), 1.0), steps


@njit
def soft_shadow_smooth(code, o, d, tmin, tmax, w, min_step, max_step, max_steps, vs, ps):
    """Penumbra estimate with both halves: ``smoothstep`` of ``min_i h_i / (w t_i)`` in [-1, 1].

    The march keeps going *into* an occluder (steps clamped to ``[min_step, max_step]``) so
    that ``h`` turns negative inside the geometric shadow; the visibility is
    ``(1 + r)^2 (2 - r) / 4`` of ``r = max(min_i h_i / (w t_i), -1)``: 1/2 on the shadow
    boundary, 0 once the ray is ``w`` (the tangent of the light's angular radius) inside it
    [Quilez, "soft shadows in raymarched SDFs", 2020 variant]. Returns (visibility, steps).
    """
    res = 1.0
    t = tmin
    steps = 0
    while steps < max_steps and t < tmax:
        h = sdf_eval(code, (o[0] + d[0] * t, o[1] + d[1] * t, o[2] + d[2] * t), vs, ps)
        steps += 1
        res = min(res, h / (w * t))
        t += min(max(h, min_step), max_step)
        if res < -1.0:
            break
    res = max(res, -1.0)
    return 0.25 * (1.0 + res) * (1.0 + res) * (2.0 - res), steps
