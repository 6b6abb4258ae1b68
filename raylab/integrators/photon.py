"""``pm``: Jensen's two-pass photon map with final gathering (lecture §14).

Pass 1 traces photons (:mod:`raylab.photons.trace`) into a **global** map (every photon stored
on a diffuse or glossy surface) and a **caustic** map (light → specular⁺ → diffuse photons, from
a pass of its own that stops every path at its first diffuse bounce). Pass 2 traces camera rays to
their visible points (:mod:`raylab.integrators._photoncommon`) and splits the radiance there as
Jensen does (*Realistic Image Synthesis Using Photon Mapping*, 2001, §9):

* emitters seen directly or in mirrors, and **direct light** by shadow rays and BSDF rays with
  MIS (``direct_mis``);
* **caustics** always from the caustic map (the k-NN estimate, ``caustic_k`` photons);
* **indirect diffuse** light either by **final gathering** (``fg=True``, the default): ``fg_rays``
  BSDF-sampled rays from the visible point, followed through specular bounces to their first
  diffuse hit, where the global map's full radiance estimate is read; or by **direct
  visualisation** of the global map at the visible point (``fg=False``), reading only the photons
  that bounced off a diffuse surface before (the others are the direct and caustic terms above).

No light path is counted twice: a final-gather ray that reaches an emitter (directly: the BSDF
half of the MIS direct term; or through glass: a caustic) adds nothing.

``pm`` is biased (the density estimate blurs over the k nearest photons) and, with its fixed
``k``, not consistent: more iterations average away the noise, not the blur. Each iteration
traces a new photon map and one camera sample per pixel, so the iterations are independent and
the standard error comes from their batch means. ``ppm`` / ``sppm`` (:mod:`raylab.integrators.ppm`)
are the consistent relatives.

Options: ``photons`` (global photon paths per iteration, default W·H), ``caustic_photons``
(paths of the caustic pass, default ``photons``; 0 uses the global pass's caustic photons),
``k`` (default 50) and ``caustic_k`` (default 50) photons per estimate, ``radius`` and
``caustic_radius`` (maximum gather radii, relative to the scene's bounding-sphere radius:
Mitsuba 0.6's ``globalLookupRadius`` 0.05 and ``causticLookupRadius`` 0.0125), ``fg`` (default
True), ``fg_rays`` (default 4), ``filter`` (``"box"`` or ``"cone"``).
"""
import math
from typing import NamedTuple

import numba
import numpy as np
from numba import prange

from raylab._jit import njit, pjit
from raylab.accel.bvh import intersect
from raylab.core.vec import dot, hadamard, neg
from raylab.film import set_frame_pixel
from raylab.geometry.offset import offset_ray_origin
from raylab.geometry.primitives import surface_at
from raylab.integrators import registry
from raylab.integrators._photoncommon import direct_mis, visible_point
from raylab.integrators.common import check_opts, resolve_depths, scene_features
from raylab.lights.sample import emitted, env_radiance
from raylab.materials.bsdf import bsdf_sample, mat_has_nondelta
from raylab.scene.arrays import MAT_DIFFUSE
from raylab.photons.gather import FILTERS, build_map, estimate_knn
from raylab.photons.irradiance import lookup_irradiance
from raylab.photons.trace import FLAG_CAUSTIC, FLAG_INDIRECT, FLAGS_ALL, PhotonTracer
from raylab.sampling.sampler import sample_1d, sample_2d

FG_DIM0 = 1 << 15
"""First sample dimension of the final-gather rays: FG ray j's bounce b uses the three
dimensions from FG_DIM0 + 3·(j·FG_CHAIN + b) (below ``LIGHT_DIM0``)."""
FG_CHAIN = 16
"""Specular bounces a final-gather ray may take before it reaches a diffuse surface."""
MAX_FG_RAYS = 512


class PMParams(NamedTuple):
    """max_depth (segments of photon paths and camera paths, −1 unlimited), photons and
    caustic_photons (paths per iteration), k and caustic_k, max_d2 and caustic_max_d2 (squared
    maximum radii, world units), fg (0/1), fg_rays, filt (``FILTER_*``)."""
    max_depth: int
    photons: int
    caustic_photons: int
    k: int
    caustic_k: int
    max_d2: float
    caustic_max_d2: float
    fg: int
    fg_rays: int
    filt: int


@njit(_nrt=False)
def photon_radiance_along(scene, gmap, imap, use_imap, smp, stream, index, dim, p, n, wi, beta, max_depth, k, max_d2,
                          filt, count_emission, heap_d2, heap_idx):
    """β times the radiance arriving at ``p`` from direction ``wi``, read in the global photon map
    (full k-NN estimate, every photon) at the first diffuse or glossy surface along the ray,
    through up to ``FG_CHAIN`` delta bounces sampled with dimensions ``dim``, ``dim + 3``, ...

    ``count_emission``: add what the ray reaches of the emitters after one or more delta
    bounces (a caustic at ``p``); the first surface's own emission is never added (it is direct
    light at ``p``). ``use_imap``: on a Lambertian surface read ρ/π·E from the precomputed
    irradiance points ``imap`` (:mod:`raylab.photons.irradiance`) instead. Returns ((r, g, b),
    t of the first segment (inf if it escaped), rays).
    """
    r = 0.0
    g = 0.0
    b = 0.0
    t_first = np.inf
    rays = 0
    for bounce in range(FG_CHAIN):
        o = offset_ray_origin(p, n, wi)
        prim, t, b1, b2 = intersect(scene, o, wi, 0.0, np.inf)
        rays += 1
        if bounce == 0:
            t_first = t if prim >= 0 else np.inf
        if prim < 0:
            if count_emission and bounce > 0 and scene.env_em >= 0:
                Le = env_radiance(scene, wi)
                r += beta[0] * Le[0]
                g += beta[1] * Le[1]
                b += beta[2] * Le[2]
            break
        y, ngy, nsy, uv = surface_at(scene, prim, o, wi, t, b1, b2)
        woy = neg(wi)
        if count_emission and bounce > 0 and scene.prim_light[prim] >= 0:
            Le = emitted(scene, scene.prim_light[prim], y, ngy, woy)
            r += beta[0] * Le[0]
            g += beta[1] * Le[1]
            b += beta[2] * Le[2]
        my = scene.prim_mat[prim]
        if mat_has_nondelta(scene, my):
            found = False
            if use_imap and scene.mat_type[my] == MAT_DIFFUSE:
                side = 1.0 if dot(ngy, woy) >= 0.0 else -1.0
                found, E = lookup_irradiance(imap, y, (side * ngy[0], side * ngy[1], side * ngy[2]), max_d2, heap_d2,
                                             heap_idx)
                rho = scene.mat_param[my]
                L = (rho[0] * E[0] / math.pi, rho[1] * E[1] / math.pi, rho[2] * E[2] / math.pi)
            if not found:
                L, r2 = estimate_knn(scene, gmap, my, y, ngy, nsy, woy, k, max_d2, FLAGS_ALL, filt, heap_d2,
                                     heap_idx)
            r += beta[0] * L[0]
            g += beta[1] * L[1]
            b += beta[2] * L[2]
            break
        if max_depth >= 0 and bounce + 2 >= max_depth:
            break
        u_lobe = sample_1d(smp, stream, index, dim)
        u1, u2 = sample_2d(smp, stream, index, dim + 1)
        ok, wi, weight, pdf_w, is_delta, eta = bsdf_sample(scene, my, woy, ngy, nsy, u_lobe, u1, u2, 0)
        if not ok:
            break
        beta = hadamard(beta, weight)
        p = y
        n = ngy
        dim += 3
    return (r, g, b), t_first, rays


@njit(_nrt=False)
def final_gather(scene, gmap, prm, smp, pixel, index, x, ng, ns, wo, m, heap_d2, heap_idx):
    """Indirect light at the visible point by ``fg_rays`` BSDF rays read in the global map."""
    r = 0.0
    g = 0.0
    b = 0.0
    inv = 1.0 / prm.fg_rays
    for j in range(prm.fg_rays):
        dim = FG_DIM0 + 3 * j * FG_CHAIN
        u_lobe = sample_1d(smp, pixel, index, dim)
        u1, u2 = sample_2d(smp, pixel, index, dim + 1)
        ok, wi, weight, pdf_w, is_delta, eta = bsdf_sample(scene, m, wo, ng, ns, u_lobe, u1, u2, 0)
        if not ok or is_delta:
            continue              # a mixed material's delta lobe: not gathered (module _photoncommon)
        L, t, rays = photon_radiance_along(scene, gmap, gmap, False, smp, pixel, index, dim + 3, x, ng, wi, weight,
                                           prm.max_depth, prm.k, prm.max_d2, prm.filt, False, heap_d2, heap_idx)
        r += L[0] * inv
        g += L[1] * inv
        b += L[2] * inv
    return (r, g, b)


@njit(_nrt=False)
def pm_sample(scene, cam, smp, prm, gmap, cmap, pixel, index, heap_d2, heap_idx):
    """One camera sample of ``pm``: (r, g, b, rays)."""
    found, x, ng, ns, wo, m, beta, Le, dim, depth, rays, cut = visible_point(scene, cam, smp, pixel, index,
                                                                             prm.max_depth, index)
    r, g, b = Le
    if not found or (prm.max_depth >= 0 and depth >= prm.max_depth):
        return r, g, b, rays
    Ld, dr = direct_mis(scene, smp, pixel, index, dim, x, ng, ns, wo, m)
    rays += dr
    Lc, r2 = estimate_knn(scene, cmap, m, x, ng, ns, wo, prm.caustic_k, prm.caustic_max_d2, FLAG_CAUSTIC,
                          prm.filt, heap_d2, heap_idx)
    if prm.fg:
        Li = final_gather(scene, gmap, prm, smp, pixel, index, x, ng, ns, wo, m, heap_d2, heap_idx)
        rays += prm.fg_rays
    else:
        Li, r2 = estimate_knn(scene, gmap, m, x, ng, ns, wo, prm.k, prm.max_d2, FLAG_INDIRECT, prm.filt, heap_d2,
                              heap_idx)
    r += beta[0] * (Ld[0] + Lc[0] + Li[0])
    g += beta[1] * (Ld[1] + Lc[1] + Li[1])
    b += beta[2] * (Ld[2] + Lc[2] + Li[2])
    return r, g, b, rays


@pjit
def _pm_pass(scene, cam, smp, prm, gmap, cmap, index, frame, frame_bad, rays_px, heap_d2, heap_idx):
    for pixel in prange(frame.shape[0]):
        tid = numba.get_thread_id()
        r, g, b, rays = pm_sample(scene, cam, smp, prm, gmap, cmap, pixel, index, heap_d2[tid], heap_idx[tid])
        set_frame_pixel(frame, frame_bad, pixel, r, g, b)
        rays_px[pixel] = rays


class PMState:
    def __init__(self, ctx):
        prm = ctx.params
        nthreads = numba.config.NUMBA_NUM_THREADS
        k = max(prm.k, prm.caustic_k)
        self.heap_d2 = np.zeros((nthreads, k))
        self.heap_idx = np.zeros((nthreads, k), np.int64)
        self.rays_px = np.zeros(ctx.film.n_pixels, np.int64)
        has_delta = scene_features(ctx.arrays)["has_delta_bsdfs"]
        self.global_tracer = PhotonTracer(ctx.arrays, ctx.smp, prm.max_depth)
        self.caustic_tracer = (PhotonTracer(ctx.arrays, ctx.smp, prm.max_depth, FLAG_CAUSTIC, caustic_only=True)
                               if has_delta and prm.caustic_photons > 0 else None)
        self.has_delta = has_delta
        self.photons_stored = 0


class PMMethod:
    """The iterative method behind ``pm`` (registry contract)."""

    def init_state(self, ctx):
        return PMState(ctx)

    def _maps(self, ctx, st, index, n_photons, n_caustic):
        ph = st.global_tracer.trace(n_photons, 2 * index)
        gmap = build_map(ph)
        rays = ph.rays
        if st.caustic_tracer is not None:
            pc = st.caustic_tracer.trace(n_caustic, 2 * index + 1)
            cmap = build_map(pc, FLAG_CAUSTIC)
            rays += pc.rays
            st.photons_stored = ph.pos.shape[0] + pc.pos.shape[0]
        else:
            cmap = build_map(ph, FLAG_CAUSTIC if st.has_delta else 0)
            st.photons_stored = ph.pos.shape[0]
        return gmap, cmap, rays

    def _run(self, ctx, st, index, n_photons, n_caustic):
        gmap, cmap, rays = self._maps(ctx, st, index, n_photons, n_caustic)
        with numba.parallel_chunksize(64):      # pixels differ in cost: threads take chunks
            _pm_pass(ctx.arrays, ctx.cam, ctx.smp, ctx.params, gmap, cmap, index, ctx.film.frame,
                     ctx.film.frame_bad, st.rays_px, st.heap_d2, st.heap_idx)
        return rays + int(st.rays_px.sum())

    def warmup(self, ctx, st):
        self._run(ctx, st, 0, 1, 1)

    def iterate(self, ctx, st, i):
        return self._run(ctx, st, i, ctx.params.photons, ctx.params.caustic_photons)

    def finish(self, ctx, st):
        return None

    def extras(self, ctx, st):
        return {"photons_stored": st.photons_stored}


def scene_radius(arrays):
    """Radius of the bounding sphere of the scene's bounds (the unit of the relative radii)."""
    lo = np.asarray(arrays.bounds_lo, np.float64)
    hi = np.asarray(arrays.bounds_hi, np.float64)
    r = 0.5 * float(np.linalg.norm(hi - lo))
    return r if math.isfinite(r) and r > 0.0 else 1.0


def positive_int(opts, key, default, name, lo=1, hi=None):
    v = opts.get(key, default)
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or int(v) < lo or (hi is not None and v > hi):
        rng = f">= {lo}" + (f" and <= {hi}" if hi is not None else "")
        raise ValueError(f"{name}: {key} must be an integer {rng}, got {v!r}")
    return int(v)


def positive_float(opts, key, default, name):
    v = opts.get(key, default)
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not (0.0 < v < math.inf):
        raise ValueError(f"{name}: {key} must be a positive number, got {v!r}")
    return float(v)


def make_pm_params(frozen, opts):
    """``PMParams`` from the scene and ``opts`` (module docstring)."""
    check_opts(opts, ("photons", "caustic_photons", "k", "caustic_k", "radius", "caustic_radius", "fg", "fg_rays",
                      "filter"), "pm")
    max_depth, _ = resolve_depths(frozen, opts, "pm")
    n_px = int(frozen.camera.width) * int(frozen.camera.height)
    photons = positive_int(opts, "photons", n_px, "pm")
    caustic = positive_int(opts, "caustic_photons", photons, "pm", lo=0)
    R = scene_radius(frozen.arrays)
    radius = positive_float(opts, "radius", 0.05, "pm") * R
    c_radius = positive_float(opts, "caustic_radius", 0.0125, "pm") * R
    fg = opts.get("fg", True)
    if not isinstance(fg, (bool, np.bool_)):
        raise ValueError(f"pm: fg must be True or False, got {fg!r}")
    filt = opts.get("filter", "box")
    if filt not in FILTERS:
        raise ValueError(f"pm: filter must be one of {', '.join(FILTERS)}, got {filt!r}")
    return PMParams(max_depth, photons, caustic, positive_int(opts, "k", 50, "pm"),
                    positive_int(opts, "caustic_k", 50, "pm"), radius * radius, c_radius * c_radius, int(bool(fg)),
                    positive_int(opts, "fg_rays", 4, "pm", hi=MAX_FG_RAYS), FILTERS[filt])


registry.register(registry.Integrator(
    name="pm", render_pass=None, make_params=make_pm_params, unbiased=False,
    description="photon map (Jensen): direct light by shadow rays, caustic map, final gathering into the "
                "global map (Lecture §14)",
    kind="iterative", method=PMMethod(),
    spp_means="iterations: a new photon map (photons paths) and one camera sample per pixel each"))
