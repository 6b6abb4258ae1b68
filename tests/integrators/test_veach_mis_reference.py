"""pt-mis on Veach's MIS scene (``shared/scenes/veach_mis.xml``: four rough-conductor plates of
increasing roughness under four sphere lights of decreasing size) against Mitsuba 3's reference
(``shared/refs/veach_mis_ref.npy``, 19 584 spp), compared in blocks like the Cornell box in
``test_path_agreement.py``: the only check of glossy materials under sphere lights against
Mitsuba.

The render is 48×32 at 256 spp, box-filtered, so each of its pixels estimates the mean of an
8×8 block of the 384×256 reference; both are pooled further into a 12×8 grid of blocks of
4096 render samples each. Per block and channel z = (x − ref) / sqrt(se_x² + se_ref²).
Thresholds: every |z| ≤ 5.5 over the 288 block z-scores and the 3 whole-image z-scores
(false failure < 300 · 3.8e-8 ≈ 1e-5 for normal block means) and mean z² in [0.4, 2.2] (a
288-dof χ²/288 leaves that range with probability < 1e-12).
"""
import warnings

import numpy as np
import pytest

from raylab.bench.metrics import block_mean, block_se
from raylab.render import render
from raylab.scene import load

Z_MAX = 5.5
MEAN_Z2 = (0.4, 2.2)
W, H, SPP = 48, 32, 256
GRID = (8, 12)                     # blocks (rows, columns)


@pytest.fixture(scope="module")
def compared(shared_dir):
    ref = np.load(shared_dir / "refs" / "veach_mis_ref.npy").astype(np.float64)
    ref_se = np.load(shared_dir / "refs" / "veach_mis_ref_se.npy").astype(np.float64)
    fr = load(str(shared_dir / "scenes" / "veach_mis.xml"))
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        r = render(fr, integrator="pt-mis", spp=SPP, width=W, height=H, seed=31, progress=False)
    kr = ref.shape[0] // GRID[0]
    k = H // GRID[0]
    assert ref.shape[1] // kr == GRID[1] and W // k == GRID[1]
    return (block_mean(r.image, k), block_se(r.stderr, k), block_mean(ref, kr), block_se(ref_se, kr), r)


def _check(x, sx, y, sy):
    z = (x - y) / np.sqrt(sx ** 2 + sy ** 2)
    zg = (x.sum((0, 1)) - y.sum((0, 1))) / np.sqrt((sx ** 2).sum((0, 1)) + (sy ** 2).sum((0, 1)))
    msg = (f"block z mean {z.mean():+.3f}, mean z² {np.mean(z * z):.3f}, max |z| {np.abs(z).max():.2f}; "
           f"global z {np.round(zg, 2)}, ratio {x.sum() / y.sum():.4f}")
    assert np.all(np.abs(zg) <= Z_MAX), msg
    assert np.all(np.abs(z) <= Z_MAX), msg
    assert MEAN_Z2[0] <= np.mean(z * z) <= MEAN_Z2[1], msg


@pytest.mark.statistical
def test_pt_mis_agrees_with_mitsuba_on_veach_mis(compared):
    x, sx, y, sy, r = compared
    assert r.bad_samples == 0 and np.all(sx > 0)
    _check(x, sx, y, sy)


def test_the_comparison_has_power(compared):
    """A render 3 % too dark fails the same check (measured: mean z² 4.4, max |z| 8.2; the
    whole-image z is dominated by the directly seen lights and moves only by ~2)."""
    x, sx, y, sy, _ = compared
    with pytest.raises(AssertionError):
        _check(0.97 * x, 0.97 * sx, y, sy)
