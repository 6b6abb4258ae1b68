"""raylab.literal.lobes: the slides' lobe choice against the lecture material's Numba sampler (kt > 0)."""
import math
import warnings

import numpy as np

from raylab.literal.lobes import (DIFFUSE, SPECULAR, TRANSMISSION, choose_lobe_max_rgb, choose_lobe_scalar,
                                  sample_lecture_material)
from raylab.materials.bsdf import bsdf_sample_batch
from raylab.materials.params import lecture
from raylab.scene import Scene

KD, KS, KT, ETA = (0.5, 0.3, 0.1), (0.2, 0.2, 0.25), (0.25, 0.4, 0.3), 1.5


def _arrays(kd, ks, kt):
    s = Scene("lobes")
    s.add_sphere((0, 0, 0), 1.0, material=lecture(kd, ks, 0.0, kt, ETA))
    s.look_at((0, 0, 3), (0, 0, 0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")            # no emitters: only the material is used
        arrays = s.freeze().arrays
    return arrays, int(arrays.prim_mat[0])


def test_scalar_rule_equals_max_rgb_for_grey():
    for xi in np.random.default_rng(0).random(200):
        lobe, w = choose_lobe_scalar(0.4, 0.3, 0.2, xi)
        lobe2, w2 = choose_lobe_max_rgb((0.4,) * 3, (0.3,) * 3, (0.2,) * 3, xi)
        assert lobe == lobe2
        np.testing.assert_allclose(w2, (w,) * 3, rtol=1e-14)
    assert choose_lobe_scalar(0.4, 0.3, 0.2, 0.5, slide=True)[1] == 1.0      # the slide's weight: too bright


def test_literal_sampler_is_the_kernel_sample_by_sample():
    arrays, m = _arrays(KD, KS, KT)
    rng = np.random.default_rng(7)
    u = rng.random((3000, 3))
    n = (0.0, 0.0, 1.0)
    for ang, side in ((30.0, 1.0), (70.0, -1.0)):            # from above, and from inside the glass
        wo = (math.sin(math.radians(ang)), 0.0, side * math.cos(math.radians(ang)))
        ok, wi, weight, pdf, delta, eta = bsdf_sample_batch(arrays, m, wo, n, n, u, 0)
        counts = {DIFFUSE: 0, SPECULAR: 0, TRANSMISSION: 0}
        for i in range(len(u)):
            lobe, wi_l, w_l = sample_lecture_material(KD, KS, KT, ETA, wo, *u[i])
            counts[lobe] += 1
            assert ok[i]
            assert delta[i] == (lobe != DIFFUSE)
            if side > 0 or lobe != DIFFUSE:
                np.testing.assert_allclose(wi[i], wi_l, atol=1e-12)
            else:                                           # the kernel's frame below the surface is
                np.testing.assert_allclose(wi[i, 2], wi_l[2], atol=1e-12)   # mirrored in y (Duff et al.)
                np.testing.assert_allclose(np.hypot(*wi[i, :2]), np.hypot(*wi_l[:2]), atol=1e-12)
            np.testing.assert_allclose(weight[i], w_l, rtol=1e-12)
        assert min(counts.values()) > 100                   # every lobe ran, the transmission one too


def test_mean_weight_is_the_albedo():
    # E[weight] = kd + ks + kt per channel for the max-RGB rule (radiance scaling off: mode 1)
    rng = np.random.default_rng(8)
    n = 200_000
    xi = rng.random(n)
    w = np.array([choose_lobe_max_rgb(KD, KS, KT, x)[1] for x in xi])
    albedo = np.add(np.add(KD, KS), KT)
    se = w.std(axis=0, ddof=1) / math.sqrt(n)
    z = (w.mean(axis=0) - albedo) / se
    assert np.all(np.abs(z) < 5.3), z                      # |z| > 5.3: p ≈ 1e-7 per channel
