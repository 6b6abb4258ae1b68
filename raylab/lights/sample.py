"""Light sampling kernels: next-event estimation, MIS densities, emission, light-path starts.

Emitters are rows of ``scene.em_*`` (layouts in :mod:`raylab.scene.arrays`):

* ``EM_AREA_TRI`` — a triangle emitting radiance L on the side of its stored geometric normal;
  sampled uniformly by area, pdf_a = 1/A, converted to solid angle by pdf_w = pdf_a·d²/|cos θl|
  (Lecture §10, Algorithm 4: ``light.area · cosθ1 · cosθ2 / R²``).
* ``EM_AREA_SPHERE`` — a sphere (one-sided: outward normal unless ``sph_flip``). From outside,
  directions are sampled uniformly in the cone the sphere subtends, pdf_w = 1/(2π(1 − cos θmax))
  [pbrt-v3 §14.2.2]; from inside (or on it) it falls back to area sampling.
* ``EM_POINT`` (I/d²), ``EM_SPOT`` (Mitsuba falloff: 1 inside the beam width, linear in the angle
  to 0 at the cutoff), ``EM_DIRECTIONAL`` (irradiance E arriving from −direction): delta lights,
  reached only by next-event estimation; ``Le`` already contains the falloff and pdf_w is the
  selection probability.
* ``EM_CONSTANT`` — uniform environment radiance, sampled uniformly over the sphere (pdf 1/4π).

Emitters are chosen by binary search in ``scene.em_cdf``; every returned ``pdf_w`` of
:func:`sample_light` / :func:`light_pdf_w` includes ``em_pmf[e]``.
"""
import math

import numpy as np

from raylab._jit import njit
from raylab.core.frame import onb_duff
from raylab.core.vec import add, cross, dot, length, madd, mul, neg, normalize, sub, to_world
from raylab.geometry.offset import segment_tmax
from raylab.sampling.warp import (cosine_hemisphere_pdf, sample_cosine_hemisphere, sample_spherical_cap,
                                  sample_sphere_cone, sample_uniform_disk_concentric, sample_uniform_sphere,
                                  sample_uniform_triangle, sphere_cone, spherical_cap_pdf, uniform_sphere_pdf)
from raylab.scene.arrays import (EM_AREA_SPHERE, EM_AREA_TRI, EM_CONSTANT, EM_DIRECTIONAL, EM_POINT, EM_SPOT)

_BLACK = (0.0, 0.0, 0.0)
_Z = (0.0, 0.0, 1.0)


# ---------------------------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------------------------

@njit(_nrt=False)
def select_emitter(scene, u):
    """Emitter row for u in [0, 1) by binary search in ``em_cdf`` (-1 if there are none or all have pmf 0).

    Finds the first e with ``em_cdf[e + 1] > u``, so rows with zero probability are never chosen.
    """
    n = scene.em_type.shape[0]
    if n == 0:
        return -1
    lo = 0
    hi = n - 1
    while lo < hi:
        mid = (lo + hi) // 2
        if scene.em_cdf[mid + 1] <= u:
            lo = mid + 1
        else:
            hi = mid
    # u at or above a CDF that ends slightly below 1: take the last row with non-zero mass
    while lo >= 0 and scene.em_pmf[lo] <= 0.0:
        lo -= 1
    return lo


@njit(inline="always")
def _rgb(scene, e, k):
    return (scene.em_param[e, k], scene.em_param[e, k + 1], scene.em_param[e, k + 2])


@njit(inline="always")
def _vec(scene, e, k):
    return (scene.em_param[e, k], scene.em_param[e, k + 1], scene.em_param[e, k + 2])


@njit(inline="always")
def _tri(scene, prim):
    p0 = (scene.tri_p0[prim, 0], scene.tri_p0[prim, 1], scene.tri_p0[prim, 2])
    e1 = (scene.tri_e1[prim, 0], scene.tri_e1[prim, 1], scene.tri_e1[prim, 2])
    e2 = (scene.tri_e2[prim, 0], scene.tri_e2[prim, 1], scene.tri_e2[prim, 2])
    n = (scene.tri_ng[prim, 0], scene.tri_ng[prim, 1], scene.tri_ng[prim, 2])
    return p0, e1, e2, n


@njit(inline="always")
def _sphere(scene, prim):
    k = prim - scene.tri_p0.shape[0]
    c = (scene.sph_c[k, 0], scene.sph_c[k, 1], scene.sph_c[k, 2])
    return c, scene.sph_r[k], scene.sph_flip[k] != 0


@njit(inline="always")
def spot_falloff(cos_theta, cutoff, beam):
    """Mitsuba ``spot`` falloff: 1 for θ ≤ beam, (cutoff − θ)/(cutoff − beam) up to the cutoff, then 0."""
    theta = math.acos(min(1.0, max(-1.0, cos_theta)))
    if theta >= cutoff:
        return 0.0
    if theta <= beam or cutoff <= beam:
        return 1.0
    return (cutoff - theta) / (cutoff - beam)


@njit(inline="always")
def _bounding_sphere(scene):
    lo = (scene.bounds_lo[0], scene.bounds_lo[1], scene.bounds_lo[2])
    hi = (scene.bounds_hi[0], scene.bounds_hi[1], scene.bounds_hi[2])
    c = mul(add(lo, hi), 0.5)
    r = 0.5 * length(sub(hi, lo))
    return c, r


# ---------------------------------------------------------------------------------------------
# next-event estimation
# ---------------------------------------------------------------------------------------------

# Inlined into its callers: as a called function it received the scene by value, 255 machine
# words pushed per shadow ray, and that push sequence was the path tracer's hottest code when
# the stack frames fell badly (cbox pt-mis, one thread: 0.37 M samples/s with the call against
# 0.85 M/s inlined, in the same build; perf with a JIT symbol map, see README "Compile time").
@njit(inline="always")
def sample_light(scene, p, u_sel, u1, u2):
    """Sample an emitter and a direction from the shading point ``p`` towards it.

    Parameters
    ----------
    scene : SceneArrays
    p : 3-tuple
        Shading point.
    u_sel, u1, u2 : float
        Uniform numbers in [0, 1): emitter choice and the 2-D position/direction sample.

    Returns
    -------
    ok : bool
        False if nothing can arrive (no emitter, back side of a one-sided light, outside a spot cone).
    e : int
        Emitter row.
    wi : 3-tuple
        Unit direction from p towards the light.
    dist : float
        Distance to the sampled point (``inf`` for directional and environment light).
    Le : 3-tuple
        Radiance arriving along −wi; for delta lights the intensity/irradiance with the 1/d²
        falloff (and spot falloff) already applied.
    pdf_w : float
        Solid-angle pdf times ``em_pmf[e]``; for delta lights just ``em_pmf[e]``.
    is_delta : bool
        True for point, spot and directional lights.

    Notes
    -----
    The estimator of the direct light is f·cos·Le/pdf_w (Lecture §10, Algorithm 4). Area light:
    pdf_w = pmf·d²/(A·cos θl); sphere seen from outside: pmf/(2π(1 − cos θmax)), sin θmax = r/d_c.
    """
    fail = (False, -1, _Z, 0.0, _BLACK, 0.0, False)
    e = select_emitter(scene, u_sel)
    if e < 0:
        return fail
    pmf = scene.em_pmf[e]
    typ = scene.em_type[e]

    if typ == EM_AREA_TRI:
        p0, e1, e2, n = _tri(scene, scene.em_prim[e])
        b0, b1, b2 = sample_uniform_triangle(u1, u2)
        x = madd(madd(p0, e1, b1), e2, b2)
        area = 0.5 * length(cross(e1, e2))
        d = sub(x, p)
        d2 = dot(d, d)
        if not (d2 > 0.0) or area <= 0.0:
            return fail
        dist = math.sqrt(d2)
        wi = mul(d, 1.0 / dist)
        cos_l = -dot(wi, n)
        if cos_l <= 0.0:
            return fail      # the back of a one-sided emitter
        return True, e, wi, dist, _rgb(scene, e, 0), pmf * d2 / (area * cos_l), False

    if typ == EM_AREA_SPHERE:
        c, r, flip = _sphere(scene, scene.em_prim[e])
        ok, wi, pdf_c, dist = sample_sphere_cone(u1, u2, p, c, r)
        if ok:
            # ---- directions uniform in the cone subtended by the sphere [pbrt-v3 Sphere::Sample(ref)] ----
            if not (dist > 0.0):
                return fail
            n = normalize(sub(madd(p, wi, dist), c))
            if flip:
                n = neg(n)
            if -dot(wi, n) <= 0.0:
                return fail
            return True, e, wi, dist, _rgb(scene, e, 0), pmf * pdf_c, False
        # ---- inside (or on) the sphere: uniform area sampling ----
        q = sample_uniform_sphere(u1, u2)
        x = madd(c, q, r)
        n = neg(q) if flip else q
        d = sub(x, p)
        d2 = dot(d, d)
        if not (d2 > 0.0):
            return fail
        dist = math.sqrt(d2)
        wi = mul(d, 1.0 / dist)
        cos_l = -dot(wi, n)
        if cos_l <= 0.0:
            return fail
        area = 4.0 * math.pi * r * r
        return True, e, wi, dist, _rgb(scene, e, 0), pmf * d2 / (area * cos_l), False

    if typ == EM_POINT or typ == EM_SPOT:
        pos = _vec(scene, e, 3)
        d = sub(pos, p)
        d2 = dot(d, d)
        if not (d2 > 0.0):
            return fail
        dist = math.sqrt(d2)
        wi = mul(d, 1.0 / dist)
        k = 1.0 / d2
        if typ == EM_SPOT:
            k *= spot_falloff(-dot(wi, _vec(scene, e, 6)), scene.em_param[e, 9], scene.em_param[e, 10])
            if k <= 0.0:
                return fail
        I = _rgb(scene, e, 0)
        return True, e, wi, dist, (I[0] * k, I[1] * k, I[2] * k), pmf, True

    if typ == EM_DIRECTIONAL:
        wi = neg(_vec(scene, e, 6))
        return True, e, wi, np.inf, _rgb(scene, e, 0), pmf, True

    if typ == EM_CONSTANT:
        wi = sample_uniform_sphere(u1, u2)
        return True, e, wi, np.inf, _rgb(scene, e, 0), pmf * uniform_sphere_pdf(), False
    return fail


SHADOW_EPS = 1e-4
"""Shadow rays stop this fraction short of the light sample (Mitsuba's ShadowEpsilon idea)."""


@njit(_nrt=False)
def shadow_ray_tmax(scene, e, o, p, wi, dist):
    """Where a shadow ray from ``o`` towards the point :func:`sample_light` chose on emitter ``e``
    (at ``dist`` along ``wi`` from the shading point ``p``) must stop so that it cannot hit the
    light itself (Lecture §4).

    The relative shortening dist·(1 − ``SHADOW_EPS``) alone fails far from the origin: a Cornell
    box scaled by 1e-5 and moved 1e5 away rendered 16 % too dark, because the light point's
    rounding error grows with its coordinates while the shortening shrinks with the scene. For
    an area light the ray also stops at the light's plane moved towards ``p`` by the origin
    offset's rule (:func:`raylab.geometry.offset.segment_tmax`), measured from the ray's actual
    origin ``o``.
    """
    typ = scene.em_type[e]
    x = madd(p, wi, dist)
    if typ == EM_AREA_TRI:
        n = _tri(scene, scene.em_prim[e])[3]
    elif typ == EM_AREA_SPHERE:
        n = normalize(sub(x, _sphere(scene, scene.em_prim[e])[0]))
    else:
        return dist * (1.0 - SHADOW_EPS)
    return segment_tmax(o, x, n, wi, dist, SHADOW_EPS)


@njit(_nrt=False)
def light_pdf_w(scene, e, p_ref, p_light, n_light, wi):
    """Solid-angle pdf (times ``em_pmf[e]``) with which :func:`sample_light` at ``p_ref`` picks ``wi``.

    For MIS when a BSDF-sampled ray from ``p_ref`` along ``wi`` hits emitter ``e`` at ``p_light``
    with stored geometric normal ``n_light`` (Lecture §11). 0 for delta lights, directional light,
    and for the back side of one-sided emitters (which :func:`sample_light` never returns).
    """
    typ = scene.em_type[e]
    pmf = scene.em_pmf[e]
    if typ == EM_CONSTANT:
        return pmf * uniform_sphere_pdf()
    if typ == EM_AREA_TRI:
        p0, e1, e2, n = _tri(scene, scene.em_prim[e])
        area = 0.5 * length(cross(e1, e2))
        cos_l = -dot(wi, n_light)
        if cos_l <= 0.0 or area <= 0.0:
            return 0.0
        d = sub(p_light, p_ref)
        return pmf * dot(d, d) / (area * cos_l)
    if typ == EM_AREA_SPHERE:
        c, r, flip = _sphere(scene, scene.em_prim[e])
        cos_l = -dot(wi, n_light)
        if cos_l <= 0.0:
            return 0.0
        outside, axis, dc, cos_max, omc = sphere_cone(p_ref, c, r)
        if outside:
            # every direction that hits the sphere lies in its cone: 1/(2π(1 − cos θmax))
            return pmf / (2.0 * math.pi * omc)
        d = sub(p_light, p_ref)
        return pmf * dot(d, d) / (4.0 * math.pi * r * r * cos_l)
    return 0.0


@njit(_nrt=False)
def emitted(scene, e, p, n_light, w_out):
    """Radiance leaving emitter ``e`` at ``p`` towards ``w_out``.

    One-sided (README item 8): area lights emit only where dot(n_light, w_out) > 0, with
    ``n_light`` the stored geometric normal (outward for spheres, inward if flipped). The
    environment returns its radiance; delta lights cannot be hit and return 0.
    """
    typ = scene.em_type[e]
    if typ == EM_AREA_TRI or typ == EM_AREA_SPHERE:
        if dot(n_light, w_out) > 0.0:
            return _rgb(scene, e, 0)
        return _BLACK
    if typ == EM_CONSTANT:
        return _rgb(scene, e, 0)
    return _BLACK


@njit(_nrt=False)
def env_radiance(scene, d):
    """Radiance of an escaping ray with direction ``d``: the constant environment, or 0 without one."""
    e = scene.env_em
    if e < 0:
        return _BLACK
    return _rgb(scene, e, 0)


# ---------------------------------------------------------------------------------------------
# emission sampling for light tracing / BDPT
# ---------------------------------------------------------------------------------------------

@njit(_nrt=False)
def sample_emission(scene, u_sel, u1, u2, u3, u4):
    """Start a light path: an emitter, a point on it and a direction leaving it (Lecture §12).

    Returns
    -------
    ok : bool
    e : int
        Emitter row.
    p : 3-tuple
        Origin of the light path.
    n : 3-tuple
        Emitter normal at p; for point, spot, directional and environment light it equals ``w``
        so that |n·w| = 1 in the weight below.
    w : 3-tuple
        Direction the light travels.
    Le : 3-tuple
        Radiance (area, environment), intensity times spot falloff (point, spot) or irradiance
        (directional).
    pdf_a : float
        Density of p per unit area times ``em_pmf[e]`` (for point and spot lights just the pmf,
        a discrete position).
    pdf_w : float
        Density of w per unit solid angle given p (1 for the delta direction of a directional light).

    Notes
    -----
    The starting throughput of a light path is Le·|n·w|/(pdf_a·pdf_w); its expectation is the
    emitter power divided by nothing, i.e. E[Le·|n·w|/(pdf_a·pdf_w)] = Φ (area: π·A·L; point:
    4π·I; directional and environment: power through the disk of the scene's bounding sphere,
    π R²·E and 4π·π R²·L).

    * area: uniform position, cosine-weighted direction about n (pdf_w = cos/π);
    * point: uniform sphere of directions; spot: uniform in the cutoff cone;
    * directional / environment: a uniform point on the disk of radius R (the bounding sphere of
      ``bounds_lo/hi``) perpendicular to w, one radius behind the centre; environment directions
      uniform on the sphere.
    """
    fail = (False, -1, _BLACK, _Z, _Z, _BLACK, 0.0, 0.0)
    e = select_emitter(scene, u_sel)
    if e < 0:
        return fail
    pmf = scene.em_pmf[e]
    typ = scene.em_type[e]

    if typ == EM_AREA_TRI or typ == EM_AREA_SPHERE:
        if typ == EM_AREA_TRI:
            p0, e1, e2, n = _tri(scene, scene.em_prim[e])
            b0, b1, b2 = sample_uniform_triangle(u1, u2)
            x = madd(madd(p0, e1, b1), e2, b2)
            area = 0.5 * length(cross(e1, e2))
        else:
            c, r, flip = _sphere(scene, scene.em_prim[e])
            q = sample_uniform_sphere(u1, u2)
            x = madd(c, q, r)
            n = neg(q) if flip else q
            area = 4.0 * math.pi * r * r
        if area <= 0.0:
            return fail
        s, t = onb_duff(n)
        wl = sample_cosine_hemisphere(u3, u4)
        if wl[2] <= 0.0:
            return fail
        w = to_world(wl, s, t, n)
        return True, e, x, n, w, _rgb(scene, e, 0), pmf / area, cosine_hemisphere_pdf(wl[2])

    if typ == EM_POINT:
        w = sample_uniform_sphere(u3, u4)
        return True, e, _vec(scene, e, 3), w, w, _rgb(scene, e, 0), pmf, uniform_sphere_pdf()

    if typ == EM_SPOT:
        axis = _vec(scene, e, 6)
        cutoff = scene.em_param[e, 9]
        cos_cut = math.cos(cutoff)
        s, t = onb_duff(axis)
        w = normalize(to_world(sample_spherical_cap(u3, u4, cos_cut), s, t, axis))
        k = spot_falloff(dot(w, axis), cutoff, scene.em_param[e, 10])
        if k <= 0.0:
            return fail
        I = _rgb(scene, e, 0)
        return True, e, _vec(scene, e, 3), w, w, (I[0] * k, I[1] * k, I[2] * k), pmf, spherical_cap_pdf(cos_cut)

    if typ == EM_DIRECTIONAL or typ == EM_CONSTANT:
        c, R = _bounding_sphere(scene)
        if not (R > 0.0 and R < np.inf):
            return fail
        if typ == EM_DIRECTIONAL:
            w = _vec(scene, e, 6)
            pdf_w = 1.0
        else:
            w = sample_uniform_sphere(u3, u4)
            pdf_w = uniform_sphere_pdf()
        s, t = onb_duff(w)
        dx, dy = sample_uniform_disk_concentric(u1, u2)
        x = add(madd(c, w, -R), add(mul(s, dx * R), mul(t, dy * R)))
        return True, e, x, w, w, _rgb(scene, e, 0), pmf / (math.pi * R * R), pdf_w
    return fail


@njit(_nrt=False)
def emission_pdf(scene, e, p, n, w):
    """Densities with which :func:`sample_emission` starts a light path at ``p`` along ``w`` on emitter ``e``.

    Parameters
    ----------
    scene : SceneArrays
    e : int
        Emitter row.
    p : 3-tuple
        Origin of the light path (a point on the emitter; ignored where the density is constant).
    n : 3-tuple
        Emitter normal at ``p`` (the stored geometric normal: outward for spheres, inward if
        flipped); only area emitters use it.
    w : 3-tuple
        Unit direction the light travels.

    Returns
    -------
    pdf_a : float
        Area density of ``p`` times ``em_pmf[e]``: pmf/A (triangle), pmf/(4πr²) (sphere), pmf
        (point, spot: a discrete position), pmf/(πR²) (directional, environment: a point on the
        disk of radius R of the scene's bounding sphere).
    pdf_w : float
        Solid-angle density of ``w`` given ``p``: max(n·w, 0)/π (area emitters are one-sided),
        1/(4π) (point, environment), 1/(2π(1 − cos θcutoff)) inside a spot's cutoff cone and 0
        outside, 1 for the delta direction of a directional light (by convention; see
        :func:`emitter_is_delta_dir`).

    Notes
    -----
    Equal to the ``pdf_a``, ``pdf_w`` that :func:`sample_emission` returns for what it samples
    (tested exactly in ``tests/lights/test_emission.py``). How BDPT uses it [Veach97 §10.2;
    pbrt-v4 ``Vertex::PdfLightOrigin``, ``Vertex::PdfLight``]:

    * s = 0 (a camera sub-path hits emitter ``e`` at ``p`` with normal ``n``, travelling along
      ``d``): the density with which the light sub-path would have produced this vertex is
      ``emission_pdf(scene, e, p, n, −d)``; its ``pdf_a`` is the vertex's own (reverse) area
      density, and ``pdf_w`` converted to area at the previous camera vertex,
      pdf_w·|cos θ_prev|/dist², is that of the vertex before it.
    * an escaping camera ray along ``d`` (constant environment): ``p`` is irrelevant (pass any
      point, and n = −d); ``pdf_a`` = pmf/(πR²) and ``pdf_w`` = 1/(4π). As in pbrt-v4 the two
      roles swap for a light at infinity: the vertex at infinity gets the direction density
      em_pmf[e]·pdf_w (solid angle), and the camera vertex x before it the planar density
      (pdf_a/em_pmf[e])·|cos θ_x| = |cos θ_x|/(πR²) (the pmf counted once, with the origin).
    * delta lights (:func:`emitter_is_delta_pos`, :func:`emitter_is_delta_dir`) cannot be hit,
      so s = 0 never applies to them; their densities still enter the MIS weights of the
      strategies with s ≥ 1.

    References
    ----------
    .. [1] E. Veach, PhD thesis, Stanford, 1997, ch. 10.
    .. [2] M. Pharr, W. Jakob, G. Humphreys, pbrt-v4, ``src/pbrt/lights.cpp`` (``PDF_Le``).
    """
    typ = scene.em_type[e]
    pmf = scene.em_pmf[e]
    if typ == EM_AREA_TRI:
        p0, e1, e2, ng = _tri(scene, scene.em_prim[e])
        area = 0.5 * length(cross(e1, e2))
        if area <= 0.0:
            return 0.0, 0.0
        return pmf / area, cosine_hemisphere_pdf(dot(n, w))
    if typ == EM_AREA_SPHERE:
        c, r, flip = _sphere(scene, scene.em_prim[e])
        area = 4.0 * math.pi * r * r
        if area <= 0.0:
            return 0.0, 0.0
        return pmf / area, cosine_hemisphere_pdf(dot(n, w))
    if typ == EM_POINT:
        return pmf, uniform_sphere_pdf()
    if typ == EM_SPOT:
        cos_cut = math.cos(scene.em_param[e, 9])
        if dot(w, _vec(scene, e, 6)) > cos_cut:
            return pmf, spherical_cap_pdf(cos_cut)
        return pmf, 0.0
    if typ == EM_DIRECTIONAL or typ == EM_CONSTANT:
        c, R = _bounding_sphere(scene)
        if not (R > 0.0 and R < np.inf):
            return 0.0, 0.0
        pdf_a = pmf / (math.pi * R * R)
        if typ == EM_DIRECTIONAL:
            return pdf_a, 1.0
        return pdf_a, uniform_sphere_pdf()
    return 0.0, 0.0


@njit(_nrt=False)
def emitter_is_delta_pos(scene, e):
    """True if emitter ``e`` emits from a single point (point and spot lights): its position
    cannot be hit by a ray, and ``pdf_a`` of :func:`emission_pdf` is a discrete probability."""
    typ = scene.em_type[e]
    return typ == EM_POINT or typ == EM_SPOT


@njit(_nrt=False)
def emitter_is_delta_dir(scene, e):
    """True if emitter ``e`` emits in a single direction (directional light): ``pdf_w`` of
    :func:`emission_pdf` is 1 by convention and the light cannot be reached by a sampled direction."""
    return scene.em_type[e] == EM_DIRECTIONAL


# ---------------------------------------------------------------------------------------------
# batch drivers (tests, lecture plots)
# ---------------------------------------------------------------------------------------------

@njit
def sample_light_batch(scene, p, u):
    """:func:`sample_light` at point ``p`` for each row (u_sel, u1, u2) of ``u`` (N, 3).

    Returns ok (N,), e (N,) int64, wi (N, 3), dist (N,), Le (N, 3), pdf_w (N,), is_delta (N,).
    """
    n = u.shape[0]
    ok = np.zeros(n, dtype=np.bool_)
    ee = np.full(n, -1, dtype=np.int64)
    wi = np.zeros((n, 3))
    dist = np.zeros(n)
    Le = np.zeros((n, 3))
    pdf = np.zeros(n)
    delta = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        o, e, w, d, L, pw, dl = sample_light(scene, p, u[i, 0], u[i, 1], u[i, 2])
        if o:
            ok[i] = True
            ee[i] = e
            for k in range(3):
                wi[i, k] = w[k]
                Le[i, k] = L[k]
            dist[i] = d
            pdf[i] = pw
            delta[i] = dl
    return ok, ee, wi, dist, Le, pdf, delta


@njit
def sample_emission_batch(scene, u):
    """:func:`sample_emission` for each row (u_sel, u1, u2, u3, u4) of ``u`` (N, 5).

    Returns ok (N,), e (N,), p (N, 3), n (N, 3), w (N, 3), Le (N, 3), pdf_a (N,), pdf_w (N,).
    """
    m = u.shape[0]
    ok = np.zeros(m, dtype=np.bool_)
    ee = np.full(m, -1, dtype=np.int64)
    P = np.zeros((m, 3))
    N = np.zeros((m, 3))
    W = np.zeros((m, 3))
    Le = np.zeros((m, 3))
    pa = np.zeros(m)
    pw = np.zeros(m)
    for i in range(m):
        o, e, p, n, w, L, a, b = sample_emission(scene, u[i, 0], u[i, 1], u[i, 2], u[i, 3], u[i, 4])
        if o:
            ok[i] = True
            ee[i] = e
            for k in range(3):
                P[i, k] = p[k]
                N[i, k] = n[k]
                W[i, k] = w[k]
                Le[i, k] = L[k]
            pa[i] = a
            pw[i] = b
    return ok, ee, P, N, W, Le, pa, pw


@njit
def light_pdf_w_batch(scene, e, p_ref, p_lights, n_lights, wis):
    """:func:`light_pdf_w` of emitter ``e`` seen from ``p_ref`` for each row of the (N, 3) arrays."""
    out = np.zeros(wis.shape[0])
    for i in range(wis.shape[0]):
        out[i] = light_pdf_w(scene, e, p_ref, (p_lights[i, 0], p_lights[i, 1], p_lights[i, 2]),
                             (n_lights[i, 0], n_lights[i, 1], n_lights[i, 2]),
                             (wis[i, 0], wis[i, 1], wis[i, 2]))
    return out


@njit
def emission_pdf_batch(scene, e, P, N, W):
    """:func:`emission_pdf` of emitter ``e`` for each row of the (M, 3) arrays ``P``, ``N``, ``W``.

    Returns pdf_a (M,), pdf_w (M,).
    """
    m = W.shape[0]
    pa = np.zeros(m)
    pw = np.zeros(m)
    for i in range(m):
        a, b = emission_pdf(scene, e, (P[i, 0], P[i, 1], P[i, 2]), (N[i, 0], N[i, 1], N[i, 2]),
                            (W[i, 0], W[i, 1], W[i, 2]))
        pa[i] = a
        pw[i] = b
    return pa, pw
