"""raylab.literal.sampling: the slide's samplers and frames against raylab.sampling.warp / core.frame."""
import math

import numpy as np

from raylab.core.frame import get_perpendicular as get_perpendicular_kernel
from raylab.literal.sampling import (frame_error, frame_fixed_helper, frame_gram_schmidt, get_perpendicular,
                                     map_sample_to_cosine_distribution, map_samples_to_sphere,
                                     random_cosine_vector_of, random_unit_vector_in_hemisphere_of)
from raylab.sampling.warp import lecture_lobe_frame, warp_sample
from raylab.testing.chi2 import ChiSquareTest, SphericalDomain


def test_map_samples_to_sphere_is_the_kernel():
    u = np.random.default_rng(1).random((500, 2))
    lit = np.array([map_samples_to_sphere(a, b) for a, b in u])
    np.testing.assert_allclose(lit, warp_sample("uniform_sphere", u), atol=1e-15)


def test_cosine_distribution_is_the_kernel():
    u = np.random.default_rng(2).random((500, 2))
    for e in (0.0, 1.0, 20.0):
        lit = np.array([map_sample_to_cosine_distribution(a, b, e) for a, b in u])
        np.testing.assert_allclose(lit, warp_sample("phong_lobe", u, e=e), atol=1e-14)


def test_get_perpendicular_is_the_kernel():
    v = np.random.default_rng(3).normal(size=(300, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    v[:3] = np.eye(3)
    for n in v:
        p = get_perpendicular(tuple(n))
        np.testing.assert_allclose(p, get_perpendicular_kernel(tuple(n)), atol=1e-15)
        assert abs(np.dot(p, n)) < 1e-15
        s, t, nn = frame_gram_schmidt(tuple(n))
        np.testing.assert_allclose(np.cross(s, t), n, atol=1e-14)


def test_fixed_helper_frame_is_the_kernel_and_fails_near_the_helper():
    v = np.random.default_rng(4).normal(size=(100, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    for n in v:
        np.testing.assert_allclose(frame_fixed_helper(tuple(n)), lecture_lobe_frame(tuple(n)), atol=1e-14)
    h = np.array([1.04, 2.93, -0.6234]) / np.linalg.norm([1.04, 2.93, -0.6234])
    near = h + 1e-6 * np.array([0.3, -0.1, 0.2])
    assert frame_error(near[None], "fixed-helper")[0] > 1e-3       # float32: the frame is broken
    assert frame_error(near[None], "gram-schmidt")[0] < 1e-6
    assert not frame_error(h[None], "fixed-helper")[0] < 1e-2        # along the helper: NaN or worse


def test_hemisphere_samplers_chi2():
    n = (0.0, 0.0, 1.0)
    rng = np.random.default_rng(5)

    def uni(u):
        return np.array([random_unit_vector_in_hemisphere_of(n, a, b) for a, b in u])

    def cos(u):
        return np.array([random_cosine_vector_of(n, a, b) for a, b in u])

    # false-failure probability 1e-6 per sampler (alpha of ChiSquareTest.run)
    for f, pdf in ((uni, lambda w: np.where(w[:, 2] > 0, 1 / (2 * math.pi), 0.0)),
                   (cos, lambda w: np.where(w[:, 2] > 0, w[:, 2] / math.pi, 0.0))):
        t = ChiSquareTest(SphericalDomain(), f, pdf, sample_count=60_000, res=16, seed=int(rng.integers(1 << 30)))
        assert t.run(alpha=1e-6), t.message
