"""Raw low-discrepancy sequences and their randomisations (lecture plan: "стратегии сэмплирования
– стохастическая и детерминированная").

``raylab.sampling.sampler`` builds the Halton and Sobol samplers from these kernels:

* ``radical_inverse(base, a)`` -- the van der Corput radical inverse Φ_b(a), the Halton
  sequence's coordinates (``halton(index, dim)`` uses base ``PRIMES[dim]``).
* ``owen_scrambled_radical_inverse(base, a, seed)`` -- Φ_b(a) with nested uniform (Owen)
  scrambling: the digit at position k goes through a random permutation of {0..b-1} chosen by
  a hash of (seed, k, all more significant digits), as pbrt-v4's
  ``OwenScrambledRadicalInverse``, down to the depth where b^K >= 2³²; the digits below are
  i.i.d. uniform under Owen scrambling and are drawn as one hashed uniform. Every single
  point is uniform on [0, 1) and the stratification of the first b^m points is kept.
* ``sobol_u32(a, dim)`` for dims 0 and 1 of Sobol's sequence (dim 0 = van der Corput in base
  2, dim 1 = the Pascal-matrix generator, v_{k+1} = v_k ⊕ (v_k >> 1)); together they form a
  (0, 2)-sequence in base 2: every aligned block of 2^m points is a (0, m, 2)-net.
* ``nested_uniform_scramble(x, seed)`` -- Burley's hash-based Owen scramble of 32-bit values
  (reverse the bits, apply the Laine-Karras style permutation in which bit j depends only on
  bits below it, reverse back).
* ``sobol_2d_owen(index, seed_index, seed_x, seed_y)`` -- Burley's shuffled + scrambled Sobol
  pair: the *index* is Owen-scrambled first (which maps each aligned block of 2^m indices onto
  another aligned block, so nets stay nets while different (stream, dim) keys get decorrelated
  orders), then both coordinates are scrambled. The 32 scrambled bits are topped up with 21
  hashed low bits to fill the float64 mantissa.

References
----------
.. [1] B. Burley, "Practical hash-based Owen scrambling", JCGT 9(4), 2020.
.. [2] S. Laine, T. Karras, "Stratified sampling for stochastic transparency", EGSR 2011.
.. [3] A. B. Owen, "Randomly permuted (t, m, s)-nets and (t, s)-sequences", 1995.
.. [4] M. Pharr, W. Jakob, G. Humphreys, "Physically Based Rendering", 4th ed., ch. 8
   (``RadicalInverse``, ``OwenScrambledRadicalInverse``, ``PaddedSobolSampler``).
.. [5] I. M. Sobol', "On the distribution of points in a cube and the approximate evaluation
   of integrals", 1967.
"""
import numpy as np

from raylab._jit import njit
from raylab.core.rng import mix64, permute_index

_MASK32 = np.uint64(0xFFFFFFFF)
_G1 = np.uint64(0x9E3779B97F4A7C15)
_G2 = np.uint64(0xD6E8FEB86659FD93)
_S11 = np.uint64(11)
_INV53 = 1.0 / 9007199254740992.0
ONE_MINUS_EPSILON = 1.0 - 2.0 ** -53
"""Largest float64 below 1; QMC values are clamped to it so they stay in [0, 1)."""


def _first_primes(count):
    primes = []
    k = 2
    while len(primes) < count:
        if all(k % p for p in primes if p * p <= k):
            primes.append(k)
        k += 1
    return np.array(primes, dtype=np.int64)


N_PRIMES = 128
"""Number of Halton dimensions; the Halton sampler falls back to independent numbers beyond."""
PRIMES = _first_primes(N_PRIMES)
"""The first ``N_PRIMES`` primes: Halton dimension d uses base ``PRIMES[d]``."""


@njit
def reverse_bits32(x):
    """Reverse the 32 low bits of ``x`` (uint64 in, uint64 < 2³² out)."""
    x = np.uint64(x) & _MASK32
    x = ((x & np.uint64(0x55555555)) << np.uint64(1)) | ((x >> np.uint64(1)) & np.uint64(0x55555555))
    x = ((x & np.uint64(0x33333333)) << np.uint64(2)) | ((x >> np.uint64(2)) & np.uint64(0x33333333))
    x = ((x & np.uint64(0x0F0F0F0F)) << np.uint64(4)) | ((x >> np.uint64(4)) & np.uint64(0x0F0F0F0F))
    x = ((x & np.uint64(0x00FF00FF)) << np.uint64(8)) | ((x >> np.uint64(8)) & np.uint64(0x00FF00FF))
    x = ((x & np.uint64(0x0000FFFF)) << np.uint64(16)) | ((x >> np.uint64(16)) & np.uint64(0x0000FFFF))
    return x & _MASK32


@njit
def radical_inverse(base, a):
    """Van der Corput radical inverse Φ_b(a) = Σ d_k b^{-k-1} of a = Σ d_k b^k (a >= 0).

    Parameters
    ----------
    base : int
        >= 2.
    a : int
        Non-negative index.

    Returns
    -------
    float in [0, 1)
    """
    inv_base = 1.0 / base
    inv_bm = 1.0
    rev = 0
    while a > 0:
        nxt = a // base
        rev = rev * base + (a - nxt * base)
        inv_bm *= inv_base
        a = nxt
    return min(rev * inv_bm, ONE_MINUS_EPSILON)


@njit
def halton(index, dim):
    """Unscrambled Halton point coordinate: Φ_{PRIMES[dim]}(index), dim < N_PRIMES."""
    return radical_inverse(PRIMES[dim], index)


def _sobol1_byte_table():
    """XOR of the dimension-1 direction numbers over each byte's set bits: row k, column b is
    the ⊕ of v_{8k+j} over the bits j of b, so that a 32-bit index takes four lookups."""
    v = [0x80000000]
    for _ in range(31):
        v.append(v[-1] ^ (v[-1] >> 1))
    table = np.zeros((4, 256), dtype=np.uint64)
    for k in range(4):
        for b in range(256):
            r = 0
            for j in range(8):
                if b >> j & 1:
                    r ^= v[8 * k + j]
            table[k, b] = r
    return table


_SOBOL1 = _sobol1_byte_table()
_B8 = np.uint64(8)
_BYTE = np.uint64(0xFF)


@njit
def sobol_u32(a, dim):
    """Sobol' sequence coordinate ``dim`` in {0, 1} of index ``a`` < 2³² as a 32-bit integer.

    Value / 2³² is the point in [0, 1). Dim 0 is the bit reversal (van der Corput), dim 1 uses
    direction numbers v_0 = 2³¹, v_{k+1} = v_k ⊕ (v_k >> 1) (primitive polynomial x + 1): the ⊕
    of v_k over the set bits k of ``a``, four byte lookups in ``_SOBOL1`` (the bit-by-bit loop,
    on the shuffled index's 32 random bits, was ~32 unpredictable branches per point;
    ``tests/sampling/test_qmc.py`` checks the two agree).
    """
    a = np.uint64(a) & _MASK32
    if dim == 0:
        return reverse_bits32(a)
    return (_SOBOL1[0, a & _BYTE] ^ _SOBOL1[1, (a >> _B8) & _BYTE] ^ _SOBOL1[2, (a >> np.uint64(16)) & _BYTE]
            ^ _SOBOL1[3, a >> np.uint64(24)])


@njit
def laine_karras_permutation(x, seed):
    """Burley's improved Laine-Karras hash on 32 bits: output bit j depends on input bits <= j.

    References: Burley 2020, listing 3.
    """
    x = (np.uint64(x) + np.uint64(seed)) & _MASK32
    x ^= (x * np.uint64(0x6C50B47C)) & _MASK32
    x ^= (x * np.uint64(0xB82F1E52)) & _MASK32
    x ^= (x * np.uint64(0xC7AFE638)) & _MASK32
    x ^= (x * np.uint64(0x8D22F6E6)) & _MASK32
    return x


@njit
def nested_uniform_scramble(x, seed):
    """Hash-based Owen scramble of a 32-bit value (Burley 2020, listing 4).

    Bit j (counted from the most significant) is flipped depending only on the bits above
    it, so the map is a bijection of [0, 2³²) that maps every aligned block of 2^m values onto
    an aligned block of 2^m values.
    """
    return reverse_bits32(laine_karras_permutation(reverse_bits32(x), np.uint64(seed) & _MASK32))


@njit
def _u32_to_unit(v, fill_key):
    # 32 scrambled bits plus 21 hashed low bits -> a 53-bit float in [0, 1)
    low = mix64(np.uint64(fill_key) ^ (v * _G1)) >> np.uint64(43)
    return float((v << np.uint64(21)) | low) * _INV53


@njit
def sobol_2d_owen(index, seed_index, seed_x, seed_y):
    """Shuffled, Owen-scrambled 2D Sobol' point (Burley 2020, ``shuffled_scrambled_sobol2d``).

    Parameters
    ----------
    index : int
        Sample index (its low 32 bits are used; the caller folds the rest into the seeds).
    seed_index, seed_x, seed_y : int
        Independent 32-bit keys for the index shuffle and the two coordinate scrambles.

    Returns
    -------
    (u1, u2) : floats in [0, 1)
    """
    i = nested_uniform_scramble(np.uint64(index) & _MASK32, seed_index)
    x = nested_uniform_scramble(sobol_u32(i, 0), seed_x)
    y = nested_uniform_scramble(sobol_u32(i, 1), seed_y)
    return _u32_to_unit(x, seed_x), _u32_to_unit(y, seed_y)


@njit
def sobol_1d_owen(index, seed_index, seed_x):
    """1D version of ``sobol_2d_owen`` (scrambled van der Corput with a shuffled index)."""
    i = nested_uniform_scramble(np.uint64(index) & _MASK32, seed_index)
    x = nested_uniform_scramble(sobol_u32(i, 0), seed_x)
    return _u32_to_unit(x, seed_x)


@njit
def owen_scrambled_radical_inverse(base, a, seed):
    """Owen-scrambled radical inverse (nested uniform digit permutations).

    Notes
    -----
    Digit k (least significant digit of ``a`` first, i.e. the most significant digit of the
    result first) is replaced by π_{k, prefix}(d_k), a Kensler hash permutation keyed by
    (seed, k, the already output digits) [Owen 1995; pbrt-v4]. Leading zero digits are
    permuted too, down to the depth K with base^K >= 2³², so every prefix of up to 2³² points
    keeps the stratification of the unscrambled sequence. Below that depth the remaining
    digits would be scrambled zeros with their own random permutations, i.e. i.i.d. uniform
    digits, and are drawn as one hashed uniform of the remaining width (same distribution,
    fewer hashes). Each single output is then uniform on [0, 1) (for an ideal hash).
    Base 2 (a < 2³²) takes the fast path of ``nested_uniform_scramble`` on the reversed bits
    (Burley 2020), the same scramble as the Sobol' sampler's first dimension.

    Parameters
    ----------
    base : int
        >= 2.
    a : int
        Non-negative index.
    seed : int
        Scramble key (e.g. from ``hash_u64(seed, stream, 0, dim)``).

    Returns
    -------
    float in [0, 1)
    """
    if base == 2 and a < 4294967296:
        k32 = mix64(np.uint64(seed)) & _MASK32
        x = nested_uniform_scramble(reverse_bits32(np.uint64(a)), k32)
        return _u32_to_unit(x, k32)
    inv_base = 1.0 / base
    inv_bm = 1.0
    rev = 0
    key = mix64(np.uint64(seed))
    k = 0
    while a > 0 or inv_bm * 4294967296.0 > 1.0:
        nxt = a // base
        digit = a - nxt * base
        digit = permute_index(digit, base, key)
        rev = rev * base + digit
        inv_bm *= inv_base
        a = nxt
        k += 1
        # next node of the scramble tree: (seed, depth, prefix of output digits)
        key = mix64(np.uint64(seed) ^ (np.uint64(rev) * _G1) ^ (np.uint64(k) * _G2))
    tail = float(mix64(key ^ _G2) >> _S11) * _INV53
    return min((rev + tail) * inv_bm, ONE_MINUS_EPSILON)
