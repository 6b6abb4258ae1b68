"""Multiple importance sampling weights (Lecture §11, "Multiple Importance Sampling").

The lecture combines light sampling (p_e = 1/A, in solid angle after conversion) and BSDF
sampling (p_i = cos θ/π) of the same integral ∫ f g with

    w_e = p_e^β / (p_i^β + p_e^β),   w_i = p_i^β / (p_i^β + p_e^β),   β = 2,

the power heuristic of Veach & Guibas; β = 1 is the balance heuristic. With n_f samples from
strategy f and n_g from g, the weight of a sample drawn from f is
(n_f p_f)^β / ((n_f p_f)^β + (n_g p_g)^β); the weights of the strategies sum to 1 wherever
either pdf is positive, which keeps the combined estimator Σ_s (1/n_s) Σ_j w_s f/p_s unbiased.

Conventions: a pdf of ``inf`` marks a delta strategy (weight 1 for it, as pbrt-v4's
``PowerHeuristic`` returns 1 when f² overflows); both pdfs 0 give weight 0. The weights are
computed from the ratio of the smaller to the larger term, so huge pdfs do not overflow.

References
----------
.. [1] E. Veach, L. Guibas, "Optimally combining sampling techniques for Monte Carlo
   rendering", SIGGRAPH 1995; E. Veach, PhD thesis, Stanford, 1997, ch. 9.
"""
import numpy as np

from raylab._jit import njit


@njit
def mis_weight(nf, pf, ng, pg, beta):
    """Weight of a sample from strategy f against g: (nf·pf)^β / ((nf·pf)^β + (ng·pg)^β).

    Parameters
    ----------
    nf, ng : float
        Sample counts of the two strategies.
    pf, pg : float
        Their pdfs at the sample (same measure); ``inf`` = delta.
    beta : float
        1 = balance heuristic, 2 = the lecture's power heuristic.

    Returns
    -------
    float in [0, 1]
    """
    f = nf * pf
    g = ng * pg
    if f == g:
        return 0.0 if f == 0.0 else 0.5
    if f > g:
        r = g / f              # in [0, 1): inf f gives 0 -> weight 1
        return 1.0 / (1.0 + r ** beta)
    r = f / g
    rb = r ** beta
    return rb / (1.0 + rb)


@njit
def balance_heuristic(nf, pf, ng, pg):
    """nf·pf / (nf·pf + ng·pg) (Veach 1997, eq. 9.6)."""
    return mis_weight(nf, pf, ng, pg, 1.0)


@njit
def power_heuristic(nf, pf, ng, pg):
    """(nf·pf)² / ((nf·pf)² + (ng·pg)²), β = 2 as in the lecture (Veach 1997, eq. 9.13)."""
    f = nf * pf
    g = ng * pg
    if f == g:
        return 0.0 if f == 0.0 else 0.5
    if f > g:
        r = g / f
        return 1.0 / (1.0 + r * r)
    r = f / g
    return r * r / (1.0 + r * r)


def mis_weights(pf, pg, nf=1.0, ng=1.0, beta=2.0):
    """Vectorised ``mis_weight`` for NumPy arrays of pdfs (same conventions)."""
    f = nf * np.asarray(pf, dtype=np.float64)
    g = ng * np.asarray(pg, dtype=np.float64)
    f, g = np.broadcast_arrays(f, g)
    hi = np.maximum(f, g)
    lo = np.minimum(f, g)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(hi > 0.0, lo / hi, 0.0)
    rb = r ** beta
    w = np.where(f >= g, 1.0 / (1.0 + rb), rb / (1.0 + rb))
    w = np.where(f == g, np.where(f == 0.0, 0.0, 0.5), w)
    return w
