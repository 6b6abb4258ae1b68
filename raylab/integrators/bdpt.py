"""Bidirectional path tracing, and the lecture's "PT + LT" (lecture §12).

``bdpt``
    Per pixel and iteration, a camera sub-path and a light sub-path (:mod:`.subpath`), and every
    way of joining them: strategy (s, t) uses s light and t camera vertices — s = 0 a camera
    path that hits an emitter, s = 1 a shadow ray to a sampled light point (next-event
    estimation), t = 1 a light vertex connected to the eye and splatted to the pixel it projects
    to (light tracing), s, t ≥ 2 a connection of two surface vertices. The strategies that can
    produce a path of k segments are combined with the power heuristic β = 2
    [Veach & Guibas 1995] computed from the densities stored on the vertices
    [pbrt-v4 ``MISWeight``; Veach 1997 §10.2]. Delta lights (point, spot, directional) and delta
    BSDF lobes (mirror, glass) are handled by leaving out the strategies that would have to
    connect at a delta vertex. ``max_depth`` is Mitsuba's: at most that many segments.
    ``light_fraction`` < 1 traces a light sub-path for that fraction of the camera samples
    only (drawn per sample), with the strategies' expected counts in the weights (Veach's
    multi-sample model): more camera samples per second where only camera strategies work.
    The default is ``DEFAULT_LIGHT_FRACTION`` (a quarter, the most efficient on cbox and
    veach_mis), ``CAUSTIC_LIGHT_FRACTION`` (a half) in a scene with delta lobes, whose caustics
    need the light sub-paths; ``light_fraction=1`` is Veach's one light sub-path per camera
    sample. ``delta_samples`` (``DEFAULT_DELTA_SAMPLES``) gives the pixels whose primary ray
    meets a delta-only surface (the floor seen through glass) that many camera samples per
    iteration: there only s = 0 reaches the caustic, and a BDPT sample is a path tracer's.
``pt-lt``
    The same estimator restricted to the strategies s ≤ 1 (a path tracer with next-event
    estimation: s = 0 and s = 1 for every t) and t = 1 (a light tracer), MIS-weighted among
    themselves — the lecture's "PT + LT" row, which renders caustics seen directly (LT's strength)
    and everything a path tracer renders.

Where they fail: BDPT renders caustics seen directly well (t = 1, s = 1 … k), but a caustic
seen through a mirror or glass (specular–diffuse–specular paths, a pool's floor seen through its
water) is found only by unidirectional sampling and stays noisy; that is the photon map's job
(§14). ``lectures/12_light_tracing_bdpt.py`` shows both.

Determinism (§17): the pixels of an iteration are cut into chunks of ``CHUNK_PIXELS`` in tile
order; the threads take chunks one by one from a shared counter (:func:`raylab._jit.parallel_blocks`),
and each chunk writes its pixels' camera-side values into the film's frame (each pixel owned by
one chunk) and records its splats; the records are added in chunk order afterwards
(:mod:`raylab.film`). Scratch vertex arrays are per thread (a row handed out once per iteration)
and never affect a result. The image is bit-identical for a seed at any thread count.

References
----------
.. [1] E. Veach, *Robust Monte Carlo Methods for Light Transport Simulation*, PhD thesis,
       Stanford, 1997, ch. 10.
.. [2] E. Lafortune, Y. Willems, "Bi-directional path tracing", Compugraphics 1993.
.. [3] M. Pharr, W. Jakob, G. Humphreys, *Physically Based Rendering*, 4th ed., §13.3.
"""
import math
from typing import NamedTuple

import numba
import numpy as np

from raylab._jit import njit, parallel_blocks, take_block
from raylab.accel.bvh import intersect, occluded
from raylab.camera import camera_pdf_dir, generate_ray, sample_camera_connection
from raylab.core.intrinsics import fetch_add
from raylab.core.vec import dot, madd, max_comp, mul, neg, normalize, sub
from raylab.film import SplatBuffer, add_splat_records, push_splat
from raylab.geometry.offset import offset_ray_origin, segment_tmax
from raylab.integrators import registry
from raylab.integrators.common import camera_sample, check_opts, resolve_depths
from raylab.integrators.subpath import (BETA, DELTA, EM, MAT, MIS_Q0, MIS_Q1, MIS_S, NG, NI, NF, NS, P, PDF_FWD,
                                        PDF_REV, PRIM, TYPE, V_CAMERA, MODE_IMPORTANCE, MODE_RADIANCE, V_ENV, V_SURFACE,
                                        WO, convert_density, get3, light_at_infinity, light_first_hit, light_start, set3,
                                        subpath_capacity, vertex_on_surface, walk_inline)
from raylab.lights.sample import (SHADOW_EPS, emission_pdf, emitted, emitter_is_delta_dir, emitter_is_delta_pos,
                                 env_radiance, light_pdf_w, sample_light, shadow_ray_tmax)
from raylab.materials.bsdf import bsdf_eval_pdf, mat_is_delta
from raylab.sampling.sampler import sample_1d_at, sample_2d_at, sample_prefix
from raylab.sampling.streams import (CAMERA_DIM0, DIMS_PER_BOUNCE, EMISSION_DIMS, LIGHT_CHOICE_DIM, LIGHT_DIM0,
                                     LIGHT_DIMS_PER_BOUNCE)
from raylab.scene.arrays import EM_AREA_SPHERE, EM_AREA_TRI, LOBE_DELTA, LOBE_NONDELTA

CHUNK_PIXELS = 256         # one 16×16 tile of the pixel order: the unit of work and of splat order
DEFAULT_LIGHT_FRACTION = 0.25
"""``light_fraction`` of ``bdpt`` and ``pt-lt`` unless given, in a scene without delta BSDF lobes:
a light sub-path for a quarter of the camera samples. Measured at equal time against pt-mis in
the same run (``benchmarks/bench_caustic_regions.py --scene S --time 8``, efficiency
1/(relMSE·t)): cbox 0.46× at 1 against 0.63× at 0.25 (0.65× at 0.1); veach_mis 0.45× against
0.65× (0.54× at 0.5). ``light_fraction=1`` is Veach's and pbrt's estimator, one light sub-path
per camera sample: the same image in expectation."""
CAUSTIC_LIGHT_FRACTION = 0.5
"""``light_fraction`` unless given in a scene with a delta lobe (mirror, glass, a coating): the
caustic paths L S⁺ D … it makes are sampled well only by the strategies that use a light
sub-path, so more of them pay. Measured on caustic.xml with ``delta_samples`` 4 (4 s, 3 seeds,
pt-mis in the same run): 4.18× pt-mis at 0.25, 4.80× at 0.4, 4.94× at 0.55, 5.02× at 0.7; at
20 s relMSE 9.3e-4 at 0.25 against 8.0–8.4e-4 at 0.4–0.7, the error outside the glass ball down
by a quarter. Before ``delta_samples``, when the floor seen through the ball held most of the
error, a quarter was best there too (59.0 against 55.8 at 0.4 and 44.5 at 0.6)."""
DEFAULT_DELTA_SAMPLES = 4
"""``delta_samples`` of ``bdpt`` and ``pt-lt`` unless given (:func:`delta_pixel_samples`). Measured
on caustic.xml at a light fraction of a quarter (``benchmarks/bench_caustic_regions.py --time
20``, efficiency against pt-mis in the same run, two runs): 3.70× / 4.09× at 1, 4.31× at 2,
4.07× / 5.03× at 3, 4.51× / 4.84× / 5.20× at 4, 5.08× at 6, 4.08× at 8. The error seen through
the glass ball fell from 57 % of the image's to 27 % at 4. A scene without a delta-only
material is unchanged by it, bit for bit."""
STRATEGIES_ALL = 0
STRATEGIES_PT_LT = 1       # s ≤ 1 or t ≤ 1


class BDPTParams(NamedTuple):
    """Parameters of the bidirectional kernels (plain numbers, one compiled kernel for all).

    max_depth : int        segments per path, -1 unlimited (Mitsuba's convention)
    rr_depth : int         Russian roulette from this many bounces on
    strategies : int       ``STRATEGIES_ALL`` (bdpt) or ``STRATEGIES_PT_LT`` (pt-lt)
    n_light : int          light sub-path slots per iteration (one per pixel)
    cam_scale : float      W·H / (n_light · light_fraction): the camera's direction density per
                           pixel, relative to the light paths' expected count, as the MIS
                           weights need it [Veach97 §10.3.4]
    has_env : int          the scene has an environment light (camera rays that escape count)
    cap_c, cap_l : int     vertex capacity of the camera and light sub-paths
    pyramid : int          record the (s, t) strategy images of paths up to this many segments (0: none)
    mis : int              1: power-heuristic weights; 0: every strategy weighted 1, so that each
                           (s, t) image is a complete estimate of the paths of its length (for the
                           pyramid of lecture 12; the image then counts each path k + 1 times)
    light_fraction : float the probability that a camera sample traces a light sub-path (1: every
                           one). Below 1 the strategies that need it — s ≥ 2, and t = 1 — are
                           sampled that often: their counts enter the MIS weights (Veach's
                           multi-sample model, the power heuristic on n_i·p_i) and the s, t ≥ 2
                           contributions are divided by it, so the estimate stays unbiased while
                           the camera-side strategies get more samples per second (the floor
                           seen through glass in ``caustic.xml``, benchmarks/bench_caustic_regions.py)
    delta_samples : int    camera samples per iteration in the pixels whose primary ray meets
                           delta lobes only (:func:`delta_pixel_samples`)
    """
    max_depth: int
    rr_depth: int
    strategies: int
    n_light: int
    cam_scale: float
    has_env: int
    cap_c: int
    cap_l: int
    pyramid: int
    mis: int
    light_fraction: float = 1.0
    delta_samples: int = 1


@njit
def strategy_index(s, t):
    """Row of strategy (s, t) in the pyramid of per-strategy images: paths of k = s + t − 1
    segments take rows (k − 1)(k + 2)/2 + s, s = 0 … k."""
    k = s + t - 1
    return (k - 1) * (k + 2) // 2 + s


def n_strategies(max_segments):
    """Rows of the pyramid for paths of 1 … ``max_segments`` segments."""
    return max_segments * (max_segments + 3) // 2


@njit(inline="always")
def _allowed(strategies, s, t):
    return strategies == STRATEGIES_ALL or s <= 1 or t <= 1


@njit(inline="always")
def _mult_at(mult, pixel):
    """Camera samples per iteration of ``pixel`` (``mult`` of one entry: the same for every pixel)."""
    return mult[pixel] if mult.shape[0] > 1 else mult[0]


@njit(inline="always")
def _remap0(x):
    return x if x != 0.0 else 1.0


# ---------------------------------------------------------------------------------------------
# MIS weight [pbrt-v4 MISWeight, power heuristic]
# ---------------------------------------------------------------------------------------------

@njit(_nrt=False)
def mis_prefixes(vf, vi, n):
    """Running products and sums of a sub-path's density ratios r_l = p_rev,l / p_fwd,l (zeros
    remapped to 1, as in pbrt), stored on its vertices for :func:`mis_weight`:

    ``MIS_Q0`` Π_{l=0..j} r_l², ``MIS_Q1`` Π_{l=1..j} r_l², ``MIS_S`` Σ_{i=2..j} c_i Π_{l=i..j} r_l²,
    with c_i = 1 where neither vertex i nor i − 1 is a delta vertex (strategy i may connect).

    The ratios of the vertices a connection leaves unchanged are then summed once per sub-path
    rather than once per connection: SmallVCM's recursive MIS quantities [Georgiev et al. 2012,
    "Implementing vertex connection and merging"], as prefixes over the stored vertices. Call it
    after the walk, when every reverse density but the last vertex's is final."""
    q0 = 1.0
    q1 = 1.0
    sm = 0.0
    for j in range(n):
        r = _remap0(vf[j, PDF_REV]) / _remap0(vf[j, PDF_FWD])
        r2 = r * r
        q0 *= r2
        if j >= 1:
            q1 *= r2
        if j >= 2:
            sm = r2 * (sm + (1.0 if vi[j, DELTA] == 0 and vi[j - 1, DELTA] == 0 else 0.0))
        vf[j, MIS_Q0] = q0
        vf[j, MIS_Q1] = q1
        vf[j, MIS_S] = sm


@njit(_nrt=False)
def mis_weight(cv, ci, t, lv, li, s, pt_rev, ptm_rev, qs_fwd, qs_rev, qsm_rev, light_delta, strategies, rho):
    """Power-heuristic weight of strategy (s, t) for the path its connection makes.

    Parameters
    ----------
    cv, ci, t : camera sub-path and the number of its vertices used (pt = vertex t − 1)
    lv, li, s : light sub-path and the number of its vertices used (qs = vertex s − 1); both with
        their :func:`mis_prefixes`
    pt_rev, ptm_rev : reverse densities of pt and of the camera vertex before it, as the light
        side of this connection would produce them
    qs_fwd : forward density of qs (for s = 1: that of the light point the shadow ray sampled)
    qs_rev, qsm_rev : reverse densities of qs and of the light vertex before it, as the camera
        side would produce them
    light_delta : the light is a delta light (no strategy may hit it)
    strategies : which strategies take part (``STRATEGIES_ALL`` or ``STRATEGIES_PT_LT``)
    rho : ``light_fraction``, the expected count of the strategies s, t ≥ 2 per camera sample
        (that of t = 1 is in the camera density, ``cam_scale``; s ≤ 1 have count 1)

    Notes
    -----
    w_{s,t} = 1 / Σ_{s'} (n_{s'} p_{s'} / n_s p_s)² [Veach97 eq. 10.9, with the counts n of the
    multi-sample model]. Moving the connection one vertex towards the camera multiplies the
    density ratio by p_rev/p_fwd of the vertex that changes sides (pbrt-v4 ``MISWeight``). The two
    vertices next to the connection on each side get their reverse densities from the
    connection; the ratios of all the others are the sub-paths' prefixes, and every strategy
    beyond them has the same count (ρ, or 1 for s' ≤ 1 and t' = 1), so the sum is O(1). A strategy
    is left out when it would connect at a delta vertex (its density is a delta). pt and qs count
    as non-delta (they are the connection). ``tests/integrators/test_light_transport.py`` holds
    it to the vertex-by-vertex sum.
    """
    if s + t == 2:
        return 1.0
    inv_n = 1.0 / _count(s, t, rho)
    total = 0.0
    # ---- camera side: strategies (s + t − i, i), i = t − 1 … 1 ----
    if t >= 2:
        a = _remap0(pt_rev) / _remap0(cv[t - 1, PDF_FWD])
        a2 = a * a
        if ci[t - 2, DELTA] == 0 and _allowed(strategies, s + 1, t - 1):
            r = _count(s + 1, t - 1, rho) * inv_n
            total += a2 * r * r
        if t >= 3:
            b = _remap0(ptm_rev) / _remap0(cv[t - 2, PDF_FWD])
            b2 = a2 * b * b
            if ci[t - 2, DELTA] == 0 and ci[t - 3, DELTA] == 0 and _allowed(strategies, s + 2, t - 2):
                r = _count(s + 2, t - 2, rho) * inv_n
                total += b2 * r * r
            if t >= 4:
                # i = t − 3 … 2: count ρ, joins of two sub-path vertices (not in PT + LT)
                if strategies == STRATEGIES_ALL:
                    r = rho * inv_n
                    total += b2 * cv[t - 3, MIS_S] * r * r
                # i = 1: the light tracer's strategy, count 1
                if ci[1, DELTA] == 0:
                    total += b2 * cv[t - 3, MIS_Q1] * inv_n * inv_n
    # ---- light side: strategies (i, s + t − i), i = s − 1 … 0 ----
    if s >= 1:
        a = _remap0(qs_rev) / _remap0(qs_fwd)
        a2 = a * a
        before = li[s - 2, DELTA] != 0 if s >= 2 else light_delta
        if not before and _allowed(strategies, s - 1, t + 1):
            r = _count(s - 1, t + 1, rho) * inv_n
            total += a2 * r * r
        if s >= 2:
            b = _remap0(qsm_rev) / _remap0(lv[s - 2, PDF_FWD])
            b2 = a2 * b * b
            before = li[s - 3, DELTA] != 0 if s >= 3 else light_delta
            if li[s - 2, DELTA] == 0 and not before and _allowed(strategies, s - 2, t + 2):
                r = _count(s - 2, t + 2, rho) * inv_n
                total += b2 * r * r
            if s >= 3:
                # i = s − 3 … 2: count ρ (not in PT + LT); i = 1 and i = 0: count 1
                if strategies == STRATEGIES_ALL:
                    r = rho * inv_n
                    total += b2 * lv[s - 3, MIS_S] * r * r
                if s >= 4 and li[1, DELTA] == 0 and li[0, DELTA] == 0:
                    total += b2 * lv[s - 3, MIS_Q1] * inv_n * inv_n
                if li[0, DELTA] == 0 and not light_delta:
                    total += b2 * lv[s - 3, MIS_Q0] * inv_n * inv_n
    return 1.0 / (1.0 + total)


@njit(inline="always")
def _count(s, t, rho):
    """Expected count per camera sample of strategy (s, t) among those ``mis_weight`` compares:
    ``rho`` for a join of two sub-path vertices (s, t ≥ 2), 1 otherwise (t = 1's count is in
    ``cam_scale``). At ``rho`` = 1 every ratio is exactly 1.0: the weights are unchanged bit for bit."""
    return rho if s >= 2 and t >= 2 else 1.0


# ---------------------------------------------------------------------------------------------
# light-side densities
# ---------------------------------------------------------------------------------------------

@njit(_nrt=False)
def emitter_normal(scene, e, x, wi):
    """Normal of emitter ``e`` at the light point ``x`` reached along ``wi`` (from the receiver);
    −wi for lights without a surface (so that |cos| = 1)."""
    t = scene.em_type[e]
    if t == EM_AREA_TRI:
        k = scene.em_prim[e]
        return (scene.tri_ng[k, 0], scene.tri_ng[k, 1], scene.tri_ng[k, 2])
    if t == EM_AREA_SPHERE:
        k = scene.em_prim[e] - scene.tri_p0.shape[0]
        n = normalize(sub(x, (scene.sph_c[k, 0], scene.sph_c[k, 1], scene.sph_c[k, 2])))
        return neg(n) if scene.sph_flip[k] != 0 else n
    return neg(wi)


@njit(_nrt=False)
def nee_pdf_area(scene, e, x_ref, x, n):
    """Density with which next-event estimation from ``x_ref`` picks the light point ``x`` of
    emitter ``e``, per unit area at ``x`` (per solid angle for a light at infinity; the
    selection probability for delta lights). Equals the emission density for triangles; for a
    sphere seen from outside it is the cone sampling's [pbrt-v3 §14.2.2], which is why BDPT's
    s = 1 strategy needs it separately (module :func:`bdpt_sample`)."""
    if emitter_is_delta_pos(scene, e) or emitter_is_delta_dir(scene, e):
        return scene.em_pmf[e]
    d = sub(x, x_ref)
    d2 = dot(d, d)
    if not d2 > 0.0:
        return 0.0
    w = mul(d, 1.0 / math.sqrt(d2))
    pw = light_pdf_w(scene, e, x_ref, x, n, w)
    if light_at_infinity(scene, e):
        return pw
    return pw * abs(dot(n, w)) / d2


@njit(_nrt=False)
def _planar_pdf(scene, e):
    """Density per unit area of the disk a light at infinity starts its paths on (no pmf)."""
    pmf = scene.em_pmf[e]
    if not pmf > 0.0:
        return 0.0
    pa, pw = emission_pdf(scene, e, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, 0.0, 1.0))
    return pa / pmf


# ---------------------------------------------------------------------------------------------
# one sample: both sub-paths and every connection
# ---------------------------------------------------------------------------------------------

@njit(inline="always")
def bdpt_sample(scene, cam, smp, prm, mult, pixel, stream, index, o, d, cv, ci, lv, li, rec_pix, rec_rgb, base, k,
                cap, strat):
    """Sample ``index`` of ``stream`` through pixel ``pixel``, with camera ray (``o``, ``d``): the
    camera-side estimate, the light-tracing splats.

    ``stream`` is the sampler's (the pixel itself in ``bdpt``; a chain's row in ``pssmlt``, whose
    camera ray comes from a film-wide position). ``mult`` holds the camera samples per iteration
    of every pixel (:func:`delta_pixel_samples`; one entry: 1 for all): pixel p's sample traces a
    light sub-path with probability ``light_fraction``/mult[p], so every pixel starts the same
    number of light sub-paths, and the MIS counts of p's strategies are relative to its mult[p]
    camera samples (what goes to ``strat`` is divided by it). Returns (r, g, b, k, rays,
    truncated): the pixel's own contribution (strategies t ≥ 2), the new record count of the chunk, the rays
    traced, 1 if a sub-path hit its vertex capacity. With ``prm.pyramid`` > 0 every strategy's
    contribution also goes to ``strat`` (t ≥ 2, this pixel) or to the records with the
    strategy's row encoded (t = 1).
    """
    n_pix = cam.width * cam.height
    md = prm.max_depth
    # ---- the two sub-paths [Veach97 §10.2]: side 0 the light's (traced with probability
    # light_fraction), side 1 the camera's, through one inlined copy of the walk. As a call the
    # walk receives the scene by value (~300 machine words copied per sub-path); a second
    # inlined copy made bdpt's kernel a single 60 s compile unit ----
    pre = sample_prefix(smp, stream, index)     # the counters' hash, once per sample (sample_1d_at)
    nl, nc, rays, trunc = 0, 0, 0, 0
    # np.int64: not a literal, or the sampler would compile once more for it
    n_cam = _mult_at(mult, pixel)     # not m: that is the material index below
    rho = prm.light_fraction / n_cam     # this sample's probability of a light sub-path (count of s, t ≥ 2)
    trace_light = rho >= 1.0 or sample_1d_at(smp, pre, stream, index, np.int64(LIGHT_CHOICE_DIM)) < rho
    w_em, pdf_em = (0.0, 0.0, 1.0), 0.0
    for side in range(2):
        if side == 0:
            if not trace_light:
                continue
            ok, o_w, d_w, beta_w, pdf_w, pdf_em = light_start(scene, smp, pre, stream, index, np.int64(LIGHT_DIM0),
                                                              lv, li)
            if not ok:
                continue
            w_em = d_w
            vf, vi = lv, li
            dim0, dpv, lobe, n_max = np.int64(LIGHT_DIM0 + EMISSION_DIMS), np.int64(LIGHT_DIMS_PER_BOUNCE), \
                np.int64(0), prm.cap_l
            mode, env, rr_scale = np.int64(MODE_IMPORTANCE), False, max_comp(beta_w)
        else:
            set3(cv, 0, P, (cam.origin[0], cam.origin[1], cam.origin[2]))
            f_ = (cam.forward[0], cam.forward[1], cam.forward[2])
            set3(cv, 0, NG, f_)
            set3(cv, 0, NS, f_)
            set3(cv, 0, WO, f_)
            set3(cv, 0, BETA, (1.0, 1.0, 1.0))
            cv[0, PDF_FWD] = 1.0
            cv[0, PDF_REV] = 0.0
            ci[0, TYPE] = V_CAMERA
            ci[0, MAT] = -1
            ci[0, EM] = -1
            ci[0, DELTA] = 0
            ci[0, PRIM] = -1
            o_w, d_w, beta_w = o, d, (1.0, 1.0, 1.0)
            pdf_w = camera_pdf_dir(cam, d) * (prm.cam_scale * n_cam)
            vf, vi = cv, ci
            dim0, dpv, lobe, n_max = np.int64(CAMERA_DIM0), np.int64(DIMS_PER_BOUNCE), np.int64(3), prm.cap_c
            mode, env, rr_scale = np.int64(MODE_RADIANCE), prm.has_env != 0, 1.0
        n, r_, tr_ = walk_inline(scene, smp, stream, index, dim0, dpv, lobe, o_w, d_w, beta_w, pdf_w, vf, vi,
                                 np.int64(1), n_max, mode, prm.rr_depth, env, rr_scale)
        rays += r_
        trunc = max(trunc, tr_)
        if side == 0:
            nl = n
            light_first_hit(scene, lv, li, nl, w_em, pdf_em)
        else:
            nc = n

    light_delta = False
    if nl >= 1:
        e0 = li[0, EM]
        light_delta = emitter_is_delta_pos(scene, e0) or emitter_is_delta_dir(scene, e0)
        # s = 1 samples the light point by next-event estimation, not by emission: give vertex 0
        # that density and fold the difference into vertex 1, so the product of the light
        # sub-path's densities (strategies s ≥ 2) is unchanged
        if nl >= 2 and scene.em_type[e0] == EM_AREA_SPHERE:
            pa = lv[0, PDF_FWD]
            pn = nee_pdf_area(scene, e0, get3(lv, 1, P), get3(lv, 0, P), get3(lv, 0, NG))
            if pn > 0.0 and pa > 0.0:
                lv[0, PDF_FWD] = pn
                lv[1, PDF_FWD] *= pa / pn
        if prm.mis:
            mis_prefixes(lv, li, nl)
    if prm.mis:
        mis_prefixes(cv, ci, nc)

    L = (0.0, 0.0, 0.0)
    for t in range(2, nc + 1):
        pt = t - 1
        ptype = ci[pt, TYPE]
        p = get3(cv, pt, P)
        ng = get3(cv, pt, NG)
        ns = get3(cv, pt, NS)
        wo = get3(cv, pt, WO)
        beta = get3(cv, pt, BETA)
        m = ci[pt, MAT]
        connectible = ptype == V_SURFACE and not mat_is_delta(scene, m)
        # s = 1 samples a light point of its own (next-event estimation): it takes part whether
        # or not this camera sample traced a light sub-path (light_fraction, a failed emission)
        for s in range(0, max(nl, 1) + 1):
            if md >= 0 and s + t - 1 > md:
                break
            if not _allowed(prm.strategies, s, t):
                continue
            c = (0.0, 0.0, 0.0)
            if s == 0:
                # ---- s = 0: the camera path found an emitter [Veach97 §10.2] ----
                e = ci[pt, EM]
                if e < 0:
                    continue
                pm = get3(cv, pt - 1, P)
                if ptype == V_ENV:
                    Le = env_radiance(scene, neg(wo))
                    pt_rev = light_pdf_w(scene, e, pm, pm, wo, neg(wo))
                    ptm_rev = _planar_pdf(scene, e)
                    if vertex_on_surface(scene, ci, pt - 1):
                        ptm_rev *= abs(dot(get3(cv, pt - 1, NG), wo))
                else:
                    Le = emitted(scene, e, p, ng, wo)
                    pn = nee_pdf_area(scene, e, pm, p, ng)
                    pa, pw = emission_pdf(scene, e, p, ng, wo)
                    pt_rev = pn
                    ptm_rev = convert_density(scene, pw, p, cv, ci, pt - 1) * (pa / pn if pn > 0.0 else 0.0)
                if Le[0] == 0.0 and Le[1] == 0.0 and Le[2] == 0.0:
                    continue
                w = mis_weight(cv, ci, t, lv, li, s, pt_rev, ptm_rev, 0.0, 0.0, 0.0, bool(0),
                               prm.strategies, rho) if prm.mis else 1.0
                c = (beta[0] * Le[0] * w, beta[1] * Le[1] * w, beta[2] * Le[2] * w)
            elif s == 1:
                # ---- s = 1: a shadow ray to a sampled light point (next-event estimation) ----
                if not connectible:
                    continue
                dim = CAMERA_DIM0 + DIMS_PER_BOUNCE * (t - 2)
                u_sel = sample_1d_at(smp, pre, stream, index, dim)
                u1, u2 = sample_2d_at(smp, pre, stream, index, dim + 1)
                ok, e, wi, dist, Le, pdf_l, l_delta = sample_light(scene, p, u_sel, u1, u2)
                if not ok or not pdf_l > 0.0:
                    continue
                # f and both densities at pt from one shading frame (the densities for the weights)
                f, pdf_rev_bsdf, pdf_back = bsdf_eval_pdf(scene, m, wo, wi, ng, ns, np.int64(0))
                if f[0] == 0.0 and f[1] == 0.0 and f[2] == 0.0:
                    continue
                rays += 1
                o = offset_ray_origin(p, ng, wi)
                if occluded(scene, o, wi, 0.0, shadow_ray_tmax(scene, e, o, p, wi, dist)):
                    continue
                inf = light_at_infinity(scene, e)
                x = p if inf else madd(p, wi, dist)
                nlt = emitter_normal(scene, e, x, wi)
                if l_delta:
                    qs_fwd = pdf_l
                    qs_rev = 0.0
                elif inf:
                    qs_fwd = pdf_l
                    qs_rev = pdf_rev_bsdf
                else:
                    g = abs(dot(nlt, wi)) / (dist * dist)
                    qs_fwd = pdf_l * g
                    qs_rev = pdf_rev_bsdf * g
                # densities of pt and the vertex before it as the light's emission would produce them;
                # strategy (2, t − 1) samples the light point by emission (pdf_a), not by NEE (qs_fwd):
                # the ratio pdf_a/qs_fwd goes with pt (1 except for spheres, see bdpt_sample)
                if inf:
                    pt_rev = _planar_pdf(scene, e) * abs(dot(ng, wi))
                else:
                    pa, pw = emission_pdf(scene, e, x, nlt, neg(wi))
                    pt_rev = pw * abs(dot(ng, wi)) / (dist * dist)
                    if not l_delta and qs_fwd > 0.0:
                        pt_rev *= pa / qs_fwd
                ptm_rev = 0.0
                if t >= 3:
                    ptm_rev = convert_density(scene, pdf_back, p, cv, ci, pt - 1)
                w = mis_weight(cv, ci, t, lv, li, s, pt_rev, ptm_rev, qs_fwd, qs_rev, 0.0, l_delta,
                               prm.strategies, rho) if prm.mis else 1.0
                k_ = w / pdf_l
                c = (beta[0] * f[0] * Le[0] * k_, beta[1] * f[1] * Le[1] * k_, beta[2] * f[2] * Le[2] * k_)
            else:
                # ---- s, t ≥ 2: join a light vertex and a camera vertex ----
                qs = s - 1
                if not connectible or li[qs, TYPE] != V_SURFACE:
                    continue
                mq = li[qs, MAT]
                if mat_is_delta(scene, mq):
                    continue
                q = get3(lv, qs, P)
                dv = sub(q, p)
                d2 = dot(dv, dv)
                if not d2 > 0.0:
                    continue
                dist = math.sqrt(d2)
                w_ = mul(dv, 1.0 / dist)
                ngq = get3(lv, qs, NG)
                nsq = get3(lv, qs, NS)
                woq = get3(lv, qs, WO)
                fc, pc_fwd, pc_rev = bsdf_eval_pdf(scene, m, wo, w_, ng, ns, np.int64(0))
                if fc[0] == 0.0 and fc[1] == 0.0 and fc[2] == 0.0:
                    continue
                fl, pl_fwd, pl_rev = bsdf_eval_pdf(scene, mq, woq, neg(w_), ngq, nsq, np.int64(1))
                if fl[0] == 0.0 and fl[1] == 0.0 and fl[2] == 0.0:
                    continue
                rays += 1
                o = offset_ray_origin(p, ng, w_)
                if occluded(scene, o, w_, 0.0, segment_tmax(o, q, ngq, w_, dist, SHADOW_EPS)):
                    continue
                bq = get3(lv, qs, BETA)
                pt_rev = convert_density(scene, pl_fwd, q, cv, ci, pt)
                ptm_rev = 0.0
                if t >= 3:
                    ptm_rev = convert_density(scene, pc_rev, p, cv, ci, pt - 1)
                qs_rev = convert_density(scene, pc_fwd, p, lv, li, qs)
                qsm_rev = convert_density(scene, pl_rev, q, lv, li, qs - 1)
                w = mis_weight(cv, ci, t, lv, li, s, pt_rev, ptm_rev, lv[qs, PDF_FWD], qs_rev, qsm_rev,
                               light_delta, prm.strategies, rho) if prm.mis else 1.0
                k_ = w / (d2 * rho)      # sampled with probability rho
                c = (beta[0] * fc[0] * fl[0] * bq[0] * k_, beta[1] * fc[1] * fl[1] * bq[1] * k_,
                     beta[2] * fc[2] * fl[2] * bq[2] * k_)
            L = (L[0] + c[0], L[1] + c[1], L[2] + c[2])
            if prm.pyramid > 0 and s + t - 1 <= prm.pyramid:
                row = strategy_index(s, t)
                strat[row, pixel, 0] += c[0] / n_cam
                strat[row, pixel, 1] += c[1] / n_cam
                strat[row, pixel, 2] += c[2] / n_cam

    # ---- t = 1: light vertices seen by the camera, splatted (light tracing) ----
    for s in range(2, nl + 1):
        if md >= 0 and s > md:
            break
        if not _allowed(prm.strategies, s, 1):
            continue
        qs = s - 1
        if li[qs, TYPE] != V_SURFACE:
            continue
        mq = li[qs, MAT]
        if mat_is_delta(scene, mq):
            continue
        ok, k_pix, c, r_ = _connect_to_camera(scene, cam, lv, li, qs, prm.n_light * prm.light_fraction)
        rays += r_
        if not ok:
            continue
        ngq = get3(lv, qs, NG)
        wi = c[3]
        # the counts of the pixel the vertex is seen in, whose camera samples this path competes with
        m_q = _mult_at(mult, k_pix)
        pdf_cam = camera_pdf_dir(cam, neg(wi)) * (prm.cam_scale * m_q)
        qs_rev = pdf_cam * abs(dot(ngq, wi)) / (c[4] * c[4])
        qsm_rev = convert_density(scene, c[5], get3(lv, qs, P), lv, li, qs - 1)
        w = mis_weight(cv, ci, np.int64(1), lv, li, s, 0.0, 0.0, lv[qs, PDF_FWD], qs_rev, qsm_rev, light_delta,
                       prm.strategies, prm.light_fraction / m_q) if prm.mis else 1.0
        rgb = (c[0] * w, c[1] * w, c[2] * w)
        code = k_pix
        if prm.pyramid > 0 and s <= prm.pyramid:
            code += n_pix * (1 + strategy_index(s, 1))
        k = push_splat(rec_pix, rec_rgb, base, k, cap, code, rgb[0], rgb[1], rgb[2])
    return L[0], L[1], L[2], k, rays, trunc


@njit(inline="always")      # the scene by value otherwise (subpath.walk_inline)
def _connect_to_camera(scene, cam, lv, li, qs, n_light):
    """Light vertex ``qs`` (a non-delta surface vertex) seen by the eye: (ok, pixel,
    (r, g, b, wi, dist, pdf_rev), rays) with r, g, b = β·f·|cos|·W_e·cos_cam/d²/n_light [Veach97
    §10.2, light tracing] and pdf_rev the BSDF's density from the eye's direction back to the
    vertex before ``qs`` (for the MIS weight)."""
    zero = (0.0, 0.0, 0.0, (0.0, 0.0, 1.0), 0.0, 0.0)
    q = get3(lv, qs, P)
    ok, fx, fy, wi, dist, t_vis, imp = sample_camera_connection(cam, q)
    if not ok:
        return False, 0, zero, 0
    ng = get3(lv, qs, NG)
    f, _pdf, pdf_rev = bsdf_eval_pdf(scene, li[qs, MAT], get3(lv, qs, WO), wi, ng, get3(lv, qs, NS), np.int64(1))
    if f[0] == 0.0 and f[1] == 0.0 and f[2] == 0.0:
        return False, 0, zero, 0
    if occluded(scene, offset_ray_origin(q, ng, wi), wi, 0.0, t_vis * (1.0 - SHADOW_EPS)):
        return False, 0, zero, 1
    b = get3(lv, qs, BETA)
    k = imp / n_light
    pixel = min(int(fy), cam.height - 1) * cam.width + min(int(fx), cam.width - 1)
    return True, pixel, (b[0] * f[0] * k, b[1] * f[1] * k, b[2] * f[2] * k, wi, dist, pdf_rev), 1


# ---------------------------------------------------------------------------------------------
# the iteration: chunks of pixels in parallel, splats in chunk order
# ---------------------------------------------------------------------------------------------

@njit(_nrt=False)
def _bdpt_chunk(scene, cam, smp, prm, mult, order, lo, hi, index, frame, cvt, cit, lvt, lit, rec_pix, rec_rgb, base,
                cap, strat):
    """Pixels ``order[lo:hi]`` of one chunk; returns (records, rays, truncated sub-paths).

    Pixel p takes mult[p] camera samples in iteration ``index`` (sample indices index·mult[p] + j)
    and its frame value is their mean. The pixel loop lives here, with ``bdpt_sample`` inlined,
    rather than in the block loop: a call passes the scene by value (~370 machine words), so it
    is made once per chunk, not once per sample (see ``_pathcommon._block_samples``)."""
    k = 0
    rays = 0
    trunc = 0
    for j in range(lo, hi):
        pixel = order[j]
        m = _mult_at(mult, pixel)
        if prm.pyramid > 0:
            for row in range(strat.shape[0]):
                for ch in range(3):
                    strat[row, pixel, ch] = 0.0
        r, g, b = 0.0, 0.0, 0.0
        for i in range(m):
            idx = index * m + i
            o, d = camera_sample(cam, smp, pixel, idx)
            r_, g_, b_, k, ry, tr = bdpt_sample(scene, cam, smp, prm, mult, pixel, pixel, idx, o, d, cvt, cit, lvt,
                                                lit, rec_pix, rec_rgb, base, k, cap, strat)
            r += r_
            g += g_
            b += b_
            rays += ry
            trunc += tr
        frame[pixel, 0] = r / m     # assigned, not added: a re-run after a record overflow is exact
        frame[pixel, 1] = g / m
        frame[pixel, 2] = b / m
    return k, rays, trunc


@njit(_nrt=False)
def _bdpt_blocks(scene, cam, smp, prm, mult, order, index, frame, cv, ci, lv, li, rec_pix, rec_rgb, rec_base, cap,
                 counter, size, rec_count, rays_c, trunc_c, strat, worker):
    """One thread's share of an iteration (:func:`raylab._jit.parallel_blocks`): chunk after
    chunk from the shared ``counter``, with the scratch sub-paths of the row ``worker`` hands it."""
    w = fetch_add(worker, 0, 1)
    n = order.shape[0]
    lo, hi = take_block(counter, size, rec_count.shape[0])
    while lo < hi:
        for c in range(lo, hi):
            k, rays, trunc = _bdpt_chunk(scene, cam, smp, prm, mult, order, c * CHUNK_PIXELS,
                                         min(n, (c + 1) * CHUNK_PIXELS), index, frame, cv[w], ci[w], lv[w], li[w],
                                         rec_pix, rec_rgb, rec_base[c], cap, strat)
            rec_count[c] = k
            rays_c[c] = rays
            trunc_c[c] = trunc
        lo, hi = take_block(counter, size, rec_count.shape[0])


@njit
def _add_pyramid_records(strat_sum, strat_frame, rec_pix, rec_rgb, rec_base, rec_count, n_pix):
    """Splats of t = 1 strategies into their pyramid rows (chunk order), then the frame into the sums."""
    for c in range(rec_base.shape[0]):
        for k in range(rec_base[c], rec_base[c] + rec_count[c]):
            row = rec_pix[k] // n_pix - 1
            if row >= 0:
                p = rec_pix[k] - (row + 1) * n_pix
                for ch in range(3):
                    strat_frame[row, p, ch] += rec_rgb[k, ch]
    for row in range(strat_sum.shape[0]):
        for p in range(n_pix):
            for ch in range(3):
                v = strat_frame[row, p, ch]
                if math.isfinite(v):
                    strat_sum[row, p, ch] += v
                strat_frame[row, p, ch] = 0.0


@njit
def _decode_records(rec_pix, rec_base, rec_count, n_pix):
    for c in range(rec_base.shape[0]):
        for k in range(rec_base[c], rec_base[c] + rec_count[c]):
            rec_pix[k] = rec_pix[k] % n_pix


@njit(_nrt=False)
def _first_hits(scene, cam, prim):
    """``prim[p]``: the primitive the ray through pixel p's centre meets first (−1: none). One
    thread and ``intersect``, which bdpt's kernel has compiled already: a batch tracer here
    would add its own compile (15 s measured) to bdpt's cold start for a 30 ms job."""
    for p in range(prim.shape[0]):
        y = p // cam.width
        o, d = generate_ray(cam, p - y * cam.width + 0.5, y + 0.5)
        prim[p] = intersect(scene, o, d, 0.0, np.inf)[0]


def delta_pixel_mask(arrays, cam):
    """(W·H,) bool: the camera ray through the pixel centre first meets a surface with delta
    lobes only (:func:`_delta_only`: mirror, smooth glass)."""
    prim = np.empty(int(cam.width) * int(cam.height), dtype=np.int64)
    _first_hits(arrays, cam, prim)
    mask = np.zeros(prim.shape[0], bool)
    hit = prim >= 0
    mask[hit] = _delta_only(np.asarray(arrays.mat_lobes)[np.asarray(arrays.prim_mat)[prim[hit]]])
    return mask


def _delta_only(lobes):
    """A delta lobe and no other (a black material, with no lobe at all, is not one)."""
    return ((lobes & LOBE_NONDELTA) == 0) & ((lobes & LOBE_DELTA) != 0)


def delta_pixel_samples(arrays, cam, delta_samples):
    """Camera samples per iteration of every pixel: ``delta_samples`` where
    :func:`delta_pixel_mask` holds, 1 elsewhere; one entry (1) when that is every pixel's.

    Why. Seen through glass or in a mirror, a diffuse surface's caustic is reached by no
    strategy but s = 0 (every other one would connect at a delta vertex), and the light
    sub-paths help there no more than a path tracer's next-event estimation does; yet each
    sample costs a BDPT sample. There, more camera samples and proportionally fewer light
    sub-paths (``light_fraction``/mult per sample: the same light sub-paths per pixel as
    elsewhere) buy the most. Any fixed allocation keeps the estimate unbiased: a pixel's image
    is the mean of its samples, and the MIS weights take each pixel's counts (Veach's
    multi-sample model, :func:`mis_weight`). The pixels are chosen once, from the pixel centres'
    rays, before the first iteration: no result depends on the samples."""
    if delta_samples <= 1 or not np.any(_delta_only(np.asarray(arrays.mat_lobes))):
        return np.ones(1, dtype=np.int64)
    mult = np.where(delta_pixel_mask(arrays, cam), int(delta_samples), 1).astype(np.int64)
    return mult if np.any(mult > 1) else np.ones(1, dtype=np.int64)


class BDPTState:
    """Per-render state: per-thread scratch sub-paths, the order of pixels, each pixel's camera
    samples per iteration (``mult``), the splat records, the per-strategy image sums
    (``pyramid``) and the counts of truncated sub-paths."""

    def __init__(self, ctx):
        prm = ctx.params
        film = ctx.film
        from raylab.schedule import tile_order
        self.order = tile_order(film.width, film.height, 16)
        self.mult = delta_pixel_samples(ctx.arrays, ctx.cam, prm.delta_samples)
        nthreads = numba.config.NUMBA_NUM_THREADS
        self.cv = np.zeros((nthreads, prm.cap_c, NF))
        self.ci = np.zeros((nthreads, prm.cap_c, NI), dtype=np.int64)
        self.lv = np.zeros((nthreads, prm.cap_l, NF))
        self.li = np.zeros((nthreads, prm.cap_l, NI), dtype=np.int64)
        n_chunks = (self.order.shape[0] + CHUNK_PIXELS - 1) // CHUNK_PIXELS
        self.splats = SplatBuffer(n_chunks, CHUNK_PIXELS * 4)
        self.rays_c = np.zeros(n_chunks, dtype=np.int64)
        self.trunc_c = np.zeros(n_chunks, dtype=np.int64)
        rows = n_strategies(prm.pyramid) if prm.pyramid > 0 else 1
        shape = (rows, film.n_pixels, 3) if prm.pyramid > 0 else (1, 1, 3)
        self.strat_frame = np.zeros(shape)
        self.strat_sum = np.zeros(shape)
        self.truncated = 0


class BDPTMethod:
    """The iterative method behind ``bdpt`` and ``pt-lt`` (registry contract)."""

    def init_state(self, ctx):
        return BDPTState(ctx)

    def _run(self, ctx, st, order, index):
        film = ctx.film
        n_chunks = (order.shape[0] + CHUNK_PIXELS - 1) // CHUNK_PIXELS

        def kernel(rec_pix, rec_rgb, base, cap, count):
            parallel_blocks(_bdpt_blocks, n_chunks,
                            (ctx.arrays, ctx.cam, ctx.smp, ctx.params, st.mult, order, index, film.frame, st.cv,
                             st.ci, st.lv, st.li, rec_pix, rec_rgb, base[:n_chunks], cap),
                            (count[:n_chunks], st.rays_c[:n_chunks], st.trunc_c[:n_chunks], st.strat_frame,
                             np.zeros(1, dtype=np.int64)))

        with numba.parallel_chunksize(1):       # chunks are the unit of work: threads take them one by one
            rec_pix, rec_rgb, base, count = st.splats.run(kernel)
        n_pix = film.n_pixels
        if ctx.params.pyramid > 0:
            _add_pyramid_records(st.strat_sum, st.strat_frame, rec_pix, rec_rgb, base[:n_chunks], count[:n_chunks],
                                 n_pix)
            _decode_records(rec_pix, base[:n_chunks], count[:n_chunks], n_pix)
        add_splat_records(film.frame, film.frame_bad, rec_pix, rec_rgb, base[:n_chunks], count[:n_chunks])
        st.truncated += int(st.trunc_c[:n_chunks].sum())
        return int(st.rays_c[:n_chunks].sum())

    def warmup(self, ctx, st):
        self._run(ctx, st, st.order[:1].copy(), 0)
        st.strat_sum[:] = 0.0
        st.truncated = 0

    def iterate(self, ctx, st, i):
        return self._run(ctx, st, st.order, i)

    def finish(self, ctx, st):
        if st.truncated:
            import warnings
            warnings.warn(f"{ctx.integrator}: {st.truncated} sub-paths reached the vertex capacity and were cut "
                          f"(their longer paths are missing)", RuntimeWarning, stacklevel=3)
        return None

    def extras(self, ctx, st):
        """``{"truncated": sub-paths cut at the vertex capacity}``, and with the ``pyramid`` option
        ``"pyramid": {(s, t): (H, W, 3) image}`` (:meth:`pyramid`)."""
        out = {"truncated": st.truncated}
        if ctx.params.pyramid > 0:
            out["pyramid"] = self.pyramid(ctx, st, int(ctx.film.counts[0]))
        return out

    @staticmethod
    def pyramid(ctx, st, iterations):
        """The (s, t) strategy images: {(s, t): (H, W, 3) mean over ``iterations``}; they sum to
        the image of the paths up to ``pyramid`` segments."""
        out = {}
        K = ctx.params.pyramid
        for k in range(1, K + 1):
            for s in range(0, k + 1):
                t = k + 1 - s
                out[(s, t)] = (st.strat_sum[strategy_index(s, t)] / max(iterations, 1)).reshape(
                    ctx.film.height, ctx.film.width, 3)
        return out


def default_light_fraction(features):
    """``CAUSTIC_LIGHT_FRACTION`` in a scene with delta BSDF lobes (``features`` of
    :func:`~raylab.integrators.common.scene_features`), else ``DEFAULT_LIGHT_FRACTION``."""
    return CAUSTIC_LIGHT_FRACTION if features.get("has_delta_bsdfs", False) else DEFAULT_LIGHT_FRACTION


def make_bdpt_params(frozen, opts, strategies=STRATEGIES_ALL, name="bdpt"):
    """``BDPTParams`` from the scene settings and ``opts`` (``max_depth``, ``rr_depth``;
    ``pyramid``: record the (s, t) images of paths up to that many segments; ``mis``: False
    weights every strategy 1, for the lecture's unweighted pyramid; ``light_fraction``: the
    probability that a camera sample traces a light sub-path, default :func:`default_light_fraction`;
    ``delta_samples``: camera samples per iteration in pixels seen through delta lobes only,
    default ``DEFAULT_DELTA_SAMPLES``, :func:`delta_pixel_samples`)."""
    check_opts(opts, ("pyramid", "mis", "light_fraction", "delta_samples"), name)
    max_depth, rr_depth = resolve_depths(frozen, opts, name)
    pyramid = opts.get("pyramid", 0)
    mis = opts.get("mis", True)
    if not isinstance(mis, (bool, np.bool_)) and mis not in (0, 1):
        raise ValueError(f"{name}: mis must be true or false, got {mis!r}")
    if isinstance(pyramid, bool) or not isinstance(pyramid, (int, np.integer)) or not 0 <= int(pyramid) <= 8:
        raise ValueError(f"{name}: pyramid must be an integer between 0 and 8 segments, got {pyramid!r}")
    features = opts.get("features") or {}
    rho = opts.get("light_fraction", default_light_fraction(features))
    if isinstance(rho, bool) or not isinstance(rho, (int, float, np.integer, np.floating)) or not 0.0 < rho <= 1.0:
        raise ValueError(f"{name}: light_fraction must be a number in (0, 1], got {rho!r}")
    n_delta = opts.get("delta_samples", DEFAULT_DELTA_SAMPLES)
    if isinstance(n_delta, bool) or not isinstance(n_delta, (int, np.integer)) or not 1 <= int(n_delta) <= 64:
        raise ValueError(f"{name}: delta_samples must be an integer between 1 and 64, got {n_delta!r}")
    cam = frozen.camera
    n_pix = int(cam.width) * int(cam.height)
    return BDPTParams(int(max_depth), int(rr_depth), int(strategies), n_pix, 1.0 / float(rho),
                      1 if features.get("has_env", int(frozen.arrays.env_em) >= 0) else 0,
                      subpath_capacity(int(max_depth), True), subpath_capacity(int(max_depth), False), int(pyramid),
                      int(bool(mis)), float(rho), int(n_delta))


_METHOD = BDPTMethod()
_SPP_MEANS = (f"iterations: one camera sample per pixel each (delta_samples, default {DEFAULT_DELTA_SAMPLES}, where "
              f"the pixel sees delta lobes only), and per pixel a light sub-path with probability light_fraction "
              f"(default {DEFAULT_LIGHT_FRACTION:g}; {CAUSTIC_LIGHT_FRACTION:g} in scenes with delta lobes)")

registry.register(registry.Integrator(
    name="bdpt", render_pass=None, make_params=make_bdpt_params, unbiased=True,
    description="bidirectional path tracing, all (s, t) strategies, power heuristic β=2 (Lecture §12; Veach 1997)",
    kind="iterative", method=_METHOD, spp_means=_SPP_MEANS))

registry.register(registry.Integrator(
    name="pt-lt", render_pass=None,
    make_params=lambda frozen, opts: make_bdpt_params(frozen, opts, STRATEGIES_PT_LT, "pt-lt"),
    unbiased=True,
    description="path tracing + light tracing combined by MIS: BDPT's s ≤ 1 and t = 1 strategies (Lecture §12, 'PT + LT')",
    kind="iterative", method=_METHOD, spp_means=_SPP_MEANS))
