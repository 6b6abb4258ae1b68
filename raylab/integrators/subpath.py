"""The light-transport core: sub-paths as vertex arrays, for camera and light paths alike (§12).

Light tracing, BDPT (and the photon passes built on them) walk random paths from the camera and
from the lights and keep their vertices. A sub-path is two arrays with one row per vertex:

``vf`` (V, NF) float64
    ``P`` position, ``NG`` geometric normal (the emitter normal for a light vertex; for a point
    light or a light at infinity the direction the light leaves in), ``NS`` shading normal,
    ``WO`` unit direction towards the previous vertex of the sub-path, ``BETA`` throughput (the
    path's contribution divided by its pdf, up to and including this vertex), ``PDF_FWD`` the
    density with which the sub-path's own walk produced the vertex, ``PDF_REV`` the density with
    which the walk from the other end would have produced it — both per unit area
    (:func:`convert_density`; for a vertex at infinity per unit solid angle, pbrt-v4's convention).
    ``MIS_Q0``, ``MIS_Q1``, ``MIS_S``: running products and sums of the ratios PDF_REV/PDF_FWD
    along the sub-path, from which BDPT's MIS weight is O(1) per connection
    (:func:`raylab.integrators.bdpt.mis_prefixes`).
``vi`` (V, NI) int64
    ``TYPE`` (``V_CAMERA``, ``V_LIGHT``, ``V_SURFACE``, ``V_ENV``: a camera ray that escaped to
    the environment), ``MAT`` material row, ``EM`` emitter row (a surface vertex on an emitter,
    else −1), ``DELTA`` 1 if the lobe sampled at the vertex was a delta lobe (no strategy connects
    there, and the densities of its neighbours through it are the geometry terms alone,
    :func:`random_walk`), ``PRIM`` primitive id.

:func:`random_walk` (:func:`walk_inline` where it is inlined) extends a sub-path by BSDF sampling
with Russian roulette, in radiance (camera) or importance (light) mode: importance mode uses the
adjoint BSDF, with the shading-normal correction of Veach 1997 §5.3 and without refraction's 1/η²
(``bsdf_eval``/``bsdf_sample`` ``mode=1``). Roulette's survival probabilities divide the
throughput but are left out of the densities, so that every strategy's density is the same
function of the path whichever strategy computes it (the MIS weights then sum to one exactly).

References
----------
.. [1] E. Veach, *Robust Monte Carlo Methods for Light Transport Simulation*, PhD thesis,
       Stanford, 1997, ch. 5 (adjoint BSDFs) and ch. 10 (bidirectional path tracing).
.. [2] M. Pharr, W. Jakob, G. Humphreys, *Physically Based Rendering*, 4th ed., §13.3
       (``Vertex``, ``RandomWalk``, ``ConvertDensity``).
"""
import math

import numpy as np

from raylab._jit import njit
from raylab.accel.bvh import intersect
from raylab.core.vec import cross, dot, hadamard, max_comp, mul, neg, normalize, sub
from raylab.geometry.offset import offset_ray_origin
from raylab.geometry.primitives import surface_at
from raylab.lights.sample import emission_pdf, sample_emission
from raylab.materials.bsdf import bsdf_pdf, bsdf_sample
from raylab.sampling.sampler import sample_1d_at, sample_2d_at, sample_prefix
from raylab.sampling.streams import EMISSION_DIMS, LIGHT_DIMS_PER_BOUNCE
from raylab.scene.arrays import EM_CONSTANT, EM_DIRECTIONAL, EM_POINT, EM_SPOT

# ---- vertex layout ----
P = 0
NG = 3
NS = 6
WO = 9
BETA = 12
PDF_FWD = 15
PDF_REV = 16
MIS_Q0 = 17     # BDPT's MIS prefixes of the densities' ratios (``bdpt.mis_prefixes``)
MIS_Q1 = 18
MIS_S = 19
NF = 20

TYPE = 0
MAT = 1
EM = 2
DELTA = 3
PRIM = 4
NI = 5

V_CAMERA = 0
V_LIGHT = 1
V_SURFACE = 2
V_ENV = 3

MODE_RADIANCE = 0
MODE_IMPORTANCE = 1

DRIFT_TOL = 1e-9
"""Largest sine of the angle between a ray's direction and the direction between the two
vertices it joins that :func:`random_walk` lets its densities keep (see there)."""

UNLIMITED_VERTICES = 1024
"""Vertex capacity of a sub-path when ``max_depth`` is unlimited. A walk that reaches it stops
and is counted (``truncated``), so the loss is reported, never silent; with Russian roulette
(survival ≤ 0.95) a path that long has probability below 1e-22."""


def subpath_capacity(max_depth, camera):
    """Vertices a sub-path needs: a camera sub-path has at most max_depth + 1 (the eye and one
    vertex per segment), a light sub-path max_depth (every connection adds a segment)."""
    if max_depth < 0:
        return UNLIMITED_VERTICES
    return max_depth + 1 if camera else max(max_depth, 1)


# ---------------------------------------------------------------------------------------------
# small accessors
# ---------------------------------------------------------------------------------------------

@njit(inline="always")
def get3(vf, i, k):
    return (vf[i, k], vf[i, k + 1], vf[i, k + 2])


@njit(inline="always")
def set3(vf, i, k, v):
    vf[i, k] = v[0]
    vf[i, k + 1] = v[1]
    vf[i, k + 2] = v[2]


@njit(inline="always")
def light_at_infinity(scene, e):
    """True for the environment and directional lights: their vertex is a direction."""
    t = scene.em_type[e]
    return t == EM_CONSTANT or t == EM_DIRECTIONAL


@njit(_nrt=False)
def vertex_at_infinity(scene, vi, i):
    t = vi[i, TYPE]
    return t == V_ENV or (t == V_LIGHT and light_at_infinity(scene, vi[i, EM]))


@njit(_nrt=False)
def vertex_on_surface(scene, vi, i):
    """True if the vertex has a surface normal that converts densities (surfaces and area
    lights; not the pinhole, point and spot lights, or vertices at infinity)."""
    t = vi[i, TYPE]
    if t == V_SURFACE:
        return True
    if t == V_LIGHT:
        et = scene.em_type[vi[i, EM]]
        return not (et == EM_POINT or et == EM_SPOT or et == EM_CONSTANT or et == EM_DIRECTIONAL)
    return False


@njit(_nrt=False)
def convert_density(scene, pdf_w, p_from, vf, vi, j):
    """Solid-angle density ``pdf_w`` at ``p_from`` of the direction to vertex ``j``, as a density
    per unit area at vertex ``j``: pdf_w·|cos θ_j|/d² [Veach97 eq. 8.10; pbrt-v4 ``ConvertDensity``].

    A vertex at infinity keeps the solid-angle density; a vertex without a surface (pinhole,
    point light) has no cosine.
    """
    if vertex_at_infinity(scene, vi, j):
        return pdf_w
    d = sub(get3(vf, j, P), p_from)
    d2 = dot(d, d)
    if not d2 > 0.0:
        return 0.0
    if vertex_on_surface(scene, vi, j):
        pdf_w *= abs(dot(get3(vf, j, NG), d)) / math.sqrt(d2)
    return pdf_w / d2


# ---------------------------------------------------------------------------------------------
# the random walk
# ---------------------------------------------------------------------------------------------

@njit(_nrt=False)
def _densities_along(scene, vf, vi, q, w):
    """Solid-angle density with which vertex ``q`` sends its walk along the unit direction ``w``
    (towards the next vertex, computed from the two positions; for a delta lobe the cosine that
    stands for it), and the reverse density of the vertex before ``q`` through ``q`` recomputed
    with ``w`` (set in ``vf``)."""
    if vi[q, TYPE] == V_LIGHT:
        return emission_pdf(scene, vi[q, EM], get3(vf, q, P), get3(vf, q, NG), w)[1]
    ng = get3(vf, q, NG)
    if vi[q, DELTA] != 0:
        return abs(dot(w, ng))           # the geometry term's cosine (random_walk's delta rule)
    wo = get3(vf, q, WO)
    ns = get3(vf, q, NS)
    m = vi[q, MAT]
    vf[q - 1, PDF_REV] = convert_density(scene, bsdf_pdf(scene, m, w, wo, ng, ns), get3(vf, q, P), vf, vi, q - 1)
    return bsdf_pdf(scene, m, wo, w, ng, ns)


# The body is inlined where it runs once per sample (walk_inline): as a called function it
# received the scene by value, ~370 machine words copied onto the stack per call, a fifth of
# bdpt's time on caustic.xml (perf by instruction, light_fraction=0.01). BDPT runs both of its
# sub-paths through one inlined copy (a loop over the two sides in bdpt_sample: two copies made
# its kernel a single 60 s compile unit); light tracing calls random_walk (light_subpath).
@njit(inline="always")
def walk_inline(scene, smp, stream, index, dim, dims_per_vertex, lobe_offset, o, d, beta, pdf_w, vf, vi, n,
                n_max, mode, rr_depth, has_env, rr_scale=1.0):
    """Extend the sub-path ``vf, vi`` (``n`` vertices so far, the last one the origin of the ray
    (o, d)) by BSDF sampling until it leaves the scene, is absorbed, is stopped by Russian
    roulette or holds ``n_max`` vertices.

    Parameters
    ----------
    scene, smp, stream, index
        Scene and sampler counters.
    dim, dims_per_vertex, lobe_offset : int
        First dimension of the first bounce, dimensions per bounce, and the offset of the BSDF
        lobe number inside a bounce (the direction follows at +1, +2, roulette at +3).
    o, d : 3-tuples
        The ray leaving vertex n − 1.
    beta : 3-tuple
        Throughput carried by the ray.
    pdf_w : float
        Solid-angle density of d (0 if it was a delta direction).
    mode : int
        ``MODE_RADIANCE`` (camera sub-paths) or ``MODE_IMPORTANCE`` (light sub-paths).
    rr_depth : int
        Russian roulette from this many segments on (Mitsuba's convention, as the path tracer).
    has_env : bool
        A camera ray that escapes becomes a ``V_ENV`` vertex (radiance mode only).
    rr_scale : float
        The roulette's unit of β: 1 for camera sub-paths, β₀ for light sub-paths (Notes).

    Returns
    -------
    (n, rays, truncated) : the new vertex count, rays traced, 1 if the capacity stopped the walk.

    Notes
    -----
    pbrt-v4 ``RandomWalk`` with Mitsuba's roulette: survival q = min(max(β)·η²/``rr_scale``, 0.95)
    from ``rr_depth`` segments on, β /= q. Each new vertex stores its forward density converted to
    area (:func:`convert_density`) and sets the reverse density of the vertex before it.

    ``rr_scale`` is 1 on camera sub-paths (β is their throughput) and the walk's starting β₀ on
    light sub-paths (:func:`light_subpath`), whose β carries the light's power: the roulette
    then weighs the throughput since the emission, β/β₀, like the camera's, and no longer depends
    on the scene's units or the light's brightness. Mitsuba 0.6 and pbrt-v4 roulette on the power
    itself: a Cornell box scaled by 1e-3 gave its light paths q ≈ 1e-6 past ``rr_depth`` (light
    tracing 1.4 % dark for seed 1, unbiased but with survivors of 1e6× the weight), and the
    bright light of ``gap`` (β₀ ≈ 1e3) made its light paths ~20 vertices long before the roulette
    could act. Measured (``raylab bench --integrator bdpt``, one run): ``caustic.xml`` 256², 1 s /
    4 s, efficiency 49.7 / 44.8 against 47.5 / 40.3 with the power rule (1.45 against 1.33 M
    samples/s); ``gap`` 64², 4 s: 2.1× the samples per second and 1.7× the efficiency.

    The densities are functions of the vertex positions, so that every strategy computes the
    same density for the same path. A ray leaves its vertex from an offset origin
    (:func:`raylab.geometry.offset.offset_ray_origin`), so its direction differs from the
    direction between the two vertices by about offset / length; where that exceeds
    ``DRIFT_TOL`` (a small scene far from the origin: at scale 1e-5 and offset 1e7 the offset is
    2.4 % of the Cornell box) the new vertex's ``WO``, its forward density and the reverse
    density through the previous vertex are recomputed from the positions
    (:func:`_densities_along`). Without it BDPT rendered that box 3 % dark, with every strategy
    right on its own: the MIS weights no longer summed to one. The throughput keeps the ray's
    own numbers, which are the ones it was sampled with.
    """
    rays = 0
    eta2 = 1.0
    pre = sample_prefix(smp, stream, index)     # the counters' hash, once per walk (sample_1d_at)
    while True:
        prim, t, b1, b2 = intersect(scene, o, d, 0.0, np.inf)
        rays += 1
        if prim < 0:
            # ---- escaped: a vertex at infinity on camera sub-paths [pbrt-v4 RandomWalk] ----
            if mode == MODE_RADIANCE and has_env and n < n_max:
                set3(vf, n, P, get3(vf, n - 1, P))
                set3(vf, n, NG, neg(d))
                set3(vf, n, NS, neg(d))
                set3(vf, n, WO, neg(d))
                set3(vf, n, BETA, beta)
                vf[n, PDF_FWD] = pdf_w
                vf[n, PDF_REV] = 0.0
                vi[n, TYPE] = V_ENV
                vi[n, MAT] = -1
                vi[n, EM] = scene.env_em
                vi[n, DELTA] = 0
                vi[n, PRIM] = -1
                n += 1
            return n, rays, 0
        if n >= n_max:
            return n, rays, 1 if n_max >= UNLIMITED_VERTICES else 0
        p, ng, ns, uv = surface_at(scene, prim, o, d, t, b1, b2)
        wo = neg(d)
        if vi[n - 1, TYPE] == V_SURFACE or (vi[n - 1, TYPE] == V_LIGHT and vertex_on_surface(scene, vi, n - 1)):
            # |v × d| / |v| is the sine of the drift: no square root or division on the usual path
            v = sub(p, get3(vf, n - 1, P))
            c = cross(v, d)
            vv = dot(v, v)
            if vv > 0.0 and (dot(c, c) > DRIFT_TOL * DRIFT_TOL * vv or not dot(v, d) > 0.0):
                dn = normalize(v)
                wo = neg(dn)
                pdf_w = _densities_along(scene, vf, vi, n - 1, dn)
        m = scene.prim_mat[prim]
        set3(vf, n, P, p)
        set3(vf, n, NG, ng)
        set3(vf, n, NS, ns)
        set3(vf, n, WO, wo)
        set3(vf, n, BETA, beta)
        vi[n, TYPE] = V_SURFACE
        vi[n, MAT] = m
        vi[n, EM] = scene.prim_light[prim]
        vi[n, DELTA] = 0
        vi[n, PRIM] = prim
        vf[n, PDF_FWD] = convert_density(scene, pdf_w, get3(vf, n - 1, P), vf, vi, n)
        vf[n, PDF_REV] = 0.0
        n += 1
        if n >= n_max:       # max_depth reached, or (unlimited depth) the walk is cut here
            return n, rays, 1 if n_max >= UNLIMITED_VERTICES else 0

        # ---- sample the next direction [Veach97 §10.2: the adjoint BSDF on light paths] ----
        u_lobe = sample_1d_at(smp, pre, stream, index, dim + lobe_offset)
        u1, u2 = sample_2d_at(smp, pre, stream, index, dim + lobe_offset + 1)
        ok, wi, weight, pdf_fwd, delta, eta = bsdf_sample(scene, m, wo, ng, ns, u_lobe, u1, u2, mode)
        if not ok:
            return n, rays, 0
        pdf_rev = bsdf_pdf(scene, m, wi, wo, ng, ns)
        if delta:
            # a delta lobe has the same density δ⊥ (per projected solid angle) both ways, which
            # cancels between strategies; what does not cancel is the geometry term of the segment
            # it sampled, so its densities become G = |cos||cos|/d² [Veach97 §10.3.5] (pbrt-v4
            # zeroes them instead, which drops G: unbiased, but caustics through glass lose
            # weight in the light-tracing strategies they are easiest for)
            vi[n - 1, DELTA] = 1
            pdf_fwd = abs(dot(wi, ng))
            pdf_rev = abs(dot(wo, ng))
            eta2 *= eta * eta
        # the previous vertex as the walk from the other end would reach it
        vf[n - 2, PDF_REV] = convert_density(scene, pdf_rev, p, vf, vi, n - 2)
        beta = hadamard(beta, weight)
        bmax = max_comp(beta)
        if not bmax > 0.0:
            return n, rays, 0
        # ---- Russian roulette [Mitsuba path.cpp: q = min(max(beta)·eta², 0.95)] ----
        if n - 1 >= rr_depth:      # n − 1 surface vertices so far: the path tracer's depth
            q = min(bmax * eta2 / rr_scale, 0.95)
            if sample_1d_at(smp, pre, stream, index, dim + lobe_offset + 3) >= q:
                return n, rays, 0
            beta = mul(beta, 1.0 / q)
        o = offset_ray_origin(p, ng, wi)
        d = wi
        pdf_w = pdf_fwd
        dim += dims_per_vertex


@njit(_nrt=False)
def random_walk(scene, smp, stream, index, dim, dims_per_vertex, lobe_offset, o, d, beta, pdf_w, vf, vi, n,
                n_max, mode, rr_depth, has_env, rr_scale=1.0):
    """:func:`walk_inline` as a function of its own (the light sub-paths' walk)."""
    return walk_inline(scene, smp, stream, index, dim, dims_per_vertex, lobe_offset, o, d, beta, pdf_w, vf, vi, n,
                       n_max, mode, rr_depth, has_env, rr_scale)


@njit(inline="always")
def light_start(scene, smp, pre, stream, index, dim, vf, vi):
    """The emission that starts a light sub-path (5 dimensions from ``dim``; ``pre`` the sample's
    :func:`~raylab.sampling.sampler.sample_prefix`): vertex 0 written to ``vf, vi``, and the ray
    the walk continues with.

    Returns (ok, o, w, beta, pdf_dir, pdf_a): ``ok`` False if no emission could be sampled;
    the ray (o, w), the throughput β and the direction's density it carries, and the position's
    density (for :func:`light_first_hit`).

    Notes
    -----
    Vertex 0 is the light: β = Le/pdf_a, densities: forward pdf_a (pmf included; for a light at
    infinity the direction density pmf·pdf_w, pbrt-v4's convention). The walk starts with
    β = Le·|n·w|/(pdf_a·pdf_w) [pbrt-v4 ``GenerateLightSubpath``].
    """
    zero = (0.0, 0.0, 0.0)
    u_sel = sample_1d_at(smp, pre, stream, index, dim)
    u1, u2 = sample_2d_at(smp, pre, stream, index, dim + 1)
    u3, u4 = sample_2d_at(smp, pre, stream, index, dim + 3)
    ok, e, p, n, w, Le, pdf_a, pdf_dir = sample_emission(scene, u_sel, u1, u2, u3, u4)
    if not ok or not pdf_a > 0.0 or not pdf_dir > 0.0:
        return False, zero, zero, zero, 0.0, 0.0
    set3(vf, 0, P, p)
    set3(vf, 0, NG, n)
    set3(vf, 0, NS, n)
    set3(vf, 0, WO, n)
    set3(vf, 0, BETA, (Le[0] / pdf_a, Le[1] / pdf_a, Le[2] / pdf_a))
    vi[0, TYPE] = V_LIGHT
    vi[0, MAT] = -1
    vi[0, EM] = e
    vi[0, DELTA] = 0
    vi[0, PRIM] = scene.em_prim[e]
    inf = light_at_infinity(scene, e)
    vf[0, PDF_FWD] = scene.em_pmf[e] * pdf_dir if inf else pdf_a
    vf[0, PDF_REV] = 0.0
    c = abs(dot(n, w))
    k = c / (pdf_a * pdf_dir)
    beta = (Le[0] * k, Le[1] * k, Le[2] * k)
    o = offset_ray_origin(p, n, w) if not inf and vertex_on_surface(scene, vi, 0) else p
    return True, o, w, beta, pdf_dir, pdf_a


@njit(inline="always")
def light_first_hit(scene, vf, vi, nv, w, pdf_a):
    """After the walk: for a light at infinity the first hit's forward density is the planar
    density of the disk the origin was sampled on, |cos θ₁|/(πR²) [pbrt-v4
    ``GenerateLightSubpath``], not the direction's density the walk gave it."""
    e = vi[0, EM]
    pmf = scene.em_pmf[e]
    if nv >= 2 and pmf > 0.0 and light_at_infinity(scene, e):
        vf[1, PDF_FWD] = pdf_a / pmf * abs(dot(get3(vf, 1, NG), w))


@njit(_nrt=False)
def light_subpath(scene, smp, stream, index, dim, vf, vi, n_max, rr_depth):
    """Sample a light sub-path: an emission (5 dimensions from ``dim``, :func:`light_start`) and
    a random walk in importance mode (``LIGHT_DIMS_PER_BOUNCE`` per vertex after it).

    Returns (n, rays, truncated): the vertex count (0 if no emission could be sampled), the rays
    traced, 1 if the capacity cut the walk. BDPT runs the same three steps inline
    (:func:`raylab.integrators.bdpt.bdpt_sample`).
    """
    pre = sample_prefix(smp, stream, index)
    ok, o, w, beta, pdf_dir, pdf_a = light_start(scene, smp, pre, stream, index, dim, vf, vi)
    if not ok:
        return 0, 0, 0
    # the roulette weighs the throughput since the emission, β/β₀, not the light's power β: the
    # same rule as the camera's, and independent of the scene's units (random_walk's notes)
    nv, rays, trunc = random_walk(scene, smp, stream, index, dim + EMISSION_DIMS, np.int64(LIGHT_DIMS_PER_BOUNCE),
                                  np.int64(0), o, w, beta, pdf_dir, vf, vi, np.int64(1), n_max,
                                  np.int64(MODE_IMPORTANCE), rr_depth, bool(0), max_comp(beta))
    light_first_hit(scene, vf, vi, nv, w, pdf_a)
    return nv, rays, trunc
