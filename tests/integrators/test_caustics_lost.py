"""Shadow rays alone lose caustics; MIS brings them back (Lecture §10 "куда делись каустики?").

The ``caustic`` scene (= shared/scenes/caustic.xml) focuses a small area light through a glass
ball onto the floor. A caustic path is light → glass → glass → floor → camera. ``pt-nee`` gathers
light at the floor with a shadow ray, which the glass blocks, and after the first diffuse vertex
no longer counts lights that BSDF-sampled rays run into, so the caustic is black. ``pt-mis``
counts those hits (weighted against the light-sampling pdf) and keeps it.

The caustic's position is computed from the geometry, not from an image: a ball lens focuses a
distant light on the line from the light through the ball's centre, which meets the floor
(y = 0) at (0.294, 0, 0.294); the test region is the pixels within 1.5 pixels of its projection.
"""
import pathlib

import numpy as np
import pytest
from scipy import stats

from raylab.bench.metrics import block_mean, block_se
from raylab.camera import project
from raylab.render import render
from raylab.scene import load
from raylab.testing.stats import image_mean_and_se

RES = 32
SPP = 256
# pt-mis: BATCHES independent renders of BATCH_SPP each, compared by batch means. The caustic
# (a small light seen through glass) is so heavy-tailed that the per-pixel standard errors stay
# too small even at 2048 spp (z spread 1.65 over 30 seeds, measured; 1.5–2.3 at 256 spp), while
# the spread of 16 batch means is honest: the batch t-statistic has 15 degrees of freedom.
# Over 30 seeds its spread was 1.27 (1.07 expected for t(15): the heavy tail is not all gone;
# 1.45 with 256 spp per batch, ``benchmarks/caustic_calibration.py``). With the bound at t(15)'s
# 1e-6 quantile (7.9), a t statistic that much wider fails with probability 7e-6 (3e-5 at 1.45);
# the batch se is ≈ 3.6 % of the caustic, so an error of 30 % of it fails.
BATCHES = 16
BATCH_SPP = 128
Z_MAX = float(stats.t.isf(0.5e-6, BATCHES - 1))     # two-sided 1e-6 for a t(15) statistic: 7.9


def caustic_mask(cam):
    c = np.array([-1.0, 2.2, -1.0])          # light centre (caustic.xml)
    s = np.array([0.0, 0.5, 0.0])            # ball centre
    d = s - c
    focus = s + d * (s[1] / -d[1])           # the line light -> centre at y = 0
    ok, fx, fy = project(cam, tuple(focus))
    assert ok
    yy, xx = np.mgrid[0:cam.height, 0:cam.width] + 0.5
    return (xx - fx) ** 2 + (yy - fy) ** 2 <= 1.5 ** 2


def pt_mis_runs(fr, seed):
    return [render(fr, integrator="pt-mis", spp=BATCH_SPP, seed=seed * BATCHES + j, progress=False)
            for j in range(BATCHES)]


def batch_region_means(runs, mask):
    return np.array([r.image[mask].mean() for r in runs])


def reference_region(shared_dir):
    """Mitsuba's mean over the caustic region and its standard error."""
    ref = np.load(pathlib.Path(shared_dir) / "refs" / "caustic_ref.npy").astype(np.float64)
    se = np.load(pathlib.Path(shared_dir) / "refs" / "caustic_ref_se.npy").astype(np.float64)
    k = ref.shape[0] // RES
    rb, rs = block_mean(ref, k), block_se(se, k)
    mask = caustic_mask(load("caustic", width=RES, height=RES).camera)
    return image_mean_and_se(rb[mask], rs[mask])        # a pixel's channels counted once


def caustic_z(runs, mask, ref):
    """Batch-means statistic (mean of the batches − reference) / sqrt(s²/B + se_ref²)."""
    b = batch_region_means(runs, mask)
    return float((b.mean() - ref[0]) / np.hypot(b.std(ddof=1) / np.sqrt(b.size), ref[1]))


@pytest.fixture(scope="module")
def renders():
    fr = load("caustic", width=RES, height=RES)
    mask = caustic_mask(fr.camera)
    out = {"pt-nee": render(fr, integrator="pt-nee", spp=SPP, seed=21, progress=False),
           "pt-mis": pt_mis_runs(fr, 21)}
    return mask, out


def region_mean(res, mask):
    return image_mean_and_se(res.image[mask], res.stderr[mask])


def test_mask_covers_a_few_pixels(renders):
    mask, _ = renders
    assert 4 <= mask.sum() <= 12


@pytest.mark.statistical
def test_pt_nee_loses_the_caustic_and_pt_mis_keeps_it(renders, shared_dir):
    mask, out = renders
    nee, _ = region_mean(out["pt-nee"], mask)
    b = batch_region_means(out["pt-mis"], mask)
    mis, mis_se = b.mean(), b.std(ddof=1) / np.sqrt(b.size)
    ref, _ = reference_region(shared_dir)
    # pt-mis keeps all of it (the old bound accepted a quarter of it): within 35 % of Mitsuba's,
    # with a batch-means se ≤ 5 % (measured ≈ 3.6 %), so 35 % is beyond 7 se
    assert abs(mis / ref - 1.0) < 0.35 and mis_se < 0.05 * ref, \
        f"pt-mis caustic {mis:.4f} ± {mis_se:.4f} vs Mitsuba {ref:.4f}"
    assert nee < 0.05 * ref, f"pt-nee kept the caustic: {nee:.4f} vs Mitsuba {ref:.4f}"


@pytest.mark.statistical
def test_pt_mis_caustic_matches_mitsuba(renders, shared_dir):
    """The caustic pt-mis keeps is the right one: the batch-means t-statistic against Mitsuba's
    region mean within the t(15) quantile at 1e-6 two-sided (``benchmarks/caustic_calibration.py``
    measures its spread over other seeds)."""
    mask, out = renders
    ref = reference_region(shared_dir)
    z = caustic_z(out["pt-mis"], mask, ref)
    b = batch_region_means(out["pt-mis"], mask)
    assert abs(z) < Z_MAX, f"pt-mis caustic {b.mean():.4f} vs Mitsuba {ref[0]:.4f} ± {ref[1]:.4f}: t = {z:.2f}"
