"""raylab.literal.path: the slides' TracePath (Algorithms 2, 3, 4) against pt-uniform, pt-cosine, pt-nee.

Both render :func:`raylab.literal.scene.box_scene` (with a lamp large enough that the estimators'
tails are tame at 128 samples per pixel) at 16×12; each quadrant's mean (all channels) is
z-tested, literal against fast, with both standard errors: 4 quadrants × 3 algorithms = 12 tests
at a Šidák-corrected total false-failure probability of 1e-5.
"""
import math

import numpy as np
import pytest

from raylab.literal.path import mitsuba_max_depth, render_literal
from raylab.literal.scene import box_scene, to_raylab
from raylab.render import render
from raylab.testing.stats import sidak_alpha
from scipy import stats

W, H, MAX_DEPTH = 16, 12, 4
ALPHA = sidak_alpha(1e-5, 12)


def _blocks(img, se, by=6, bx=8):
    """Means of by×bx pixel blocks (over channels) and their standard errors."""
    h, w = img.shape[0] // by, img.shape[1] // bx
    m = img.reshape(h, by, w, bx, 3).mean(axis=(1, 3, 4))
    s = np.sqrt((se.reshape(h, by, w, bx, 3) ** 2).sum(axis=(1, 3, 4))) / (by * bx * 3)
    return m.ravel(), s.ravel()


@pytest.mark.statistical
@pytest.mark.parametrize("algorithm,integrator", [("uniform", "pt-uniform"), ("cosine", "pt-cosine"),
                                                  ("shadow", "pt-nee")])
def test_trace_path_agrees_with_kernel(algorithm, integrator):
    scene = box_scene(emission=4.0, lamp=1.0)
    img, se = render_literal(scene, W, H, 128, algorithm, MAX_DEPTH, seed=11)
    fast = render(to_raylab(scene, W, H, mitsuba_max_depth(algorithm, MAX_DEPTH)), integrator=integrator,
                  spp=512, seed=11, progress=False)
    a, sa = _blocks(img, se)
    b, sb = _blocks(fast.image, fast.stderr)
    z = (a - b) / np.sqrt(sa ** 2 + sb ** 2)
    zmax = stats.norm.isf(ALPHA / 2)
    assert np.all(np.abs(z) < zmax), f"{algorithm}: block z-scores {np.round(z, 2)} (limit {zmax:.2f})"


@pytest.mark.statistical
def test_slide_errata_show():
    scene = box_scene()
    # Algorithm 2 as printed (no 1/pdf): with MAX_DEPTH = 2 (direct light only) and the same random
    # numbers, every sample whose camera ray misses the lamp is exactly half the right one
    right, _ = render_literal(scene, 8, 6, 8, "uniform", 2, seed=3)
    slide, _ = render_literal(scene, 8, 6, 8, "uniform", 2, seed=3, slide=True)
    no_lamp = right.max(axis=2) < 12.0 / 8                       # no sample of the pixel saw Le = 12
    assert no_lamp.sum() > 30 and slide[no_lamp].sum() > 0
    np.testing.assert_allclose(slide[no_lamp], right[no_lamp] / 2, rtol=1e-12)
    # Algorithm 4 as printed: the lamp seen from the camera is black, and without max(0, cos)
    # the ceiling above the lamp gets negative light
    img, _ = render_literal(scene, 16, 12, 4, "shadow", 2, seed=3)
    img_s, _ = render_literal(scene, 16, 12, 4, "shadow", 2, seed=3, slide=True)
    lamp = img.max(axis=2) > 12.0 / 4 * 0.9
    assert lamp.sum() > 0 and np.all(img_s[lamp].max(axis=1) < 1.0)
    assert img.min() >= 0.0 and img_s.min() < 0.0
