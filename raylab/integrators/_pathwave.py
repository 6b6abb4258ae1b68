"""The path tracer of ``_pathcommon`` with its rays traced in interleaved streams (issue 17).

Why. ``_trace`` follows one path at a time, so each of its rays is one traversal waiting on
memory at almost every level of a tree that outgrows the caches: on a 1.31 M-triangle mesh the
traversal is 64 % of pt-mis's time (README, "Where a sample's time goes"). The BVH's
interleaved traversal (:func:`raylab.accel.wide.traverse4_stream`) keeps 16 rays in flight and
overlaps their misses, 2.3–3.2× a ray at a time on incoherent rays in such a tree; a path
tracer serves it only if it has many rays to give at once.

How (a path batch, "wavefront" in the sense of Laine et al. 2013 on one CPU thread). A thread
keeps ``SLOTS`` paths of its block of pixels in flight, their state in rows of scratch arrays.
One step traces the next ray of every live path as one stream; shades every hit in slot order
(emission, the next-event sample, the next direction and Russian roulette: the helpers of
``_trace``, so the arithmetic is the same); traces the shadow rays of the step as a second,
any-hit stream; adds the contributions of the unoccluded ones; and puts the next path of the
block into each slot whose path has ended. A finished path's radiance is kept by its number in
the block and the block's samples are added to the film in the order ``_trace``'s pass adds
them, so the image is bit-identical to the one-path-at-a-time pass (and so the same at any
thread count): the random numbers are indexed by (pixel, sample, dimension), a path's
contributions are summed in the same order, and the interleaved traversal makes the same tests
in the same order as the single-ray one.

When: on request (``render(..., wavefront=True)``, ``PathParams.wave``), for scenes without
SDF objects (the stream traversal tests the BVH's primitives only). It is not the default
because it did not pay where it was meant to: on the 1.31 M-triangle mesh of
``benchmarks/bench_mesh.py`` (diffuse, one area light, 512²) and on ``teapot-in-stadium`` at
subdivisions 8 it traced as many samples per second as the one-path pass (0.75 / 0.71 against
0.68 / 0.76 M samples/s on one thread, alternating; 0.95–1.12× on two threads in four runs of
``bench_mesh.py``, within this machine's drift). A path tracer's rays
there are not the random rays of ``raylab bench-accel``: camera rays are coherent, a bounce
leaves from the node its incoming ray just visited and most rays that leave the mesh meet the
ground's two triangles or the sky, so a ray at a time is not waiting on memory and its
traversal time is node visits, which interleaving does not remove. It stays as the measured
alternative, bit-identical, for scenes whose rays are incoherent inside a tree that outgrows
the caches, and as the batch that packet-traced camera rays would start from.

References
----------
.. [1] S. Laine, T. Karras, T. Aila, "Megakernels Considered Harmful: Wavefront Path Tracing
       on GPUs", HPG 2013.
.. [2] R. Barringer, T. Akenine-Möller, "Dynamic Ray Stream Traversal", ACM TOG 33(4), 2014.
"""
from typing import NamedTuple

import numba
import numpy as np

from raylab._jit import block_size, njit, parallel_blocks, take_block
from raylab.accel.bvh import trace_stream
from raylab.core.intrinsics import fetch_add
from raylab.core.vec import hadamard, madd, neg
from raylab.geometry.offset import offset_ray_origin
from raylab.geometry.primitives import surface_at
from raylab.integrators._pathcommon import (FIRST_BOUNCE_DIM, DIMS_PER_BOUNCE, STRATEGY_MIS, STRATEGY_NEE,
                                            implicit_weight, nee_sample, roulette, sample_next)
from raylab.integrators.common import accumulate, camera_sample
from raylab.integrators.subpath import get3, set3
from raylab.lights.sample import emitted, env_radiance
from raylab.materials.bsdf import mat_is_delta
from raylab.sampling.sampler import sample_prefix

SLOTS = 64
"""Paths in flight per thread: four of the interleaved traversal's 16 rays in flight per live
path stage, so that the stream stays full while paths end at different depths."""

# float state of a slot (columns of WaveScratch.fs)
F_O, F_D, F_BETA, F_L, F_PREV_P, F_C = 0, 3, 6, 9, 12, 15
F_ETA2, F_PREV_PDF = 18, 19
NF = 20
# integer state of a slot (columns of WaveScratch.ist)
I_PATH, I_PIXEL, I_INDEX, I_DEPTH, I_DIM, I_RAYS, I_PREV_DELTA, I_ALL_DELTA, I_DONE = range(9)
NI = 9


class WaveScratch(NamedTuple):
    """Scratch of :func:`path_pass_wave`; row ``w`` of every array belongs to the thread that
    drew ``w``, and no value in it outlives a block.

    fs, ist : (T, SLOTS, NF) float64, (T, SLOTS, NI) int64   state of the paths in the slots
    ro, rd, rt0, rt1 : (T, SLOTS, 3), (T, SLOTS)             a stream of rays (closest hits, then shadow rays)
    hp, ht, hb1, hb2 : (T, SLOTS)                            its hits
    rslot : (T, SLOTS) int64                                 the slot of each ray
    res : (T, cap, 3) float64, res_rays : (T, cap) int64     each finished path of the block, by number
    """
    fs: np.ndarray
    ist: np.ndarray
    ro: np.ndarray
    rd: np.ndarray
    rt0: np.ndarray
    rt1: np.ndarray
    hp: np.ndarray
    ht: np.ndarray
    hb1: np.ndarray
    hb2: np.ndarray
    rslot: np.ndarray
    res: np.ndarray
    res_rays: np.ndarray


def wave_scratch(threads, cap):
    """:class:`WaveScratch` for ``threads`` threads and blocks of at most ``cap`` paths."""
    T, S = threads, SLOTS
    return WaveScratch(np.zeros((T, S, NF)), np.zeros((T, S, NI), np.int64), np.zeros((T, S, 3)),
                       np.zeros((T, S, 3)), np.zeros((T, S)), np.zeros((T, S)), np.zeros((T, S), np.int64),
                       np.zeros((T, S)), np.zeros((T, S)), np.zeros((T, S)), np.zeros((T, S), np.int64),
                       np.zeros((T, cap, 3)), np.zeros((T, cap), np.int64))


@njit(inline="always")
def _start(cam, smp, prm, pix, start, n, lo, q, j, fs, ist):
    """Put path ``q`` of the block (pixel ``pix[lo + q // n]``, its sample ``q % n`` of this pass)
    into slot ``j``, at its camera ray; as ``_trace`` starts a path."""
    k = lo + q // n
    pixel = pix[k]
    index = start[k] + q % n
    o, d = camera_sample(cam, smp, pixel, index)
    set3(fs, j, F_O, o)
    set3(fs, j, F_D, d)
    set3(fs, j, F_BETA, (1.0, 1.0, 1.0))
    set3(fs, j, F_L, (0.0, 0.0, 0.0))
    set3(fs, j, F_PREV_P, o)
    set3(fs, j, F_C, (0.0, 0.0, 0.0))
    fs[j, F_ETA2] = 1.0
    fs[j, F_PREV_PDF] = 0.0
    ist[j, I_PATH] = q
    ist[j, I_PIXEL] = pixel
    ist[j, I_INDEX] = index
    ist[j, I_DEPTH] = 0
    ist[j, I_DIM] = FIRST_BOUNCE_DIM
    ist[j, I_RAYS] = 0
    ist[j, I_PREV_DELTA] = 1
    ist[j, I_ALL_DELTA] = 1
    ist[j, I_DONE] = 0


@njit(inline="always")
def _shade(scene, smp, prm, strategy, j, prim, t, b1, b2, fs, ist):
    """One vertex of the path in slot ``j`` at its ray's hit: the body of ``_trace``'s loop
    after ``intersect``, with the shadow ray left to the caller. Sets ``I_DONE`` when the path
    ends here; returns ``(shadow, ps, wi, tmax)``, the contribution in the slot's ``F_C``."""
    do_nee = strategy >= STRATEGY_NEE and prm.nee != 0
    do_mis = strategy == STRATEGY_MIS and prm.nee != 0
    pixel = ist[j, I_PIXEL]
    index = ist[j, I_INDEX]
    pre = sample_prefix(smp, pixel, index)
    dim = ist[j, I_DIM]
    depth = ist[j, I_DEPTH]
    prev_delta = ist[j, I_PREV_DELTA] != 0
    all_delta = ist[j, I_ALL_DELTA] != 0
    o = get3(fs, j, F_O)
    d = get3(fs, j, F_D)
    beta = get3(fs, j, F_BETA)
    prev_p = get3(fs, j, F_PREV_P)
    prev_pdf = fs[j, F_PREV_PDF]
    no = (False, o, d, 0.0)
    if prim < 0:
        env = scene.env_em
        if env >= 0:
            w = implicit_weight(scene, env, do_nee, do_mis, prev_delta, all_delta, prev_pdf, prev_p,
                                madd(prev_p, d, 1.0), neg(d), d)
            if w > 0.0:
                Le = env_radiance(scene, d)
                fs[j, F_L] += beta[0] * Le[0] * w
                fs[j, F_L + 1] += beta[1] * Le[1] * w
                fs[j, F_L + 2] += beta[2] * Le[2] * w
        ist[j, I_DONE] = 1
        return no
    p, ng, ns, uv = surface_at(scene, prim, o, d, t, b1, b2)
    wo = neg(d)
    e = np.int64(scene.prim_light[prim])
    if e >= 0:
        w = implicit_weight(scene, e, do_nee, do_mis, prev_delta, all_delta, prev_pdf, prev_p, p, ng, d)
        if w > 0.0:
            Le = emitted(scene, e, p, ng, wo)
            fs[j, F_L] += beta[0] * Le[0] * w
            fs[j, F_L + 1] += beta[1] * Le[1] * w
            fs[j, F_L + 2] += beta[2] * Le[2] * w
    if prm.max_depth >= 0 and depth + 1 >= prm.max_depth:
        ist[j, I_DONE] = 1
        return no
    m = scene.prim_mat[prim]
    out = no
    if do_nee and not mat_is_delta(scene, m):
        shadow, ps, wi, tmax, c = nee_sample(scene, smp, pre, pixel, index, dim, p, ng, ns, wo, m, beta, do_mis)
        if shadow:
            ist[j, I_RAYS] += 1
            set3(fs, j, F_C, c)
            out = (True, ps, wi, tmax)
    ok, wi, weight, pdf_w, s_delta, eta = sample_next(scene, smp, pre, pixel, index, dim, strategy, m, wo, ng, ns)
    if not ok:
        ist[j, I_DONE] = 1
        return out
    beta = hadamard(beta, weight)
    eta2 = fs[j, F_ETA2] * (eta * eta)
    depth += 1
    alive, beta = roulette(smp, pre, pixel, index, dim, beta, eta2, depth, prm.rr_depth)
    if not alive:
        ist[j, I_DONE] = 1
        return out
    set3(fs, j, F_O, offset_ray_origin(p, ng, wi))
    set3(fs, j, F_D, wi)
    set3(fs, j, F_BETA, beta)
    set3(fs, j, F_PREV_P, p)
    fs[j, F_ETA2] = eta2
    fs[j, F_PREV_PDF] = pdf_w
    ist[j, I_PREV_DELTA] = 1 if s_delta else 0
    ist[j, I_ALL_DELTA] = 1 if (all_delta and s_delta) else 0
    ist[j, I_DEPTH] = depth
    ist[j, I_DIM] = dim + DIMS_PER_BOUNCE
    return out


@njit(_nrt=False)
def _wave_block(scene, cam, smp, prm, pix, start, n, lo, hi, acc_sum, acc_sq, acc_bad, acc_rays, fs, ist, ro, rd,
                rt0, rt1, hp, ht, hb1, hb2, rslot, res, res_rays):
    """The samples ``start[k] … start[k] + n − 1`` of the pixels ``pix[lo:hi]``, ``SLOTS`` paths
    at a time (module docstring), added to the accumulators in ``_block_samples``' order."""
    strategy = prm.strategy
    total = (hi - lo) * n
    nxt = 0
    live = 0
    for j in range(SLOTS):
        ist[j, I_PATH] = -1
    if prm.max_depth == 0:               # Mitsuba: no segment, no light
        for q in range(total):
            for a in range(3):
                res[q, a] = 0.0
            res_rays[q] = 0
        nxt = total
    for j in range(SLOTS):
        if nxt < total:
            _start(cam, smp, prm, pix, start, n, lo, nxt, j, fs, ist)
            nxt += 1
            live += 1
    while live > 0:
        # every path in a slot has a ray to trace: one closest-hit stream
        na = 0
        for j in range(SLOTS):
            if ist[j, I_PATH] >= 0:
                for a in range(3):
                    ro[na, a] = fs[j, F_O + a]
                    rd[na, a] = fs[j, F_D + a]
                rt0[na] = 0.0
                rt1[na] = np.inf
                rslot[na] = j
                ist[j, I_RAYS] += 1
                na += 1
        trace_stream(scene, ro, rd, rt0, rt1, 0, na, hp, ht, hb1, hb2, False, False)
        # shade in slot order; the shadow rays replace the traced rays in the stream arrays (ray
        # r's hit is read before shadow ray ns <= r is written)
        ns = 0
        for r in range(na):
            j = rslot[r]
            shadow, ps, wi, tmax = _shade(scene, smp, prm, strategy, j, hp[r], ht[r], hb1[r], hb2[r], fs, ist)
            if shadow:
                for a in range(3):
                    ro[ns, a] = ps[a]
                    rd[ns, a] = wi[a]
                rt0[ns] = 0.0
                rt1[ns] = tmax
                rslot[ns] = j
                ns += 1
        if ns > 0:
            trace_stream(scene, ro, rd, rt0, rt1, 0, ns, hp, ht, hb1, hb2, True, False)
            for r in range(ns):
                if hp[r] < 0:
                    j = rslot[r]
                    for a in range(3):
                        fs[j, F_L + a] += fs[j, F_C + a]
        # finished paths give their slot to the next path of the block
        for j in range(SLOTS):
            if ist[j, I_PATH] >= 0 and ist[j, I_DONE] != 0:
                q = ist[j, I_PATH]
                for a in range(3):
                    res[q, a] = fs[j, F_L + a]
                res_rays[q] = ist[j, I_RAYS]
                ist[j, I_PATH] = -1
                live -= 1
                if nxt < total:
                    _start(cam, smp, prm, pix, start, n, lo, nxt, j, fs, ist)
                    nxt += 1
                    live += 1
    for q in range(total):
        pixel = pix[lo + q // n]
        accumulate(acc_sum, acc_sq, acc_bad, pixel, (res[q, 0], res[q, 1], res[q, 2]))
        acc_rays[pixel] += res_rays[q]


@njit(_nrt=False)
def _wave_blocks(scene, cam, smp, prm, pix, start, n, counter, size, acc_sum, acc_sq, acc_bad, acc_rays, scr,
                 worker):
    w = fetch_add(worker, 0, 1)
    lo, hi = take_block(counter, size, pix.shape[0])
    while lo < hi:
        _wave_block(scene, cam, smp, prm, pix, start, n, lo, hi, acc_sum, acc_sq, acc_bad, acc_rays, scr.fs[w],
                    scr.ist[w], scr.ro[w], scr.rd[w], scr.rt0[w], scr.rt1[w], scr.hp[w], scr.ht[w], scr.hb1[w],
                    scr.hb2[w], scr.rslot[w], scr.res[w], scr.res_rays[w])
        lo, hi = take_block(counter, size, pix.shape[0])


_SCRATCH = {}   # (threads, cap) -> WaveScratch of the last pass, reused by the next


def path_pass_wave(scene, cam, smp, params, pix, start, n, acc_sum, acc_sq, acc_bad, acc_rays):
    """Render pass (registry contract) of the PT variants with the rays of each thread's paths
    traced in streams; the same image as ``_pathcommon``'s pass, bit for bit."""
    threads = numba.get_num_threads()
    cap = block_size(pix.shape[0]) * int(n)
    key = (threads, cap)
    scr = _SCRATCH.get(key)
    if scr is None:
        _SCRATCH.clear()
        scr = _SCRATCH[key] = wave_scratch(threads, cap)
    parallel_blocks(_wave_blocks, pix.shape[0], (scene, cam, smp, params, pix, start, int(n)),
                    (acc_sum, acc_sq, acc_bad, acc_rays, scr, np.zeros(1, dtype=np.int64)))


path_pass_wave.kernel = _wave_blocks
