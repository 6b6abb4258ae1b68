"""Built-in scenes (raylab.scene.builtin): names, analytic set-ups and equality with shared/scenes."""
import math
import warnings

import numpy as np
import pytest

from raylab.scene import SceneError, SceneWarning, builtin_names, describe_builtin, load, load_mitsuba, scene_info
from raylab.scene import arrays as A

PAIRS = [("cornell", "cbox.xml"), ("caustic", "caustic.xml"), ("veach-mis", "veach_mis.xml")]


def test_names_and_descriptions():
    names = builtin_names()
    for n in ("cornell", "caustic", "veach-mis", "furnace", "furnace-env", "cornell-glass", "cornell-mirror",
              "cornell-point", "cornell-spheres", "spheres", "teapot-in-stadium"):
        assert n in names
    described = builtin_names(describe=True)
    assert [n for n, _ in described] == names
    assert all(isinstance(d, str) and d and "\n" not in d for _, d in described)
    assert "subdivisions" in describe_builtin("teapot-in-stadium")
    with pytest.raises(SceneError, match="unknown built-in"):
        describe_builtin("nope")


@pytest.mark.parametrize("name", builtin_names())
def test_every_builtin_freezes_cleanly(name):
    with warnings.catch_warnings():
        warnings.simplefilter("error", SceneWarning)      # no dropped triangles, camera outside, lights present
        f = load(name, **({"subdivisions": 2} if name == "teapot-in-stadium" else {}))
    a = f.arrays
    assert a.n_prim > 0 and a.em_type.shape[0] > 0
    assert a.em_cdf[-1] == 1.0 and a.em_pmf.sum() == pytest.approx(1.0)
    assert sorted(a.bvh_prims.tolist()) == list(range(a.n_prim))
    assert (f.camera.width, f.camera.height) == (f.settings["width"], f.settings["height"])
    assert all(r.where == (None, None, None) for r in f.shapes)      # built in Python, no files read


@pytest.mark.parametrize("name, xml", PAIRS)
def test_shared_scenes_rebuilt_exactly(shared_dir, name, xml):
    built = load(name)
    loaded = load_mitsuba(shared_dir / "scenes" / xml)
    for field in A.SceneArrays._fields:
        x, y = getattr(built.arrays, field), getattr(loaded.arrays, field)
        assert np.asarray(x).dtype == np.asarray(y).dtype, field
        np.testing.assert_array_equal(x, y, err_msg=field)
    for field, x, y in zip(built.camera._fields, built.camera, loaded.camera):
        np.testing.assert_array_equal(x, y, err_msg=field)
    assert built.settings == loaded.settings
    assert [(r.kind, r.n_prims, r.material, r.emitter) for r in built.shapes] == \
        [(r.kind, r.n_prims, r.material, r.emitter) for r in loaded.shapes]


def test_furnace_scenes_are_analytic_setups():
    f = load("furnace")
    a = f.arrays
    assert a.n_sph == 1 and a.sph_flip[0] == 1 and a.sph_r[0] == 1.0
    np.testing.assert_allclose(a.sph_c[0], f.camera.origin)            # the camera at the centre
    assert a.mat_type[0] == A.MAT_DIFFUSE
    rho, le = a.mat_param[0, 0], a.em_param[0, 0]
    assert le / (1 - rho) == pytest.approx(1.0)                        # L = Le/(1 - albedo) everywhere
    f2 = load("furnace", albedo=0.8, emission=0.2)
    assert f2.arrays.em_param[0, 0] / (1 - f2.arrays.mat_param[0, 0]) == pytest.approx(1.0)
    e = load("furnace-env")
    assert e.arrays.env_em == 0 and e.arrays.sph_flip[0] == 0
    assert e.arrays.mat_param[0, 0] * e.arrays.em_param[0, 0] == pytest.approx(0.5)


def test_cornell_point_has_the_area_lights_flux():
    area = load("cornell").arrays
    point = load("cornell-point").arrays
    y = np.array([0.212671, 0.715160, 0.072169])
    flux_area = sum(math.pi * area.em_param[e, 11] * (y @ area.em_param[e, :3]) for e in range(2))
    assert point.em_type.tolist() == [A.EM_POINT]
    assert 4 * math.pi * (y @ point.em_param[0, :3]) == pytest.approx(flux_area)


def test_overrides():
    f = load("cornell", width=64, height=32, spp=4, max_depth=3)
    assert (f.camera.width, f.camera.height) == (64, 32)
    assert f.camera.tan_half_x == pytest.approx(math.tan(math.radians(39.3077 / 2)))
    assert f.camera.tan_half_y == pytest.approx(f.camera.tan_half_x / 2)
    assert f.settings["spp"] == 4 and f.settings["max_depth"] == 3
    small = load("teapot-in-stadium", subdivisions=1)
    assert small.arrays.n_tri == 2 + 80 + 12 * 12
    with pytest.raises(SceneError, match=r"unknown override\(s\) 'subdivisions'"):
        load("cornell", subdivisions=2)
    with pytest.raises(SceneError, match="subdivisions must be in 0..8"):
        load("teapot-in-stadium", subdivisions=20)


def test_teapot_in_stadium_is_clustered():
    f = load("teapot-in-stadium", subdivisions=3)
    a = f.arrays
    tea = next(r for r in f.shapes if r.name == "teapot")
    p = a.tri_p0[tea.first_prim:tea.first_prim + tea.n_prims]
    scene_vol = np.prod(a.bounds_hi - a.bounds_lo + [0, 1, 0])
    tea_vol = np.prod(p.max(axis=0) - p.min(axis=0))
    assert tea.n_prims > 0.8 * a.n_tri and tea_vol / scene_vol < 1e-5


def test_info_features_of_builtins():
    feats = {n: scene_info(load(n, **({"subdivisions": 1} if n == "teapot-in-stadium" else {})))["features"]
             for n in builtin_names()}
    assert feats["cornell"]["area_lights"] and not feats["cornell"]["delta_bsdf"] and not feats["cornell"]["environment"]
    assert feats["caustic"]["dielectric"] and feats["caustic"]["caustics"]
    assert feats["veach-mis"]["glossy"] and not feats["veach-mis"]["dielectric"]
    assert feats["cornell-point"]["delta_lights"] and not feats["cornell-point"]["area_lights"]
    assert feats["spheres"]["delta_lights"] and feats["spheres"]["environment"] and feats["spheres"]["glossy"]
    assert feats["cornell-mirror"]["only_delta_bsdf"] and not feats["cornell-mirror"]["dielectric"]


def test_load_mesh_file_directly(tmp_path):
    (tmp_path / "tri.obj").write_text("v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n")
    f = load(str(tmp_path / "tri.obj"), width=16, height=8)
    assert f.arrays.n_tri == 1 and f.arrays.env_em == 0
    assert (f.camera.width, f.camera.height) == (16, 8)
    assert f.camera.forward.tolist() == [0.0, 0.0, 1.0]
