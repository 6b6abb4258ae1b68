"""Closed-form checks of the BSDF kernels (cheapest first): Lambert, mirror, Fresnel, glass,
thin glass, plastic, GGX pieces, the lecture's lobe selection, reciprocity, sides and modes."""
import math

import numpy as np
import pytest

from raylab.materials import params as P
from raylab.testing.scenes import material_scene
from raylab.materials.bsdf import (bsdf_eval, bsdf_eval_batch, bsdf_eval_pdf, bsdf_pdf, bsdf_pdf_batch, bsdf_sample,
                                   bsdf_sample_batch, mat_albedo, mat_is_delta)
from raylab.materials.fresnel import fresnel_dielectric, thin_reflectance
from raylab.materials.microfacet import ggx_d, ggx_g1
from raylab.scene.arrays import MAT_LECTURE

Z = (0.0, 0.0, 1.0)


def d3(theta, phi=0.0):
    return (math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), math.cos(theta))


def fresnel_textbook(ti, eta):
    """F = ½[(sin(θi−θt)/sin(θi+θt))² + (tan(θi−θt)/tan(θi+θt))²] (Born & Wolf), θi > 0."""
    st = math.sin(ti) / eta
    if st >= 1.0:
        return 1.0
    tt = math.asin(st)
    return 0.5 * ((math.sin(ti - tt) / math.sin(ti + tt)) ** 2 + (math.tan(ti - tt) / math.tan(ti + tt)) ** 2)


# ---------------------------------------------------------------- parameters (Python level)

def test_ior_table_and_validation():
    assert P.lookup_ior("BK7") == 1.5046 and P.lookup_ior("air") == 1.000277
    assert P.lookup_ior("water") == 1.3330 and P.lookup_ior("diamond") == 2.419
    assert P.lookup_ior("acrylic glass") == 1.49
    assert P.dielectric("bk7", "air").params[0] == pytest.approx(1.5046 / 1.000277)
    with pytest.raises(ValueError, match="unknown material name 'unobtainium'"):
        P.dielectric("unobtainium")
    with pytest.raises(ValueError, match="diffuse.reflectance"):
        P.diffuse(-0.1)
    with pytest.raises(ValueError, match="3 RGB values"):
        P.diffuse([0.1, 0.2])
    with pytest.raises(ValueError, match="kd \\+ ks"):
        P.phong(0.7, 0.5, 10)
    with pytest.raises(ValueError, match="kd \\+ ks \\+ kt"):
        P.lecture(0.5, 0.3, 0, 0.3, 1.5)
    with pytest.raises(ValueError, match="ggx"):
        P.roughconductor(0.1, distribution="beckmann")
    with pytest.raises(ValueError, match="MaterialSpec"):
        P.twosided("diffuse")


def test_fdr_fit_matches_mitsuba_value():
    # README item 11: Fdr_int = Fdr(1/eta) = 0.5968 for eta = 1.5 (Egan-Hilgeman branch)
    assert P.fresnel_diffuse_reflectance(1 / 1.5) == pytest.approx(0.5968, abs=1e-4)
    spec = P.plastic(int_ior=1.5, ext_ior=1.0)
    assert spec.params[4] == pytest.approx(0.5968, abs=1e-4)
    # the fit approximates the exact hemispherical average 2∫F(μ)μdμ (d'Eon-Irving branch, eta > 1)
    mu = (np.arange(20000) + 0.5) / 20000
    exact = 2 * np.mean([fresnel_dielectric(m, 1.5)[0] * m for m in mu])
    assert P.fresnel_diffuse_reflectance(1.5) == pytest.approx(exact, rel=2e-3)


def test_spec_layouts():
    s = P.roughconductor(0.2, [0.9, 0.8, 0.7], alpha_v=0.3, sample_visible=False)
    np.testing.assert_allclose(s.params[:6], [0.9, 0.8, 0.7, 0.2, 0.3, 0.0])
    t = P.twosided(P.diffuse(0.3))
    assert t.flags & 1 and t.type == P.diffuse().type
    le = P.lecture([0.2, 0.3, 0.1], 0.4, 20, 0.1, "bk7")
    np.testing.assert_allclose(le.params[:11], [0.2, 0.3, 0.1, 0.4, 0.4, 0.4, 20, 0.1, 0.1, 0.1, 1.5046])


# ---------------------------------------------------------------- Fresnel

@pytest.mark.parametrize("eta", [1.33, 1.5046, 2.419, 1 / 1.5])
def test_fresnel_normal_incidence_and_textbook(eta):
    F, ct = fresnel_dielectric(1.0, eta)
    assert F == pytest.approx(((eta - 1) / (eta + 1)) ** 2, rel=1e-12)
    assert ct == pytest.approx(1.0)
    for ti in np.linspace(0.05, 1.55, 31):
        F, ct = fresnel_dielectric(math.cos(ti), eta)
        assert F == pytest.approx(fresnel_textbook(ti, eta), abs=1e-12)
        if F < 1.0:
            # Snell: sin θt = sin θi / η, and reciprocity F(θi, η) = F(θt, 1/η)
            assert math.sqrt(1 - ct * ct) == pytest.approx(math.sin(ti) / eta, abs=1e-12)
            assert fresnel_dielectric(ct, 1 / eta)[0] == pytest.approx(F, abs=1e-12)


def test_fresnel_total_internal_reflection():
    eta = 1 / 1.5
    crit = math.asin(eta)
    assert fresnel_dielectric(math.cos(crit + 1e-3), eta) == (1.0, 0.0)
    assert fresnel_dielectric(math.cos(crit - 1e-3), eta)[0] < 1.0
    assert fresnel_dielectric(0.3, 1.0) == (0.0, 0.3)   # index matched
    R = fresnel_dielectric(1.0, 1.5)[0]
    assert thin_reflectance(1.0, 1.5) == pytest.approx(2 * R / (1 + R))


# ---------------------------------------------------------------- Lambert

def test_lambert_closed_form_and_sides():
    sc = material_scene([P.diffuse([0.2, 0.5, 0.8]), P.twosided(P.diffuse(0.5))])
    wo = d3(0.4, 1.0)
    for th, ph in [(0.1, 0.0), (0.7, 2.0), (1.4, -1.0)]:
        wi = d3(th, ph)
        f = bsdf_eval(sc, 0, wo, wi, Z, Z, 0)
        np.testing.assert_allclose(f, np.array([0.2, 0.5, 0.8]) * math.cos(th) / math.pi, rtol=1e-12)
        assert bsdf_pdf(sc, 0, wo, wi, Z, Z) == pytest.approx(math.cos(th) / math.pi, rel=1e-12)
    ok, wi, w, pdf, delta, _ = bsdf_sample(sc, 0, wo, Z, Z, 0.5, 0.3, 0.6, 0)
    assert ok and not delta and wi[2] > 0
    np.testing.assert_allclose(w, [0.2, 0.5, 0.8], rtol=1e-12)
    assert pdf == pytest.approx(wi[2] / math.pi)
    below = d3(2.0)
    # one-sided: black from behind and towards the back
    assert bsdf_eval(sc, 0, below, d3(0.3), Z, Z, 0) == (0.0, 0.0, 0.0)
    assert bsdf_eval(sc, 0, wo, below, Z, Z, 0) == (0.0, 0.0, 0.0)
    assert not bsdf_sample(sc, 0, below, Z, Z, 0.5, 0.3, 0.6, 0)[0]
    # two-sided: the lower side sees the same BSDF
    f = bsdf_eval(sc, 1, below, d3(math.pi - 0.3), Z, Z, 0)
    assert f[0] == pytest.approx(0.5 * math.cos(0.3) / math.pi)
    ok, wi, w, _, _, _ = bsdf_sample(sc, 1, below, Z, Z, 0.5, 0.3, 0.6, 0)
    assert ok and wi[2] < 0 and w[0] == pytest.approx(0.5)
    assert not mat_is_delta(sc, 0)
    assert mat_albedo(sc, 0) == (0.2, 0.5, 0.8)


# ---------------------------------------------------------------- mirror

def test_mirror():
    sc = material_scene([P.conductor([0.9, 0.6, 0.3])])
    n = tuple(np.array([0.3, -0.2, 0.9]) / np.linalg.norm([0.3, -0.2, 0.9]))
    wo = tuple(np.array([0.5, 0.4, 0.7]) / np.linalg.norm([0.5, 0.4, 0.7]))
    ok, wi, w, pdf, delta, _ = bsdf_sample(sc, 0, wo, n, n, 0.1, 0.2, 0.3, 0)
    r = 2 * np.dot(wo, n) * np.array(n) - np.array(wo)
    assert ok and delta and pdf == 1.0
    np.testing.assert_allclose(wi, r, atol=1e-14)
    np.testing.assert_allclose(w, [0.9, 0.6, 0.3])
    assert bsdf_eval(sc, 0, wo, tuple(r), n, n, 0) == (0.0, 0.0, 0.0)
    assert bsdf_pdf(sc, 0, wo, tuple(r), n, n) == 0.0
    assert mat_is_delta(sc, 0)


# ---------------------------------------------------------------- smooth dielectric

@pytest.mark.parametrize("theta", [0.0, 0.5, 1.0, 1.45])
@pytest.mark.parametrize("inside", [False, True])
def test_dielectric_fresnel_choice_snell_and_energy(theta, inside):
    eta = 1.5
    sc = material_scene([P.dielectric(eta, 1.0)])
    wo = d3(theta, 0.3)
    if inside:
        wo = (wo[0], wo[1], -wo[2])
    eta_rel = 1 / eta if inside else eta
    F = fresnel_textbook(max(theta, 1e-9), eta_rel) if theta > 0 else ((eta_rel - 1) / (eta_rel + 1)) ** 2
    u = (np.arange(4000) + 0.5) / 4000
    U = np.stack([u, np.full_like(u, 0.3), np.full_like(u, 0.7)], axis=1)
    for mode in (0, 1):
        ok, wi, w, pdf, delta, _ = bsdf_sample_batch(sc, 0, wo, Z, Z, U, mode)
        assert ok.all() and delta.all()
        refl = np.sign(wi[:, 2]) == np.sign(wo[2])
        assert refl.mean() == pytest.approx(F, abs=1.5 / 4000)
        np.testing.assert_allclose(pdf[refl], F)
        np.testing.assert_allclose(w[refl], 1.0)
        if (~refl).any():
            np.testing.assert_allclose(pdf[~refl], 1 - F, rtol=1e-12)
            # Snell's law in the shading frame
            sin_t = np.hypot(wi[~refl, 0], wi[~refl, 1])
            np.testing.assert_allclose(sin_t, math.sin(theta) / eta_rel, atol=1e-12)
            # radiance is scaled by 1/eta^2 (Mitsuba); importance is not
            np.testing.assert_allclose(w[~refl], 1.0 / eta_rel ** 2 if mode == 0 else 1.0, rtol=1e-12)
        if mode == 1:
            # energy conservation R + T = 1: the expected importance weight is 1
            assert (w[:, 0] * 1.0).mean() == pytest.approx(1.0, abs=1e-12)
    assert bsdf_eval(sc, 0, wo, d3(0.2), Z, Z, 0) == (0.0, 0.0, 0.0)
    assert mat_is_delta(sc, 0)


def test_thindielectric():
    sc = material_scene([P.thindielectric(1.5, 1.0, specular_transmittance=[1.0, 0.5, 0.25])])
    wo = d3(0.8, 0.4)
    R = fresnel_textbook(0.8, 1.5)
    Rp = 2 * R / (1 + R)
    ok, wi, w, pdf, delta, _ = bsdf_sample(sc, 0, wo, Z, Z, Rp * 0.99, 0.1, 0.1, 0)
    assert ok and delta and wi[2] > 0 and pdf == pytest.approx(Rp)
    ok, wi, w, pdf, delta, _ = bsdf_sample(sc, 0, wo, Z, Z, Rp * 1.01, 0.1, 0.1, 0)
    assert ok and delta and pdf == pytest.approx(1 - Rp)
    np.testing.assert_allclose(wi, [-c for c in wo], atol=1e-15)        # straight through
    np.testing.assert_allclose(w, [1.0, 0.5, 0.25])                     # no 1/eta^2
    # from the other side too
    ok, wi, w, pdf, delta, _ = bsdf_sample(sc, 0, (wo[0], wo[1], -wo[2]), Z, Z, 0.99, 0.1, 0.1, 0)
    assert ok and wi[2] > 0



# ---------------------------------------------------------------- relative IOR of a sample

def _eta_of(spec, wo, u_lobe, mode=0):
    ok, wi, _, _, _, eta = bsdf_sample(material_scene([spec]), 0, wo, Z, Z, u_lobe, 0.3, 0.6, mode)
    assert ok
    return wi, eta


@pytest.mark.parametrize("mode", [0, 1])
def test_sampled_eta_dielectric_both_sides(mode):
    glass = P.dielectric(1.5, 1.0)
    wi, eta = _eta_of(glass, d3(0.3), 0.999, mode)              # refraction from outside: η_t/η_i = 1.5
    assert wi[2] < 0 and eta == 1.5
    wi, eta = _eta_of(glass, d3(0.3 + math.pi), 0.999, mode)    # wo inside (below ng): 1/1.5
    assert wi[2] > 0 and eta == 1.0 / 1.5
    wi, eta = _eta_of(glass, d3(0.3), 0.0, mode)                # Fresnel reflection
    assert wi[2] > 0 and eta == 1.0
    wi, eta = _eta_of(glass, d3(1.2 + math.pi), 0.999, mode)    # total internal reflection from inside
    assert wi[2] < 0 and eta == 1.0


def test_sampled_eta_thin_lecture_and_reflections():
    thin = P.thindielectric(1.5, 1.0)
    for u in (0.0, 0.999):                                       # mirror, then straight through
        assert _eta_of(thin, d3(0.4), u)[1] == 1.0
    glass = P.lecture(0.0, 0.0, 0.0, kt=0.7, eta=1.33)          # only the kt lobe: always chosen
    wi, eta = _eta_of(glass, d3(0.3), 0.5)
    assert wi[2] < 0 and eta == 1.33
    wi, eta = _eta_of(glass, d3(0.3 + math.pi), 0.5)
    assert wi[2] > 0 and eta == 1.0 / 1.33
    wi, eta = _eta_of(glass, d3(1.3 + math.pi), 0.5)            # total internal reflection
    assert wi[2] < 0 and eta == 1.0
    for spec in (P.diffuse(0.5), P.conductor(1.0), P.roughconductor(0.3), P.phong(), P.plastic(0.5),
                 P.lecture(0.3, 0.3, 0.0), P.lecture(0.3, 0.3, 20.0)):
        for u in (0.1, 0.9):
            assert _eta_of(spec, d3(0.5), u)[1] == 1.0, spec
    ok, _, _, _, _, eta = bsdf_sample_batch(material_scene([P.dielectric(1.5, 1.0)]), 0, d3(0.3), Z, Z,
                                            np.array([[0.0, 0.5, 0.5], [0.999, 0.5, 0.5]]), 0)
    assert ok.all() and eta.tolist() == [1.0, 1.5]


# ---------------------------------------------------------------- plastic

def test_plastic_matches_mitsuba_formula():
    rho = np.array([0.3, 0.5, 0.7])
    for nonlinear in (False, True):
        sc = material_scene([P.plastic(rho, 1.5, 1.0, nonlinear=nonlinear)])
        wo, wi = d3(0.6, 0.0), d3(1.1, 2.5)
        Fo = fresnel_textbook(0.6, 1.5)
        Fi = fresnel_textbook(1.1, 1.5)
        fdr = 0.5968
        den = 1 - rho * fdr if nonlinear else 1 - fdr
        expect = rho / den / 1.5 ** 2 * (1 - Fi) * (1 - Fo) * math.cos(1.1) / math.pi
        np.testing.assert_allclose(bsdf_eval(sc, 0, wo, wi, Z, Z, 0), expect, rtol=2e-4)
        # lobe probabilities: specular ∝ F_o·w_s, w_s = mean(R_s)/(mean(ρ)+mean(R_s))
        ws = 1.0 / (rho.mean() + 1.0)
        ps = Fo * ws / (Fo * ws + (1 - Fo) * (1 - ws))
        assert bsdf_pdf(sc, 0, wo, wi, Z, Z) == pytest.approx((1 - ps) * math.cos(1.1) / math.pi, rel=1e-10)
        ok, w2, wt, pdf, delta, _ = bsdf_sample(sc, 0, wo, Z, Z, ps * 0.999, 0.3, 0.3, 0)
        assert ok and delta and pdf == pytest.approx(ps) and wt[0] == pytest.approx(Fo / ps)
        ok, w2, wt, pdf, delta, _ = bsdf_sample(sc, 0, wo, Z, Z, ps * 1.001 + 1e-9, 0.3, 0.3, 0)
        assert ok and not delta
        np.testing.assert_allclose(np.array(wt) * pdf, bsdf_eval(sc, 0, wo, w2, Z, Z, 0), rtol=1e-12)
    assert not mat_is_delta(sc, 0)


# ---------------------------------------------------------------- GGX pieces

def test_ggx_normalisation_and_g1():
    # ∫ D(m) cos θm dω = 1, by quadrature in (θ, φ)
    th, wt = np.polynomial.legendre.leggauss(120)
    th = (th + 1) * math.pi / 4
    wt = wt * math.pi / 4
    ph = (np.arange(48) + 0.5) * 2 * math.pi / 48
    for au, av in [(0.1, 0.1), (0.5, 0.5), (0.2, 0.6)]:
        tot = 0.0
        for t, w in zip(th, wt):
            for p in ph:
                m = d3(t, p)
                tot += ggx_d(m, au, av) * m[2] * math.sin(t) * w * 2 * math.pi / 48
        assert tot == pytest.approx(1.0, abs=2e-4)
    assert ggx_g1(Z, Z, 0.3, 0.3) == 1.0
    assert ggx_g1(d3(1.2), Z, 0.3, 0.3) < 1.0
    assert ggx_g1(d3(1.2), d3(-1.5), 0.3, 0.3) == 0.0    # back-facing microfacet


# ---------------------------------------------------------------- reciprocity

RECIPROCAL = [P.diffuse(0.7), P.phong(0.3, 0.6, 25), P.roughconductor(0.3, 0.9),
              P.roughconductor(0.15, 0.8, alpha_v=0.45), P.plastic(0.6, 1.49), P.lecture(0.3, 0.5, 12, 0.0, 1.5),
              P.twosided(P.roughconductor(0.4))]


@pytest.mark.parametrize("k", range(len(RECIPROCAL)))
def test_reciprocity(k, np_rng):
    sc = material_scene(RECIPROCAL)
    for _ in range(200):
        a = np_rng.normal(size=(2, 3))
        a[:, 2] = np.abs(a[:, 2])
        a /= np.linalg.norm(a, axis=1, keepdims=True)
        wo, wi = tuple(a[0]), tuple(a[1])
        f1 = np.array(bsdf_eval(sc, k, wo, wi, Z, Z, 0)) / wi[2]
        f2 = np.array(bsdf_eval(sc, k, wi, wo, Z, Z, 0)) / wo[2]
        np.testing.assert_allclose(f1, f2, rtol=1e-10, atol=1e-300)
        assert bsdf_eval(sc, k, wo, wi, Z, Z, 1) == pytest.approx(bsdf_eval(sc, k, wo, wi, Z, Z, 0))


@pytest.mark.parametrize("k", range(len(RECIPROCAL)))
def test_reciprocity_and_adjoint_factor_with_a_shading_normal(k, np_rng):
    """With ns ≠ ng the BSDF is reciprocal in the shading frame, f(wo, wi)/|wi·ns| =
    f(wi, wo)/|wo·ns|, and the adjoint (importance) BSDF is the radiance one times
    |wo·ns||wi·ng| / (|wo·ng||wi·ns|) [Veach97 eq. 5.19], which is not 1 here (with ng = ns, as
    in ``test_reciprocity``, the factor is exactly 1 and a wrong one passes)."""
    sc = material_scene(RECIPROCAL)
    ns = np.array([0.35, -0.2, 1.0])
    ns /= np.linalg.norm(ns)
    ng = np.array(Z, dtype=float)
    far_from_one = 0
    checked = 0
    for _ in range(300):
        a = np_rng.normal(size=(2, 3))
        a /= np.linalg.norm(a, axis=1, keepdims=True)
        a *= np.sign(a @ ns)[:, None]
        if np.any(a @ ng < 0.05) or np.any(a @ ns < 0.05):
            continue
        wo, wi = tuple(a[0]), tuple(a[1])
        f_rad = np.array(bsdf_eval(sc, k, wo, wi, tuple(ng), tuple(ns), 0))
        f_rev = np.array(bsdf_eval(sc, k, wi, wo, tuple(ng), tuple(ns), 0))
        np.testing.assert_allclose(f_rad / (a[1] @ ns), f_rev / (a[0] @ ns), rtol=1e-9, atol=1e-300)
        f_imp = np.array(bsdf_eval(sc, k, wo, wi, tuple(ng), tuple(ns), 1))
        factor = abs(a[0] @ ns) * abs(a[1] @ ng) / (abs(a[0] @ ng) * abs(a[1] @ ns))
        np.testing.assert_allclose(f_imp, f_rad * factor, rtol=1e-9, atol=1e-300)
        checked += 1
        far_from_one += (abs(factor - 1.0) > 0.05) and f_rad.max() > 0.0
    assert checked > 100 and far_from_one > 30, (checked, far_from_one)


def test_eval_pdf_is_eval_and_both_pdfs_bit_for_bit(np_rng):
    """``bsdf_eval_pdf`` (BDPT's connections) returns exactly what ``bsdf_eval``, ``bsdf_pdf(wo, wi)``
    and ``bsdf_pdf(wi, wo)`` return, for every material, both modes, directions on both sides of
    the surface (where the answer is zero) and a tilted shading normal."""
    specs = RECIPROCAL + [P.diffuse(0.7), P.twosided(P.diffuse(0.4)), P.twosided(P.plastic(0.5, 1.6)),
                          P.conductor(0.9), P.dielectric(1.5), P.thindielectric(1.4), P.lecture(0.4, 0.3, 0.0, 0.3)]
    sc = material_scene(specs)
    ns = np.array([0.35, -0.2, 1.0])
    ns /= np.linalg.norm(ns)
    nonzero = 0
    for k in range(len(specs)):
        for _ in range(150):
            a = np_rng.normal(size=(2, 3))
            a /= np.linalg.norm(a, axis=1, keepdims=True)
            wo, wi = tuple(a[0]), tuple(a[1])
            for mode in (0, 1):
                f, pf, pr = bsdf_eval_pdf(sc, k, wo, wi, Z, tuple(ns), mode)
                assert f == bsdf_eval(sc, k, wo, wi, Z, tuple(ns), mode)
                assert pf == bsdf_pdf(sc, k, wo, wi, Z, tuple(ns))
                assert pr == bsdf_pdf(sc, k, wi, wo, Z, tuple(ns))
                nonzero += pf > 0.0
    assert nonzero > 600


# ---------------------------------------------------------------- sampling agrees with eval/pdf

@pytest.mark.parametrize("k", [k for k, s in enumerate(RECIPROCAL) if s.type != MAT_LECTURE])
def test_sample_weight_is_eval_over_pdf(k):
    # (the lecture material weighs each lobe separately: see test_lecture_lobe_choice_by_max_component)
    sc = material_scene(RECIPROCAL)
    rng = np.random.default_rng(7)
    wo = d3(0.9, 0.4)
    ok, wi, w, pdf, delta, _ = bsdf_sample_batch(sc, k, wo, Z, Z, rng.random((3000, 3)), 0)
    nd = ok & ~delta
    assert nd.sum() > 1000
    pdf2 = bsdf_pdf_batch(sc, k, wo, wi[nd], Z, Z)
    np.testing.assert_allclose(pdf[nd], pdf2, rtol=1e-9)
    f = bsdf_eval_batch(sc, k, wo, wi[nd], Z, Z, 0)
    np.testing.assert_allclose(w[nd] * pdf[nd, None], f, rtol=1e-9, atol=1e-300)


# ---------------------------------------------------------------- the lecture's lobe selection

def test_lecture_lobe_choice_by_max_component():
    kd = np.array([0.1, 0.3, 0.2])
    ks = np.array([0.4, 0.2, 0.1])
    kt = np.array([0.2, 0.2, 0.5])
    sc = material_scene([P.lecture(kd, ks, 0.0, kt, 1.5), P.lecture(kd, ks, 30.0, kt, 1.5)])
    Pd, Ps, Pt = 0.3, 0.4, 0.5
    S = Pd + Ps + Pt
    wo = d3(0.5, 0.1)
    # diffuse lobe: weight kd / (Pd/Σ), no extra kd factor
    ok, wi, w, pdf, delta, _ = bsdf_sample(sc, 0, wo, Z, Z, 0.5 * Pd / S, 0.3, 0.4, 0)
    assert ok and not delta and wi[2] > 0
    np.testing.assert_allclose(w, kd / (Pd / S), rtol=1e-12)
    assert pdf == pytest.approx(Pd / S * wi[2] / math.pi)
    # specular (exponent 0 = mirror): ks / (Ps/Σ)
    ok, wi, w, pdf, delta, _ = bsdf_sample(sc, 0, wo, Z, Z, (Pd + 0.5 * Ps) / S, 0.3, 0.4, 0)
    assert ok and delta and pdf == pytest.approx(Ps / S)
    np.testing.assert_allclose(wi, [-wo[0], -wo[1], wo[2]], atol=1e-15)
    np.testing.assert_allclose(w, ks / (Ps / S), rtol=1e-12)
    # transmission: kt / (Pt/Σ) / η² in radiance mode, refracted by Snell
    for mode in (0, 1):
        ok, wi, w, pdf, delta, _ = bsdf_sample(sc, 0, wo, Z, Z, (Pd + Ps + 0.5 * Pt) / S, 0.3, 0.4, mode)
        assert ok and delta and wi[2] < 0 and pdf == pytest.approx(Pt / S)
        np.testing.assert_allclose(w, kt / (Pt / S) / (1.5 ** 2 if mode == 0 else 1.0), rtol=1e-12)
        assert math.hypot(wi[0], wi[1]) == pytest.approx(math.sin(0.5) / 1.5)
    # Phong lobe: ks (e+2)/(e+1) cos θi / (Ps/Σ); pdf is the mixture of the non-delta lobes
    ok, wi, w, pdf, delta, _ = bsdf_sample(sc, 1, wo, Z, Z, (Pd + 0.5 * Ps) / S, 0.3, 0.4, 0)
    assert ok and not delta
    np.testing.assert_allclose(w, ks * 32 / 31 * wi[2] / (Ps / S), rtol=1e-12)
    assert pdf == pytest.approx(bsdf_pdf(sc, 1, wo, wi, Z, Z), rel=1e-12)
    r = np.array([-wo[0], -wo[1], wo[2]])
    ca = float(np.dot(r, wi))
    assert pdf == pytest.approx(Pd / S * wi[2] / math.pi + Ps / S * 31 / (2 * math.pi) * ca ** 30, rel=1e-10)
    # inside the medium: total internal reflection mirrors the transmitted part
    wi_in = d3(1.2)
    wo_in = (wi_in[0], wi_in[1], -wi_in[2])
    ok, wi, w, pdf, delta, _ = bsdf_sample(sc, 0, wo_in, Z, Z, 0.99, 0.3, 0.4, 0)
    assert ok and delta and wi[2] < 0
    np.testing.assert_allclose(w, kt / (Pt / S), rtol=1e-12)
    assert not mat_is_delta(sc, 0)
    assert mat_is_delta(material_scene([P.lecture(0.0, 0.5, 0.0, 0.4, 1.5)]), 0)


# ---------------------------------------------------------------- shading normals and modes

def test_shading_normal_geometric_test_and_adjoint():
    sc = material_scene([P.diffuse(0.5)])
    ng = Z
    ns = tuple(np.array([0.3, 0.0, 1.0]) / np.linalg.norm([0.3, 0.0, 1.0]))
    wo = d3(0.7, 0.0)
    # below the geometric surface but above the shading one: no light leaks through
    wi = tuple(np.array([1.0, 0.0, -0.1]) / np.linalg.norm([1.0, 0.0, -0.1]))
    assert np.dot(wi, ns) > 0
    assert bsdf_eval(sc, 0, wo, wi, ng, ns, 0) == (0.0, 0.0, 0.0)
    assert bsdf_pdf(sc, 0, wo, wi, ng, ns) == 0.0
    # importance mode multiplies by |wo·ns||wi·ng| / (|wo·ng||wi·ns|)
    wi = d3(0.4, 2.0)
    f0 = bsdf_eval(sc, 0, wo, wi, ng, ns, 0)
    f1 = bsdf_eval(sc, 0, wo, wi, ng, ns, 1)
    k = abs(np.dot(wo, ns)) * abs(np.dot(wi, ng)) / (abs(np.dot(wo, ng)) * abs(np.dot(wi, ns)))
    assert f0[0] == pytest.approx(0.5 / math.pi * np.dot(wi, ns))
    assert f1[0] == pytest.approx(f0[0] * k, rel=1e-12)
    ok, wi2, w0, _, _, _ = bsdf_sample(sc, 0, wo, ng, ns, 0.5, 0.2, 0.3, 0)
    ok1, wi3, w1, _, _, _ = bsdf_sample(sc, 0, wo, ng, ns, 0.5, 0.2, 0.3, 1)
    assert ok and ok1 and wi2 == wi3
    k = abs(np.dot(wo, ns)) * abs(np.dot(wi2, ng)) / (abs(np.dot(wo, ng)) * abs(np.dot(wi2, ns)))
    assert w1[0] == pytest.approx(w0[0] * k, rel=1e-12)
    # sampled directions that fall below ng are rejected, never returned
    rng = np.random.default_rng(3)
    ok, wis, _, _, _, _ = bsdf_sample_batch(sc, 0, d3(1.4, math.pi), ng, ns, rng.random((2000, 3)), 0)
    assert (wis[ok] @ np.array(ng) > 0).all() and (~ok).any()
