"""Progressive photon mapping: ``ppm``, ``sppm`` and ``pt-ppm`` (lecture §15).

A photon map with a fixed k or radius is biased for good; progressive photon mapping makes it
consistent by shrinking the gather radius as photons accumulate, so that both the bias (∝ r²)
and the noise (∝ 1/(N r²)) vanish. Each method keeps per pixel a **visible point** (the first
diffuse or glossy surface the eye reaches through specular bounces, :mod:`._photoncommon`), a
squared radius r², a photon count N and a flux τ, and runs iterations of

1. a camera pass: the visible point and the light it receives directly (emitters seen, then
   shadow rays + BSDF rays with MIS — photons carry only what arrives after ≥ 1 bounce);
2. a photon pass of ``photons`` paths (:mod:`raylab.photons.trace`), balanced into a kd-tree;
3. a gather: the M photons within r of the visible point and Φ = Σ f·ΔΦ over them
   (:func:`raylab.photons.gather.gather_radius`);
4. the statistics, by one of the two rules of the slide:

   * ``radius="local"`` (Hachisuka et al. 2008): N' = N + αM, r'² = r²·(N + αM)/(N + M),
     τ' = (τ + β·Φ)·r'²/r² — the image is L_direct + τ/(N_e π r²), N_e the photon paths emitted
     so far;
   * ``radius="global"`` (Knaus & Zwicker 2011): one sequence for every pixel,
     r²ᵢ₊₁/r²ᵢ = (i + α)/(i + 1) — each iteration is an independent photon-map image with its own
     radius and the image is their plain mean (the probabilistic view of PPM).

α (``alpha``, in (0, 1]; 1 keeps the radius fixed) defaults to 2/3. With the global sequence
r²ᵢ ∝ i^(α−1), so one iteration's variance grows as 1/r²ᵢ ∝ i^(1−α) and the mean of i iterations
has variance O(i^−α) and bias O(r²) = O(i^(α−1)): the mean squared error O(i^−α) + O(i^(2α−2))
falls fastest, as O(i^−2/3), when the two balance at α = 2/3 (Knaus & Zwicker 2011, §4);
Hachisuka et al. use 0.7. ``lectures/15_ppm.py`` shows the effect of α on the error curve.

The three methods differ in the camera pass:

``ppm``
    Hachisuka et al. 2008: one eye ray per pixel for the whole render (the jitter of sample 0,
    so edges alias: the limit is a point sample per pixel), and where it sees a diffuse surface
    directly, one fixed hit point. Hachisuka's eye pass splits the ray at glass into a tree of
    hit points; here the fixed eye ray picks its specular branches anew each iteration and the
    pixel's statistics follow the hit point it reaches (as in SPPM), which converges on glass
    without storing a tree (a single frozen branch would keep that branch's noise for ever).
    Direct light is re-estimated every iteration.
``sppm``
    Hachisuka & Jensen 2009: a new eye pass every iteration (new jitter: anti-aliasing, and
    glossy reflections and depth of field converge); the statistics stay per pixel.
``pt-ppm``
    The lecture's "PT + PPM for caustics": ``pt-mis`` renders everything except the caustic
    paths — … → diffuse or glossy vertex → specular⁺ → light, at any of the path's first
    ``MAX_RECORDS`` such vertices — which it drops, and a caustic-only photon map supplies
    exactly those: at the pixel's visible point with the progressive per-pixel radius, at the
    deeper vertices with the iteration's global radius (Knaus & Zwicker). No path is counted
    twice (:func:`raylab.integrators._pathcommon.trace_path_cut_caustics`). Measured on
    ``caustic`` (128², 10 s): without the deeper vertices (caustics seen after a diffuse bounce
    left to the path tracer) relMSE 1.2e-2, worse than pt-mis's 9.3e-3 for their fireflies;
    with them 7.3e-4.

Standard error: the per-iteration estimates (the direct light of the iteration plus its photons
at its radius) are committed to the film as batches; with ``radius="global"`` their mean is the
image and their spread its standard error. With ``"local"`` the image is the τ estimate and the
spread of the iteration estimates stands in for its error (it measures the noise, not the
shrinking bias). Deterministic: every pass is per pixel or per fixed chunk of photons.

Options: ``photons`` (paths per iteration, default W·H — pbrt-v4's default), ``radius``
(``"local"`` or ``"global"``), ``alpha`` (default 2/3), ``initial_radius`` (relative to the
scene's bounding-sphere radius; default 0.01, and 0.005 for ``pt-ppm``, whose photons draw only
sharp caustics — measured best on ``caustic`` among 0.0025, 0.005, 0.01, 0.03), ``pt_spp`` (``pt-ppm``: path-traced samples per
pixel per iteration, default 1).
"""
import math
from typing import NamedTuple

import numba
import numpy as np
from numba import prange

from raylab._jit import njit, pjit
from raylab.integrators import registry
from raylab.integrators._pathcommon import (REC_BETA, REC_COLS, REC_MAT, REC_NG, REC_NS, REC_P, REC_WO,
                                            trace_path_cut_caustics)
from raylab.integrators._photoncommon import direct_mis, visible_point
from raylab.integrators.common import camera_sample, check_opts, resolve_depths, scene_features
from raylab.integrators.photon import positive_float, positive_int, scene_radius
from raylab.integrators.subpath import get3, set3
from raylab.photons.gather import build_map, empty_map, gather_radius
from raylab.photons.kdtree import STACK
from raylab.photons.trace import FLAG_CAUSTIC, FLAGS_NOT_DIRECT, PhotonTracer

KIND_PPM = 0
KIND_SPPM = 1
KIND_PT_PPM = 2
RULES = {"local": 0, "global": 1}
GATHER_CAP0 = 1024
PIXEL_CHUNK = 64
MAX_RECORDS = 32
"""Diffuse or glossy vertices of a ``pt-ppm`` path whose caustics the photons supply; the
path tracer keeps the caustics of any vertex beyond them."""


class PPMParams(NamedTuple):
    """kind (``KIND_*``), max_depth, rr_depth, photons (paths per iteration), rule (0 local,
    1 global), alpha, r2_0 (initial squared radius, world units), pt_spp, nee (1 if the scene
    has emitters for shadow rays)."""
    kind: int
    max_depth: int
    rr_depth: int
    photons: int
    rule: int
    alpha: float
    r2_0: float
    pt_spp: int
    nee: int


class VisiblePoints(NamedTuple):
    """Per pixel: ok (1 if the pixel has a visible point), x, ng, ns, wo (N, 3), m, beta (N, 3),
    and ld (N, 3): what the camera pass found without photons (the emitters the eye saw on its
    way plus direct light, or the path tracer's estimate in ``pt-ppm``)."""
    ok: np.ndarray
    x: np.ndarray
    ng: np.ndarray
    ns: np.ndarray
    wo: np.ndarray
    m: np.ndarray
    beta: np.ndarray
    ld: np.ndarray


@pjit
def _eye_pass(scene, cam, smp, prm, index, ok, X, NG, NS, WO, MAT, BETA, LD, rays_px):
    """The eye pass of ``ppm`` / ``sppm`` in iteration ``index``: the visible points and the
    photon-free part of each pixel's estimate (emitters seen, direct light). ``ppm`` keeps its
    eye ray (the jitter of sample 0) and picks its specular branches anew.

    The ``VisiblePoints`` arrays come one by one: Numba's parallel loop writes into copies of
    the arrays of a tuple argument (measured: nothing written back), not into the arrays.
    """
    jitter_fixed = prm.kind == KIND_PPM
    for pixel in prange(ok.shape[0]):
        found, x, ng, ns, wo, m, beta, Le, dim, depth, rays, cut = visible_point(
            scene, cam, smp, pixel, index, prm.max_depth, 0 if jitter_fixed else index)
        if prm.max_depth >= 0 and depth >= prm.max_depth:
            found = False
        ok[pixel] = 1 if found else 0
        if found:
            set3(X, pixel, 0, x)
            set3(NG, pixel, 0, ng)
            set3(NS, pixel, 0, ns)
            set3(WO, pixel, 0, wo)
            MAT[pixel] = m
            set3(BETA, pixel, 0, beta)
            Ld, r_ = direct_mis(scene, smp, pixel, index, dim, x, ng, ns, wo, m)
            rays += r_
            Le = (Le[0] + beta[0] * Ld[0], Le[1] + beta[1] * Ld[1], Le[2] + beta[2] * Ld[2])
        set3(LD, pixel, 0, Le)
        rays_px[pixel] = rays


@pjit
def _pt_pass(scene, cam, smp, prm, pmap, index, r2_global, ok, X, NG, NS, WO, MAT, BETA, LD, rays_px, rec, out_idx,
             stack, need):
    """The eye pass of ``pt-ppm``: ``pt_spp`` path-traced samples per pixel without their
    caustics, the caustics of every recorded vertex but the pixel's visible point gathered
    from this iteration's caustic photons at the global radius (Knaus & Zwicker), and the
    visible point (the first vertex of sample 0) kept for the progressive gather."""
    for pixel in prange(ok.shape[0]):
        tid = numba.get_thread_id()
        rb = rec[tid]
        r = 0.0
        g = 0.0
        b = 0.0
        rays = 0
        ok[pixel] = 0
        need[pixel] = 0
        norm = pmap.inv_n / (math.pi * r2_global)
        for s in range(prm.pt_spp):
            j = index * prm.pt_spp + s
            o, d = camera_sample(cam, smp, pixel, j)
            L = trace_path_cut_caustics(scene, smp, pixel, j, o, d, prm.max_depth, prm.rr_depth, prm.nee, rb)
            r += L[0]
            g += L[1]
            b += L[2]
            rays += L[3]
            first = 0
            if s == 0 and L[4] > 0:
                ok[pixel] = 1
                set3(X, pixel, 0, get3(rb, 0, REC_P))
                set3(NG, pixel, 0, get3(rb, 0, REC_NG))
                set3(NS, pixel, 0, get3(rb, 0, REC_NS))
                set3(WO, pixel, 0, get3(rb, 0, REC_WO))
                MAT[pixel] = int(rb[0, REC_MAT])
                set3(BETA, pixel, 0, get3(rb, 0, REC_BETA))
                first = 1
            for v in range(first, L[4]):
                f, cnt, total = gather_radius(scene, pmap, int(rb[v, REC_MAT]), get3(rb, v, REC_P),
                                              get3(rb, v, REC_NG), get3(rb, v, REC_NS), get3(rb, v, REC_WO),
                                              r2_global, FLAG_CAUSTIC, out_idx[tid], stack[tid])
                if total > out_idx.shape[1]:
                    need[pixel] = max(need[pixel], total)
                beta = get3(rb, v, REC_BETA)
                r += beta[0] * f[0] * norm
                g += beta[1] * f[1] * norm
                b += beta[2] * f[2] * norm
        inv = 1.0 / prm.pt_spp
        set3(LD, pixel, 0, (r * inv, g * inv, b * inv))
        rays_px[pixel] = rays


@pjit
def _gather_pass(scene, pmap, vp, r2, mask, phi, M, need, out_idx, stack):
    """Φ and M at every visible point (``need`` > 0 where the buffer was too small)."""
    for pixel in prange(vp.ok.shape[0]):
        phi[pixel, 0] = 0.0
        phi[pixel, 1] = 0.0
        phi[pixel, 2] = 0.0
        M[pixel] = 0
        need[pixel] = 0
        if vp.ok[pixel] == 0:
            continue
        tid = numba.get_thread_id()
        f, cnt, total = gather_radius(scene, pmap, vp.m[pixel], get3(vp.x, pixel, 0), get3(vp.ng, pixel, 0),
                                      get3(vp.ns, pixel, 0), get3(vp.wo, pixel, 0), r2[pixel], mask, out_idx[tid],
                                      stack[tid])
        if total > out_idx.shape[1]:
            need[pixel] = total
            continue
        set3(phi, pixel, 0, f)
        M[pixel] = cnt


@njit
def _update(vp, phi, M, r2, N, tau, ld_sum, frame, frame_bad, n_emitted, rule, alpha, it):
    """Iteration ``it``'s estimate into ``frame`` and the radius statistics (module docstring)."""
    k_global = (it + 1 + alpha) / (it + 2)
    for p in range(frame.shape[0]):
        beta = get3(vp.beta, p, 0) if vp.ok[p] else (0.0, 0.0, 0.0)
        c = beta[0] * phi[p, 0], beta[1] * phi[p, 1], beta[2] * phi[p, 2]
        norm = 1.0 / (n_emitted * math.pi * r2[p])
        est = (vp.ld[p, 0] + c[0] * norm, vp.ld[p, 1] + c[1] * norm, vp.ld[p, 2] + c[2] * norm)
        if math.isfinite(est[0]) and math.isfinite(est[1]) and math.isfinite(est[2]):
            set3(frame, p, 0, est)
            for a in range(3):
                ld_sum[p, a] += vp.ld[p, a]
                tau[p, a] += c[a]
        else:
            frame_bad[p] += 1
        if rule == 0:
            if M[p] > 0:
                n_new = N[p] + alpha * M[p]
                shrink = n_new / (N[p] + M[p])
                N[p] = n_new
                r2[p] *= shrink
                for a in range(3):
                    tau[p, a] *= shrink
        else:
            r2[p] *= k_global


class PPMState:
    def __init__(self, ctx):
        prm = ctx.params
        n = ctx.film.n_pixels
        nthreads = numba.config.NUMBA_NUM_THREADS
        z3 = lambda: np.zeros((n, 3))  # noqa: E731
        self.vp = VisiblePoints(np.zeros(n, np.int8), z3(), z3(), z3(), z3(), np.zeros(n, np.int64), z3(), z3())
        self.r2 = np.full(n, prm.r2_0)
        self.N = np.zeros(n)
        self.tau = z3()
        self.ld_sum = z3()
        self.phi = z3()
        self.M = np.zeros(n, np.int64)
        self.need = np.zeros(n, np.int64)
        self.rays_px = np.zeros(n, np.int64)
        self.out_idx = np.zeros((nthreads, GATHER_CAP0), np.int64)
        self.stack = np.zeros((nthreads, STACK), np.int64)
        has_delta = scene_features(ctx.arrays)["has_delta_bsdfs"]
        self.rec = np.zeros((nthreads, MAX_RECORDS if has_delta else 0, REC_COLS))
        if prm.kind == KIND_PT_PPM:
            # caustic photons only, and none at all in a scene without specular surfaces
            self.tracer = PhotonTracer(ctx.arrays, ctx.smp, prm.max_depth, FLAG_CAUSTIC, caustic_only=True) \
                if has_delta else None
            self.mask = FLAG_CAUSTIC
            self.empty_map = empty_map()
        else:
            self.tracer = PhotonTracer(ctx.arrays, ctx.smp, prm.max_depth, FLAGS_NOT_DIRECT)
            self.mask = FLAGS_NOT_DIRECT
        self.n_emitted = 0
        self.iterations = 0
        self.photons_stored = 0


class PPMMethod:
    """The iterative method behind ``ppm``, ``sppm`` and ``pt-ppm`` (registry contract)."""

    def init_state(self, ctx):
        return PPMState(ctx)

    def _run(self, ctx, st, i, n_photons):
        prm = ctx.params
        rays = 0
        pmap = None
        if st.tracer is not None:
            ph = st.tracer.trace(n_photons, i)
            rays += ph.rays
            st.photons_stored = ph.pos.shape[0]
            pmap = build_map(ph)
        with numba.parallel_chunksize(PIXEL_CHUNK):     # pixels differ in cost: threads take chunks
            self._eye_side(ctx, st, i, pmap)
        rays += int(st.rays_px.sum())
        if pmap is not None:
            with numba.parallel_chunksize(PIXEL_CHUNK):
                self._with_room(st, lambda: _gather_pass(ctx.arrays, pmap, st.vp, st.r2, st.mask, st.phi, st.M,
                                                         st.need, st.out_idx, st.stack))
        else:
            st.phi[:] = 0.0
            st.M[:] = 0
        st.n_emitted += n_photons
        # the iteration's own estimate uses this pass's photons only (n_photons); the τ image uses all
        _update(st.vp, st.phi, st.M, st.r2, st.N, st.tau, st.ld_sum, ctx.film.frame, ctx.film.frame_bad,
                float(n_photons), prm.rule, prm.alpha, st.iterations)
        st.iterations += 1
        return rays

    def _eye_side(self, ctx, st, i, pmap):
        prm = ctx.params
        if prm.kind == KIND_PT_PPM:
            # the global radius of iteration i, for the caustics of the vertices after the first
            r2_global = prm.r2_0 * float(np.prod([(j + 1 + prm.alpha) / (j + 2) for j in range(st.iterations)]))
            vp = st.vp
            self._with_room(st, lambda: _pt_pass(
                ctx.arrays, ctx.cam, ctx.smp, prm, pmap if pmap is not None else st.empty_map, i, r2_global, vp.ok,
                vp.x, vp.ng, vp.ns, vp.wo, vp.m, vp.beta, vp.ld, st.rays_px, st.rec, st.out_idx, st.stack, st.need))
            # (a scene without specular surfaces has no caustics: its record buffer has no rows, so
            # the path tracer records and cuts nothing and pt-ppm is pt-mis)
        else:
            _eye_pass(ctx.arrays, ctx.cam, ctx.smp, prm, i, *st.vp, st.rays_px)

    @staticmethod
    def _with_room(st, kernel):
        """Run a gathering kernel until no query found more photons than ``out_idx`` holds."""
        while True:
            kernel()
            need = int(st.need.max())
            if need <= st.out_idx.shape[1]:
                return
            st.out_idx = np.zeros((st.out_idx.shape[0], max(need, 2 * st.out_idx.shape[1])), np.int64)

    def warmup(self, ctx, st):
        self._run(ctx, st, 0, 1)
        st.__init__(ctx)

    def iterate(self, ctx, st, i):
        return self._run(ctx, st, i, ctx.params.photons)

    def finish(self, ctx, st):
        if ctx.params.rule == 1 or st.iterations == 0:
            return None                     # the mean of the iterations (Knaus & Zwicker)
        image, stderr = ctx.film.estimate()[:2]
        h, w = ctx.film.height, ctx.film.width
        L = st.ld_sum / st.iterations + st.tau / (st.n_emitted * math.pi * st.r2[:, None])
        return L.reshape(h, w, 3), stderr

    def extras(self, ctx, st):
        return {"radius": np.sqrt(st.r2).reshape(ctx.film.height, ctx.film.width),
                "photons_stored": st.photons_stored}


def _make(kind, name):
    def make_params(frozen, opts):
        allowed = ("photons", "radius", "alpha", "initial_radius") + (("pt_spp",) if kind == KIND_PT_PPM else ())
        check_opts(opts, allowed, name)
        max_depth, rr_depth = resolve_depths(frozen, opts, name)
        n_px = int(frozen.camera.width) * int(frozen.camera.height)
        rule = opts.get("radius", "local")
        if rule not in RULES:
            raise ValueError(f"{name}: radius must be 'local' or 'global', got {rule!r}")
        alpha = positive_float(opts, "alpha", 2.0 / 3.0, name)
        if not alpha <= 1.0:
            raise ValueError(f"{name}: alpha must lie in (0, 1], got {alpha!r} (1 keeps the radius fixed)")
        r0 = positive_float(opts, "initial_radius", 0.005 if kind == KIND_PT_PPM else 0.01, name) \
            * scene_radius(frozen.arrays)
        nee = int(scene_features(frozen)["has_lights_for_nee"])
        return PPMParams(kind, max_depth, rr_depth, positive_int(opts, "photons", n_px, name), RULES[rule], alpha,
                         r0 * r0, positive_int(opts, "pt_spp", 1, name), nee)
    return make_params


_SPP = "iterations: an eye pass and a photon pass of photons paths (default one per pixel) each"
registry.register(registry.Integrator(
    name="ppm", render_pass=None, make_params=_make(KIND_PPM, "ppm"), unbiased=False,
    description="progressive photon mapping (Hachisuka 2008): fixed visible points, shrinking radius "
                "(Lecture §15)", kind="iterative", method=PPMMethod(), spp_means=_SPP, consistent=True))
registry.register(registry.Integrator(
    name="sppm", render_pass=None, make_params=_make(KIND_SPPM, "sppm"), unbiased=False,
    description="stochastic progressive photon mapping (Hachisuka & Jensen 2009): a new eye pass per "
                "iteration (Lecture §15)", kind="iterative", method=PPMMethod(), spp_means=_SPP, consistent=True))
registry.register(registry.Integrator(
    name="pt-ppm", render_pass=None, make_params=_make(KIND_PT_PPM, "pt-ppm"), unbiased=False,
    description="path tracing for everything but caustics, progressive photon mapping for those "
                "(Lecture §15, 'PT + PPM for caustics')", kind="iterative", method=PPMMethod(),
    spp_means="iterations: pt_spp path-traced samples per pixel and a caustic photon pass each",
    consistent=True))
