"""The benchmark harness itself: metrics against hand-computed values, references at reduced
resolution, and a biased integrator showing an error floor where an unbiased one keeps falling."""
import numpy as np
import pytest

from raylab.bench import metrics
from raylab.bench.references import Reference


def test_metrics_hand_computed():
    ref = np.zeros((1, 2, 3))
    ref[0, 1] = 1.0
    x = ref.copy()
    x[0, 0] = 0.1          # error 0.1 where ref = 0  -> (0.01)/(0+0.01) = 1
    x[0, 1] = 1.2          # error 0.2 where ref = 1  -> 0.04/1.01
    assert metrics.rmse(x, ref) == pytest.approx(np.sqrt((3 * 0.01 + 3 * 0.04) / 6))
    assert metrics.relmse(x, ref) == pytest.approx((3 * 1.0 + 3 * 0.04 / 1.01) / 6)
    assert metrics.efficiency(0.01, 2.0) == pytest.approx(50.0)
    se = np.full_like(ref, 0.1)
    assert metrics.chi2_per_pixel(x, se, ref, np.zeros_like(ref)) == pytest.approx((3 * 1 + 3 * 4) / 6)
    assert metrics.mse_over_variance(x, se, ref, np.zeros_like(ref)) == pytest.approx(
        (3 * 0.01 / 0.01 + 3 * 0.04 / 1.01) / (3 * 0.01 / 0.01 + 3 * 0.01 / 1.01))
    with pytest.raises(ValueError):
        metrics.rmse(x, ref[:, :1])


def test_expected_relmse_matches_definition():
    rng = np.random.default_rng(0)
    ref = rng.uniform(0, 1, (4, 4, 3))
    se = rng.uniform(0, 0.01, (4, 4, 3))
    got = metrics.expected_relmse(ref, se, ref_spp=1000, spp=10)
    assert got == pytest.approx(np.mean((se ** 2 * 100 + se ** 2) / (ref ** 2 + 0.01)))
    assert metrics.relmse_floor(ref, se) < got


def test_block_reduction_of_reference():
    rng = np.random.default_rng(1)
    img = rng.uniform(0, 1, (8, 12, 3))
    se = rng.uniform(0, 0.1, (8, 12, 3))
    r = Reference(img, se, 100.0, "test").at_resolution(6, 4)
    assert r.image.shape == (4, 6, 3)
    assert r.image[0, 0, 0] == pytest.approx(img[:2, :2, 0].mean())
    assert r.stderr[1, 2, 1] == pytest.approx(np.sqrt((se[2:4, 4:6, 1] ** 2).sum()) / 4)
    assert r.spp == 400.0
    with pytest.raises(ValueError):
        Reference(img, se, 1.0, "test").at_resolution(5, 4)


@pytest.mark.slow
@pytest.mark.statistical
def test_biased_integrator_shows_error_floor(shared_dir):
    """pt-mis truncated at max_depth=2 (direct light only) is biased: 16× the samples barely
    move its error and its squared error stays far above the variance its σ image predicts; the full pt-mis error falls by about 16×."""
    from raylab.bench.suite import run_bench
    kw = dict(scenes=["cornell"], integrators=["pt-mis"], spp=[4, 64], seeds=[0], scale=8, log=lambda *a: None)
    unbiased = {p["budget"]: p for p in run_bench(**kw).points}
    biased = {p["budget"]: p for p in run_bench(**kw, max_depth=2).points}
    assert unbiased[64]["relmse"] < unbiased[4]["relmse"] / 6
    assert unbiased[64]["mse_over_var"] < 2.0
    assert biased[64]["relmse"] > biased[4]["relmse"] / 2
    assert biased[64]["mse_over_var"] > 20.0


def test_mitsuba_variant_choice(monkeypatch):
    """The peer comparison says which Mitsuba variant it runs: the environment's choice, else
    scalar_rgb when no LLVM 19 library exists (llvm_ad_rgb is probed in a child process)."""
    from raylab.bench import suite
    logged = []
    monkeypatch.setattr(suite, "_VARIANT", [])
    monkeypatch.setenv("RAYLAB_MITSUBA_VARIANT", "scalar_spectral")
    assert suite.mitsuba_variant(logged.append) == "scalar_spectral"
    assert suite.mitsuba_variant(logged.append) == "scalar_spectral" and len(logged) == 1  # chosen once
    monkeypatch.setattr(suite, "_VARIANT", [])
    monkeypatch.delenv("RAYLAB_MITSUBA_VARIANT")
    monkeypatch.delenv("DRJIT_LIBLLVM_PATH", raising=False)
    monkeypatch.setattr(suite, "LLVM_GLOBS", ())
    assert suite.mitsuba_variant(logged.append) == "scalar_rgb"
    assert "libllvm19" in logged[-1]
