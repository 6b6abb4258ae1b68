"""Monte Carlo estimators (§7) and Russian roulette: closed forms, then z-tests of unbiasedness."""
import numpy as np
import pytest

from raylab.core.rng import uniform_array
from raylab.estimators.montecarlo import (integrate_importance, integrate_uniform, mc_importance,
                                          mc_uniform, mean_and_stderr, rmse_vs_n)
from raylab.estimators.roulette import rr_random_walk, rr_survival_probability, russian_roulette
from raylab.testing.stats import assert_mean_close, loglog_slope, sidak_alpha

N_STAT = 10
ALPHA = sidak_alpha(1e-6, N_STAT)


def test01_reductions_closed_forms():
    x = uniform_array(1, 1000, 1)[:, 0]
    m, se = mean_and_stderr(x)
    assert m == pytest.approx(x.mean(), rel=1e-14)
    assert se == pytest.approx(x.std(ddof=1) / np.sqrt(x.size), rel=1e-12)
    assert mc_uniform(np.full(10, 3.0), 2.0) == (6.0, 0.0)          # (b-a)/N·Σf, no variance
    v, se = mc_importance(np.array([1.0, 2.0, 0.0]), np.array([0.5, 1.0, 0.0]))
    assert v == pytest.approx(4.0 / 3.0)
    assert mean_and_stderr(np.zeros(0))[1] == np.inf


def test02_python_entry_points_validate():
    with pytest.raises(ValueError, match="lo < hi"):
        integrate_uniform(np.sin, 1.0, 0.0, 10)
    with pytest.raises(ValueError, match="pdf is <= 0"):
        integrate_importance(lambda x: np.ones_like(x), lambda u: u, lambda x: np.where(x < 0.5, 2.0, 0.0), 100)
    with pytest.raises(ValueError, match="returned"):
        integrate_uniform(lambda x: x[:3], 0.0, 1.0, 10)
    # exact importance sampling, p = f/∫f: zero variance
    r = integrate_importance(np.sin, lambda u: np.arccos(1 - 2 * u), lambda x: np.sin(x) / 2, 1000)
    assert r.value == pytest.approx(2.0, rel=1e-12) and r.stderr < 1e-12


@pytest.mark.statistical
def test03_uniform_estimator_is_unbiased():
    r = integrate_uniform(np.sin, 0.0, np.pi, 200_000, seed=3)               # lecture §7, 1D
    assert_mean_close(r.value, r.stderr, 2.0, alpha=ALPHA, what="uniform 1D")
    f2 = lambda x: np.exp(x[:, 0]) * x[:, 1] ** 2                            # noqa: E731
    r = integrate_uniform(f2, [0.0, -1.0], [1.0, 2.0], 200_000, seed=4)
    assert_mean_close(r.value, r.stderr, (np.e - 1.0) * 3.0, alpha=ALPHA, what="uniform 2D box")


@pytest.mark.statistical
def test04_importance_sampling_is_unbiased_and_reduces_variance():
    # ∫_0^1 x^4 dx = 1/5 with p(x) = 3x^2 (x = u^(1/3)) against uniform sampling
    n = 200_000
    imp = integrate_importance(lambda x: x ** 4, lambda u: u ** (1 / 3), lambda x: 3 * x ** 2, n, seed=5)
    uni = integrate_uniform(lambda x: x ** 4, 0.0, 1.0, n, seed=5)
    assert_mean_close(imp.value, imp.stderr, 0.2, alpha=ALPHA, what="importance")
    # variance ratio: Var_uniform = 1/9 - 1/25, Var_imp = 1/21 - 1/25
    ratio = (uni.stderr / imp.stderr) ** 2
    assert ratio == pytest.approx((1 / 9 - 1 / 25) / (1 / 21 - 1 / 25), rel=0.05)


@pytest.mark.statistical
def test05_randomised_qmc_streams_give_honest_errors():
    for name in ("stratified", "sobol"):
        r = integrate_uniform(np.sin, 0.0, np.pi, 256, sampler=name, seed=6, streams=200)
        assert_mean_close(r.value, r.stderr, 2.0, alpha=ALPHA, what=f"{name} RQMC")
        assert r.n == 256 * 200 and r.streams == 200
    ind = integrate_uniform(np.sin, 0.0, np.pi, 256, seed=6, streams=200)
    assert r.stderr < 0.05 * ind.stderr            # QMC: far smaller error at equal N


def test06_error_slope_of_plain_monte_carlo():
    ns = [64, 256, 1024, 4096]
    err = rmse_vs_n(lambda n, s: integrate_uniform(np.sin, 0.0, np.pi, n, seed=7, stream0=s).value, 2.0, ns, 100)
    assert -0.65 < loglog_slope(ns, err) < -0.35


# ---------------------------------------------------------------- Russian roulette

def test07_roulette_closed_forms():
    assert russian_roulette(2.0, 0.5, 0.49) == (True, 4.0)
    assert russian_roulette(2.0, 0.5, 0.5) == (False, 0.0)
    assert russian_roulette(2.0, 1.0, 0.999) == (True, 2.0)
    assert russian_roulette(2.0, 0.0, 0.0) == (False, 0.0)
    assert rr_survival_probability(0.3) == 0.3 and rr_survival_probability(7.0) == 0.95
    assert rr_survival_probability(0.0) == 0.0 and rr_survival_probability(np.nan) == 0.0
    with pytest.raises(ValueError, match="albedo"):
        rr_random_walk(1.0)
    with pytest.raises(ValueError, match="p_survive"):
        rr_random_walk(0.5, p_survive=0.0)


@pytest.mark.statistical
@pytest.mark.parametrize("p_survive,rr_depth", [(None, 1), (0.5, 3), (0.9, 1)])
def test08_roulette_is_unbiased(p_survive, rr_depth):
    albedo, le = 0.8, 1.0
    x, lengths = rr_random_walk(albedo, le, 300_000, rr_depth=rr_depth, p_survive=p_survive, seed=11)
    assert_mean_close(x, None, le / (1 - albedo), alpha=ALPHA, what=f"RR p={p_survive}")
    if p_survive is not None:
        # the walk is rr_depth bounces plus a geometric number of survivals
        assert_mean_close(lengths.astype(float), None, rr_depth + p_survive / (1 - p_survive),
                          alpha=ALPHA, what="RR path length")


@pytest.mark.statistical
def test09_roulette_without_reweighting_is_biased():
    x, _ = rr_random_walk(0.8, 1.0, 300_000, p_survive=0.5, seed=12, compensate=False)
    with pytest.raises(AssertionError, match="no-compensation"):
        assert_mean_close(x, None, 5.0, alpha=ALPHA, what="no-compensation")


def test10_thread_invariance():
    from raylab._jit import set_threads
    try:
        set_threads(1)
        a = rr_random_walk(0.7, 1.0, 20_000, seed=2)
        set_threads(None)
        b = rr_random_walk(0.7, 1.0, 20_000, seed=2)
    finally:
        set_threads(None)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
