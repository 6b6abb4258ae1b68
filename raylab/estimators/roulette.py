"""Russian roulette: unbiased termination of paths and photons (Lecture §14 "Русская рулетка";
used by every path integrator of §8-§13).

A path with throughput weight β continues with probability q and is then re-weighted by 1/q;
otherwise it is terminated (contributes 0 from then on). E[β'] = q·β/q + (1-q)·0 = β, so
the estimator stays unbiased for any q in (0, 1] chosen from what is known so far, while the
expected path length becomes finite. The usual choice (Mitsuba, pbrt) is q = min(max β, 0.95)
after a few bounces: paths that can still carry much energy survive, dim ones die. Choosing q
without dividing by it (the photon-map variant "do not modify the photon's energy") is
unbiased only when q equals the reflectance itself -- the photon tracer's choice.

``rr_random_walk`` is the furnace toy: every bounce sees emission Le and reflects a fraction
ρ, so L = Le + ρ·L = Le/(1-ρ); the tests z-test its roulette estimate against that value.
"""
import numpy as np
from numba import prange

from raylab._jit import njit, pjit
from raylab.core.rng import _check_int, uniform01


@njit
def rr_survival_probability(beta_max, p_max=0.95):
    """q = min(max(β_max, 0), p_max): survive in proportion to the throughput (Mitsuba/pbrt)."""
    if not beta_max > 0.0:
        return 0.0
    return min(beta_max, p_max)


@njit
def russian_roulette(weight, p_survive, u):
    """One roulette step: (alive, new weight).

    Alive iff u < q; then weight/q, else (False, 0). ``p_survive`` <= 0 always terminates.
    """
    if p_survive >= 1.0:
        return True, weight
    if u < p_survive:
        return True, weight / p_survive
    return False, 0.0


@njit
def _walk(albedo, le, rr_depth, p_fixed, compensate, max_depth, seed, i):
    beta = 1.0
    total = 0.0
    depth = 0
    while depth < max_depth:
        total += beta * le           # emission seen at this vertex
        beta *= albedo               # reflect
        depth += 1
        if depth >= rr_depth:        # Possibly terminate the path with Russian roulette
            q = p_fixed if p_fixed > 0.0 else rr_survival_probability(beta)
            alive, w = russian_roulette(beta, q, uniform01(seed, i, 0, depth))
            if not alive:
                break
            if compensate:
                beta = w
    return total, depth


@pjit
def _walks(albedo, le, rr_depth, p_fixed, compensate, max_depth, seed, out, lengths):
    for i in prange(out.shape[0]):
        v, d = _walk(albedo, le, rr_depth, p_fixed, compensate, max_depth, seed, i)
        out[i] = v
        lengths[i] = d


def rr_random_walk(albedo, le=1.0, n=100_000, rr_depth=1, p_survive=None, seed=0, compensate=True,
                   max_depth=100_000):
    """Furnace random walks terminated by Russian roulette; E[sample] = le/(1 - albedo).

    Parameters
    ----------
    albedo : float in [0, 1)
    le : float
        Emission seen at every vertex.
    n : int
        Number of walks (samples).
    rr_depth : int
        Roulette starts after this many bounces (>= 1).
    p_survive : float or None
        Fixed survival probability, or None for q = min(β, 0.95).
    compensate : bool
        Divide by q on survival (True = unbiased; False shows the bias of forgetting it).
    max_depth : int
        Hard cap (never reached in practice for albedo < 1).

    Returns
    -------
    (samples, lengths) : float64 and int64 arrays of length n
    """
    if not 0.0 <= albedo < 1.0:
        raise ValueError(f"albedo must be in [0, 1), got {albedo}")
    if p_survive is not None and not 0.0 < p_survive <= 1.0:
        raise ValueError(f"p_survive must be in (0, 1], got {p_survive}")
    n = _check_int("n", n, 1)
    rr_depth = _check_int("rr_depth", rr_depth, 1)
    max_depth = _check_int("max_depth", max_depth, 1)
    seed = _check_int("seed", seed, 0)
    out = np.empty(n)
    lengths = np.empty(n, dtype=np.int64)
    _walks(float(albedo), float(le), rr_depth, 0.0 if p_survive is None else float(p_survive),
           bool(compensate), max_depth, seed, out, lengths)
    return out, lengths
