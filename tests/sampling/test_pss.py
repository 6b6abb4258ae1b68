"""Primary-sample-space sampler and Kelemen mutations: column mapping and fallback, large-step
uniformity, the small step's displacement density, symmetry and invariance, and exact
reproduction of a path-tracer and a light sub-path sample from a PSS vector."""
import math

import numpy as np
import pytest

from raylab.core.rng import uniform01
from raylab.sampling import pss
from raylab.sampling.sampler import (SAMPLER_PSS, PSSSampler, make_pss_sampler, make_sampler, pss_column,
                                     sample_1d, sample_2d)
from raylab.sampling.streams import LIGHT_DIM0
from raylab.testing.stats import assert_uniform, sidak_alpha

N_STAT = 5                       # statistical assertions in this file (4 chi-square, 1 z)
ALPHA = sidak_alpha(1e-6, N_STAT)


def _fill(n_chains, n_dims, seed=1):
    return np.random.default_rng(seed).random((n_chains, n_dims))


# ---------------------------------------------------------------------------------------------
# (a) the sampler: mapped columns, fallback
# ---------------------------------------------------------------------------------------------

def test01_make_pss_sampler_and_types():
    u = _fill(3, 10)
    smp = make_pss_sampler(u, seed=5)
    assert smp.kind == SAMPLER_PSS and smp.seed == 5 and smp.u is u     # held by reference
    assert isinstance(smp, PSSSampler) and not hasattr(make_sampler("sobol", 2), "u")
    for bad in (u.astype(np.float32), u[:, ::2], u[0], u.tolist()):
        with pytest.raises(ValueError):
            make_pss_sampler(bad)
    with pytest.raises(ValueError):
        make_pss_sampler(u, seed=-1)
    with pytest.raises(ValueError):
        make_sampler("pss")                # not a user-facing sampler name
    assert [pss_column(d) for d in (0, 1, 5)] == [0, 2, 10]
    assert [pss_column(LIGHT_DIM0 + d) for d in (0, 1, 5)] == [1, 3, 11]


def test02_pss_returns_the_mapped_columns_and_falls_back_beyond():
    n_chains, n_dims, seed = 4, 12, 9
    u = _fill(n_chains, n_dims)
    smp = make_pss_sampler(u, seed=seed)
    for chain in range(n_chains):
        for index in (0, 7):                       # index selects nothing inside the vector
            # camera dims 0..5 -> even columns, light dims -> odd columns
            for d in range(n_dims // 2):
                assert sample_1d(smp, chain, index, d) == u[chain, 2 * d]
                assert sample_1d(smp, chain, index, LIGHT_DIM0 + d) == u[chain, 2 * d + 1]
            for d in range(n_dims // 2 - 1):
                assert sample_2d(smp, chain, index, d) == (u[chain, 2 * d], u[chain, 2 * d + 2])
                assert sample_2d(smp, chain, index, LIGHT_DIM0 + d) == (u[chain, 2 * d + 1],
                                                                        u[chain, 2 * d + 3])
            # beyond the vector: the independent numbers, not whatever lies past the row
            for d in (n_dims // 2, n_dims // 2 + 1, 1000):
                for dim in (d, LIGHT_DIM0 + d):
                    assert sample_1d(smp, chain, index, dim) == uniform01(seed, chain, index, dim)
            # a 2D pair straddling the end: one value from the vector, one independent
            d = n_dims // 2 - 1
            assert sample_2d(smp, chain, index, d) == (u[chain, 2 * d],
                                                       uniform01(seed, chain, index, d + 1))
    # a stream beyond the rows is independent too (no out-of-bounds read)
    for dim in (0, 3, LIGHT_DIM0):
        assert sample_1d(smp, n_chains, 2, dim) == uniform01(seed, n_chains, 2, dim)
    # the kernels see writes into u
    u[1, 4] = 0.125
    assert sample_1d(smp, 1, 0, 2) == 0.125


# ---------------------------------------------------------------------------------------------
# (b) large step
# ---------------------------------------------------------------------------------------------

@pytest.mark.statistical
def test03_large_step_uniform_and_deterministic():
    n_chains, n_dims = 2000, 50
    u = np.empty((n_chains, n_dims))
    for c in range(n_chains):
        pss.large_step(u[c], 3, c, 11)
    assert np.all((u >= 0.0) & (u < 1.0))
    assert_uniform(u.ravel(), bins=64, alpha=ALPHA, what="large-step values")
    # neighbouring coordinates of one vector are not correlated
    assert abs(np.corrcoef(u[:, :-1].ravel(), u[:, 1:].ravel())[0, 1]) < 0.02
    # same counters -> same vector; any other counter -> another vector
    v = np.empty(n_dims)
    pss.large_step(v, 3, 17, 11)
    assert np.array_equal(v, u[17])
    for other in ((4, 17, 11), (3, 18, 11), (3, 17, 12)):
        pss.large_step(v, *other)
        assert not np.any(v == u[17])
    # its own hash domain: not the sampler's independent numbers for the same counters
    assert u[17, 0] != uniform01(3, 17, 11, 0)


# ---------------------------------------------------------------------------------------------
# (c) small step
# ---------------------------------------------------------------------------------------------

def _small_steps(x, seed, iteration, s1=pss.S1, s2=pss.S2):
    out = np.empty_like(x)
    for c in range(x.shape[0]):
        pss.small_step(x[c], out[c], seed, c, iteration, s1, s2)
    return out


@pytest.mark.statistical
def test04_small_step_displacement_density_and_symmetry():
    s1, s2 = pss.S1, pss.S2
    x = _fill(4000, 50, seed=2)
    # start points at the wrap edges too
    x[:100] = 1.0 - 2.0 ** -53
    x[100:200] = 0.0
    x[200:300] = 0.5 * s1
    y = _small_steps(x, 5, 0)
    assert np.all((y >= 0.0) & (y < 1.0))
    w = np.mod(y - x, 1.0)                     # wrapped displacement on the circle
    up = w < 0.5
    dv = np.where(up, w, 1.0 - w)              # |dv|
    assert np.all((dv >= s1 * (1 - 1e-9)) & (dv <= s2 * (1 + 1e-9)))
    # |dv| has p(v) = 1/(v log(s2/s1)) on [s1, s2]: its CDF F(v) = log(v/s1)/log(s2/s1) is uniform
    F = np.clip(np.log(dv / s1) / math.log(s2 / s1), 0.0, 1.0 - 1e-12)
    assert_uniform(F.ravel(), bins=64, alpha=ALPHA, what="CDF of |dv|")
    # symmetric: each sign with probability 1/2 (z-test), the same |dv| law for both signs
    n = up.size
    z = (up.sum() - n / 2) / math.sqrt(n / 4)
    assert abs(z) < 5.5
    assert_uniform(F[~up], bins=32, alpha=ALPHA, what="CDF of |dv| for negative steps")
    # the density on the circle is even in w, T(x->y) = T(y->x): the reverse displacement of a
    # step x->y is 1 - w, which a step from y draws with the same density (checked above); the
    # step is deterministic and in place gives the same result
    z = x.copy()
    for c in range(z.shape[0]):
        pss.small_step(z[c], z[c], 5, c, 0)
    assert np.array_equal(z, y)
    assert not np.array_equal(_small_steps(x, 5, 1), y)
    # custom perturbation sizes
    y2 = _small_steps(x[:500], 5, 0, 0.01, 0.1)
    d2 = np.mod(y2 - x[:500], 1.0)
    d2 = np.minimum(d2, 1.0 - d2)
    assert d2.min() >= 0.01 * (1 - 1e-9) and d2.max() <= 0.1 * (1 + 1e-9)


@pytest.mark.statistical
def test05_small_steps_keep_the_uniform_distribution():
    # many chains from uniform starts, 64 small steps each: still uniform (the proposal is
    # symmetric, so every step is a measure-preserving random rotation of the circle)
    n_chains, n_dims, n_steps = 2000, 8, 64
    x = _fill(n_chains, n_dims, seed=3)
    for it in range(n_steps):
        x = _small_steps(x, 7, it)
    assert np.all((x >= 0.0) & (x < 1.0))
    assert_uniform(x.ravel(), bins=64, alpha=ALPHA, what="states after 64 small steps")


# ---------------------------------------------------------------------------------------------
# (d) real kernels on a PSS vector
# ---------------------------------------------------------------------------------------------

def _row_like_independent(seed, stream, index, n_dims):
    """The PSS row whose columns hold the independent sampler's numbers of those dimensions."""
    row = np.empty(n_dims)
    for col in range(n_dims):
        dim = col // 2 if col % 2 == 0 else LIGHT_DIM0 + col // 2
        row[col] = uniform01(seed, stream, index, dim)
    return row


@pytest.fixture(scope="module")
def cornell():
    from raylab.integrators import registry
    from raylab.integrators.common import scene_features
    from raylab.scene import load
    fr = load("cornell", width=8, height=8)
    params = registry.get("pt-mis").make_params(
        fr, dict(max_depth=6, rr_depth=None, features=scene_features(fr)))
    return fr, params


@pytest.mark.slow
def test06_path_tracer_reproduces_a_path_from_a_pss_vector(cornell):
    from raylab.integrators._pathcommon import path_sample
    fr, params = cornell
    seed, pixel = 4, 8 * 4 + 3
    ref_smp = make_sampler("independent", seed)
    n_dims = 2 * (4 + 7 * 8)                   # every camera dim of a 6-segment path
    differ = 0
    for index in range(16):
        ref = path_sample(fr.arrays, fr.camera, ref_smp, params, pixel, index)
        u = np.zeros((pixel + 1, n_dims))      # the chain's row is the stream (= pixel)
        u[pixel] = _row_like_independent(seed, pixel, index, n_dims)
        got = path_sample(fr.arrays, fr.camera, make_pss_sampler(u, seed), params, pixel, index)
        assert got == ref
        # a short vector: the rest falls back to the same independent numbers
        short = np.ascontiguousarray(u[:, :6])
        assert path_sample(fr.arrays, fr.camera, make_pss_sampler(short, seed), params, pixel, index) == ref
        # independent uniforms in the row: a finite sample of another path
        u[pixel] = _fill(1, n_dims, seed=100 + index)[0]
        other = path_sample(fr.arrays, fr.camera, make_pss_sampler(u, seed), params, pixel, index)
        assert all(math.isfinite(c) for c in other[:3]) and min(other[:3]) >= 0.0
        differ += other != ref
    assert differ >= 12
    assert any(max(path_sample(fr.arrays, fr.camera, ref_smp, params, pixel, i)[:3]) > 0 for i in range(16))


@pytest.mark.slow
def test07_light_subpath_reproduced_from_the_light_columns(cornell):
    # BDPT's light sub-path reads dims from LIGHT_DIM0: the odd columns
    from raylab.integrators.subpath import NF, NI, light_subpath
    fr, params = cornell
    seed, stream, n_max = 6, 3, 6
    ref_smp = make_sampler("independent", seed)
    n_dims = 2 * (5 + 4 * n_max) + 2
    for index in range(8):
        lv0, li0 = np.zeros((n_max, NF)), np.zeros((n_max, NI), dtype=np.int64)
        ref = light_subpath(fr.arrays, ref_smp, stream, index, LIGHT_DIM0, lv0, li0, n_max, 3)
        u = np.zeros((stream + 1, n_dims))
        u[stream] = _row_like_independent(seed, stream, index, n_dims)
        u[stream, 0::2] = 0.5                  # camera columns are not read by a light sub-path
        lv1, li1 = np.zeros((n_max, NF)), np.zeros((n_max, NI), dtype=np.int64)
        got = light_subpath(fr.arrays, make_pss_sampler(u, seed), stream, index, LIGHT_DIM0, lv1, li1,
                            n_max, 3)
        assert got == ref and ref[0] >= 1
        assert np.array_equal(lv0, lv1) and np.array_equal(li0, li1)
