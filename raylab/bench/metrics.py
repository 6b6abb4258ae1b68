"""Error metrics against a reference image (DESIGN.md "Error against a reference").

All functions take H×W×3 linear RGB arrays and return Python floats.
"""
import numpy as np

REL_EPS = 0.01
"""The 0.01 in relMSE = mean((x − ref)² / (ref² + 0.01)): keeps black pixels from dominating."""


def _check(x, ref):
    x = np.asarray(x, dtype=np.float64)
    ref = np.asarray(ref, dtype=np.float64)
    if x.shape != ref.shape:
        raise ValueError(f"image shape {x.shape} does not match reference shape {ref.shape}")
    return x, ref


def rmse(x, ref):
    """Root mean squared error over pixels and channels."""
    x, ref = _check(x, ref)
    return float(np.sqrt(np.mean((x - ref) ** 2)))


def relmse(x, ref):
    """Relative MSE, mean((x − ref)² / (ref² + 0.01)) over pixels and channels."""
    x, ref = _check(x, ref)
    return float(np.mean((x - ref) ** 2 / (ref ** 2 + REL_EPS)))


def relmse_floor(ref, ref_se):
    """The relMSE a perfect image would show against a noisy reference: mean(se² / (ref² + 0.01))."""
    ref, ref_se = _check(ref, ref_se)
    return float(np.mean(ref_se ** 2 / (ref ** 2 + REL_EPS)))


def expected_relmse(ref, ref_se, ref_spp, spp):
    """E[relMSE] at ``spp`` samples per pixel for an estimator with the reference's per-sample
    variance: mean((se²·N_ref/n + se²) / (ref² + 0.01)) (shared/refs/README.md)."""
    ref, ref_se = _check(ref, ref_se)
    return float(np.mean((ref_se ** 2 * ref_spp / spp + ref_se ** 2) / (ref ** 2 + REL_EPS)))


def chi2_per_pixel(x, x_se, ref, ref_se):
    """Mean of (x − ref)² / (se_x² + se_ref²) over pixels with a positive denominator.

    About 1 for an unbiased render whose standard-error image is right; well above 1 shows a
    bias (or an underestimated error)."""
    x, ref = _check(x, ref)
    var = np.asarray(x_se, np.float64) ** 2 + np.asarray(ref_se, np.float64) ** 2
    ok = var > 0
    if not ok.any():
        return float("nan")
    return float(np.mean((x - ref)[ok] ** 2 / var[ok]))


def mse_over_variance(x, x_se, ref, ref_se):
    """relMSE divided by the relMSE the two standard-error images predict:
    mean((x − ref)² / (ref² + 0.01)) / mean((se_x² + se_ref²) / (ref² + 0.01)).

    About 1 for an unbiased render with a correct standard-error image; a bias adds error that
    the variance does not predict and shows as a ratio well above 1. Unlike the per-pixel mean of
    ``chi2_per_pixel`` it stays stable at a few samples per pixel, where single pixels' sample
    variances are often 0, and the relMSE weights keep a few bright pixels from dominating."""
    x, ref = _check(x, ref)
    w = 1.0 / (ref ** 2 + REL_EPS)
    var = np.mean((np.asarray(x_se, np.float64) ** 2 + np.asarray(ref_se, np.float64) ** 2) * w)
    return float(np.mean((x - ref) ** 2 * w) / var) if var > 0 else float("nan")


def mean_rel_se(x, x_se):
    """Mean relative standard error σ/mean over pixels whose mean is positive (the stopping rule's measure)."""
    x = np.asarray(x, np.float64).mean(axis=-1)
    se = np.asarray(x_se, np.float64).mean(axis=-1)
    ok = x > 0
    return float(np.mean(se[ok] / x[ok])) if ok.any() else float("nan")


def efficiency(relmse_value, seconds):
    """Figure of merit 1 / (relMSE × time): higher is better; constant for an unbiased method
    as the budget grows, because relMSE ∝ 1/time."""
    return float(1.0 / (relmse_value * seconds)) if relmse_value > 0 and seconds > 0 else float("inf")


def block_mean(img, k):
    """k×k block mean: a W/k × H/k box-filtered render equals the block mean of the full one."""
    img = np.asarray(img, np.float64)
    h, w = img.shape[:2]
    if h % k or w % k:
        raise ValueError(f"image {w}x{h} is not divisible into {k}x{k} blocks")
    return img.reshape(h // k, k, w // k, k, -1).mean(axis=(1, 3))


def block_se(se, k):
    """Standard error of ``block_mean``: sqrt(Σ se²) / k² over each block."""
    se = np.asarray(se, np.float64)
    h, w = se.shape[:2]
    return np.sqrt((se ** 2).reshape(h // k, k, w // k, k, -1).sum(axis=(1, 3))) / k ** 2
