"""§9 running statistics: the lecture's recurrence, D and σ from sums, the stopping rule."""
import numpy as np
import pytest

from raylab.core.rng import uniform_array
from raylab.estimators.stats import (estimate_until, running_mean, running_mean_update, running_stats,
                                     should_stop, stderr_from_sums, stderr_from_sums_array, stop_mask,
                                     variance_from_sums, variance_from_sums_array)
from raylab.testing.stats import assert_mean_close


def test01_lecture_recurrence():
    p = [3.0, 5.0, 10.0, 2.0]
    c0 = running_mean_update(123.0, p[0], 0)               # C_0 = P_0
    c1 = running_mean_update(c0, p[1], 1)                  # C_1 = C_0/2 + P_1/2
    c2 = running_mean_update(c1, p[2], 2)                  # C_2 = 2/3 C_1 + 1/3 P_2
    c3 = running_mean_update(c2, p[3], 3)                  # C_3 = 3/4 C_2 + 1/4 P_3
    assert (c0, c1) == (3.0, 4.0)
    assert c2 == pytest.approx(6.0) and c3 == pytest.approx(5.0)
    x = uniform_array(2, 100_000, 1)[:, 0] * 10
    assert np.allclose(running_mean(x), np.cumsum(x) / np.arange(1, x.size + 1), rtol=1e-11)


def test02_variance_and_sigma_from_sums():
    x = uniform_array(3, 5000, 1)[:, 0] ** 3
    s1, s2, n = x.sum(), (x * x).sum(), x.size
    assert variance_from_sums(s1, s2, n) == pytest.approx(x.var(ddof=1), rel=1e-10)
    assert stderr_from_sums(s1, s2, n) == pytest.approx(x.std(ddof=1) / np.sqrt(n), rel=1e-10)
    assert variance_from_sums(1.0, 1.0, 1) == np.inf and stderr_from_sums(0.0, 0.0, 0) == np.inf
    assert variance_from_sums(6.0, 12.0, 3) == 0.0        # constant samples, no negative D
    # float64 sums keep D accurate even with a large mean (cancellation ~ mean²/D · 1e-16)
    y = 1e4 + uniform_array(4, 100_000, 1)[:, 0]
    assert variance_from_sums(y.sum(), (y * y).sum(), y.size) == pytest.approx(y.var(ddof=1), rel=1e-4)
    # array versions agree with the scalar kernels
    S1 = np.array([[s1, 0.0], [6.0, 1.0]])
    S2 = np.array([[s2, 0.0], [12.0, 1.0]])
    N = np.array([[n, 0], [3, 1]])
    d = variance_from_sums_array(S1, S2, N)
    assert d[0, 0] == pytest.approx(variance_from_sums(s1, s2, n)) and d[1, 0] == 0.0
    assert np.isinf(d[0, 1]) and np.isinf(d[1, 1])
    assert stderr_from_sums_array(S1, S2, N)[0, 0] == pytest.approx(stderr_from_sums(s1, s2, n))


def test03_running_stats_match_prefix_statistics():
    x = uniform_array(5, 2000, 1)[:, 0]
    mean, sigma = running_stats(x)
    assert np.isinf(sigma[0])
    for k in (2, 10, 1999):
        assert mean[k - 1] == pytest.approx(x[:k].mean(), rel=1e-12)
        assert sigma[k - 1] == pytest.approx(x[:k].std(ddof=1) / np.sqrt(k), rel=1e-9)


def test04_stopping_rule():
    # 100 samples of mean 1, D = 1 -> sigma = 0.1
    s1, s2, n = 100.0, 1.0 * 99 + 100.0, 100
    assert stderr_from_sums(s1, s2, n) == pytest.approx(0.1)
    assert should_stop(s1, s2, n, 0.11, 16, 10 ** 6)
    assert not should_stop(s1, s2, n, 0.09, 16, 10 ** 6)
    assert should_stop(s1, s2, n, 0.09, 16, 100)          # sample cap
    assert not should_stop(s1, s2, n, 0.5, 200, 10 ** 6)  # too few samples yet
    assert should_stop(0.0, 0.0, 20, 0.01, 16, 10 ** 6)   # zero variance after n_min
    m = stop_mask(np.array([100.0, 100.0, 0.0]), np.array([199.0, 199.0, 0.0]), np.array([100, 100, 10]),
                  rel_tol=0.11, n_min=16, n_max=np.inf)
    assert m.tolist() == [True, True, False]
    assert stop_mask(0.0, 1e-6, 100, 0.01, abs_tol=1e-3)   # dark pixel stops on abs_tol


@pytest.mark.statistical
def test05_estimate_until_stops_at_tolerance_or_cap():
    batch = lambda start, k: -np.log1p(-uniform_array(8, k, 1, start=start)[:, 0])   # noqa: E731 Exp(1)
    r = estimate_until(batch, rel_tol=0.02, n_max=10 ** 6, batch=100)
    assert r.reason == "tolerance" and r.sigma < 0.02 * r.mean
    assert 1500 < r.n < 6000                 # ~ (1/0.02)^2 = 2500 for CV 1
    assert np.all(np.diff(r.trace_n) > 0) and r.trace_n[-1] == r.n
    assert r.trace_sigma[-2] >= 0.02 * r.trace_mean[-2]      # it did not stop earlier
    assert_mean_close(r.mean, r.sigma, 1.0, alpha=1e-6, what="stopped mean")
    r = estimate_until(batch, rel_tol=1e-4, n_max=1000, batch=64)
    assert r.reason == "cap" and r.n == 1000
    # results depend on sample indices only, not on the batch size
    a = estimate_until(batch, rel_tol=1e-9, n_max=640, batch=64)
    b = estimate_until(batch, rel_tol=1e-9, n_max=640, batch=128)
    assert a.mean == pytest.approx(b.mean, rel=1e-13)
    with pytest.raises(ValueError, match="rel_tol"):
        estimate_until(batch, rel_tol=0.0, n_max=10)
    with pytest.raises(ValueError, match="returned"):
        estimate_until(lambda s, k: np.zeros(k + 1), rel_tol=0.1, n_max=10)
