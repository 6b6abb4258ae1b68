"""One sampler interface for stochastic and deterministic sampling strategies.

Lecture plan: "Стратегии сэмплирования – стохастическая и детерминированная". An integrator
asks for the number of sample ``index`` of pixel/path ``stream`` in dimension ``dim``;
``sample_1d`` / ``sample_2d`` answer from one of four strategies chosen by ``Sampler.kind``,
so integrators swap them without changes. Every value is a pure function of
(seed, stream, index, dim): bit-identical whatever the thread count or call order. A fifth
kind, ``pss``, reads the numbers from a Markov chain's state vector instead (below).

Dimension convention (INTERFACES.md): dims 0,1 = pixel jitter, 2,3 = lens, then per bounce.
``sample_2d(smp, stream, index, dim)`` consumes dims ``dim`` and ``dim + 1``.

Strategies
----------
``independent``
    ``uniform01(seed, stream, index, dim)`` -- plain Monte Carlo, RMSE ∝ N^-1/2.
``stratified``
    Jittered stratification of the ``spp`` samples of a stream. 1D: ``spp`` strata of
    [0, 1). 2D: an nx × ny grid with nx·ny = spp (nx the largest divisor of spp not above
    √spp; a prime spp gives 1 × spp strips). Sample ``index`` goes to stratum
    π(index mod spp), π a Kensler permutation keyed by (seed, stream, dim, round) with round =
    index // spp, so different dimensions (pairs) visit the strata in unrelated orders and
    are decorrelated (the "padding" of pbrt's StratifiedSampler). Indices >= spp start a new,
    independently shuffled round, so the estimator stays unbiased for any sample count; the
    stratification gain needs exactly ``spp`` (or a multiple) samples per stream.
``halton``
    Halton point ``index`` with base ``PRIMES[dim]``, Owen-scrambled (random nested digit
    permutations, pbrt-v4's ``OwenScrambledRadicalInverse``) with a key per (seed, stream, dim).
    **Dimensions >= N_PRIMES (128) fall back to independent numbers.** ``spp`` is unused.
``sobol``
    pbrt-v4 "PaddedSobol" / Burley 2020: each call (1D or 2D) uses the first one or two
    Sobol' dimensions at an index shuffled by a nested uniform scramble keyed by
    (seed, stream, dim, index >> 32), then Owen-scrambles the coordinates with further keys.
    The first 2^m samples of each dimension pair form a (0, m, 2)-net, for any number of
    dimensions. ``spp`` is unused; powers of two give the best nets.

``pss`` (primary sample space; not a ``--sampler`` choice, built by ``make_pss_sampler``)
    The numbers of a path are the coordinates of a point of the unit hypercube held in
    ``PSSSampler.u`` (one row per Markov chain), so Metropolis light transport can run any
    integrator kernel unchanged on a chain's state [4]_ [5]_. ``stream`` selects the row (the
    chain) and ``index`` is ignored. A dimension goes to a compact column, interleaving the
    camera and light sub-paths the way pbrt-v4's ``MLTSampler`` interleaves its streams: camera
    dim ``d < LIGHT_DIM0`` -> column ``2·d``, light dim ``LIGHT_DIM0 + d`` -> column ``2·d + 1``
    (``pss_column``). The chain's state is the first ``n_dims`` columns only: a dimension whose
    column is beyond the vector (or a ``stream`` beyond its rows) gets the independent number
    ``uniform01(seed, stream, index, dim)``, never an out-of-bounds read, so a path that uses
    more dimensions than the vector holds is not fully controlled by the chain (its tail is
    fresh noise at every evaluation; size the vector for ``max_depth``). ``sample_2d`` returns
    the columns of ``dim`` and ``dim + 1``. The mutations live in ``raylab.sampling.pss``.
    ``PSSSampler`` is a NamedTuple of its own, not a field of ``Sampler``: an array inside
    ``Sampler`` made every other kind slower (pt-mis, cornell 96², 64 spp, 1 thread: 1.31 s vs
    1.16 s, and still +11 % with the PSS branch removed), while with its own Numba type the PSS lookup is resolved
    at compile time and the other kinds compile to the code they had before.

All four are unbiased for every (stream, dim): each single value is uniform on [0, 1)
(exactly for ``independent``/``stratified``/``halton`` given an ideal hash; Sobol's
hash-based Owen scramble is Burley's approximation).

References
----------
.. [1] M. Pharr, W. Jakob, G. Humphreys, "Physically Based Rendering", 4th ed., §8.5-8.7
   (Stratified, Halton, PaddedSobol samplers).
.. [2] B. Burley, "Practical hash-based Owen scrambling", JCGT 9(4), 2020.
.. [3] A. Kensler, "Correlated multi-jittered sampling", Pixar TM 13-01, 2013.
.. [4] C. Kelemen, L. Szirmay-Kalos, G. Antal, F. Csonka, "A simple and robust mutation
   strategy for the Metropolis light transport algorithm", Eurographics 2002.
.. [5] M. Pharr, W. Jakob, G. Humphreys, "Physically Based Rendering", 4th ed., §13.4
   (``MLTSampler``).
"""
import math
from typing import NamedTuple

import numpy as np

from numba import types
from numba.extending import overload

from raylab._jit import njit
from raylab.core.rng import hash_at, hash_prefix, hash_u64, mix64, permute_index, uniform01, uniform01_at, _check_int
from raylab.sampling.streams import LIGHT_DIM0
from raylab.sampling.qmc import (N_PRIMES, PRIMES, owen_scrambled_radical_inverse, sobol_1d_owen,
                                 sobol_2d_owen)

SAMPLER_INDEPENDENT = 0
SAMPLER_STRATIFIED = 1
SAMPLER_HALTON = 2
SAMPLER_SOBOL = 3
SAMPLER_PSS = 4
SAMPLER_NAMES = {"independent": SAMPLER_INDEPENDENT, "stratified": SAMPLER_STRATIFIED,
                 "halton": SAMPLER_HALTON, "sobol": SAMPLER_SOBOL}

# tags that separate the hash domains of the different uses of the seed
_TAG_STRATA = np.uint64(0xA0761D6478BD642F)
_TAG_HALTON = np.uint64(0xE7037ED1A0B428DB)
_TAG_SOBOL = np.uint64(0x8EBC6AF09C88C6E3)
_MASK32 = np.uint64(0xFFFFFFFF)
_S32 = np.uint64(32)


class Sampler(NamedTuple):
    """Which strategy (``kind``), its ``seed`` and the planned samples per stream ``spp``."""
    kind: int
    seed: int
    spp: int


class PSSSampler(NamedTuple):
    """The primary-sample-space sampler (``kind = SAMPLER_PSS``): ``Sampler``'s fields and the
    chains' vectors ``u`` (float64, (n_chains, n_dims), C-contiguous). Made by
    ``make_pss_sampler``; accepted wherever a ``Sampler`` is."""
    kind: int
    seed: int
    spp: int
    u: np.ndarray


def make_sampler(name="independent", seed=0, spp=1):
    """Build a ``Sampler`` by name.

    Parameters
    ----------
    name : {"independent", "stratified", "halton", "sobol"}
    seed : int
        0 <= seed < 2**63.
    spp : int
        Planned samples per stream (pixel), >= 1. ``stratified`` stratifies exactly this many;
        the others ignore it.

    Returns
    -------
    Sampler
    """
    if name not in SAMPLER_NAMES:
        raise ValueError(f"unknown sampler {name!r}; choose one of {sorted(SAMPLER_NAMES)}")
    seed = _check_int("seed", seed, 0)
    spp = _check_int("spp", spp, 1)
    if spp >= 2 ** 31:
        raise ValueError(f"spp must be < 2**31, got {spp}")
    return Sampler(SAMPLER_NAMES[name], seed, spp)


def make_pss_sampler(u, seed=0):
    """A primary-sample-space sampler reading chain ``stream``'s numbers from row ``u[stream]``.

    Parameters
    ----------
    u : numpy.ndarray, float64, shape (n_chains, n_dims), C-contiguous
        The chains' states, values in [0, 1). Held by reference, not copied: a mutation written
        into ``u`` (``raylab.sampling.pss``) is what the next kernel call sees.
    seed : int
        0 <= seed < 2**63; seeds the independent numbers of dimensions beyond ``n_dims``.

    Returns
    -------
    PSSSampler
        ``kind = SAMPLER_PSS``. ``sample_1d(smp, chain, index, dim)`` is
        ``u[chain, pss_column(dim)]`` when that column exists, else
        ``uniform01(seed, chain, index, dim)``; ``index`` selects nothing in the vector.
    """
    if not (isinstance(u, np.ndarray) and u.dtype == np.float64 and u.ndim == 2
            and u.flags.c_contiguous and u.flags.writeable):
        raise ValueError("make_pss_sampler: u must be a writeable, C-contiguous float64 array of shape "
                         "(n_chains, n_dims) (e.g. np.ascontiguousarray(u, dtype=np.float64)); it is "
                         "held by reference so that chain mutations reach the kernels")
    seed = _check_int("seed", seed, 0)
    return PSSSampler(SAMPLER_PSS, seed, 1, u)


@njit
def pss_column(dim):
    """Column of the PSS vector that holds global dimension ``dim``.

    Camera dims ``d < LIGHT_DIM0`` -> ``2·d``; light-sub-path dims ``LIGHT_DIM0 + d`` ->
    ``2·d + 1`` (``raylab.sampling.streams``), so n columns hold the first ⌈n/2⌉ camera and
    ⌊n/2⌋ light dimensions.
    """
    if dim < LIGHT_DIM0:
        return 2 * dim
    return 2 * (dim - LIGHT_DIM0) + 1


def _pss_value(smp, stream, dim):
    """(True, ``u[stream, pss_column(dim)]``) when ``smp`` is a ``PSSSampler`` whose vector holds
    that entry, else (False, 0.0). Plain Python (``NUMBA_DISABLE_JIT``); kernels get the
    overload below, chosen by the sampler's Numba type."""
    if isinstance(smp, PSSSampler):
        col = pss_column(dim)
        if 0 <= stream < smp.u.shape[0] and col < smp.u.shape[1]:
            return True, smp.u[stream, col]
    return False, 0.0


@overload(_pss_value, inline="always")
def _ov_pss_value(smp, stream, dim):
    if isinstance(smp, types.NamedTuple) and smp.instance_class is PSSSampler:
        def impl(smp, stream, dim):
            col = pss_column(dim)
            if 0 <= stream < smp.u.shape[0] and col < smp.u.shape[1]:
                return True, smp.u[stream, col]
            return False, 0.0
        return impl

    def impl_other(smp, stream, dim):   # the other kinds: a constant, folded away
        return False, 0.0
    return impl_other


@njit
def _grid_nx(n):
    # largest divisor of n not above sqrt(n): an nx x (n // nx) grid with no empty strata
    nx = int(math.sqrt(n))
    while nx * nx > n:
        nx -= 1
    while n % nx != 0:
        nx -= 1
    return nx


@njit
def _strata_key(seed, stream, rnd, dim):
    return hash_u64(np.uint64(seed) ^ _TAG_STRATA, stream, rnd, dim)


@njit(inline="always")
def _sobol_prefix(seed, stream, index):
    """The Sobol' sampler's keys without the dimension: the index's bits above 32 (the low 32
    are the point's index in the sequence) and the stream."""
    return hash_prefix(np.uint64(seed) ^ _TAG_SOBOL, stream, np.uint64(index) >> _S32)


@njit(inline="always")
def _sobol_keys_at(pre, dim):
    """The three 32-bit keys (index shuffle, x and y scrambles) of dimension ``dim``."""
    h = hash_at(pre, dim)
    h2 = mix64(h)
    return h & _MASK32, h2 & _MASK32, h2 >> _S32


@njit
def _sobol_keys(seed, stream, index, dim):
    return _sobol_keys_at(_sobol_prefix(seed, stream, index), dim)


@njit
def sample_1d(smp, stream, index, dim):
    """One number in [0, 1) for (stream, index, dim) from the sampler ``smp``.

    Parameters
    ----------
    smp : Sampler or PSSSampler
    stream : int
        Pixel / path id (for ``PSSSampler``: the chain, a row of ``u``).
    index : int
        Sample index within the stream (>= 0).
    dim : int
        Dimension (>= 0).

    Returns
    -------
    float
    """
    kind = smp.kind
    if kind == SAMPLER_STRATIFIED:
        n = smp.spp
        rnd = index // n
        s = permute_index(index - rnd * n, n, _strata_key(smp.seed, stream, rnd, dim))
        return min((s + uniform01(smp.seed, stream, index, dim)) / n, 1.0 - 2.0 ** -53)
    if kind == SAMPLER_HALTON:
        if dim < N_PRIMES:
            key = hash_u64(np.uint64(smp.seed) ^ _TAG_HALTON, stream, np.int64(0), dim)
            return owen_scrambled_radical_inverse(PRIMES[dim], index, key)
        return uniform01(smp.seed, stream, index, dim)
    if kind == SAMPLER_SOBOL:
        ki, kx, ky = _sobol_keys(smp.seed, stream, index, dim)
        return sobol_1d_owen(index, ki, kx)
    if kind == SAMPLER_PSS:
        ok, v = _pss_value(smp, stream, dim)
        if ok:
            return v
    return uniform01(smp.seed, stream, index, dim)


@njit
def sample_2d(smp, stream, index, dim):
    """A pair in [0, 1)² for (stream, index) consuming dimensions ``dim`` and ``dim + 1``.

    Parameters
    ----------
    smp : Sampler or PSSSampler
    stream, index, dim : int

    Returns
    -------
    (u1, u2) : floats
    """
    kind = smp.kind
    if kind == SAMPLER_STRATIFIED:
        n = smp.spp
        nx = _grid_nx(n)
        ny = n // nx
        rnd = index // n
        s = permute_index(index - rnd * n, n, _strata_key(smp.seed, stream, rnd, dim))
        sy = s // nx
        sx = s - sy * nx
        u1 = (sx + uniform01(smp.seed, stream, index, dim)) / nx
        u2 = (sy + uniform01(smp.seed, stream, index, dim + 1)) / ny
        return min(u1, 1.0 - 2.0 ** -53), min(u2, 1.0 - 2.0 ** -53)
    if kind == SAMPLER_SOBOL:
        ki, kx, ky = _sobol_keys(smp.seed, stream, index, dim)
        return sobol_2d_owen(index, ki, kx, ky)
    # independent, Halton and PSS: two 1D values (Halton dims d, d+1 form a 2D Halton
    # projection; PSS reads the columns of d and d + 1);
    # a loop rather than two calls keeps one inlined copy of sample_1d (compile time)
    u1 = 0.0
    u2 = 0.0
    for k in range(2):
        v = sample_1d(smp, stream, index, dim + k)
        if k == 0:
            u1 = v
        else:
            u2 = v
    return u1, u2


@njit(inline="always")
def sample_prefix(smp, stream, index):
    """What every number of sample ``index`` of ``stream`` shares: the hash of the counters
    without the dimension (:func:`raylab.core.rng.hash_prefix`; for the Sobol' sampler that of
    its scrambling keys), for :func:`sample_1d_at`."""
    if smp.kind == SAMPLER_SOBOL:
        return _sobol_prefix(smp.seed, stream, index)
    return hash_prefix(smp.seed, stream, index)


@njit(inline="always")
def sample_1d_at(smp, pre, stream, index, dim):
    """:func:`sample_1d` given the sample's :func:`sample_prefix` ``pre``: the same number.

    Why. The independent sampler's number is ``uniform01(seed, stream, index, dim)``, four
    64-bit mixes, three of which do not depend on ``dim``; a path tracer draws about twenty
    numbers per sample, and the hashing was a tenth of pt-mis's time (README, "Where a sample's
    time goes"). With the prefix computed once per sample a number is one mix. The Sobol'
    sampler's keys are hashed the same way (two mixes a number instead of five); the other
    samplers take :func:`sample_1d`.
    """
    if smp.kind == SAMPLER_INDEPENDENT:
        return uniform01_at(pre, dim)
    if smp.kind == SAMPLER_SOBOL:
        ki, kx, _ky = _sobol_keys_at(pre, dim)
        return sobol_1d_owen(index, ki, kx)
    return sample_1d(smp, stream, index, dim)


@njit(inline="always")
def sample_2d_at(smp, pre, stream, index, dim):
    """:func:`sample_2d` given the sample's :func:`sample_prefix` (see :func:`sample_1d_at`)."""
    if smp.kind == SAMPLER_INDEPENDENT:
        return uniform01_at(pre, dim), uniform01_at(pre, dim + 1)
    if smp.kind == SAMPLER_SOBOL:
        ki, kx, ky = _sobol_keys_at(pre, dim)
        return sobol_2d_owen(index, ki, kx, ky)
    return sample_2d(smp, stream, index, dim)


@njit
def _fill_points(smp, stream, start, out):
    n, d = out.shape
    for i in range(n):
        j = 0
        while j + 1 < d:
            u1, u2 = sample_2d(smp, stream, start + i, j)
            out[i, j] = u1
            out[i, j + 1] = u2
            j += 2
        if j < d:
            out[i, j] = sample_1d(smp, stream, start + i, j)


def sample_points(smp, n, ndim=2, stream=0, start=0):
    """Samples ``start .. start+n-1`` of one stream as an (n, ndim) array.

    Dimensions are taken in pairs with ``sample_2d`` (0-1, 2-3, ...) and a last odd one with
    ``sample_1d``, the way an integrator consumes them.

    Parameters
    ----------
    smp : Sampler
    n : int
    ndim : int
    stream, start : int

    Returns
    -------
    numpy.ndarray, shape (n, ndim), float64 in [0, 1)
    """
    if not isinstance(smp, (Sampler, PSSSampler)):
        raise ValueError(f"smp must be a Sampler (see make_sampler), got {type(smp).__name__}")
    n = _check_int("n", n, 0)
    ndim = _check_int("ndim", ndim, 1)
    stream = _check_int("stream", stream, 0)
    start = _check_int("start", start, 0)
    out = np.empty((n, ndim), dtype=np.float64)
    _fill_points(smp, stream, start, out)
    return out
