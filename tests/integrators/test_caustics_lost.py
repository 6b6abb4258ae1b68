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
import numpy as np
import pytest

from raylab.bench.metrics import block_mean, block_se
from raylab.camera import project
from raylab.render import render
from raylab.scene import load

RES = 32
SPP = 256


def caustic_mask(cam):
    c = np.array([-1.0, 2.2, -1.0])          # light centre (caustic.xml)
    s = np.array([0.0, 0.5, 0.0])            # ball centre
    d = s - c
    focus = s + d * (s[1] / -d[1])           # the line light -> centre at y = 0
    ok, fx, fy = project(cam, tuple(focus))
    assert ok
    yy, xx = np.mgrid[0:cam.height, 0:cam.width] + 0.5
    return (xx - fx) ** 2 + (yy - fy) ** 2 <= 1.5 ** 2


@pytest.fixture(scope="module")
def renders():
    fr = load("caustic", width=RES, height=RES)
    mask = caustic_mask(fr.camera)
    out = {name: render(fr, integrator=name, spp=SPP, seed=21, progress=False) for name in ("pt-nee", "pt-mis")}
    return mask, out


def region_mean(res, mask):
    x = res.image[mask]
    return float(x.mean()), float(np.sqrt(np.sum(res.stderr[mask] ** 2)) / x.size)


def test_mask_covers_a_few_pixels(renders):
    mask, _ = renders
    assert 4 <= mask.sum() <= 12


@pytest.mark.statistical
def test_pt_nee_loses_the_caustic_and_pt_mis_keeps_it(renders):
    mask, out = renders
    nee, _ = region_mean(out["pt-nee"], mask)
    mis, mis_se = region_mean(out["pt-mis"], mask)
    # measured (seed 21): pt-mis ≈ 2.0 (the Mitsuba reference is 2.0), pt-nee ≈ 0.01
    assert mis > 0.5, f"pt-mis lost the caustic: region mean {mis:.4f} ± {mis_se:.4f}"
    assert nee < 0.05 * mis, f"pt-nee kept the caustic: {nee:.4f} vs pt-mis {mis:.4f}"


@pytest.mark.statistical
def test_pt_mis_caustic_matches_mitsuba(renders, shared_dir):
    """The caustic pt-mis keeps is the right one: region mean within noise of Mitsuba's."""
    mask, out = renders
    ref = np.load(shared_dir / "refs" / "caustic_ref.npy").astype(np.float64)
    se = np.load(shared_dir / "refs" / "caustic_ref_se.npy").astype(np.float64)
    k = ref.shape[0] // RES
    rb, rs = block_mean(ref, k), block_se(se, k)
    r_mean = float(rb[mask].mean())
    r_se = float(np.sqrt(np.sum(rs[mask] ** 2)) / rs[mask].size)
    mis, mis_se = region_mean(out["pt-mis"], mask)
    z = (mis - r_mean) / np.hypot(mis_se, r_se)
    # heavy-tailed (a small light seen through glass): a wide two-sided bound, still ~5 σ
    assert abs(z) < 6.0, f"pt-mis caustic {mis:.4f} ± {mis_se:.4f} vs Mitsuba {r_mean:.4f} ± {r_se:.4f}: z = {z:.2f}"
    nee, _ = region_mean(out["pt-nee"], mask)
    assert nee < 0.05 * r_mean
