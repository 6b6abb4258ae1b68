"""``pssmlt`` over bidirectional path tracing (``bidirectional=True``; lecture §12–13).

Kelemen et al. [1]_ ran their chains over BDPT, as Mitsuba's ``pssmlt`` does by default: a point
u of primary sample space is a camera sub-path *and* a light sub-path (``bdpt_sample``, every
(s, t) strategy, power heuristic). Its even columns hold the camera dimensions, its odd ones the
light sub-path's (``pss_column``), and both are mutated. The contribution of u is not one
pixel's value but a set of records — the camera-side estimate at the film position of
dimensions 0–1, and the light-tracing splats (t = 1) wherever the light vertices project — and
the target is the sum of their luminances, f(u) = Σᵢ Y(cᵢ). Every record of a state is splatted
with weight c/f as in ``raylab.integrators.mlt``; with ``bdpt``'s own normalisation (n_light =
W·H, ``cam_scale`` 1: ``bdpt_params``) W·H times a point's records is an unbiased estimate of the
image, so the image is b · W·H / M · Σ w · c/f exactly as over ``pt-mis``.

The mutations: a large step with probability ``large_step``; the **lens perturbation** with
probability ``lens`` — Kelemen's step of the film position alone (dimensions 0–1, up to
``lens_s2``), every other number kept, so the light sub-path stays where it was and the
connections to it follow the moved camera vertex (Veach's lens perturbation [3]_, in primary
sample space: symmetric, so the acceptance is still min(1, f(ȳ)/f(x̄))); else Kelemen's small
step of every column, the camera's and the light's. A mixture of symmetric kernels with fixed
probabilities is itself a symmetric kernel.

What differs from the chains over ``pt-mis``:

* a state has several records, so the current state's are kept per chain (``cur_pix``, ``cur_rgb``,
  ``cur_n``; a capacity that grows when a longer one is accepted);
* the current state's expected-value weight (1 − a per step) is accumulated and splatted once,
  when the state changes or the segment ends — the same sum, far fewer records;
* a chain stops early in a segment when its record slice is full, and every chain resumes from its
  own step (``tpos``) in the next round; a step that cannot be completed (its records would not
  fit) is not made and is redone after the buffers grow: a step's numbers are a function of
  (chain, step) alone, so redoing it gives the same step, and the image is bit-identical for a
  seed at any thread count.

References
----------
.. [1] C. Kelemen, L. Szirmay-Kalos, G. Antal, F. Csonka, "A simple and robust mutation strategy
   for the Metropolis light transport algorithm", Computer Graphics Forum 21(3), 2002.
.. [2] W. Jakob, Mitsuba 0.6 documentation, ``pssmlt`` (``bidirectional``, default true).
.. [3] E. Veach, PhD thesis, Stanford, 1997, §11.4.3 (lens perturbations).
"""
import math

import numba
import numpy as np
from numba import prange

from raylab._jit import njit, pjit
from raylab.camera import generate_ray
from raylab.core.rng import uniform01
from raylab.estimators.metropolis import acceptance
from raylab.integrators._mltcommon import N_STATS, ST_BAD, ST_RAYS, ST_TRUNC, TAG_COIN, _dim_of_column
from raylab.integrators.bdpt import STRATEGIES_ALL, BDPTParams, bdpt_sample
from raylab.integrators.subpath import NF, NI, subpath_capacity
from raylab.sampling.pss import large_step, small_step
from raylab.sampling.sampler import sample_2d
from raylab.sampling.streams import MLT_STREAM0

_ONE_SAMPLE = np.ones(1, dtype=np.int64)
"""``bdpt_sample``'s camera samples per pixel in a chain: one everywhere (a global, so a constant
of the compiled kernels)."""
SLOT0 = 8
"""Initial records a chain's current state may hold (grown on demand)."""
SEGMENT_RECORDS = 512
"""Initial records a chain may write in one segment (grown on demand; at least 4 slots)."""


def bdpt_params(prm, arrays, cam):
    """``BDPTParams`` of the chains' paths: ``bdpt``'s own (all strategies, n_light = W·H,
    ``cam_scale`` 1). A point of the film-wide primary sample space is one light path and one camera
    sample at a uniform film position, W·H light paths per camera sample of a pixel, as in ``bdpt``:
    the MIS weights and the splats' 1/n_light are the same."""
    return BDPTParams(prm.max_depth, prm.rr_depth, STRATEGIES_ALL, int(cam.width) * int(cam.height), 1.0,
                      1 if int(arrays.env_em) >= 0 else 0,
                      subpath_capacity(prm.max_depth, True), subpath_capacity(prm.max_depth, False), 0, 1)


@njit(_nrt=False)
def bdpt_at(scene, cam, smp, bprm, stream, index, cv, cvi, lv, lvi, spix, srgb, sbase, scap, strat):
    """BDPT at a point of primary sample space (film position from dimensions 0–1 over the whole
    film): its records in ``spix``/``srgb`` from ``sbase`` on — record 0 the camera-side estimate
    at the film position's pixel, then the light-tracing splats — ``scap`` >= the light
    sub-path's capacity + 1, so they always fit.

    Returns (n, f, rays, bad, truncated): the records, f = Σ Y(record) (0 for a non-finite or
    negative one, flagged ``bad``), the rays traced, 1 if a sub-path hit its vertex capacity.
    """
    W = cam.width
    H = cam.height
    u0, u1 = sample_2d(smp, stream, index, np.int64(0))
    fx = u0 * W
    fy = u1 * H
    px = min(max(int(fx), 0), W - 1)
    py = min(max(int(fy), 0), H - 1)
    pixel = py * W + px
    o, d = generate_ray(cam, fx, fy)
    r, g, b, k, rays, trunc = bdpt_sample(scene, cam, smp, bprm, _ONE_SAMPLE, pixel, stream, index, o, d, cv, cvi, lv,
                                          lvi, spix, srgb, sbase, 1, scap, strat)
    spix[sbase] = pixel
    srgb[sbase, 0] = r
    srgb[sbase, 1] = g
    srgb[sbase, 2] = b
    n = min(k, scap)
    f = 0.0
    bad = 0
    for j in range(sbase, sbase + n):
        rr = srgb[j, 0]
        gg = srgb[j, 1]
        bb = srgb[j, 2]
        if not (rr >= 0.0 and gg >= 0.0 and bb >= 0.0 and math.isfinite(rr + gg + bb)):
            bad = 1
        f += 0.212671 * rr + 0.715160 * gg + 0.072169 * bb
    if bad or not (math.isfinite(f) and f > 0.0):
        f = 0.0
    return n, f, rays, bad, trunc


@pjit
def bootstrap_bdpt(scene, cam, smp, bprm, n, fb, rays, cv, cvi, lv, lvi, spix, srgb, scap, strat):
    """f of ``n`` independent points (stream ``MLT_STREAM0 + j``, index 0): the bootstrap."""
    for j in prange(n):
        tid = numba.get_thread_id()
        res = bdpt_at(scene, cam, smp, bprm, MLT_STREAM0 + j, np.int64(0), cv[tid], cvi[tid], lv[tid], lvi[tid],
                      spix, srgb, tid * scap, scap, strat)
        fb[j] = res[1]
        rays[j] = res[2]


@pjit
def start_chains_bdpt(scene, cam, smp, bprm, n, src_stream, u, cur, fx, cur_pix, cur_rgb, cur_n, wcur, stats,
                      cv, cvi, lv, lvi, spix, srgb, scap, strat):
    """Row ``c < n`` starts at bootstrap point ``src_stream[c]`` (index 0): its numbers in the state
    columns, its records re-traced into the chain's current slot — when they fit (``cur_n[c]``
    larger than the slot: the caller grows the slots and starts again)."""
    K = cur_pix.shape[0] // cur.shape[0]
    for c in prange(n):
        tid = numba.get_thread_id()
        s = src_stream[c]
        row = u[c]
        for col in range(row.shape[0]):
            row[col] = uniform01(smp.seed, s, 0, _dim_of_column(col))
        sb = tid * scap
        nr, f, ry, bad, tr = bdpt_at(scene, cam, smp, bprm, s, np.int64(0), cv[tid], cvi[tid], lv[tid], lvi[tid],
                                     spix, srgb, sb, scap, strat)
        cur[c] = c
        fx[c] = f
        wcur[c] = 0.0
        cur_n[c] = nr
        if nr <= K:
            for j in range(nr):
                cur_pix[c * K + j] = spix[sb + j]
                for ch in range(3):
                    cur_rgb[c * K + j, ch] = srgb[sb + j, ch]
        stats[c, ST_RAYS] += ry
        stats[c, ST_BAD] += bad
        stats[c, ST_TRUNC] += tr


@njit(inline="always")
def _flush_current(cur_pix, cur_rgb, cn, cb, w, rec_pix, rec_rgb, k):
    # the current state's records, each times its accumulated weight
    for j in range(cn):
        rec_pix[k] = cur_pix[cb + j]
        rec_rgb[k, 0] = w * cur_rgb[cb + j, 0]
        rec_rgb[k, 1] = w * cur_rgb[cb + j, 1]
        rec_rgb[k, 2] = w * cur_rgb[cb + j, 2]
        k += 1
    return k


@njit(_nrt=False)
def chain_steps_bdpt(scene, cam, smp, prm, bprm, c, n_rows, t0, t1, u, cur, fx, cur_pix, cur_rgb, cur_n, wcur,
                     stats, cv, cvi, lv, lvi, spix, srgb, sbase, scap, strat, rec_pix, rec_rgb, base, cap, scale):
    """Steps ``t0 ..`` of chain ``c`` towards ``t1`` (rows ``c`` and ``c + n_rows`` of ``u``: its
    state and its proposal), as ``_mltcommon.chain_steps`` with the mutations of the module
    docstring; records go to ``rec_*[base ..]``, at most ``cap``.

    Returns (records, step reached, slot needed, slice needed): it stops before a step whose
    records would not fit in the slice (then "slice needed" > ``cap`` if even an empty slice is
    too small) or whose accepted state would not fit in the slot (then "slot needed" is its size).
    The current state's accumulated weight is always flushed before it returns.
    """
    K = cur_pix.shape[0] // n_rows
    cb = c * K
    s_mut = np.uint64(smp.seed)
    s_coin = s_mut ^ TAG_COIN
    k = base
    need_slot = 0
    need_buf = 0
    t = t0
    while t < t1:
        cr = cur[c]
        pr = cr + n_rows if cr < n_rows else cr - n_rows
        xi = uniform01(s_coin, c, t, 0)
        large = xi < prm.p_large
        lens = (not large) and xi < prm.p_large + prm.p_lens
        if large:
            large_step(u[pr], s_mut, c, t)
        elif lens:
            xc = u[cr]
            xp = u[pr]
            for j in range(xc.shape[0]):
                xp[j] = xc[j]
            small_step(xc[0:3:2], xp[0:3:2], s_mut, c, t, prm.s1, prm.s2_lens)
        else:
            small_step(u[cr], u[pr], s_mut, c, t, prm.s1, prm.s2)
        n, fy, ry, bad, tr = bdpt_at(scene, cam, smp, bprm, pr, t, cv, cvi, lv, lvi, spix, srgb, sbase, scap, strat)
        stats[c, ST_RAYS] += ry
        a = acceptance(fx[c], fy, 1.0, 1.0)
        accept = uniform01(s_coin, c, t, 1) < a
        cn = cur_n[c]
        if accept and n > K:                  # the new state would not fit its slot: grow, redo
            need_slot = n
            break
        room = n + cn + max(n, cn)            # proposal, flush on acceptance, the final flush
        if k - base + room > cap:
            if k == base:
                need_buf = room
            break
        # ---- the step is made: statistics, RECORDSAMPLE, the decision ----
        stats[c, ST_BAD] += bad
        stats[c, ST_TRUNC] += tr
        kind = 0 if large else (2 if lens else 1)
        stats[c, 2 * kind] += 1.0
        stats[c, 2 * kind + 1] += a
        if prm.expected:
            if a > 0.0:
                w = scale * a / fy
                for j in range(sbase, sbase + n):
                    rec_pix[k] = spix[j]
                    rec_rgb[k, 0] = w * srgb[j, 0]
                    rec_rgb[k, 1] = w * srgb[j, 1]
                    rec_rgb[k, 2] = w * srgb[j, 2]
                    k += 1
            if a < 1.0 and fx[c] > 0.0:
                wcur[c] += scale * (1.0 - a) / fx[c]
        if accept:
            if wcur[c] > 0.0:
                k = _flush_current(cur_pix, cur_rgb, cn, cb, wcur[c], rec_pix, rec_rgb, k)
            wcur[c] = 0.0
            cur[c] = pr
            fx[c] = fy
            cur_n[c] = n
            for j in range(n):
                cur_pix[cb + j] = spix[sbase + j]
                cur_rgb[cb + j, 0] = srgb[sbase + j, 0]
                cur_rgb[cb + j, 1] = srgb[sbase + j, 1]
                cur_rgb[cb + j, 2] = srgb[sbase + j, 2]
        if not prm.expected and fx[c] > 0.0:
            wcur[c] += scale / fx[c]
        t += 1
    if wcur[c] > 0.0:
        k = _flush_current(cur_pix, cur_rgb, cur_n[c], cb, wcur[c], rec_pix, rec_rgb, k)
        wcur[c] = 0.0
    return k - base, t, need_slot, need_buf


@pjit
def run_chains_bdpt(scene, cam, smp, prm, bprm, n, t1, u, cur, fx, cur_pix, cur_rgb, cur_n, wcur, stats, cv, cvi, lv,
                    lvi, spix, srgb, scap, strat, rec_pix, rec_rgb, cap, count, tpos, need_slot, need_buf, scale):
    """One round: every chain ``c < n`` that has not reached ``t1`` continues from ``tpos[c]``
    into records ``c·cap ..``; ``count``, ``tpos`` and the needs are updated."""
    n_rows = np.int64(u.shape[0] // 2)
    for c in prange(n):
        ci = np.int64(c)          # a signed index: mixed with a uint64 prange index, ints become floats
        count[ci] = 0
        if tpos[ci] >= t1:
            continue
        tid = numba.get_thread_id()
        k, t, ns, nb = chain_steps_bdpt(scene, cam, smp, prm, bprm, ci, n_rows, tpos[ci], t1, u, cur, fx, cur_pix,
                                        cur_rgb, cur_n, wcur, stats, cv[tid], cvi[tid], lv[tid], lvi[tid], spix, srgb,
                                        tid * scap, scap, strat, rec_pix, rec_rgb, ci * cap, cap, scale)
        count[ci] = k
        tpos[ci] = t
        need_slot[ci] = ns
        need_buf[ci] = nb


class BidirChains:
    """``ChainState``'s interface (``sampler``, ``bootstrap``, ``start``, ``run``) for chains over
    BDPT: per-thread sub-path scratch, every chain's current records, the segment slices."""

    def __init__(self, ctx, n_rows, n_cols):
        prm = ctx.params
        self.bprm = bdpt_params(prm, ctx.arrays, ctx.cam)
        nthreads = numba.config.NUMBA_NUM_THREADS
        self.cv = np.zeros((nthreads, self.bprm.cap_c, NF))
        self.cvi = np.zeros((nthreads, self.bprm.cap_c, NI), dtype=np.int64)
        self.lv = np.zeros((nthreads, self.bprm.cap_l, NF))
        self.lvi = np.zeros((nthreads, self.bprm.cap_l, NI), dtype=np.int64)
        self.scap = self.bprm.cap_l + 1
        self.spix = np.zeros(nthreads * self.scap, dtype=np.int64)
        self.srgb = np.zeros((nthreads * self.scap, 3))
        self.strat = np.zeros((1, 1, 3))
        self.n_rows = n_rows
        self.u = np.zeros((2 * n_rows, max(n_cols, 1)))
        self.cur = np.zeros(n_rows, dtype=np.int64)
        self.fx = np.zeros(n_rows)
        self.wcur = np.zeros(n_rows)
        self.cur_n = np.zeros(n_rows, dtype=np.int64)
        self.stats = np.zeros((n_rows, N_STATS))
        self.tpos = np.zeros(n_rows, dtype=np.int64)
        self.need_slot = np.zeros(n_rows, dtype=np.int64)
        self.need_buf = np.zeros(n_rows, dtype=np.int64)
        self.count = np.zeros(n_rows, dtype=np.int64)
        self._slots(SLOT0)
        self._slices(SEGMENT_RECORDS)

    def _slots(self, K):
        old = getattr(self, "cur_pix", None)
        pix = np.zeros(self.n_rows * K, dtype=np.int64)
        rgb = np.zeros((self.n_rows * K, 3))
        if old is not None:
            K0 = old.shape[0] // self.n_rows
            pix.reshape(self.n_rows, K)[:, :K0] = old.reshape(self.n_rows, K0)
            rgb.reshape(self.n_rows, K, 3)[:, :K0] = self.cur_rgb.reshape(self.n_rows, K0, 3)
        self.cur_pix, self.cur_rgb, self.K = pix, rgb, K

    def _slices(self, cap):
        self.cap = max(int(cap), 4 * self.K)
        self.rec_pix = np.zeros(self.n_rows * self.cap, dtype=np.int64)
        self.rec_rgb = np.zeros((self.n_rows * self.cap, 3))
        self.base = np.arange(self.n_rows, dtype=np.int64) * self.cap

    def _grow(self, n):
        """Larger slots and slices for the needs the last round reported."""
        ns = int(self.need_slot[:n].max(initial=0))
        if ns > self.K:
            self._slots(1 << (ns - 1).bit_length())
        nb = int(self.need_buf[:n].max(initial=0))
        if nb > self.cap or self.cap < 4 * self.K:
            self._slices(max(nb, self.cap))

    def sampler(self, seed):
        from raylab.sampling.sampler import make_pss_sampler
        return make_pss_sampler(self.u, seed)

    def bootstrap(self, ctx, smp, n, fb, rays):
        bootstrap_bdpt(ctx.arrays, ctx.cam, smp, self.bprm, n, fb, rays, self.cv, self.cvi, self.lv, self.lvi,
                       self.spix, self.srgb, self.scap, self.strat)

    def start(self, ctx, smp, n, src):
        while True:
            start_chains_bdpt(ctx.arrays, ctx.cam, smp, self.bprm, n, src, self.u, self.cur, self.fx, self.cur_pix,
                              self.cur_rgb, self.cur_n, self.wcur, self.stats, self.cv, self.cvi, self.lv, self.lvi,
                              self.spix, self.srgb, self.scap, self.strat)
            need = int(self.cur_n[:n].max(initial=0))
            if need <= self.K:
                return
            self.stats[:n] = 0.0
            self._slots(1 << (need - 1).bit_length())
            self._slices(self.cap)

    def run(self, ctx, smp, n, t0, t1, scale, sink):
        """Steps t0 .. t1-1 of chains 0 .. n-1, in rounds; ``sink(self, n)`` takes every round's
        records (in chain order)."""
        self.tpos[:n] = t0
        while True:
            self.need_slot[:n] = 0
            self.need_buf[:n] = 0
            with numba.parallel_chunksize(1):     # chains differ in cost: threads take them one by one
                run_chains_bdpt(ctx.arrays, ctx.cam, smp, ctx.params, self.bprm, n, t1, self.u, self.cur, self.fx,
                                self.cur_pix, self.cur_rgb, self.cur_n, self.wcur, self.stats, self.cv, self.cvi,
                                self.lv, self.lvi, self.spix, self.srgb, self.scap, self.strat, self.rec_pix,
                                self.rec_rgb, self.cap, self.count, self.tpos, self.need_slot, self.need_buf, scale)
            sink(self, n)
            if int(self.tpos[:n].min(initial=t1)) >= t1:
                return
            self._grow(n)
