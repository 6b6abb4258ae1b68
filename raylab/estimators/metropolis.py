"""Metropolis–Hastings on any target: the acceptance probability and the chain loop (lecture §13).

The slide's algorithm, for a target f ≥ 0 known up to a constant and a mutation kernel that
proposes ȳ from x̄ with transition density T(ȳ|x̄)::

    x̄ ← INITIALPATH()
    for i ← 1 to N
        ȳ ← MUTATE(x̄)
        a ← ACCEPTPROB(ȳ|x̄)            a(ȳ|x̄) = min{1, f(ȳ)T(x̄|ȳ) / (f(x̄)T(ȳ|x̄))}
        if RANDOM() < a then x̄ ← ȳ
        RECORDSAMPLE(image, x̄)

The accepted states are distributed (after the start-up transient) with density f/∫f: the
acceptance makes the chain satisfy detailed balance f(x̄)T(ȳ|x̄)a(ȳ|x̄) = f(ȳ)T(x̄|ȳ)a(x̄|ȳ).
With a symmetric kernel, T(ȳ|x̄) = T(x̄|ȳ) (the slide's K(ȳ|x̄) = K(x̄|ȳ)), the ratio is just
f(ȳ)/f(x̄); with an asymmetric one, leaving T out samples f·T instead (the tests show it).

Here the pieces are small functions usable on any target, not only on paths:

* :func:`acceptance` — ACCEPTPROB, a Numba ufunc: it works on scalars inside jitted kernels
  (``raylab.integrators.mlt`` calls it per mutation) and on NumPy arrays of chains;
* :func:`metropolis_hastings` — the loop above for a batch of independent chains at once, each a
  row of ``x``, with the target, the mutation and RECORDSAMPLE passed in as Python callables
  (vectorised over the chains, so a million steps take a fraction of a second);
* ``expected_values=True`` — Veach's expected-value recording (1997, §11.5): instead of the
  state after the accept/reject decision, record both the proposal with weight a and the
  current state with weight 1 − a. Its expectation given x̄ is the same, and the variance is
  lower (the coin flip is averaged out), most where a is small;
* :func:`pss_mutation_batch` — Kelemen's primary-sample-space mutation (large step with
  probability ``p_large``, otherwise the exponential small step of ``raylab.sampling.pss``) for
  a batch of chains, symmetric (T cancels).

Start-up bias: a chain started at an arbitrary x̄₀ is not yet distributed as f. Either let it
run before recording (burn-in; the tests do that), or start it from a state resampled from
independent samples in proportion to f and weight the estimate by their mean
(``raylab.integrators.mlt``: that removes the bias exactly).

References
----------
.. [1] N. Metropolis et al., "Equation of state calculations by fast computing machines",
   J. Chem. Phys. 21, 1953; W. K. Hastings, Biometrika 57, 1970.
.. [2] E. Veach, PhD thesis, Stanford, 1997, ch. 11 (§11.2 detailed balance and acceptance,
   §11.5 expected values).
.. [3] C. Kelemen, L. Szirmay-Kalos, G. Antal, F. Csonka, "A simple and robust mutation strategy
   for the Metropolis light transport algorithm", Computer Graphics Forum 21(3), 2002.
"""
from typing import NamedTuple

import numba
import numpy as np

import raylab._jit  # noqa: F401  (sets Numba's cache folder before the ufunc is compiled)
from raylab._jit import njit
from raylab.core.rng import uniform01
from raylab.sampling.pss import S1, S2, large_step, small_step


@numba.vectorize(["float64(float64, float64, float64, float64)"], cache=True)
def acceptance(f_x, f_y, t_y_given_x, t_x_given_y):
    """ACCEPTPROB: a(ȳ|x̄) = min{1, f(ȳ)·T(x̄|ȳ) / (f(x̄)·T(ȳ|x̄))}.

    Parameters
    ----------
    f_x, f_y : float or array
        Target at the current state x̄ and at the proposal ȳ (≥ 0, unnormalised).
    t_y_given_x : float or array
        T(ȳ|x̄), the density of proposing ȳ from x̄.
    t_x_given_y : float or array
        T(x̄|ȳ), the density of the reverse proposal.

    Returns
    -------
    float or array in [0, 1]

    Notes
    -----
    Lecture §13; Veach 1997 eq. 11.5. A state with f(x̄)·T(ȳ|x̄) = 0 (a chain started where the
    target vanishes) accepts any proposal the reverse move can reach (a = 1 if
    f(ȳ)·T(x̄|ȳ) > 0) and stays put otherwise (a = 0); a proposal with f(ȳ) = 0 is never
    accepted.
    """
    num = f_y * t_x_given_y
    den = f_x * t_y_given_x
    if not num > 0.0:
        return 0.0
    if not den > 0.0:
        return 1.0
    r = num / den
    return r if r < 1.0 else 1.0


class MHResult(NamedTuple):
    """What :func:`metropolis_hastings` returns.

    x : array (n_chains, ...)   the final states
    f_x : array (n_chains,)     the target there
    accept_rate : float         accepted proposals / proposals, over all chains and steps
    mean_a : float              mean acceptance probability
    """
    x: np.ndarray
    f_x: np.ndarray
    accept_rate: float
    mean_a: float


def _rows(mask, x):
    return mask.reshape((-1,) + (1,) * (x.ndim - 1))


def metropolis_hastings(f, mutate, x0, n_steps, seed=0, record=None, expected_values=False):
    """Run the slide's chain loop on a batch of independent chains.

    Parameters
    ----------
    f : callable
        ``f(x) -> (n,)`` the target (≥ 0, unnormalised) of each row of ``x``.
    mutate : callable
        ``mutate(x, rng) -> (y, t_y_given_x, t_x_given_y)``: MUTATE for every row, with the
        forward and reverse transition densities (pass ones for a symmetric kernel).
        ``rng`` is a ``numpy.random.Generator``.
    x0 : array (n_chains, ...)
        INITIALPATH: the start of every chain (copied).
    n_steps : int
        Mutations per chain.
    seed : int
        Seed of the chain's generator (the coin flips and whatever ``mutate`` draws).
    record : callable, optional
        RECORDSAMPLE: ``record(step, states, weights)`` after each step. Plain recording calls
        it once with the current states and weights 1; with ``expected_values`` it is called
        twice, with the proposals and weights a and with the (pre-decision) current states and
        weights 1 − a [Veach 1997 §11.5].
    expected_values : bool

    Returns
    -------
    MHResult
    """
    n_steps = int(n_steps)
    if n_steps < 0:
        raise ValueError(f"n_steps must be >= 0, got {n_steps}")
    rng = np.random.default_rng(seed)
    x = np.array(x0, dtype=np.float64, copy=True)
    fx = np.asarray(f(x), dtype=np.float64)
    if fx.shape != (x.shape[0],):
        raise ValueError(f"f must return one value per chain, shape ({x.shape[0]},), got {fx.shape}")
    n_acc = 0
    sum_a = 0.0
    for step in range(n_steps):
        y, t_yx, t_xy = mutate(x, rng)                       # MUTATE
        fy = np.asarray(f(y), dtype=np.float64)
        a = acceptance(fx, fy, np.asarray(t_yx, dtype=np.float64), np.asarray(t_xy, dtype=np.float64))
        if record is not None and expected_values:
            record(step, y, a)                               # E[record] = a·h(ȳ) + (1 − a)·h(x̄)
            record(step, x, 1.0 - a)
        take = rng.random(x.shape[0]) < a                    # RANDOM() < a
        x = np.where(_rows(take, x), y, x)
        fx = np.where(take, fy, fx)
        if record is not None and not expected_values:
            record(step, x, np.ones(x.shape[0]))             # RECORDSAMPLE(image, x̄)
        n_acc += int(take.sum())
        sum_a += float(a.sum())
    n = max(n_steps * x.shape[0], 1)
    return MHResult(x, fx, n_acc / n, sum_a / n)


# ---- primary-sample-space mutations for a batch of chains (Kelemen et al. 2002) ----------------

@njit
def _pss_batch(x, y, seed, iteration, p_large, s1, s2):
    for c in range(x.shape[0]):
        # the step kind from the chain's own counters: large with probability p_large
        if uniform01(seed, c, iteration, 0) < p_large:
            large_step(y[c], seed, c, iteration)
        else:
            small_step(x[c], y[c], seed, c, iteration, s1, s2)


def pss_mutation_batch(x, seed, iteration, p_large=0.3, s1=S1, s2=S2):
    """Kelemen's mutation of every row of ``x`` (points of [0, 1)^d): a large step (a fresh
    uniform point) with probability ``p_large``, else the exponential small step.

    Returns ``y``. Both kinds are symmetric (``raylab.sampling.pss``), so T(ȳ|x̄) = T(x̄|ȳ) and
    the acceptance is min(1, f(ȳ)/f(x̄)); a function of (seed, iteration, chain) only.
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    if x.ndim != 2:
        raise ValueError(f"x must be (n_chains, n_dims), got shape {x.shape}")
    y = np.empty_like(x)
    _pss_batch(x, y, np.uint64(int(seed)), int(iteration), float(p_large), float(s1), float(s2))
    return y
