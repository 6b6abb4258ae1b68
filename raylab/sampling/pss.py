"""Mutations of primary-sample-space vectors for Metropolis light transport (Kelemen et al. 2002).

In primary sample space a path is a point of the unit hypercube, the vector of uniforms its
integrator consumes (``Sampler`` kind ``pss``, ``raylab.sampling.sampler.make_pss_sampler``, maps
the integrator's dimensions to the vector's columns). A Metropolis chain moves that point; the
two mutations here are the ones of Kelemen et al. [1]_ and pbrt-v4's ``MLTSampler`` [2]_:

``large_step``
    Every coordinate replaced by a fresh uniform: an independence proposal, T(x→y) = 1, that
    keeps the chain ergodic.
``small_step``
    Every coordinate moved by Kelemen's exponential perturbation: ``dv = s2·exp(-log(s2/s1)·ξ)``,
    ξ uniform, added or subtracted with probability ½ each and wrapped into [0, 1). ``|dv|``
    has density ``p(v) = 1 / (v·log(s2/s1))`` on [s1, s2] (ξ uniform in log v), so with
    w = (y - x) mod 1 the per-coordinate transition density on the circle is

        T(x→y) = ½·p(w)·[s1 <= w <= s2] + ½·p(1 - w)·[s1 <= 1 - w <= s2],

    and the vector's density is the product over coordinates. Swapping x and y maps w to 1 - w,
    so T(x→y) = T(y→x): the proposal is symmetric and the acceptance probability is the plain
    ratio min(1, f(y)/f(x)) of the target. It needs 0 < s1 <= s2 < ½ (then the two terms never
    overlap and the step is never the identity).

Both are deterministic functions of (seed, chain, iteration, coordinate): the numbers come from
the counter-based RNG (``raylab.core.rng``) in hash domains of their own (the seed is tagged), so
they never coincide with the sampler's independent numbers ``uniform01(seed, chain, index, dim)``
or with each other. Mutations are eager: they rewrite the whole vector, not only the
coordinates the last path read (pbrt-v4 and Kelemen mutate lazily, on first use); the cost is
O(n_dims) per proposal, which is small next to tracing a path for short vectors.

References
----------
.. [1] C. Kelemen, L. Szirmay-Kalos, G. Antal, F. Csonka, "A simple and robust mutation strategy
   for the Metropolis light transport algorithm", Computer Graphics Forum 21(3), 2002, §4
   (eq. for the exponential perturbation, s1 = 1/1024, s2 = 1/64).
.. [2] M. Pharr, W. Jakob, G. Humphreys, "Physically Based Rendering", 4th ed., §13.4
   (``MLTSampler``, large and small steps).
"""
import math

import numpy as np

from raylab._jit import njit
from raylab.core.rng import hash_prefix, uniform01_at

S1 = 1.0 / 1024.0
"""Kelemen's smallest perturbation."""
S2 = 1.0 / 64.0
"""Kelemen's largest perturbation."""

# tags that give the mutations hash domains of their own
_TAG_LARGE = np.uint64(0x2545F4914F6CDD1D)
_TAG_SMALL = np.uint64(0x9FB21C651E98DF25)
_ONE_MINUS = 1.0 - 2.0 ** -53     # largest float64 below 1


@njit
def large_step(u_row, seed, chain, iteration):
    """Replace every coordinate of ``u_row`` by a fresh uniform number (in place).

    Parameters
    ----------
    u_row : float64 array, shape (n_dims,)
        The chain's vector, overwritten.
    seed, chain, iteration : int
        ``u_row[j] = uniform01(seed ^ TAG, chain, iteration, j)``: the same three counters give
        the same vector.

    Notes
    -----
    An independence proposal, T(x→y) = 1 on the hypercube [1]_.
    """
    h = hash_prefix(np.uint64(seed) ^ _TAG_LARGE, chain, iteration)
    for j in range(u_row.shape[0]):
        u_row[j] = uniform01_at(h, j)


@njit
def small_step(u_row, out_row, seed, chain, iteration, s1=S1, s2=S2):
    """Kelemen's exponential perturbation of every coordinate: ``out_row`` ← mutated ``u_row``.

    Parameters
    ----------
    u_row : float64 array, shape (n_dims,)
        Current state, values in [0, 1).
    out_row : float64 array, shape (n_dims,)
        The proposal (may be ``u_row`` itself for an in-place step).
    seed, chain, iteration : int
        Counters of the step's random numbers (two per coordinate, ξ and the sign).
    s1, s2 : float
        Smallest and largest perturbation, 0 < s1 <= s2 < ½.

    Notes
    -----
    ``dv = s2·exp(-log(s2/s1)·ξ)``, ``y = x ± dv`` (each sign with probability ½) wrapped into
    [0, 1) [1]_. |dv| has density 1/(v·log(s2/s1)) on [s1, s2]; the transition density (module
    docstring) is symmetric, T(x→y) = T(y→x), and keeps the uniform distribution invariant.
    """
    h = hash_prefix(np.uint64(seed) ^ _TAG_SMALL, chain, iteration)
    log_ratio = math.log(s2 / s1)
    for j in range(u_row.shape[0]):
        dv = s2 * math.exp(-log_ratio * uniform01_at(h, 2 * j))
        v = u_row[j]
        if uniform01_at(h, 2 * j + 1) < 0.5:
            v += dv
            if v >= 1.0:
                v -= 1.0
        else:
            v -= dv
            if v < 0.0:
                v += 1.0
                if v >= 1.0:       # v - dv in (-2^-54, 0) rounds to 1 after the wrap
                    v = _ONE_MINUS
        out_row[j] = v
