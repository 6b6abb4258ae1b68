"""Counter-based random numbers: a hash of (seed, stream, index, dim).

Lecture §7-§9 need "random" numbers; DESIGN.md fixes how raylab makes them: a number is a pure
function of its counters, so an image depends on the seed alone and not on the thread count,
the tile order or how many numbers other pixels consumed. There is no generator state to
carry, split or seed; ``stream`` is the pixel (or path / photon) id, ``index`` the sample
index and ``dim`` the running dimension counter of the integrator (see
``raylab.sampling.sampler``).

Construction
------------
Each counter is folded in with one application of the SplitMix64 finaliser (Stafford's
"Mix13", the output function of ``java.util.SplittableRandom`` [1]_)::

    h = mix64(seed ^ K0)
    h = mix64(h ^ stream * G1)
    h = mix64(h ^ index  * G2)
    h = mix64(h ^ dim    * G3)

``mix64`` is a bijection of the 64-bit integers with full avalanche (every input bit flips
every output bit with probability ~1/2) and the odd multipliers ``G*`` spread neighbouring
counter values over all 64 bits before mixing, so neighbouring counters give unrelated
outputs; the tests (``tests/core/test_rng.py``) check uniformity and the independence of
neighbours in every counter. For fixed (seed, stream, index) the map ``dim -> h`` is a
bijection, so the numbers of one sample never repeat.

``uniform01`` keeps the top 53 bits: a float64 on the grid k·2⁻⁵³, k = 0 … 2⁵³−1, i.e. in
[0, 1) with every representable step of that grid equally likely.

References
----------
.. [1] G. L. Steele, D. Lea, C. H. Flood, "Fast splittable pseudorandom number generators",
   OOPSLA 2014; D. Stafford, "Better bit mixing", 2011 (variant 13).
.. [2] J. K. Salmon et al., "Parallel random numbers: as easy as 1, 2, 3", SC 2011
   (counter-based generators).
"""
import numpy as np
from numba import prange

from raylab._jit import njit, pjit

_K0 = np.uint64(0x5851F42D4C957F2D)   # seed offset (PCG's multiplier; any odd constant works)
_G1 = np.uint64(0x9E3779B97F4A7C15)   # 2^64 / golden ratio
_G2 = np.uint64(0xC2B2AE3D27D4EB4F)   # xxHash prime 2
_G3 = np.uint64(0x165667B19E3779F9)   # xxHash prime 5
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_MASK32 = np.uint64(0xFFFFFFFF)
_INV53 = 1.0 / 9007199254740992.0     # 2^-53


@njit
def mix64(z):
    """SplitMix64 finaliser (Stafford Mix13): a bijective 64-bit avalanche mix.

    Parameters
    ----------
    z : uint64 (an int is converted, negative values wrap modulo 2⁶⁴)

    Returns
    -------
    uint64
    """
    z = np.uint64(z)
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@njit
def hash_u64(seed, stream, index, dim):
    """64-bit hash of the four counters; the source of every random number in raylab.

    Parameters
    ----------
    seed, stream, index, dim : int
        Any integers (taken modulo 2⁶⁴). ``stream`` is the pixel/path id, ``index`` the sample
        index, ``dim`` the dimension.

    Returns
    -------
    uint64
        Depends only on the four counters (Lecture §9 accumulation needs reproducible samples;
        DESIGN.md "counter-based").
    """
    h = mix64(np.uint64(seed) ^ _K0)
    h = mix64(h ^ (np.uint64(stream) * _G1))
    h = mix64(h ^ (np.uint64(index) * _G2))
    return mix64(h ^ (np.uint64(dim) * _G3))


@njit
def hash_prefix(seed, stream, index):
    """The part of ``hash_u64`` that does not depend on ``dim``: with it,
    ``uniform01_at(hash_prefix(seed, stream, index), dim) == uniform01(seed, stream, index, dim)``
    at a quarter of the cost per number (a mutation of a whole primary-sample vector)."""
    h = mix64(np.uint64(seed) ^ _K0)
    h = mix64(h ^ (np.uint64(stream) * _G1))
    return mix64(h ^ (np.uint64(index) * _G2))


@njit
def hash_at(prefix, dim):
    """``hash_u64`` of the counters whose ``hash_prefix`` is ``prefix``, dimension ``dim``."""
    return mix64(prefix ^ (np.uint64(dim) * _G3))


@njit
def uniform01_at(prefix, dim):
    """``uniform01`` of the counters whose ``hash_prefix`` is ``prefix``, dimension ``dim``."""
    return float(hash_at(prefix, dim) >> _S11) * _INV53


@njit
def hash_u32(seed, stream, index, dim):
    """The low 32 bits of ``hash_u64`` (for the 32-bit scrambles of ``raylab.sampling.qmc``)."""
    return hash_u64(seed, stream, index, dim) & _MASK32


@njit
def u64_to_unit(h):
    """Map a uint64 to a float64 in [0, 1) using its top 53 bits."""
    return float(np.uint64(h) >> _S11) * _INV53


@njit
def uniform01(seed, stream, index, dim):
    """Uniform float64 in [0, 1) with 53 random bits, a pure function of the counters.

    Parameters
    ----------
    seed, stream, index, dim : int

    Returns
    -------
    float
        ``(hash_u64(seed, stream, index, dim) >> 11) * 2**-53``.
    """
    return float(hash_u64(seed, stream, index, dim) >> _S11) * _INV53


@njit
def permute_index(i, n, key):
    """Element ``i`` of a pseudo-random permutation of ``range(n)`` chosen by ``key``.

    Kensler's hash-based permutation with cycle walking: a bijection on the smallest
    power-of-two range holding ``n`` is applied until the value falls below ``n``
    (expected < 2 rounds). Used for stratum shuffles and digit permutations.

    Parameters
    ----------
    i : int
        0 <= i < n.
    n : int
        Permutation length, 1 <= n < 2³².
    key : int
        Selects the permutation (mixed with ``mix64``; 32 bits of it are used).

    Returns
    -------
    int
        The permuted element, in [0, n).

    References
    ----------
    .. [1] A. Kensler, "Correlated multi-jittered sampling", Pixar Technical Memo 13-01,
       2013, listing 3 (``permute``).
    """
    if n <= 1:
        return np.int64(0)
    # mix the key first so that structured keys (0, 1, 2, ...) give unrelated permutations
    p = mix64(key) & _MASK32
    w = np.uint64(n - 1)
    w |= w >> np.uint64(1)
    w |= w >> np.uint64(2)
    w |= w >> np.uint64(4)
    w |= w >> np.uint64(8)
    w |= w >> np.uint64(16)
    x = np.uint64(i)
    nn = np.uint64(n)
    # Each step is a bijection of the low log2(w+1) bits (their values depend only on
    # lower bits), so the loop walks a cycle of a permutation of [0, w] [Kensler13].
    while True:
        x ^= p
        x *= np.uint64(0xE170893D)
        x ^= p >> np.uint64(16)
        x ^= (x & w) >> np.uint64(4)
        x ^= p >> np.uint64(8)
        x *= np.uint64(0x0929EB3F)
        x ^= p >> np.uint64(23)
        x ^= (x & w) >> np.uint64(1)
        x *= np.uint64(1) | (p >> np.uint64(27))
        x *= np.uint64(0x6935FA69)
        x ^= (x & w) >> np.uint64(11)
        x *= np.uint64(0x74DCB303)
        x ^= (x & w) >> np.uint64(2)
        x *= np.uint64(0x9E501CC3)
        x ^= (x & w) >> np.uint64(2)
        x *= np.uint64(0xC860A3DF)
        x &= w
        x ^= x >> np.uint64(5)
        if x < nn:
            break
    return np.int64((x + p) % nn)


@njit
def _fill_uniform_serial(out, seed, stream, start):
    n, d = out.shape
    for i in range(n):
        for j in range(d):
            out[i, j] = uniform01(seed, stream, start + i, j)


@pjit
def _fill_uniform_parallel(out, seed, stream, start):
    n, d = out.shape
    for i in prange(n):
        for j in range(d):
            out[i, j] = uniform01(seed, stream, start + i, j)


def _check_int(name, v, lo=None):
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
        raise ValueError(f"{name} must be an integer, got {v!r}")
    v = int(v)
    if lo is not None and v < lo:
        raise ValueError(f"{name} must be >= {lo}, got {v}")
    if v >= 2 ** 63:
        raise ValueError(f"{name} must be < 2**63, got {v}")
    return v


def uniform_array(seed, n, ndim=1, stream=0, start=0, parallel=True):
    """``n`` × ``ndim`` uniform numbers: row i, column j is ``uniform01(seed, stream, start+i, j)``.

    The vectorised entry point for tests, the chi-square harness and lecture scripts. The
    result is bit-identical whether it is computed serially or in parallel with any number
    of threads.

    Parameters
    ----------
    seed, stream, start : int
    n : int
        Number of rows (samples), >= 0.
    ndim : int
        Number of columns (dimensions), >= 1.
    parallel : bool
        Use the ``prange`` kernel (default) or the serial one.

    Returns
    -------
    numpy.ndarray, shape (n, ndim), float64
    """
    seed = _check_int("seed", seed, 0)
    stream = _check_int("stream", stream, 0)
    start = _check_int("start", start, 0)
    n = _check_int("n", n, 0)
    ndim = _check_int("ndim", ndim, 1)
    out = np.empty((n, ndim), dtype=np.float64)
    if parallel:
        _fill_uniform_parallel(out, seed, stream, start)
    else:
        _fill_uniform_serial(out, seed, stream, start)
    return out
