"""BSDF kernels: evaluation, sampling and pdf for every ``MAT_*`` code (Lecture §3, §8).

Conventions
-----------
World-space ``wo`` and ``wi`` both point away from the surface; ``ng`` is the stored unit
geometric normal (not flipped toward the ray) and ``ns`` the shading normal on the same side.
Lobes are evaluated in the shading frame ``onb_duff(ns)``, as in Mitsuba and pbrt.

* **Sides.** One-sided BSDFs (``diffuse``, ``phong``, ``conductor``, ``roughconductor``,
  ``plastic`` without ``MATF_TWOSIDED``) are black when ``wo`` is behind ``ng``. Two-sided ones
  (the flag, ``dielectric``, ``thindielectric``, ``lecture``) flip ``ng`` and ``ns`` to the side of
  ``wo`` first; ``dielectric`` and ``lecture`` then know whether ``wo`` is inside (η → 1/η).
* **Shading vs geometric normal.** A reflection lobe is non-zero only if ``wi`` is on the side
  of ``wo`` with respect to *both* normals, and a transmission only if ``wi`` is on the other side
  of both (pbrt-v3's ``BSDF::f`` geometric test plus Mitsuba's shading-frame test); sampled
  directions that fail the test are rejected (``ok = False``), so the pdf and the sampler agree.
* **mode** 0 = radiance (camera paths): refraction scales by 1/η² (Mitsuba ``dielectric``).
  mode 1 = importance (light paths): no 1/η², and every value is multiplied by the adjoint
  shading-normal correction |wo·ns||wi·ng| / (|wo·ng||wi·ns|) [Veach97 eq. 5.19; pbrt-v3
  ``CorrectShadingNormal``].
* ``bsdf_eval`` returns f(wo, wi)·|cos θi| (shading cosine) of the non-delta lobes only;
  ``bsdf_pdf`` the solid-angle density with which ``bsdf_sample`` produces ``wi`` through its
  non-delta lobes (including the lobe-selection probability). ``bsdf_sample`` returns
  ``weight = f·|cos|/pdf`` of the estimator it uses; for a delta lobe ``pdf_w`` is its selection
  probability and ``is_delta`` is True; it also returns the relative IOR ``eta`` the sampled
  direction crosses (1 for reflection).

Materials
---------
``MAT_DIFFUSE``       f = ρ/π, cosine sampling.
``MAT_PHONG``         f = kd/π + ks·(e+2)/(2π)·cosᵉα (α from the mirror direction of wo); one-sample
                      mixture of cosine and Phong-lobe sampling with P(lobe) ∝ mean(ks) : mean(kd),
                      weight = f·cos / (mixture pdf).
``MAT_CONDUCTOR``     delta mirror, F = specular_reflectance.
``MAT_DIELECTRIC``    delta reflect/refract chosen with probability F (exact unpolarised Fresnel),
                      weight specular_reflectance or specular_transmittance·(1/η² in radiance mode).
``MAT_ROUGHCONDUCTOR`` f·cos = F·D(h)·G1(wo,h)·G1(wi,h)/(4 cos θo), GGX, visible-normal sampling.
``MAT_PLASTIC``       Mitsuba ``plastic``: delta coat F_o·R_s chosen w.p. ∝ F_o·w_s, diffuse base
                      ρ/(1−Fdr)·(1/η²)(1−F_o)(1−F_i)/π chosen w.p. ∝ (1−F_o)(1−w_s),
                      w_s = mean(R_s)/(mean(ρ)+mean(R_s)).
``MAT_THINDIELECTRIC`` delta: R' = 2R/(1+R) mirror, else straight through (−wo), no η scaling.
``MAT_LECTURE``       the lecture's lobes: Pd, Ps, Pt = max RGB of kd, ks, kt, lobe k chosen with
                      probability P_k/Σ and its colour divided by P_k/Σ; diffuse kd/π, specular
                      ks·Phong lobe (exponent 0 = delta mirror), transmission kt (delta refraction
                      with η, total internal reflection mirrors).

References
----------
.. [1] E. Veach, *Robust Monte Carlo Methods for Light Transport Simulation*, PhD thesis, 1997, ch. 5.
.. [2] W. Jakob et al., Mitsuba 3, ``src/bsdfs/{diffuse,conductor,roughconductor,dielectric,
       thindielectric,plastic}.cpp``.
.. [3] E. Lafortune, Y. Willems, "Using the modified Phong reflectance model for physically based
       rendering", 1994 (the (e+2)/(2π) normalisation and lobe sampling).
"""
import math

import numpy as np

from raylab._jit import njit
from raylab.core.frame import onb_duff
from raylab.core.vec import dot, neg, to_local, to_world
from raylab.materials.fresnel import fresnel_dielectric, refract_local, thin_reflectance
from raylab.materials.microfacet import (ggx_d, ggx_g1, ggx_normal_pdf, ggx_sample_normal, ggx_sample_visible,
                                         ggx_visible_pdf)
from raylab.sampling.warp import (cosine_hemisphere_pdf, phong_lobe_pdf, sample_cosine_hemisphere,
                                  sample_phong_lobe)
from raylab.scene.arrays import (LOBE_NONDELTA, MAT_CONDUCTOR, MAT_DIELECTRIC, MAT_DIFFUSE, MAT_LECTURE, MAT_PHONG,
                                 MAT_PLASTIC, MAT_ROUGHCONDUCTOR, MAT_THINDIELECTRIC, MATF_TWOSIDED)

_INV_PI = 1.0 / math.pi
_BLACK = (0.0, 0.0, 0.0)


# ---------------------------------------------------------------------------------------------
# frame and side handling
# ---------------------------------------------------------------------------------------------

@njit(inline="always")
def _is_twosided(typ, flags):
    return ((flags & MATF_TWOSIDED) != 0 or typ == MAT_DIELECTRIC or typ == MAT_THINDIELECTRIC
            or typ == MAT_LECTURE)


@njit(inline="always")
def _orient(typ, flags, wo, ng, ns):
    """(ok, front, ng', ns'): the normals on the side of wo; ok False if a one-sided BSDF is seen from behind."""
    c = dot(wo, ng)
    if c > 0.0:
        return True, True, ng, ns
    if c < 0.0 and _is_twosided(typ, flags):
        return True, False, neg(ng), neg(ns)
    return False, True, ng, ns


@njit(inline="always")
def _adjoint_factor(wo, wi, ng, ns):
    """Shading-normal correction of the adjoint BSDF, |wo·ns||wi·ng| / (|wo·ng||wi·ns|) [Veach97 eq. 5.19]."""
    den = abs(dot(wo, ng)) * abs(dot(wi, ns))
    if den <= 0.0:
        return 0.0
    return abs(dot(wo, ns)) * abs(dot(wi, ng)) / den


@njit(inline="always")
def _mean3(p, k):
    return (p[k] + p[k + 1] + p[k + 2]) * (1.0 / 3.0)


@njit(inline="always")
def _max3(p, k):
    return max(p[k], max(p[k + 1], p[k + 2]))


@njit(inline="always")
def _scale3(p, k, s):
    return (p[k] * s, p[k + 1] * s, p[k + 2] * s)


@njit(inline="always")
def _reflect_local(w):
    return (-w[0], -w[1], w[2])


@njit(inline="always")
def _phong_cos_alpha(wo_l, wi_l):
    """cos of the angle between wi and the mirror direction of wo (both local, z-up), clamped at 0."""
    return max(0.0, -wo_l[0] * wi_l[0] - wo_l[1] * wi_l[1] + wo_l[2] * wi_l[2])


@njit(inline="always")
def _sample_phong_dir(wo_l, e, u1, u2):
    """A direction from the lecture's Phong lobe cosᵉα about the mirror direction of wo (local frame)."""
    r = _reflect_local(wo_l)
    a, b = onb_duff(r)
    return to_world(sample_phong_lobe(u1, u2, e), a, b, r)


# ---------------------------------------------------------------------------------------------
# per-material non-delta parts (local shading frame, both cosines known positive)
# ---------------------------------------------------------------------------------------------

@njit(inline="always")
def _phong_probs(p):
    """P(specular lobe) for MAT_PHONG: mean(ks)/(mean(kd)+mean(ks)) (Mitsuba 0.6 ``phong``)."""
    d = _mean3(p, 0)
    s = _mean3(p, 3)
    if d + s <= 0.0:
        return 0.0
    return s / (d + s)


@njit
def _phong_eval(p, wo_l, wi_l):
    c = wi_l[2]
    e = p[6]
    ca = _phong_cos_alpha(wo_l, wi_l)
    lobe = (e + 2.0) * (0.5 * _INV_PI) * ca ** e if ca > 0.0 else 0.0
    return ((p[0] * _INV_PI + p[3] * lobe) * c, (p[1] * _INV_PI + p[4] * lobe) * c,
            (p[2] * _INV_PI + p[5] * lobe) * c)


@njit
def _phong_pdf(p, wo_l, wi_l):
    ps = _phong_probs(p)
    ca = _phong_cos_alpha(wo_l, wi_l)
    spec = phong_lobe_pdf(ca, p[6]) if ca > 0.0 else 0.0
    return ps * spec + (1.0 - ps) * cosine_hemisphere_pdf(wi_l[2])


@njit
def _ggx_eval(p, wo_l, wi_l):
    hx = wo_l[0] + wi_l[0]
    hy = wo_l[1] + wi_l[1]
    hz = wo_l[2] + wi_l[2]
    il = 1.0 / math.sqrt(hx * hx + hy * hy + hz * hz)
    h = (hx * il, hy * il, hz * il)
    au = p[3]
    av = p[4]
    v = ggx_d(h, au, av) * ggx_g1(wo_l, h, au, av) * ggx_g1(wi_l, h, au, av) / (4.0 * wo_l[2])
    return (p[0] * v, p[1] * v, p[2] * v)


@njit
def _ggx_pdf(p, wo_l, wi_l):
    hx = wo_l[0] + wi_l[0]
    hy = wo_l[1] + wi_l[1]
    hz = wo_l[2] + wi_l[2]
    il = 1.0 / math.sqrt(hx * hx + hy * hy + hz * hz)
    h = (hx * il, hy * il, hz * il)
    au = p[3]
    av = p[4]
    if p[5] != 0.0:
        # D_wo(h)/(4 wo·h) = D(h) G1(wo, h)/(4 cos θo)  [Heitz 2018, eq. 17 with the reflection Jacobian]
        return ggx_visible_pdf(wo_l, h, au, av) / (4.0 * dot(wo_l, h))
    return ggx_normal_pdf(h, au, av) / (4.0 * dot(wo_l, h))


@njit(inline="always")
def _plastic_probs(p, fo):
    """(P(specular), P(diffuse)) of Mitsuba ``plastic`` given F at wo."""
    d = _mean3(p, 0)
    s = _mean3(p, 6)
    ws = s / (d + s) if d + s > 0.0 else 0.0
    a = fo * ws
    b = (1.0 - fo) * (1.0 - ws)
    if a + b <= 0.0:
        return 0.0, 0.0
    return a / (a + b), b / (a + b)


@njit
def _plastic_eval(p, wo_l, wi_l):
    eta = p[3]
    fo, _ = fresnel_dielectric(wo_l[2], eta)
    fi, _ = fresnel_dielectric(wi_l[2], eta)
    k = (1.0 - fo) * (1.0 - fi) / (eta * eta) * wi_l[2] * _INV_PI
    fdr = p[4]
    if p[5] != 0.0:
        return (p[0] / (1.0 - p[0] * fdr) * k, p[1] / (1.0 - p[1] * fdr) * k, p[2] / (1.0 - p[2] * fdr) * k)
    s = k / (1.0 - fdr)
    return (p[0] * s, p[1] * s, p[2] * s)


@njit
def _plastic_pdf(p, wo_l, wi_l):
    fo, _ = fresnel_dielectric(wo_l[2], p[3])
    _, pd = _plastic_probs(p, fo)
    return pd * cosine_hemisphere_pdf(wi_l[2])


@njit(inline="always")
def _lecture_probs(p):
    """(pd, ps, pt) = (Pd, Ps, Pt)/Σ with P = max RGB component (Lecture §8, "Добавляем цвет")."""
    a = _max3(p, 0)
    b = _max3(p, 3)
    c = _max3(p, 7)
    s = a + b + c
    if s <= 0.0:
        return 0.0, 0.0, 0.0
    return a / s, b / s, c / s


@njit
def _lecture_eval(p, wo_l, wi_l):
    c = wi_l[2]
    e = p[6]
    lobe = 0.0
    if e > 0.0:
        ca = _phong_cos_alpha(wo_l, wi_l)
        lobe = (e + 2.0) * (0.5 * _INV_PI) * ca ** e if ca > 0.0 else 0.0
    return ((p[0] * _INV_PI + p[3] * lobe) * c, (p[1] * _INV_PI + p[4] * lobe) * c,
            (p[2] * _INV_PI + p[5] * lobe) * c)


@njit
def _lecture_pdf(p, wo_l, wi_l):
    pd, ps, _ = _lecture_probs(p)
    v = pd * cosine_hemisphere_pdf(wi_l[2])
    if p[6] > 0.0 and ps > 0.0:
        ca = _phong_cos_alpha(wo_l, wi_l)
        if ca > 0.0:
            v += ps * phong_lobe_pdf(ca, p[6])
    return v


@njit(inline="always")
def _has_nondelta(typ):
    return not (typ == MAT_CONDUCTOR or typ == MAT_DIELECTRIC or typ == MAT_THINDIELECTRIC)


# ---------------------------------------------------------------------------------------------
# public dispatch
# ---------------------------------------------------------------------------------------------

@njit(inline="always")
def _local_pair(mat_type, mat_flags, m, wo, wi, ng, ns):
    """(ok, typ, wo_l, wi_l): ``wo`` and ``wi`` in material ``m``'s shading frame on the side of
    ``wo`` (``_orient``); ``ok`` False where the non-delta lobes are zero — a delta-only material,
    a one-sided BSDF seen from behind, ``wi`` not on ``wo``'s side of both normals (module notes).
    What ``bsdf_eval``, ``bsdf_pdf`` and ``bsdf_eval_pdf`` share."""
    typ = mat_type[m]
    z = (0.0, 0.0, 1.0)
    if not _has_nondelta(typ):
        return False, typ, z, z
    ok, front, ng2, ns2 = _orient(typ, mat_flags[m], wo, ng, ns)
    if not ok or dot(wi, ng2) <= 0.0:
        return False, typ, z, z
    s, t = onb_duff(ns2)
    wo_l = to_local(wo, s, t, ns2)
    wi_l = to_local(wi, s, t, ns2)
    return not (wo_l[2] <= 0.0 or wi_l[2] <= 0.0), typ, wo_l, wi_l


@njit(inline="always")
def _eval_local(typ, p, wo_l, wi_l):
    """f·cos θi of the non-delta lobes in the shading frame (radiance mode)."""
    if typ == MAT_DIFFUSE:
        c = wi_l[2] * _INV_PI
        return (p[0] * c, p[1] * c, p[2] * c)
    elif typ == MAT_PHONG:
        return _phong_eval(p, wo_l, wi_l)
    elif typ == MAT_ROUGHCONDUCTOR:
        return _ggx_eval(p, wo_l, wi_l)
    elif typ == MAT_PLASTIC:
        return _plastic_eval(p, wo_l, wi_l)
    return _lecture_eval(p, wo_l, wi_l)


@njit(inline="always")
def _pdf_local(typ, p, wo_l, wi_l):
    """Solid-angle density of the non-delta lobes' sampling in the shading frame."""
    if typ == MAT_DIFFUSE:
        return cosine_hemisphere_pdf(wi_l[2])
    elif typ == MAT_PHONG:
        return _phong_pdf(p, wo_l, wi_l)
    elif typ == MAT_ROUGHCONDUCTOR:
        return _ggx_pdf(p, wo_l, wi_l)
    elif typ == MAT_PLASTIC:
        return _plastic_pdf(p, wo_l, wi_l)
    return _lecture_pdf(p, wo_l, wi_l)


@njit(_nrt=False)
def bsdf_eval(scene, m, wo, wi, ng, ns, mode):
    """f(wo, wi)·|cos θi| of the non-delta lobes of material ``m``.

    Parameters
    ----------
    scene : SceneArrays
    m : int
        Material row.
    wo, wi : 3-tuples
        Unit directions away from the surface (towards the previous vertex / the next one).
    ng, ns : 3-tuples
        Stored geometric normal and shading normal (same side).
    mode : int
        0 radiance, 1 importance (adjoint shading-normal correction, no 1/η²).

    Returns
    -------
    rgb : 3-tuple
        Zero for delta-only materials and for configurations the BSDF does not cover.

    Notes
    -----
    Lecture §8: the reflected-radiance integrand is L(ωi)·R(ωi, ωr)·cos(n, ωi); this returns
    R·cos. See the module docstring for the per-material formulas.
    """
    ok, typ, wo_l, wi_l = _local_pair(scene.mat_type, scene.mat_flags, m, wo, wi, ng, ns)
    if not ok:
        return _BLACK
    f = _eval_local(typ, scene.mat_param[m], wo_l, wi_l)
    if mode == 1:
        k = _adjoint_factor(wo, wi, ng, ns)
        f = (f[0] * k, f[1] * k, f[2] * k)
    return f


@njit(_nrt=False)
def bsdf_pdf(scene, m, wo, wi, ng, ns):
    """Solid-angle density of ``bsdf_sample`` producing ``wi`` through a non-delta lobe.

    Includes the lobe-selection probability (so for plastic it is P(diffuse)·cos θi/π); 0 for
    delta-only materials and where ``bsdf_sample`` would reject the direction. Used as the BSDF
    strategy's pdf in MIS (Lecture §11).
    """
    ok, typ, wo_l, wi_l = _local_pair(scene.mat_type, scene.mat_flags, m, wo, wi, ng, ns)
    if not ok:
        return 0.0
    return _pdf_local(typ, scene.mat_param[m], wo_l, wi_l)


@njit(inline="always")
def bsdf_eval_pdf(scene, m, wo, wi, ng, ns, mode):
    """``bsdf_eval(wo, wi)``, ``bsdf_pdf(wo, wi)`` and the reverse density ``bsdf_pdf(wi, wo)``
    from one shading frame: (f·|cos θi|, pdf_fwd, pdf_rev), the same numbers bit for bit.

    Bidirectional methods need all three at every connection (the contribution, and the densities
    of both neighbours for the MIS weights); Mitsuba 3's ``BSDF::eval_pdf`` is the same idea. The
    non-delta lobes are reflections, so where ``wi`` passes the side tests for ``wo`` the two
    directions lie on one side and the reverse call would orient the same frame; where it fails,
    all three are zero, as the separate calls return them.

    Inlined, so that the call below receives the three material arrays: LLVM keeps this one out
    of line (it is larger than ``bsdf_eval``), and a call that takes the scene passes its ~30
    arrays as ~270 words on the stack (BDPT's next-event estimation made one per camera vertex).
    """
    return _eval_pdf_mat(scene.mat_type, scene.mat_flags, scene.mat_param, m, wo, wi, ng, ns, mode)


@njit(_nrt=False)
def _eval_pdf_mat(mat_type, mat_flags, mat_param, m, wo, wi, ng, ns, mode):
    """:func:`bsdf_eval_pdf` on the material arrays alone (a cheap call: no scene by value)."""
    ok, typ, wo_l, wi_l = _local_pair(mat_type, mat_flags, m, wo, wi, ng, ns)
    if not ok:
        return _BLACK, 0.0, 0.0
    p = mat_param[m]
    f = _eval_local(typ, p, wo_l, wi_l)
    if mode == 1:
        k = _adjoint_factor(wo, wi, ng, ns)
        f = (f[0] * k, f[1] * k, f[2] * k)
    return f, _pdf_local(typ, p, wo_l, wi_l), _pdf_local(typ, p, wi_l, wo_l)


@njit
def _sample_local(typ, p, front, wo_l, u_lobe, u1, u2, mode):
    """(ok, wi_l, weight, pdf_w, is_delta, eta) in the local shading frame (weight before the adjoint factor)."""
    fail = (False, (0.0, 0.0, 1.0), _BLACK, 0.0, False, 1.0)
    if typ == MAT_DIFFUSE:
        wi_l = sample_cosine_hemisphere(u1, u2)
        if wi_l[2] <= 0.0:
            return fail
        return True, wi_l, (p[0], p[1], p[2]), cosine_hemisphere_pdf(wi_l[2]), False, 1.0

    if typ == MAT_CONDUCTOR:
        return True, _reflect_local(wo_l), (p[0], p[1], p[2]), 1.0, True, 1.0

    if typ == MAT_DIELECTRIC:
        # [Mitsuba dielectric.cpp] reflect with probability F, weight 1 (times the tint)
        eta = p[0] if front else 1.0 / p[0]
        F, cos_t = fresnel_dielectric(wo_l[2], eta)
        if u_lobe < F:
            return True, _reflect_local(wo_l), (p[1], p[2], p[3]), F, True, 1.0
        k = 1.0 / (eta * eta) if mode == 0 else 1.0
        return True, refract_local(wo_l, cos_t, eta), _scale3(p, 4, k), 1.0 - F, True, eta

    if typ == MAT_THINDIELECTRIC:
        R = thin_reflectance(wo_l[2], p[0])
        if u_lobe < R:
            return True, _reflect_local(wo_l), (p[1], p[2], p[3]), R, True, 1.0
        return True, (-wo_l[0], -wo_l[1], -wo_l[2]), (p[4], p[5], p[6]), 1.0 - R, True, 1.0

    if typ == MAT_ROUGHCONDUCTOR:
        au = p[3]
        av = p[4]
        if p[5] != 0.0:
            h = ggx_sample_visible(wo_l, au, av, u1, u2)
        else:
            h = ggx_sample_normal(au, av, u1, u2)
        c = dot(wo_l, h)
        if c <= 0.0:
            return fail
        wi_l = (2.0 * c * h[0] - wo_l[0], 2.0 * c * h[1] - wo_l[1], 2.0 * c * h[2] - wo_l[2])
        if wi_l[2] <= 0.0:
            return fail
        pdf = _ggx_pdf(p, wo_l, wi_l)
        if not pdf > 0.0:
            return fail
        f = _ggx_eval(p, wo_l, wi_l)
        return True, wi_l, (f[0] / pdf, f[1] / pdf, f[2] / pdf), pdf, False, 1.0

    if typ == MAT_PHONG:
        ps = _phong_probs(p)
        if ps <= 0.0 and _mean3(p, 0) <= 0.0:
            return fail
        if u_lobe < ps:
            wi_l = _sample_phong_dir(wo_l, p[6], u1, u2)
        else:
            wi_l = sample_cosine_hemisphere(u1, u2)
        if wi_l[2] <= 0.0:
            return fail
        pdf = _phong_pdf(p, wo_l, wi_l)
        if not pdf > 0.0:
            return fail
        f = _phong_eval(p, wo_l, wi_l)
        return True, wi_l, (f[0] / pdf, f[1] / pdf, f[2] / pdf), pdf, False, 1.0

    if typ == MAT_PLASTIC:
        # [Mitsuba plastic.cpp] choose the coat with probability ∝ F_o·w_s, the base ∝ (1−F_o)(1−w_s)
        eta = p[3]
        fo, _ = fresnel_dielectric(wo_l[2], eta)
        prs, prd = _plastic_probs(p, fo)
        if prs <= 0.0 and prd <= 0.0:
            return fail
        if u_lobe < prs:
            k = fo / prs
            return True, _reflect_local(wo_l), _scale3(p, 6, k), prs, True, 1.0
        wi_l = sample_cosine_hemisphere(u1, u2)
        if wi_l[2] <= 0.0:
            return fail
        pdf = prd * cosine_hemisphere_pdf(wi_l[2])
        f = _plastic_eval(p, wo_l, wi_l)
        return True, wi_l, (f[0] / pdf, f[1] / pdf, f[2] / pdf), pdf, False, 1.0

    # MAT_LECTURE: lobe by max RGB component, colour divided by P/Σ (Lecture §8)
    pd, ps, pt = _lecture_probs(p)
    if u_lobe < pd:
        wi_l = sample_cosine_hemisphere(u1, u2)
        if wi_l[2] <= 0.0:
            return fail
        return True, wi_l, _scale3(p, 0, 1.0 / pd), _lecture_pdf(p, wo_l, wi_l), False, 1.0
    if u_lobe < pd + ps or pt <= 0.0:
        if ps <= 0.0:
            return fail
        e = p[6]
        if e <= 0.0:
            return True, _reflect_local(wo_l), _scale3(p, 3, 1.0 / ps), ps, True, 1.0
        wi_l = _sample_phong_dir(wo_l, e, u1, u2)
        if wi_l[2] <= 0.0:
            return fail
        # f·cos/pdf of the Phong lobe alone: ks·(e+2)/(e+1)·cos θi
        k = (e + 2.0) / (e + 1.0) * wi_l[2] / ps
        return True, wi_l, _scale3(p, 3, k), _lecture_pdf(p, wo_l, wi_l), False, 1.0
    eta = p[10] if front else 1.0 / p[10]
    F, cos_t = fresnel_dielectric(wo_l[2], eta)
    if F >= 1.0:
        # total internal reflection: the transmitted light is mirrored back
        return True, _reflect_local(wo_l), _scale3(p, 7, 1.0 / pt), pt, True, 1.0
    k = 1.0 / pt
    if mode == 0:
        k /= eta * eta
    return True, refract_local(wo_l, cos_t, eta), _scale3(p, 7, k), pt, True, eta


@njit(_nrt=False)
def bsdf_sample(scene, m, wo, ng, ns, u_lobe, u1, u2, mode):
    """Sample wi for material ``m`` given wo.

    Parameters
    ----------
    scene, m, wo, ng, ns, mode
        As in :func:`bsdf_eval`.
    u_lobe, u1, u2 : float
        Uniform numbers in [0, 1): lobe choice and the 2-D direction sample.

    Returns
    -------
    ok : bool
        False when no direction was produced (seen from behind, absorbed, or the direction fell
        on the wrong side of the geometric or shading normal).
    wi : 3-tuple
        Sampled direction (away from the surface).
    weight : 3-tuple
        f·|cos θi|/pdf of the estimator used, lobe-selection probability included (Lecture §8:
        the chosen lobe's colour divided by its probability).
    pdf_w : float
        Solid-angle density of non-delta samples (as :func:`bsdf_pdf`) or, for a delta lobe,
        the probability of choosing it.
    is_delta : bool
        True for a specular (delta) lobe.
    eta : float
        Relative index of refraction η_t/η_i crossed by ``wi``: η (or 1/η from inside) for a
        refraction of ``dielectric`` or the lecture material's kt lobe, 1 for every reflection
        and for ``thindielectric``'s straight-through transmission. Path tracers undo the 1/η²
        radiance scaling with it in Russian roulette.
    """
    fail = (False, (0.0, 0.0, 1.0), _BLACK, 0.0, False, 1.0)
    typ = scene.mat_type[m]
    ok, front, ng2, ns2 = _orient(typ, scene.mat_flags[m], wo, ng, ns)
    if not ok:
        return fail
    s, t = onb_duff(ns2)
    wo_l = to_local(wo, s, t, ns2)
    if wo_l[2] <= 0.0:
        return fail
    ok, wi_l, w, pdf, delta, eta = _sample_local(typ, scene.mat_param[m], front, wo_l, u_lobe, u1, u2, mode)
    if not ok:
        return fail
    wi = to_world(wi_l, s, t, ns2)
    # reflection must stay on wo's side of ng, transmission must cross it
    g = dot(wi, ng2)
    if (wi_l[2] > 0.0 and g <= 0.0) or (wi_l[2] < 0.0 and g >= 0.0):
        return fail
    if mode == 1:
        k = _adjoint_factor(wo, wi, ng, ns)
        w = (w[0] * k, w[1] * k, w[2] * k)
    return True, wi, w, pdf, delta, eta


@njit(_nrt=False)
def mat_is_delta(scene, m):
    """True if material ``m`` has only delta lobes (mirror, smooth glass, thin glass, a lecture
    material without diffuse part and with a perfect mirror): next-event estimation is useless there.

    Reads ``scene.mat_lobes`` (:func:`raylab.scene.arrays.material_lobes`).
    """
    return (scene.mat_lobes[m] & LOBE_NONDELTA) == 0


@njit(_nrt=False)
def mat_has_nondelta(scene, m):
    """True if material ``m`` has a diffuse or glossy lobe, i.e. :func:`bsdf_eval` and :func:`bsdf_pdf`
    can be non-zero (``not mat_is_delta(scene, m)``)."""
    return (scene.mat_lobes[m] & LOBE_NONDELTA) != 0


@njit(_nrt=False)
def mat_albedo(scene, m):
    """The material's reflectance colour for AOVs: ρ (diffuse, plastic base), kd + ks (phong),
    kd + ks + kt (lecture), specular_reflectance (conductors), specular_transmittance (glass).

    For Lambert this equals the directional albedo ∫ f cos dωi; for the others it is the colour
    parameter, not an integral.
    """
    typ = scene.mat_type[m]
    p = scene.mat_param[m]
    if typ == MAT_DIFFUSE or typ == MAT_CONDUCTOR or typ == MAT_ROUGHCONDUCTOR or typ == MAT_PLASTIC:
        return (p[0], p[1], p[2])
    if typ == MAT_PHONG:
        return (p[0] + p[3], p[1] + p[4], p[2] + p[5])
    if typ == MAT_LECTURE:
        return (p[0] + p[3] + p[7], p[1] + p[4] + p[8], p[2] + p[5] + p[9])
    return (p[4], p[5], p[6])


# ---------------------------------------------------------------------------------------------
# batch drivers (tests, lecture plots, students' own checks)
# ---------------------------------------------------------------------------------------------

@njit
def bsdf_eval_batch(scene, m, wo, wis, ng, ns, mode):
    """:func:`bsdf_eval` for each row of ``wis`` (N, 3) with fixed wo, ng, ns -> (N, 3)."""
    out = np.zeros((wis.shape[0], 3))
    for i in range(wis.shape[0]):
        f = bsdf_eval(scene, m, wo, (wis[i, 0], wis[i, 1], wis[i, 2]), ng, ns, mode)
        out[i, 0] = f[0]
        out[i, 1] = f[1]
        out[i, 2] = f[2]
    return out


@njit
def bsdf_pdf_batch(scene, m, wo, wis, ng, ns):
    """:func:`bsdf_pdf` for each row of ``wis`` (N, 3) -> (N,)."""
    out = np.zeros(wis.shape[0])
    for i in range(wis.shape[0]):
        out[i] = bsdf_pdf(scene, m, wo, (wis[i, 0], wis[i, 1], wis[i, 2]), ng, ns)
    return out


@njit
def bsdf_sample_batch(scene, m, wo, ng, ns, u, mode):
    """:func:`bsdf_sample` for each row (u_lobe, u1, u2) of ``u`` (N, 3).

    Returns ok (N,) bool, wi (N, 3), weight (N, 3), pdf_w (N,), is_delta (N,) bool, eta (N,);
    rows that failed have ok False, eta 1 and zeros elsewhere.
    """
    n = u.shape[0]
    ok = np.zeros(n, dtype=np.bool_)
    wi = np.zeros((n, 3))
    weight = np.zeros((n, 3))
    pdf = np.zeros(n)
    delta = np.zeros(n, dtype=np.bool_)
    eta = np.ones(n)
    for i in range(n):
        o, w, wt, pw, dl, et = bsdf_sample(scene, m, wo, ng, ns, u[i, 0], u[i, 1], u[i, 2], mode)
        if o:
            ok[i] = True
            for k in range(3):
                wi[i, k] = w[k]
                weight[i, k] = wt[k]
            pdf[i] = pw
            delta[i] = dl
            eta[i] = et
    return ok, wi, weight, pdf, delta, eta
