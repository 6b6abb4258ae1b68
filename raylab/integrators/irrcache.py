"""Irradiance caching: ``ic``, ``ic-fg`` and the lecture's combined method ``pm-fg-ic-ppm`` (§16).

Indirect diffuse light changes slowly over a surface, so Ward et al. (1988) compute it at a
sparse set of points, **records**, and interpolate between them (:mod:`raylab.irradiance`).
Every pixel sample here is split at the first Lambertian vertex x of its camera path:

* the path tracer (``pt-mis``, lecture §11) follows the camera path through mirrors, glass and
  glossy surfaces to x, with next-event estimation and MIS on the way, and adds the direct light
  at x — a shadow ray and a BSDF ray, MIS-weighted — then stops
  (:func:`raylab.integrators._pathcommon.trace_path_to_diffuse`): "specular and glossy by path
  tracing";
* the light that reaches x after at least one more bounce is ρ/π · E(x) with E(x) the
  interpolated indirect irradiance of the cache.

The cache is filled by the lecture's Algorithm 5 (lazy evaluation), made deterministic:
every iteration finds the visible points of its samples (one per pixel), then

1. queries the cache at every point (parallel, with the camera pass that finds it);
2. takes the points still not covered on a coarse pixel grid (every 16th pixel in x and y),
   computes a candidate record at each in parallel, and inserts them serially in pixel order,
   each only if the ones before it have not covered it already; repeats on finer grids
   (:func:`round_masks`), so the records are spread before they are dense (a pixel order of 1
   from the start would compute many redundant candidates side by side), and stops as soon as
   every point is covered;
3. shades every pixel from the cache, which now covers all of them.

Rounds rather than a coarse-to-fine pre-pass, because the points that need records are only
known once the camera paths are traced (through glass and glossy reflections) and change with
each iteration's jitter: later iterations add the records that the new points need (Ward's
lazy scheme) and the same code serves the first and the last. Candidates are computed in
parallel, inserted in a fixed order: the cache, and so the image, is the same for a seed at any
thread count.

A record (:mod:`raylab.irradiance.hemisphere`) samples the hemisphere over x by ``rays``
stratified cosine-distributed rays and estimates the radiance along each:

``ic``
    by a ``pt-mis`` path from the surface it hits (that surface's own emission left out: it is
    direct light at x). The cache holds everything indirect, caustics included.
``ic-fg``
    by **final gathering** into a global photon map (lecture §14; the radiance at the first
    diffuse or glossy surface the ray reaches, through mirrors and glass, plus the emitters it
    sees through them: caustics at x), traced once with ``photons`` paths. On a Lambertian
    surface the radiance is ρ/π·E from the nearest of the irradiance values precomputed at every
    4th photon (Christensen 1999, :mod:`raylab.photons.irradiance`), elsewhere the k-NN estimate
    with the BSDF.
``pm-fg-ic-ppm``
    the lecture's highest-rated "(PT + PM + FG + IC) + PPM for caustics": as ``ic-fg`` but the
    gather rays leave caustics out, and each iteration traces a caustic photon pass whose
    photons within a shrinking radius of x (r²ᵢ₊₁/r²ᵢ = (i + α)/(i + 1), the global rule of
    lecture §15, Knaus & Zwicker 2011) supply them: light → x (direct, path tracing),
    light → specular⁺ → x (caustic, PPM), light → … diffuse … → x (cache, FG into the photon
    map). No path is counted twice.

Each record's radius R (harmonic mean distance of its rays) is limited by the gradient,
R ≤ E/‖∇ₜE‖ per channel (Křivánek et al. 2006: the distance over which the first-order change
reaches E), and its sphere of influence aR is clamped to [``min_px``, ``max_px``] pixels at x
(Tabellion & Lamorlette 2004; the pixel footprint is the camera path's length times a pixel's
angular size, exact for points seen directly); a record stretched to the lower bound has its
translational gradient scaled down by the stretch, so it does not extrapolate a steep gradient
farther than it holds (measured: without that, gradients raised the error at 32² on ``cbox``). ``gradients=False`` interpolates with the plain
Ward weights, from the same records.

Bias and error. The cache makes every method here biased: records interpolate, and a record's
own error (its ``rays`` samples) is smeared over its neighbourhood, as blotches rather than
noise. Iterations share the cache, so their spread (the standard error the film reports)
measures the noise of the path-traced part only, not the cache's error. ``ic`` converges to the
true image as a → 0 and rays → ∞ (measured in ``tests/integrators/test_irradiance_cache.py``),
not as iterations grow. ``max_depth`` counts segments as if x were seen directly (records trace
``max_depth`` − 1 segments from x); the default −1 (unlimited) has no such approximation.

Options: ``a`` (accuracy, default 0.3: ``ic-fg`` on ``cbox`` at 256² after 8 iterations has
relMSE 2.68e-3 with 1 293 records against 2.65e-3 with 4 238 at a = 0.15 — the path-traced
direct light's noise dominates, and the coarser cache is built 2–3× sooner), ``rays`` (per record, default 256:
M × N strata with N ≈ πM), ``gradients`` (default True), ``min_px`` / ``max_px`` (sphere of
influence in pixels, 1.5 / 20), and for the photon methods ``photons`` (global photon paths,
default 50 000: 50 000, 100 000, 200 000 and 1 000 000 gave the same error on ``cbox`` after 8
iterations, 2.72e-3 to 2.65e-3 — the gather rays average the photon noise away — and the map is
built before the first image), ``k`` (photons per estimate, 50), ``radius`` (largest k-NN radius
relative to the scene's bounding-sphere radius, 0.05); ``pm-fg-ic-ppm`` adds
``caustic_photons`` (per iteration, default W·H), ``alpha`` (2/3) and ``initial_radius``
(0.005).

References
----------
.. [1] G. Ward, F. Rubinstein, R. Clear, "A ray tracing solution for diffuse interreflection",
   SIGGRAPH 1988 (Algorithm 5 of the lecture).
.. [2] G. Ward, P. Heckbert, "Irradiance gradients", EGWR 1992.
.. [3] E. Tabellion, A. Lamorlette, "An approximate global illumination system for computer
   generated films", SIGGRAPH 2004 (screen-space radius clamping).
.. [4] J. Křivánek, K. Bouatouch, S. Pattanaik, J. Žára, "Making radiance and irradiance
   caching practical: adaptive caching and neighbor clamping", EGSR 2006.
.. [5] H. W. Jensen, *Realistic Image Synthesis Using Photon Mapping*, 2001, §9.3 (final
   gathering with an irradiance cache).
"""
import math
from typing import NamedTuple

import numba
import numpy as np
from numba import prange

from raylab._jit import njit, pjit
from raylab.accel.bvh import intersect
from raylab.core.frame import onb_duff
from raylab.core.vec import dot, neg, to_world
from raylab.geometry.offset import offset_ray_origin
from raylab.geometry.primitives import surface_at
from raylab.integrators import registry
from raylab.integrators._pathcommon import (REC_BETA, REC_COLS, REC_DIST, REC_MAT, REC_NG, REC_NS, REC_P, REC_WO,
                                            trace_path_mis, trace_path_to_diffuse)
from raylab.film import set_frame_pixel
from raylab.integrators.common import camera_sample, check_opts, resolve_depths, scene_features
from raylab.integrators.ppm import PPMMethod
from raylab.integrators.photon import photon_radiance_along, positive_float, positive_int, scene_radius
from raylab.integrators.subpath import get3, set3
from raylab.irradiance.cache import IrradianceCache, interpolate
from raylab.irradiance.hemisphere import cell_direction, record_from_samples, strata
from raylab.lights.sample import emitted
from raylab.photons.gather import FILTER_BOX, build_map, empty_map, gather_radius
from raylab.photons.irradiance import build_irradiance_map
from raylab.photons.kdtree import STACK
from raylab.photons.trace import FLAG_CAUSTIC, PhotonTracer
from raylab.sampling.sampler import sample_2d
from raylab.sampling.streams import IRRADIANCE_STREAM0, MAX_RECORD_RAYS

KIND_IC = 0
KIND_IC_FG = 1
KIND_COMBINED = 2
STRIDES = (16, 8, 4, 2, 1)
"""Pixel grids of the insertion rounds, coarse to fine (module docstring)."""


def round_masks(width, height):
    """The pixels of each insertion round, in order: every 16th pixel in x and y, then for each
    finer stride s = 8, 4, 2, 1 the three classes of the s-grid's pixels not on the 2s-grid,
    ((x/s) mod 2, (y/s) mod 2) = (1, 0), (0, 1), (1, 1), one round each. Candidates of one round
    are at least 2s pixels apart, so they rarely cover each other: on ``cbox`` 256² (a = 0.3)
    one round per stride computed 1 855 candidates for 999 records, the classes 1 286 for 998."""
    n = width * height
    xs = np.arange(n) % width
    ys = np.arange(n) // width
    masks = [((xs % STRIDES[0]) == 0) & ((ys % STRIDES[0]) == 0)]
    for s in STRIDES[1:]:
        on = ((xs % s) == 0) & ((ys % s) == 0)
        for cx, cy in ((1, 0), (0, 1), (1, 1)):
            masks.append(on & ((xs // s) % 2 == cx) & ((ys // s) % 2 == cy))
    return masks
PIXEL_CHUNK = 64
GATHER_CAP0 = 1024
IRRADIANCE_EVERY = 4
"""Every 4th global photon carries a precomputed irradiance for the gather rays (Christensen
1999's choice)."""


class ICParams(NamedTuple):
    """kind (``KIND_*``), max_depth, rr_depth, nee (1 if the scene has emitters for shadow
    rays), a, M, N (strata), gradients (0/1), min_px, max_px, pix_angle (a pixel's angular
    size, radians), k, max_d2 (photon lookups), alpha, r2_0 (caustic radius², world units),
    photons (global photon paths, once), caustic_photons (per iteration)."""
    kind: int
    max_depth: int
    rr_depth: int
    nee: int
    a: float
    M: int
    N: int
    gradients: int
    min_px: float
    max_px: float
    pix_angle: float
    k: int
    max_d2: float
    alpha: float
    r2_0: float
    photons: int
    caustic_photons: int


@njit(inline="always")
def _facing_normal(ng, ns, wo):
    """The shading normal turned to the side of ``wo`` (the hemisphere a record integrates
    over); the geometric one where the shading normal points through the surface."""
    s = 1.0 if dot(wo, ng) >= 0.0 else -1.0
    n = ns if dot(ns, ng) > 0.0 else ng
    return (s * n[0], s * n[1], s * n[2])


@pjit
def _camera_pass(scene, cam, smp, prm, cache, index, LP, ok, X, NG, NS, WO, MAT, BETA, FOOT, covered, E, tested,
                 rays_px, rec):
    """Every pixel's sample ``index``: the path-traced part (``LP``), its Lambertian vertex, and
    the cache's irradiance there where the cache already covers it."""
    for pixel in prange(ok.shape[0]):
        rb = rec[numba.get_thread_id()]
        o, d = camera_sample(cam, smp, pixel, index)
        L = trace_path_to_diffuse(scene, smp, pixel, index, o, d, prm.max_depth, prm.rr_depth, prm.nee, rb)
        set3(LP, pixel, 0, (L[0], L[1], L[2]))
        rays_px[pixel] = L[3]
        ok[pixel] = 1 if L[4] > 0 else 0
        covered[pixel] = 0
        tested[pixel] = 0
        if L[4] > 0:
            x = get3(rb, 0, REC_P)
            ng = get3(rb, 0, REC_NG)
            ns = get3(rb, 0, REC_NS)
            wo = get3(rb, 0, REC_WO)
            set3(X, pixel, 0, x)
            set3(NG, pixel, 0, ng)
            set3(NS, pixel, 0, ns)
            set3(WO, pixel, 0, wo)
            MAT[pixel] = int(rb[0, REC_MAT])
            set3(BETA, pixel, 0, get3(rb, 0, REC_BETA))
            FOOT[pixel] = rb[0, REC_DIST] * prm.pix_angle
            found, e, ws, t = interpolate(cache, x, _facing_normal(ng, ns, wo), prm.a, prm.gradients)
            tested[pixel] = t
            if found:
                covered[pixel] = 1
                set3(E, pixel, 0, e)


@pjit
def _query_pass(cache, prm, idx, X, NG, NS, WO, covered, E, tested):
    """Interpolate the cache at the visible points of the pixels ``idx``."""
    for q in prange(idx.shape[0]):
        pixel = idx[q]
        n = _facing_normal(get3(NG, pixel, 0), get3(NS, pixel, 0), get3(WO, pixel, 0))
        found, e, ws, t = interpolate(cache, get3(X, pixel, 0), n, prm.a, prm.gradients)
        tested[pixel] += t
        if found:
            covered[pixel] = 1
            set3(E, pixel, 0, e)


@njit(_nrt=False)
def _ray_radiance(scene, smp, prm, gmap, imap, stream, index, x, n, w, heap_d2, heap_idx):
    """Radiance arriving at ``x`` along ``w`` that is not direct light at ``x``, and the
    distance to the first hit (module docstring: by path tracing, or by final gathering)."""
    if prm.kind == KIND_IC:
        o = offset_ray_origin(x, n, w)
        prim, t, b1, b2 = intersect(scene, o, w, 0.0, np.inf)
        if prim < 0:
            return (0.0, 0.0, 0.0), np.inf, 1
        Le = (0.0, 0.0, 0.0)
        e = scene.prim_light[prim]
        if e >= 0:
            y, ngy, nsy, uv = surface_at(scene, prim, o, w, t, b1, b2)
            Le = emitted(scene, e, y, ngy, neg(w))
        depth = prm.max_depth - 1 if prm.max_depth >= 0 else -1
        # the path's first segment is this ray again: its emission counts with weight 1 and is
        # taken off (direct light at x comes from the pixel's own shadow and BSDF rays)
        L = trace_path_mis(scene, smp, stream, index, o, w, depth, prm.rr_depth, prm.nee)
        return (max(L[0] - Le[0], 0.0), max(L[1] - Le[1], 0.0), max(L[2] - Le[2], 0.0)), t, L[3] + 1
    depth = prm.max_depth - 1 if prm.max_depth >= 0 else -1
    L, t, rays = photon_radiance_along(scene, gmap, imap, True, smp, stream, index, 4, x, n, w, (1.0, 1.0, 1.0),
                                       depth, prm.k, prm.max_d2, FILTER_BOX, prm.kind == KIND_IC_FG, heap_d2, heap_idx)
    return L, t, rays


@njit(_nrt=False)
def _record_at(scene, smp, prm, gmap, imap, iteration, pixel, X, NG, NS, WO, FOOT, L, D, st, ct, ph, gr, gt, heap_d2,
               heap_idx):
    """A new record at ``pixel``'s visible point: (x, n, E, R, rays); the gradients go to
    ``gr``, ``gt``. ``L``, ``D``, ``st``, ``ct``, ``ph`` are the thread's sample scratch."""
    x = get3(X, pixel, 0)
    ng = get3(NG, pixel, 0)
    wo = get3(WO, pixel, 0)
    n = _facing_normal(ng, get3(NS, pixel, 0), wo)
    side = dot(wo, ng)
    s, t = onb_duff(n)
    stream = IRRADIANCE_STREAM0 + pixel
    rays = 0
    for j in range(prm.M):
        for k in range(prm.N):
            i = j * prm.N + k
            index = iteration * MAX_RECORD_RAYS + i
            u1, u2 = sample_2d(smp, stream, index, np.int64(0))
            wl, sin_t, cos_t, phi = cell_direction(j, k, prm.M, prm.N, u1, u2)
            st[i] = sin_t
            ct[i] = cos_t
            ph[i] = phi
            w = to_world(wl, s, t, n)
            if dot(w, ng) * side <= 0.0:
                # below the geometric surface (a shading normal tilts the hemisphere): the BSDF is 0
                L[i, 0] = 0.0
                L[i, 1] = 0.0
                L[i, 2] = 0.0
                D[i] = np.inf
                continue
            Li, dist, r = _ray_radiance(scene, smp, prm, gmap, imap, stream, index, x, n, w, heap_d2, heap_idx)
            L[i, 0] = Li[0]
            L[i, 1] = Li[1]
            L[i, 2] = Li[2]
            D[i] = dist
            rays += r
    E, R = record_from_samples(L, D, st, ct, ph, prm.M, prm.N, s, t, n, gr, gt)
    # Křivánek et al. 2006: no farther than where the first-order change reaches E
    for ch in range(3):
        g = math.sqrt(gt[ch, 0] ** 2 + gt[ch, 1] ** 2 + gt[ch, 2] ** 2)
        if g > 0.0 and E[ch] > 0.0:
            R = min(R, E[ch] / g)
    # Tabellion & Lamorlette: the sphere of influence a·R between min_px and max_px pixels
    foot = FOOT[pixel]
    r_lo = prm.min_px * foot / prm.a
    if R < r_lo:
        # a record stretched beyond its own radius extrapolates its gradient farther than it
        # holds: scale it down by the stretch (Křivánek et al. 2006; Mitsuba 0.6's irrcache)
        k = R / r_lo
        for ch in range(3):
            for ax in range(3):
                gt[ch, ax] *= k
    R = min(max(R, r_lo), prm.max_px * foot / prm.a)
    if not (R > 0.0 and R < np.inf):
        R = prm.min_px * foot / prm.a if foot > 0.0 else 1e-6
    return x, n, E, R, rays


@pjit
def _records_pass(scene, smp, prm, gmap, imap, iteration, cand, X, NG, NS, WO, FOOT, cp, cn, cE, cR, cgr, cgt, Ls, Ds, ST,
                  CT, PH, heap_d2, heap_idx, rays_c):
    """A candidate record at the visible point of each pixel in ``cand`` (parallel)."""
    for c in prange(cand.shape[0]):
        tid = numba.get_thread_id()
        x, n, E, R, rays = _record_at(scene, smp, prm, gmap, imap, iteration, cand[c], X, NG, NS, WO, FOOT, Ls[tid], Ds[tid],
                                      ST[tid], CT[tid], PH[tid], cgr[c], cgt[c], heap_d2[tid], heap_idx[tid])
        set3(cp, c, 0, x)
        set3(cn, c, 0, n)
        set3(cE, c, 0, E)
        cR[c] = R
        rays_c[c] = rays


@pjit
def _caustic_pass(scene, cmap, r2, ok, X, NG, NS, WO, MAT, BETA, CA, need, out_idx, stack):
    """Caustic photons within r of every visible point (``pm-fg-ic-ppm``), times β, per photon
    path emitted and πr²; ``need`` > 0 where ``out_idx`` was too small."""
    norm = cmap.inv_n / (math.pi * r2)
    for pixel in prange(ok.shape[0]):
        CA[pixel, 0] = 0.0
        CA[pixel, 1] = 0.0
        CA[pixel, 2] = 0.0
        need[pixel] = 0
        if ok[pixel] == 0:
            continue
        tid = numba.get_thread_id()
        f, cnt, total = gather_radius(scene, cmap, MAT[pixel], get3(X, pixel, 0), get3(NG, pixel, 0),
                                      get3(NS, pixel, 0), get3(WO, pixel, 0), r2, FLAG_CAUSTIC, out_idx[tid],
                                      stack[tid])
        if total > out_idx.shape[1]:
            need[pixel] = total
            continue
        b = get3(BETA, pixel, 0)
        set3(CA, pixel, 0, (b[0] * f[0] * norm, b[1] * f[1] * norm, b[2] * f[2] * norm))


@njit
def _shade(scene, ok, MAT, BETA, LP, E, CA, frame, frame_bad):
    """frame = path-traced part + β·ρ/π·E (+ caustics)."""
    for p in range(frame.shape[0]):
        r = LP[p, 0] + CA[p, 0]
        g = LP[p, 1] + CA[p, 1]
        b = LP[p, 2] + CA[p, 2]
        if ok[p]:
            rho = scene.mat_param[MAT[p]]
            r += BETA[p, 0] * rho[0] / math.pi * E[p, 0]
            g += BETA[p, 1] * rho[1] / math.pi * E[p, 1]
            b += BETA[p, 2] * rho[2] / math.pi * E[p, 2]
        set_frame_pixel(frame, frame_bad, p, r, g, b)


class ICState:
    def __init__(self, ctx):
        prm = ctx.params
        n = ctx.film.n_pixels
        nthreads = numba.config.NUMBA_NUM_THREADS
        z3 = lambda: np.zeros((n, 3))  # noqa: E731
        self.LP, self.X, self.NG, self.NS, self.WO, self.BETA, self.E, self.CA = (z3() for _ in range(8))
        self.ok = np.zeros(n, np.int8)
        self.covered = np.zeros(n, np.int8)
        self.MAT = np.zeros(n, np.int64)
        self.FOOT = np.zeros(n)
        self.rays_px = np.zeros(n, np.int64)
        self.tested = np.zeros(n, np.int64)
        self.rec = np.zeros((nthreads, 1, REC_COLS))
        MN = prm.M * prm.N
        self.Ls = np.zeros((nthreads, MN, 3))
        self.Ds = np.zeros((nthreads, MN))
        self.ST, self.CT, self.PH = (np.zeros((nthreads, MN)) for _ in range(3))
        k = max(prm.k, 1)
        self.heap_d2 = np.zeros((nthreads, k))
        self.heap_idx = np.zeros((nthreads, k), np.int64)
        self.need = np.zeros(n, np.int64)
        self.out_idx = np.zeros((nthreads, GATHER_CAP0), np.int64)
        self.stack = np.zeros((nthreads, STACK), np.int64)
        a = ctx.arrays
        self.cache = IrradianceCache(a.bounds_lo, a.bounds_hi, prm.a)
        self.grids = round_masks(ctx.film.width, ctx.film.height)
        self.gmap = None
        self.imap = None
        self.caustic_tracer = None
        self.has_delta = scene_features(a)["has_delta_bsdfs"]
        if prm.kind != KIND_IC:
            self.global_tracer = PhotonTracer(a, ctx.smp, prm.max_depth, store_normals=True)
        if prm.kind == KIND_COMBINED and self.has_delta:
            self.caustic_tracer = PhotonTracer(a, ctx.smp, prm.max_depth, FLAG_CAUSTIC, caustic_only=True)
        self.iterations = 0
        self.candidates = 0
        self.record_rays = 0
        self.photons_stored = 0


class ICMethod:
    """The iterative method behind ``ic``, ``ic-fg`` and ``pm-fg-ic-ppm`` (registry contract)."""

    def init_state(self, ctx):
        return ICState(ctx)

    def _run(self, ctx, st, i, n_photons, n_caustic):
        prm = ctx.params
        rays = 0
        if prm.kind != KIND_IC and st.gmap is None:
            ph = st.global_tracer.trace(n_photons, 0)        # one global map for the whole render
            st.gmap = build_map(ph)
            st.imap = build_irradiance_map(ph, st.gmap, IRRADIANCE_EVERY, prm.k, prm.max_d2)
            st.photons_stored = ph.pos.shape[0]
            rays += ph.rays
        gmap = st.gmap if st.gmap is not None else empty_map()
        imap = st.imap if st.imap is not None else gmap
        with numba.parallel_chunksize(PIXEL_CHUNK):     # pixels differ in cost: threads take chunks
            _camera_pass(ctx.arrays, ctx.cam, ctx.smp, prm, st.cache.arrays, i, st.LP, st.ok, st.X, st.NG, st.NS,
                         st.WO, st.MAT, st.BETA, st.FOOT, st.covered, st.E, st.tested, st.rays_px, st.rec)
        rays += int(st.rays_px.sum())
        for grid in st.grids + [None]:
            missing = (st.ok != 0) & (st.covered == 0)
            if not missing.any():
                break
            if grid is None:
                raise RuntimeError("irradiance cache: a visible point is not covered after the last round")
            cand = np.flatnonzero(grid & missing)
            if cand.size:
                rays += self._add_records(ctx, st, i, cand, gmap, imap)
                _query_pass(st.cache.arrays, prm, np.flatnonzero(missing), st.X, st.NG, st.NS, st.WO, st.covered,
                            st.E, st.tested)
        st.CA[:] = 0.0
        if st.caustic_tracer is not None:
            pc = st.caustic_tracer.trace(n_caustic, 1 + i)
            rays += pc.rays
            cmap = build_map(pc, FLAG_CAUSTIC)
            r2 = prm.r2_0 * float(np.prod([(j + 1 + prm.alpha) / (j + 2) for j in range(st.iterations)]))
            with numba.parallel_chunksize(PIXEL_CHUNK):
                PPMMethod._with_room(st, lambda: _caustic_pass(ctx.arrays, cmap, r2, st.ok, st.X, st.NG, st.NS, st.WO,
                                                               st.MAT, st.BETA, st.CA, st.need, st.out_idx, st.stack))
        _shade(ctx.arrays, st.ok, st.MAT, st.BETA, st.LP, st.E, st.CA, ctx.film.frame, ctx.film.frame_bad)
        st.iterations += 1
        return rays

    def _add_records(self, ctx, st, i, cand, gmap, imap):
        prm = ctx.params
        m = cand.size
        cp, cn, cE = (np.zeros((m, 3)) for _ in range(3))
        cR = np.zeros(m)
        cgr = np.zeros((m, 3, 3))
        cgt = np.zeros((m, 3, 3))
        rays_c = np.zeros(m, np.int64)
        with numba.parallel_chunksize(1):
            _records_pass(ctx.arrays, ctx.smp, prm, gmap, imap, i, cand, st.X, st.NG, st.NS, st.WO, st.FOOT, cp, cn, cE, cR,
                          cgr, cgt, st.Ls, st.Ds, st.ST, st.CT, st.PH, st.heap_d2, st.heap_idx, rays_c)
        st.cache.insert(cp, cn, cE, cR, cgr, cgt)
        st.candidates += m
        r = int(rays_c.sum())
        st.record_rays += r
        return r

    def warmup(self, ctx, st):
        """Every kernel once on one pixel and no candidate (the compile probe)."""
        prm = ctx.params
        one = slice(0, 1)
        nothing = empty_map()
        _camera_pass(ctx.arrays, ctx.cam, ctx.smp, prm, st.cache.arrays, 0, st.LP[one], st.ok[one], st.X[one],
                     st.NG[one], st.NS[one], st.WO[one], st.MAT[one], st.BETA[one], st.FOOT[one], st.covered[one],
                     st.E[one], st.tested[one], st.rays_px[one], st.rec)
        _query_pass(st.cache.arrays, prm, np.zeros(0, np.int64), st.X, st.NG, st.NS, st.WO, st.covered, st.E,
                    st.tested)
        self._add_records(ctx, st, 0, np.zeros(0, np.int64), nothing, nothing)
        _caustic_pass(ctx.arrays, nothing, 1.0, st.ok[one], st.X[one], st.NG[one], st.NS[one], st.WO[one],
                      st.MAT[one], st.BETA[one], st.CA[one], st.need[one], st.out_idx, st.stack)
        _shade(ctx.arrays, st.ok[one], st.MAT[one], st.BETA[one], st.LP[one], st.E[one], st.CA[one],
               ctx.film.frame[one], ctx.film.frame_bad[one])
        if prm.kind != KIND_IC:
            ph = st.global_tracer.trace(1, 0)
            build_irradiance_map(ph, build_map(ph), IRRADIANCE_EVERY, prm.k, prm.max_d2)
        st.__init__(ctx)

    def iterate(self, ctx, st, i):
        return self._run(ctx, st, i, ctx.params.photons, ctx.params.caustic_photons)

    def finish(self, ctx, st):
        return None

    def extras(self, ctx, st):
        return {"records": len(st.cache), "candidates": st.candidates, "record_rays": st.record_rays,
                "cache": st.cache.records(), "photons_stored": st.photons_stored}


def _make(kind, name):
    photon_opts = ("photons", "k", "radius")
    combined_opts = ("caustic_photons", "alpha", "initial_radius")
    allowed = ("a", "rays", "gradients", "min_px", "max_px") + (photon_opts if kind != KIND_IC else ()) \
        + (combined_opts if kind == KIND_COMBINED else ())

    def make_params(frozen, opts):
        check_opts(opts, allowed, name)
        max_depth, rr_depth = resolve_depths(frozen, opts, name)
        a = positive_float(opts, "a", 0.3, name)
        if not a < 1.0:
            raise ValueError(f"{name}: a must lie in (0, 1), got {a!r} (Ward's accuracy: smaller is finer)")
        M, N = strata(positive_int(opts, "rays", 256, name, lo=3, hi=MAX_RECORD_RAYS))
        gradients = opts.get("gradients", True)
        if not isinstance(gradients, (bool, np.bool_)):
            raise ValueError(f"{name}: gradients must be True or False, got {gradients!r}")
        min_px = positive_float(opts, "min_px", 1.5, name)
        max_px = positive_float(opts, "max_px", 20.0, name)
        if max_px < min_px:
            raise ValueError(f"{name}: max_px ({max_px}) must not be below min_px ({min_px})")
        cam = frozen.camera
        pix_angle = 2.0 * float(cam.tan_half_y) / int(cam.height)
        R = scene_radius(frozen.arrays)
        radius = positive_float(opts, "radius", 0.05, name) * R
        alpha = positive_float(opts, "alpha", 2.0 / 3.0, name)
        if not alpha <= 1.0:
            raise ValueError(f"{name}: alpha must lie in (0, 1], got {alpha!r}")
        r0 = positive_float(opts, "initial_radius", 0.005, name) * R
        n_px = int(cam.width) * int(cam.height)
        nee = int(scene_features(frozen)["has_lights_for_nee"])
        return ICParams(kind, max_depth, rr_depth, nee, a, M, N, int(bool(gradients)), min_px, max_px, pix_angle,
                        positive_int(opts, "k", 50, name), radius * radius, alpha, r0 * r0,
                        positive_int(opts, "photons", 50_000, name), positive_int(opts, "caustic_photons", n_px, name))
    return make_params


_METHOD = ICMethod()
_SPP = "iterations: one camera sample per pixel each, and the records its visible points need"
registry.register(registry.Integrator(
    name="ic", render_pass=None, make_params=_make(KIND_IC, "ic"), unbiased=False,
    description="irradiance cache (Ward 1988, gradients of Ward & Heckbert 1992): direct light by NEE, indirect "
                "diffuse from records computed by path tracing, specular and glossy by PT (Lecture §16)",
    kind="iterative", method=_METHOD, spp_means=_SPP))
registry.register(registry.Integrator(
    name="ic-fg", render_pass=None, make_params=_make(KIND_IC_FG, "ic-fg"), unbiased=False,
    description="irradiance cache whose records final-gather into a global photon map (Jensen 2001 §9.3; "
                "Lecture §16)", kind="iterative", method=_METHOD, spp_means=_SPP))
registry.register(registry.Integrator(
    name="pm-fg-ic-ppm", render_pass=None, make_params=_make(KIND_COMBINED, "pm-fg-ic-ppm"), unbiased=False,
    description="the lecture's (PT + PM + FG + IC) + PPM for caustics: PT for specular and glossy, photon map + FG + "
                "IC for diffuse indirect, progressive caustic photons (Lecture §16)",
    kind="iterative", method=_METHOD, spp_means=_SPP + " and a caustic photon pass"))
