"""Counter-based RNG: reference values, uniformity, independence of neighbours, thread invariance."""
import numba
import numpy as np
import pytest
from numba import prange
from scipy import stats

from raylab._jit import njit, pjit, set_threads
from raylab.core.rng import hash_prefix, hash_u64, permute_index, uniform01, uniform01_at, uniform_array
from raylab.testing.stats import assert_uniform, sidak_alpha

M64 = (1 << 64) - 1
N_STAT = 12                      # statistical assertions in this file (Šidák)
ALPHA = sidak_alpha(1e-6, N_STAT)


def _mix_ref(z):
    z &= M64
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & M64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & M64
    return z ^ (z >> 31)


def _hash_ref(seed, stream, index, dim):
    """Pure-Python restatement of the documented construction."""
    h = _mix_ref(seed ^ 0x5851F42D4C957F2D)
    h = _mix_ref(h ^ ((stream * 0x9E3779B97F4A7C15) & M64))
    h = _mix_ref(h ^ ((index * 0xC2B2AE3D27D4EB4F) & M64))
    return _mix_ref(h ^ ((dim * 0x165667B19E3779F9) & M64))


def test01_hash_matches_documented_construction():
    for c in [(0, 0, 0, 0), (1, 2, 3, 4), (2 ** 40, 7, 2 ** 33 + 5, 123), (12345, 2 ** 62, 1, 0)]:
        h = int(hash_u64(*c))
        assert h == _hash_ref(*c)
        assert uniform01(*c) == (h >> 11) * 2.0 ** -53


def test01b_prefix_then_dimension_is_the_same_number():
    """``hash_prefix`` + ``uniform01_at`` (the mutations' fast path) is ``uniform01`` exactly."""
    for seed, stream, index in [(0, 0, 0), (1, 2, 3), (2 ** 62 + 5, 2 ** 43 + 9, 2 ** 33), (12345, 7, 1)]:
        h = np.uint64(hash_prefix(seed, stream, index))     # a Python int above 2⁶³ does not fit int64
        for dim in (0, 1, 5, 91, 2 ** 16 + 3):
            assert uniform01_at(h, dim) == uniform01(seed, stream, index, dim)


def test02_range_and_determinism():
    a = uniform_array(3, 10000, 4)
    assert a.dtype == np.float64 and a.shape == (10000, 4)
    assert np.all(a >= 0.0) and np.all(a < 1.0)
    assert np.array_equal(a, uniform_array(3, 10000, 4))
    assert not np.array_equal(a, uniform_array(4, 10000, 4))
    # a sub-range computed on its own is the same numbers: results depend only on the counters
    assert np.array_equal(a[500:700], uniform_array(3, 200, 4, start=500))
    assert uniform_array(3, 1, 4, start=9999)[0, 3] == a[9999, 3] == uniform01(3, 0, 9999, 3)


def test03_bad_input_is_a_value_error():
    with pytest.raises(ValueError, match="seed"):
        uniform_array(-1, 10)
    with pytest.raises(ValueError, match="n must be an integer"):
        uniform_array(0, 10.5)
    with pytest.raises(ValueError, match="ndim"):
        uniform_array(0, 10, 0)


@njit
def _fill_serial(out, seed):
    for i in range(out.shape[0]):
        for d in range(out.shape[1]):
            out[i, d] = uniform01(seed, i % 97, i, d)


@pjit
def _fill_prange(out, seed):
    for i in prange(out.shape[0]):
        for d in range(out.shape[1]):
            out[i, d] = uniform01(seed, i % 97, i, d)


def test04_bit_identical_across_thread_counts():
    n = 200_000
    ref = np.empty((n, 3))
    _fill_serial(ref, 11)
    try:
        for threads in (1, 2):
            set_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
            out = np.empty((n, 3))
            _fill_prange(out, 11)
            assert np.array_equal(out.view(np.uint64), ref.view(np.uint64))
            assert np.array_equal(uniform_array(11, n, 3, parallel=True), uniform_array(11, n, 3, parallel=False))
    finally:
        set_threads(None)
    # reversed call order gives the same numbers
    rev = np.array([uniform01(11, i % 97, i, 1) for i in range(999, -1, -1)])[::-1]
    assert np.array_equal(rev, ref[:1000, 1])


def test05_permute_index_is_a_permutation():
    for n in (1, 2, 3, 7, 64, 100, 1000, 4097):
        for key in (0, 1, 0xDEADBEEF, 2 ** 40 + 3):
            p = np.array([permute_index(i, n, key) for i in range(n)])
            assert np.array_equal(np.sort(p), np.arange(n)), (n, key)


@pytest.mark.statistical
def test06_permutation_positions_are_uniform():
    # where element 0 lands, over many keys, is uniform on [0, n)
    n = 10
    pos = np.array([permute_index(0, n, k) for k in range(20000)])
    counts = np.bincount(pos, minlength=n)
    assert stats.chisquare(counts).pvalue > ALPHA


@pytest.mark.statistical
def test07_uniformity_1d():
    u = uniform_array(2024, 1_000_000, 1)[:, 0]
    assert_uniform(u, bins=1000, alpha=ALPHA, what="uniform01")
    assert stats.kstest(u[:200_000], "uniform").pvalue > ALPHA


def _pairs(kind, n):
    i = np.arange(n)
    if kind == "index":
        a = uniform_array(5, n + 1, 1)[:, 0]
        return a[:-1], a[1:]
    if kind == "dim":
        a = uniform_array(5, n, 2)
        return a[:, 0], a[:, 1]
    if kind == "stream":
        a = uniform_array(5, n, 1, stream=0)[:, 0]
        b = uniform_array(5, n, 1, stream=1)[:, 0]
        return a, b
    a = uniform_array(5, n, 1)[:, 0]
    b = uniform_array(6, n, 1)[:, 0]
    assert kind == "seed" and i.size == n
    return a, b


@pytest.mark.statistical
@pytest.mark.parametrize("kind", ["index", "dim", "stream", "seed"])
def test08_neighbouring_counters_are_independent(kind):
    # 2D chi-square of (u(c), u(c+1)) for neighbouring values of one counter, and correlation
    n = 400_000
    a, b = _pairs(kind, n)
    assert_uniform(np.column_stack([a, b]), bins=50, alpha=ALPHA, what=f"pairs along {kind}")
    r = np.corrcoef(a, b)[0, 1]
    z = r * np.sqrt(n)
    assert 2 * stats.norm.sf(abs(z)) > ALPHA, f"correlation along {kind}: r = {r:.2e}"


@pytest.mark.statistical
def test09_every_output_bit_is_fair():
    n = 100_000
    h = np.array([hash_u64(1, 0, i, 0) for i in range(0, n)], dtype=np.uint64)
    bits = ((h[:, None] >> np.arange(64, dtype=np.uint64)[None, :]) & np.uint64(1)).sum(axis=0)
    z = (bits - n / 2) / np.sqrt(n / 4)
    p = 2 * stats.norm.sf(np.abs(z))
    assert p.min() > sidak_alpha(ALPHA, 64), f"bit {int(p.argmin())} is biased: z = {z[p.argmin()]:.2f}"
