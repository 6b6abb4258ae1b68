"""MIS heuristics: closed forms, weights sum to one, and an unbiased two-strategy estimator."""
import math

import numpy as np
import pytest

from raylab.core.rng import uniform_array
from raylab.sampling.mis import balance_heuristic, mis_weight, mis_weights, power_heuristic
from raylab.testing.stats import assert_mean_close, sidak_alpha

ALPHA = sidak_alpha(1e-6, 5)


def test01_closed_forms():
    assert power_heuristic(1, 2.0, 1, 1.0) == pytest.approx(0.8)        # 4 / (4 + 1)
    assert balance_heuristic(1, 2.0, 1, 1.0) == pytest.approx(2 / 3)
    assert power_heuristic(2, 1.0, 1, 1.0) == pytest.approx(0.8)        # counts multiply pdfs
    assert mis_weight(1, 3.0, 1, 1.0, 3.0) == pytest.approx(27 / 28)
    # the lecture's pair: p_i = cos/pi (BSDF) against p_e (light), beta = 2
    pi_, pe = 0.5 / math.pi, 0.2
    assert power_heuristic(1, pe, 1, pi_) == pytest.approx(pe ** 2 / (pe ** 2 + pi_ ** 2))


def test02_edge_cases():
    for h in (balance_heuristic, power_heuristic):
        assert h(1, 0.0, 1, 0.0) == 0.0                  # neither strategy can make the sample
        assert h(1, math.inf, 1, 5.0) == 1.0              # delta strategy
        assert h(1, 5.0, 1, math.inf) == 0.0
        assert h(1, 1e300, 1, 5e299) == pytest.approx(h(1, 2.0, 1, 1.0))   # no overflow
        assert h(1, 1e-300, 1, 2e-300) == pytest.approx(h(1, 1.0, 1, 2.0))  # no underflow
        assert h(1, 0.0, 1, 3.0) == 0.0 and h(1, 3.0, 1, 0.0) == 1.0


def test03_weights_sum_to_one():
    u = uniform_array(1, 2000, 4)
    pf = np.exp(20 * u[:, 0] - 10)
    pg = np.exp(20 * u[:, 1] - 10)
    nf = 1 + np.floor(4 * u[:, 2])
    ng = 1 + np.floor(4 * u[:, 3])
    for beta, h in ((1.0, balance_heuristic), (2.0, power_heuristic)):
        w1 = np.array([h(a, b, c, d) for a, b, c, d in zip(nf, pf, ng, pg)])
        w2 = np.array([h(c, d, a, b) for a, b, c, d in zip(nf, pf, ng, pg)])
        assert np.max(np.abs(w1 + w2 - 1.0)) < 1e-14
        assert np.allclose(w1, mis_weights(pf, pg, nf, ng, beta), rtol=1e-14, atol=1e-15)
        assert np.allclose([mis_weight(a, b, c, d, beta) for a, b, c, d in zip(nf, pf, ng, pg)], w1)
    w = mis_weights([0.0, np.inf, 1.0], [0.0, 1.0, np.inf])
    assert w.tolist() == [0.0, 1.0, 0.0]


def _mis_terms(weight_fn, n, seed):
    """∫_0^1 h with h(x) = x^3 + 0.2 (exact 0.45): strategy f ~ 4x^3 (x = u^(1/4)), g uniform.

    Returns the two weighted terms w_f h/p_f (at x ~ f) and w_g h/p_g (at x ~ g) of the
    one-sample-per-strategy MIS estimator.
    """
    u = uniform_array(seed, n, 2)
    xf = u[:, 0] ** 0.25
    xg = u[:, 1]
    h = lambda x: x ** 3 + 0.2                                    # noqa: E731
    pf = lambda x: 4 * x ** 3                                     # noqa: E731
    pg = lambda x: np.ones_like(x)                                # noqa: E731
    return (weight_fn(pf(xf), pg(xf)) * h(xf) / pf(xf),
            weight_fn(pg(xg), pf(xg)) * h(xg) / pg(xg))


@pytest.mark.statistical
@pytest.mark.parametrize("beta", [1.0, 2.0, 3.0])
def test04_mis_estimator_is_unbiased(beta):
    tf, tg = _mis_terms(lambda a, b: mis_weights(a, b, 1, 1, beta), 400_000, seed=int(beta))
    assert_mean_close(tf + tg, None, 0.45, alpha=ALPHA, what=f"MIS beta={beta}")


@pytest.mark.statistical
def test05_weights_that_do_not_sum_to_one_are_biased():
    # balance weight for f but weight 1 for g: the weights sum to more than 1 -> biased
    tf, _ = _mis_terms(lambda a, b: mis_weights(a, b, 1, 1, 1.0), 400_000, seed=9)
    _, tg_full = _mis_terms(lambda a, b: np.ones_like(a), 400_000, seed=9)
    with pytest.raises(AssertionError, match="MIS wrong"):
        assert_mean_close(tf + tg_full, None, 0.45, alpha=ALPHA, what="MIS wrong")
