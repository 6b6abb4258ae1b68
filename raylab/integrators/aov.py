"""Debug and AOV integrators: ``normals``, ``albedo``, ``depth`` and ``ao`` (ambient occlusion).

Arbitrary output variables show what the first camera hit sees, so a scene's geometry,
normals and materials can be checked before any light transport runs. They are also the worked
example of the render-pass pattern in :mod:`raylab.integrators.common`: a module-level
radiance-like function (:func:`aov_sample`, ``inline="always"``), a per-pixel sample loop
(:func:`aov_pixel`) and one pass (:func:`aov_pass`) whose threads take the listed pixels in
blocks (:func:`raylab._jit.parallel_blocks`).

The four share one pass and one parameter tuple (``AOVParams.mode`` picks the quantity), so all
four cost a single Numba compile; the branch is uniform over a pass, which costs nothing
measurable next to the ray cast.

* ``normals``: world-space shading normal at the first hit as stored (not flipped toward the
  camera, so back-facing one-sided surfaces show up), remapped to (n + 1) / 2 for viewing
  (``remap=False`` gives the raw components in [-1, 1]); 0 where the ray escapes.
* ``albedo``: the material's albedo at the first hit (``raylab.materials.bsdf.mat_albedo``).
* ``depth``: Euclidean distance from the camera centre to the first hit (in every channel).
* ``ao``: ambient occlusion within ``distance`` (default 0.1 × the diagonal of the scene
  bounds): the cosine-weighted fraction of the hemisphere around the (viewer-side) shading
  normal whose rays travel ``distance`` without hitting anything,
  AO(x) = (1/π) ∫_H V_d(x, ω) cos θ dω. Cosine sampling (p = cos θ / π, lecture §8, Algorithm
  3's warp) makes the estimator the visibility itself, so a sample is 0 or 1; directions below
  the geometric surface (possible when the shading normal tilts) count as occluded.

All of them are 0 where the camera ray escapes, all are box-filtered over the pixel (the
camera jitter of ``camera_sample``), and none is an estimate of radiance (``unbiased=False``).
Sample dimensions: 0–1 pixel jitter, 2–3 lens (unused), 4–5 the AO direction.
"""
import math
from functools import partial
from typing import NamedTuple


from raylab._jit import block_pass, njit, take_block
from raylab.accel.bvh import intersect, occluded
from raylab.camera import camera_tmax
from raylab.core.frame import onb_duff
from raylab.core.vec import dot, length, neg, sub, to_world
from raylab.geometry.offset import offset_ray_origin
from raylab.geometry.primitives import surface_at
from raylab.integrators.common import accumulate, camera_sample, check_opts
from raylab.integrators.registry import Integrator, register
from raylab.materials.bsdf import mat_albedo
from raylab.sampling.sampler import sample_2d
from raylab.sampling.warp import sample_cosine_hemisphere

AOV_NORMALS = 0
AOV_ALBEDO = 1
AOV_DEPTH = 2
AOV_AO = 3
AO_DIM = 4


class AOVParams(NamedTuple):
    """Parameters of :func:`aov_pass` (one type for all four AOVs: one compile).

    mode : int       one of ``AOV_*``
    distance : float AO ray length (``ao`` only)
    remap : int      1 to map normals to (n + 1) / 2 (``normals`` only)
    """
    mode: int
    distance: float
    remap: int


@njit(inline="always")
def aov_sample(scene, cam, smp, params, pixel, index, o, d):
    """The AOV selected by ``params.mode`` for one camera ray (o, d): (RGB 3-tuple, rays traced)."""
    prim, t, b1, b2 = intersect(scene, o, d, 0.0, camera_tmax(cam, d))
    if prim < 0:
        return (0.0, 0.0, 0.0), 1
    p, ng, ns, uv = surface_at(scene, prim, o, d, t, b1, b2)
    mode = params.mode
    if mode == AOV_NORMALS:
        if params.remap != 0:
            return (0.5 * (ns[0] + 1.0), 0.5 * (ns[1] + 1.0), 0.5 * (ns[2] + 1.0)), 1
        return ns, 1
    if mode == AOV_ALBEDO:
        return mat_albedo(scene, scene.prim_mat[prim]), 1
    if mode == AOV_DEPTH:
        z = length(sub(p, (cam.origin[0], cam.origin[1], cam.origin[2])))
        return (z, z, z), 1
    # Ambient occlusion: cosine-sample the hemisphere on the viewer's side
    if dot(ng, d) > 0.0:
        ng = neg(ng)
        ns = neg(ns)
    u1, u2 = sample_2d(smp, pixel, index, AO_DIM)
    s, tt = onb_duff(ns)
    wi = to_world(sample_cosine_hemisphere(u1, u2), s, tt, ns)
    if dot(wi, ng) <= 0.0:
        return (0.0, 0.0, 0.0), 1
    po = offset_ray_origin(p, ng, wi)
    if occluded(scene, po, wi, 0.0, params.distance):
        return (0.0, 0.0, 0.0), 2
    return (1.0, 1.0, 1.0), 2


@njit(_nrt=False)
def aov_pixel(scene, cam, smp, params, pixel, start, n, acc_sum, acc_sq, acc_bad, acc_rays):
    """Samples ``start`` … ``start + n − 1`` of one pixel (``aov_sample`` is inlined here)."""
    for j in range(n):
        index = start + j
        o, d = camera_sample(cam, smp, pixel, index)
        L, rays = aov_sample(scene, cam, smp, params, pixel, index, o, d)
        accumulate(acc_sum, acc_sq, acc_bad, pixel, L)
        acc_rays[pixel] += rays


@njit(_nrt=False)
def _aov_blocks(scene, cam, smp, params, pix, start, n, counter, size, acc_sum, acc_sq, acc_bad, acc_rays):
    lo, hi = take_block(counter, size, pix.shape[0])
    while lo < hi:
        for k in range(lo, hi):
            aov_pixel(scene, cam, smp, params, pix[k], start[k], n, acc_sum, acc_sq, acc_bad, acc_rays)
        lo, hi = take_block(counter, size, pix.shape[0])


aov_pass = block_pass(_aov_blocks, """Render pass of the AOV integrators (contract:
``raylab.integrators.registry``): ``n`` samples for each pixel in ``pix``, sample ``start[k] + j``
of pixel ``pix[k]``, the pixels in blocks over the threads (:func:`raylab._jit.parallel_blocks`).""")


def _default_ao_distance(arrays):
    lo = [float(x) for x in arrays.bounds_lo]
    hi = [float(x) for x in arrays.bounds_hi]
    diag = math.sqrt(sum((h - l) ** 2 for h, l in zip(hi, lo)))
    return 0.1 * diag if math.isfinite(diag) and diag > 0.0 else math.inf


def make_aov_params(frozen, opts, mode):
    """``AOVParams`` for ``mode``; options: ``distance`` (ao), ``remap`` (normals)."""
    name = {AOV_NORMALS: "normals", AOV_ALBEDO: "albedo", AOV_DEPTH: "depth", AOV_AO: "ao"}[mode]
    allowed = {AOV_NORMALS: ("remap",), AOV_AO: ("distance",)}.get(mode, ())
    check_opts(opts, allowed, name)
    distance = math.inf
    if mode == AOV_AO:
        distance = opts.get("distance")
        if distance is None:
            distance = _default_ao_distance(frozen.arrays)
        distance = float(distance)
        if not distance > 0.0:
            raise ValueError(f"ao: distance must be > 0, got {distance}")
    remap = 1 if opts.get("remap", True) else 0
    return AOVParams(mode=int(mode), distance=distance, remap=remap)


register(Integrator("normals", aov_pass, partial(make_aov_params, mode=AOV_NORMALS), unbiased=False,
                    description="shading normal at the first hit, (n+1)/2 (remap=False: raw)"))
register(Integrator("albedo", aov_pass, partial(make_aov_params, mode=AOV_ALBEDO), unbiased=False,
                    description="material albedo at the first hit"))
register(Integrator("depth", aov_pass, partial(make_aov_params, mode=AOV_DEPTH), unbiased=False,
                    description="distance from the camera to the first hit"))
register(Integrator("ao", aov_pass, partial(make_aov_params, mode=AOV_AO), unbiased=False,
                    description="ambient occlusion, cosine-sampled, within distance (default 0.1 x scene diagonal)"))
