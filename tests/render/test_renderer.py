"""The progressive renderer (lecture §9, §17), its accumulators and the AOV integrators.

Cheapest first: accumulator arithmetic and pixel order (no rendering), then small renders
(32×32, the AOV integrators on a sphere resting on a floor) for determinism, the stopping
rules, adaptive sampling and the standard-error image.
"""
import io
import math
import warnings

import numpy as np
import pytest

from raylab.camera import look_at
from raylab.integrators import registry
from raylab.integrators.common import accumulate, check_opts, scene_features
from raylab.materials.params import conductor, diffuse
from raylab.progress import Progress
from raylab.render import (adaptive_allocation, bad_sample_message, finish_accumulators,
                           mean_relative_error, prepare_scene, render, tile_order)
from raylab.scene import Scene, SceneWarning
from raylab.scene.transform import rotate, scale

W = H = 32


def make_scene(width=W, height=H, mirror=False):
    """A unit sphere resting on a 6×6 floor (y = 0, facing +y), seen from above the floor's
    front edge: sky (misses) at the top, open floor, and the occluded contact region."""
    s = Scene()
    s.add_rectangle(rotate((1, 0, 0), -90) @ scale(3.0), material=diffuse(0.25))
    s.add_sphere((0.0, 1.0, 0.0), 1.0, material=conductor() if mirror else diffuse((0.8, 0.4, 0.2)))
    s.set_camera(look_at((0.0, 2.0, 6.0), (0.0, 0.8, 0.0), (0.0, 1.0, 0.0), 45.0, width, height))
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "scene .* has no emitters", SceneWarning)  # AOVs need none
        return s.freeze()


@pytest.fixture(scope="module")
def scene():
    return make_scene()


# ---- accumulators, no rendering --------------------------------------------------------------

def test_tile_order_is_a_tiled_permutation():
    order = tile_order(37, 21, 16)
    assert np.array_equal(np.sort(order), np.arange(37 * 21))
    y, x = np.divmod(order[:256], 37)          # the first tile is the top-left 16×16 block
    assert y.max() == 15 and x.max() == 15
    assert np.array_equal(tile_order(5, 3, 0), np.arange(15))


def test_accumulate_adds_finite_and_counts_nonfinite():
    acc_sum = np.zeros((4, 3))
    acc_sq = np.zeros((4, 3))
    bad = np.zeros(4, dtype=np.int64)
    accumulate(acc_sum, acc_sq, bad, 1, (1.0, 2.0, 3.0))
    accumulate(acc_sum, acc_sq, bad, 1, (0.5, 0.0, -1.0))
    accumulate(acc_sum, acc_sq, bad, 2, (math.nan, 1.0, 1.0))
    accumulate(acc_sum, acc_sq, bad, 2, (1.0, math.inf, 1.0))
    accumulate(acc_sum, acc_sq, bad, 3, (1.0, 1.0, -math.inf))
    assert np.array_equal(acc_sum[1], [1.5, 2.0, 2.0])
    assert np.array_equal(acc_sq[1], [1.25, 4.0, 10.0])
    assert np.array_equal(bad, [0, 0, 2, 1])
    assert np.all(acc_sum[[0, 2, 3]] == 0.0) and np.all(acc_sq[[0, 2, 3]] == 0.0)
    assert np.all(np.isfinite(acc_sum)) and np.all(np.isfinite(acc_sq))


def test_finish_accumulators_matches_numpy_and_handles_small_n(np_rng):
    n = np.array([0, 1, 2, 5, 40], dtype=np.int64)
    acc_sum = np.zeros((5, 3))
    acc_sq = np.zeros((5, 3))
    samples = [np_rng.normal(1.0, 0.3, size=(k, 3)) for k in n]
    for p, x in enumerate(samples):
        acc_sum[p] = x.sum(0)
        acc_sq[p] = (x * x).sum(0)
    bad = np.array([0, 0, 0, 1, 0], dtype=np.int64)
    image, se, spp, badimg = finish_accumulators(acc_sum, acc_sq, bad, n, 5, 1)
    assert image.shape == (1, 5, 3) and se.shape == (1, 5, 3) and spp.shape == (1, 5)
    assert np.all(np.isfinite(image)) and np.all(np.isfinite(se))
    assert np.all(image[0, 0] == 0) and np.all(se[0, 0] == 0)           # n = 0: no estimate
    np.testing.assert_allclose(image[0, 1], samples[1][0])
    assert np.all(se[0, 1] == 0)                                        # n = 1: σ undefined -> 0
    for p in (2, 3, 4):
        np.testing.assert_allclose(image[0, p], samples[p].mean(0), rtol=1e-12)
        np.testing.assert_allclose(se[0, p], samples[p].std(0, ddof=1) / math.sqrt(n[p]), rtol=1e-9)
    assert np.array_equal(spp[0], n) and badimg[0, 3] == 1
    # equal samples: rounding must not give a NaN from a tiny negative variance
    c = np.full((1, 3), 0.1)
    _, se_c, _, _ = finish_accumulators(c * 7, c * c * 7, np.zeros(1, np.int64), np.array([7]), 1, 1)
    assert np.all(np.isfinite(se_c)) and np.all(se_c < 1e-8)


def test_bad_sample_report():
    assert bad_sample_message(np.zeros((3, 4), dtype=np.int64)) is None
    bad = np.zeros((3, 4), dtype=np.int64)
    bad[1, 2] = 3
    bad[2, 0] = 1
    msg = bad_sample_message(bad)
    assert msg.startswith("4 non-finite samples in 2 pixels") and "x=2, y=1" in msg


def test_mean_relative_error_ignores_black_channels():
    img = np.array([[[1.0, 0.0, 2.0]]])
    se = np.array([[[0.1, 5.0, 0.4]]])
    assert mean_relative_error(img, se) == pytest.approx((0.1 + 0.2) / 2)
    assert mean_relative_error(np.zeros((2, 2, 3)), np.ones((2, 2, 3))) == 0.0


def test_adaptive_allocation_is_exact_and_prefers_noisy_pixels(np_rng):
    N = 100
    counts = np.full(N, 8, dtype=np.int64)
    acc_sum = np.zeros((N, 3))
    acc_sq = np.zeros((N, 3))
    for p in range(N):
        sigma = 1.0 if p < 10 else 0.01
        x = 1.0 + sigma * np_rng.standard_normal((8, 3))
        acc_sum[p] = x.sum(0)
        acc_sq[p] = (x * x).sum(0)
    k = adaptive_allocation(acc_sum, acc_sq, counts, 1000, 10, 10)   # rows 0 (noisy) ... 9
    assert k.sum() == 1000 and k.min() >= 0
    assert k[10:20].mean() > 5 * k[30:].mean()      # the noisy row's neighbours (row 1) ...
    assert k[:10].sum() > 0                          # ... and, through row 1, row 0 itself
    assert np.array_equal(k, adaptive_allocation(acc_sum, acc_sq, counts, 1000, 10, 10))
    # a pixel's own samples do not earn it samples (that would bias its mean); they earn its
    # neighbours samples
    acc_sq2 = acc_sq.copy()
    acc_sq2[55] *= 3.0
    k2 = adaptive_allocation(acc_sum, acc_sq2, counts, 1000, 10, 10)
    ring = [44, 45, 46, 54, 56, 64, 65, 66]
    assert k2[55] <= k[55] and k2[ring].sum() > k[ring].sum() + 50


def test_registry_and_option_checks():
    for name in ("normals", "albedo", "depth", "ao"):
        assert name in registry.names()
        assert registry.get(name).unbiased is False
    with pytest.raises(ValueError, match="unknown integrator 'nope'.*ao"):
        registry.get("nope")
    ao = registry.get("ao")
    with pytest.raises(ValueError, match="already registered"):
        registry.register(registry.Integrator("ao", ao.render_pass, ao.make_params, True, "other"))
    with pytest.raises(ValueError, match="no option 'dist'"):
        check_opts({"dist": 1.0, "max_depth": None}, ("distance",), "ao")


def test_progress_bar_shows_rate_error_and_projects_totals():
    out = io.StringIO()
    with Progress(100, total=1000, file=out) as bar:
        bar.update(500, 1.0, 0.05)
    text = out.getvalue()
    assert "spp=5.0" in text and "err=5.00%" in text and "spl/s" in text
    p = Progress(100, time_budget=10.0, rel_error=0.01, quiet=True)
    assert p.projected_total(1000, 1.0, None) == 10000          # rate × budget
    assert p.projected_total(1000, 1.0, 0.02) == 4000           # N·(err/target)², the smaller one
    quiet = io.StringIO()
    with Progress(100, total=10, quiet=True, file=quiet) as bar:
        bar.update(10, 0.1, 0.1)
    assert quiet.getvalue() == ""


def test_scene_features(scene):
    f = scene_features(scene)
    assert f["n_emitters"] == 0 and not f["has_lights_for_nee"] and not f["has_env"]
    assert f["all_diffuse"] and not f["has_delta_bsdfs"] and f["material_types"] == ["diffuse"]
    assert f["n_triangles"] == 2 and f["n_spheres"] == 1
    g = scene_features(make_scene(mirror=True))
    assert g["has_delta_bsdfs"] and not g["has_transmission"] and not g["all_diffuse"]


def test_overrides_rebuild_the_camera(scene):
    small = prepare_scene(scene, width=16)
    assert (small.camera.width, small.camera.height) == (16, 16)
    assert small.camera.tan_half_x == scene.camera.tan_half_x
    wide = prepare_scene(scene, width=64, height=32, max_depth=3)
    assert wide.camera.tan_half_x == pytest.approx(scene.camera.tan_half_x)
    assert wide.camera.tan_half_y == pytest.approx(scene.camera.tan_half_x / 2)
    assert wide.settings["max_depth"] == 3 and wide.settings["width"] == 64
    with pytest.raises(ValueError, match="width"):
        prepare_scene(scene, width=0)


def test_bad_arguments_are_clear_errors(scene):
    with pytest.raises(ValueError, match="spp"):
        render(scene, "ao", spp=0, progress=False)
    with pytest.raises(ValueError, match="time"):
        render(scene, "ao", time=-1.0, progress=False)
    with pytest.raises(ValueError, match="unknown integrator"):
        render(scene, "no-such-method", spp=1, progress=False)
    with pytest.raises(ValueError, match="no option"):
        render(scene, "ao", spp=1, progress=False, radius=3.0)
    with pytest.raises(ValueError, match="distance"):
        render(scene, "ao", spp=1, progress=False, distance=-1.0)


# ---- renders -----------------------------------------------------------------------------------

def _nan_pass(scene, cam, smp, params, pix, start, n, acc_sum, acc_sq, acc_bad, acc_rays):
    """A plain-Python pass (the registry takes any callable): every even-numbered sample of
    every fifth pixel is NaN, the others are 1."""
    for k in range(pix.shape[0]):
        for j in range(n):
            bad = pix[k] % 5 == 0 and (start[k] + j) % 2 == 0
            accumulate(acc_sum, acc_sq, acc_bad, pix[k], (math.nan, 1.0, 1.0) if bad else (1.0, 1.0, 1.0))


def test_nonfinite_samples_are_counted_and_reported(monkeypatch):
    """End to end through the renderer with a test-only integrator (monkeypatched into the
    registry for this test only): the warning, the per-pixel counts and a NaN-free image."""
    monkeypatch.setitem(registry._REGISTRY, "nan-test", registry.Integrator(
        "nan-test", _nan_pass, lambda frozen, opts: None, False, "test only"))
    small = make_scene(8, 8)
    with pytest.warns(RuntimeWarning, match=r"26 non-finite samples in 13 pixels"):
        r = render(small, "nan-test", spp=4, progress=False)
    flat = np.arange(64)
    assert r.bad_samples == 26 and np.array_equal(r.bad.reshape(-1), np.where(flat % 5 == 0, 2, 0))
    assert np.all(np.isfinite(r.image)) and np.all(np.isfinite(r.stderr))
    # a sample with a NaN channel counts as a zero sample of its pixel (all channels): 2/4
    np.testing.assert_array_equal(r.image.reshape(-1, 3)[flat % 5 == 0], 0.5)
    np.testing.assert_array_equal(r.image.reshape(-1, 3)[flat % 5 != 0], 1.0)
    assert np.all(r.spp == 4)

def test_aov_values(scene):
    """Closed forms: the floor's normal is +y, its albedo 0.25, the sphere's (0.8, 0.4, 0.2);
    depth matches the ray–plane distance; open floor far from the sphere is unoccluded."""
    # same seed: sample k of a pixel is the same camera ray in every render, so a pixel whose 4
    # normal samples all hit the floor has all its AO samples on the floor as well
    n = render(scene, "normals", spp=4, progress=False).image
    a = render(scene, "albedo", spp=1, progress=False).image
    d = render(scene, "depth", spp=1, progress=False).image
    ao = render(scene, "ao", spp=4, progress=False, distance=0.2).image
    floor = np.all(np.abs(n - (0.5, 1.0, 0.5)) < 1e-9, axis=2)
    sky = np.all(n == 0.0, axis=2)
    assert floor.sum() > 50 and sky.sum() > 50
    assert np.allclose(a[floor], 0.25) and np.all(a[sky] == 0) and np.all(d[sky] == 0)
    sphere = ~floor & ~sky & np.all(np.abs(a - (0.8, 0.4, 0.2)) < 1e-12, axis=2)
    assert sphere.sum() > 50
    # depth of a floor pixel: the distance from the eye (0, 2, 6) to the ray's hit on y = 0; one
    # jittered sample, so it lies between the smallest and largest value over the pixel, which
    # (a smooth function over a small square) are at its corners
    from raylab.camera import camera_rays
    cam = scene.camera
    fy, fx = np.mgrid[0:cam.height + 1, 0:cam.width + 1].astype(np.float64)
    o, dd = camera_rays(cam, fx, fy)
    hit = o + (-o[..., 1] / dd[..., 1])[..., None] * dd
    dist = np.linalg.norm(hit - np.array([0.0, 2.0, 6.0]), axis=-1)
    corners = np.stack([dist[:-1, :-1], dist[1:, :-1], dist[:-1, 1:], dist[1:, 1:]])
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    tol = 1e-3 * (hi - lo) + 1e-9 * hi
    assert np.all((d[floor][:, 0] >= lo[floor] - tol[floor]) & (d[floor][:, 0] <= hi[floor] + tol[floor]))
    assert np.mean(hi[floor] - lo[floor]) < 0.15 * np.mean(d[floor][:, 0])     # a tight bound (≈ 7 %)
    assert np.array_equal(d[..., 0], d[..., 1]) and np.array_equal(d[..., 0], d[..., 2])
    far_floor = floor.copy()
    far_floor[:, 8:24] = False                 # image columns far left/right of the sphere
    assert far_floor.sum() > 10 and np.all(ao[far_floor] == 1.0)
    assert ao[floor].min() < 1.0               # the contact region is occluded


def test_bit_identical_whatever_the_thread_count(scene):
    one = render(scene, "ao", spp=6, seed=3, threads=1, progress=False)
    two = render(scene, "ao", spp=6, seed=3, threads=2, progress=False, tile=8)
    assert np.array_equal(one.image, two.image) and np.array_equal(one.stderr, two.stderr)
    assert one.settings["threads"] == 1 and two.settings["threads"] == 2
    a1 = render(scene, "ao", spp=12, seed=3, threads=1, adaptive=True, progress=False)
    a2 = render(scene, "ao", spp=12, seed=3, threads=2, adaptive=True, progress=False)
    assert np.array_equal(a1.image, a2.image) and np.array_equal(a1.spp, a2.spp)


def test_seed_decides_the_image(scene):
    a = render(scene, "ao", spp=2, seed=5, progress=False)
    b = render(scene, "ao", spp=2, seed=5, progress=False)
    c = render(scene, "ao", spp=2, seed=6, progress=False)
    assert np.array_equal(a.image, b.image)
    assert not np.array_equal(a.image, c.image)


def test_stop_at_sample_count(scene):
    r = render(scene, "ao", spp=5, progress=False)
    assert np.all(r.spp == 5) and r.samples == 5 * W * H
    assert r.bad_samples == 0 and r.compile_time >= 0 and r.elapsed > 0
    assert r.image.shape == (H, W, 3) and r.settings["width"] == W


def test_stop_at_time_budget(scene):
    r = render(scene, "ao", time=0.6, progress=False, pass_seconds=0.1)
    assert 0.58 <= r.elapsed < 1.5
    assert r.spp.min() >= 1 and r.spp.max() - r.spp.min() <= 1   # full sweeps, then a partial one
    assert r.passes >= 3                                          # passes adapted to ~0.1 s


def test_stop_at_relative_error(scene):
    loose = render(scene, "ao", rel_error=0.08, progress=False)
    tight = render(scene, "ao", rel_error=0.03, progress=False)
    assert loose.rel_error <= 0.08 and tight.rel_error <= 0.03
    assert loose.spp.min() >= 8
    # error ∝ 1/sqrt(N): (0.08/0.03)² ≈ 7.1 times the samples, up to the pass granularity
    assert 5.0 * loose.samples < tight.samples < 10.0 * loose.samples, tight.samples / loose.samples


@pytest.mark.statistical
def test_adaptive_spends_samples_on_noisy_pixels(scene):
    """More samples where σ/mean is high, the same total, and no bias: the noisy region's sum,
    averaged over K = 12 adaptive renders with different seeds, agrees with a uniform render of
    the same total budget within 5 combined standard errors (z is N(0, 1) for an unbiased
    estimator: false failure 6e-7). A pixel count depending on the pixel's own samples shifted
    one render's z by ≈ 2: over 12 renders that bias is ≈ 2·√12 ≈ 7 standard errors."""
    ref = render(scene, "ao", spp=64, seed=999, progress=False, distance=1.0)   # independent mask
    noisy = ref.stderr[..., 0] > 0.0
    quiet = ref.stderr[..., 0] == 0.0        # sky, unoccluded floor and sphere top
    assert quiet.sum() > 300 and noisy.sum() > 100
    K = 12
    sums, se2 = [], []
    for k in range(K):
        r = render(scene, "ao", spp=32, adaptive=True, seed=20 + k, progress=False, distance=1.0)
        assert r.samples == 32 * W * H and r.spp.min() >= 8
        assert r.spp[noisy].mean() > 2.0 * r.spp[quiet].mean()
        sums.append(r.image[noisy, 0].sum())                 # AO is grey: one channel
        se2.append((r.stderr[noisy, 0] ** 2).sum())
    u = render(scene, "ao", spp=32 * K, seed=11, progress=False, distance=1.0)
    diff = np.mean(sums) - u.image[noisy, 0].sum()
    se = math.sqrt(np.sum(se2) / K ** 2 + (u.stderr[noisy, 0] ** 2).sum())
    assert abs(diff) < 5 * se, (diff, se, diff / se)


@pytest.mark.statistical
def test_stderr_matches_the_spread_of_independent_renders(scene):
    """The reported σ² must equal the variance of the pixel mean across seeds.

    M = 16 renders of 4 spp: per pixel, the across-seed sample variance of the means is compared
    with the mean reported σ², pooled over the P ≈ 400+ noisy pixels. The ratio's relative
    standard deviation is ≈ sqrt(2/((M−1)P)) < 0.04 for these bounded (0/1) samples, so ±20 %
    is > 5σ (false failure < 1e-6), while a σ without the 1/n (×4), with 1/n² or with the
    n vs n−1 mix-up of D (×3/4 or ×4/3 at n = 4, beyond ±20 % with the pooled 1/(n−1)) fail.
    """
    M, n = 16, 4
    runs = [render(scene, "ao", spp=n, seed=100 + m, progress=False, distance=1.0) for m in range(M)]
    means = np.stack([r.image for r in runs])
    se2 = np.stack([r.stderr ** 2 for r in runs]).mean(0)
    emp = means.var(axis=0, ddof=1)
    mask = se2 > 0
    assert mask.sum() > 300
    ratio = emp[mask].sum() / se2[mask].sum()
    assert 0.8 < ratio < 1.2, ratio


def test_rays_traced_are_counted():
    """One camera ray per sample for ``depth``; for pt-mis at most two rays (closest hit and
    shadow) per segment of a path of at most max_depth segments."""
    d = render("cornell", integrator="depth", spp=2, width=16, height=16, progress=False)
    assert d.rays == d.samples
    p = render("cornell", integrator="pt-mis", spp=2, width=16, height=16, max_depth=3, progress=False)
    assert p.samples < p.rays <= 2 * 3 * p.samples
