"""``pssmlt`` and ``erpt`` (lecture §13): options, exactness, determinism, Mitsuba references.

The furnaces of ``test_light_transport.py`` and the cbox comparison of ``test_path_agreement.py``
are generated for these methods too (they are registered as unbiased and iterative); this file
adds what is particular to Metropolis sampling.

Standard errors: an iteration of ``erpt`` is an independent run (its own pilot, its own chains), so
the spread of the iteration images is an honest standard error per pixel (batch means over
independent runs). ``pssmlt``'s chains persist across iterations, so its error is the spread of
its independent groups of chains (``groups``, each with its own bootstrap): the Mitsuba comparison
runs it with 64 groups, so that its z has 63 degrees of freedom. Inside a run a chain's splats
land on neighbouring pixels, so the errors of the pixels of a block cannot be added as if
independent: the comparisons with the references render at the block grid itself — one pixel of the render is one block of the
reference (exact for the box filter, shared/refs/README.md) — so that a pixel's own error is the
block's. The white furnace's sphere mean, which pools many correlated pixels, gets its error
from independent renders.

Thresholds as in ``test_path_agreement.py``: |z| <= 5.5 per block and channel and for the global
z, mean z² in [0.4, 2.2]; z uses the render's standard error from 128 iterations (ERPT) or 64
groups (pssmlt): a t distribution with 127 (63) degrees of freedom, whose tail at 5.5 is 3e-7
(8e-7) per value, ≈ 1e-4 (2e-4) per comparison of 288 values.
"""
import math
import warnings

import numpy as np
import pytest
from scipy import stats

from raylab.integrators import registry
from raylab.render import render
from raylab.scene import load

METHODS = ["pssmlt", "pssmlt-bdpt", "erpt"]
Z_MAX = 5.5
MEAN_Z2 = (0.4, 2.2)
# options that give both methods a comparable amount of work per iteration on a tiny film
REF_OPTS = {"pssmlt": dict(mutations=64, groups=64, bootstrap=8192),
            "pssmlt-bdpt": dict(mutations=64, groups=64, bootstrap=8192),
            "erpt": dict(samples=16, chains_per_sample=1.0, chain_length=8)}


# ---- 1. options ---------------------------------------------------------------------------------

@pytest.mark.parametrize("name,opts", [
    ("pssmlt", dict(large_step=1.5)), ("pssmlt", dict(mutations=0)), ("pssmlt", dict(s1=0.1, s2=0.05)),
    ("pssmlt", dict(chains="many")), ("pssmlt", dict(expected_values=1)), ("pssmlt", dict(chain_length=3)),
    ("pssmlt", dict(groups=1)), ("pssmlt", dict(groups=8, chains=4)), ("pssmlt", dict(bidirectional=1)),
    ("pssmlt-bdpt", dict(bidirectional=False)), ("pssmlt-bdpt", dict(large_step=-0.1)),
    ("erpt", dict(chain_length=0)), ("erpt", dict(lens=2.0)), ("erpt", dict(large_step=0.3)),
    ("erpt", dict(chains_per_sample=0.0))])
def test01_bad_options_are_clear_errors(name, opts):
    with pytest.raises(ValueError, match=name):
        render("cornell", integrator=name, spp=1, width=8, height=8, progress=False, **opts)


def test02_registered_as_unbiased_iterative_methods():
    for name in METHODS:
        integ = registry.get(name)
        assert integ.unbiased and integ.kind == "iterative" and integ.method.metropolis


# ---- 2. exactness -------------------------------------------------------------------------------

@pytest.mark.parametrize("name,opts", [("pssmlt", {}), ("pssmlt-bdpt", {}), ("erpt", dict(chains_per_sample=1.0))])
def test03_closed_furnace_of_one_segment_is_exact(name, opts):
    """Inside an emitting sphere with max_depth = 1 every path has L = Le: f is constant, so
    b̂ = f exactly, every proposal is accepted and every iteration deposits exactly Le per pixel
    on average (ERPT: with one chain per sample, ⌊ξ + 1⌋ = 1). The image mean is exact to
    rounding; single pixels are only exact in expectation (they count visits)."""
    fr = load("furnace", albedo=0.5, emission=0.5, width=12, height=12)
    res = render(fr, integrator=name, spp=4, seed=2, max_depth=1, progress=False, **opts)
    np.testing.assert_allclose(res.batch_means, 0.5, rtol=1e-12)
    acc = [v for k, v in res.extras.items() if k.startswith("acceptance") and not math.isnan(v)]
    assert acc and all(a == 1.0 for a in acc), res.extras


@pytest.mark.statistical
@pytest.mark.parametrize("name", METHODS)
def test04_white_furnace_sphere(name):
    """A Lambertian sphere (a = 0.5) under a constant sky L = 1: the sphere's mean is 0.5, with
    the standard error from 12 independent renders (the sphere pools correlated pixels), which
    must be below 1 % so that a bias can show; the sky is 1 within its own errors."""
    from tests.integrators.test_furnace import _sphere_masks
    fr = load("furnace-env", albedo=0.5, radiance=1.0, width=24, height=24)
    on, sky = _sphere_masks(fr)
    opts = {"erpt": dict(chains_per_sample=2.0)}.get(name, {})
    runs = [render(fr, integrator=name, spp=8, seed=40 + k, progress=False, **opts).image for k in range(12)]
    sph = np.array([img[on].mean() for img in runs])
    top = np.array([img[sky].mean() for img in runs])
    crit = float(stats.t.isf(0.5e-6, len(runs) - 1))
    for vals, exact, what in ((sph, 0.5, "sphere"), (top, 1.0, "sky")):
        se = vals.std(ddof=1) / math.sqrt(vals.size)
        assert abs(vals.mean() - exact) <= crit * se and se < 0.01 * exact, (name, what, vals.mean(), se)


# ---- 3. determinism ------------------------------------------------------------------------------

# pssmlt: 2 groups of 4 chains, 2048 steps each per iteration (8 segments), continued in iteration 2
@pytest.mark.parametrize("name,opts", [("pssmlt", dict(mutations=64, chains=8, groups=2)),
                                       ("pssmlt-bdpt", dict(mutations=64, chains=8, groups=2)),
                                       ("erpt", dict(chain_length=300, chains_per_sample=0.5))])
def test05_bit_identical_at_1_and_2_threads(name, opts, monkeypatch):
    """Long chains (flushed in segments of 256 steps) and, for ERPT, chains run in batches of 8:
    the same image at 1 and 2 threads, another one for another seed."""
    import raylab.integrators.erpt as erpt
    monkeypatch.setattr(erpt, "MAX_BATCH_RECORDS", 8 * 256)
    fr = load("cornell", width=16, height=16)
    a = render(fr, integrator=name, spp=2, seed=4, threads=1, progress=False, **opts)
    b = render(fr, integrator=name, spp=2, seed=4, threads=2, progress=False, **opts)
    assert np.array_equal(a.image, b.image) and np.array_equal(a.stderr, b.stderr)
    c = render(fr, integrator=name, spp=2, seed=5, threads=2, progress=False, **opts)
    assert not np.array_equal(a.image, c.image)
    assert repr(a.extras) == repr(b.extras)
    if name.startswith("pssmlt"):       # the chains persisted: two iterations' steps each
        assert a.extras["mutations_per_chain"] == 2 * a.extras["mutations_per_chain_per_iteration"] == 4096


def test05b_bidirectional_chains_redo_a_step_that_does_not_fit(monkeypatch):
    """Over BDPT a state has several records: a chain stops before a step whose records do not
    fit its slice or whose state does not fit its slot, the buffers grow and the step is redone
    from its own numbers. Starting from one-record slots and 4-record slices (steps redone until
    both have grown, segments of a few steps) the chains make exactly the same steps as with the
    defaults; the image differs only by the rounding of the current state's weight, flushed at
    other steps."""
    import raylab.integrators._mltbdpt as mb
    fr = load("cornell", width=16, height=16)
    opts = dict(mutations=16, chains=8, groups=2, seed=4, progress=False)
    a = render(fr, integrator="pssmlt-bdpt", spp=2, **opts)
    monkeypatch.setattr(mb, "SLOT0", 1)
    monkeypatch.setattr(mb, "SEGMENT_RECORDS", 4)
    b = render(fr, integrator="pssmlt-bdpt", spp=2, **opts)
    assert repr(a.extras) == repr(b.extras)
    np.testing.assert_allclose(b.image, a.image, rtol=1e-12, atol=1e-15)


# ---- 4. Mitsuba references -----------------------------------------------------------------------

@pytest.mark.statistical
@pytest.mark.parametrize("scene", ["cbox", "veach_mis"])
@pytest.mark.parametrize("name", METHODS)
def test06_agrees_with_mitsuba_in_blocks(shared_dir, name, scene):
    """Blocks of 32×32 reference pixels (an 8×8 grid on cbox, 12×8 on veach_mis), rendered as
    the pixels of a W/32 × H/32 film, 128 iterations."""
    ref = np.load(shared_dir / "refs" / f"{scene}_ref.npy").astype(np.float64)
    se = np.load(shared_dir / "refs" / f"{scene}_ref_se.npy").astype(np.float64)
    H, W, _ = ref.shape
    k = 32
    refb = ref.reshape(H // k, k, W // k, k, 3).mean((1, 3))
    seb = np.sqrt((se ** 2).reshape(H // k, k, W // k, k, 3).sum((1, 3))) / k ** 2
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        res = render(str(shared_dir / "scenes" / f"{scene}.xml"), integrator=name, spp=128, width=W // k,
                     height=H // k, seed=17, progress=False, **REF_OPTS[name])
    x, sx = res.image, res.stderr
    assert np.all(sx > 0)
    z = (x - refb) / np.sqrt(sx ** 2 + seb ** 2)
    zg = (x.sum((0, 1)) - refb.sum((0, 1))) / np.sqrt((sx ** 2).sum((0, 1)) + (seb ** 2).sum((0, 1)))
    msg = (f"{name} vs Mitsuba {scene}: mean z² {np.mean(z * z):.3f}, max |z| {np.abs(z).max():.2f}, "
           f"global z {np.round(zg, 2)}")
    assert np.abs(z).max() <= Z_MAX and np.all(np.abs(zg) <= Z_MAX), msg
    assert MEAN_Z2[0] <= np.mean(z * z) <= MEAN_Z2[1], msg
    # the acceptance rates are reported and are probabilities
    rates = [v for key, v in res.extras.items() if key.startswith("acceptance")]
    assert rates and all(0.0 < v < 1.0 for v in rates), res.extras
