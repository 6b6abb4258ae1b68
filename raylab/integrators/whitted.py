"""Whitted-style ray tracing: direct light with (soft) shadows plus perfect reflection and refraction
(Lecture §3; Whitted 1980).

At every surface a camera ray reaches, the radiance is

* the emission of the surface (emitters are one-sided, as everywhere in raylab);
* the **direct light** of every emitter through the non-delta part of the BSDF: one shadow ray
  to each point, spot or directional light (the lecture's ``color += l/(R*R)`` with a shadow
  test), ``shadow_rays`` shadow rays to points sampled on each area light ("мягкие тени", soft
  shadows: the fraction of the light's samples that are visible) and to the environment;
* the **specular** part: the ray is split into the reflected and the refracted ray of the
  material's delta lobes (mirror, smooth glass with Fresnel weights F and (1 − F)/η², thin
  glass), each carrying its weight, exactly as Whitted's recursive ``trace``.

No indirect diffuse light is gathered: that is what distinguishes Whitted ray tracing from path
tracing, and why its images have black shadows and no colour bleeding or caustics
(``lectures/03_whitted.py``). The result is therefore biased (``unbiased=False``); on a scene
without delta materials it equals a path tracer limited to ``max_depth=2`` (direct light only),
which ``tests/integrators/test_whitted.py`` checks.

Iteration instead of recursion
------------------------------
The ray tree is walked depth first with a fixed-size explicit stack (``max_depth + 2`` entries
suffice: every pop pushes at most two children). Materials made only of delta lobes are split
deterministically (both lobes are found by probing ``bsdf_sample`` with the lobe number at the
two ends of [0, 1), and each branch carries weight × selection probability, i.e. F·R and
(1 − F)·T/η²). A material that mixes delta and non-delta lobes (plastic's coat over its diffuse
base, the lecture material) follows one lobe chosen by ``bsdf_sample`` and continues only if it
is a delta lobe — an unbiased estimate of the same split. Branches whose weight falls below
``min_weight`` are cut (adaptive tree-depth control, Hall & Greenberg 1983), and ``max_depth``
counts segments as in the path tracers (1 = emitters only, 2 = direct light, 3 = one mirror
bounce, ...; -1 becomes 16).

Sample dimensions: 0–1 pixel jitter, 2–3 lens, then a running counter: each shadow-ray batch of
a node takes one dimension pair, at sample index ``index * shadow_rays + j`` so that the
``spp × shadow_rays`` light samples of a pixel form one (stratified/QMC) sequence.

References
----------
.. [1] T. Whitted, "An improved illumination model for shaded display", CACM 23(6), 1980.
.. [2] R. Cook, T. Porter, L. Carpenter, "Distributed ray tracing", SIGGRAPH 1984 (soft shadows).
.. [3] R. Hall, D. Greenberg, "A testbed for realistic image synthesis", IEEE CG&A 3(8), 1983.
"""
from typing import NamedTuple

import numpy as np

from raylab._jit import block_pass, njit, take_block
from raylab.accel.bvh import intersect, occluded
from raylab.core.vec import dot, hadamard, max_comp, mul, neg
from raylab.geometry.offset import offset_ray_origin
from raylab.geometry.primitives import surface_at
from raylab.integrators.common import accumulate, camera_sample, check_opts
from raylab.integrators.registry import Integrator, register
from raylab.lights.sample import emitted, env_radiance, sample_light, shadow_ray_tmax
from raylab.materials.bsdf import bsdf_eval, bsdf_sample, mat_is_delta
from raylab.sampling.sampler import sample_1d, sample_2d
from raylab.scene.arrays import EM_DIRECTIONAL, EM_POINT, EM_SPOT

WHITTED_UNLIMITED_DEPTH = 16
PER_LIGHT_MAX_ROWS = 64    # above this many emitter rows, shadow rays pick lights by power instead
_U_LAST = 1.0 - 2.0 ** -53


class WhittedParams(NamedTuple):
    """Parameters of :func:`whitted_pass`.

    max_depth : int      segments per ray-tree branch (>= 1)
    shadow_rays : int    shadow rays per area light (and environment) at each shaded point
    min_weight : float   branches whose max RGB weight is below this are cut
    per_light : int      1: loop over every emitter row; 0: ``shadow_rays`` rays to lights chosen by power
    """
    max_depth: int
    shadow_rays: int
    min_weight: float
    per_light: int


@njit(inline="always")
def _is_delta_light(scene, e):
    t = scene.em_type[e]
    return t == EM_POINT or t == EM_SPOT or t == EM_DIRECTIONAL


@njit(_nrt=False)
def _shadow_sample(scene, m, p, ng, ns, wo, u_sel, u1, u2, want):
    """(f·Le/pdf_w of one light sample (0 if occluded), shadow rays traced (0 or 1));
    ``want`` >= 0 rejects other emitters."""
    ok, e, wi, dist, Le, pdf_l, l_delta = sample_light(scene, p, u_sel, u1, u2)
    if not ok or not pdf_l > 0.0 or (want >= 0 and e != want):
        return (0.0, 0.0, 0.0), 0
    f = bsdf_eval(scene, m, wo, wi, ng, ns, 0)
    if not (f[0] > 0.0 or f[1] > 0.0 or f[2] > 0.0):
        return (0.0, 0.0, 0.0), 0
    o = offset_ray_origin(p, ng, wi)
    if occluded(scene, o, wi, 0.0, shadow_ray_tmax(scene, e, o, p, wi, dist)):
        return (0.0, 0.0, 0.0), 1
    k = 1.0 / pdf_l
    return (f[0] * Le[0] * k, f[1] * Le[1] * k, f[2] * Le[2] * k), 1


@njit(_nrt=False)
def whitted_direct(scene, smp, stream, index, dim, m, p, ng, ns, wo, shadow_rays, per_light):
    """Direct light at a surface point through the non-delta BSDF lobes, with shadow rays.

    Parameters
    ----------
    scene, smp, stream, index : as in the path tracer
    dim : int
        First sampler dimension to use (one pair per emitter row in per-light mode, one triple
        per batch otherwise).
    m, p, ng, ns, wo : material row, point, geometric/shading normals, direction to the viewer
    shadow_rays : int
        Samples per area light.
    per_light : int
        1 to loop over all emitter rows (deterministic for delta lights), 0 to draw
        ``shadow_rays`` lights by their selection pmf.

    Returns
    -------
    (rgb, dims_used, shadow_rays_traced)

    Notes
    -----
    Per emitter e the estimate is (1/N) Σ_j f·cos·Le / p_e(ωj), with p_e = pdf_w / pmf[e] the
    density of ``sample_light`` given that e was chosen; the emitter is forced by a selection
    number in the middle of its CDF interval (Lecture §3 soft shadows; §10 for the pdf).
    """
    r = 0.0
    g = 0.0
    b = 0.0
    rays = 0
    n_em = scene.em_type.shape[0]
    if per_light != 0:
        for e in range(n_em):
            pmf = scene.em_pmf[e]
            if not pmf > 0.0:
                continue
            u_sel = 0.5 * (scene.em_cdf[e] + scene.em_cdf[e + 1])
            n = 1 if _is_delta_light(scene, e) else shadow_rays
            k = pmf / n
            for j in range(n):
                u1, u2 = sample_2d(smp, stream, index * shadow_rays + j, dim + 2 * e)
                c, traced = _shadow_sample(scene, m, p, ng, ns, wo, u_sel, u1, u2, e)
                rays += traced
                r += c[0] * k
                g += c[1] * k
                b += c[2] * k
        return (r, g, b), 2 * n_em, rays
    k = 1.0 / shadow_rays
    for j in range(shadow_rays):
        u_sel = sample_1d(smp, stream, index * shadow_rays + j, dim)
        u1, u2 = sample_2d(smp, stream, index * shadow_rays + j, dim + 1)
        c, traced = _shadow_sample(scene, m, p, ng, ns, wo, u_sel, u1, u2, -1)
        rays += traced
        r += c[0] * k
        g += c[1] * k
        b += c[2] * k
    return (r, g, b), 3, rays


@njit(inline="always")
def _push(so, sd, sw, sdep, top, o, d, w, depth):
    for k in range(3):
        so[top, k] = o[k]
        sd[top, k] = d[k]
        sw[top, k] = w[k]
    sdep[top] = depth
    return top + 1


@njit(_nrt=False)
def whitted_radiance(scene, smp, stream, index, o, d, params, so, sd, sw, sdep):
    """Radiance along the camera ray (o, d) by Whitted ray tracing (see the module docstring).

    ``so, sd, sw`` (cap, 3) and ``sdep`` (cap,) are the caller's stack arrays, cap >= max_depth + 1.
    Returns (r, g, b, rays traced).
    """
    rays = 0
    r = 0.0
    g = 0.0
    b = 0.0
    dim = 4
    top = _push(so, sd, sw, sdep, 0, o, d, (1.0, 1.0, 1.0), 0)
    while top > 0:
        top -= 1
        o = (so[top, 0], so[top, 1], so[top, 2])
        d = (sd[top, 0], sd[top, 1], sd[top, 2])
        w = (sw[top, 0], sw[top, 1], sw[top, 2])
        depth = sdep[top]
        prim, t, b1, b2 = intersect(scene, o, d, 0.0, np.inf)
        rays += 1
        if prim < 0:
            Le = env_radiance(scene, d)
            r += w[0] * Le[0]
            g += w[1] * Le[1]
            b += w[2] * Le[2]
            continue
        p, ng, ns, uv = surface_at(scene, prim, o, d, t, b1, b2)
        wo = neg(d)
        # ---- emission ----
        e = scene.prim_light[prim]
        if e >= 0:
            Le = emitted(scene, e, p, ng, wo)
            r += w[0] * Le[0]
            g += w[1] * Le[1]
            b += w[2] * Le[2]
        if depth + 1 >= params.max_depth:
            continue
        m = scene.prim_mat[prim]
        delta_only = mat_is_delta(scene, m)
        # ---- shading: direct light with shadow rays ----
        if not delta_only:
            c, used, traced = whitted_direct(scene, smp, stream, index, dim, m, p, ng, ns, wo,
                                             params.shadow_rays, params.per_light)
            dim += used
            rays += traced
            r += w[0] * c[0]
            g += w[1] * c[1]
            b += w[2] * c[2]
        # ---- reflection / refraction: split into the delta lobes ----
        if delta_only:
            ok0, wi0, f0, p0, d0, _ = bsdf_sample(scene, m, wo, ng, ns, 0.0, 0.5, 0.5, 0)
            ok1, wi1, f1, p1, d1, _ = bsdf_sample(scene, m, wo, ng, ns, _U_LAST, 0.5, 0.5, 0)
            same = ok0 and ok1 and dot(wi0, wi1) > 1.0 - 1e-12
            if ok1 and d1:
                w1 = hadamard(w, mul(f1, 1.0 if same else p1))
                if max_comp(w1) > params.min_weight and top < so.shape[0]:
                    top = _push(so, sd, sw, sdep, top, offset_ray_origin(p, ng, wi1), wi1, w1, depth + 1)
            if ok0 and d0 and not same:
                w0 = hadamard(w, mul(f0, p0))
                if max_comp(w0) > params.min_weight and top < so.shape[0]:
                    top = _push(so, sd, sw, sdep, top, offset_ray_origin(p, ng, wi0), wi0, w0, depth + 1)
        else:
            u_lobe = sample_1d(smp, stream, index, dim)
            dim += 1
            ok, wi, f, pdf, is_d, _ = bsdf_sample(scene, m, wo, ng, ns, u_lobe, 0.5, 0.5, 0)
            if ok and is_d:
                w1 = hadamard(w, f)
                if max_comp(w1) > params.min_weight and top < so.shape[0]:
                    top = _push(so, sd, sw, sdep, top, offset_ray_origin(p, ng, wi), wi, w1, depth + 1)
    return (r, g, b, rays)


@njit
def _whitted_blocks(scene, cam, smp, params, pix, start, n, counter, size, acc_sum, acc_sq, acc_bad, acc_rays):
    cap = params.max_depth + 2   # depth-first: at most one pending sibling per level
    so = np.empty((cap, 3))      # this thread's ray stack, reused for every pixel it takes
    sd = np.empty((cap, 3))
    sw = np.empty((cap, 3))
    sdep = np.empty(cap, dtype=np.int64)
    lo, hi = take_block(counter, size, pix.shape[0])
    while lo < hi:
        for k in range(lo, hi):
            pixel = pix[k]
            for j in range(n):
                index = start[k] + j
                o, d = camera_sample(cam, smp, pixel, index)
                L = whitted_radiance(scene, smp, pixel, index, o, d, params, so, sd, sw, sdep)
                accumulate(acc_sum, acc_sq, acc_bad, pixel, (L[0], L[1], L[2]))
                acc_rays[pixel] += L[3]
        lo, hi = take_block(counter, size, pix.shape[0])


whitted_pass = block_pass(_whitted_blocks, """Render pass of ``whitted`` (contract:
``raylab.integrators.registry``; the pixels in blocks over the threads,
:func:`raylab._jit.parallel_blocks`).""")


def make_whitted_params(frozen, opts):
    """``WhittedParams`` from the scene settings and options ``shadow_rays`` (default 4) and
    ``min_weight`` (default 1e-3); ``max_depth`` as in the path tracers, -1 meaning 16."""
    check_opts(opts, ("shadow_rays", "min_weight"), "whitted")
    settings = getattr(frozen, "settings", None) or {}
    max_depth = opts.get("max_depth")
    if max_depth is None:
        max_depth = settings.get("max_depth", -1)
    try:
        max_depth = int(max_depth)
    except (TypeError, ValueError):
        raise ValueError(f"whitted: max_depth must be an integer, got {max_depth!r}") from None
    if max_depth < -1 or max_depth == 0:
        raise ValueError(f"whitted: max_depth must be -1 (= {WHITTED_UNLIMITED_DEPTH}) or >= 1, got {max_depth}")
    if max_depth == -1:
        max_depth = WHITTED_UNLIMITED_DEPTH
    shadow_rays = opts.get("shadow_rays")
    shadow_rays = 4 if shadow_rays is None else shadow_rays
    if isinstance(shadow_rays, bool) or not isinstance(shadow_rays, (int, np.integer)) or shadow_rays < 1:
        raise ValueError(f"whitted: shadow_rays must be a positive integer, got {shadow_rays!r}")
    min_weight = opts.get("min_weight")
    min_weight = 1e-3 if min_weight is None else min_weight
    try:
        min_weight = float(min_weight)
    except (TypeError, ValueError):
        raise ValueError(f"whitted: min_weight must be a number, got {min_weight!r}") from None
    if not 0.0 <= min_weight < 1.0:
        raise ValueError(f"whitted: min_weight must be in [0, 1), got {min_weight}")
    n_rows = int(np.count_nonzero(np.asarray(frozen.arrays.em_pmf) > 0.0))
    per_light = 1 if n_rows <= PER_LIGHT_MAX_ROWS else 0
    return WhittedParams(max_depth, int(shadow_rays), min_weight, per_light)


register(Integrator("whitted", whitted_pass, make_whitted_params, unbiased=False,
                    description="Whitted ray tracing: direct light with (soft) shadows + mirror/glass "
                                "reflection and refraction, no indirect diffuse (Lecture §3)"))
