"""Every registered unbiased integrator agrees with Mitsuba 3's cbox reference and with pt-mis.

The integrators come from the registry (``registry.names(unbiased=True)``): a new unbiased method
is tested here without touching this file. Iterative methods (light tracing, BDPT) report a
standard error from batch means over their iterations.

The renders are small (the reference's k×k block mean is what a W/k × H/k box-filtered render
estimates, shared/refs/README.md) and compared at 8×8 blocks: per block and channel
z = (x − ref) / sqrt(se_x² + se_ref²) with both standard errors, where se_x comes from the
render's own sum of squares. A block pools 1024–32768 samples, so the block means are close to
normal even for the heavy-tailed estimators (pt-uniform, pt-cosine find the small light rarely);
single pixels at 64 spp are not (a pixel whose few lucky samples are missing has a tiny estimated
se and an absurd z), which is why the test does not use per-pixel z.

Thresholds: |z| <= Z_MAX = 5.5 for each of the 8·8·3 block z-scores and each of the 3 global
(whole-image) z-scores of every comparison. For normal z the false-failure probability of one
comparison is below 192 · 3.8e-8 ≈ 7e-6; the mean of z² over the 192 blocks must lie in
[0.4, 2.2] (a 192-dof χ²/192 leaves that range with probability < 1e-9). A missing 1/π, a wrong
pdf or dropped MIS weights move the global z by tens of standard errors.
"""
import math
import warnings

import numpy as np
import pytest

from raylab.bench.metrics import block_mean, block_se
from raylab.integrators import registry
from raylab.render import render
from raylab.scene import load
from raylab.testing.stats import image_mean_and_se

Z_MAX = 5.5
MEAN_Z2 = (0.4, 2.2)
BLOCKS = 8                       # compare on an 8×8 grid of blocks
# (resolution, spp): about 1, 1, 16 and 32 samples·1024 per block; the implicit-only tracers need
# more because they find the small light rarely (their block means are heavy-tailed below that);
# iterative methods: 256 iterations at 32² (a camera sample and a light path per pixel each)
SLOW_TO_FIND_THE_LIGHT = {"pt-cosine": (8, 16384), "pt-uniform": (8, 32768)}


def _budget(name):
    if name in SLOW_TO_FIND_THE_LIGHT:
        return SLOW_TO_FIND_THE_LIGHT[name]
    if getattr(registry.get(name).method, "metropolis", False):
        # a chain's splats correlate neighbouring pixels, so per-pixel errors do not add up to a
        # block's: render at the block grid itself, one pixel per block (tests/integrators/test_mlt.py)
        return (BLOCKS, 1024)
    return (32, 256) if registry.get(name).kind == "iterative" else (32, 64)


def _opts(name):
    # pssmlt's image is b̂ times the chains' splats, so every block shares b̂'s relative error (1.5 %
    # over BDPT with the default 8 192 bootstrap paths a group, measured): a common shift that the
    # per-block statistics below, which take the blocks as independent, do not allow for. Four
    # times the bootstrap in all makes it a small part of each block's error, and 64 groups give
    # the error estimate 63 degrees of freedom (as tests/integrators/test_mlt.py does). Measured
    # for pssmlt-bdpt, seeds 15, 1, 2, 3: mean z² 0.63 / 1.61 / 0.59 / 0.73; with the defaults
    # (32 groups of 8 192) 2.65 / 3.33 / 1.11 / 0.90, global z −3.0 at seed 15 from b̂ alone.
    if getattr(registry.get(name).method, "bootstrap_normalised", False):
        return dict(bootstrap=32768, groups=64)
    return {}


UNBIASED = registry.names(unbiased=True)
BUDGET = {name: _budget(name) for name in UNBIASED}
SEEDS = {name: 11 + i for i, name in enumerate(UNBIASED)}          # independent renders


@pytest.fixture(scope="module")
def cbox(shared_dir):
    return load(str(shared_dir / "scenes" / "cbox.xml"))


@pytest.fixture(scope="module")
def reference(shared_dir):
    ref = np.load(shared_dir / "refs" / "cbox_ref.npy").astype(np.float64)
    se = np.load(shared_dir / "refs" / "cbox_ref_se.npy").astype(np.float64)
    k = ref.shape[0] // BLOCKS
    return block_mean(ref, k), block_se(se, k)


@pytest.fixture(scope="module")
def renders(cbox):
    out = {}
    for name, (res, spp) in BUDGET.items():
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)     # no non-finite samples
            r = render(cbox, integrator=name, spp=spp, width=res, height=res, seed=SEEDS[name], progress=False,
                       **_opts(name))
        k = res // BLOCKS
        out[name] = (block_mean(r.image, k), block_se(r.stderr, k), r)
    return out


def _zscores(x, se_x, y, se_y):
    return (x - y) / np.sqrt(se_x ** 2 + se_y ** 2)


def _check(name, x, se_x, y, se_y):
    z = _zscores(x, se_x, y, se_y)
    zg = (x.sum((0, 1)) - y.sum((0, 1))) / np.sqrt((se_x ** 2).sum((0, 1)) + (se_y ** 2).sum((0, 1)))
    msg = (f"{name}: block z mean {z.mean():+.3f}, mean z² {np.mean(z * z):.3f}, max |z| {np.abs(z).max():.2f}; "
           f"global z per channel {np.round(zg, 2)}")
    assert np.all(np.abs(zg) <= Z_MAX), msg
    assert np.all(np.abs(z) <= Z_MAX), msg
    assert MEAN_Z2[0] <= np.mean(z * z) <= MEAN_Z2[1], msg
    return z


def test_standard_error_images_are_positive(renders):
    for name, (x, se, r) in renders.items():
        assert np.all(np.isfinite(r.image)) and np.all(r.stderr >= 0.0), name
        assert np.all(se > 0.0), f"{name}: a block with zero standard error"
        assert r.bad_samples == 0, f"{name}: {r.bad_samples} non-finite samples"


@pytest.mark.statistical
@pytest.mark.parametrize("name", sorted(BUDGET))
def test_agrees_with_mitsuba_reference(name, renders, reference):
    x, se, _ = renders[name]
    _check(f"{name} vs Mitsuba cbox", x, se, *reference)


@pytest.mark.statistical
@pytest.mark.parametrize("name", [n for n in UNBIASED if n != "pt-mis"])
def test_agrees_with_pt_mis(name, renders):
    x, se, _ = renders[name]
    y, se_y, _ = renders["pt-mis"]
    _check(f"{name} vs pt-mis", x, se, y, se_y)


def test_a_biased_render_is_caught(renders, reference):
    """The check has power: 3 % too dark (a typical wrong-pdf size) fails it."""
    x, se, _ = renders["pt-mis"]
    with pytest.raises(AssertionError):
        _check("pt-mis × 0.97", 0.97 * x, 0.97 * se, *reference)


# ---- delta and mixed materials: no reference needed, the variants must agree with each other ----

def _delta_scene(res=32):
    """Glass, mirror, plastic and the lecture's mirror + refraction material on a diffuse floor
    under a constant sky (a large light, so every variant finds the caustics it can)."""
    from raylab.materials.params import conductor, dielectric, diffuse, lecture, plastic
    from raylab.scene import Scene
    from raylab.scene.transform import rotate, scale
    s = Scene("delta-mix", width=res, height=res)
    s.add_rectangle(rotate((1, 0, 0), -90) @ scale(4.0), material=diffuse((0.7, 0.6, 0.5)))
    s.add_sphere((-0.6, 0.5, 0.0), 0.5, material=dielectric(1.5, 1.0))
    s.add_sphere((0.6, 0.5, -0.3), 0.5, material=conductor((0.9, 0.8, 0.7)))
    s.add_sphere((0.1, 0.3, 0.8), 0.3, material=plastic((0.2, 0.4, 0.7)))
    s.add_sphere((1.0, 0.25, 0.9), 0.25, material=lecture((0.3, 0.1, 0.1), (0.2, 0.2, 0.2), 0.0, (0.4, 0.4, 0.4)))
    s.set_environment((0.8, 0.9, 1.0))
    s.look_at((0.0, 1.8, 3.5), (0.0, 0.4, 0.0), fov=45.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")                 # no area lights: intended
        return s.freeze()


@pytest.mark.statistical
def test_delta_materials_agree_and_pt_nee_loses_their_caustics():
    fr = _delta_scene()
    runs = {name: render(fr, integrator=name, spp=spp, seed=seed, progress=False)
            for name, spp, seed in (("pt-mis", 256, 1), ("pt-nee", 256, 2), ("pt-cosine", 256, 3),
                                    ("pt-uniform", 512, 4))}
    k = 32 // BLOCKS
    y, sy = block_mean(runs["pt-mis"].image, k), block_se(runs["pt-mis"].stderr, k)
    for name in ("pt-cosine", "pt-uniform"):
        x, sx = block_mean(runs[name].image, k), block_se(runs[name].stderr, k)
        exact = (sx == 0) & (sy == 0)                     # sky blocks: exactly the environment in both
        assert np.allclose(x[exact], y[exact], rtol=1e-12)
        z = (x - y)[~exact] / np.sqrt(sx ** 2 + sy ** 2)[~exact]
        assert np.abs(z).max() <= Z_MAX and MEAN_Z2[0] <= np.mean(z * z) <= MEAN_Z2[1], \
            (name, np.abs(z).max(), np.mean(z * z))
    # the sky seen through the glass and in the mirror from the floor is a caustic: pt-nee misses it
    (x, sx), (y, sy) = (image_mean_and_se(runs[k].image, runs[k].stderr) for k in ("pt-nee", "pt-mis"))
    assert (y - x) / math.hypot(sx, sy) > 10.0
