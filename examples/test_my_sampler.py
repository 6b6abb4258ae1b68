"""Test a sampler and a BSDF of your own with raylab's statistical harness — a pytest template.

    pytest examples/test_my_sampler.py

Copy this file next to your code and replace ``my_cosine_sampler`` / ``MyLambert`` with yours.
Three kinds of check, from the cheapest (as in Mitsuba's and pbrt's tests):

1. closed forms: the pdf integrates to 1, samples land where the pdf is positive;
2. a chi-square test of the samples against the pdf (``raylab.testing.chi2.ChiSquareTest``);
   scored with the *wrong* pdf the test must fail — kept below as an expected failure
   (``xfail(strict=True)``: if it ever passes, the harness has lost its power and pytest says so);
3. a z-test of the mean sample weight f·cos/pdf against the known albedo
   (``raylab.testing.stats.assert_mean_close``: the estimator's own standard error, not a fixed
   tolerance).

Every test has a fixed seed and a stated false-failure probability (alpha).
"""
import math

import numpy as np
import pytest

from raylab.testing.chi2 import ChiSquareTest, SphericalDomain
from raylab.testing.stats import assert_mean_close

ALPHA = 1e-6          # false-failure probability of each statistical test


# ---- your code: a sampler and a BSDF ----------------------------------------------------------

def my_cosine_sampler(u):
    """Cosine-weighted directions about +z by Malley's method: (N, 2) uniforms -> (N, 3) directions."""
    r, phi = np.sqrt(u[:, 0]), 2 * np.pi * u[:, 1]
    return np.stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(np.maximum(0, 1 - u[:, 0]))], axis=1)


def cosine_pdf(w):
    return np.where(w[:, 2] > 0, w[:, 2] / np.pi, 0.0)


def uniform_hemisphere_pdf(w):
    return np.where(w[:, 2] > 0, 1 / (2 * np.pi), 0.0)


class MyLambert:
    """A Lambertian BSDF with albedo rho: eval f = rho/π, sample by cosine, weight f·cos/pdf = rho."""

    def __init__(self, rho):
        self.rho = rho

    def eval(self, wi):
        return np.where(wi[:, 2] > 0, self.rho / np.pi, 0.0)

    def sample(self, u):
        wi = my_cosine_sampler(u)
        return wi, self.eval(wi) * wi[:, 2] / cosine_pdf(wi)

    def pdf(self, wi):
        return cosine_pdf(wi)


# ---- 1. closed forms -------------------------------------------------------------------------

def test01_pdf_integrates_to_one():
    # midpoint rule over (cos θ, φ), which are equal-area coordinates: dω = d(cos θ) dφ
    c = (np.arange(2000) + 0.5) / 2000
    w = np.stack([np.sqrt(1 - c ** 2), np.zeros_like(c), c], axis=1)
    assert math.isclose(cosine_pdf(w).mean() * 2 * np.pi, 1.0, rel_tol=1e-6)


def test01_samples_are_unit_and_above_the_surface():
    w = my_cosine_sampler(np.random.default_rng(0).random((10_000, 2)))
    np.testing.assert_allclose(np.linalg.norm(w, axis=1), 1.0, atol=1e-12)
    assert np.all(w[:, 2] >= 0)


# ---- 2. chi-square against the pdf -----------------------------------------------------------

def test02_chi2_cosine_sampler():
    t = ChiSquareTest(SphericalDomain(), my_cosine_sampler, cosine_pdf, sample_count=200_000, seed=1)
    assert t.run(alpha=ALPHA), t.message


@pytest.mark.xfail(strict=True, reason="the uniform-hemisphere pdf is the wrong pdf for a cosine sampler")
def test02_chi2_wrong_pdf_fails():
    t = ChiSquareTest(SphericalDomain(), my_cosine_sampler, uniform_hemisphere_pdf, sample_count=200_000, seed=1)
    assert t.run(alpha=ALPHA), t.message


def test02_chi2_bsdf_sampling():
    bsdf = MyLambert(0.7)
    t = ChiSquareTest(SphericalDomain(), lambda u: bsdf.sample(u)[0], bsdf.pdf, sample_count=200_000, seed=2)
    assert t.run(alpha=ALPHA), t.message


# ---- 3. the mean weight is the albedo --------------------------------------------------------

def test03_mean_weight_is_albedo():
    bsdf = MyLambert(0.7)
    _, weight = bsdf.sample(np.random.default_rng(3).random((100_000, 2)))
    assert_mean_close(weight, expected=0.7, alpha=ALPHA, what="mean BSDF weight")


def test03_uniform_estimate_of_the_albedo():
    # the same albedo from uniform directions: f·cos/(1/2π) — a different estimator, same mean
    bsdf = MyLambert(0.7)
    u = np.random.default_rng(4).random((200_000, 2))
    z = u[:, 0]
    phi = 2 * np.pi * u[:, 1]
    r = np.sqrt(1 - z * z)
    wi = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
    assert_mean_close(bsdf.eval(wi) * wi[:, 2] * 2 * np.pi, expected=0.7, alpha=ALPHA, what="uniform estimate")
