"""White-furnace / energy tests: the mean sampling weight of every BSDF equals the integral of
``bsdf_eval`` over the sphere (computed by quadrature), delta lobes carry their analytic energy,
and no BSDF reflects more than it receives. A weight/pdf mismatch moves the mean by many
standard errors; the negative test at the end shows it.

False-failure probability: all z-tests in this file share DEFAULT_ALPHA Šidák-corrected over
the number of assertions (N_Z below), so a correct implementation fails with probability 1e-6.
"""
import math
import zlib

import numpy as np
import pytest

from raylab.materials import params as P
from raylab.testing.scenes import material_scene
from raylab.materials.bsdf import bsdf_eval_batch, bsdf_pdf_batch, bsdf_sample_batch, mat_albedo
from raylab.materials.fresnel import fresnel_dielectric
from raylab.testing.stats import DEFAULT_ALPHA, assert_mean_close, sidak_alpha

Z = (0.0, 0.0, 1.0)


def d3(theta, phi=0.0):
    return (math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), math.cos(theta))


def _frame(a):
    a = np.asarray(a, dtype=float)
    h = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    s = np.cross(a, h)
    s /= np.linalg.norm(s)
    return s, np.cross(a, s)


def hemisphere_quadrature(axis, n_alpha=96, n_phi=96):
    """Directions and weights integrating over the upper hemisphere (z > 0) in polar coordinates
    (α, φ) about ``axis`` (the mirror direction, where peaky lobes live).

    Each ring of constant α is clipped to its arc above the horizon analytically, and the α range
    is split where rings start and stop touching the horizon, so every panel has a smooth
    integrand and composite Gauss–Legendre converges fast (Lambert to ~1e-12).
    """
    axis = np.asarray(axis, dtype=float)
    s, t = _frame(axis)
    th_r = math.acos(min(1.0, max(-1.0, axis[2])))
    a_touch = math.pi / 2 - th_r          # from here on rings cross the horizon
    a_below = math.pi / 2 + th_r          # beyond this rings are entirely below
    br = sorted({0.0, 0.02, 0.08, 0.25, 0.6, 1.2, a_touch, a_below, math.pi})
    br = [b for b in br if 0.0 <= b <= min(a_below, math.pi) + 1e-15]
    xa, wa = np.polynomial.legendre.leggauss(n_alpha)
    xp, wp = np.polynomial.legendre.leggauss(n_phi)
    sz = math.hypot(s[2], t[2])
    phi0 = math.atan2(t[2], s[2])
    dirs, wts = [], []
    for a0, a1 in zip(br[:-1], br[1:]):
        if a1 - a0 < 1e-14:
            continue
        al = a0 + (xa + 1) * (a1 - a0) / 2
        wal = wa * (a1 - a0) / 2 * np.sin(al)
        for a, wa_ in zip(al, wal):
            A = math.cos(a) * axis[2]
            B = math.sin(a) * sz
            if B <= 1e-300:
                if A <= 0:
                    continue
                lo, hi = -math.pi, math.pi
            else:
                c = -A / B
                if c >= 1.0:
                    continue
                h = math.pi if c <= -1.0 else math.acos(c)
                lo, hi = phi0 - h, phi0 + h
            ph = lo + (xp + 1) * (hi - lo) / 2
            wph = wp * (hi - lo) / 2
            d = (math.sin(a) * (np.cos(ph)[:, None] * s + np.sin(ph)[:, None] * t) + math.cos(a) * axis)
            dirs.append(d)
            wts.append(wph * wa_)
    d = np.concatenate(dirs)
    w = np.concatenate(wts)
    keep = d[:, 2] > 0
    return d[keep], w[keep]


def integral_of_eval(sc, m, wo, mode):
    """∫ bsdf_eval(wo, ω) dω over the hemisphere of wo by quadrature (all non-delta lobes reflect)."""
    r = (-wo[0], -wo[1], wo[2])
    d, w = hemisphere_quadrature(r)
    f = bsdf_eval_batch(sc, m, wo, d, Z, Z, mode)
    return (f * w[:, None]).sum(axis=0)


# (spec, list of wo polar angles, mode)
CASES = [
    ("lambert", P.diffuse([0.2, 0.5, 0.9]), [0.0, 0.7, 1.4], 0),
    ("phong e=5", P.phong([0.3, 0.2, 0.1], [0.6, 0.3, 0.2], 5.0), [0.2, 0.8, 1.3], 0),
    ("phong e=60", P.phong(0.2, 0.7, 60.0), [0.1, 0.9], 0),
    ("ggx a=0.1", P.roughconductor(0.1, [0.9, 0.7, 0.5]), [0.2, 1.0, 1.35], 0),
    ("ggx a=0.5", P.roughconductor(0.5), [0.0, 0.8, 1.35], 0),
    ("ggx a=1.0", P.roughconductor(1.0), [0.5, 1.2], 0),
    ("ggx aniso", P.roughconductor(0.08, 1.0, alpha_v=0.4), [0.4, 1.1], 0),
    ("ggx a=0.3 classic", P.roughconductor(0.3, 1.0, sample_visible=False), [0.3, 1.0], 0),
    ("plastic", P.plastic([0.2, 0.6, 0.8], 1.5, 1.0), [0.1, 0.9, 1.4], 0),
    ("plastic nonlinear", P.plastic(0.9, 1.7, 1.0, nonlinear=True), [0.5, 1.2], 0),
    ("lecture diffuse+phong", P.lecture([0.3, 0.1, 0.2], [0.4, 0.6, 0.2], 20.0, 0.0, 1.5), [0.3, 1.1], 0),
    ("lecture all lobes", P.lecture([0.2, 0.1, 0.1], [0.3, 0.1, 0.2], 0.0, [0.1, 0.5, 0.3], 1.5), [0.3, 1.2], 1),
    ("lecture phong+glass", P.lecture(0.1, 0.4, 8.0, 0.4, 1.33), [0.6], 1),
]
N_SAMPLES = 100_000
N_Z = sum(len(c[2]) for c in CASES) * 6 + 2
ALPHA = sidak_alpha(DEFAULT_ALPHA, N_Z)


def _delta_energy(name, spec, wo, mode):
    """Analytic expected weight of the delta lobes."""
    p = spec.params
    if name.startswith("plastic"):
        F = fresnel_dielectric(wo[2], p[3])[0]
        return F * p[6:9]
    if name.startswith("lecture"):
        e = p[3:6] if p[6] == 0.0 else np.zeros(3)
        return e + p[7:10]          # importance mode: the transmitted part is kt, mirror ks
    return np.zeros(3)


@pytest.mark.statistical
@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_weight_mean_equals_integral_of_eval(case):
    name, spec, thetas, mode = case
    sc = material_scene([spec])
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    for th in thetas:
        wo = d3(th, 0.7)
        q = integral_of_eval(sc, 0, wo, mode)
        # white furnace: nothing reflects more than it receives
        delta_e = _delta_energy(name, spec, wo, mode)
        assert np.all(q + delta_e <= 1.0 + 1e-6), (name, th, q, delta_e)
        ok, wi, w, pdf, delta, _ = bsdf_sample_batch(sc, 0, wo, Z, Z, rng.random((N_SAMPLES, 3)), mode)
        assert np.all(np.isfinite(w)) and np.all(w >= 0)
        nd = (ok & ~delta)[:, None]
        for c in range(3):
            x = w[:, c] * nd[:, 0]
            if np.ptp(x) <= 1e-12:       # Lambert: every weight is ρ
                assert x[0] == pytest.approx(q[c], rel=1e-9)
                continue
            assert_mean_close(x, expected=q[c], alpha=ALPHA,
                              what=f"{name} θo={th} channel {c}: mean non-delta weight vs ∫ eval")
            dl = w[:, c] * (ok & delta)
            if delta_e[c] > 0 and dl.std() > 0:
                assert_mean_close(dl, expected=delta_e[c], alpha=ALPHA,
                                  what=f"{name} θo={th} channel {c}: mean delta weight")
            else:
                assert np.allclose(dl, delta_e[c] if dl.std() == 0 and delta_e[c] > 0 else 0.0)
        if name == "lambert":
            # the albedo of Lambert is ρ exactly (and the quadrature is good to 1e-6)
            np.testing.assert_allclose(q, mat_albedo(sc, 0), rtol=1e-6)


def test_phong_normal_incidence_closed_form():
    # at normal incidence ∫ (e+2)/(2π) cos^e θ cos θ dω = 1, so the albedo is kd + ks exactly
    sc = material_scene([P.phong([0.1, 0.2, 0.3], [0.5, 0.4, 0.6], 30.0)])
    np.testing.assert_allclose(integral_of_eval(sc, 0, Z, 0), [0.6, 0.6, 0.9], rtol=1e-6)


def _np_ggx_d(m, a):
    return 1.0 / (math.pi * a * a * ((m[:, 0] ** 2 + m[:, 1] ** 2) / (a * a) + m[:, 2] ** 2) ** 2)


def _np_ggx_g1(v, m, a):
    t2 = (v[:, 0] ** 2 + v[:, 1] ** 2) * a * a / v[:, 2] ** 2
    return np.where(np.sum(v * m, axis=1) * v[:, 2] > 0, 2.0 / (1.0 + np.sqrt(1.0 + t2)), 0.0)


@pytest.mark.parametrize("alpha", [0.05, 0.3, 1.0])
@pytest.mark.parametrize("theta", [0.2, 1.2])
def test_ggx_albedo_two_ways(alpha, theta):
    """The GGX conductor's albedo from ∫ bsdf_eval dωi agrees with the same integral written over
    microfacet normals with independent NumPy formulas, ∫ D(m) G1(o,m) G1(i(m),m) (o·m)/cos θo dωm
    (Jacobian dωi = 4(o·m) dωm); it is < 1 and approaches 1 as α → 0 (single scattering loses
    only what masking removes)."""
    sc = material_scene([P.roughconductor(alpha)])
    wo = d3(theta, 0.3)
    a = integral_of_eval(sc, 0, wo, 0)[0]
    # over microfacet normals: a fine quadrature about the half vector of the mirror direction (+z)
    m, wm = hemisphere_quadrature(Z, n_alpha=200, n_phi=200)
    o = np.array(wo)
    om = m @ o
    i = 2 * om[:, None] * m - o
    ok = (om > 0) & (i[:, 2] > 0)
    m, wm, om, i = m[ok], wm[ok], om[ok], i[ok]
    O = np.broadcast_to(o, m.shape)
    tot = np.sum(_np_ggx_d(m, alpha) * _np_ggx_g1(O, m, alpha) * _np_ggx_g1(i, m, alpha) * om / o[2] * wm)
    assert a == pytest.approx(tot, rel=2e-3)
    assert 0.0 < a < 1.0
    if alpha == 0.05:
        assert a > 0.97


def test_ggx_known_albedo_values():
    """Known values of the single-scattering GGX albedo (F = 1, separable Smith): at normal
    incidence and α = 1, D = 1/π and the integral reduces to 2∫₀^{π/4} tan θ cos 2θ dθ = 1 − ln 2;
    and the albedo decreases monotonically with roughness."""
    sc = material_scene([P.roughconductor(a) for a in (0.02, 0.1, 0.3, 0.6, 1.0)])
    alb = [integral_of_eval(sc, k, Z, 0)[0] for k in range(5)]
    assert alb[-1] == pytest.approx(1.0 - math.log(2.0), rel=1e-6)
    assert np.all(np.diff(alb) < 0) and alb[0] > 0.999


@pytest.mark.statistical
def test_wrong_pdf_is_caught():
    """Negative control: weights f·cos/p with a pdf that is not the sampler's density (the Phong
    lobe of a neighbouring exponent) fail the same z-test by a wide margin."""
    e = 20.0
    sc = material_scene([P.phong(0.0, 0.9, e), P.phong(0.0, 0.9, e + 4.0)])
    wo = d3(0.5)
    rng = np.random.default_rng(11)
    ok, wi, w, pdf, delta, _ = bsdf_sample_batch(sc, 0, wo, Z, Z, rng.random((N_SAMPLES, 3)), 0)
    f = bsdf_eval_batch(sc, 0, wo, wi, Z, Z, 0)[:, 0]
    wrong = bsdf_pdf_batch(sc, 1, wo, wi, Z, Z)
    q = integral_of_eval(sc, 0, wo, 0)[0]
    assert_mean_close(np.where(ok, f / np.where(ok, pdf, 1.0), 0.0), expected=q, alpha=ALPHA,
                      what="right pdf")
    with pytest.raises(AssertionError, match="z ="):
        assert_mean_close(np.where(ok, f / np.where(ok, wrong, 1.0), 0.0), expected=q, alpha=ALPHA,
                          what="wrong pdf")
