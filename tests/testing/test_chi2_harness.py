"""The test harness itself: z-tests, Šidák, uniformity, and ChiSquareTest including the
negative controls it must reject and the bookkeeping of missing samples."""
import math

import numpy as np
import pytest
from scipy import stats

from raylab.core.rng import uniform_array
from raylab.sampling.warp import warp_pdf, warp_sample
from raylab.testing.chi2 import (ChiSquareTest, PlanarDomain, SphericalDomain, assert_chi2,
                                 chi2_test)
from raylab.testing.stats import (assert_mean_close, assert_uniform, loglog_slope, mean_and_se,
                                  rmse, sidak_alpha, uniform_chi2_pvalue, z_test)


def test01_sidak_and_z():
    assert sidak_alpha(0.05, 1) == pytest.approx(0.05)
    assert sidak_alpha(0.01, 10) == pytest.approx(1 - 0.99 ** 0.1, rel=1e-12)
    assert sidak_alpha(1e-12, 3) == pytest.approx(1e-12 / 3, rel=1e-9)    # no cancellation
    with pytest.raises(ValueError):
        sidak_alpha(0.0, 2)
    with pytest.raises(ValueError):
        sidak_alpha(0.1, 0)
    z, p = z_test(1.2, 0.1, 1.0)
    assert z == pytest.approx(2.0) and p == pytest.approx(2 * stats.norm.sf(2.0))


def test02_assert_mean_close_forms():
    x = 1.0 + uniform_array(1, 10000, 1)[:, 0] - 0.5
    m, se = mean_and_se(x)
    assert assert_mean_close(x, None, 1.0) == pytest.approx((m - 1.0) / se)
    assert_mean_close(m, se, 1.0)
    with pytest.raises(AssertionError, match=r"z = \+"):
        assert_mean_close(m + 10 * se, se, 1.0, what="shifted")
    assert assert_mean_close(2.0, 0.0, 2.0) == 0.0          # zero variance, exact
    with pytest.raises(AssertionError, match="zero-variance"):
        assert_mean_close(2.0, 0.0, 2.1)
    with pytest.raises(AssertionError, match="not finite"):
        assert_mean_close(np.nan, 1.0, 2.0)
    with pytest.raises(ValueError, match="either samples"):
        assert_mean_close(x, 0.1, 1.0)


def test03_uniformity_and_slopes():
    u = uniform_array(2, 100_000, 2)
    assert uniform_chi2_pvalue(u[:, 0], 100) > 1e-6
    assert_uniform(u, bins=20)
    with pytest.raises(AssertionError, match="not uniform"):
        assert_uniform(u[:, 0] ** 1.05, bins=100)
    with pytest.raises(AssertionError, match="outside"):
        assert_uniform(np.array([0.5, 1.0]), bins=1)
    n = np.array([10, 100, 1000])
    assert loglog_slope(n, 3.0 * n ** -0.5) == pytest.approx(-0.5)
    assert rmse([1.0, 3.0], 2.0) == 1.0


# ---------------------------------------------------------------- ChiSquareTest

def _cos():
    return lambda u: warp_sample("cosine_hemisphere", u)


def test04_passes_and_reports():
    t = ChiSquareTest(SphericalDomain(), _cos(), lambda w: warp_pdf("cosine_hemisphere", w),
                      sample_count=200_000, res=16)
    assert t.run(alpha=1e-5, test_count=3), t.message
    r = t.result
    assert r.passed and r.alpha == pytest.approx(sidak_alpha(1e-5, 3))
    assert r.dof > 100 and abs(r.pdf_integral - 1.0) < 1e-4 and r.n_missing == 0
    assert t.histogram.shape == (16, 32) and t.histogram.sum() == 200_000
    assert t.expected.sum() == pytest.approx(200_000, rel=1e-4)
    assert "passed" in t.message and "worst cells" in t.message


def test05_negative_control_cosine_scored_as_uniform():
    """Cosine samples with the uniform-hemisphere pdf must fail (the issue's negative test)."""
    r = chi2_test(SphericalDomain(), _cos(), lambda w: warp_pdf("uniform_hemisphere", w),
                  sample_count=100_000, res=16)
    assert not r.passed and r.p_value < 1e-100
    assert "FAILED" in r.message and "cos θ in [" in r.message
    with pytest.raises(AssertionError, match="FAILED"):
        assert_chi2(SphericalDomain(), _cos(), lambda w: warp_pdf("uniform_hemisphere", w),
                    sample_count=100_000, res=16)


def test06_negative_control_wrong_phong_normalisation():
    e = 20.0
    sample = lambda u: warp_sample("phong_lobe", u, e=e)                       # noqa: E731
    for factor, what in (((e + 2) / (e + 1), "integrates to"), (e / (e + 1), "missing samples")):
        r = chi2_test(SphericalDomain(), sample, lambda w: factor * warp_pdf("phong_lobe", w, e=e),
                      sample_count=100_000, res=16)
        assert not r.passed and what in r.message, r.message


def test07_samples_where_the_pdf_is_zero_fail():
    # uniform sphere samples scored with a hemisphere pdf (normalised to 1 on z > 0)
    r = chi2_test(SphericalDomain(), lambda u: warp_sample("uniform_sphere", u),
                  lambda w: warp_pdf("uniform_hemisphere", w), sample_count=50_000, res=8)
    assert not r.passed and "where the pdf is 0" in r.message


def test08_missing_samples_bookkeeping():
    # a sampler that fails 10 % of the time (NaN rows) with a pdf integrating to 0.9 passes ...
    def lossy(u):   # the third uniform decides failure, independently of the direction
        w = warp_sample("cosine_hemisphere", u[:, :2])
        w[u[:, 2] < 0.1] = np.nan
        return w

    pdf = lambda w: 0.9 * warp_pdf("cosine_hemisphere", w)                     # noqa: E731
    r = chi2_test(SphericalDomain(), lossy, pdf, sample_dim=3, sample_count=200_000, res=16)
    assert r.passed, r.message
    assert r.n_missing == pytest.approx(20_000, rel=0.05) and r.pdf_integral == pytest.approx(0.9, rel=1e-4)
    # ... but losing samples while claiming a full pdf fails
    r = chi2_test(SphericalDomain(), lossy, lambda w: warp_pdf("cosine_hemisphere", w),
                  sample_dim=3, sample_count=200_000, res=16)
    assert not r.passed and "missing samples" in r.message
    # and claiming a loss that does not happen fails as well
    r = chi2_test(SphericalDomain(), _cos(), pdf, sample_count=200_000, res=16)
    assert not r.passed


def test09_planar_domain_and_pooling():
    # a peaked area density on [-1,1]^2: many cells with tiny expectations get pooled
    def sample(u):
        x, y = warp_sample("uniform_disk_concentric", u).T
        return np.column_stack([0.3 * x, 0.3 * y])

    pdf = lambda p: np.where(np.hypot(p[:, 0], p[:, 1]) <= 0.3, 1 / (math.pi * 0.09), 0.0)  # noqa: E731
    t = ChiSquareTest(PlanarDomain(), sample, pdf, sample_count=100_000, res=30)
    assert t.run(), t.message
    assert t.result.pooled_in > 0 and t.result.pooled_out > 0
    assert abs(t.pdf_integral - 1.0) < 1e-3        # the circular edge is integrated accurately
    with pytest.raises(ValueError, match="bounds"):
        PlanarDomain(((1, 0), (0, 1)))


def test10_input_errors():
    with pytest.raises(ValueError, match="sample_count"):
        ChiSquareTest(SphericalDomain(), _cos(), lambda w: w[:, 2], sample_count=10)
    t = ChiSquareTest(SphericalDomain(), lambda u: u, lambda w: w[:, 2], sample_count=1000)
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        t.run()
    t = ChiSquareTest(SphericalDomain(), lambda u: 2.0 * warp_sample("uniform_sphere", u),
                      lambda w: np.full(len(w), 0.25 / np.pi), sample_count=1000)
    with pytest.raises(AssertionError, match="non-unit"):
        t.run()
    t = ChiSquareTest(SphericalDomain(), _cos(), lambda w: -np.ones(len(w)), sample_count=1000)
    with pytest.raises(AssertionError, match="pdf_func returned"):
        t.run()


@pytest.mark.statistical
@pytest.mark.slow
def test11_p_values_of_a_correct_sampler_are_uniform():
    """Calibration: quadrature errors must not bias the statistic (discontinuous pdf)."""
    kw = dict(e=3.0, direction=(0.95, 0.0, 0.3122), normal=(0.0, 0.0, 1.0))
    ps = []
    for seed in range(12):
        r = chi2_test(SphericalDomain(), lambda u: warp_sample("phong_lobe_lecture", u, **kw),
                      lambda w: warp_pdf("phong_lobe_lecture", w, **kw), sample_count=200_000,
                      res=16, seed=100 + seed)
        ps.append(r.p_value)
    assert stats.kstest(ps, "uniform").pvalue > 1e-6, sorted(ps)


def test12_save_plot(tmp_path):
    t = ChiSquareTest(SphericalDomain(), _cos(), lambda w: warp_pdf("cosine_hemisphere", w),
                      sample_count=10_000, res=8)
    t.save_plot(tmp_path / "chi2.png")
    assert (tmp_path / "chi2.png").stat().st_size > 1000


def test13_image_mean_se_counts_a_pixels_channels_once():
    # 400 "renders" of 200 pixels × 3 channels from 16 samples each; a sample's channels are one
    # path's (grey: equal), so the image mean's spread over renders is √3 × the se that treats
    # channels as independent, and equal to the se of image_mean_and_se
    from raylab.testing.stats import image_mean_and_se
    rng = np.random.default_rng(7)
    x = rng.exponential(1.0, size=(400, 200, 16))               # heavy enough, not pathological
    samples = np.repeat(x[..., None], 3, axis=-1) * np.array([1.0, 0.8, 0.6])
    img = samples.mean(axis=2)
    se = samples.std(axis=2, ddof=1) / 4.0
    means, ses = zip(*(image_mean_and_se(img[k], se[k]) for k in range(400)))
    spread = np.std(means, ddof=1)
    naive = np.mean([math.sqrt(np.sum(s ** 2)) / s.size for s in se])
    # the spread of a 400-run standard deviation is ±3.5 % (1σ); 15 % bounds are 4σ
    assert abs(spread / np.mean(ses) - 1.0) < 0.15
    assert abs(spread / naive - (1 + .8 + .6) / math.sqrt(1 + .64 + .36)) < 0.25    # 1.70, not 1
    m, s = image_mean_and_se(np.ones(5), np.zeros(5))           # one channel, exact
    assert m == 1.0 and s == 0.0
    with pytest.raises(ValueError, match="shapes differ"):
        image_mean_and_se(np.ones((2, 3)), np.ones((2, 2)))
