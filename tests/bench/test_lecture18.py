"""The §18 scoring rules (raylab.bench.lecture18) on results whose answer is known."""
import math

import numpy as np
import pytest

from raylab.bench import lecture18 as L
from raylab.bench.references import Reference
from raylab.bench.suite import SUITES, BenchResult, radiance_integrators


def _result(curves, floor_se=0.0):
    """A BenchResult whose relMSE per (method, effect scene) at 2 s and 8 s is given."""
    res = BenchResult()
    img = np.ones((4, 4, 3))
    for e in L.EFFECTS:
        res.references[e.scene] = Reference(img, np.full_like(img, floor_se), 1.0, "test")
    for (m, scene), (short, long_) in curves.items():
        for t, r in ((2.0, short), (8.0, long_)):
            res.points.append(dict(scene=scene, integrator=m, budget_kind="time", budget=t, seed=0, time=t, spp=1.0,
                                   relmse=r, rmse=0.0, mean_rel_se=0.0, mse_over_var=1.0, compile_time=0.0,
                                   samples_per_s=1.0, rays_per_s=1.0))
    return res


def test_an_effect_is_rendered_when_its_error_falls_and_missing_when_it_stalls():
    floor = 1e-4 / (1 + 0.01) * 1.0          # relmse_floor of se=1e-2 on a reference of 1
    res = _result({("a", "cornell"): (4e-2, 1e-2),             # unbiased: 1/4
                   ("a", "caustic"): (4e-2, 1.7e-2),           # consistent: 4^(−2/3) ≈ 0.4
                   ("b", "cornell"): (4e-2, 3.9e-2),           # a stall: a bias or a missing path class
                   ("b", "caustic"): (1.5 * floor, 1.2 * floor)},   # already at the reference's noise
                  floor_se=1e-2)
    v = L.effect_verdicts(res)
    assert v[("a", "diffuse")]["ok"] and v[("a", "caustic")]["ok"]
    assert not v[("b", "diffuse")]["ok"]
    assert v[("b", "caustic")]["ok"]
    assert v[("a", "diffuse")]["ratio"] == pytest.approx((1e-2 - floor) / (4e-2 - floor))


def test_log_scales_give_ten_to_the_best_and_lose_points_per_factor():
    s = L.log_scale({"best": 1e-3, "ten": 1e-2, "hundred": 1e-1, "awful": 1e3, "none": math.nan}, 4.0, 10.0)
    assert s["best"] == 10 and s["ten"] == pytest.approx(6) and s["hundred"] == pytest.approx(2)
    assert s["awful"] == 0 and math.isnan(s["none"])
    lines = L.log_scale({"a": 100.0, "b": 400.0}, 2.0, 2.0)
    assert lines == {"a": 10.0, "b": pytest.approx(6.0)}


def test_speed_is_the_geometric_mean_over_the_reference_scenes():
    res = _result({("m", s): (1.0, r) for s, r in zip(L.SPEED_SCENES, (1e-2, 1e-3, 1e-4))})
    assert L.speed_errors(res)["m"] == pytest.approx(1e-3)


def test_code_lines_skip_docstrings_comments_and_blank_lines():
    text = L._module_path("raylab.bench.lecture18").read_text()
    n = L.code_lines("raylab.bench.lecture18")
    assert 0 < n < len(text.splitlines())
    assert n <= sum(1 for line in text.splitlines() if line.strip() and not line.strip().startswith("#"))


def test_import_closures_and_options():
    path = L.module_closure(L.method_modules("pt-mis"))
    assert "raylab.integrators._pathcommon" in path and "raylab.integrators.ppm" not in path
    assert "raylab.integrators" not in path            # the registry's __init__ imports every method
    assert "raylab.photons.kdtree" in L.module_closure(L.method_modules("sppm"))
    assert L.method_options("pt-mis") == ("wavefront",)
    assert {"alpha", "photons", "initial_radius"} <= set(L.method_options("ppm"))
    assert "light_paths" in L.method_options("lt")
    from raylab.integrators import common     # asking leaves the option check in place
    with pytest.raises(ValueError, match="no option"):
        common.check_opts({"bogus": 1}, ("a",), "x")
    from raylab.render import render
    with pytest.raises(ValueError, match="no option"):
        render("cornell", integrator="ppm", spp=1, width=4, height=4, progress=False, bogus=1)


def test_reference_cache_keys_follow_the_scene_contents():
    from raylab.bench.references import scene_fingerprint
    assert scene_fingerprint("caustic") == scene_fingerprint("caustic")
    assert scene_fingerprint("caustic") != scene_fingerprint("caustic-mirror")


def test_the_lecture_rows_and_suites_name_real_methods_and_scenes():
    from raylab.scene import builtin_names
    methods = radiance_integrators()
    assert all(m in methods for _, m, _ in L.LECTURE_ROWS)
    assert not {"albedo", "depth", "normals", "ao"} & set(methods)
    assert [e.scene for e in L.EFFECTS] == SUITES["lecture18"]["scenes"]
    assert set(SUITES["lecture18"]["scenes"]) <= set(builtin_names())
    for name in ("pt", "caustics", "lecture18"):
        assert SUITES[name]["times"], f"suite {name} compares at equal time"
