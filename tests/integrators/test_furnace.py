"""Furnace tests: scenes whose radiance is known in closed form, for every per-pixel unbiased
integrator of the registry (the iterative ones get the same furnaces, tested with batch means, in
``test_light_transport.py``).

* **White furnace** (built-in ``furnace-env``): a convex one-sided Lambertian sphere of albedo a
  under a constant environment L. A ray leaving the sphere never meets it again, so every pixel
  that sees only the sphere is a·L and every pixel that sees only the sky is L; with a = 1 the
  sphere disappears into the background (Mitsuba/pbrt's white-furnace test).
* **Closed furnace** (built-in ``furnace`` and a cube built here): the camera inside a closed
  surface that emits Le and reflects with albedo ρ everywhere. Then L = Le·Σ_{i<k} ρ^i for paths
  of at most k segments, L = Le/(1 − ρ) unlimited — which also checks Mitsuba's max_depth
  convention (1 = directly visible emitters only, 2 = direct light, ...) and that Russian
  roulette adds no bias.

Each render is compared with the exact value (``check_furnace``), in blocks: the masked pixels,
in raster order, are pooled into blocks of ``BLOCK`` pixels (16 × 64 = 1024 samples), whose means
are close to normal even for the heavy-tailed estimators (single pixels at 64 spp are not: their
se is 1.4–1.9× too small for a normal test, and a pixel whose samples are all equal gets a
rounding se of ~1e-9). Per render:

* every block z = (x̄_b − L)/se_b within the two-sided normal quantile Šidák-corrected to a total
  1e-6 over the blocks; a block whose pixels all have zero variance must be exact;
* the error itself bounded, whatever its se: |image mean − L| ≤ 55 % of L and the standard
  error of the image mean ≤ 10 % of L (a correct render meets the first bound but at 5.5 se;
  pt-nee's shadow rays to the cube's own faces have a 1/d² tail at the edges, which over 30
  seeds once lifted that se to 3.9 %, typically 0.2–0.8 %) (a diverging estimator, e.g. pt-uniform without Lambert's 1/π, reads 1e22
  with an se of 1e9: its z is small, but neither bound holds);
* the standard errors calibrated: the mean of z² over the blocks within the χ²(n)/n quantiles at
  1e-7 on each side (a doubled or halved se fails it).

``benchmarks/furnace_calibration.py`` reruns these statistics over many seeds and reports the
spread of z, the tail fractions and how often a render fails.
"""
import warnings

import numpy as np
import pytest
from scipy import stats

from raylab.camera import camera_rays
from raylab.integrators import registry
from raylab.materials.params import diffuse
from raylab.render import render
from raylab.scene import Scene, SceneWarning, load
from raylab.testing.stats import image_mean_and_se, sidak_alpha

PT = registry.names(unbiased=True, kind="pixel")     # iterative methods: test_light_transport.py
ALPHA = 1e-6              # per render, over its block z-scores
ALPHA_Z2 = 1e-7           # each side of the mean-z² range
BLOCK = 16                # pixels per block (1024 samples at 64 spp)
MAX_REL_ERROR = 0.55       # |image mean − L| / L: 5.5 se at the largest se allowed
MAX_REL_SE = 0.10


def block_stats(res, mask, expected, region=None):
    """Pool the masked pixels (raster order) into blocks of ``BLOCK``; returns the block means,
    their standard errors and a mask of blocks with zero variance (which must then be exact).

    The se of a block is sqrt(σ²/N_b) with σ² the per-sample variance pooled over a *region* of
    ``region`` consecutive blocks (default: all of them), rebuilt from each pixel's mean m and se
    (Σx² = (n − 1)·n·se² + n·m²). In a furnace every pixel of a region has the same sample
    distribution (the closed sphere and the white furnace are symmetric; the cube's varies
    slowly over its faces, so it uses bands of a few blocks), and the pooled σ² is accurate. A
    block's own sample variance is not: with Russian roulette 97 % of the samples are one value
    and the rest a long tail, so a block that drew few tail samples has a low mean *and* a low
    se (|z| ≈ 7 in 1 of 144 blocks of 1024 samples, measured). It also makes pixels whose few
    samples are all equal harmless."""
    x = res.image[mask]                          # (P, 3)
    se = res.stderr[mask]
    n = res.spp[mask].astype(np.float64)[:, None]
    if np.array_equal(x[:, 0], x[:, 1]) and np.array_equal(x[:, 0], x[:, 2]):
        x, se = x[:, :1], se[:, :1]              # a grey scene: the channels are one sample, not three
    p = (x.shape[0] // BLOCK) * BLOCK
    c = x.shape[1]
    s1 = (n * x)[:p].reshape(-1, BLOCK, c).sum(axis=1)
    s2 = ((n - 1.0) * n * se * se + n * x * x)[:p].reshape(-1, BLOCK, c).sum(axis=1)
    N = np.broadcast_to(n[:p].reshape(-1, BLOCK, 1).sum(axis=1), s1.shape)
    xb = s1 / N
    nb = xb.shape[0]
    region = nb if region is None else int(region)
    var = np.empty_like(xb)
    for r0 in range(0, nb, region):
        sl = slice(r0, min(nb, r0 + region) if nb - r0 >= 2 * region else nb)
        NR = N[sl].sum(axis=0)
        MR = s1[sl].sum(axis=0) / NR
        var[sl] = np.maximum(s2[sl].sum(axis=0) - NR * MR * MR, 0.0) / (NR - 1.0)
        if sl.stop == nb:
            break
    seb = np.sqrt(var / N)
    exact = seb <= 1e-9 * np.maximum(np.abs(xb), 1.0)
    return xb, np.where(exact, 0.0, seb), exact


def furnace_statistics(res, mask, expected, region=None):
    """The quantities ``check_furnace`` bounds, as a dict (also for the calibration benchmark)."""
    xb, seb, exact = block_stats(res, mask, expected, region)
    noisy = ~exact
    z = (xb[noisy] - expected) / seb[noisy]
    mean, se_mean = image_mean_and_se(res.image[mask], res.stderr[mask])
    # z: the block-channel z-scores (one channel in grey scenes)
    return {"z": z, "n_blocks": int(z.size), "exact_err": float(np.max(np.abs(xb[exact] - expected), initial=0.0)),
            "rel_error": abs(mean - expected) / expected, "rel_se": se_mean / expected,
            "mean_z2": float(np.mean(z * z)) if z.size else 0.0}


def furnace_limits(n_blocks):
    z_crit = float(stats.norm.isf(0.5 * sidak_alpha(ALPHA, max(n_blocks, 1))))
    lo = float(stats.chi2.ppf(ALPHA_Z2, n_blocks) / n_blocks) if n_blocks else 0.0
    hi = float(stats.chi2.isf(ALPHA_Z2, n_blocks) / n_blocks) if n_blocks else np.inf
    return z_crit, lo, hi


def furnace_failures(st):
    """The list of violated bounds (empty: the render passes)."""
    out = []
    if st["exact_err"] > 1e-9 * max(st.get("expected", 1.0), 1.0):
        out.append(f"zero-variance blocks off by {st['exact_err']:.3g}")
    if st["rel_error"] > MAX_REL_ERROR:
        out.append(f"image mean off by {100 * st['rel_error']:.3g} % > {100 * MAX_REL_ERROR} %")
    if st["rel_se"] > MAX_REL_SE:
        out.append(f"se of the image mean {100 * st['rel_se']:.3g} % > {100 * MAX_REL_SE} %")
    if st["n_blocks"]:
        z_crit, lo, hi = furnace_limits(st["n_blocks"])
        zmax = float(np.abs(st["z"]).max())
        if zmax > z_crit:
            out.append(f"max block |z| {zmax:.2f} > {z_crit:.2f}")
        if st["n_blocks"] >= 30 and not lo <= st["mean_z2"] <= hi:
            out.append(f"mean z² {st['mean_z2']:.3f} outside [{lo:.3f}, {hi:.3f}] over {st['n_blocks']} blocks")
    return out


def check_furnace(res, mask, expected, what, region=None):
    """Assert the render equals ``expected`` on ``mask`` (module docstring)."""
    if np.all(res.stderr[mask] <= 1e-12 * np.maximum(np.abs(res.image[mask]), 1.0)):
        x = res.image[mask]
        assert np.allclose(x, expected, rtol=1e-9, atol=1e-12), \
            f"{what}: zero-variance estimate {x.mean():.8g} != {expected}"
        return
    st = furnace_statistics(res, mask, expected, region)
    st["expected"] = expected
    bad = furnace_failures(st)
    assert not bad, f"{what} (exact {expected}, mean {res.image[mask].mean():.6g}): " + "; ".join(bad)


def _sphere_masks(frozen):
    """(on_sphere, on_sky) pixel masks of furnace-env's unit sphere at the origin: a pixel counts
    when all four corner rays hit the sphere (convex disc: the whole pixel does), resp. pass it
    by more than 5 %."""
    cam = frozen.camera
    fy, fx = np.mgrid[0:cam.height + 1, 0:cam.width + 1].astype(np.float64)
    o, d = camera_rays(cam, fx, fy)
    # distance of the ray's line from the origin (the sphere's centre)
    t = -np.sum(o * d, axis=-1)
    dist = np.linalg.norm(o + t[..., None] * d, axis=-1)
    hit = (dist < 1.0) & (t > 0)
    miss = dist > 1.05
    corners = lambda a: a[:-1, :-1] & a[1:, :-1] & a[:-1, 1:] & a[1:, 1:]
    return corners(hit), corners(miss)


# ---- white furnace ----------------------------------------------------------------------------

SEEDS = {"white": 3, "sphere": 5, "cube": 9}
CUBE_REGION = 6           # blocks per variance region in the cube furnace: two image rows     # benchmarks/furnace_calibration.py varies them


def white_furnace(albedo):
    fr = load("furnace-env", albedo=albedo, radiance=1.0, width=64, height=64)
    on, sky = _sphere_masks(fr)
    assert on.sum() > 1200 and sky.sum() > 200
    return fr, on, sky

@pytest.mark.statistical
@pytest.mark.parametrize("integrator", PT)
@pytest.mark.parametrize("albedo", [1.0, 0.5])
def test_white_furnace_sphere(integrator, albedo):
    fr, on, sky = white_furnace(albedo)
    res = render(fr, integrator=integrator, spp=64, seed=SEEDS["white"], progress=False)
    assert res.bad_samples == 0
    check_furnace(res, on, albedo * 1.0, f"{integrator}, sphere a={albedo}")
    assert np.all(res.image[sky] == 1.0), f"{integrator}: sky pixels must be exactly the environment"


def test_white_furnace_cosine_is_exact():
    """Cosine sampling of a Lambertian sphere under a constant sky has zero variance: the
    estimator f·cos/pdf = a and the escaping ray sees L, so every sample is exactly a·L."""
    fr = load("furnace-env", albedo=0.7, radiance=2.0, width=16, height=16)
    on, _ = _sphere_masks(fr)
    res = render(fr, integrator="pt-cosine", spp=8, seed=1, progress=False)
    assert np.allclose(res.image[on], 1.4, rtol=1e-12)
    assert np.all(res.stderr[on] < 1e-12)


# ---- closed furnaces --------------------------------------------------------------------------

def _furnace_value(le, rho, max_depth):
    if max_depth < 0:
        return le / (1.0 - rho)
    return le * (1.0 - rho ** max_depth) / (1.0 - rho)


@pytest.mark.statistical
@pytest.mark.parametrize("integrator", PT)
@pytest.mark.parametrize("max_depth", [1, 2, 3, -1])
def test_closed_sphere_furnace(integrator, max_depth):
    le, rho = 0.5, 0.5
    fr = load("furnace", albedo=rho, emission=le, width=48, height=48)
    res = render(fr, integrator=integrator, spp=64, seed=SEEDS["sphere"], max_depth=max_depth, progress=False)
    mask = np.ones(res.image.shape[:2], bool)
    check_furnace(res, mask, _furnace_value(le, rho, max_depth), f"{integrator} max_depth={max_depth}")


def _cube_furnace(rho, le, width=12, height=12):
    s = Scene("cube-furnace", width=width, height=height)
    s.add_cube(material=diffuse(rho), emission=le, flip_normals=True)
    s.look_at((0.1, -0.2, 0.3), (0.5, 0.1, -1.0), fov=100.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SceneWarning)      # "camera inside a closed object": intended
        return s.freeze()


@pytest.mark.statistical
@pytest.mark.parametrize("integrator", PT)
def test_closed_cube_furnace_with_roulette_from_depth_1(integrator):
    """Twelve emitting triangles (each its own NEE row), Russian roulette from the first bounce."""
    le, rho = 0.3, 0.7
    fr = _cube_furnace(rho, le, 48, 48)
    res = render(fr, integrator=integrator, spp=64, seed=SEEDS["cube"], rr_depth=1, progress=False)
    mask = np.ones(res.image.shape[:2], bool)
    check_furnace(res, mask, le / (1.0 - rho), f"{integrator} cube furnace", region=CUBE_REGION)


def test_max_depth_one_sees_only_emission():
    """max_depth = 1: only the camera segment, so the closed furnace is exactly Le."""
    fr = _cube_furnace(0.7, 0.3)
    for name in PT:
        res = render(fr, integrator=name, spp=4, max_depth=1, progress=False)
        assert np.allclose(res.image, 0.3, rtol=1e-12), name


def test_bad_depth_options_are_clear_errors():
    fr = _cube_furnace(0.5, 0.5, 4, 4)
    with pytest.raises(ValueError, match="max_depth"):
        render(fr, integrator="pt-mis", spp=1, max_depth=-2, progress=False)
    with pytest.raises(ValueError, match="rr_depth"):
        render(fr, integrator="pt-mis", spp=1, rr_depth=0, progress=False)
    with pytest.raises(ValueError, match="no option"):
        render(fr, integrator="pt-nee", spp=1, progress=False, shadow_rays=3)
