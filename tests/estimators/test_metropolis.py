"""Metropolis–Hastings as a sampler (lecture §13), from the closed forms to chi-square tests.

1. the acceptance probability against its formula, on scalars, arrays and inside a kernel;
2. chains on 1-D and 2-D targets — multimodal, with a symmetric proposal (a wrapped random walk
   mixed with independence steps; Kelemen's primary-sample-space mutation) and an asymmetric one
   (an independence proposal with density 0.5 + y) — binned against the normalised target with
   ``raylab.testing.chi2``; leaving T out of the acceptance of the asymmetric proposal fails;
3. expected-value recording (Veach 1997 §11.5) against recording the current state only.

Autocorrelation: the chi-square tests take **one state per chain** from many independent chains
(thinning to one sample per chain): the samples are then independent by construction, and the
only approximation is the start-up transient, which the burn-in makes negligible (the bound is in
each test). The expected-value test compares estimators by their spread over independent chains
(the batch means of whole chains), so the correlation inside a chain does not enter either.
"""
import math

import numpy as np
import pytest
from scipy.special import erf

from raylab.estimators.metropolis import acceptance, metropolis_hastings, pss_mutation_batch
from raylab.testing.chi2 import PlanarDomain, chi2_test
from raylab.testing.stats import sidak_alpha

ALPHA = sidak_alpha(1e-6, 4)          # the four chi-square tests that must pass
N_CHAINS = 200_000


# ---- targets ----------------------------------------------------------------------------------

BUMPS_1D = ((0.2, 0.05, 1.0), (0.75, 0.08, 0.6))          # (centre, sigma, height)
FLOOR_1D = 0.2


def _gauss_mass(m, s, lo=0.0, hi=1.0):
    r = s * math.sqrt(2.0)
    return s * math.sqrt(math.pi / 2.0) * (erf((hi - m) / r) - erf((lo - m) / r))


def f1(x):
    """A two-mode target on [0, 1) with a floor (unnormalised)."""
    out = np.full(np.shape(x), FLOOR_1D)
    for m, s, h in BUMPS_1D:
        out = out + h * np.exp(-0.5 * ((x - m) / s) ** 2)
    return out


Z1 = FLOOR_1D + sum(h * _gauss_mass(m, s) for m, s, h in BUMPS_1D)

BUMPS_2D = ((0.25, 0.3, 0.06, 1.0), (0.7, 0.65, 0.08, 0.8), (0.3, 0.8, 0.05, 0.6))
FLOOR_2D = 0.05


def f2(p):
    x, y = p[:, 0], p[:, 1]
    out = np.full(x.shape, FLOOR_2D)
    for mx, my, s, h in BUMPS_2D:
        out = out + h * np.exp(-0.5 * (((x - mx) / s) ** 2 + ((y - my) / s) ** 2))
    return out


Z2 = FLOOR_2D + sum(h * _gauss_mass(mx, s) * _gauss_mass(my, s) for mx, my, s, h in BUMPS_2D)


def _pdf_1d(p):
    return f1(p[:, 0]) / Z1


def _as_points(x):
    return np.column_stack([x, np.full(x.shape[0], 0.5)])


# ---- mutations --------------------------------------------------------------------------------

def symmetric_walk(x, rng):
    """With probability 0.3 a fresh uniform point, else a wrapped Gaussian step (σ = 0.05):
    both symmetric on the circle [0, 1), so T(y|x) = T(x|y)."""
    big = rng.random(x.shape[0]) < 0.3
    y = np.where(big, rng.random(x.shape[0]), np.mod(x + 0.05 * rng.standard_normal(x.shape[0]), 1.0))
    one = np.ones(x.shape[0])
    return y, one, one


def _q(y):
    return 0.5 + y                   # an independence proposal on [0, 1): ∫(0.5 + y) dy = 1


def asymmetric_independence(x, rng):
    """y ~ q(y) = 0.5 + y by inversion (F(y) = y/2 + y²/2): T(y|x) = q(y), T(x|y) = q(x)."""
    u = rng.random(x.shape[0])
    y = np.minimum(-0.5 + np.sqrt(0.25 + 2.0 * u), np.nextafter(1.0, 0.0))
    return y, _q(y), _q(x)


def asymmetric_ignoring_t(x, rng):
    y, _, _ = asymmetric_independence(x, rng)
    one = np.ones(x.shape[0])
    return y, one, one               # the bug: T left out of the acceptance


def _chains_1d(mutate, steps, seed):
    def sample(u):
        return _as_points(metropolis_hastings(f1, mutate, u[:, 0], steps, seed=seed).x)
    return sample


# ---- 1. the acceptance probability ------------------------------------------------------------

def test01_acceptance_closed_forms():
    assert acceptance(2.0, 1.0, 1.0, 1.0) == 0.5                  # symmetric: f(y)/f(x)
    assert acceptance(1.0, 2.0, 1.0, 1.0) == 1.0
    assert acceptance(1.0, 1.0, 2.0, 0.5) == 0.25                 # f(y)T(x|y) / (f(x)T(y|x))
    assert acceptance(1.0, 1.0, 0.5, 2.0) == 1.0
    assert acceptance(0.0, 0.3, 1.0, 1.0) == 1.0                  # leave a zero state
    assert acceptance(0.7, 0.0, 1.0, 1.0) == 0.0                  # never enter one
    assert acceptance(0.0, 0.0, 1.0, 1.0) == 0.0
    fx = np.array([1.0, 2.0, 4.0])
    np.testing.assert_array_equal(acceptance(fx, 2.0, 1.0, 1.0), [1.0, 1.0, 0.5])
    rng = np.random.default_rng(1)
    a, b, c, d = rng.uniform(0.1, 2.0, (4, 1000))
    np.testing.assert_allclose(acceptance(a, b, c, d), np.minimum(1.0, b * d / (a * c)), rtol=1e-15)


def test02_acceptance_inside_a_kernel():
    from numba import njit

    @njit
    def k(fx, fy):
        return acceptance(fx, fy, 1.0, 1.0)
    assert k(4.0, 1.0) == 0.25


# ---- 2. chains against the normalised target ---------------------------------------------------

@pytest.mark.statistical
def test03_symmetric_walk_samples_a_multimodal_1d_target():
    """Uniform starts, 100 steps, one state per chain. Start-up bias: the independence part
    alone contracts the distance to f/Z by 1 − 0.3·Z/max f ≈ 0.89 per step, below 1e-5 after 100
    steps, far below the ≈ 0.02 relative cell error 200 000 samples resolve."""
    r = chi2_test(PlanarDomain(((0.0, 1.0), (0.0, 1.0))), _chains_1d(symmetric_walk, 100, 11), _pdf_1d,
                  alpha=ALPHA, sample_dim=1, sample_count=N_CHAINS, res=(50, 1), seed=3)
    assert r.passed, r.message


@pytest.mark.statistical
def test04_asymmetric_proposal_needs_t_in_the_acceptance():
    """Independence proposal q(y) = 0.5 + y: with T the chain samples f/Z (contraction
    1 − min q/π ≈ 0.81 per step, 1e-9 after 100 steps); without T it samples f·q, 0.5× to 1.5×
    the target, and the test must fail."""
    domain = PlanarDomain(((0.0, 1.0), (0.0, 1.0)))
    good = chi2_test(domain, _chains_1d(asymmetric_independence, 100, 12), _pdf_1d, alpha=ALPHA,
                     sample_dim=1, sample_count=N_CHAINS, res=(50, 1), seed=4)
    assert good.passed, good.message
    bad = chi2_test(domain, _chains_1d(asymmetric_ignoring_t, 100, 12), _pdf_1d, alpha=ALPHA,
                    sample_dim=1, sample_count=N_CHAINS, res=(50, 1), seed=4)
    assert not bad.passed and bad.p_value < 1e-30, bad.message


@pytest.mark.statistical
def test05_kelemen_mutation_samples_a_multimodal_2d_target():
    """Three bumps on a floor in [0, 1)², Kelemen's large (p = 0.3) and small steps
    (``raylab.sampling.pss``). Start-up bias: large steps alone contract by 1 − 0.3·Z/max f
    ≈ 0.95 per step, 2e-7 after 300 steps."""
    def mutate_factory():
        it = [0]

        def mutate(x, rng):
            it[0] += 1
            y = pss_mutation_batch(x, seed=77, iteration=it[0])
            one = np.ones(x.shape[0])
            return y, one, one
        return mutate

    def sample(u):
        return metropolis_hastings(f2, mutate_factory(), u, 300, seed=13).x

    r = chi2_test(PlanarDomain(((0.0, 1.0), (0.0, 1.0))), sample, lambda p: f2(p) / Z2, alpha=ALPHA,
                  sample_dim=2, sample_count=100_000, res=16, seed=5)
    assert r.passed, r.message


# ---- 3. expected values ------------------------------------------------------------------------

@pytest.mark.statistical
def test06_expected_values_lower_the_variance_of_the_current_state_estimate():
    """E_f[h] for h = 1 on [0.6, 0.9] from 4000 independent chains (the independence proposal,
    acceptance rate 0.63) of 200 recorded steps after 100 unrecorded ones: the same chains (same
    seed) recorded both ways. Both estimates are unbiased (z-test with the spread over chains);
    the expected-value one has lower variance: measured ratio 0.75 (0.73–0.80 over other
    intervals; 0.82–0.91 with the random walk, whose acceptance rate 0.81 leaves less to
    average), against a bound of 0.85, and the ratio's own sampling error is ≈ 2 %."""
    lo, hi = 0.6, 0.9
    exact = (FLOOR_1D * (hi - lo) + sum(h * _gauss_mass(m, s, lo, hi) for m, s, h in BUMPS_1D)) / Z1
    n, burn, steps = 4000, 100, 200
    x0 = np.full(n, 0.05)

    def run(ev):
        acc = np.zeros(n)

        def record(step, states, w):
            if step >= burn:
                acc[:] += w * ((states >= lo) & (states < hi))
        metropolis_hastings(f1, asymmetric_independence, x0, burn + steps, seed=21, record=record,
                            expected_values=ev)
        return acc / steps

    cur, ev = run(False), run(True)
    for est in (cur, ev):
        z = (est.mean() - exact) / (est.std(ddof=1) / math.sqrt(n))
        assert abs(z) < 5.3, (est.mean(), exact, z)
    ratio = ev.var(ddof=1) / cur.var(ddof=1)
    assert ratio < 0.85, f"expected values should lower the variance, ratio {ratio:.3f}"
