"""Emission densities for light tracing and BDPT (Lecture §12): ``emission_pdf`` against
``sample_emission`` for every emitter type, and the delta flags.

Cheapest first: (1) delta flags and closed forms of ``emission_pdf``; (2) ``emission_pdf``
reproduces the pdfs ``sample_emission`` returns, exactly; (3) chi-square tests of the sampled
directions against ``pdf_w`` (every type whose direction is not a delta), with wrong pdfs that
must fail; (4) positions uniform by area (chi-square against ``pdf_a``); (5) z-tests that
E[Le·|n·w|/(pdf_a·pdf_w)] with ``emission_pdf``'s densities is the emitted power Φ, per channel.

Scenes come from :class:`raylab.scene.builder.Scene` (so the emitter rows and ``em_pmf`` are the
builder's). Statistical assertions share DEFAULT_ALPHA (1e-6) Šidák-corrected over N_Z z-tests,
and the chi-square tests DEFAULT_CHI2_ALPHA (1e-5) over N_CHI2.
"""
import math

import numpy as np
import pytest
from scipy import integrate

from raylab.lights.sample import (emission_pdf, emission_pdf_batch, emitter_is_delta_dir, emitter_is_delta_pos,
                                  sample_emission_batch, spot_falloff)
from raylab.scene import transform as T
from raylab.scene.arrays import EM_AREA_SPHERE, EM_AREA_TRI, EM_CONSTANT, EM_DIRECTIONAL, EM_POINT, EM_SPOT
from raylab.scene.builder import Scene, emitter_power, luminance
from raylab.testing.chi2 import DEFAULT_CHI2_ALPHA, ChiSquareTest, PlanarDomain, SphericalDomain
from raylab.testing.stats import DEFAULT_ALPHA, assert_mean_close, sidak_alpha

N_Z = 3 * 9
ALPHA = sidak_alpha(DEFAULT_ALPHA, N_Z)
N_CHI2 = 7
N = 200_000

RGB = np.array([1.5, 0.75, 0.25])
TRI = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 1.0, 1.0]])
SPHERE_C, SPHERE_R = np.array([0.0, 1.0, 0.0]), 0.7
SPOT_AXIS = np.array([1.0, 0.3, 0.2]) / np.linalg.norm([1.0, 0.3, 0.2])
SPOT_CUT, SPOT_BEAM = 35.0, 15.0
DIR_W = np.array([1.0, 1.0, -1.0]) / math.sqrt(3.0)


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _dummy(s):
    """A non-emissive shape (a scene needs one; it also sets the bounds for directional / environment)."""
    s.add_sphere((0.5, -0.5, 0.25), 1.25)


def build(kind):
    s = Scene(width=8, height=8)
    if kind == "triangle":
        s.add_mesh(TRI, [[0, 1, 2]], emission=RGB)
    elif kind == "rectangle":
        s.add_rectangle(to_world=T.translate((0.0, 0.0, 1.0)) @ T.scale((2.0, 0.5, 1.0)), emission=RGB)
    elif kind == "sphere":
        s.add_sphere(SPHERE_C, SPHERE_R, emission=RGB)
    elif kind == "sphere-inward":
        s.add_sphere(SPHERE_C, SPHERE_R, emission=RGB, flip_normals=True)
    elif kind == "point":
        _dummy(s)
        s.add_point_light((0.0, 0.0, 1.0), RGB)
    elif kind == "spot":
        _dummy(s)
        s.add_spot_light((0.0, 0.0, 1.0), (0.0, 0.0, 1.0) + SPOT_AXIS, RGB, cutoff_angle=SPOT_CUT, beam_width=SPOT_BEAM)
    elif kind == "directional":
        _dummy(s)
        s.add_directional_light(DIR_W, RGB)
    elif kind == "environment":
        _dummy(s)
        s.set_environment(RGB)
    elif kind == "mixed":
        s.add_rectangle(to_world=T.translate((0.0, 0.0, 1.0)), emission=RGB)
        s.add_sphere(SPHERE_C, SPHERE_R, emission=0.5 * RGB)
        s.add_point_light((0.0, 0.0, 1.0), RGB)
        s.add_spot_light((0.0, 0.0, 1.0), (0.0, 0.0, 1.0) + SPOT_AXIS, RGB, cutoff_angle=SPOT_CUT, beam_width=SPOT_BEAM)
        s.add_directional_light(DIR_W, RGB)
        s.set_environment(0.1 * RGB)
    else:
        raise KeyError(kind)
    s.look_at((0.0, -6.0, 3.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    return s.freeze(build_accel=False).arrays


KINDS = ["triangle", "rectangle", "sphere", "sphere-inward", "point", "spot", "directional", "environment", "mixed"]


def bounding_radius(sc):
    return 0.5 * float(np.linalg.norm(sc.bounds_hi - sc.bounds_lo))


def pdfs_at(sc, e, P, N_, W_):
    """emission_pdf of each sample at its own emitter row."""
    pa = np.zeros(W_.shape[0])
    pw = np.zeros(W_.shape[0])
    for k in np.unique(e):
        sel = e == k
        pa[sel], pw[sel] = emission_pdf_batch(sc, int(k), np.ascontiguousarray(P[sel]), np.ascontiguousarray(N_[sel]),
                                              np.ascontiguousarray(W_[sel]))
    return pa, pw


def emit(sc, n, seed):
    rng = np.random.default_rng(seed)
    return sample_emission_batch(sc, rng.random((n, 5)))


# ---------------------------------------------------------------- 1. delta flags and closed forms

def test_delta_flags():
    sc = build("mixed")
    expect = {EM_AREA_TRI: (False, False), EM_AREA_SPHERE: (False, False), EM_POINT: (True, False),
              EM_SPOT: (True, False), EM_DIRECTIONAL: (False, True), EM_CONSTANT: (False, False)}
    assert set(sc.em_type.tolist()) == set(expect)
    for e, typ in enumerate(sc.em_type):
        assert (emitter_is_delta_pos(sc, e), emitter_is_delta_dir(sc, e)) == expect[int(typ)]


def test_emission_pdf_closed_forms():
    sc = build("mixed")
    R = bounding_radius(sc)
    z = (0.0, 0.0, 1.0)
    for e, typ in enumerate(sc.em_type):
        pmf = sc.em_pmf[e]
        if typ == EM_AREA_TRI:
            k = sc.em_prim[e]
            n = tuple(sc.tri_ng[k])
            A = 0.5 * np.linalg.norm(np.cross(sc.tri_e1[k], sc.tri_e2[k]))
            w = unit(np.asarray(n) + [0.3, -0.2, 0.1])
            assert emission_pdf(sc, e, (0.1, 0.2, 1.0), n, tuple(w)) == pytest.approx((pmf / A, (w @ n) / math.pi),
                                                                                   rel=1e-14)
            assert emission_pdf(sc, e, (0.1, 0.2, 1.0), n, tuple(-w)) == (pmf / A, 0.0)     # one-sided
        elif typ == EM_AREA_SPHERE:
            n = unit([1.0, 2.0, -0.5])
            w = unit(n + [0.0, 0.5, 0.5])
            p = tuple(SPHERE_C + SPHERE_R * n)
            assert emission_pdf(sc, e, p, tuple(n), tuple(w)) == pytest.approx(
                (pmf / (4 * math.pi * SPHERE_R ** 2), (w @ n) / math.pi), rel=1e-14)
            assert emission_pdf(sc, e, p, tuple(n), tuple(-w))[1] == 0.0
        elif typ == EM_POINT:
            assert emission_pdf(sc, e, (0.0, 0.0, 1.0), z, z) == pytest.approx((pmf, 1 / (4 * math.pi)), rel=1e-15)
        elif typ == EM_SPOT:
            cap = 1.0 / (2 * math.pi * (1 - math.cos(math.radians(SPOT_CUT))))
            inside = unit(SPOT_AXIS + [0.0, 0.0, 0.3])            # 16° off the axis
            outside = unit(SPOT_AXIS + [0.0, 0.0, 1.0])           # 45° off
            assert emission_pdf(sc, e, (0.0, 0.0, 1.0), tuple(inside), tuple(inside)) == pytest.approx((pmf, cap),
                                                                                                      rel=1e-13)
            assert emission_pdf(sc, e, (0.0, 0.0, 1.0), tuple(outside), tuple(outside)) == (pmf, 0.0)
        elif typ == EM_DIRECTIONAL:
            assert emission_pdf(sc, e, (5.0, 5.0, 5.0), tuple(DIR_W), tuple(DIR_W)) == pytest.approx(
                (pmf / (math.pi * R * R), 1.0), rel=1e-14)
        elif typ == EM_CONSTANT:
            # an escaping ray: the point is irrelevant
            for p in [(0.0, 0.0, 0.0), (1e3, -2.0, 7.0)]:
                assert emission_pdf(sc, e, p, z, (0.6, 0.0, -0.8)) == pytest.approx(
                    (pmf / (math.pi * R * R), 1 / (4 * math.pi)), rel=1e-14)


# ---------------------------------------------------------------- 2. emission_pdf equals sample_emission's pdfs

@pytest.mark.parametrize("kind", KINDS)
def test_emission_pdf_matches_sample_emission(kind):
    sc = build(kind)
    ok, e, P, N_, W_, Le, pa, pw = emit(sc, 20_000, seed=1)
    assert ok.mean() > 0.99
    e, P, N_, W_, pa, pw = e[ok], P[ok], N_[ok], W_[ok], pa[ok], pw[ok]
    qa, qw = pdfs_at(sc, e, P, N_, W_)
    np.testing.assert_allclose(qa, pa, rtol=1e-12, atol=0)
    np.testing.assert_allclose(qw, pw, rtol=1e-12, atol=1e-300)
    assert np.all(qa > 0) and np.all(qw > 0)
    if kind == "mixed":
        assert np.unique(e).size == sc.em_type.size
    # the scalar kernel agrees with the batch driver
    for i in range(0, e.size, 1999):
        assert emission_pdf(sc, int(e[i]), tuple(P[i]), tuple(N_[i]), tuple(W_[i])) == (qa[i], qw[i])


# ---------------------------------------------------------------- 3. chi-square: directions follow pdf_w

def _onb(n):
    """Per-row orthonormal frames (s, t) completing the unit rows of n (Duff et al. 2017)."""
    sign = np.where(n[:, 2] >= 0.0, 1.0, -1.0)
    a = -1.0 / (sign + n[:, 2])
    b = n[:, 0] * n[:, 1] * a
    s = np.column_stack([1.0 + sign * n[:, 0] ** 2 * a, sign * b, -sign * n[:, 0]])
    t = np.column_stack([b, sign + n[:, 1] ** 2 * a, -n[:, 1]])
    return s, t


def direction_test(kind, seed, wrong=None, extra_levels=3):
    """Chi-square of sampled directions against emission_pdf's pdf_w. Area emitters are binned in
    the frame of each sample's normal (the cosine lobe's axis at the pole): the pdf is evaluated
    there with n = +z, which is emission_pdf itself up to a rotation. Other types in world space."""
    sc = build(kind)
    area = kind in ("triangle", "sphere", "sphere-inward")
    zz = np.array([0.0, 0.0, 1.0])

    def sample(u):
        ok, e, P, N_, W_, Le, pa, pw = sample_emission_batch(sc, np.ascontiguousarray(u))
        if area:
            s, t = _onb(N_)
            W_ = np.column_stack([np.einsum("ij,ij->i", W_, s), np.einsum("ij,ij->i", W_, t),
                                  np.einsum("ij,ij->i", W_, N_)])
        W_[~ok] = np.nan
        return W_

    if area:
        typ = sc.em_type[0]
        p0 = sc.tri_p0[0] if typ == EM_AREA_TRI else SPHERE_C + SPHERE_R * zz
        frame_n = np.broadcast_to(zz, (1, 3))
    else:
        p0 = np.zeros(3)

    def pdf(w):
        w = np.ascontiguousarray(w)
        P = np.ascontiguousarray(np.broadcast_to(p0, w.shape))
        Nn = np.ascontiguousarray(np.broadcast_to(frame_n, w.shape)) if area else w
        v = emission_pdf_batch(sc, 0, P, Nn, w)[1]
        return v if wrong is None else wrong(w, v)

    return ChiSquareTest(SphericalDomain(), sample, pdf, sample_dim=5, sample_count=N, res=24, seed=seed,
                         max_levels=4, extra_levels=extra_levels)


@pytest.mark.statistical
@pytest.mark.parametrize("kind,seed", [("triangle", 2), ("sphere-inward", 3), ("point", 4), ("spot", 5),
                                       ("environment", 6)])
def test_emitted_directions_follow_emission_pdf(kind, seed):
    t = direction_test(kind, seed)
    assert t.run(alpha=DEFAULT_CHI2_ALPHA, test_count=N_CHI2), t.message
    assert abs(t.pdf_integral - 1.0) < 1e-3


@pytest.mark.statistical
def test_wrong_direction_pdfs_fail():
    """Negative controls: a uniform hemisphere instead of cos/π on an area light, and a spot cone
    10 % narrower than the cutoff (samples land where that pdf is 0)."""
    t = direction_test("triangle", 7, wrong=lambda w, v: np.where(w[:, 2] > 0, 1 / (2 * math.pi), 0.0),
                       extra_levels=0)
    assert not t.run(alpha=DEFAULT_CHI2_ALPHA, test_count=N_CHI2)
    cos_n = math.cos(0.9 * math.radians(SPOT_CUT))
    cap = 1 / (2 * math.pi * (1 - cos_n))
    t = direction_test("spot", 8, wrong=lambda w, v: np.where(w @ SPOT_AXIS > cos_n, cap, 0.0), extra_levels=0)
    assert not t.run(alpha=DEFAULT_CHI2_ALPHA, test_count=N_CHI2)


# ---------------------------------------------------------------- 4. positions: uniform by area

@pytest.mark.statistical
def test_rectangle_positions_uniform_by_area():
    """Both triangles of a 4 x 1 rectangle at z = 1: the (x, y) of the origins have the density
    pdf_a of the triangle they lie on (em_pmf/A_tri = 1/A_rect), by chi-square over the rectangle."""
    sc = build("rectangle")
    assert sc.em_type.tolist() == [EM_AREA_TRI, EM_AREA_TRI]
    tri = [(sc.tri_p0[k, :2], sc.tri_e1[k, :2], sc.tri_e2[k, :2]) for k in sc.em_prim]

    def inside(xy, k):
        p0, e1, e2 = tri[k]
        M = np.linalg.inv(np.column_stack([e1, e2]))
        b = (xy - p0) @ M.T
        return (b[:, 0] >= 0) & (b[:, 1] >= 0) & (b[:, 0] + b[:, 1] <= 1)

    def positions(u):
        ok, e, P, N_, W_, Le, pa, pw = sample_emission_batch(sc, np.ascontiguousarray(u))
        np.testing.assert_allclose(P[ok, 2], 1.0, atol=1e-15)
        P[~ok] = np.nan
        return P[:, :2]

    def pdf(xy):
        xy = np.ascontiguousarray(xy)
        P = np.column_stack([xy, np.ones(xy.shape[0])])
        Z = np.ascontiguousarray(np.broadcast_to([0.0, 0.0, 1.0], P.shape))
        pa0 = emission_pdf_batch(sc, 0, P, Z, Z)[0]
        pa1 = emission_pdf_batch(sc, 1, P, Z, Z)[0]
        return np.where(inside(xy, 0), pa0, np.where(inside(xy, 1), pa1, 0.0))

    t = ChiSquareTest(PlanarDomain(((-2.0, 2.0), (-0.5, 0.5))), positions, pdf, sample_dim=5, sample_count=N,
                      res=(40, 10), seed=9, max_levels=4)
    assert t.run(alpha=DEFAULT_CHI2_ALPHA, test_count=N_CHI2), t.message
    assert abs(t.pdf_integral - 1.0) < 1e-3


@pytest.mark.statistical
def test_sphere_positions_uniform_by_area():
    """Origins on an emissive sphere: (p − c)/r has the solid-angle density pdf_a·r² = 1/(4π)."""
    sc = build("sphere")

    def positions(u):
        ok, e, P, N_, W_, Le, pa, pw = sample_emission_batch(sc, np.ascontiguousarray(u))
        q = (P - SPHERE_C) / SPHERE_R
        np.testing.assert_allclose(N_[ok], q[ok], atol=1e-12)          # outward normal
        q[~ok] = np.nan
        return q

    def pdf(q):
        q = np.ascontiguousarray(q)
        return emission_pdf_batch(sc, 0, np.ascontiguousarray(SPHERE_C + SPHERE_R * q), q, q)[0] * SPHERE_R ** 2

    t = ChiSquareTest(SphericalDomain(), positions, pdf, sample_dim=5, sample_count=N, res=16, seed=10)
    assert t.run(alpha=DEFAULT_CHI2_ALPHA, test_count=N_CHI2), t.message


# ---------------------------------------------------------------- 5. emitted power

def _spot_power(I, cutoff, beam):
    v, _ = integrate.quad(lambda t: spot_falloff(math.cos(t), cutoff, beam) * math.sin(t), 0, cutoff,
                          points=[beam], epsabs=1e-13, epsrel=1e-12)
    return 2 * math.pi * I * v


def expected_power(kind, sc):
    """Φ per channel: area π A L; point 4π I; spot 2π I ∫ falloff(θ) sin θ dθ (Mitsuba's falloff,
    integrated numerically); directional π R² E; environment 4π·π R² L."""
    R = bounding_radius(sc)
    if kind == "triangle":
        return math.pi * 0.5 * np.linalg.norm(np.cross(TRI[1] - TRI[0], TRI[2] - TRI[0])) * RGB
    if kind == "rectangle":
        return math.pi * 4.0 * RGB
    if kind in ("sphere", "sphere-inward"):
        return math.pi * 4 * math.pi * SPHERE_R ** 2 * RGB
    if kind == "point":
        return 4 * math.pi * RGB
    if kind == "spot":
        return _spot_power(1.0, math.radians(SPOT_CUT), math.radians(SPOT_BEAM)) * RGB
    if kind == "directional":
        return math.pi * R * R * RGB
    if kind == "environment":
        return 4 * math.pi * math.pi * R * R * RGB
    raise KeyError(kind)


@pytest.mark.statistical
@pytest.mark.parametrize("kind", [k for k in KINDS if k != "mixed"])
def test_emitted_power_with_emission_pdf(kind):
    """E[Le·|n·w|/(pdf_a·pdf_w)] = Φ, per channel, with the densities of emission_pdf; the
    builder's emitter_power (luminance) agrees with the closed form."""
    sc = build(kind)
    ok, e, P, N_, W_, Le, pa, pw = emit(sc, N, seed=11)
    assert ok.mean() > 0.99
    qa, qw = pdfs_at(sc, e[ok], P[ok], N_[ok], W_[ok])
    cos = np.abs(np.einsum("ij,ij->i", N_[ok], W_[ok]))
    est = np.zeros((N, 3))
    est[ok] = Le[ok] * (cos / (qa * qw))[:, None]
    phi = expected_power(kind, sc)
    R = bounding_radius(sc)
    builder_phi = sum(emitter_power(int(sc.em_type[k]), sc.em_param[k], R) for k in range(sc.em_type.size))
    assert builder_phi == pytest.approx(luminance(phi), rel=1e-9)
    for c in range(3):
        x = est[:, c]
        if np.ptp(x) <= 1e-12 * abs(x.mean()):
            # cosine-weighted area emission and a point's uniform sphere are perfectly importance
            # sampled (every sample carries the power; a failed sample would break this)
            assert ok.all()
            assert x.mean() == pytest.approx(phi[c], rel=1e-12)
        else:
            assert_mean_close(x, expected=phi[c], alpha=ALPHA, what=f"power of {kind}, channel {c}")
