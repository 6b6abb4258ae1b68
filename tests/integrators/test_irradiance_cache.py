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
    size = 32
    ref = _ref("cbox", size)
    errs = []
    for a, rays in ((0.6, 16), (0.25, 96), (0.1, 512)):
        res = _render("cbox", "ic", size, 64, a=a, rays=rays)
        errs.append(relmse(res.image, ref))
        assert abs(res.image.mean() / ref.mean() - 1.0) < 0.01 if rays == 512 else True
    assert errs[0] > 1.5 * errs[1] > 2.25 * errs[2], errs


def test_gradients_lower_the_error_with_the_same_records():
    size = 32
    ref = _ref("cbox", size)
    kw = dict(a=0.5, rays=512, spp=64)
    with_g = _render("cbox", "ic", size, gradients=True, **kw)
    without = _render("cbox", "ic", size, gradients=False, **kw)
    assert with_g.extras["records"] == without.extras["records"]
    np.testing.assert_array_equal(with_g.extras["cache"]["p"], without.extras["cache"]["p"])
    e1, e0 = relmse(with_g.image, ref), relmse(without.image, ref)
    assert e1 < 0.8 * e0, (e1, e0)


@pytest.mark.parametrize("scene,integrator,tol", [("cbox", "ic-fg", 0.06), ("cbox", "pm-fg-ic-ppm", 0.06),
                                                  ("caustic", "pm-fg-ic-ppm", 0.08)])
def test_photon_cache_methods_agree_with_the_references(scene, integrator, tol):
    """8×8 block means within ``tol`` of the reference's (relative, over blocks brighter than 5 %
    of the mean), and the image mean within 2 %."""
    size = 32
    ref = _ref(scene, size)
    res = _render(scene, integrator, size, 32, photons=100_000)
    b, r = block_mean(res.image, 8).mean(axis=2), block_mean(ref, 8).mean(axis=2)
    lit = r > 0.05 * r.mean()
    assert abs(res.image.mean() / ref.mean() - 1.0) < 0.02
    assert np.max(np.abs(b[lit] / r[lit] - 1.0)) < tol, np.max(np.abs(b[lit] / r[lit] - 1.0))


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
