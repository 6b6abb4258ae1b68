"""The one path-tracing loop behind ``pt-uniform``, ``pt-cosine``, ``pt-nee`` and ``pt-mis``.

Lecture §8 (Algorithms 2 and 3), §10 (Algorithm 4, shadow rays) and §11 (MIS) are four
estimators of the same rendering equation that differ in two choices only: how the next
direction is sampled (uniformly over the hemisphere, or proportionally to the BSDF) and how
emission is gathered (implicitly, when a sampled ray happens to hit a light; explicitly, by a
shadow ray to a sampled point on a light; or both, weighted by the power heuristic). pbrt and
Mitsuba write them as separate integrators; here they are one loop body, ``trace_path``, and a
small integer ``strategy`` chooses the branches, so a fix reaches all four at once (the
SmallVCM ``mUseVM``/``mUseVC`` pattern).

Conventions shared with Mitsuba 3's ``path`` integrator (``src/integrators/path.cpp``):

* ``max_depth`` counts path segments: 1 renders only emitters seen directly, 2 adds direct
  illumination, -1 is unlimited;
* Russian roulette from ``depth >= rr_depth`` on (depth = segments traced so far), survival
  probability ``min(max(beta) * eta**2, 0.95)`` where ``eta`` is the product of the relative
  IORs crossed (undoing the 1/eta² radiance scaling of refraction, so a path inside glass is
  not killed for being dim);
* emitters are one-sided and are gathered with the power-heuristic weight against the light
  sampling pdf (selection pmf included); delta lights and delta BSDF lobes get weight 1;
* escaping rays return the environment, MIS-weighted against environment NEE.

Sample dimensions (the sampler's ``dim``): 0–1 pixel jitter, 2–3 lens (unused), then
``DIMS_PER_BOUNCE`` = 7 per bounce: light selection, light (u1, u2), BSDF lobe, BSDF (u1, u2),
Russian roulette. The layout is the same for every strategy, so QMC samplers see the same
dimensions whichever estimator uses them.

Specialisation (DESIGN.md "Skip what a scene doesn't need"): ``strategy`` and ``nee`` are
run-time integers, so one compiled pass serves all four variants (one Numba compile instead of
four). ``path_pass_mis`` is the same body with the strategy fixed at compile time
(``inline="always"`` lets LLVM delete the unused branches); measured on cbox 256², 1 thread,
CPU time per sample: 3.006 µs (run-time flag) vs 3.013 µs (compiled in), and 1.869 vs 1.848 µs
with every kernel compiled without reference counting (see below): no gain worth a second
compile, so the registry uses ``path_pass`` for every variant and ``path_pass_mis`` stays only
for ``benchmarks/bench_pt.py --specialise`` to repeat the measurement. A scene without an
emitter that next-event estimation can sample (``nee = 0``) traces no shadow rays at all.

Reference counting: the kernels here are compiled with ``_nrt=False``. Numba increments and
decrements the reference count of every array inside ``scene`` (a NamedTuple of ~30 arrays) at
every call boundary and local copy; those atomic operations were 80 % of the run time of a
BVH query (gdb sampling: 10 of 12 samples in ``NRT_incref``/``NRT_decref``). None of these
kernels allocates, so they do not need the runtime: ``_nrt=False`` took the path tracer from
5.2 to 3.0 µs per sample on cbox (the callees in other modules still count references).

References
----------
.. [1] J. T. Kajiya, "The rendering equation", SIGGRAPH 1986.
.. [2] E. Veach, L. Guibas, "Optimally combining sampling techniques for Monte Carlo
       rendering", SIGGRAPH 1995 (power heuristic, β = 2).
.. [3] W. Jakob et al., Mitsuba 3, ``src/integrators/path.cpp`` (depth, roulette, MIS layout).
"""
from typing import NamedTuple

import numpy as np

from raylab._jit import block_pass, njit, take_block
from raylab.accel.bvh import intersect, occluded
from raylab.core.vec import dot, hadamard, madd, max_comp, mul, neg, to_world
from raylab.core.frame import onb_duff
from raylab.geometry.offset import offset_ray_origin
from raylab.geometry.primitives import surface_at
from raylab.integrators.common import accumulate, camera_sample, check_opts, resolve_depths, scene_features
from raylab.lights.sample import emitted, env_radiance, light_pdf_w, sample_light, shadow_ray_tmax
from raylab.materials.bsdf import bsdf_eval, bsdf_pdf, bsdf_sample, mat_has_nondelta, mat_is_delta
from raylab.sampling.mis import power_heuristic
from raylab.sampling.sampler import sample_1d_at, sample_2d_at, sample_prefix
from raylab.sampling.warp import sample_uniform_hemisphere, uniform_hemisphere_pdf
from raylab.scene.arrays import LOBE_DELTA, MAT_DIFFUSE

STRATEGY_UNIFORM = 0   # Algorithm 2: uniform hemisphere, implicit light hits only
STRATEGY_COSINE = 1    # Algorithm 3: BSDF (cosine) importance sampling, implicit hits only
STRATEGY_NEE = 2       # Algorithm 4: shadow rays, implicit hits only where NEE cannot reach
STRATEGY_MIS = 3       # NEE + BSDF sampling, power heuristic β = 2
STRATEGY_NAMES = {"uniform": STRATEGY_UNIFORM, "cosine": STRATEGY_COSINE, "nee": STRATEGY_NEE,
                  "mis": STRATEGY_MIS}

DIMS_PER_BOUNCE = 7
FIRST_BOUNCE_DIM = 4


class PathParams(NamedTuple):
    """Per-render parameters of the path-tracing pass (all plain integers, so one compiled
    kernel serves every variant).

    max_depth : int   segments per path, -1 unlimited (Mitsuba's convention)
    rr_depth : int    first depth at which Russian roulette may stop the path
    strategy : int    one of the ``STRATEGY_*`` codes
    nee : int         1 if the scene has an emitter next-event estimation can sample, else 0
                      (then no shadow rays are traced and every emitter hit counts fully)
    wave : int        1: trace the rays of a thread's paths in streams (``_pathwave``; the
                      ``wavefront`` option), 0: one path at a time; the same image either way
    """
    max_depth: int
    rr_depth: int
    strategy: int
    nee: int
    wave: int = 0


def make_path_params(frozen, opts, strategy, name="pt"):
    """Build ``PathParams`` from the scene settings, overridden by ``opts``.

    ``opts['max_depth']`` / ``opts['rr_depth']`` (when not None) win over ``frozen.settings``;
    defaults are Mitsuba's (-1 and 5). ``opts['features']`` (``common.scene_features``) decides
    whether shadow rays are traced at all. ``opts['wavefront']`` (default False): trace the rays
    in streams (``_pathwave``), the same image. Unknown options raise ``ValueError``.
    """
    check_opts(opts, ("wavefront",), name)
    max_depth, rr_depth = resolve_depths(frozen, opts, name)
    if isinstance(strategy, str):
        if strategy not in STRATEGY_NAMES:
            raise ValueError(f"unknown path strategy {strategy!r}; expected one of {sorted(STRATEGY_NAMES)}")
        strategy = STRATEGY_NAMES[strategy]
    features = opts.get("features")
    if features is None:
        features = scene_features(frozen)
    nee = 1 if features["has_lights_for_nee"] else 0
    wave = opts.get("wavefront", False)
    if not isinstance(wave, (bool, np.bool_)):
        raise ValueError(f"{name}: wavefront must be true or false, got {wave!r}")
    if wave and frozen.arrays.sdf_code.shape[0] > 0:
        raise ValueError(f"{name}: wavefront=True needs a scene without SDF objects (the stream traversal "
                         f"tests the BVH's primitives only)")
    return PathParams(max_depth, rr_depth, int(strategy), nee, int(bool(wave)))


# ---------------------------------------------------------------------------------------------
# small pieces
# ---------------------------------------------------------------------------------------------

@njit(inline="always")
def uniform_sampling_applies(scene, m):
    """True if uniform hemisphere sampling covers every lobe of material ``m``.

    Only delta-free BSDFs (no ``LOBE_DELTA`` bit in ``scene.mat_lobes``) qualify: diffuse, Phong,
    GGX conductor, the lecture material without mirror or transmission; all of them reflect
    only. Mirrors, glass and plastic's specular coat have delta lobes a uniform direction never
    hits, so ``pt-uniform`` samples those with ``bsdf_sample`` and stays unbiased.
    """
    return (scene.mat_lobes[m] & LOBE_DELTA) == 0


@njit(inline="always")
def sample_uniform_reflection(wo, ng, u1, u2):
    """Algorithm 2's ``RandomUnitVectorInHemisphereOf(hit.norm)``: a uniform direction in the
    hemisphere of the geometric normal on the side of ``wo`` (all reflection directions)."""
    n = ng if dot(wo, ng) >= 0.0 else neg(ng)
    s, t = onb_duff(n)
    return to_world(sample_uniform_hemisphere(u1, u2), s, t, n)


# ---------------------------------------------------------------------------------------------
# the loop
# ---------------------------------------------------------------------------------------------

REC_P = 0
REC_NG = 3
REC_NS = 6
REC_WO = 9
REC_BETA = 12
REC_MAT = 15
REC_DIST = 16
REC_COLS = 17
_NO_RECORDS = np.zeros((0, REC_COLS))
"""The record buffer of the path tracers that record nothing (a constant: never written)."""


@njit(inline="always")
def record_vertex(rec, i, p, ng, ns, wo, beta, m, dist):
    for a in range(3):
        rec[i, REC_P + a] = p[a]
        rec[i, REC_NG + a] = ng[a]
        rec[i, REC_NS + a] = ns[a]
        rec[i, REC_WO + a] = wo[a]
        rec[i, REC_BETA + a] = beta[a]
    rec[i, REC_MAT] = m
    rec[i, REC_DIST] = dist


@njit(inline="always")
def implicit_weight(scene, e, do_nee, do_mis, prev_delta, all_delta, prev_pdf, prev_p, p, ng, d):
    """Weight of the emission of emitter ``e`` reached by the sampled ray ``d`` from ``prev_p``
    (at ``p`` with normal ``ng``; for the environment a point along ``d`` and ``−d``): 1 without
    next-event estimation, after a delta lobe or for an emitter NEE cannot sample; the power
    heuristic against the light-sampling pdf with MIS; 0 for ``pt-nee`` after the first
    non-delta vertex (Algorithm 4: from there light comes from shadow rays only, so caustics —
    diffuse → specular → light — are lost)."""
    w = 1.0
    if do_nee and scene.em_pmf[e] > 0.0:
        if do_mis:
            if not prev_delta:
                w = power_heuristic(1.0, prev_pdf, 1.0, light_pdf_w(scene, e, prev_p, p, ng, d))
        elif not all_delta:
            w = 0.0
    return w


@njit(inline="always")
def nee_sample(scene, smp, pre, stream, index, dim, p, ng, ns, wo, m, beta, do_mis):
    """Next-event estimation at the vertex ``p`` [Alg. 4]: a light point sampled with the
    dimensions ``dim … dim + 2`` (``pre``: the sample's ``sample_prefix``). Returns
    ``(shadow, ps, wi, tmax, c)``: whether a shadow ray (``ps`` + t·``wi``, t in [0, ``tmax``]) is
    to be traced, and ``c``, the contribution β·f·Le·w to add when it is not occluded (w = 1/pdf,
    times the power heuristic against the BSDF's pdf with MIS)."""
    u_sel = sample_1d_at(smp, pre, stream, index, dim)
    lu1, lu2 = sample_2d_at(smp, pre, stream, index, dim + 1)
    ok, el, wi, dist, Le, pdf_l, l_delta = sample_light(scene, p, u_sel, lu1, lu2)
    if ok and pdf_l > 0.0:
        f = bsdf_eval(scene, m, wo, wi, ng, ns, 0)
        if f[0] > 0.0 or f[1] > 0.0 or f[2] > 0.0:
            ps = offset_ray_origin(p, ng, wi)
            w = 1.0 / pdf_l
            if do_mis and not l_delta:
                w = power_heuristic(1.0, pdf_l, 1.0, bsdf_pdf(scene, m, wo, wi, ng, ns)) / pdf_l
            c = (beta[0] * f[0] * Le[0] * w, beta[1] * f[1] * Le[1] * w, beta[2] * f[2] * Le[2] * w)
            return True, ps, wi, shadow_ray_tmax(scene, el, ps, p, wi, dist), c
    return False, p, wo, 0.0, (0.0, 0.0, 0.0)


@njit(inline="always")
def sample_next(scene, smp, pre, stream, index, dim, strategy, m, wo, ng, ns):
    """The next direction [Alg. 2: uniform over the hemisphere; Alg. 3: BSDF importance] from the
    dimensions ``dim + 3 … dim + 5``: ``(ok, wi, weight f·cos/pdf, pdf_w, delta, eta)`` as
    :func:`raylab.materials.bsdf.bsdf_sample` returns it."""
    u_lobe = sample_1d_at(smp, pre, stream, index, dim + 3)
    u1, u2 = sample_2d_at(smp, pre, stream, index, dim + 4)
    if strategy == STRATEGY_UNIFORM and uniform_sampling_applies(scene, m):
        wi = sample_uniform_reflection(wo, ng, u1, u2)
        f = bsdf_eval(scene, m, wo, wi, ng, ns, 0)
        inv = 1.0 / uniform_hemisphere_pdf()
        return True, wi, (f[0] * inv, f[1] * inv, f[2] * inv), uniform_hemisphere_pdf(), False, 1.0
    return bsdf_sample(scene, m, wo, ng, ns, u_lobe, u1, u2, 0)


@njit(inline="always")
def roulette(smp, pre, stream, index, dim, beta, eta2, depth, rr_depth):
    """Russian roulette [Mitsuba path.cpp: survival q = min(max(β)·η², 0.95) from ``rr_depth``
    segments on, dimension ``dim + 6``]: ``(alive, β / q)``; a path whose β is 0 (or NaN) ends."""
    bmax = max_comp(beta)
    if not bmax > 0.0:
        return False, beta
    if depth >= rr_depth:
        q = min(bmax * eta2, 0.95)
        if sample_1d_at(smp, pre, stream, index, dim + 6) >= q:
            return False, beta
        beta = mul(beta, 1.0 / q)
    return True, beta


@njit(inline="always")
def _trace(scene, smp, stream, index, o, d, max_depth, rr_depth, strategy, nee, cut_caustics, rec, stop_diffuse):
    """Body of ``trace_path`` (inlined into the specialised entry points).

    ``cut_caustics`` (``pt-ppm``, lecture §15 "PT + PPM for caustics"): every vertex with a
    diffuse or glossy lobe is recorded into ``rec`` (one row per vertex, ``REC_*`` columns: the
    vertex and the throughput β arriving there) while rows last, and the emission a path reaches
    from a recorded vertex through a non-delta bounce there and then one or more delta bounces
    — a caustic at that vertex, vertex → specular⁺ → light — is dropped: the caustic photons
    gathered at the recorded vertices supply exactly those paths. ``chain_cut`` is True while
    the path since its last recorded vertex is such a chain.

    ``stop_diffuse`` (the irradiance cache, lecture §16: "PT for specular and glossy"): the
    first vertex with a purely Lambertian material is recorded into ``rec[0]`` (``REC_DIST``:
    the path's length from ``o``, for the cache's pixel footprint) and the path ends after the
    BSDF ray that leaves it has added what it hit of the emitters (the MIS half of direct
    light): the cache supplies the rest of the light arriving there, everything that arrives
    after at least one more bounce.

    Returns (r, g, b, rays, records).
    """
    if max_depth == 0:
        return (0.0, 0.0, 0.0, 0, 0)  # Mitsuba: no segment, no light
    do_nee = strategy >= STRATEGY_NEE and nee != 0
    do_mis = strategy == STRATEGY_MIS and nee != 0
    r = 0.0
    g = 0.0
    b = 0.0
    beta = (1.0, 1.0, 1.0)
    eta2 = 1.0
    depth = 0                 # segments traced so far
    prev_delta = True         # the camera ray counts emission with weight 1
    all_delta = True          # every sampled lobe so far was delta (camera, mirrors, glass)
    prev_pdf = 0.0            # solid-angle pdf of the direction that led here
    prev_p = o
    dim = np.int64(FIRST_BOUNCE_DIM)   # not a literal: the sampler compiles once (README, compile time)
    pre = sample_prefix(smp, stream, index)   # the counters' hash, once per sample (sample_1d_at)
    rays = 0                  # rays traced (closest-hit and shadow), for the benchmarks
    n_rec = 0                 # vertices recorded (cut_caustics)
    left_recorded = False     # the last lobe sampled was a non-delta one at a recorded vertex
    chain_cut = False         # the path since then is that lobe and delta lobes only
    stop_next = False         # stop_diffuse: the last vertex was the recorded diffuse one
    plen = 0.0                # path length from o (stop_diffuse)
    while True:
        prim, t, b1, b2 = intersect(scene, o, d, 0.0, np.inf)
        rays += 1

        # ---- environment: what an escaping ray sees [Mitsuba: MIS'd with env NEE] ----
        if prim < 0:
            env = scene.env_em
            if env >= 0:
                w = implicit_weight(scene, env, do_nee, do_mis, prev_delta, all_delta, prev_pdf, prev_p,
                                    madd(prev_p, d, 1.0), neg(d), d)
                if cut_caustics and chain_cut:
                    w = 0.0
                if w > 0.0:
                    Le = env_radiance(scene, d)
                    r += beta[0] * Le[0] * w
                    g += beta[1] * Le[1] * w
                    b += beta[2] * Le[2] * w
            break

        p, ng, ns, uv = surface_at(scene, prim, o, d, t, b1, b2)
        wo = neg(d)

        # ---- emission found by the sampled ray (implicit path) ----
        e = np.int64(scene.prim_light[prim])   # int64 like env_em: the light kernels compile once
        if e >= 0:
            w = implicit_weight(scene, e, do_nee, do_mis, prev_delta, all_delta, prev_pdf, prev_p, p, ng, d)
            if cut_caustics and chain_cut:
                w = 0.0
            if w > 0.0:
                Le = emitted(scene, e, p, ng, wo)
                r += beta[0] * Le[0] * w
                g += beta[1] * Le[1] * w
                b += beta[2] * Le[2] * w
        if stop_diffuse:
            if stop_next:
                break
            plen += t

        # ---- stop at max_depth segments ----
        if max_depth >= 0 and depth + 1 >= max_depth:
            break

        m = scene.prim_mat[prim]
        recorded = False
        if cut_caustics and n_rec < rec.shape[0] and mat_has_nondelta(scene, m):
            record_vertex(rec, n_rec, p, ng, ns, wo, beta, m, 0.0)
            n_rec += 1
            recorded = True
        elif stop_diffuse and scene.mat_type[m] == MAT_DIFFUSE:
            record_vertex(rec, 0, p, ng, ns, wo, beta, m, plen)
            n_rec = 1
            stop_next = True

        # ---- next-event estimation: a shadow ray to a sampled light point [Alg. 4] ----
        if do_nee and not mat_is_delta(scene, m):
            shadow, ps, wi, tmax, c = nee_sample(scene, smp, pre, stream, index, dim, p, ng, ns, wo, m, beta,
                                                 do_mis)
            if shadow:
                rays += 1
                if not occluded(scene, ps, wi, 0.0, tmax):
                    r += c[0]
                    g += c[1]
                    b += c[2]

        # ---- sample the next direction [Alg. 2: uniform; Alg. 3: BSDF importance] ----
        ok, wi, weight, pdf_w, s_delta, eta = sample_next(scene, smp, pre, stream, index, dim, strategy, m, wo, ng,
                                                          ns)
        if not ok:
            break
        beta = hadamard(beta, weight)
        if cut_caustics:
            chain_cut = s_delta and (chain_cut or left_recorded)
            left_recorded = recorded and not s_delta
        eta2 *= eta * eta                 # relative IOR crossed (1 for reflection)
        prev_delta = s_delta
        all_delta = all_delta and s_delta
        prev_pdf = pdf_w
        prev_p = p
        o = offset_ray_origin(p, ng, wi)
        d = wi
        depth += 1

        # ---- Russian roulette ----
        alive, beta = roulette(smp, pre, stream, index, dim, beta, eta2, depth, rr_depth)
        if not alive:
            break
        dim += DIMS_PER_BOUNCE
    return (r, g, b, rays, n_rec)


@njit(_nrt=False)
def trace_path(scene, smp, stream, index, o, d, max_depth, rr_depth, strategy, nee):
    """One path-traced radiance sample L(o, -d) along the camera ray (o, d).

    Parameters
    ----------
    scene : SceneArrays
    smp : Sampler
    stream, index : int
        Pixel id and sample index (the sampler's counters).
    o, d : 3-tuples
        Camera ray.
    max_depth, rr_depth : int
        Mitsuba conventions (see module docstring).
    strategy : int
        ``STRATEGY_UNIFORM`` (Alg. 2), ``STRATEGY_COSINE`` (Alg. 3), ``STRATEGY_NEE`` (Alg. 4),
        ``STRATEGY_MIS`` (§11, power heuristic).
    nee : int
        1 when the scene has an emitter that next-event estimation can sample.

    Returns
    -------
    (r, g, b, rays) : radiance estimate and the number of rays traced for it.

    Notes
    -----
    Iterative form of the lecture's recursive ``TracePath``: the recursion
    ``return BRDF * TracePath(newRay, depth + 1)`` becomes a throughput ``beta`` multiplied by
    each sampled BSDF weight f·cos/pdf, and the emitted terms are added with the current
    ``beta`` (Lecture §8, Alg. 2–3; §10, Alg. 4; §11).
    """
    L = _trace(scene, smp, stream, index, o, d, max_depth, rr_depth, strategy, nee, False, _NO_RECORDS, False)
    return (L[0], L[1], L[2], L[3])


@njit(_nrt=False)
def trace_path_mis(scene, smp, stream, index, o, d, max_depth, rr_depth, nee):
    """``trace_path`` with the strategy fixed to ``STRATEGY_MIS`` at compile time."""
    L = _trace(scene, smp, stream, index, o, d, max_depth, rr_depth, STRATEGY_MIS, nee, False, _NO_RECORDS, False)
    return (L[0], L[1], L[2], L[3])


@njit(_nrt=False)
def trace_path_cut_caustics(scene, smp, stream, index, o, d, max_depth, rr_depth, nee, rec):
    """``pt-mis`` without the caustic paths at its diffuse and glossy vertices, which it records
    into ``rec`` (``_trace``'s ``cut_caustics``): the path-traced half of ``pt-ppm``.
    Returns (r, g, b, rays, records)."""
    return _trace(scene, smp, stream, index, o, d, max_depth, rr_depth, STRATEGY_MIS, nee, True, rec, False)


@njit(_nrt=False)
def trace_path_to_diffuse(scene, smp, stream, index, o, d, max_depth, rr_depth, nee, rec):
    """``pt-mis`` up to the first Lambertian vertex, recorded into ``rec[0]``, and the direct
    light there (``_trace``'s ``stop_diffuse``): the path-traced half of the irradiance-cache
    methods. Returns (r, g, b, rays, records), records 1 if a vertex was recorded."""
    return _trace(scene, smp, stream, index, o, d, max_depth, rr_depth, STRATEGY_MIS, nee, False, rec, True)


@njit(_nrt=False)
def path_sample(scene, cam, smp, params, pixel, index):
    """Sample ``index`` of flat pixel ``pixel``: camera ray (dims 0, 1) then ``trace_path``."""
    o, d = camera_sample(cam, smp, pixel, index)
    return trace_path(scene, smp, pixel, index, o, d, params.max_depth, params.rr_depth,
                      params.strategy, params.nee)


@njit(inline="always")
def _samples_of_pixel(scene, cam, smp, params, pixel, start, n, strategy, acc_sum, acc_sq, acc_bad, acc_rays):
    for s in range(n):
        index = start + s
        o, d = camera_sample(cam, smp, pixel, index)
        L = _trace(scene, smp, pixel, index, o, d, params.max_depth, params.rr_depth, strategy, params.nee,
                   False, _NO_RECORDS, False)
        accumulate(acc_sum, acc_sq, acc_bad, pixel, (L[0], L[1], L[2]))
        acc_rays[pixel] += L[3]


@njit(_nrt=False)
def _block_samples(scene, cam, smp, params, pix, start, n, lo, hi, acc_sum, acc_sq, acc_bad, acc_rays):
    """Samples ``start[k] … start[k] + n − 1`` of the pixels ``pix[lo:hi]`` (a block of the work
    queue), added to the accumulators.

    The per-sample loop lives here, with the path inlined, rather than in the work-queue loop:
    a call passes the scene by value (~270 machine words). That copy, made once per sample from
    the parallel loop to ``trace_path``, was 43 % of pt-mis's run time (perf, cbox 128²); made
    once per pixel and pass it was still 7.3 % on the 1.31 M-triangle mesh, where a pass has
    one sample per pixel (``figures/profile_pt_mis_1m.md`` before this change). Here it is made
    once per block of pixels.
    """
    for k in range(lo, hi):
        _samples_of_pixel(scene, cam, smp, params, pix[k], start[k], n, params.strategy, acc_sum, acc_sq, acc_bad,
                          acc_rays)


@njit(_nrt=False)
def _block_samples_mis(scene, cam, smp, params, pix, start, n, lo, hi, acc_sum, acc_sq, acc_bad, acc_rays):
    """``_block_samples`` with the strategy fixed to ``STRATEGY_MIS`` at compile time."""
    for k in range(lo, hi):
        _samples_of_pixel(scene, cam, smp, params, pix[k], start[k], n, STRATEGY_MIS, acc_sum, acc_sq, acc_bad,
                          acc_rays)


@njit(_nrt=False)
def _path_blocks(scene, cam, smp, params, pix, start, n, counter, size, acc_sum, acc_sq, acc_bad, acc_rays):
    lo, hi = take_block(counter, size, pix.shape[0])
    while lo < hi:
        _block_samples(scene, cam, smp, params, pix, start, n, lo, hi, acc_sum, acc_sq, acc_bad, acc_rays)
        lo, hi = take_block(counter, size, pix.shape[0])


@njit(_nrt=False)
def _path_blocks_mis(scene, cam, smp, params, pix, start, n, counter, size, acc_sum, acc_sq, acc_bad, acc_rays):
    lo, hi = take_block(counter, size, pix.shape[0])
    while lo < hi:
        _block_samples_mis(scene, cam, smp, params, pix, start, n, lo, hi, acc_sum, acc_sq, acc_bad, acc_rays)
        lo, hi = take_block(counter, size, pix.shape[0])


path_pass = block_pass(_path_blocks, """Render pass of every PT variant (registry contract): ``n``
samples for each listed pixel, the strategy read from ``params.strategy`` at run time, the
pixels taken in blocks by the threads (:func:`raylab._jit.parallel_blocks`: no parallel-loop
compile, a balanced schedule, the same image at any thread count).""")

path_pass_mis = block_pass(_path_blocks_mis, """Render pass of ``pt-mis`` with the strategy compiled
in (see module docstring).""")
