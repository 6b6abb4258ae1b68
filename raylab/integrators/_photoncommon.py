"""The camera side of the photon methods: visible points and direct light (lecture §14–15).

Every photon method splits a camera path at its **visible point**: the first surface the eye
reaches through any number of specular (delta) bounces that has a diffuse or glossy lobe
(Hachisuka et al. 2008's "hit point", pbrt-v4's ``VisiblePoint``). :func:`visible_point` walks
there, adding what the camera sees of the lights on the way (an emitter or the environment seen
directly or in a mirror), and :func:`direct_mis` adds the light arriving at the visible point
straight from the emitters, by a shadow ray and a BSDF ray combined with the power heuristic
(lecture §11), as the path tracer does. What is left — light that reached the visible point
after at least one more bounce — is the photons' part: the caustic map (light → specular⁺ →
here) and indirect light.

Sample dimensions follow the path tracer's layout (``raylab.sampling.streams``): camera jitter
0–1, then ``DIMS_PER_BOUNCE`` per camera vertex: light selection and position at +0..2, BSDF
lobe and direction at +3..5.

A material with both a delta and a non-delta lobe (``plastic``'s coat over its base) becomes
the visible point and is gathered with its non-delta lobes only: what its coat mirrors is lost
(pbrt-v4's SPPM does the same). The public scenes have no such material.
"""
import numpy as np

from raylab._jit import njit
from raylab.accel.bvh import intersect, occluded
from raylab.core.vec import hadamard, madd, neg
from raylab.geometry.offset import offset_ray_origin
from raylab.geometry.primitives import surface_at
from raylab.integrators._pathcommon import nee_sample
from raylab.integrators.common import camera_sample
from raylab.lights.sample import emitted, env_radiance, light_pdf_w
from raylab.materials.bsdf import bsdf_sample, mat_has_nondelta
from raylab.sampling.mis import power_heuristic
from raylab.sampling.sampler import sample_1d, sample_1d_at, sample_2d, sample_2d_at, sample_prefix
from raylab.sampling.streams import CAMERA_DIM0, DIMS_PER_BOUNCE

SPECULAR_CHAIN_LIMIT = 64
"""Delta bounces a camera path may take before its visible point when ``max_depth`` is
unlimited (a closed mirror box would otherwise never end); a path cut there is counted."""


@njit(_nrt=False)
def visible_point(scene, cam, smp, pixel, index, max_depth, jitter_index):
    """Walk sample ``index`` of ``pixel`` through delta bounces to its visible point, the
    camera ray jittered as sample ``jitter_index`` (``index`` itself, or a fixed one for a
    method whose eye ray stays, ``ppm``).

    Returns (found, x, ng, ns, wo, m, beta, Le, dim, depth, rays, cut): the visible point's
    position, normals, direction to the eye and material; the throughput β of the camera path
    up to it; the radiance Le of lights the camera saw on the way (weight 1: no other strategy
    reaches them); the first sample dimension of the visible point's bounce; the segments
    traced; rays traced; 1 if the specular chain limit cut the walk.
    """
    o, d = camera_sample(cam, smp, pixel, jitter_index)
    beta = (1.0, 1.0, 1.0)
    Le = (0.0, 0.0, 0.0)
    dim = CAMERA_DIM0
    rays = 0
    none = (0.0, 0.0, 0.0)
    limit = max_depth if max_depth >= 0 else SPECULAR_CHAIN_LIMIT
    for depth in range(limit):
        prim, t, b1, b2 = intersect(scene, o, d, 0.0, np.inf)
        rays += 1
        if prim < 0:
            if scene.env_em >= 0:
                L = env_radiance(scene, d)
                Le = (Le[0] + beta[0] * L[0], Le[1] + beta[1] * L[1], Le[2] + beta[2] * L[2])
            return False, none, none, none, none, -1, beta, Le, dim, depth + 1, rays, 0
        x, ng, ns, uv = surface_at(scene, prim, o, d, t, b1, b2)
        wo = neg(d)
        e = scene.prim_light[prim]
        if e >= 0:
            L = emitted(scene, e, x, ng, wo)
            Le = (Le[0] + beta[0] * L[0], Le[1] + beta[1] * L[1], Le[2] + beta[2] * L[2])
        m = scene.prim_mat[prim]
        if mat_has_nondelta(scene, m):
            return True, x, ng, ns, wo, m, beta, Le, dim, depth + 1, rays, 0
        u_lobe = sample_1d(smp, pixel, index, dim + 3)
        u1, u2 = sample_2d(smp, pixel, index, dim + 4)
        ok, wi, weight, pdf_w, is_delta, eta = bsdf_sample(scene, m, wo, ng, ns, u_lobe, u1, u2, 0)
        if not ok:
            break
        beta = hadamard(beta, weight)
        o = offset_ray_origin(x, ng, wi)
        d = wi
        dim += DIMS_PER_BOUNCE
    return False, none, none, none, none, -1, beta, Le, dim, limit, rays, 1 if max_depth < 0 else 0


@njit(_nrt=False)
def direct_mis(scene, smp, stream, index, dim, x, ng, ns, wo, m):
    """Light arriving at ``x`` straight from the emitters and reflected to ``wo``: a light sample
    and a BSDF sample weighted by the power heuristic (lecture §11; the path tracer's first
    bounce). A BSDF sample through a delta lobe is not counted: light reaching ``x`` by a
    specular bounce is a caustic, the photons' part. Returns ((r, g, b), rays)."""
    r = 0.0
    g = 0.0
    b = 0.0
    rays = 0
    # ---- the shadow ray (the path tracer's next-event estimation) ----
    pre = sample_prefix(smp, stream, index)     # the counters' hash, once for both rays
    shadow, o, wi, tmax, c = nee_sample(scene, smp, pre, stream, index, dim, x, ng, ns, wo, m, (1.0, 1.0, 1.0), True)
    if shadow:
        rays += 1
        if not occluded(scene, o, wi, 0.0, tmax):
            r, g, b = c
    # ---- the BSDF ray ----
    u_lobe = sample_1d_at(smp, pre, stream, index, dim + 3)
    u1, u2 = sample_2d_at(smp, pre, stream, index, dim + 4)
    ok, wi, weight, pdf_w, is_delta, eta = bsdf_sample(scene, m, wo, ng, ns, u_lobe, u1, u2, 0)
    if not ok or is_delta:
        return (r, g, b), rays
    o = offset_ray_origin(x, ng, wi)
    prim, t, b1, b2 = intersect(scene, o, wi, 0.0, np.inf)
    rays += 1
    if prim < 0:
        e = scene.env_em
        if e < 0:
            return (r, g, b), rays
        L = env_radiance(scene, wi)
        pdf_light = light_pdf_w(scene, e, x, madd(x, wi, 1.0), neg(wi), wi)
    else:
        e = scene.prim_light[prim]
        if e < 0:
            return (r, g, b), rays
        y, ny, nsy, uvy = surface_at(scene, prim, o, wi, t, b1, b2)
        L = emitted(scene, e, y, ny, neg(wi))
        pdf_light = light_pdf_w(scene, e, x, y, ny, wi)
    # an emitter the light sampler cannot pick (pmf 0) is found by this ray alone
    w = power_heuristic(1.0, pdf_w, 1.0, pdf_light) if scene.em_pmf[e] > 0.0 else 1.0
    r += weight[0] * L[0] * w
    g += weight[1] * L[1] * w
    b += weight[2] * L[2] * w
    return (r, g, b), rays
