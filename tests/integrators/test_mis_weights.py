"""White-box check of the path tracer's MIS weights (lecture §11: the power heuristic, β = 2).

Both the balance (β = 1) and the power heuristic give unbiased estimators, and on Veach's scene
their variances differ by under 1 %, so no statistical render test can tell them apart. This
test pins the heuristic inside ``pt-mis`` instead: it runs the pure-Python body of the path
loop (``_trace.py_func``, which calls the same compiled light, BSDF and intersection kernels)
with ``power_heuristic`` replaced by an independent β = 2 formula that records every pdf pair,
and requires the compiled ``trace_path`` to give the same radiance, sample by sample. A kernel
that weights with any other formula (β = 1, a swapped pdf pair, a missing selection pmf)
disagrees on the samples whose two pdfs differ; one that bypasses ``power_heuristic`` records
no pdf pair. The known pdf pairs (``tests/sampling/test_mis.py::test01_closed_forms``) pin the
compiled ``power_heuristic`` itself.
"""
import math

import numpy as np
import pytest

import raylab.integrators._pathcommon as pc
from raylab.integrators.common import camera_sample
from raylab.sampling.mis import power_heuristic
from raylab.sampling.sampler import make_sampler
from raylab.scene import load


def _beta2(nf, pf, ng, pg):
    """(nf pf)² / ((nf pf)² + (ng pg)²), written out again (inf = a delta strategy)."""
    a, b = nf * pf, ng * pg
    if math.isinf(a):
        return 1.0
    if a == 0.0 and b == 0.0:
        return 0.0
    return a * a / (a * a + b * b)


def _beta1(nf, pf, ng, pg):
    a, b = nf * pf, ng * pg
    if math.isinf(a):
        return 1.0
    return 0.0 if a + b == 0.0 else a / (a + b)


def _samples(monkeypatch, weight, n_pixels=12, n_index=6, max_depth=3):
    fr = load("cornell-glossy", width=8, height=8)      # area light, Lambertian and glossy lobes
    scene, cam = fr.arrays, fr.camera
    smp = make_sampler("independent", seed=3, spp=n_index)
    calls = []

    def spy(nf, pf, ng, pg):
        calls.append((pf, pg))
        return weight(nf, pf, ng, pg)

    prefix = pc.sample_prefix
    out = []
    for pixel in range(0, 64, 64 // n_pixels):
        for index in range(n_index):
            o, d = camera_sample(cam, smp, pixel, index)
            jit = pc.trace_path(scene, smp, pixel, index, o, d, max_depth, 5, pc.STRATEGY_MIS, 1)
            with monkeypatch.context() as m:
                m.setattr(pc, "power_heuristic", spy)
                # the loop's helpers that weigh, as Python too, so that they call the spy
                m.setattr(pc, "implicit_weight", pc.implicit_weight.py_func)
                m.setattr(pc, "nee_sample", pc.nee_sample.py_func)
                # a compiled uint64 comes back as a Python int, which the next call would type as
                # int64 (and overflow): hand the prefix on as a NumPy uint64
                m.setattr(pc, "sample_prefix", lambda smp, stream, index: np.uint64(prefix(smp, stream, index)))
                py = pc._trace.py_func(scene, smp, pixel, index, o, d, max_depth, 5, pc.STRATEGY_MIS, 1,
                                       False, pc._NO_RECORDS, False)
            out.append((np.array(jit[:3]), np.array(py[:3])))
    return out, calls


def test_the_path_tracer_weighs_with_power_heuristic():
    """The name the path loop calls is the β = 2 function that ``test_mis.py`` pins on known pdf
    pairs (an import of the balance heuristic under that name fails here at once)."""
    assert pc.power_heuristic is power_heuristic
    assert power_heuristic(1.0, 2.0, 1.0, 1.0) == pytest.approx(0.8, abs=1e-15)
    assert power_heuristic(1.0, 1.0, 1.0, 3.0) == pytest.approx(0.1, abs=1e-15)


def test_spy_is_the_power_heuristic():
    for pf, pg in ((2.0, 1.0), (0.3, 0.7), (1e-3, 5.0), (math.inf, 2.0), (0.0, 0.0)):
        assert abs(_beta2(1.0, pf, 1.0, pg) - power_heuristic(1.0, pf, 1.0, pg)) <= 1e-15


def test_pt_mis_weights_are_the_power_heuristic(monkeypatch):
    out, calls = _samples(monkeypatch, _beta2)
    pairs = np.array(calls)
    # both strategies were weighted (shadow rays: pf = light pdf; BSDF hits: pf = BSDF pdf), and
    # on many of them the two pdfs differ enough for β to matter
    assert len(calls) >= 40, len(calls)
    finite = np.isfinite(pairs).all(axis=1) & (pairs > 0).all(axis=1)
    assert np.sum(finite & (np.abs(np.log(pairs[:, 0] / np.where(pairs[:, 1] > 0, pairs[:, 1], 1))) > 0.5)) >= 10
    jit = np.array([j for j, _ in out])
    py = np.array([p for _, p in out])
    assert np.count_nonzero(jit.sum(axis=1)) >= 10            # enough samples carry light
    np.testing.assert_allclose(jit, py, rtol=1e-10, atol=1e-14)


def test_the_check_tells_beta_1_from_beta_2(monkeypatch):
    """Power of the test above: with the balance heuristic in the Python body the compiled
    kernel (β = 2) disagrees on many samples."""
    out, _ = _samples(monkeypatch, _beta1)
    differ = [not np.allclose(j, p, rtol=1e-6, atol=1e-12) for j, p in out]
    assert sum(differ) >= 5, sum(differ)
