"""Photon maps and progressive photon mapping (lecture §14–15): roulette, furnace, consistency.

1. the slide's Russian roulette keeps the expected photon power (z-test) and, below survival 1,
   the largest channel exactly;
2. photon tracing is deterministic at any thread count, and the caustic pass stores exactly
   the caustic photons of the full pass (same numbers: the same paths up to their first
   diffuse bounce);
3. white furnace: the fixed-radius and the k-NN estimates from a photon map of a closed diffuse
   sphere that emits Le return the analytic reflected radiance ρ·Le/(1 − ρ), z-tested over
   independent query points (on a sphere the cap within chord distance r has area exactly πr²,
   so the estimates have no geometric bias);
4. consistency: ``sppm`` and ``pt-ppm`` errors against the Mitsuba references fall along a
   log-log line of clearly negative slope, and at a fixed radius (α = 1) the bias shrinks with
   the radius;
5. ``pt-ppm`` counts no path twice (its image mean matches the references) and every photon
   integrator is bit-identical at 1 and 2 threads.
"""
import math
import pathlib

import numpy as np
import pytest

from raylab.bench.metrics import block_mean
from raylab.integrators import registry
from raylab.photons.gather import FILTER_BOX, build_map, estimate_knn, gather_radius
from raylab.photons.kdtree import STACK
from raylab.photons.trace import (FLAG_CAUSTIC, FLAG_DIRECT, FLAG_INDIRECT, FLAGS_ALL, PhotonTracer,
                                  photon_roulette)
from raylab.render import prepare_scene, render
from raylab.sampling.sampler import make_sampler
from raylab.scene import builtin

SHARED = pathlib.Path(__file__).resolve().parents[2].parent / "shared"
PHOTON_METHODS = ["pm", "ppm", "sppm", "pt-ppm"]


def _ref(name, size):
    path = SHARED / "refs" / f"{name}_ref.npy"
    if not path.exists():
        pytest.skip(f"{path} not found (the shared references)")
    ref = np.load(path)
    return block_mean(ref, ref.shape[0] // size)


def test_photon_integrators_are_registered_as_consistent_or_not():
    assert set(PHOTON_METHODS) <= set(registry.names(unbiased=False, kind="iterative"))
    assert set(registry.names(consistent=True)) >= {"ppm", "sppm", "pt-ppm"}
    assert "pm" not in registry.names(consistent=True)


# ---- 1. roulette ----------------------------------------------------------------------------

@pytest.mark.parametrize("beta,w", [((1.0, 1.0, 1.0), (0.5, 0.5, 0.5)),
                                    ((2.0, 1.0, 0.5), (0.63, 0.065, 0.05)),
                                    ((0.3, 0.9, 0.6), (0.9, 1.2, 0.4))])
def test_roulette_keeps_the_expected_power(beta, w):
    """E[β'] = β ⊙ w per channel (z < 5 for 200 000 photons), and max(β') = max(β) while the
    survival probability is below 1: the slide's "the photon's power is not changed"."""
    rng = np.random.default_rng(7)
    u = rng.random(200_000)
    roulette = photon_roulette.py_func
    out = np.array([roulette(beta, w, x)[1] if roulette(beta, w, x)[0] else (0.0, 0.0, 0.0) for x in u])
    expect = np.array(beta) * np.array(w)
    se = out.std(axis=0, ddof=1) / math.sqrt(len(u))
    # (survival 1: no randomness, se = 0 and the mean is exact up to rounding)
    assert np.all(np.abs(out.mean(axis=0) - expect) <= 5.0 * se + 1e-9 * expect), (out.mean(axis=0), expect, se)
    q = max(b * x for b, x in zip(beta, w)) / max(beta)
    alive = out.max(axis=1) > 0
    assert abs(alive.mean() - min(q, 1.0)) < 5 * math.sqrt(q * (1 - min(q, 1.0)) / len(u)) + 1e-12
    if q < 1.0:
        np.testing.assert_allclose(out[alive].max(axis=1), max(beta), rtol=1e-12)


# ---- 2. photon passes -----------------------------------------------------------------------

def _tracer(scene, **kw):
    frozen = prepare_scene(scene)
    return frozen, PhotonTracer(frozen.arrays, make_sampler("independent", seed=3), -1, **kw)


def test_photon_pass_is_deterministic_and_the_caustic_pass_matches_the_full_one():
    import numba
    frozen, full = _tracer(builtin.cornell_glass())
    prev = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        a = full.trace(3000, 5)
        numba.set_num_threads(2)
        b = full.trace(3000, 5)
    finally:
        numba.set_num_threads(prev)
    for x, y in zip(a[:4], b[:4]):
        np.testing.assert_array_equal(x, y)
    assert set(np.unique(a.flag)) == {FLAG_DIRECT, FLAG_CAUSTIC, FLAG_INDIRECT}
    _, caustic = _tracer(builtin.cornell_glass(), store_mask=FLAG_CAUSTIC, caustic_only=True)
    c = caustic.trace(3000, 5)
    keep = a.flag == FLAG_CAUSTIC
    assert keep.sum() > 20 and c.rays < a.rays
    np.testing.assert_array_equal(c.pos, a.pos[keep])
    np.testing.assert_array_equal(c.power, a.power[keep])


def test_photon_buffer_overflow_reruns_with_the_same_photons():
    frozen, small = _tracer(builtin.cornell(), per_path=1)
    _, large = _tracer(builtin.cornell(), per_path=16)
    a = small.trace(2000, 1)
    b = large.trace(2000, 1)
    assert small.cap > 256          # it overflowed and doubled
    np.testing.assert_array_equal(a.pos, b.pos)


# ---- 3. furnace -----------------------------------------------------------------------------

def test_white_furnace_photon_map_returns_the_analytic_radiance():
    """Closed sphere, albedo ρ, emitting Le inward: reflected radiance ρ·Le/(1 − ρ) everywhere.

    200 query points of a Fibonacci lattice on the sphere (≈ 0.25 apart: 5 gather radii, 10 k-NN
    radii), each an estimate from one photon map: their photons are disjoint, the estimates
    independent, and the z-test uses their spread."""
    rho, Le = 0.5, 0.5
    frozen, tracer = _tracer(builtin.furnace(albedo=rho, emission=Le))
    ph = tracer.trace(200_000, 0)
    pm = build_map(ph)
    i = np.arange(200) + 0.5
    z = 1.0 - 2.0 * i / 200
    phi = math.pi * (1.0 + math.sqrt(5.0)) * i
    q = np.stack([np.sqrt(1 - z * z) * np.cos(phi), np.sqrt(1 - z * z) * np.sin(phi), z], axis=1)
    r = 0.05
    out_idx = np.zeros(100_000, np.int64)
    stack = np.zeros(STACK, np.int64)
    heap_d2 = np.zeros(50)
    heap_idx = np.zeros(50, np.int64)
    est = []
    est_knn = []
    m = int(frozen.arrays.prim_mat[0])
    for x in q:
        n = tuple(-x)                              # the inward normal (flip_normals)
        f, M, total = gather_radius(frozen.arrays, pm, m, tuple(x), n, n, n, r * r, FLAGS_ALL, out_idx, stack)
        assert total <= out_idx.shape[0]
        est.append(np.array(f) * pm.inv_n / (math.pi * r * r))
        L, r2 = estimate_knn(frozen.arrays, pm, m, tuple(x), n, n, n, 50, np.inf, FLAGS_ALL, FILTER_BOX, heap_d2,
                             heap_idx)
        est_knn.append(L)
    expect = rho * Le / (1 - rho)
    # fixed radius, and k-NN with the (k − 1)/(πr²) density (with k/(πr²) it would be 2 % high: z ≈ 7)
    for e in (np.array(est), np.array(est_knn)):
        mean = e.mean(axis=0)
        se = e.std(axis=0, ddof=1) / math.sqrt(len(e))
        assert np.all(se < 0.02 * expect)
        z = np.abs(mean - expect) / se
        assert np.all(z < 5.0), (mean, expect, z)


# ---- 4. consistency -------------------------------------------------------------------------

def _rel_mse(img, ref):
    return float(np.mean((img - ref) ** 2 / (ref ** 2 + 1e-2)))


@pytest.mark.parametrize("scene,integrator", [("cbox", "sppm"), ("caustic", "pt-ppm"), ("caustic", "sppm")])
def test_error_falls_along_a_line_of_negative_slope(scene, integrator):
    """relMSE against the reference at 4, 16, 64 iterations (64², the reference block-averaged):
    the fitted log-log slope is below −0.4 (−2/3 is the asymptote with α = 2/3; the reference's
    own noise floor is two orders lower at this size) and every step lowers the error."""
    size = 64
    ref = _ref(scene, size)
    xml = SHARED / "scenes" / f"{scene}.xml"
    its = [4, 16, 64]
    errs = [_rel_mse(render(str(xml), integrator=integrator, spp=n, width=size, height=size, seed=2,
                            progress=False, photons=16_384).image, ref) for n in its]
    slope = np.polyfit(np.log(its), np.log(errs), 1)[0]
    assert errs[0] > errs[1] > errs[2], errs
    assert slope < -0.4, (slope, errs)


def test_bias_at_a_fixed_radius_shrinks_with_the_radius():
    """α = 1 keeps the radius fixed (pure density estimation): on cbox the squared bias —
    relMSE minus the variance from the iteration spread — falls with the radius."""
    size = 32
    ref = _ref("cbox", size)
    xml = SHARED / "scenes" / "cbox.xml"
    bias2 = []
    for r0 in (0.2, 0.1, 0.05):
        res = render(str(xml), integrator="sppm", spp=48, width=size, height=size, seed=4, progress=False,
                     alpha=1.0, radius="global", initial_radius=r0, photons=32_768)
        var = float(np.mean(res.stderr ** 2 / (ref ** 2 + 1e-2)))
        bias2.append(_rel_mse(res.image, ref) - var)
    assert bias2[0] > 1.5 * bias2[1] > 0 and bias2[1] > 1.2 * bias2[2], bias2


# ---- 5. no path counted twice, determinism --------------------------------------------------

@pytest.mark.parametrize("scene", ["caustic", "cbox"])
def test_pt_ppm_image_mean_matches_the_reference(scene):
    """If a caustic path were counted by both halves the caustic would be twice as bright (on
    ``caustic`` it is about 5 % of the image); if it were counted by neither, missing. The
    image mean agrees with the reference within 5 standard errors of the batch means plus 0.5 %
    (the blur of a consistent method at 64 iterations)."""
    size = 64
    ref = _ref(scene, size)
    res = render(str(SHARED / "scenes" / f"{scene}.xml"), integrator="pt-ppm", spp=64, width=size, height=size,
                 seed=6, progress=False)
    means = res.batch_means.mean(axis=1)
    se = means.std(ddof=1) / math.sqrt(len(means))
    assert abs(res.image.mean() - ref.mean()) < 5 * se + 0.005 * ref.mean(), (res.image.mean(), ref.mean(), se)


def test_pt_ppm_is_pt_mis_in_a_scene_without_caustics():
    """No specular surface, no caustic: pt-ppm records and cuts nothing, traces no photons and
    gives pt-mis's image bit for bit at equal samples."""
    kw = dict(spp=6, width=24, height=24, seed=5, progress=False)
    a = render(builtin.cornell(), integrator="pt-ppm", **kw)
    b = render(builtin.cornell(), integrator="pt-mis", **kw)
    np.testing.assert_array_equal(a.image, b.image)


@pytest.mark.parametrize("integrator", PHOTON_METHODS)
def test_photon_integrators_are_deterministic_at_any_thread_count(integrator):
    kw = dict(integrator=integrator, spp=3, width=24, height=24, seed=9, progress=False)
    a = render(builtin.cornell_glass(), threads=1, **kw)
    b = render(builtin.cornell_glass(), threads=2, **kw)
    np.testing.assert_array_equal(a.image, b.image)
    assert np.isfinite(a.image).all() and a.image.mean() > 0


def test_options_are_checked():
    with pytest.raises(ValueError, match="alpha"):
        render(builtin.cornell(), integrator="sppm", spp=1, width=8, height=8, alpha=1.5, progress=False)
    with pytest.raises(ValueError, match="radius"):
        render(builtin.cornell(), integrator="ppm", spp=1, width=8, height=8, radius="fixed", progress=False)
    with pytest.raises(ValueError, match="filter"):
        render(builtin.cornell(), integrator="pm", spp=1, width=8, height=8, filter="gauss", progress=False)
    with pytest.raises(ValueError, match="no option"):
        render(builtin.cornell(), integrator="pm", spp=1, width=8, height=8, pt_spp=2, progress=False)


def test_ppm_radius_update_closed_form():
    """One progressive step (Hachisuka et al. 2008), pixel by pixel, against the closed form:
    N' = N + αM, r'² = r²·(N + αM)/(N + M), τ' = (τ + βΦ)·(N + αM)/(N + M); a pixel that gathered
    no photon keeps its radius; the global rule (Knaus & Zwicker 2011) multiplies every r² by
    (i + 1 + α)/(i + 2)."""
    from raylab.integrators.ppm import VisiblePoints, _update
    n, alpha = 4, 2.0 / 3.0
    z3 = lambda: np.zeros((n, 3))  # noqa: E731
    beta = np.full((n, 3), 0.5)
    vp = VisiblePoints(np.ones(n, np.int8), z3(), z3(), z3(), z3(), np.zeros(n, np.int64), beta, z3())
    phi = np.array([[1.0, 2.0, 3.0], [0.0, 0.0, 0.0], [4.0, 4.0, 4.0], [0.5, 0.5, 0.5]])
    M = np.array([10.0, 0.0, 3.0, 1.0])
    N0 = np.array([0.0, 5.0, 7.0, 100.0])
    r2_0 = np.array([0.04, 0.01, 0.09, 0.0025])
    tau0 = np.array([[0.0] * 3, [1.0] * 3, [2.0] * 3, [0.1] * 3])
    for rule in (0, 1):
        r2, N, tau = r2_0.copy(), N0.copy(), tau0.copy()
        frame, bad, ld = z3(), np.zeros(n, np.int64), z3()
        _update(vp, phi, M, r2, N, tau, ld, frame, bad, 1000.0, rule, alpha, 3)
        if rule == 0:
            shrink = np.where(M > 0, (N0 + alpha * M) / np.maximum(N0 + M, 1e-300), 1.0)
            np.testing.assert_allclose(r2, r2_0 * shrink, rtol=1e-14)
            np.testing.assert_allclose(N, np.where(M > 0, N0 + alpha * M, N0), rtol=1e-14)
            np.testing.assert_allclose(tau, (tau0 + beta * phi) * shrink[:, None], rtol=1e-14)
        else:
            np.testing.assert_allclose(r2, r2_0 * (3 + 1 + alpha) / (3 + 2), rtol=1e-14)
        # this iteration's estimate: βΦ / (N_emitted π r²) at the radius the photons were gathered with
        np.testing.assert_allclose(frame, beta * phi / (1000.0 * np.pi * r2_0[:, None]), rtol=1e-14)
