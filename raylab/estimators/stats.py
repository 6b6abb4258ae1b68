"""What to accumulate and when to stop (Lecture §9, "Что вычислять и когда остановиться?").

The lecture accumulates per pixel the sum of the colours and the sum of their squares, and
estimates the error of the mean from them:

    D = (Σ X_i² - (Σ X_i)²/n) / (n - 1),      σ = sqrt(D / n),

the sample variance D and the standard error σ of the mean. The mean itself can be kept as a
running average C_0 = P_0, C_n = n/(n+1)·C_{n-1} + 1/(n+1)·P_n. A pixel (or any estimate) is
finished when σ/mean < tol, or at a sample cap.

Numerics: sums are float64. D from the two sums loses about log10(mean²/D) of float64's 16
digits to cancellation (for radiance with relative noise ≥ 1e-4 that leaves > 8 digits);
D is clamped at 0. The stopping rule is applied after at least ``n_min`` samples, because σ
from very few samples is itself unreliable (and is 0 for a run of identical values, e.g. a
pixel that has seen only black so far). Stopping on σ makes the final estimate very slightly
biased (estimates that happen to look precise stop earlier); ``estimate_until`` documents
that, the lecture's "когда остановиться" trade-off.
"""
import math
from typing import NamedTuple

import numpy as np

from raylab._jit import njit


@njit
def running_mean_update(c_prev, p_n, n):
    """The lecture's recurrence C_n = n/(n+1)·C_{n-1} + P_n/(n+1).

    Parameters
    ----------
    c_prev : float
        C_{n-1} (ignored for n = 0, where C_0 = P_0).
    p_n : float
        The new sample P_n.
    n : int
        0-based index of P_n (= number of samples before it).
    """
    if n == 0:
        return p_n
    return n / (n + 1.0) * c_prev + p_n / (n + 1.0)


@njit
def running_mean(values):
    """All running means C_0 … C_{N-1} of ``values`` by the lecture's recurrence."""
    out = np.empty(values.shape[0])
    c = 0.0
    for i in range(values.shape[0]):
        c = running_mean_update(c, values[i], i)
        out[i] = c
    return out


@njit
def variance_from_sums(s1, s2, n):
    """Sample variance D = (s2 - s1²/n)/(n - 1) from the sum ``s1`` and sum of squares ``s2``.

    Returns inf for n < 2 (no estimate yet); clamps cancellation below 0 to 0.
    """
    if n < 2:
        return np.inf
    d = (s2 - s1 * s1 / n) / (n - 1.0)
    return d if d > 0.0 else 0.0


@njit
def stderr_from_sums(s1, s2, n):
    """Standard error of the mean σ = sqrt(D/n) (Lecture §9)."""
    if n < 2:
        return np.inf
    return math.sqrt(variance_from_sums(s1, s2, n) / n)


@njit
def running_stats(values):
    """Running mean C_n and σ_n after each of the samples (float64 sums; σ_0 = inf)."""
    n = values.shape[0]
    mean = np.empty(n)
    sigma = np.empty(n)
    s1 = 0.0
    s2 = 0.0
    c = 0.0
    for i in range(n):
        x = values[i]
        s1 += x
        s2 += x * x
        c = running_mean_update(c, x, i)
        mean[i] = c
        sigma[i] = stderr_from_sums(s1, s2, i + 1)
    return mean, sigma


@njit
def should_stop(s1, s2, n, rel_tol, n_min, n_max):
    """The lecture's stopping rule: stop when σ/|mean| < rel_tol (after n_min samples) or n >= n_max.

    A zero-variance run (σ = 0) counts as converged once n >= n_min.
    """
    if n >= n_max:
        return True
    if n < n_min or n < 2:
        return False
    sigma = stderr_from_sums(s1, s2, n)
    return sigma <= rel_tol * abs(s1 / n)


def variance_from_sums_array(s1, s2, n):
    """``variance_from_sums`` for arrays (e.g. per-pixel (H, W, 3) sums with n broadcastable)."""
    s1 = np.asarray(s1, dtype=np.float64)
    s2 = np.asarray(s2, dtype=np.float64)
    n = np.asarray(n, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        d = (s2 - s1 * s1 / n) / (n - 1.0)
    return np.where(n >= 2, np.maximum(d, 0.0), np.inf)


def stderr_from_sums_array(s1, s2, n):
    """``stderr_from_sums`` for arrays."""
    n = np.asarray(n, dtype=np.float64)
    d = variance_from_sums_array(s1, s2, n)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(n >= 2, np.sqrt(d / n), np.inf)


def stop_mask(s1, s2, n, rel_tol, n_min=16, n_max=None, abs_tol=0.0):
    """Elementwise stopping rule for arrays: σ <= rel_tol·|mean| + abs_tol (after n_min) or n >= n_max.

    ``abs_tol`` lets dark pixels (mean ≈ 0, where a relative criterion never holds) stop.
    """
    s1 = np.asarray(s1, dtype=np.float64)
    n = np.asarray(n, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        mean = np.where(n > 0, s1 / n, 0.0)
    sigma = stderr_from_sums_array(s1, s2, n)
    done = (n >= n_min) & (sigma <= rel_tol * np.abs(mean) + abs_tol)
    if n_max is not None:
        done |= n >= n_max
    return done


class StopResult(NamedTuple):
    mean: float
    sigma: float
    n: int
    reason: str              # "tolerance" or "cap"
    trace_n: np.ndarray      # sample counts at which the rule was checked
    trace_mean: np.ndarray
    trace_sigma: np.ndarray


def estimate_until(batch_fn, rel_tol, n_max, batch=64, n_min=16):
    """Draw batches of samples until σ/|mean| < ``rel_tol`` or ``n_max`` samples (Lecture §9).

    Parameters
    ----------
    batch_fn : callable
        ``batch_fn(start, count) -> array`` of ``count`` i.i.d. samples with indices
        start … start+count-1 (so results do not depend on the batch size).
    rel_tol : float
        Target relative standard error.
    n_max : int
        Sample cap.
    batch : int
        Samples per check.
    n_min : int
        No stopping before this many samples.

    Returns
    -------
    StopResult
        Final mean, σ, n, why it stopped, and the trace of (n, mean, σ) at every check.
        The mean of an estimator stopped on its own σ is biased by a small fraction of σ.
    """
    if not rel_tol > 0.0:
        raise ValueError(f"rel_tol must be > 0, got {rel_tol}")
    if int(n_max) < 2 or int(batch) < 1 or int(n_min) < 2:
        raise ValueError("need n_max >= 2, batch >= 1, n_min >= 2")
    n_max = int(n_max)
    s1 = s2 = 0.0
    n = 0
    tn, tm, ts = [], [], []
    reason = "cap"
    while n < n_max:
        k = min(int(batch), n_max - n)
        x = np.asarray(batch_fn(n, k), dtype=np.float64).ravel()
        if x.size != k:
            raise ValueError(f"batch_fn({n}, {k}) returned {x.size} samples")
        s1 += float(x.sum())
        s2 += float(np.dot(x, x))
        n += k
        tn.append(n)
        tm.append(s1 / n)
        ts.append(stderr_from_sums(s1, s2, n))
        if should_stop(s1, s2, n, rel_tol, n_min, n_max + 1):
            reason = "tolerance"
            break
    return StopResult(s1 / n, stderr_from_sums(s1, s2, n), n, reason, np.array(tn), np.array(tm), np.array(ts))
