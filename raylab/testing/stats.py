"""Small statistical assertions shared by raylab's tests (and usable on your own estimators).

Every helper states its false-failure probability: the probability that a *correct*
sampler/estimator fails it for a random seed. Tests fix their seeds, so a given test passes or
fails deterministically; the probability says how unlucky a seed would have to be. raylab's
tests use ``DEFAULT_ALPHA`` = 1e-6 per assertion (Šidák-corrected with ``sidak_alpha`` when a
file makes several), while a wrong pdf or a biased estimator fails by many standard errors.
"""
import math

import numpy as np
from scipy import stats as _st

DEFAULT_ALPHA = 1e-6
"""Default per-assertion false-failure probability."""


def sidak_alpha(alpha, n_tests):
    """Per-test significance so that ``n_tests`` independent tests fail together with prob. ``alpha``.

    Šidák correction 1 - (1 - alpha)^(1/n), computed without cancellation.

    Parameters
    ----------
    alpha : float in (0, 1)
    n_tests : int >= 1
    """
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha}")
    if int(n_tests) != n_tests or n_tests < 1:
        raise ValueError(f"n_tests must be a positive integer, got {n_tests}")
    return -math.expm1(math.log1p(-alpha) / n_tests)


def mean_and_se(samples):
    """(mean, standard error) of i.i.d. samples in float64: se = std(ddof=1)/sqrt(n)."""
    x = np.asarray(samples, dtype=np.float64).ravel()
    if x.size < 2:
        raise ValueError(f"need at least 2 samples for a standard error, got {x.size}")
    return float(x.mean()), float(x.std(ddof=1) / math.sqrt(x.size))


def image_mean_and_se(image, stderr):
    """(mean, standard error) of a rendered image's mean over its pixels and channels.

    The pixels of a render are independent estimates, but the channels of one pixel are not:
    one path gives all three, so for a grey scene they are the same number. Summing the
    channels' variances as if independent makes the standard error up to √3 too small
    (measured: the image mean of a grey box varied 1.6–1.9× more over seeds than that se
    said). This treats a pixel's channels as fully correlated — the pixel's se is the mean of
    its channels' — which is exact for grey and an upper bound otherwise (Cauchy–Schwarz).

    Parameters
    ----------
    image, stderr : (H, W, C) or (N, C) arrays, or (N,) for one channel
    """
    img = np.asarray(image, dtype=np.float64)
    se = np.asarray(stderr, dtype=np.float64)
    if img.shape != se.shape:
        raise ValueError(f"image and stderr shapes differ: {img.shape} vs {se.shape}")
    if img.ndim == 1:
        img, se = img[:, None], se[:, None]
    se_px = se.reshape(-1, img.shape[-1]).mean(axis=1)
    return float(img.mean()), float(np.sqrt(np.sum(se_px ** 2)) / se_px.size)


def z_test(mean, se, expected):
    """z = (mean - expected)/se and its two-sided normal p-value."""
    if not se > 0.0:
        raise ValueError(f"standard error must be > 0, got {se}")
    z = (mean - expected) / se
    return z, float(2.0 * _st.norm.sf(abs(z)))


def assert_mean_close(samples_or_mean, se=None, expected=0.0, alpha=DEFAULT_ALPHA, what="mean"):
    """Assert that an estimate agrees with a known value within its own standard error.

    Two-sided z-test. False-failure probability: ``alpha`` for an unbiased estimator whose
    mean is close to normal (central limit theorem; with heavy-tailed samples use more
    samples or a larger batch mean).

    Parameters
    ----------
    samples_or_mean : array_like or float
        Either i.i.d. samples of the estimator (then ``se`` must be None and is computed with
        ``mean_and_se``), or a mean together with its standard error ``se``.
    se : float or None
    expected : float
        The exact value.
    alpha : float
        Significance (false-failure probability).
    what : str
        Name used in the failure message.

    Returns
    -------
    float
        The z-score.

    Raises
    ------
    AssertionError
        With mean, se, expected, z and p in the message.
    """
    if se is None:
        mean, se = mean_and_se(samples_or_mean)
    else:
        if np.ndim(samples_or_mean) != 0:
            raise ValueError("pass either samples (se=None) or a scalar mean with its se")
        mean = float(samples_or_mean)
        se = float(se)
    if not math.isfinite(mean):
        raise AssertionError(f"{what}: estimate is not finite ({mean})")
    if se == 0.0:
        if abs(mean - expected) <= 1e-12 * max(1.0, abs(expected)):
            return 0.0
        raise AssertionError(f"{what}: zero-variance estimate {mean!r} != expected {expected!r}")
    z, p = z_test(mean, se, expected)
    if p < alpha:
        raise AssertionError(f"{what}: {mean:.8g} ± {se:.3g} (1 se) vs expected {expected:.8g}: "
                             f"z = {z:+.2f}, two-sided p = {p:.3g} < alpha = {alpha:.3g}")
    return z


def uniform_chi2_pvalue(u, bins=64):
    """Chi-square p-value that the rows of ``u`` (shape (N,) or (N, d), d <= 3) are uniform on [0, 1)^d.

    ``bins`` per axis; the expected count per cell is N / bins^d (keep it >= 5).
    """
    u = np.asarray(u, dtype=np.float64)
    if u.ndim == 1:
        u = u[:, None]
    if u.ndim != 2 or u.shape[1] > 3:
        raise ValueError(f"u must have shape (N,) or (N, d) with d <= 3, got {u.shape}")
    if np.any(~(u >= 0.0)) or np.any(~(u < 1.0)):
        raise AssertionError("values outside [0, 1) (or NaN) in a uniformity test")
    n, d = u.shape
    idx = np.minimum((u * bins).astype(np.int64), bins - 1)
    flat = np.zeros(n, dtype=np.int64)
    for j in range(d):
        flat = flat * bins + idx[:, j]
    counts = np.bincount(flat, minlength=bins ** d)
    expected = n / bins ** d
    if expected < 5.0:
        raise ValueError(f"expected count per cell {expected:.2f} < 5: use fewer bins or more samples")
    stat = float(((counts - expected) ** 2).sum() / expected)
    return float(_st.chi2.sf(stat, bins ** d - 1))


def assert_uniform(u, bins=64, alpha=DEFAULT_ALPHA, what="samples"):
    """Assert ``uniform_chi2_pvalue(u, bins) >= alpha`` (false-failure probability ``alpha``)."""
    p = uniform_chi2_pvalue(u, bins)
    if p < alpha:
        raise AssertionError(f"{what} are not uniform: chi-square p = {p:.3g} < alpha = {alpha:.3g}")
    return p


def loglog_slope(n, err):
    """Least-squares slope of log(err) against log(n) (the convergence order, e.g. -0.5 for MC)."""
    n = np.asarray(n, dtype=np.float64)
    err = np.asarray(err, dtype=np.float64)
    if n.shape != err.shape or n.size < 2 or np.any(n <= 0) or np.any(err <= 0):
        raise ValueError("need >= 2 positive (n, err) pairs of equal shape")
    return float(np.polyfit(np.log(n), np.log(err), 1)[0])


def rmse(estimates, exact, axis=None):
    """Root-mean-square error sqrt(mean((estimates - exact)²))."""
    d = np.asarray(estimates, dtype=np.float64) - exact
    return np.sqrt(np.mean(d * d, axis=axis))
