"""Light tracing, BDPT and PT + LT (lecture §12): closed forms, MIS weights, determinism, references.

From cheapest to most expensive:

1. the MIS weight against the power heuristic written out by hand for every strategy of short
   paths (and its sum over strategies is 1), and its O(1) form against the vertex-by-vertex sum;
2. every registered *iterative* unbiased integrator in the closed furnaces (L = Le·Σρ^i) and the
   white furnace (a·L on the sphere), the image mean z-tested with batch means over iterations
   (whole-image means per iteration, which stay right when splats correlate pixels), whose
   standard error must be below 1 % of the closed form, so a diverging estimator cannot pass;
3. bit-identical images at 1 and 2 threads and when the splat records overflow;
4. the (s, t) pyramid sums to the image;
5. agreement with Mitsuba's veach_mis and caustic references in 8×8 blocks (cbox is in
   ``test_path_agreement.py``, generated for every unbiased integrator).
"""
import math
import warnings

import numpy as np
import pytest
from scipy import stats

from raylab.bench.metrics import block_mean, block_se
from raylab.integrators import registry
from raylab.integrators.bdpt import (CAUSTIC_LIGHT_FRACTION, DEFAULT_LIGHT_FRACTION, STRATEGIES_ALL, STRATEGIES_PT_LT,
                                     mis_prefixes, n_strategies, strategy_index)
from raylab.integrators.bdpt import mis_weight as _mis_weight
from raylab.integrators.subpath import DELTA, NF, NI, PDF_FWD, PDF_REV
from raylab.render import render
from raylab.scene import load
from raylab.testing.stats import image_mean_and_se, sidak_alpha

ITERATIVE = registry.names(unbiased=True, kind="iterative")
ALPHA = 1e-6
# light tracing spreads one light path per pixel over the whole sphere, of which the camera sees
# a part: 16 per pixel bring its standard error to the others' (about 0.5 %)
# ERPT's chains spread a pixel's energy over its neighbours: two path-tracing samples per pixel
# per iteration keep its standard error below the 1 % the furnaces require (1.01 % with one)
OPTS = {"lt": {"light_paths": 16 * 144}, "erpt": {"samples": 2}}


# ---- 1. the MIS weight ------------------------------------------------------------------------

def mis_weight(cv, ci, t, lv, li, s, *rest):
    """``bdpt.mis_weight`` on sub-paths whose MIS prefixes are computed first, as bdpt_sample does."""
    mis_prefixes(cv, ci, cv.shape[0])
    mis_prefixes(lv, li, lv.shape[0])
    return _mis_weight(cv, ci, t, lv, li, s, *rest)


def _path(n_cam, n_light, rng):
    """Random forward/reverse densities for the vertices of a camera and a light sub-path."""
    cv = np.zeros((n_cam, NF))
    ci = np.zeros((n_cam, NI), dtype=np.int64)
    lv = np.zeros((n_light, NF))
    li = np.zeros((n_light, NI), dtype=np.int64)
    cv[:, PDF_FWD] = rng.uniform(0.1, 3.0, n_cam)
    cv[:, PDF_REV] = rng.uniform(0.1, 3.0, n_cam)
    lv[:, PDF_FWD] = rng.uniform(0.1, 3.0, n_light)
    lv[:, PDF_REV] = rng.uniform(0.1, 3.0, n_light)
    return cv, ci, lv, li


def _strategy_pdfs(x_fwd_cam, x_fwd_light):
    """p_s for each s of a path x0 (eye) … xk (light), given each vertex's density when sampled
    from the camera side (x_fwd_cam[i], i ≥ 1) and from the light side (x_fwd_light[i])."""
    k1 = len(x_fwd_cam)                      # vertices 0..k
    out = []
    for s in range(0, k1):                  # s light vertices: x_k … x_{k-s+1}; t = k1 − s
        t = k1 - s
        p = np.prod(x_fwd_cam[1:t]) * np.prod(x_fwd_light[t:])
        out.append((s, t, p))
    return out


@pytest.mark.parametrize("rho", [1.0, 0.3])
@pytest.mark.parametrize("k", [2, 3, 4, 5])
def test_mis_weight_is_the_power_heuristic_over_all_strategies(k, rho):
    """Build a path of k segments, compute every strategy's density by hand, and compare
    w_s = (n_s·p_s)²/Σ(n·p)² with ``mis_weight`` for every (s, t) with t ≥ 1, where n is the
    strategy's count per camera sample (``light_fraction`` rho for s, t ≥ 2, else 1; t = 1's is
    in the camera density); the weights sum to 1."""
    rng = np.random.default_rng(k)
    cam_side = np.r_[1.0, rng.uniform(0.1, 3.0, k)]      # density of x_i sampled from x_{i-1} (x_0: the eye)
    light_side = rng.uniform(0.1, 3.0, k + 1)             # from x_{i+1}; x_k: the light's own density
    p = {(s, t): v for s, t, v in _strategy_pdfs(cam_side, light_side)}
    total = 0.0
    for (s, t), ps in p.items():
        if t < 1:
            continue
        # sub-paths with the stored densities: camera vertex i has fwd cam_side[i], rev light_side[i]
        cv = np.zeros((max(t, 1), NF))
        ci = np.zeros((max(t, 1), NI), dtype=np.int64)
        for i in range(t):
            cv[i, PDF_FWD] = cam_side[i]
            cv[i, PDF_REV] = light_side[i]
        lv = np.zeros((max(s, 1), NF))
        li = np.zeros((max(s, 1), NI), dtype=np.int64)
        for j in range(s):                      # light vertex j is path vertex k − j
            lv[j, PDF_FWD] = light_side[k - j]
            lv[j, PDF_REV] = cam_side[k - j]
        pt_rev = light_side[t - 1] if t >= 1 else 0.0
        ptm_rev = light_side[t - 2] if t >= 2 else 0.0
        qs_fwd = light_side[k - s + 1] if s >= 1 else 0.0
        qs_rev = cam_side[k - s + 1] if s >= 1 else 0.0
        qsm_rev = cam_side[k - s + 2] if s >= 2 else 0.0
        w = mis_weight(cv, ci, t, lv, li, s, pt_rev, ptm_rev, qs_fwd, qs_rev, qsm_rev, False, STRATEGIES_ALL, rho)

        def n(s2, t2):
            return rho if s2 >= 2 and t2 >= 2 else 1.0
        allp = [n(s2, t2) * v for (s2, t2), v in p.items() if t2 >= 1]
        expected = (n(s, t) * ps) ** 2 / sum(v ** 2 for v in allp)
        assert w == pytest.approx(expected, rel=1e-12), (s, t)
        total += w
    assert total == pytest.approx(1.0, rel=1e-12)


def test_mis_weight_leaves_out_delta_vertices_and_restricted_strategies():
    rng = np.random.default_rng(7)
    cv, ci, lv, li = _path(3, 2, rng)
    args = (cv, ci, 3, lv, li, 0, 1.3, 0.7, 0.0, 0.0, 0.0, False)
    w_all = mis_weight(*args, STRATEGIES_ALL, 1.0)
    ci[1, DELTA] = 1                      # a mirror at camera vertex 1: strategies joining there vanish
    w_delta = mis_weight(*args, STRATEGIES_ALL, 1.0)
    assert w_delta > w_all
    ci[1, DELTA] = 0
    # PT + LT leaves out (2, 2) of the strategies (0, 4), (1, 3), (2, 2), (3, 1) of a 3-segment path
    cv4, ci4, lv4, li4 = _path(4, 1, rng)
    a = (cv4, ci4, 4, lv4, li4, 0, 1.1, 0.9, 0.0, 0.0, 0.0, False)
    assert mis_weight(*a, STRATEGIES_PT_LT, 1.0) > mis_weight(*a, STRATEGIES_ALL, 1.0)
    # a 1-segment path (an emitter seen directly) has one strategy in BDPT: weight 1
    assert mis_weight(cv, ci, 2, lv, li, 0, 1.0, 0.0, 0.0, 0.0, 0.0, False, STRATEGIES_ALL, 1.0) == 1.0


def _mis_weight_by_vertices(cv, ci, t, lv, li, s, pt_rev, ptm_rev, qs_fwd, qs_rev, qsm_rev, light_delta, strategies,
                            rho):
    """The power-heuristic weight summed vertex by vertex over the strategies (pbrt-v4
    ``MISWeight``, with the multi-sample counts): the definition the O(1) form must equal."""
    def allowed(s_, t_):
        return strategies == STRATEGIES_ALL or s_ <= 1 or t_ <= 1

    def count(s_, t_):
        return rho if s_ >= 2 and t_ >= 2 else 1.0

    def remap(x):
        return x if x != 0.0 else 1.0
    if s + t == 2:
        return 1.0
    total, n_cur = 0.0, count(s, t)
    ri = 1.0
    for i in range(t - 1, 0, -1):
        rev = pt_rev if i == t - 1 else ptm_rev if i == t - 2 else cv[i, PDF_REV]
        ri *= remap(rev) / remap(cv[i, PDF_FWD])
        if (i == t - 1 or ci[i, DELTA] == 0) and ci[i - 1, DELTA] == 0 and allowed(s + t - i, i):
            total += (ri * count(s + t - i, i) / n_cur) ** 2
    ri = 1.0
    for i in range(s - 1, -1, -1):
        rev, fwd = ((qs_rev, qs_fwd) if i == s - 1 else (qsm_rev, lv[i, PDF_FWD]) if i == s - 2
                    else (lv[i, PDF_REV], lv[i, PDF_FWD]))
        ri *= remap(rev) / remap(fwd)
        before = li[i - 1, DELTA] != 0 if i > 0 else light_delta
        if (i == s - 1 or li[i, DELTA] == 0) and not before and allowed(i, s + t - i):
            total += (ri * count(i, s + t - i) / n_cur) ** 2
    return 1.0 / (1.0 + total)


def test_mis_weight_equals_the_vertex_by_vertex_sum():
    """The O(1) weight (the sub-paths' prefixes and the four vertices next to the connection)
    against the sum over strategies, on random sub-paths of up to 8 vertices with random delta
    vertices, zero densities (remapped to 1), delta lights, both strategy sets and counts."""
    rng = np.random.default_rng(11)
    n = 0
    for _ in range(300):
        nc, nl = int(rng.integers(1, 9)), int(rng.integers(1, 9))
        cv, ci, lv, li = _path(nc, nl, rng)
        for a, b in ((cv, ci), (lv, li)):
            a[rng.random(a.shape[0]) < 0.15, PDF_REV] = 0.0
            a[rng.random(a.shape[0]) < 0.1, PDF_FWD] = 0.0
            b[1:, DELTA] = rng.random(b.shape[0] - 1) < 0.25
        mis_prefixes(cv, ci, nc)
        mis_prefixes(lv, li, nl)
        light_delta = bool(rng.random() < 0.2)
        strategies = STRATEGIES_ALL if rng.random() < 0.7 else STRATEGIES_PT_LT
        rho = 1.0 if rng.random() < 0.5 else 0.3
        for t in range(1, nc + 1):
            for s in range(0, nl + 1):
                if s + t < 2:
                    continue
                dens = tuple(rng.uniform(0.1, 3.0, 5) * (rng.random(5) > 0.1))
                args = (cv, ci, t, lv, li, s) + dens + (light_delta, strategies, rho)
                assert _mis_weight(*args) == pytest.approx(_mis_weight_by_vertices(*args), rel=1e-12), (s, t)
                n += 1
    assert n > 3000


def test_strategy_index_covers_the_pyramid():
    rows = sorted(strategy_index(s, k + 1 - s) for k in range(1, 6) for s in range(0, k + 1))
    assert rows == list(range(n_strategies(5)))


# ---- 2. furnaces, generated for every iterative unbiased integrator ----------------------------

def _image_mean(res):
    bm = np.asarray(res.batch_means)
    m = bm.mean(0)
    se = bm.std(0, ddof=1) / math.sqrt(bm.shape[0])
    return m, se, bm.shape[0]


def _assert_mean(res, expected, what, n_tests=3):
    m, se, k = _image_mean(res)
    assert np.all(np.isfinite(m)) and res.bad_samples == 0, what
    if np.all(se == 0):
        assert np.allclose(m, expected, rtol=1e-9), f"{what}: zero-variance mean {m} != {expected}"
        return
    crit = float(stats.t.isf(0.5 * sidak_alpha(ALPHA, n_tests), k - 1))
    t = np.abs(m - expected) / se
    assert t.max() <= crit, f"{what}: mean {m} vs {expected}, |t| {t} > {crit:.2f} (se {se})"
    # the test must be able to see a bias: a diverging estimator's huge error would pass the t-test
    assert np.all(se <= 0.01 * expected), f"{what}: standard error {se} above 1 % of {expected}"


def _furnace_value(le, rho, max_depth):
    return le / (1.0 - rho) if max_depth < 0 else le * (1.0 - rho ** max_depth) / (1.0 - rho)


@pytest.mark.statistical
@pytest.mark.parametrize("integrator", ITERATIVE)
@pytest.mark.parametrize("max_depth", [1, 2, 3, -1])
def test_closed_sphere_furnace(integrator, max_depth):
    le, rho = 0.5, 0.5
    fr = load("furnace", albedo=rho, emission=le, width=12, height=12)
    res = render(fr, integrator=integrator, spp=128, seed=5, max_depth=max_depth, progress=False,
                 **OPTS.get(integrator, {}))
    _assert_mean(res, _furnace_value(le, rho, max_depth), f"{integrator} max_depth={max_depth}")


@pytest.mark.statistical
@pytest.mark.parametrize("integrator", ITERATIVE)
def test_closed_cube_furnace_with_roulette_from_depth_1(integrator):
    """Twelve emitting triangles (each its own emitter row), Russian roulette from the first
    bounce, albedo 0.7."""
    from tests.integrators.test_furnace import _cube_furnace
    le, rho = 0.3, 0.7
    fr = _cube_furnace(rho, le)
    res = render(fr, integrator=integrator, spp=128, seed=9, rr_depth=1, progress=False, **OPTS.get(integrator, {}))
    _assert_mean(res, le / (1.0 - rho), f"{integrator} cube furnace")


@pytest.mark.statistical
@pytest.mark.parametrize("integrator", ITERATIVE)
def test_white_furnace_sphere(integrator):
    """A Lambertian sphere (a = 0.5) under a constant sky L = 1: the sphere's pixels are a·L, the
    sky's exactly L (unless the method cannot see the environment directly: light tracing)."""
    from tests.integrators.test_furnace import _sphere_masks
    if getattr(registry.get(integrator).method, "metropolis", False):
        pytest.skip("Metropolis methods: pixels count chain visits (exact only in expectation) and are "
                    "correlated; tested with independent renders in test_mlt.py::test04_white_furnace_sphere")
    fr = load("furnace-env", albedo=0.5, radiance=1.0, width=24, height=24)
    on, sky = _sphere_masks(fr)
    res = render(fr, integrator=integrator, spp=128, seed=3, progress=False)
    mean, se = image_mean_and_se(res.image[on], res.stderr[on])      # a pixel's channels counted once
    z = (mean - 0.5) / se
    assert abs(z) < 5.3 and abs(mean - 0.5) < 0.01, (integrator, mean, z)
    if "env-seen" not in registry.get(integrator).misses:
        assert np.all(res.image[sky] == 1.0), f"{integrator}: sky pixels must be exactly the environment"


# ---- 3. determinism ---------------------------------------------------------------------------

@pytest.mark.parametrize("integrator", ITERATIVE)
def test_bit_identical_at_any_thread_count(integrator):
    fr = load("cornell-spheres", width=24, height=20)
    a = render(fr, integrator=integrator, spp=3, seed=4, threads=1, progress=False)
    b = render(fr, integrator=integrator, spp=3, seed=4, threads=2, progress=False)
    assert np.array_equal(a.image, b.image) and np.array_equal(a.stderr, b.stderr)
    c = render(fr, integrator=integrator, spp=3, seed=5, threads=2, progress=False)
    assert not np.array_equal(a.image, c.image)


def test_splat_overflow_rerun_gives_the_same_image(monkeypatch):
    import raylab.integrators.bdpt as bd
    import raylab.film as film
    fr = load("cornell", width=20, height=20)
    a = render(fr, integrator="bdpt", spp=2, seed=1, progress=False)
    orig = film.SplatBuffer.__init__

    def tiny(self, n_chunks, cap):
        orig(self, n_chunks, 1)
    monkeypatch.setattr(bd.SplatBuffer, "__init__", tiny)
    b = render(fr, integrator="bdpt", spp=2, seed=1, progress=False)
    assert np.array_equal(a.image, b.image)


# ---- 4. the pyramid ---------------------------------------------------------------------------

def test_strategy_images_sum_to_the_image():
    res = render("cornell", integrator="bdpt", spp=4, width=16, height=16, max_depth=4, seed=3, progress=False,
                 pyramid=4)
    pyr = res.extras["pyramid"]
    assert len(pyr) == n_strategies(4) and res.extras["truncated"] == 0
    assert np.allclose(sum(pyr.values()), res.image, rtol=1e-9, atol=1e-12)
    assert pyr[(0, 2)].max() > 0 and pyr[(2, 1)].max() > 0 and pyr[(1, 1)].max() == 0    # (1, 1) is not used
    # with several camera samples in the pixels that see the mirror and glass balls (delta_samples)
    from raylab.integrators.bdpt import delta_pixel_samples
    fr = load("cornell-spheres", width=16, height=16)
    assert delta_pixel_samples(fr.arrays, fr.camera, 4).max() == 4
    sp = render(fr, integrator="bdpt", spp=2, max_depth=4, seed=3, progress=False, pyramid=4)
    assert np.allclose(sum(sp.extras["pyramid"].values()), sp.image, rtol=1e-9, atol=1e-12)
    # without MIS every strategy estimates all paths of its length: the k + 1 images of k segments agree
    # (shadow rays and light tracing of direct light: both low-noise; measured spread 1–2 %)
    raw = render("cornell", integrator="bdpt", spp=256, width=16, height=16, max_depth=2, seed=3, progress=False,
                 pyramid=2, mis=False, light_fraction=1.0).extras["pyramid"]
    a, b = raw[(1, 2)].mean(), raw[(2, 1)].mean()
    assert a > 0 and abs(a - b) < 0.1 * a, (a, b)


# ---- 5. Mitsuba references --------------------------------------------------------------------

Z_MAX = 5.5
MEAN_Z2 = (0.4, 2.2)


def _compare(res, refb, seb, what):
    """Blocks of 4×4 render pixels (32×32 reference pixels): z per block and channel with both errors."""
    x, sx = block_mean(res.image, 4), block_se(res.stderr, 4)
    r, sr = block_mean(refb, 4), block_se(seb, 4)
    z = (x - r) / np.sqrt(sx ** 2 + sr ** 2)
    msg = f"{what}: mean z² {np.mean(z * z):.3f}, max |z| {np.abs(z).max():.2f}"
    assert np.abs(z).max() <= Z_MAX and MEAN_Z2[0] <= np.mean(z * z) <= MEAN_Z2[1], msg


@pytest.mark.statistical
@pytest.mark.slow
@pytest.mark.parametrize("scene,integrator,spp", [("veach_mis", "bdpt", 192), ("veach_mis", "pt-lt", 192),
                                                  ("caustic", "bdpt", 192), ("caustic", "pt-lt", 192)])
def test_agrees_with_mitsuba_reference(shared_dir, scene, integrator, spp):
    ref = np.load(shared_dir / "refs" / f"{scene}_ref.npy").astype(np.float64)
    se = np.load(shared_dir / "refs" / f"{scene}_ref_se.npy").astype(np.float64)
    H, W, _ = ref.shape
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        res = render(str(shared_dir / "scenes" / f"{scene}.xml"), integrator=integrator, spp=spp, width=W // 8,
                     height=H // 8, seed=31, progress=False)
    k = 8
    refb = ref.reshape(H // k, k, W // k, k, 3).mean((1, 3))
    seb = np.sqrt((se ** 2).reshape(H // k, k, W // k, k, 3).sum((1, 3))) / k ** 2
    _compare(res, refb, seb, f"{integrator} vs Mitsuba {scene}")


@pytest.mark.statistical
@pytest.mark.slow
def test_light_tracing_agrees_with_mitsuba_where_it_can_see(shared_dir):
    """``lt`` on the caustic scene: every 4×4-pixel block that does not see the glass ball (which
    light tracing cannot render, ``misses`` "specular-seen") matches Mitsuba's reference, the
    caustic on the floor included; the pixels that see only glass are black."""
    from raylab.camera import camera_rays, pixel_centers
    scene = str(shared_dir / "scenes" / "caustic.xml")
    ref = np.load(shared_dir / "refs" / "caustic_ref.npy").astype(np.float64)
    se = np.load(shared_dir / "refs" / "caustic_ref_se.npy").astype(np.float64)
    H, W, _ = ref.shape
    k = 8
    refb = ref.reshape(H // k, k, W // k, k, 3).mean((1, 3))
    seb = np.sqrt((se ** 2).reshape(H // k, k, W // k, k, 3).sum((1, 3))) / k ** 2
    res = render(scene, integrator="lt", spp=256, width=W // k, height=H // k, seed=41, progress=False)
    from raylab.render import prepare_scene
    fr = prepare_scene(scene, W // k, H // k)
    o, d = camera_rays(fr.camera, *pixel_centers(fr.camera))
    c = np.array([0.0, 0.5, 0.0])
    t = np.sum((c - o) * d, axis=-1)
    sees_ball = np.linalg.norm(o + t[..., None] * d - c, axis=-1) < 0.5 * 1.15   # a margin for partial pixels
    ball_blocks = block_mean(sees_ball[..., None].astype(float), 4)[..., 0] > 0
    x, sx = block_mean(res.image, 4), block_se(res.stderr, 4)
    r, sr = block_mean(refb, 4), block_se(seb, 4)
    z = ((x - r) / np.sqrt(sx ** 2 + sr ** 2))[~ball_blocks]
    msg = f"lt vs Mitsuba caustic off the ball: mean z² {np.mean(z * z):.3f}, max |z| {np.abs(z).max():.2f}"
    assert np.abs(z).max() <= Z_MAX and MEAN_Z2[0] <= np.mean(z * z) <= MEAN_Z2[1], msg
    inside = np.linalg.norm(o + t[..., None] * d - c, axis=-1) < 0.5 * 0.9        # pixels seeing only glass
    assert res.image[inside].mean() < 0.05 * refb[inside].mean()


# ---- 6. fewer light sub-paths than camera samples (light_fraction) ------------------------------

@pytest.mark.statistical
@pytest.mark.parametrize("integrator", ["bdpt", "pt-lt"])
@pytest.mark.parametrize("max_depth", [3, -1])
@pytest.mark.parametrize("fraction", [0.3, 1.0])
def test_light_fraction_keeps_the_furnace_exact(integrator, max_depth, fraction):
    """With light sub-paths for 30 % of the camera samples, the counts in the MIS weights and the
    1/light_fraction of the joins keep the estimate unbiased; and with one per camera sample
    (Veach's estimator; the default, a quarter, is in the furnace tests above)."""
    le, rho = 0.5, 0.5
    fr = load("furnace", albedo=rho, emission=le, width=12, height=12)
    res = render(fr, integrator=integrator, spp=128, seed=6, max_depth=max_depth, progress=False,
                 light_fraction=fraction)
    _assert_mean(res, _furnace_value(le, rho, max_depth),
                 f"{integrator} light_fraction={fraction} max_depth={max_depth}")


def test_light_fraction_is_deterministic_and_checked():
    fr = load("cornell-spheres", width=24, height=20)
    a = render(fr, integrator="bdpt", spp=3, seed=4, threads=1, progress=False, light_fraction=0.3)
    b = render(fr, integrator="bdpt", spp=3, seed=4, threads=2, progress=False, light_fraction=0.3)
    assert np.array_equal(a.image, b.image)
    # cornell-spheres has a mirror and a glass ball: the caustic default
    c = render(fr, integrator="bdpt", spp=3, seed=4, threads=2, progress=False, light_fraction=CAUSTIC_LIGHT_FRACTION)
    d = render(fr, integrator="bdpt", spp=3, seed=4, threads=2, progress=False)
    e = render(fr, integrator="bdpt", spp=3, seed=4, threads=2, progress=False, light_fraction=1.0)
    assert np.array_equal(c.image, d.image) and not np.array_equal(a.image, c.image)
    assert not np.array_equal(d.image, e.image)
    cb = load("cornell", width=16, height=16)       # diffuse only: a quarter
    f = render(cb, integrator="pt-lt", spp=2, seed=4, progress=False)
    g = render(cb, integrator="pt-lt", spp=2, seed=4, progress=False, light_fraction=DEFAULT_LIGHT_FRACTION)
    assert np.array_equal(f.image, g.image)
    for bad in (0, 0.0, 1.5, -0.2, True, "half"):
        with pytest.raises(ValueError, match="light_fraction must be a number in"):
            render(fr, integrator="pt-lt", spp=1, progress=False, light_fraction=bad)


@pytest.mark.statistical
@pytest.mark.slow
@pytest.mark.parametrize("scene,integrator", [("caustic", "bdpt"), ("veach_mis", "pt-lt")])
def test_light_fraction_agrees_with_mitsuba_reference(shared_dir, scene, integrator):
    ref = np.load(shared_dir / "refs" / f"{scene}_ref.npy").astype(np.float64)
    se = np.load(shared_dir / "refs" / f"{scene}_ref_se.npy").astype(np.float64)
    H, W, _ = ref.shape
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        res = render(str(shared_dir / "scenes" / f"{scene}.xml"), integrator=integrator, spp=256, width=W // 8,
                     height=H // 8, seed=37, progress=False, light_fraction=1.0)
    k = 8
    refb = ref.reshape(H // k, k, W // k, k, 3).mean((1, 3))
    seb = np.sqrt((se ** 2).reshape(H // k, k, W // k, k, 3).sum((1, 3))) / k ** 2
    _compare(res, refb, seb, f"{integrator} light_fraction=1 (Veach's) vs Mitsuba {scene}")


# ---- 7. more camera samples where only the camera's strategies work (delta_samples) ------------

def _pattern_mult(arrays, cam, delta_samples):
    """1 … 5 camera samples per iteration in a fixed pattern over the pixels (the furnace has no
    delta surface): every pixel's counts enter its own strategies' weights and those of the
    light-tracing splats it receives."""
    n = int(cam.width) * int(cam.height)
    return (1 + (np.arange(n) * 7) % 5).astype(np.int64)


def _six_everywhere(arrays, cam, delta_samples):
    """Six camera samples per iteration in every pixel (one entry: the same for all)."""
    return np.array([6], dtype=np.int64)


@pytest.mark.statistical
@pytest.mark.parametrize("integrator", ["bdpt", "pt-lt"])
@pytest.mark.parametrize("max_depth,fraction,mult,size,spp", [(3, 0.3, _pattern_mult, 12, 128),
                                                              (-1, 1.0, _pattern_mult, 12, 128),
                                                              (3, 1.0, _six_everywhere, 48, 256)])
def test_per_pixel_sample_counts_keep_the_furnace_exact(monkeypatch, integrator, max_depth, fraction, mult, size,
                                                        spp):
    """Any fixed allocation of camera samples over the pixels is unbiased: a pixel is the mean of
    its samples, each traces a light sub-path with probability light_fraction/mult, and the MIS
    counts follow (a join's count, the camera density t = 1 compares with). Six everywhere, at
    three segments, is where a light-tracing splat's weight taken with the joins' count of one
    sample (ρ for ρ/6) shows: the image 2·10⁻⁵ dark, t = −4.5 at 32² pixels and 128 iterations,
    −8.7 at this size (measured; the threshold is 5.24)."""
    import raylab.integrators.bdpt as bd
    monkeypatch.setattr(bd, "delta_pixel_samples", mult)
    le, rho = 0.5, 0.5
    fr = load("furnace", albedo=rho, emission=le, width=size, height=size)
    res = render(fr, integrator=integrator, spp=spp, seed=8, max_depth=max_depth, progress=False,
                 light_fraction=fraction)
    _assert_mean(res, _furnace_value(le, rho, max_depth),
                 f"{integrator} per-pixel samples {mult.__name__}, light_fraction={fraction} max_depth={max_depth}")


def test_delta_pixels_are_the_ones_seen_through_delta_lobes(shared_dir):
    """On caustic.xml the pixels given ``delta_samples`` are those whose centre ray meets the glass
    ball first; scenes without a delta-only material get one sample everywhere (one entry)."""
    from raylab.camera import camera_rays, pixel_centers
    from raylab.integrators.bdpt import DEFAULT_DELTA_SAMPLES, delta_pixel_samples
    from raylab.render import prepare_scene
    fr = prepare_scene(str(shared_dir / "scenes" / "caustic.xml"), 64, 64)
    mult = delta_pixel_samples(fr.arrays, fr.camera, 3)
    o, d = camera_rays(fr.camera, *pixel_centers(fr.camera))
    c = np.array([0.0, 0.5, 0.0])
    t = np.sum((c - o) * d, axis=-1)
    sees_ball = (np.linalg.norm(o + t[..., None] * d - c, axis=-1) < 0.5).reshape(-1)
    assert np.array_equal(mult, np.where(sees_ball, 3, 1)) and 0.05 < sees_ball.mean() < 0.2
    assert delta_pixel_samples(fr.arrays, fr.camera, 1).tolist() == [1]
    cb = load("cornell", width=16, height=16)
    assert delta_pixel_samples(cb.arrays, cb.camera, DEFAULT_DELTA_SAMPLES).tolist() == [1]


def test_delta_samples_default_and_checks():
    """The default applies where the scene has delta pixels (cornell-spheres' mirror and glass
    balls) and leaves other scenes bit for bit as with one sample; bad values are refused."""
    sp = load("cornell-spheres", width=24, height=20)
    a = render(sp, integrator="bdpt", spp=2, seed=4, progress=False)
    b = render(sp, integrator="bdpt", spp=2, seed=4, progress=False, delta_samples=1)
    assert not np.array_equal(a.image, b.image)
    cb = load("cornell", width=16, height=16)
    c = render(cb, integrator="pt-lt", spp=2, seed=4, progress=False)
    d = render(cb, integrator="pt-lt", spp=2, seed=4, progress=False, delta_samples=1)
    assert np.array_equal(c.image, d.image)
    for bad in (0, 65, 2.0, True, "4"):
        with pytest.raises(ValueError, match="delta_samples must be an integer between 1 and 64"):
            render(cb, integrator="bdpt", spp=1, progress=False, delta_samples=bad)
