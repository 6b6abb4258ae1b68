"""``sample_1d_at`` / ``sample_2d_at`` (one hash of the counters per sample, one mix per number)
give exactly the numbers of ``sample_1d`` / ``sample_2d``, for every sampler."""
import numpy as np
import pytest
from numba import njit

from raylab.sampling.sampler import (make_pss_sampler, make_sampler, sample_1d, sample_1d_at, sample_2d,
                                     sample_2d_at, sample_prefix)


@njit(cache=False)
def _mismatches(smp, streams, indices, dims):
    bad = 0
    for s in streams:
        for i in indices:
            pre = sample_prefix(smp, s, i)
            for d in dims:
                if sample_1d_at(smp, pre, s, i, d) != sample_1d(smp, s, i, d):
                    bad += 1
                a = sample_2d_at(smp, pre, s, i, d)
                b = sample_2d(smp, s, i, d)
                if a[0] != b[0] or a[1] != b[1]:
                    bad += 1
    return bad


@pytest.mark.parametrize("name", ["independent", "stratified", "halton", "sobol", "pss"])
def test_prefixed_numbers_are_the_samplers_numbers(name):
    if name == "pss":
        smp = make_pss_sampler(np.random.default_rng(1).random((8, 12)), seed=5)
    else:
        smp = make_sampler(name, seed=5, spp=16)
    streams = np.array([0, 1, 7, 12345, 1 << 40], dtype=np.int64)
    indices = np.array([0, 1, 15, 16, 1000, (1 << 33) + 5], dtype=np.int64)   # the Sobol' keys use bits ≥ 32
    dims = np.array([0, 1, 4, 10, 63, 1 << 16, (1 << 16) - 1], dtype=np.int64)
    if name == "pss":
        streams = np.array([0, 3, 7], dtype=np.int64)
    assert _mismatches(smp, streams, indices, dims) == 0
