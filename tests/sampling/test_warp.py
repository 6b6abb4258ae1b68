"""Warps: closed forms, round trips sample -> invert, then chi-square tests of every pdf."""
import math

import numpy as np
import pytest

from raylab.core.rng import uniform_array
from raylab.sampling import warp as W
from raylab.sampling.warp import warp_invert, warp_pdf, warp_sample
from raylab.testing.chi2 import ChiSquareTest, PlanarDomain, SphericalDomain

PI = math.pi


# ---------------------------------------------------------------- closed forms

def test01_lecture_formulas():
    # MapSamplesToSphere: phi = 2 pi r1, h = 2 r2 - 1, (sin phi r, cos phi r, h)
    x, y, z = W.sample_uniform_sphere(0.25, 0.5)
    assert np.allclose((x, y, z), (1.0, 0.0, 0.0), atol=1e-15)
    assert W.sample_uniform_sphere(0.0, 0.0) == (0.0, 0.0, -1.0)
    # MapSampleToCosineDistribution e = 1: cos theta = (1 - r2)^(1/2)
    w = W.sample_cosine_hemisphere(0.0, 0.75)
    assert np.allclose(w, (math.sqrt(0.75), 0.0, 0.5))
    # general exponent
    w = W.sample_phong_lobe(0.5, 0.5, 3.0)
    c = 0.5 ** 0.25
    assert np.allclose(w, (-math.sqrt(1 - c * c), 0.0, c), atol=1e-15)
    assert W.sample_uniform_hemisphere(0.3, 0.0)[2] == 1.0


def test02_pdf_closed_forms():
    assert W.uniform_sphere_pdf() == pytest.approx(1 / (4 * PI))
    assert W.uniform_hemisphere_pdf() == pytest.approx(1 / (2 * PI))
    assert W.cosine_hemisphere_pdf(0.5) == pytest.approx(0.5 / PI)
    assert W.cosine_hemisphere_pdf(-0.5) == 0.0
    assert W.phong_lobe_pdf(0.9, 10.0) == pytest.approx(11 / (2 * PI) * 0.9 ** 10)
    assert W.phong_lobe_pdf(-0.1, 10.0) == 0.0
    assert W.spherical_cap_pdf(0.5) == pytest.approx(1 / PI)
    assert W.uniform_triangle_pdf(0.25) == 4.0
    assert W.uniform_disk_pdf(2.0) == pytest.approx(1 / (4 * PI))
    assert W.uniform_rectangle_pdf((2.0, 0, 0), (0, 3.0, 0)) == pytest.approx(1 / 6)
    # the lecture sampler's pdf equals the lobe pdf where no fold happens
    d = (0.0, 0.0, 1.0)
    w = W.sample_phong_lobe_lecture(0.3, 0.6, d, d, 5.0)
    assert W.phong_lobe_lecture_pdf(w, d, d, 5.0) == pytest.approx(W.phong_lobe_pdf(w[2], 5.0))


def test03_sphere_cone_geometry():
    p = (0.0, 0.0, 0.0)
    c = (0.0, 0.0, 5.0)
    ok, wi, pdf, t = W.sample_sphere_cone(0.0, 0.3, p, c, 1.0)       # u1 = 0: the axis
    assert ok and np.allclose(wi, (0, 0, 1)) and t == pytest.approx(4.0)
    cos_max = math.sqrt(1 - 1 / 25)
    assert pdf == pytest.approx(1 / (2 * PI * (1 - cos_max)))
    ok, wi, pdf, t = W.sample_sphere_cone(1.0 - 2 ** -53, 0.3, p, c, 1.0)   # the rim: tangent
    assert wi[2] == pytest.approx(cos_max) and t == pytest.approx(math.sqrt(24.0), rel=1e-6)
    assert not W.sample_sphere_cone(0.5, 0.5, (0.0, 0.0, 4.5), c, 1.0)[0]   # inside
    # a tiny far sphere (the sun): 1 - cos(theta_max) without cancellation
    ok, axis, dist, cmax, omc = W.sphere_cone(p, (0.0, 0.0, 1.5e11), 7e8 / 1e6)
    assert omc == pytest.approx(0.5 * (7e2 / 1.5e11) ** 2, rel=1e-9)


# ---------------------------------------------------------------- round trips

_DIR = (0.3, -0.5, 0.81)
_NRM = (0.1, 0.2, 0.97)
CASES = {
    "uniform_sphere": {},
    "uniform_hemisphere": {},
    "cosine_hemisphere": {},
    "phong_lobe": {"e": 25.0},
    "phong_lobe_lecture": {"e": 4.0, "direction": _DIR, "normal": _NRM},
    "spherical_cap": {"cos_theta_max": 0.6},
    "sphere_cone": {"p": (0.5, 0.0, -1.0), "center": (1.0, 2.0, 3.0), "radius": 0.8},
    "uniform_triangle": {},
    "uniform_disk_concentric": {},
    "uniform_rectangle": {"p0": (1.0, 2.0, 3.0), "e1": (0.5, 0.1, 0.0), "e2": (0.0, 0.3, 0.2)},
}


@pytest.mark.parametrize("name", list(CASES))
def test04_invert_sample_round_trip(name):
    u = uniform_array(9, 100_000, 2)
    x = warp_sample(name, u, **CASES[name])
    assert np.all(np.isfinite(x))
    if x.shape[1] == 3 and name not in ("uniform_triangle", "uniform_rectangle"):
        assert np.max(np.abs(np.linalg.norm(x, axis=1) - 1.0)) < 1e-14
    back = warp_invert(name, x, **CASES[name])
    d = np.abs(back - u)
    d = np.minimum(d, 1.0 - d)       # azimuth coordinates wrap around
    assert d.max() < 1e-9, (name, d.max())
    p = warp_pdf(name, x, **CASES[name])
    assert np.all(p > 0.0), name      # every sample lies where its pdf is positive


def test05_hemisphere_and_domain_properties():
    u = uniform_array(10, 50_000, 2)
    for name in ("uniform_hemisphere", "cosine_hemisphere", "phong_lobe"):
        assert np.all(warp_sample(name, u, **CASES.get(name, {}))[:, 2] > 0.0)
    b = warp_sample("uniform_triangle", u)
    assert np.all(b >= 0.0) and np.allclose(b.sum(axis=1), 1.0)
    xy = warp_sample("uniform_disk_concentric", u)
    assert np.all(np.hypot(xy[:, 0], xy[:, 1]) <= 1.0 + 1e-15)
    w = warp_sample("spherical_cap", u, cos_theta_max=0.6)
    assert np.all(w[:, 2] >= 0.6 - 1e-15)


def test06_lecture_fix_keeps_or_rotates_and_may_fail():
    """What the lecture's below-surface fix does, sample by sample."""
    u = uniform_array(11, 20_000, 2)
    e = 2.0
    d = np.array(_DIR) / np.linalg.norm(_DIR)
    n = np.array([0.0, 0.0, 1.0])
    nx, ny, nz = (np.array(v) for v in W.lecture_lobe_frame(tuple(d)))
    assert np.allclose(nz, d) and abs(nx @ d) < 1e-15 and abs(ny @ d) < 1e-15
    res = warp_sample("phong_lobe_lecture", u, e=e, direction=d, normal=n)
    lobe = warp_sample("phong_lobe", u, e=e) @ np.array([nx, ny, nz])
    kept = lobe @ n >= 0
    assert np.allclose(res[kept], lobe[kept])
    loc = warp_sample("phong_lobe", u[~kept], e=e)
    rot = (loc * np.array([-1.0, 1.0, -1.0])) @ np.array([nx, ny, nz])
    assert np.allclose(res[~kept], rot)
    # a normal with a component along ny: the rotation keeps the ny part, so some stay below
    n2 = ny * 0.8 + nz * 0.6
    res2 = warp_sample("phong_lobe_lecture", u, e=e, direction=d, normal=n2)
    below = res2 @ n2 < 0
    assert 0.0 < below.mean() < 0.5
    assert np.all(warp_pdf("phong_lobe_lecture", res2, e=e, direction=d, normal=n2) > 0)


def test07_bad_parameters_are_value_errors():
    u = np.zeros((3, 2))
    with pytest.raises(ValueError, match="unknown warp"):
        warp_sample("beckmann", u)
    with pytest.raises(ValueError, match="needs parameter 'e'"):
        warp_sample("phong_lobe", u)
    with pytest.raises(ValueError, match="e must be >= 0"):
        warp_sample("phong_lobe", u, e=-1.0)
    with pytest.raises(ValueError, match="cos_theta_max"):
        warp_sample("spherical_cap", u, cos_theta_max=1.0)
    with pytest.raises(ValueError, match="unexpected"):
        warp_sample("cosine_hemisphere", u, e=1.0)
    with pytest.raises(ValueError, match="shape"):
        warp_sample("cosine_hemisphere", np.zeros(4))
    with pytest.raises(ValueError, match="non-zero"):
        warp_sample("phong_lobe_lecture", u, e=1.0, direction=(0, 0, 0), normal=(0, 0, 1))
    x = warp_sample("sphere_cone", u, p=(0, 0, 0), center=(0, 0, 0.5), radius=1.0)
    assert np.all(np.isnan(x))                     # inside the sphere: no cone


# ---------------------------------------------------------------- chi-square

def _lecture_configs():
    d = np.array([0.95, 0.0, 0.3122])                           # grazing: the fold is active
    t = np.array([0.6, 0.2, -0.7746])                           # transmission side: invSign = -1
    nx, ny, nz = (np.array(v) for v in W.lecture_lobe_frame(tuple(d / np.linalg.norm(d))))
    return {
        "lecture_grazing": dict(e=3.0, direction=d, normal=(0, 0, 1)),
        "lecture_transmit": dict(e=8.0, direction=t, normal=(0, 0, 1)),
        "lecture_fix_fails": dict(e=1.0, direction=nz, normal=ny * 0.8 + nz * 0.6),
        "lecture_e0": dict(e=0.0, direction=(0.2, 0.9, 0.1), normal=(0.0, 0.3, 1.0)),
    }


SPHERE_TESTS = {
    "uniform_sphere": ("uniform_sphere", {}),
    "uniform_hemisphere": ("uniform_hemisphere", {}),
    "cosine_hemisphere": ("cosine_hemisphere", {}),
    "phong_e0.5": ("phong_lobe", {"e": 0.5}),
    "phong_e30": ("phong_lobe", {"e": 30.0}),
    "phong_e500": ("phong_lobe", {"e": 500.0}),
    "cap_wide": ("spherical_cap", {"cos_theta_max": -0.4}),
    "cap_narrow": ("spherical_cap", {"cos_theta_max": 0.93}),
    "sphere_cone": ("sphere_cone", CASES["sphere_cone"]),
    **{k: ("phong_lobe_lecture", v) for k, v in _lecture_configs().items()},
}
PLANE_TESTS = {
    "triangle": ("uniform_triangle", {}, ((0.0, 1.0), (0.0, 1.0)), lambda x: x[:, 1:]),
    "disk": ("uniform_disk_concentric", {}, ((-1.0, 1.0), (-1.0, 1.0)), lambda x: x),
    "rectangle": ("uniform_rectangle", {}, ((-1.0, 1.0), (-1.0, 1.0)), lambda x: x),
}
N_CHI2 = len(SPHERE_TESTS) + len(PLANE_TESTS)
ALPHA = 1e-5                 # family-wise over the N_CHI2 tests (Šidák in run())


@pytest.mark.statistical
@pytest.mark.parametrize("key", list(SPHERE_TESTS))
def test08_chi2_directions(key):
    name, kw = SPHERE_TESTS[key]
    t = ChiSquareTest(SphericalDomain(), lambda u: warp_sample(name, u, **kw),
                      lambda w: warp_pdf(name, w, **kw), sample_count=500_000, res=24, seed=5)
    assert t.run(alpha=ALPHA, test_count=N_CHI2), t.message
    assert abs(t.pdf_integral - 1.0) < 2e-3


@pytest.mark.statistical
@pytest.mark.parametrize("key", list(PLANE_TESTS))
def test09_chi2_areas(key):
    name, kw, bounds, proj = PLANE_TESTS[key]
    if name == "uniform_rectangle":
        kw = {"p0": (-1.0, -1.0, 0.0), "e1": (2.0, 0.0, 0.0), "e2": (0.0, 2.0, 0.0)}
    pdf = (lambda x: warp_pdf(name, x, **kw)) if name != "uniform_rectangle" else \
        (lambda x: warp_pdf(name, np.column_stack([x, np.zeros(len(x))]), **kw))
    t = ChiSquareTest(PlanarDomain(bounds), lambda u: proj(warp_sample(name, u, **kw)), pdf,
                      sample_count=500_000, res=40, seed=6)
    assert t.run(alpha=ALPHA, test_count=N_CHI2), t.message


@pytest.mark.statistical
def test10_wrong_pdfs_fail():
    """Negative controls: the harness must reject these (they fail by hundreds of sigma)."""
    dom = SphericalDomain()
    grazing = _lecture_configs()["lecture_grazing"]
    axis = grazing["direction"] / np.linalg.norm(grazing["direction"])
    cases = [
        # cosine samples scored with the uniform hemisphere pdf
        (lambda u: warp_sample("cosine_hemisphere", u), lambda w: warp_pdf("uniform_hemisphere", w)),
        # Phong lobe with the normalisation of the *BRDF* (e+2)/(2 pi) instead of (e+1)/(2 pi)
        (lambda u: warp_sample("phong_lobe", u, e=10.0),
         lambda w: warp_pdf("phong_lobe", w, e=10.0) * 12.0 / 11.0),
        # ... and too small a normalisation e/(2 pi)
        (lambda u: warp_sample("phong_lobe", u, e=10.0),
         lambda w: warp_pdf("phong_lobe", w, e=10.0) * 10.0 / 11.0),
        # the lecture's fold scored with the plain lobe pdf (ignoring what the fix does)
        (lambda u: warp_sample("phong_lobe_lecture", u, **grazing),
         lambda w: 4.0 / (2 * PI) * np.maximum(w @ axis, 0.0) ** 3.0),
    ]
    for sample, pdf in cases:
        t = ChiSquareTest(dom, sample, pdf, sample_count=200_000, res=16, seed=7)
        assert not t.run(alpha=1e-5), t.message
        assert "FAILED" in t.message
