"""Photon tracing (lecture §14): photons leave the lights, bounce by Russian roulette, and are stored.

A photon path starts like a light sub-path (:func:`raylab.lights.sample.sample_emission`: the
emitter chosen by its power Φ, a point on it, a direction), carrying β = Le·|cos|/(pdf_a·pdf_w),
whose expectation is the scene's total emitted power; divided by the number N of paths emitted,
each photon carries ΔΦ = β/N. It travels as an ordinary ray. Where it hits a surface with a
diffuse or glossy lobe it is **stored** — on every such hit, so one path leaves several photons —
and then it is continued or absorbed by the slide's Russian roulette, which does not change its
power:

    ξ ∈ [0, d] → diffuse reflection,  ξ ∈ (d, d + s] → specular reflection,  ξ ∈ (d + s, 1] → absorption,

with d and s the material's diffuse and specular reflectances. Here the BSDF sampler
(:func:`raylab.materials.bsdf.bsdf_sample`, importance mode) first picks a lobe with its own
probabilities and returns the lobe's weight w = f·|cos|/pdf; the photon then survives with
probability q = max(β ⊙ w) / max(β) and continues with β ⊙ w / q (:func:`photon_roulette`). For
a grey material this is exactly the slide (the lecture material picks lobe k with probability
P_k/ΣP and survives with ΣP, so the joint probability of a diffuse bounce is P_d = d) and the
power is unchanged; for a coloured albedo it is Jensen's rule (*Realistic Image Synthesis Using
Photon Mapping*, 2001, §5.2): the probabilities are the **max** over RGB, and the photon's
colour is filtered by ρ/max(ρ) while its largest channel keeps its power. Max, not the average,
because the average can exceed a channel's survival need and give a photon more power than it
had (E[β'] = β ⊙ w whatever q is, but q < max(β⊙w)/max(β) makes channels grow).

Each stored photon carries a flag: ``FLAG_DIRECT`` (first hit after the light),
``FLAG_CAUSTIC`` (only specular bounces before: light → specular⁺ → here) and ``FLAG_INDIRECT``
(at least one diffuse or glossy bounce before). The **global** map holds all of them, the
**caustic** map those flagged caustic; a method that computes direct light by shadow rays reads
the other two only. There is no volume map: raylab has no participating media.

Determinism: paths are traced in parallel in fixed chunks of ``CHUNK_PHOTONS``; each chunk
writes its photons into its own slice of a buffer, and the slices are concatenated in chunk
order (:func:`compact`), so the photon list is identical for a seed at any thread count. A
chunk that overflows its slice is reported and the pass re-runs with slices twice as large.
"""
from typing import NamedTuple

import numba
import numpy as np
from numba import prange

from raylab._jit import njit, pjit
from raylab.accel.bvh import intersect
from raylab.core.vec import dot, max_comp, neg
from raylab.geometry.offset import offset_ray_origin
from raylab.geometry.primitives import surface_at
from raylab.lights.sample import sample_emission
from raylab.materials.bsdf import bsdf_sample, mat_has_nondelta
from raylab.sampling.sampler import sample_1d, sample_2d
from raylab.sampling.streams import EMISSION_DIMS, LIGHT_DIM0, LIGHT_DIMS_PER_BOUNCE, PHOTON_STREAM0

CHUNK_PHOTONS = 256
UNLIMITED_BOUNCES = 1024
"""Bounce limit when ``max_depth`` is unlimited; the roulette (q ≤ max albedo < 1 in any
physical scene) makes a path that long vanishingly rare, and one that reaches it is counted."""

FLAG_DIRECT = 1
FLAG_CAUSTIC = 2
FLAG_INDIRECT = 4
FLAGS_ALL = FLAG_DIRECT | FLAG_CAUSTIC | FLAG_INDIRECT
FLAGS_NOT_DIRECT = FLAG_CAUSTIC | FLAG_INDIRECT


class Photons(NamedTuple):
    """The photons of one pass, in emission order (chunk by chunk).

    pos (N, 3) float32 relative to ``origin`` (float64 (3,), the centre of the scene's bounds:
    a float32 coordinate far from the world origin would round a small scene's photons
    together — a box of size 1e-3 at 1e5 lies within 2 float32 ulps), power (N, 3) float32 (β of the path at the hit: divide by ``n_emitted``
    for ΔΦ), wi (N, 3) float32 (unit direction back towards where the photon came from),
    flag (N,) int8, n_emitted (int: photon paths traced), rays (int), truncated (int: paths cut
    by the bounce limit), nrm (N, 3) float32: the surface's geometric normal on the side the
    photon arrived from, or an empty array when the tracer was not asked for normals
    (``PhotonTracer(store_normals=True)``: Christensen's precomputed irradiance needs them).
    """
    pos: np.ndarray
    power: np.ndarray
    wi: np.ndarray
    flag: np.ndarray
    n_emitted: int
    rays: int
    truncated: int
    origin: np.ndarray
    nrm: np.ndarray = np.zeros((0, 3), np.float32)


@njit(inline="always")
def photon_roulette(beta, w, u):
    """The slide's roulette for a photon of power ``beta`` whose sampled lobe has weight ``w``.

    Returns (alive, beta'): the photon survives with q = min(max(β ⊙ w)/max(β), 1) and carries
    β ⊙ w / q, so E[β'] = β ⊙ w (unbiased) and, while q < 1, max(β') = max(β): the power is not
    changed, only filtered by the colour of the surface.
    """
    b = (beta[0] * w[0], beta[1] * w[1], beta[2] * w[2])
    bmax = max_comp(beta)
    if not bmax > 0.0:
        return False, b
    q = min(max_comp(b) / bmax, 1.0)
    if not (q > 0.0 and u < q):
        return False, b
    inv = 1.0 / q
    return True, (b[0] * inv, b[1] * inv, b[2] * inv)


@njit(_nrt=False)
def trace_photon(scene, smp, path, index, max_depth, store_mask, caustic_only, origin, pos, power, wi, flag, nrm,
                 base, k, cap):
    """Trace photon path ``path`` of pass ``index`` and store its photons from slot base + k on.

    ``store_mask`` selects the flags that are kept (``FLAG_*`` bits); ``caustic_only`` stops a
    path at its first non-specular bounce, after which it can never carry a caustic photon
    (nothing computed that the caustic map does not need). Returns (k, rays, overflow, truncated): the
    new count, rays traced, 1 if the slice was full (the photon was dropped), 1 if the bounce
    limit cut the path. ``nrm`` receives the normals when it has rows (else it is not written).
    """
    stream = PHOTON_STREAM0 + path
    dim = LIGHT_DIM0
    u_sel = sample_1d(smp, stream, index, dim)
    u1, u2 = sample_2d(smp, stream, index, dim + 1)
    u3, u4 = sample_2d(smp, stream, index, dim + 3)
    ok, e, p, n, w, Le, pdf_a, pdf_dir = sample_emission(scene, u_sel, u1, u2, u3, u4)
    if not ok or not pdf_a > 0.0 or not pdf_dir > 0.0:
        return k, 0, 0, 0
    c = abs(dot(n, w)) / (pdf_a * pdf_dir)
    beta = (Le[0] * c, Le[1] * c, Le[2] * c)
    # an area light's photon leaves its surface; point lights and the disk of a light at
    # infinity have none to leave (sample_emission returns n = w for them)
    o = offset_ray_origin(p, n, w) if scene.em_prim[e] >= 0 else p
    d = w
    dim += EMISSION_DIMS
    rays = 0
    overflow = 0
    all_specular = True        # every bounce so far was a delta lobe
    limit = max_depth if max_depth >= 0 else UNLIMITED_BOUNCES
    for depth in range(limit):
        prim, t, b1, b2 = intersect(scene, o, d, 0.0, np.inf)
        rays += 1
        if prim < 0:
            return k, rays, overflow, 0
        x, ng, ns, uv = surface_at(scene, prim, o, d, t, b1, b2)
        wo = neg(d)
        m = scene.prim_mat[prim]
        if mat_has_nondelta(scene, m):
            f = FLAG_DIRECT if depth == 0 else (FLAG_CAUSTIC if all_specular else FLAG_INDIRECT)
            if (f & store_mask) != 0:
                if k < cap:
                    j = base + k
                    for a in range(3):
                        pos[j, a] = x[a] - origin[a]
                        power[j, a] = beta[a]
                        wi[j, a] = wo[a]
                    flag[j] = f
                    if nrm.shape[0] > 0:
                        side = 1.0 if dot(ng, wo) >= 0.0 else -1.0
                        for a in range(3):
                            nrm[j, a] = side * ng[a]
                    k += 1
                else:
                    overflow = 1
        # ---- the slide's roulette: a lobe, then survival without a change of power ----
        u_lobe = sample_1d(smp, stream, index, dim)
        v1, v2 = sample_2d(smp, stream, index, dim + 1)
        ok, wnext, weight, pdf_w, is_delta, eta = bsdf_sample(scene, m, wo, ng, ns, u_lobe, v1, v2, 1)
        if not ok or (caustic_only and not is_delta):
            return k, rays, overflow, 0       # a caustic pass ends at the first non-specular bounce
        alive, beta = photon_roulette(beta, weight, sample_1d(smp, stream, index, dim + 3))
        if not alive:
            return k, rays, overflow, 0
        all_specular = all_specular and is_delta
        o = offset_ray_origin(x, ng, wnext)
        d = wnext
        dim += LIGHT_DIMS_PER_BOUNCE
    return k, rays, overflow, 1 if max_depth < 0 else 0


@pjit
def _photon_chunks(scene, smp, n_paths, index, max_depth, store_mask, caustic_only, origin, pos, power, wi, flag,
                   nrm, cap, count, rays_c, over_c, trunc_c):
    for c in prange(count.shape[0]):
        k = 0
        rays = 0
        over = 0
        trunc = 0
        base = c * cap
        for j in range(c * CHUNK_PHOTONS, min(n_paths, (c + 1) * CHUNK_PHOTONS)):
            k, r, o, t = trace_photon(scene, smp, j, index, max_depth, store_mask, caustic_only, origin, pos,
                                      power, wi, flag, nrm, base, k, cap)
            rays += r
            over |= o
            trunc += t
        count[c] = k
        rays_c[c] = rays
        over_c[c] = over
        trunc_c[c] = trunc


@njit
def compact(pos, power, wi, flag, nrm, cap, count):
    """Concatenate the chunks' slices in chunk order: the deterministic photon list."""
    total = 0
    for c in range(count.shape[0]):
        total += count[c]
    P = np.empty((total, 3), dtype=np.float32)
    F = np.empty((total, 3), dtype=np.float32)
    W = np.empty((total, 3), dtype=np.float32)
    G = np.empty(total, dtype=np.int8)
    N = np.empty((total if nrm.shape[0] > 0 else 0, 3), dtype=np.float32)
    j = 0
    for c in range(count.shape[0]):
        for i in range(c * cap, c * cap + count[c]):
            P[j] = pos[i]
            F[j] = power[i]
            W[j] = wi[i]
            G[j] = flag[i]
            if nrm.shape[0] > 0:
                N[j] = nrm[i]
            j += 1
    return P, F, W, G, N


class PhotonTracer:
    """Photon passes over one scene, reusing their buffers between passes.

    Parameters
    ----------
    arrays : SceneArrays
    smp : Sampler
    max_depth : int
        Segments per photon path (Mitsuba's convention, as the path tracers: the segment from
        the light is the first), −1 unlimited.
    store_mask : int
        ``FLAG_*`` bits of the photons to keep.
    caustic_only : bool
        Stop every path at its first diffuse or glossy bounce (a caustic-map pass).
    per_path : int
        Initial buffer slots per photon path (doubled on overflow).
    store_normals : bool
        Also store each photon's surface normal (``Photons.nrm``, 12 more bytes per photon).
    """

    def __init__(self, arrays, smp, max_depth, store_mask=FLAGS_ALL, caustic_only=False, per_path=4,
                 store_normals=False):
        self.arrays = arrays
        self.smp = smp
        self.max_depth = int(max_depth)
        self.store_mask = int(store_mask)
        self.caustic_only = bool(caustic_only)
        self.store_normals = bool(store_normals)
        self.cap = CHUNK_PHOTONS * (1 if caustic_only else per_path)
        self._buf = None
        lo = np.asarray(arrays.bounds_lo, np.float64)
        hi = np.asarray(arrays.bounds_hi, np.float64)
        c = 0.5 * (lo + hi)
        self.origin = c if np.all(np.isfinite(c)) else np.zeros(3)

    def _alloc(self, n_chunks):
        if self._buf is None or self._buf[0].shape[0] < n_chunks * self.cap:
            size = n_chunks * self.cap
            self._buf = (np.empty((size, 3), np.float32), np.empty((size, 3), np.float32),
                         np.empty((size, 3), np.float32), np.empty(size, np.int8),
                         np.empty((size if self.store_normals else 0, 3), np.float32))
        return self._buf

    def trace(self, n_paths, index):
        """Trace ``n_paths`` photon paths of pass ``index`` -> :class:`Photons`."""
        n_paths = int(n_paths)
        n_chunks = max((n_paths + CHUNK_PHOTONS - 1) // CHUNK_PHOTONS, 1)
        count = np.zeros(n_chunks, np.int64)
        rays_c = np.zeros(n_chunks, np.int64)
        over_c = np.zeros(n_chunks, np.int64)
        trunc_c = np.zeros(n_chunks, np.int64)
        while True:
            pos, power, wi, flag, nrm = self._alloc(n_chunks)
            with numba.parallel_chunksize(1):
                _photon_chunks(self.arrays, self.smp, n_paths, int(index), self.max_depth, self.store_mask,
                               self.caustic_only, (self.origin[0], self.origin[1], self.origin[2]), pos, power, wi,
                               flag, nrm, self.cap, count, rays_c, over_c, trunc_c)
            if not over_c.any():
                break
            self.cap *= 2          # a chunk stored more photons than its slice holds: re-run, larger
        P, F, W, G, N = compact(pos, power, wi, flag, nrm, self.cap, count)
        return Photons(P, F, W, G, n_paths, int(rays_c.sum()), int(trunc_c.sum()), self.origin, N)
