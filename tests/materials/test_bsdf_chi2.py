"""Chi-square tests of ``bsdf_sample`` against ``bsdf_pdf`` for every non-delta BSDF, over several
incident angles and roughnesses, with the Mitsuba-style harness ``raylab.testing.chi2``.

Directions are binned in a frame that puts the mirror direction of wo on the equator of the
(cos θ, φ) cells, where they are fine and well shaped (peaky lobes then cover several cells). Delta samples and rejected samples are passed to the harness as NaN rows ("missing"),
which it compares with 1 − ∫ pdf; so the test also checks that the non-delta pdf integrates to the
probability of the non-delta lobes. Family-wise false-failure probability DEFAULT_CHI2_ALPHA
(1e-5), Šidák-corrected over all CASES; the negative controls show wrong pdfs fail.
"""
import math

import numpy as np
import pytest

from raylab.materials import params as P
from raylab.testing.scenes import material_scene
from raylab.materials.bsdf import bsdf_pdf_batch, bsdf_sample_batch
from raylab.testing.chi2 import DEFAULT_CHI2_ALPHA, ChiSquareTest, SphericalDomain

Z = (0.0, 0.0, 1.0)


def unit(v):
    v = np.asarray(v, dtype=float)
    return tuple(v / np.linalg.norm(v))


def d3(theta, phi=0.0):
    return (math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), math.cos(theta))


def rotation_to(axis):
    """Orthogonal R with R @ axis = +x: the lobe axis lands on the equator of the (cos θ, φ)
    parametrisation, where the harness's cells are square-ish and fine (not at the pole, where a
    narrow lobe would sit inside one degenerate ring of cells)."""
    a = np.asarray(axis, dtype=float)
    h = np.array([0.0, 0.0, 1.0]) if abs(a[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    s = np.cross(a, h)
    s /= np.linalg.norm(s)
    return np.stack([a, s, np.cross(a, s)])


def bsdf_chi2(spec, wo, ng=Z, ns=Z, pdf_spec=None, n=200_000, res=20, seed=1):
    """A ChiSquareTest of material ``spec``'s sampler against the pdf of ``pdf_spec`` (default: itself)."""
    sc = material_scene([spec, pdf_spec if pdf_spec is not None else spec])
    wo = tuple(float(c) for c in wo)
    ng = tuple(float(c) for c in ng)
    ns = tuple(float(c) for c in ns)
    side = 1.0 if np.dot(wo, ng) > 0 else -1.0
    nn = np.array(ns) * side
    r = 2 * np.dot(wo, nn) * nn - np.array(wo)
    R = rotation_to(r)

    def sample(u):
        ok, wi, w, pdf, delta, _ = bsdf_sample_batch(sc, 0, wo, ng, ns, np.ascontiguousarray(u), 0)
        out = wi @ R.T
        out[~ok | delta] = np.nan
        return out

    def pdf(v):
        return bsdf_pdf_batch(sc, 1, wo, np.ascontiguousarray(v @ R), ng, ns)

    return ChiSquareTest(SphericalDomain(), sample, pdf, sample_dim=3, sample_count=n, res=res, seed=seed,
                         max_levels=3)


TILT = unit([0.35, 0.1, 1.0])
CASES = []
for th in (0.3, 1.2):
    CASES.append((f"lambert-{th}", P.diffuse(0.6), d3(th, 0.4), Z, Z))
CASES.append(("lambert-twosided-below", P.twosided(P.diffuse(0.6)), d3(2.2, 1.0), Z, Z))
CASES.append(("lambert-shading-normal", P.diffuse(0.6), d3(1.3, 0.0), Z, TILT))
for e in (5.0, 60.0):
    for th in (0.2, 0.9, 1.4):
        CASES.append((f"phong-e{e:g}-{th}", P.phong([0.3, 0.2, 0.2], [0.5, 0.6, 0.3], e), d3(th, 0.2), Z, Z))
for a in (0.05, 0.2, 0.6):
    for th in (0.1, 0.8, 1.4):
        CASES.append((f"ggx-a{a}-{th}", P.roughconductor(a), d3(th, -0.5), Z, Z))
for th in (0.3, 1.2):
    CASES.append((f"ggx-classic-a0.3-{th}", P.roughconductor(0.3, sample_visible=False), d3(th, 0.1), Z, Z))
    CASES.append((f"ggx-aniso-{th}", P.roughconductor(0.1, alpha_v=0.4), d3(th, 0.7), Z, Z))
CASES.append(("ggx-shading-normal", P.roughconductor(0.3), d3(1.0, 0.3), Z, TILT))
for th in (0.3, 1.3):
    CASES.append((f"plastic-{th}", P.plastic([0.5, 0.3, 0.2], 1.5), d3(th, 0.0), Z, Z))
for th in (0.4, 1.2):
    CASES.append((f"lecture-phong-{th}", P.lecture([0.3, 0.2, 0.1], [0.2, 0.5, 0.3], 15.0, 0.0, 1.5),
                  d3(th, 0.9), Z, Z))
    CASES.append((f"lecture-all-{th}", P.lecture(0.3, [0.3, 0.1, 0.1], 8.0, [0.1, 0.2, 0.4], 1.5), d3(th, 0.9), Z, Z))
CASES.append(("lecture-all-inside", P.lecture(0.3, 0.3, 8.0, 0.3, 1.5), d3(2.5, 0.9), Z, Z))
N_CHI2 = len(CASES)


@pytest.mark.statistical
@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bsdf_sampler_matches_pdf(case):
    name, spec, wo, ng, ns = case
    t = bsdf_chi2(spec, wo, ng, ns)
    assert t.run(alpha=DEFAULT_CHI2_ALPHA, test_count=N_CHI2), t.message
    if spec.type == P.diffuse().type and ns == Z:
        assert t.n_missing == 0


@pytest.mark.statistical
@pytest.mark.parametrize("wrong", ["ggx-alpha", "phong-exponent", "plastic-eta"])
def test_wrong_pdf_fails(wrong):
    """Negative controls: a slightly wrong pdf (GGX α 10% off, Phong exponent 60 vs 66, plastic's
    lobe probability from η = 1.3 instead of 1.5) must fail the same test."""
    if wrong == "ggx-alpha":
        t = bsdf_chi2(P.roughconductor(0.2), d3(0.8), pdf_spec=P.roughconductor(0.22))
    elif wrong == "phong-exponent":
        t = bsdf_chi2(P.phong(0.2, 0.7, 60.0), d3(0.5), pdf_spec=P.phong(0.2, 0.7, 66.0))
    else:
        t = bsdf_chi2(P.plastic(0.5, 1.5), d3(1.2), pdf_spec=P.plastic(0.5, 1.3))
    assert not t.run(alpha=DEFAULT_CHI2_ALPHA, test_count=N_CHI2)
    assert "FAILED" in t.message
