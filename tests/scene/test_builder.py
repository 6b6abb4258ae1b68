"""The scene builder (raylab.scene.builder) and the scene summary (raylab.scene.info)."""
import math
import warnings

import numpy as np
import pytest

from raylab.materials import params as mp
from raylab.scene import Scene, SceneError, SceneWarning, format_info, resize_camera, scene_info
from raylab.scene import arrays as A
from raylab.scene import transform as T
from raylab.scene.builder import camera_inside, emitter_power, perspective_camera

Y = np.array([0.212671, 0.715160, 0.072169])


def _quiet_freeze(s, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SceneWarning)
        return s.freeze(**kw)


def _scene_with_light():
    s = Scene("t", width=32, height=24, spp=4)
    s.look_at((0, 0, 5), (0, 0, 0))
    s.set_environment(0.1)
    return s


# ---- shapes and their Mitsuba local frames ---------------------------------------------------

def test_rectangle_frame_area_uv():
    s = _scene_with_light()
    s.add_rectangle()
    a = s.freeze().arrays
    assert a.n_tri == 2
    np.testing.assert_allclose(a.tri_ng, [[0, 0, 1], [0, 0, 1]])
    np.testing.assert_allclose(a.tri_n, np.tile([0.0, 0.0, 1.0], (2, 3, 1)))
    area = 0.5 * np.linalg.norm(np.cross(a.tri_e1, a.tri_e2), axis=1)
    assert area.sum() == pytest.approx(4.0)
    p = np.stack([a.tri_p0, a.tri_p0 + a.tri_e1, a.tri_p0 + a.tri_e2], axis=1)
    # Mitsuba's rectangle uv = ((x + 1)/2, (y + 1)/2)
    np.testing.assert_allclose(a.tri_uv, (p[..., :2] + 1) / 2)


def test_transform_order_and_rotation_handedness():
    # <scale/><rotate x=1 angle=-90/><translate y=-1/>: M = T·R·S; a +z normal goes to +y
    m = T.compose([("scale", {"x": "2", "y": "3"}), ("rotate", {"x": "1", "angle": "-90"}),
                   ("translate", {"y": "-1"})])
    np.testing.assert_allclose(m, T.translate((0, -1, 0)) @ T.rotate((1, 0, 0), -90) @ T.scale((2, 3, 1)),
                               atol=1e-15)
    s = _scene_with_light()
    s.add_rectangle(m)
    a = s.freeze().arrays
    np.testing.assert_allclose(a.tri_ng, [[0, 1, 0], [0, 1, 0]], atol=1e-12)
    p = np.concatenate([a.tri_p0, a.tri_p0 + a.tri_e1, a.tri_p0 + a.tri_e2])
    np.testing.assert_allclose(p[:, 1], -1.0, atol=1e-12)
    np.testing.assert_allclose([p[:, 0].min(), p[:, 0].max(), p[:, 2].min(), p[:, 2].max()], [-2, 2, -3, 3],
                               atol=1e-12)


def test_cube_outward_flat_normals():
    s = _scene_with_light()
    m = T.translate((1, 2, 3)) @ T.rotate((0, 1, 0), 30) @ T.scale((0.5, 1.0, 2.0))
    s.add_cube(m)
    a = s.freeze().arrays
    assert a.n_tri == 12
    centroid = a.tri_p0 + (a.tri_e1 + a.tri_e2) / 3
    out = centroid - np.array([1, 2, 3])
    assert np.all(np.einsum("ij,ij->i", a.tri_ng, out) > 0)
    np.testing.assert_allclose(a.tri_n, np.repeat(a.tri_ng[:, None, :], 3, axis=1), atol=1e-12)
    area = 0.5 * np.linalg.norm(np.cross(a.tri_e1, a.tri_e2), axis=1).sum()
    assert area == pytest.approx(8 * (0.5 * 1 + 1 * 2 + 0.5 * 2))


def test_disk_fan_preserves_area_and_faces_plus_z():
    s = _scene_with_light()
    s.add_disk(T.scale((0.5, 0.5, 1)))
    a = s.freeze().arrays
    assert a.n_tri == 128
    area = 0.5 * np.linalg.norm(np.cross(a.tri_e1, a.tri_e2), axis=1).sum()
    assert area == pytest.approx(math.pi * 0.25, rel=1e-12)
    np.testing.assert_allclose(a.tri_ng, np.tile([0, 0, 1.0], (128, 1)), atol=1e-12)
    rim = np.linalg.norm(np.concatenate([a.tri_p0 + a.tri_e1, a.tri_p0 + a.tri_e2]), axis=1)
    assert np.max(np.abs(rim - 0.5)) < 3.1e-4 * 0.5
    # edge midpoints are inside the circle by at most the same tolerance
    mid = np.linalg.norm(a.tri_p0 + 0.5 * (a.tri_e1 + a.tri_e2), axis=1)
    assert np.max(np.abs(mid - 0.5)) < 3.1e-4 * 0.5


def test_sphere_to_world_and_flip():
    s = _scene_with_light()
    s.add_sphere((1, 0, 0), 0.5, to_world=T.translate((0, 2, 0)) @ T.scale(3.0), flip_normals=True)
    a = s.freeze().arrays
    np.testing.assert_allclose(a.sph_c, [[3, 2, 0]])
    np.testing.assert_allclose(a.sph_r, [1.5])
    assert a.sph_flip.dtype == np.int8 and a.sph_flip[0] == 1
    with pytest.raises(SceneError, match="uniform scale"):
        Scene().add_sphere(to_world=T.scale((1, 2, 1)))
    with pytest.raises(SceneError, match="radius"):
        Scene().add_sphere(radius=-1)


def test_flip_normals_and_mirroring_transform():
    s = _scene_with_light()
    s.add_rectangle(flip_normals=True)
    s.add_rectangle(T.scale((-1, 1, 1)))          # det < 0: front stays +z (the transformed normal)
    a = s.freeze().arrays
    np.testing.assert_allclose(a.tri_ng[:2], [[0, 0, -1]] * 2)
    np.testing.assert_allclose(a.tri_n[:2], np.tile([0, 0, -1.0], (2, 3, 1)))
    np.testing.assert_allclose(a.tri_ng[2:], [[0, 0, 1]] * 2)
    np.testing.assert_allclose(a.tri_n[2:], np.tile([0, 0, 1.0], (2, 3, 1)))


def test_mesh_normals_inverse_transpose_and_smooth_normals():
    # a tilted plane with given normals, under non-uniform scale: normals use the inverse transpose
    v = np.array([[0, 0, 0], [1, 0, 1], [0, 1, 0]], dtype=float)
    n0 = np.cross(v[1] - v[0], v[2] - v[0])
    n0 /= np.linalg.norm(n0)
    s = _scene_with_light()
    m = T.scale((1, 1, 3))
    s.add_mesh(v, [[0, 1, 2]], normals=np.tile(n0, (3, 1)), to_world=m)
    a = s.freeze().arrays
    np.testing.assert_allclose(a.tri_n[0], np.tile(a.tri_ng[0], (3, 1)), atol=1e-12)
    # smooth_normals on a sphere mesh: angle-weighted normals are nearly radial
    import trimesh
    ico = trimesh.creation.icosphere(subdivisions=3)
    s = _scene_with_light()
    s.add_mesh(ico.vertices, ico.faces, smooth_normals=True)
    a = s.freeze().arrays
    p = np.stack([a.tri_p0, a.tri_p0 + a.tri_e1, a.tri_p0 + a.tri_e2], axis=1)
    radial = p / np.linalg.norm(p, axis=2, keepdims=True)
    assert np.min(np.einsum("tij,tij->ti", a.tri_n, radial)) > 0.999
    assert np.allclose(np.linalg.norm(a.tri_n, axis=2), 1.0)


def test_degenerate_triangles_dropped_with_count():
    s = _scene_with_light()
    v = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0]]
    s.add_mesh(v, [[0, 1, 2], [0, 1, 3], [1, 1, 2], [0, 2, 1]], name="bad mesh")
    with pytest.warns(SceneWarning, match=r"'bad mesh': dropped 2 degenerate .* of 4"):
        f = s.freeze()
    assert f.arrays.n_tri == 2
    assert f.shapes[0].dropped == 2 and f.shapes[0].n_prims == 2


def test_nan_vertices_and_bad_indices_are_scene_errors():
    s = Scene()
    with pytest.raises(SceneError, match=r"mesh 'm': 1 of 3 vertices are NaN or infinite"):
        s.add_mesh([[0, 0, 0], [np.nan, 0, 0], [0, 1, 0]], [[0, 1, 2]], name="m")
    with pytest.raises(SceneError, match="out of range"):
        s.add_mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 3]])
    with pytest.raises(SceneError, match=r"shape \(V, 3\)"):
        s.add_mesh([[0, 0], [1, 0], [0, 1]], [[0, 1, 2]])
    with pytest.raises(SceneError, match="no faces"):
        s.add_mesh([[0, 0, 0]], np.zeros((0, 3), int))


def test_materials_deduplicated_and_default_diffuse():
    s = _scene_with_light()
    s.add_rectangle()                                   # default
    s.add_rectangle(T.translate((0, 0, -1)), mp.diffuse(0.5))   # the same row
    s.add_sphere((0, 0, -3), 0.5, mp.dielectric(1.5, 1.0))
    s.add_cube(T.translate((3, 0, 0)), mp.twosided(mp.diffuse((0.1, 0.2, 0.3))))
    a = s.freeze().arrays
    # one row per distinct material, numbered in primitive order (triangles, then spheres)
    assert a.mat_type.tolist() == [A.MAT_DIFFUSE, A.MAT_DIFFUSE, A.MAT_DIELECTRIC]
    np.testing.assert_allclose(a.mat_param[0, :3], 0.5)
    assert a.prim_mat.tolist() == [0, 0, 0, 0] + [1] * 12 + [2]
    assert a.mat_flags[1] & A.MATF_TWOSIDED and not a.mat_flags[0] & A.MATF_TWOSIDED
    np.testing.assert_allclose(a.mat_param[2, 0], 1.5)


def test_dtypes_contiguity_and_empty_categories():
    s = _scene_with_light()
    s.add_rectangle()
    a = s.freeze().arrays
    for name in a._fields:
        x = getattr(a, name)
        if name == "env_em":
            assert isinstance(x, np.int64)
            continue
        assert x.flags.c_contiguous, name
        if name in ("prim_mat", "prim_light", "mat_type", "mat_flags", "mat_lobes", "em_type", "em_prim", "bvh_offset",
                    "bvh_count", "bvh_axis", "bvh_prims", "bvh4_node"):
            assert x.dtype == np.int32, name
        elif name == "sph_flip":
            assert x.dtype == np.int8
        else:
            assert x.dtype == np.float64, name
    assert a.sph_c.shape == (0, 3) and a.sph_r.shape == (0,) and a.sdf_lo.shape == (0, 3)
    assert a.sdf_code.shape[0] == 0 and a.sdf_code.ndim == 2
    assert a.mat_param.shape == (1, A.MAT_NPARAM) and a.em_param.shape == (1, A.EM_NPARAM)
    assert sorted(a.bvh_prims.tolist()) == [0, 1]
    assert a.bvh_lo.shape[1] == 3 and a.bvh_count.sum() == 2


def test_emitter_table_by_flux():
    s = Scene("lights", width=16, height=16)
    s.look_at((0, 0, 10), (0, 0, 0))
    s.add_rectangle(T.scale((0.5, 0.25, 1)), emission=(2.0, 1.0, 0.5), name="rect light")   # area 0.5
    s.add_sphere((3, 0, 0), 0.2, emission=4.0)
    s.add_point_light((0, 2, 0), (1.0, 2.0, 3.0))
    s.add_spot_light((0, 3, 0), (0, 0, 0), intensity=5.0, cutoff_angle=30.0, beam_width=10.0)
    s.add_directional_light((0, -1, 0), 0.5)
    s.set_environment(0.01)
    f = s.freeze()
    a = f.arrays
    assert a.em_type.tolist() == [A.EM_AREA_TRI, A.EM_AREA_TRI, A.EM_AREA_SPHERE, A.EM_POINT, A.EM_SPOT,
                                  A.EM_DIRECTIONAL, A.EM_CONSTANT]
    assert a.env_em == 6
    assert a.em_prim.tolist() == [0, 1, 2, -1, -1, -1, -1]
    assert a.prim_light.tolist() == [0, 1, 2]
    np.testing.assert_allclose(a.em_param[:2, 11], [0.25, 0.25])
    np.testing.assert_allclose(a.em_param[2, 11], 4 * math.pi * 0.04)
    np.testing.assert_allclose(a.em_param[4, 6:9], [0, -1, 0])
    np.testing.assert_allclose(a.em_param[4, 9:11], np.radians([30.0, 10.0]))
    r = 0.5 * np.linalg.norm(a.bounds_hi - a.bounds_lo)
    # spot flux: 2π I ∫ falloff(θ) sin θ dθ with Mitsuba's linear-in-angle falloff (numerical quadrature)
    th = np.linspace(0, math.radians(30), 200001)
    fall = np.clip((math.radians(30) - th) / math.radians(20), 0, 1)
    fall[th <= math.radians(10)] = 1
    spot = 2 * math.pi * 5.0 * np.trapezoid(fall * np.sin(th), th)
    expected = np.array([math.pi * 0.25 * (Y @ [2, 1, 0.5])] * 2 + [math.pi * 4 * math.pi * 0.04 * 4.0,
                        4 * math.pi * (Y @ [1, 2, 3]), spot, math.pi * r * r * 0.5,
                        4 * math.pi ** 2 * r * r * 0.01])
    np.testing.assert_allclose(a.em_pmf, expected / expected.sum(), rtol=1e-9)
    np.testing.assert_allclose(a.em_cdf, np.concatenate([[0], np.cumsum(a.em_pmf)]), atol=1e-15)
    assert a.em_cdf[-1] == 1.0 and np.all(np.diff(a.em_cdf) >= 0)
    for e in range(len(a.em_type)):
        assert emitter_power(int(a.em_type[e]), a.em_param[e], r) == pytest.approx(expected[e])


def test_zero_power_emitters_selected_uniformly_and_no_emitter_warning():
    s = Scene()
    s.look_at((0, 0, 5), (0, 0, 0))
    s.add_rectangle()
    with pytest.warns(SceneWarning, match="no emitters"):
        a = s.freeze().arrays
    assert a.em_type.shape == (0,) and a.em_cdf.tolist() == [0.0] and a.env_em == -1
    s.set_environment(0.0)
    s.add_point_light((0, 1, 0), 0.0)
    a = _quiet_freeze(s).arrays
    np.testing.assert_allclose(a.em_pmf, [0.5, 0.5])


def test_empty_scene_is_an_error():
    s = Scene("nothing")
    s.set_environment(1.0)
    with pytest.raises(SceneError, match="'nothing' is empty"):
        s.freeze()


def test_default_camera_is_mitsubas():
    s = Scene(width=64, height=48)
    s.add_cube(T.translate((1, 2, 3)))
    s.set_environment(1)
    with pytest.warns(SceneWarning, match="no camera"):
        f = s.freeze()
    d = 2 / (2 * math.tan(math.radians(22.5)))
    np.testing.assert_allclose(f.camera.origin, [1, 2, 2 - d])
    np.testing.assert_allclose(f.camera.forward, [0, 0, 1])
    np.testing.assert_allclose(f.camera.right, [-1, 0, 0])       # camera-local +x (world +x) is the left
    assert f.camera.tan_half_x == pytest.approx(math.tan(math.radians(22.5)))
    assert f.camera.near == pytest.approx(d / 100)


def test_camera_inside_geometry_warns():
    s = Scene()
    s.add_sphere((0, 0, 0), 1.0)
    s.set_environment(1)
    s.look_at((0, 0, 0.5), (0, 0, -1))
    with pytest.warns(SceneWarning, match="inside sphere"):
        s.freeze()
    s = Scene()
    s.add_cube(name="box")
    s.set_environment(1)
    s.look_at((0.1, 0.2, 0.3), (0, 0, -1))
    with pytest.warns(SceneWarning, match="inside the closed cube 'box'"):
        s.freeze()
    # outside, or inside a sphere whose normals point inwards: no warning
    for flip, origin in ((False, (0, 0, 5)), (True, (0, 0, 0.5))):
        s = Scene()
        s.add_sphere((0, 0, 0), 1.0, flip_normals=flip)
        s.add_cube(T.translate((5, 0, 0)))
        s.set_environment(1)
        s.look_at(origin, (0, 0, -1))
        with warnings.catch_warnings():
            warnings.simplefilter("error", SceneWarning)
            f = s.freeze()
        assert camera_inside(f.arrays, f.camera.origin, f.shapes) is None


def test_sdf_objects_stored_and_camera_inside_sdf():
    from raylab.geometry import sdf
    row, lo, hi = sdf.sphere(1.0).encode()
    s = _scene_with_light()
    s.add_sdf(row, lo, hi, material=mp.diffuse(0.3), name="blob")
    s.add_rectangle(T.translate((0, -2, 0)))
    f = s.freeze()
    a = f.arrays
    assert a.n_sdf == 1 and a.n_prim == 3
    np.testing.assert_array_equal(a.sdf_code[0, :len(row)], row)
    np.testing.assert_allclose(a.sdf_lo[0], lo)
    assert a.prim_mat[2] == 1 and a.mat_param[1, 0] == 0.3     # the rectangle (a triangle) comes first
    assert "blob" in camera_inside(a, np.zeros(3), f.shapes)
    with pytest.raises(SceneError, match="emissive SDF"):
        s.add_sdf(row, lo, hi, emission=1.0)


def test_settings_validation_and_camera_resize():
    s = _scene_with_light()
    s.add_rectangle()
    s.settings["width"] = 0
    with pytest.raises(SceneError, match="width"):
        s.freeze()
    s.settings["width"] = 64
    s.settings["max_depth"] = 0
    with pytest.raises(SceneError, match="max_depth"):
        s.freeze()
    s.settings["max_depth"] = 3
    f = s.freeze()                                   # camera was 32x24; settings ask for 64x24
    assert (f.camera.width, f.camera.height) == (64, 24)
    cam = s.camera
    assert f.camera.tan_half_x == cam.tan_half_x
    assert f.camera.tan_half_y == pytest.approx(cam.tan_half_x * 24 / 64)
    c2 = resize_camera(cam, 10, 20)
    assert c2.tan_half_y == pytest.approx(2 * c2.tan_half_x)


def test_perspective_camera_rejects_scale_and_mirrors_with_det_minus_one():
    with pytest.raises(SceneError, match="scale factors"):
        perspective_camera(T.scale(2.0), 40, 8, 8)
    m = T.look_at((0, 0, 5), (0, 0, 0), (0, 1, 0))
    c = perspective_camera(m, 40, 8, 8)
    np.testing.assert_allclose(c.right, [1, 0, 0], atol=1e-15)
    cm = perspective_camera(m @ T.scale((-1, 1, 1)), 40, 8, 8)
    np.testing.assert_allclose(cm.right, [-1, 0, 0], atol=1e-15)


def test_scene_info_and_format():
    s = Scene("mix", width=16, height=16)
    s.look_at((0, 0, 9), (0, 0, 0))
    s.add_rectangle(material=mp.twosided(mp.diffuse(0.5)))
    s.add_sphere((0, 0, 1), 0.5, mp.dielectric(1.5))
    s.add_sphere((1, 0, 1), 0.3, mp.roughconductor(0.2))
    s.add_disk(T.translate((0, 2, 0)), emission=3.0)
    s.add_point_light((0, 1, 1), 1.0)
    f = s.freeze()
    info = scene_info(f)
    assert info["primitives"] == {"triangles": 2 + 128, "spheres": 2, "sdf": 0, "total": 132}
    assert info["shapes"] == {"rectangle": 1, "sphere": 2, "disk": 1}
    assert info["materials"] == {"twosided diffuse": 1, "dielectric": 1, "roughconductor": 1, "diffuse": 1}
    assert info["emitters"] == {"area (triangles)": 128, "point": 1}
    assert info["area_light_shapes"] == 1
    feats = info["features"]
    assert feats["dielectric"] and feats["glossy"] and feats["delta_bsdf"] and feats["delta_lights"]
    assert feats["area_lights"] and feats["spheres"] and not feats["environment"] and not feats["sdf"]
    np.testing.assert_allclose(info["bounds"]["lo"], [-1, -1, 0], atol=3e-4)   # the disk rim is at r·1.0002
    assert info["camera"]["fov_x"] == pytest.approx(39.3077)
    text = format_info(info)
    assert "132" in text and "dielectric" in text and "1 point" in text
    import json
    json.dumps(info)   # plain data
