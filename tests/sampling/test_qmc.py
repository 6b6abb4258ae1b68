"""Low-discrepancy sequences and the Sampler interface: closed forms, net properties,
uniformity, decorrelation of dimensions, unbiasedness, and measured convergence slopes."""
import numpy as np
import pytest

from raylab.core.rng import uniform01
from raylab.sampling import qmc
from raylab.sampling.sampler import (SAMPLER_NAMES, Sampler, make_sampler, sample_1d, sample_2d,
                                     sample_points)
from raylab.testing.stats import assert_mean_close, assert_uniform, loglog_slope, sidak_alpha

N_STAT = 4 * 4 + 4 + 1          # statistical assertions in this file
ALPHA = sidak_alpha(1e-6, N_STAT)


def test01_radical_inverse_closed_forms():
    assert [qmc.radical_inverse(2, i) for i in range(5)] == [0.0, 0.5, 0.25, 0.75, 0.125]
    assert np.allclose([qmc.radical_inverse(3, i) for i in range(5)], [0, 1 / 3, 2 / 3, 1 / 9, 4 / 9])
    assert qmc.halton(5, 2) == qmc.radical_inverse(5, 5)
    assert qmc.PRIMES[:6].tolist() == [2, 3, 5, 7, 11, 13] and qmc.PRIMES.size == qmc.N_PRIMES


def test02_sobol_closed_forms_and_bits():
    s0 = [int(qmc.sobol_u32(i, 0)) / 2 ** 32 for i in range(8)]
    s1 = [int(qmc.sobol_u32(i, 1)) / 2 ** 32 for i in range(8)]
    assert s0 == [0, 0.5, 0.25, 0.75, 0.125, 0.625, 0.375, 0.875]
    assert s1 == [0, 0.5, 0.75, 0.25, 0.625, 0.125, 0.375, 0.875]
    for x in (0, 1, 0x80000000, 0x12345678, 0xFFFFFFFF):
        assert int(qmc.reverse_bits32(x)) == int(f"{x:032b}"[::-1], 2)


def _sobol1_by_bits(a):
    """Dimension 1 of Sobol' as its definition: the ⊕ of v_k over the set bits k of a."""
    v, r = 0x80000000, 0
    while a:
        if a & 1:
            r ^= v
        a >>= 1
        v ^= v >> 1
    return r


def test02b_sobol_dimension_1_table_is_the_bit_loop():
    rng = np.random.default_rng(5)
    cases = [0, 1, 2, 255, 256, 0xFF00FF00, 0x80000000, 0xFFFFFFFF] + rng.integers(0, 2 ** 32, 2000).tolist()
    for a in cases:
        assert int(qmc.sobol_u32(a, 1)) == _sobol1_by_bits(int(a)), hex(int(a))
    # the index's bits above 32 are ignored, as for dimension 0
    assert int(qmc.sobol_u32(2 ** 32 + 7, 1)) == _sobol1_by_bits(7)


def _is_net(x, y, m):
    """Every elementary interval 2^-a x 2^-(m-a) holds exactly one of the 2^m points."""
    for a in range(m + 1):
        ix = np.floor(x * 2 ** a).astype(np.int64)
        iy = np.floor(y * 2 ** (m - a)).astype(np.int64)
        if np.unique(ix * 2 ** (m - a) + iy).size != 2 ** m:
            return False
    return True


def test03_nets_survive_shuffling_and_scrambling():
    for m in (4, 7, 10):
        i = np.arange(2 ** m)
        x = np.array([qmc.sobol_u32(j, 0) for j in i], dtype=np.float64) / 2 ** 32
        y = np.array([qmc.sobol_u32(j, 1) for j in i], dtype=np.float64) / 2 ** 32
        assert _is_net(x, y, m)
        for key in (1, 12345):
            p = np.array([qmc.sobol_2d_owen(j, key, key * 7 + 1, key * 13 + 5) for j in i])
            assert _is_net(p[:, 0], p[:, 1], m)
        # the scrambled index of an aligned block stays an aligned block
        s = np.array([qmc.nested_uniform_scramble(j, 99) for j in i], dtype=np.int64)
        assert np.unique(s >> m).size == 1 and np.unique(s).size == 2 ** m
    # the Sobol sampler: every dimension pair of one stream is a net, for any dim
    smp = make_sampler("sobol", 3)
    pts = sample_points(smp, 256, 6, stream=17)
    for d in (0, 2, 4):
        assert _is_net(pts[:, d], pts[:, d + 1], 8)


def test04_owen_radical_inverse_keeps_strata():
    for base, m in ((2, 8), (3, 5), (7, 3)):
        n = base ** m
        for key in (0, 5, 2 ** 40):
            x = np.array([qmc.owen_scrambled_radical_inverse(base, i, key) for i in range(n)])
            assert np.all((x >= 0) & (x < 1))
            assert np.unique(np.floor(x * n)).size == n     # one point per 1/b^m interval
    smp = make_sampler("stratified", 1, spp=12)              # 3 x 4 strata, jittered
    p = sample_points(smp, 12, 2, stream=4)
    assert np.unique(np.floor(p[:, 0] * 3) * 4 + np.floor(p[:, 1] * 4)).size == 12
    assert np.unique(np.floor(sample_points(make_sampler("stratified", 1, spp=7), 7, 1)[:, 0] * 7)).size == 7


def test05_sampler_construction_and_determinism():
    with pytest.raises(ValueError, match="unknown sampler"):
        make_sampler("latin")
    with pytest.raises(ValueError, match="spp"):
        make_sampler("stratified", 0, spp=0)
    with pytest.raises(ValueError, match="seed"):
        make_sampler("sobol", -3)
    with pytest.raises(ValueError, match="Sampler"):
        sample_points((1, 0, 4), 8)
    for name, kind in SAMPLER_NAMES.items():
        smp = make_sampler(name, 42, spp=16)
        assert isinstance(smp, Sampler) and smp.kind == kind
        a = sample_points(smp, 64, 5, stream=9)
        assert np.array_equal(a, sample_points(smp, 64, 5, stream=9))
        assert np.array_equal(a[10:20], sample_points(smp, 10, 5, stream=9, start=10))
        assert a[3, 2] == sample_2d(smp, 9, 3, 2)[0] and a[3, 4] == sample_1d(smp, 9, 3, 4)
        assert not np.array_equal(a, sample_points(make_sampler(name, 43, spp=16), 64, 5, stream=9))
        assert np.all((a >= 0) & (a < 1))
    # Halton beyond the prime table: independent numbers, as documented
    h = make_sampler("halton", 8)
    assert sample_1d(h, 2, 3, qmc.N_PRIMES + 5) == uniform01(8, 2, 3, qmc.N_PRIMES + 5)
    assert sample_1d(make_sampler("independent", 8), 2, 3, 7) == uniform01(8, 2, 3, 7)


def _many_streams(smp, streams, n, ndim):
    return np.stack([sample_points(smp, n, ndim, stream=s) for s in range(streams)])


@pytest.mark.statistical
@pytest.mark.parametrize("name", list(SAMPLER_NAMES))
def test06_uniform_and_decorrelated_across_dimensions(name):
    # 1024 streams x 64 samples x 5 dims; chi-square of 1D / 2D projections, including
    # pairs of different dimension pairs, which a shared stratum order would correlate
    smp = make_sampler(name, 2, spp=64)
    p = _many_streams(smp, 1024, 64, 5).reshape(-1, 5)
    assert_uniform(p[:, 4], bins=200, alpha=ALPHA, what=f"{name} dim 4")
    assert_uniform(p[:, 0:2], bins=40, alpha=ALPHA, what=f"{name} dims 0,1")
    assert_uniform(p[:, [0, 2]], bins=40, alpha=ALPHA, what=f"{name} dims 0,2")
    assert_uniform(p[:, [1, 4]], bins=40, alpha=ALPHA, what=f"{name} dims 1,4")


def _f4(p):
    # smooth test integrand on [0,1]^4 with exact integral 1
    return (np.pi / 2) * np.sin(np.pi * p[:, 0]) * 2 * p[:, 1] * np.exp(p[:, 2] - 0.5) / \
        (2 * np.sinh(0.5)) * (1.5 - p[:, 3]) * 1.0


@pytest.mark.statistical
@pytest.mark.parametrize("name", list(SAMPLER_NAMES))
def test07_unbiased_across_streams(name):
    # per-stream estimates of a 4D integral, including samples beyond spp (a second round)
    smp = make_sampler(name, 5, spp=32)
    est = np.array([_f4(sample_points(smp, 48, 4, stream=s)).mean() for s in range(2000)])
    assert_mean_close(est, None, 1.0, alpha=ALPHA, what=f"{name} estimate")


SLOPES = {}


def _rmse_curve(name, ns, streams=64):
    exact = (np.e - 1.0) * 2.0 / np.pi
    out = []
    for n in ns:
        smp = make_sampler(name, 7, spp=int(n))
        e = np.array([(np.exp(q[:, 0]) * np.cos(0.5 * np.pi * q[:, 1])).mean()
                      for q in (sample_points(smp, int(n), 2, stream=s) for s in range(streams))]) - exact
        out.append(np.sqrt(np.mean(e * e)))
    return np.array(out)


@pytest.mark.statistical
def test08_qmc_converges_faster_than_independent():
    """RMSE slope vs N on a smooth 2D integrand (64 randomisations, N = 16 ... 4096)."""
    ns = 2 ** np.arange(4, 13)
    for name in SAMPLER_NAMES:
        SLOPES[name] = loglog_slope(ns, _rmse_curve(name, ns))
    print("measured RMSE slopes:", {k: round(v, 3) for k, v in SLOPES.items()})
    assert -0.62 < SLOPES["independent"] < -0.38, SLOPES
    assert SLOPES["stratified"] < -0.85, SLOPES
    assert SLOPES["halton"] < -0.85, SLOPES
    assert SLOPES["sobol"] < -1.15, SLOPES
