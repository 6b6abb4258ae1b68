"""Light tracing: paths from the lights, every vertex connected to the eye (lecture §12).

``lt`` traces ``light_paths`` light sub-paths per iteration (one per pixel by default) from the
emitters, sampled by power (``sample_emission``), continued by the adjoint BSDF with Russian
roulette (:func:`raylab.integrators.subpath.light_subpath`), and connects every vertex that is
not a delta surface to the pinhole: a visible vertex adds β·f·|cos θ|·W_e·cos θ_cam/d² / N to
the pixel it projects to (:func:`raylab.camera.sample_camera_connection`), and a visible point
of an area light adds its emitted radiance the same way, so lights seen directly appear too.
[Lafortune & Willems 1993; Veach 1997 §10.2 (the t = 1 strategies); Mitsuba's ``ptracer``.]

What it renders well: caustics on diffuse surfaces seen directly (light → glass → floor → eye),
which a path tracer finds only by chance. What it cannot render: anything the camera sees
through a mirror or glass (the eye would have to be hit by a specular bounce: a path of
probability zero), delta lights seen directly, and the environment seen directly. Glossy
surfaces are noisy. ``lectures/12_light_tracing_bdpt.py`` shows both sides.

Deterministic splatting: light paths are traced in chunks of ``CHUNK_PATHS``, which the threads
take one by one from a shared counter (:func:`raylab._jit.parallel_blocks`); each chunk records
its splats, and the records are added to the frame in chunk order
(:mod:`raylab.film`), so the image is bit-identical for a seed at any thread count.

References
----------
.. [1] E. Lafortune, Y. Willems, "Bi-directional path tracing", Compugraphics 1993.
.. [2] E. Veach, PhD thesis, Stanford, 1997, §10.2.
"""
from typing import NamedTuple

import numba
import numpy as np

from raylab._jit import njit, parallel_blocks, take_block
from raylab.accel.bvh import occluded
from raylab.camera import sample_camera_connection
from raylab.core.intrinsics import fetch_add
from raylab.core.vec import dot
from raylab.film import SplatBuffer, add_splat_records, push_splat
from raylab.geometry.offset import offset_ray_origin
from raylab.integrators import registry
from raylab.integrators.bdpt import _connect_to_camera
from raylab.integrators.common import check_opts, resolve_depths
from raylab.integrators.subpath import (BETA, EM, MAT, NF, NG, NI, P, PRIM, TYPE, V_SURFACE, get3, light_subpath,
                                        subpath_capacity)
from raylab.lights.sample import SHADOW_EPS, emitter_is_delta_dir, emitter_is_delta_pos
from raylab.materials.bsdf import mat_is_delta
from raylab.sampling.streams import LIGHT_DIM0, LIGHT_STREAM0

CHUNK_PATHS = 256


class LTParams(NamedTuple):
    """max_depth (segments, -1 unlimited), rr_depth, n_light (light paths per iteration), cap_l
    (vertex capacity of a light sub-path)."""
    max_depth: int
    rr_depth: int
    n_light: int
    cap_l: int


@njit(_nrt=False)
def lt_path(scene, cam, smp, prm, path, index, lv, li, rec_pix, rec_rgb, base, k, cap):
    """Light path ``path`` of iteration ``index``: trace it and record its splats.

    Returns (k, rays, truncated).
    """
    # np.int64: not a literal, or the sampler would compile once more for it
    nl, rays, trunc = light_subpath(scene, smp, LIGHT_STREAM0 + path, index, np.int64(LIGHT_DIM0), lv, li,
                                    prm.cap_l, prm.rr_depth)
    if nl == 0:
        return k, rays, trunc
    # ---- the light itself, seen by the eye (an area light's emitted radiance) ----
    e = li[0, EM]
    if not (emitter_is_delta_pos(scene, e) or emitter_is_delta_dir(scene, e)) and li[0, PRIM] >= 0:
        x = get3(lv, 0, P)
        n = get3(lv, 0, NG)
        ok, fx, fy, wi, dist, t_vis, imp = sample_camera_connection(cam, x)
        if ok:
            c = dot(n, wi)
            if c > 0.0:
                rays += 1
                if not occluded(scene, offset_ray_origin(x, n, wi), wi, 0.0, t_vis * (1.0 - SHADOW_EPS)):
                    b = get3(lv, 0, BETA)
                    kk = c * imp / prm.n_light
                    pixel = min(int(fy), cam.height - 1) * cam.width + min(int(fx), cam.width - 1)
                    k = push_splat(rec_pix, rec_rgb, base, k, cap, pixel, b[0] * kk, b[1] * kk, b[2] * kk)
    # ---- every non-delta surface vertex, seen by the eye ----
    for s in range(2, nl + 1):
        if prm.max_depth >= 0 and s > prm.max_depth:
            break
        qs = s - 1
        if li[qs, TYPE] != V_SURFACE or mat_is_delta(scene, li[qs, MAT]):
            continue
        ok, pixel, c, r_ = _connect_to_camera(scene, cam, lv, li, qs, prm.n_light)
        rays += r_
        if ok:
            k = push_splat(rec_pix, rec_rgb, base, k, cap, pixel, c[0], c[1], c[2])
    return k, rays, trunc


@njit(_nrt=False)
def _lt_blocks(scene, cam, smp, prm, n_paths, index, lv, li, rec_pix, rec_rgb, rec_base, cap, counter, size, rec_count,
               rays_c, trunc_c, worker):
    """One thread's share of an iteration (:func:`raylab._jit.parallel_blocks`): chunk after
    chunk of light paths from the shared ``counter``, with the scratch sub-path of the row
    ``worker`` hands it."""
    w = fetch_add(worker, 0, 1)
    lvt = lv[w]
    lit = li[w]
    lo, hi = take_block(counter, size, rec_count.shape[0])
    while lo < hi:
        for c in range(lo, hi):
            k = 0
            rays = 0
            trunc = 0
            for j in range(c * CHUNK_PATHS, min(n_paths, (c + 1) * CHUNK_PATHS)):
                k, ry, tr = lt_path(scene, cam, smp, prm, j, index, lvt, lit, rec_pix, rec_rgb, rec_base[c], k, cap)
                rays += ry
                trunc += tr
            rec_count[c] = k
            rays_c[c] = rays
            trunc_c[c] = trunc
        lo, hi = take_block(counter, size, rec_count.shape[0])


class LTState:
    def __init__(self, ctx):
        prm = ctx.params
        nthreads = numba.config.NUMBA_NUM_THREADS
        self.lv = np.zeros((nthreads, prm.cap_l, NF))
        self.li = np.zeros((nthreads, prm.cap_l, NI), dtype=np.int64)
        self.n_chunks = (prm.n_light + CHUNK_PATHS - 1) // CHUNK_PATHS
        self.splats = SplatBuffer(self.n_chunks, CHUNK_PATHS * 4)
        self.rays_c = np.zeros(self.n_chunks, dtype=np.int64)
        self.trunc_c = np.zeros(self.n_chunks, dtype=np.int64)
        self.truncated = 0


class LTMethod:
    """The iterative method behind ``lt`` (registry contract)."""

    def init_state(self, ctx):
        return LTState(ctx)

    def _run(self, ctx, st, n_paths, index):
        n_chunks = (n_paths + CHUNK_PATHS - 1) // CHUNK_PATHS

        def kernel(rec_pix, rec_rgb, base, cap, count):
            parallel_blocks(_lt_blocks, n_chunks,
                            (ctx.arrays, ctx.cam, ctx.smp, ctx.params, n_paths, index, st.lv, st.li, rec_pix, rec_rgb,
                             base[:n_chunks], cap),
                            (count[:n_chunks], st.rays_c[:n_chunks], st.trunc_c[:n_chunks], np.zeros(1, dtype=np.int64)))

        with numba.parallel_chunksize(1):       # chunks are the unit of work: threads take them one by one
            rec_pix, rec_rgb, base, count = st.splats.run(kernel)
        add_splat_records(ctx.film.frame, ctx.film.frame_bad, rec_pix, rec_rgb, base[:n_chunks], count[:n_chunks])
        st.truncated += int(st.trunc_c[:n_chunks].sum())
        return int(st.rays_c[:n_chunks].sum())

    def warmup(self, ctx, st):
        self._run(ctx, st, 1, 0)
        st.truncated = 0

    def iterate(self, ctx, st, i):
        return self._run(ctx, st, ctx.params.n_light, i)

    def finish(self, ctx, st):
        if st.truncated:
            import warnings
            warnings.warn(f"lt: {st.truncated} light paths reached the vertex capacity and were cut",
                          RuntimeWarning, stacklevel=3)
        return None

    def extras(self, ctx, st):
        """``{"truncated": light paths cut at the vertex capacity}``, as bdpt's."""
        return {"truncated": st.truncated}


def make_lt_params(frozen, opts):
    """``LTParams`` from the scene settings and ``opts`` (``max_depth``, ``rr_depth``,
    ``light_paths``: light paths per iteration, default one per pixel)."""
    check_opts(opts, ("light_paths",), "lt")
    max_depth, rr_depth = resolve_depths(frozen, opts, "lt")
    n = opts.get("light_paths")
    if n is None:
        n = int(frozen.camera.width) * int(frozen.camera.height)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or int(n) < 1:
        raise ValueError(f"lt: light_paths must be a positive integer, got {n!r}")
    return LTParams(max_depth, rr_depth, int(n), subpath_capacity(max_depth, False))


registry.register(registry.Integrator(
    name="lt", render_pass=None, make_params=make_lt_params, unbiased=True,
    description="light tracing: light paths connected to the eye and splatted; no specular chains seen by "
                "the camera (Lecture §12)",
    kind="iterative", method=LTMethod(), misses=("specular-seen", "env-seen", "delta-light-seen"),
    spp_means="iterations: light_paths light paths each (default one per pixel)"))
