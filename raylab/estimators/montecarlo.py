"""Monte Carlo integral estimators (Lecture §7, "Метод Монте-Карло", "Выборка по значимости").

The lecture's estimator: u uniform on [a, b], φ(x) = 1/(b-a),

    ∫_a^b f(x) dx = (b - a)·E f(u) ≈ (b - a)/N · Σ f(u_i),

and with importance sampling (x_i drawn from a pdf p that is > 0 wherever f ≠ 0)

    ∫ f(x) dx = E[f(x)/p(x)] ≈ 1/N · Σ f(x_i)/p(x_i),

whose variance vanishes as p approaches |f|/∫|f|. Both are unbiased; their standard error is
σ = sqrt(D/N) from the sums of the samples and their squares (Lecture §9, ``raylab.estimators.stats``).

The kernels reduce arrays of already evaluated f (and p) values, so any integrand works
without passing Python functions into Numba. ``integrate_uniform`` / ``integrate_importance``
are the Python entry points: they draw the sample points with a ``raylab.sampling`` sampler
(independent, stratified, Halton or Sobol), evaluate a vectorised NumPy integrand and reduce.
With a QMC sampler the N points of one stream are not independent, so σ from one stream is
meaningless; pass ``streams`` > 1 to get independent randomisations (randomised QMC) and an
honest standard error from their spread.
"""
import math
from typing import NamedTuple

import numpy as np

from raylab._jit import njit
from raylab.core.rng import _check_int
from raylab.estimators.stats import stderr_from_sums
from raylab.sampling.sampler import make_sampler, sample_points


@njit
def mean_and_stderr(values):
    """(mean, σ = sqrt(D/N)) of an array, from float64 sums and sums of squares (Lecture §9)."""
    s1 = 0.0
    s2 = 0.0
    n = values.shape[0]
    for i in range(n):
        x = values[i]
        s1 += x
        s2 += x * x
    if n == 0:
        return np.nan, np.inf
    return s1 / n, stderr_from_sums(s1, s2, n)


@njit
def mc_uniform(fx, volume):
    """Uniform-sampling estimate (b-a)/N·Σ f(u_i) and its standard error (Lecture §7).

    Parameters
    ----------
    fx : float64 array
        f at N points uniform on the domain.
    volume : float
        Measure of the domain: b - a in 1D, the box volume in general.

    Returns
    -------
    (estimate, stderr)
    """
    m, se = mean_and_stderr(fx)
    return volume * m, volume * se


@njit
def mc_importance(fx, px):
    """Importance-sampling estimate 1/N·Σ f(x_i)/p(x_i) and its standard error (Lecture §7).

    Samples with p = 0 contribute 0 (they cannot be drawn; f must vanish there for the
    estimator to be unbiased -- ``integrate_importance`` checks it).
    """
    n = fx.shape[0]
    s1 = 0.0
    s2 = 0.0
    for i in range(n):
        v = fx[i] / px[i] if px[i] > 0.0 else 0.0
        s1 += v
        s2 += v * v
    if n == 0:
        return np.nan, np.inf
    return s1 / n, stderr_from_sums(s1, s2, n)


class MCEstimate(NamedTuple):
    value: float
    stderr: float
    n: int            # integrand evaluations in total
    streams: int


def _points(sampler, seed, n, ndim, streams, stream0):
    smp = make_sampler(sampler, seed, spp=n)
    return [sample_points(smp, n, ndim, stream=stream0 + s) for s in range(streams)]


def _combine(per_stream, n, streams):
    if streams == 1:
        v, se = per_stream[0]
        return MCEstimate(float(v), float(se), n, 1)
    vals = np.array([v for v, _ in per_stream])
    m, se = mean_and_stderr(vals)
    return MCEstimate(float(m), float(se), n * streams, streams)


def integrate_uniform(f, lo, hi, n, sampler="independent", seed=0, streams=1, stream0=0):
    """∫ f over the box [lo, hi] by the lecture's uniform estimator.

    Parameters
    ----------
    f : callable
        Vectorised integrand: an (n,) array of x in 1D (scalar lo/hi), else (n, d) -> (n,).
    lo, hi : float or sequence of float
        Box corners.
    n : int
        Points per stream.
    sampler : str
        ``raylab.sampling`` sampler name (stratified uses spp = n).
    seed : int
    streams : int
        Independent randomisations; > 1 gives the standard error from their spread.
    stream0 : int
        First stream id.

    Returns
    -------
    MCEstimate(value, stderr, n, streams)
    """
    n = _check_int("n", n, 1)
    streams = _check_int("streams", streams, 1)
    lo_a = np.atleast_1d(np.asarray(lo, dtype=np.float64))
    hi_a = np.atleast_1d(np.asarray(hi, dtype=np.float64))
    if lo_a.shape != hi_a.shape or lo_a.ndim != 1 or not np.all(hi_a > lo_a):
        raise ValueError(f"need lo < hi of equal length, got lo={lo!r}, hi={hi!r}")
    d = lo_a.size
    volume = float(np.prod(hi_a - lo_a))
    res = []
    for u in _points(sampler, seed, n, d, streams, stream0):
        x = lo_a + u * (hi_a - lo_a)
        fx = np.asarray(f(x[:, 0] if np.ndim(lo) == 0 else x), dtype=np.float64).reshape(-1)
        if fx.size != n:
            raise ValueError(f"integrand returned {fx.size} values for {n} points")
        res.append(mc_uniform(fx, volume))
    return _combine(res, n, streams)


def integrate_importance(f, sample, pdf, n, sample_dim=1, sampler="independent", seed=0, streams=1,
                         stream0=0):
    """∫ f by importance sampling: x = sample(u), estimate 1/N·Σ f(x)/pdf(x).

    Parameters
    ----------
    f : callable
        Vectorised integrand on the points ``sample`` returns.
    sample : callable
        (n, sample_dim) uniforms -> points x (any array shape with n rows).
    pdf : callable
        Points -> (n,) densities of ``sample`` (same measure as the integral).
    n, sampler, seed, streams, stream0
        As in ``integrate_uniform``.
    sample_dim : int
        Uniform numbers per point.

    Returns
    -------
    MCEstimate

    Raises
    ------
    ValueError
        If a sampled point has pdf <= 0 but f ≠ 0 (the pdf does not cover the integrand).
    """
    n = _check_int("n", n, 1)
    streams = _check_int("streams", streams, 1)
    sample_dim = _check_int("sample_dim", sample_dim, 1)
    res = []
    for u in _points(sampler, seed, n, sample_dim, streams, stream0):
        x = sample(u[:, 0] if sample_dim == 1 else u)
        fx = np.asarray(f(x), dtype=np.float64).reshape(-1)
        px = np.asarray(pdf(x), dtype=np.float64).reshape(-1)
        if fx.size != n or px.size != n:
            raise ValueError(f"integrand/pdf returned {fx.size}/{px.size} values for {n} points")
        bad = ~(px > 0.0) & (fx != 0.0)
        if np.any(bad):
            raise ValueError(f"pdf is <= 0 at {int(bad.sum())} sampled points where f != 0: "
                             "importance sampling needs p > 0 wherever f != 0")
        res.append(mc_importance(fx, px))
    return _combine(res, n, streams)


def rmse_vs_n(estimate, exact, ns, streams):
    """RMSE over ``streams`` independent runs of ``estimate(n, stream)`` for each n in ``ns``.

    ``estimate(n, stream) -> float``; returns an array of RMSEs (used for error-vs-N plots
    and slope tests, Lecture §7).
    """
    out = np.empty(len(ns))
    for i, n in enumerate(ns):
        e = np.array([estimate(int(n), s) for s in range(int(streams))]) - exact
        out[i] = math.sqrt(float(np.mean(e * e)))
    return out
