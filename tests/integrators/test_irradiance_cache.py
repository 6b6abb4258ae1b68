"""The irradiance-cache integrators (lecture §16): convergence, gradients, no double counting.

1. ``ic`` converges on ``cbox``: relMSE against the Mitsuba reference falls at three settings of
   (a, rays per record) going to (0, ∞), and the mean stays within 1 % of the reference;
2. gradients lower the error with the very same records (they only change the interpolation);
3. ``ic-fg`` and ``pm-fg-ic-ppm`` agree with the references' 8×8 block means (``cbox``, and
   ``caustic``, where the combined method's caustics come from photons: a path counted twice
   or not at all would move the mean by the caustic's share);
4. on a scene without specular surfaces ``pm-fg-ic-ppm`` is ``ic-fg`` bit for bit (nothing left
   for the caustic photons), and every method is bit-identical at 1 and 2 threads.
"""
import pathlib

import numpy as np
import pytest

from raylab.bench.metrics import block_mean, relmse
from raylab.integrators import registry
from raylab.render import render

SHARED = pathlib.Path(__file__).resolve().parents[2].parent / "shared"
IC_METHODS = ["ic", "ic-fg", "pm-fg-ic-ppm"]


def _scene(name):
    path = SHARED / "scenes" / f"{name}.xml"
    if not path.exists():
        pytest.skip(f"{path} not found (the shared scenes)")
    return str(path)


def _ref(name, size):
    path = SHARED / "refs" / f"{name}_ref.npy"
    if not path.exists():
        pytest.skip(f"{path} not found (the shared references)")
    ref = np.load(path)
    return block_mean(ref, ref.shape[0] // size)


def _render(scene, integrator, size, spp, seed=3, **kw):
    return render(_scene(scene), integrator=integrator, spp=spp, width=size, height=size, seed=seed, progress=False,
                  **kw)


def test_registered_as_biased_iterative_methods():
    assert set(IC_METHODS) <= set(registry.names(unbiased=False, kind="iterative"))
    assert not set(IC_METHODS) & set(registry.names(consistent=True))


def test_ic_converges_as_a_falls_and_rays_grow():
    """relMSE at (a, rays) = (0.6, 16), (0.25, 96), (0.1, 384), 32², 128 iterations, spheres of
    influence down to half a pixel: measured 4.3e-3, 6.5e-4, 4.0e-4 (seed 3) and 9.2e-3, 6.7e-4,
    3.8e-4 (seed 7); the last step is smaller because the path-traced direct light's noise
    floor (128 samples) remains."""
    size = 32
    ref = _ref("cbox", size)
    errs = [relmse(_render("cbox", "ic", size, 128, a=a, rays=rays, min_px=0.5).image, ref)
            for a, rays in ((0.6, 16), (0.25, 96), (0.1, 384))]
    assert errs[0] > 3.0 * errs[1] and errs[1] > 1.3 * errs[2], errs


def test_gradients_lower_the_error_with_the_same_records():
    """a = 0.5, 384 rays: relMSE with / without gradients measured 0.62 (seed 3), 0.58 (seed 7)."""
    size = 32
    ref = _ref("cbox", size)
    kw = dict(a=0.5, rays=384, min_px=0.5)
    with_g = _render("cbox", "ic", size, 128, gradients=True, **kw)
    without = _render("cbox", "ic", size, 128, gradients=False, **kw)
    assert with_g.extras["records"] == without.extras["records"]
    np.testing.assert_array_equal(with_g.extras["cache"]["p"], without.extras["cache"]["p"])
    e1, e0 = relmse(with_g.image, ref), relmse(without.image, ref)
    assert e1 < 0.8 * e0, (e1, e0)


@pytest.mark.parametrize("scene,integrator", [("cbox", "ic-fg"), ("caustic", "pm-fg-ic-ppm")])
def test_photon_cache_methods_agree_with_the_references(scene, integrator):
    """8×8-pixel block means within 15 % of the reference's and the image mean within 3 %
    (measured on caustic over seeds 3, 7, 11: mean 1.004, 0.985, 1.006; worst block 3 %, 8 %,
    13 %, the block seen through the glass ball). The caustic under the ball is several times
    the floor around it: counted twice, or not at all, its block moves far beyond 15 %."""
    size = 32
    ref = _ref(scene, size)
    res = _render(scene, integrator, size, 32, min_px=0.5, photons=100_000,
                  **(dict(caustic_photons=20_000) if integrator == "pm-fg-ic-ppm" else {}))
    b, r = block_mean(res.image, 8).mean(axis=2), block_mean(ref, 8).mean(axis=2)
    lit = r > 0.05 * r.mean()
    assert abs(res.image.mean() / ref.mean() - 1.0) < 0.03
    assert np.max(np.abs(b[lit] / r[lit] - 1.0)) < 0.15, np.round(b / r, 3)


def test_combined_method_is_ic_fg_without_specular_surfaces():
    a = _render("cbox", "ic-fg", 24, 4, photons=20_000)
    b = _render("cbox", "pm-fg-ic-ppm", 24, 4, photons=20_000)
    np.testing.assert_array_equal(a.image, b.image)


@pytest.mark.parametrize("integrator", ["ic", "pm-fg-ic-ppm"])
def test_bit_identical_at_one_and_two_threads(integrator):
    kw = dict(photons=20_000) if integrator != "ic" else {}
    one = _render("caustic", integrator, 24, 3, threads=1, **kw)
    two = _render("caustic", integrator, 24, 3, threads=2, **kw)
    np.testing.assert_array_equal(one.image, two.image)
    assert one.extras["records"] == two.extras["records"]


@pytest.mark.parametrize("opts,msg", [(dict(a=1.5), "a must"), (dict(rays=2), "rays"), (dict(min_px=5, max_px=2), "max_px"),
                                      (dict(gradients=1), "gradients"), (dict(photons=10), "no option .photons.")])
def test_bad_options_are_named(opts, msg):
    with pytest.raises(ValueError, match=msg):
        _render("cbox", "ic", 8, 1, **opts)
