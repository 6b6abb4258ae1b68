"""The Mitsuba 3 XML loader (raylab.scene.mitsuba): the shared scenes and the format's features."""
import math
import os
import shutil
import warnings

import numpy as np
import pytest

from raylab.scene import SceneError, SceneWarning, load_mitsuba, parse_mitsuba
from raylab.scene import arrays as A
from raylab.scene.spectrum import spectrum_to_rgb


def _write(path, body, version="3.0.0"):
    path.write_text(f'<?xml version="1.0"?>\n<scene version="{version}">\n{body}\n</scene>\n')
    return path


SENSOR = """<sensor type="perspective"><float name="fov" value="40"/>
  <transform name="to_world"><lookat origin="0, 0, 6" target="0, 0, 0" up="0, 1, 0"/></transform>
  <sampler type="independent"><integer name="sample_count" value="8"/></sampler>
  <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="24"/>
  <rfilter type="box"/></film></sensor>"""


def _load(tmp_path, body, name="s.xml", version="3.0.0", **kw):
    return load_mitsuba(_write(tmp_path / name, body, version), **kw)


def _tri_points(a):
    return np.stack([a.tri_p0, a.tri_p0 + a.tri_e1, a.tri_p0 + a.tri_e2], axis=1)


def _shape(frozen, name):
    return next(r for r in frozen.shapes if r.name == name)


# ---- the shared scenes -----------------------------------------------------------------------

def test_cbox_geometry_is_what_the_xml_says(shared_dir):
    f = load_mitsuba(shared_dir / "scenes" / "cbox.xml")
    a = f.arrays
    assert a.n_tri == 5 * 2 + 12 + 12 + 2 and a.n_sph == 0
    kinds = [r.kind for r in f.shapes]
    assert kinds == ["rectangle"] * 5 + ["mesh", "cube", "rectangle"]
    p = _tri_points(a)
    walls = {0: (1, -1, (0, 1, 0)), 1: (1, 1, (0, -1, 0)), 2: (2, -1, (0, 0, 1)), 3: (0, -1, (1, 0, 0)),
             4: (0, 1, (-1, 0, 0))}
    for k, (axis, value, normal) in walls.items():
        r = f.shapes[k]
        sl = slice(r.first_prim, r.first_prim + r.n_prims)
        np.testing.assert_allclose(p[sl, :, axis], value, atol=1e-12)
        np.testing.assert_allclose(np.abs(p[sl]).max(), 1.0, atol=1e-12)
        np.testing.assert_allclose(a.tri_ng[sl], [normal] * 2, atol=1e-12)
    # the light: 0.47 x 0.38 at y = 0.99 facing -y, area 0.1786, black one-sided diffuse
    light = f.shapes[7]
    sl = slice(light.first_prim, light.first_prim + 2)
    lp = p[sl].reshape(-1, 3)
    np.testing.assert_allclose(lp[:, 1], 0.99, atol=1e-12)
    np.testing.assert_allclose([lp[:, 0].min(), lp[:, 0].max()], [-0.235, 0.235], atol=1e-12)
    np.testing.assert_allclose([lp[:, 2].min(), lp[:, 2].max()], [-0.19, 0.19], atol=1e-12)
    np.testing.assert_allclose(a.tri_ng[sl], [[0, -1, 0]] * 2, atol=1e-12)
    assert a.em_type.tolist() == [A.EM_AREA_TRI] * 2
    assert a.em_prim.tolist() == [light.first_prim, light.first_prim + 1]
    assert a.em_param[:, 11].sum() == pytest.approx(0.1786)
    np.testing.assert_allclose(a.em_param[:, 0:3], [[18.387, 13.9873, 6.75357]] * 2)
    m = light.material
    assert a.mat_type[m] == A.MAT_DIFFUSE and not a.mat_flags[m] & A.MATF_TWOSIDED
    np.testing.assert_array_equal(a.mat_param[m, :3], 0)
    for r in f.shapes[:7]:
        assert a.mat_flags[r.material] & A.MATF_TWOSIDED
    np.testing.assert_allclose(a.mat_param[f.shapes[3].material, :3], [0.63, 0.065, 0.05])
    # the tall box: the obj cube under T(-0.35,-0.4,-0.3) R_y(17) S(0.3,0.6,0.3), flat normals
    tall = f.shapes[5]
    sl = slice(tall.first_prim, tall.first_prim + 12)
    np.testing.assert_allclose(a.tri_n[sl], np.repeat(a.tri_ng[sl, None], 3, axis=1), atol=1e-12)
    c, s = math.cos(math.radians(17)), math.sin(math.radians(17))
    corners = np.array([[x * 0.3, y * 0.6, z * 0.3] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    world = corners @ np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]]) + [-0.35, -0.4, -0.3]
    got = np.unique(np.round(p[sl].reshape(-1, 3), 9), axis=0)
    np.testing.assert_allclose(got, np.unique(np.round(world, 9), axis=0), atol=1e-9)
    centre = np.array([-0.35, -0.4, -0.3])
    cent = p[sl].mean(axis=1)
    assert np.all(np.einsum("ij,ij->i", a.tri_ng[sl], cent - centre) > 0)          # outward
    # camera and settings
    cam = f.camera
    np.testing.assert_allclose(cam.origin, [0, 0, 3.94])
    np.testing.assert_allclose(cam.forward, [0, 0, -1])
    np.testing.assert_allclose(cam.right, [1, 0, 0], atol=1e-15)     # red x = -1 wall on the image's left
    np.testing.assert_allclose(cam.up, [0, 1, 0])
    assert cam.tan_half_x == pytest.approx(math.tan(math.radians(39.3077 / 2)))
    assert cam.tan_half_y == pytest.approx(cam.tan_half_x)
    assert cam.near == 0.01
    s = f.settings
    assert (s["width"], s["height"], s["spp"], s["max_depth"], s["rr_depth"]) == (256, 256, 64, -1, 5)
    assert s["rfilter"] == "box" and s["sampler"] == "independent"


def test_caustic_and_veach_scenes(shared_dir):
    f = load_mitsuba(shared_dir / "scenes" / "caustic.xml")
    a = f.arrays
    np.testing.assert_allclose(a.sph_c, [[0, 0.5, 0]])
    np.testing.assert_allclose(a.sph_r, [0.5])
    m = a.prim_mat[a.n_tri]
    assert a.mat_type[m] == A.MAT_DIELECTRIC and a.mat_param[m, 0] == pytest.approx(1.5)
    light = f.shapes[3]
    sl = slice(light.first_prim, light.first_prim + 2)
    to_sphere = np.array([0, 0.5, 0]) - np.array([-1, 2.2, -1])
    to_sphere /= np.linalg.norm(to_sphere)
    assert np.all(a.tri_ng[sl] @ to_sphere > 0.999)
    assert a.em_param[:, 11].sum() == pytest.approx(0.16, rel=1e-5)
    f = load_mitsuba(shared_dir / "scenes" / "veach_mis.xml")
    a = f.arrays
    np.testing.assert_allclose(a.sph_r, [0.0333333, 0.1, 0.3, 0.9])
    assert a.em_type.tolist() == [A.EM_AREA_SPHERE] * 4
    rough = [a.mat_param[a.prim_mat[r.first_prim]] for r in f.shapes[2:6]]
    np.testing.assert_allclose([r[3] for r in rough], [0.3, 0.1, 0.03, 0.005])
    np.testing.assert_allclose([r[:3] for r in rough], 0.9)
    assert f.settings["width"] == 384 and f.settings["height"] == 256
    assert f.camera.tan_half_y == pytest.approx(f.camera.tan_half_x * 256 / 384)


def test_relative_mesh_path_resolves_against_the_xml_folder(shared_dir, tmp_path, monkeypatch):
    d = tmp_path / "scene_dir"
    d.mkdir()
    shutil.copy(shared_dir / "scenes" / "cbox.xml", d)
    shutil.copy(shared_dir / "scenes" / "cube_unit.obj", d)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    f = load_mitsuba(os.path.relpath(d / "cbox.xml"))
    assert f.arrays.n_tri == 36


# ---- format features -------------------------------------------------------------------------

def test_shapes_flip_normals_and_default_bsdf(tmp_path):
    f = _load(tmp_path, SENSOR + """
      <shape type="rectangle" id="r"><boolean name="flip_normals" value="true"/></shape>
      <shape type="cube" id="c"><transform name="to_world"><translate x="3"/></transform></shape>
      <shape type="disk" id="d"><transform name="to_world"><scale value="0.5"/><translate y="2"/></transform></shape>
      <shape type="sphere" id="s"><point name="center" x="0" y="-3" z="0"/><float name="radius" value="0.5"/>
        <transform name="to_world"><scale value="2"/></transform></shape>
      <emitter type="constant"/>""")
    a = f.arrays
    r = _shape(f, "r")
    np.testing.assert_allclose(a.tri_ng[r.first_prim], [0, 0, -1])
    assert _shape(f, "c").n_prims == 12 and _shape(f, "d").n_prims == 128
    np.testing.assert_allclose(a.sph_c, [[0, -6, 0]])
    np.testing.assert_allclose(a.sph_r, [1.0])
    assert a.mat_type.tolist() == [A.MAT_DIFFUSE] and a.mat_param[0, 0] == 0.5 and a.mat_flags[0] == 0
    assert (f.camera.width, f.camera.height) == (32, 24) and f.settings["spp"] == 8


def test_defaults_substitution_and_overrides(tmp_path):
    body = """<default name="spp" value="16"/><default name="r" value="0.25"/>
      <integrator type="path"><integer name="max_depth" value="$depth"/></integrator>
      <sensor type="perspective"><transform name="to_world"><lookat origin="0,0,5" target="0,0,0" up="0,1,0"/>
      </transform><sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
      <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/>
      <rfilter type="box"/></film></sensor>
      <shape type="sphere"><float name="radius" value="$r"/></shape><emitter type="constant"/>"""
    p = _write(tmp_path / "d.xml", "<default name=\"depth\" value=\"4\"/>" + body)
    f = load_mitsuba(p)
    assert f.settings["spp"] == 16 and f.settings["max_depth"] == 4 and f.arrays.sph_r[0] == 0.25
    f = load_mitsuba(p, spp=3, r="0.5", depth=7)
    assert f.settings["spp"] == 3 and f.settings["max_depth"] == 7 and f.arrays.sph_r[0] == 0.5
    with pytest.raises(SceneError, match=r"unused override\(s\) 'nope'"):
        load_mitsuba(p, nope=1)
    q = _write(tmp_path / "u.xml", body)          # $depth never declared
    with pytest.raises(SceneError, match=r"u.xml:4: <integer name=\"max_depth\">: undefined parameter"):
        load_mitsuba(q)


def test_include_path_ref_alias_and_emitter_by_reference(tmp_path):
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    (meshes / "tri.obj").write_text("v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n")
    _write(tmp_path / "parts.xml", """
      <shape type="obj"><string name="filename" value="tri.obj"/><ref id="white"/>
        <transform name="to_world"><translate z="-1"/></transform></shape>
      <shape type="rectangle"><ref name="bsdf" id="ww"/><ref id="lamp"/>
        <transform name="to_world"><rotate x="1" angle="90"/><translate y="2"/></transform></shape>""")
    f = _load(tmp_path, SENSOR + """
      <path value="meshes"/>
      <bsdf type="diffuse" id="white"><rgb name="reflectance" value="0.8"/></bsdf>
      <alias id="white" as="ww"/>
      <emitter type="area" id="lamp"><rgb name="radiance" value="5, 4, 3"/></emitter>
      <include filename="parts.xml"/>""")
    a = f.arrays
    assert a.n_tri == 3
    assert a.prim_mat.tolist() == [0, 0, 0] and a.mat_param[0, 0] == pytest.approx(0.8)
    assert a.em_type.tolist() == [A.EM_AREA_TRI] * 2 and a.em_prim.tolist() == [1, 2]
    np.testing.assert_allclose(a.em_param[0, :3], [5, 4, 3])
    np.testing.assert_allclose(a.tri_ng[1:], [[0, -1, 0]] * 2, atol=1e-12)
    # an area emitter declared but attached to nothing is an error (as in Mitsuba)
    with pytest.raises(SceneError, match="area emitter 'lonely' is not attached"):
        _load(tmp_path, SENSOR + '<shape type="sphere"/><emitter type="area" id="lonely"/>', name="l.xml")


def test_mitsuba_06_camel_case(tmp_path):
    (tmp_path / "tri.obj").write_text("v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n")
    f = _load(tmp_path, """
      <integrator type="path"><integer name="maxDepth" value="3"/><integer name="rrDepth" value="2"/></integrator>
      <sensor type="perspective"><float name="fov" value="30"/><string name="fovAxis" value="y"/>
        <float name="nearClip" value="0.5"/>
        <transform name="toWorld"><lookAt origin="0,0,5" target="0,0,0" up="0,1,0"/></transform>
        <sampler type="independent"><integer name="sampleCount" value="9"/></sampler>
        <film type="hdrfilm"><integer name="width" value="20"/><integer name="height" value="10"/>
        <rfilter type="box"/></film></sensor>
      <shape type="obj"><string name="filename" value="tri.obj"/><boolean name="faceNormals" value="true"/>
        <bsdf type="diffuse"><rgb name="diffuseReflectance" value="0.2"/></bsdf></shape>
      <shape type="sphere"><bsdf type="dielectric"><string name="intIOR" value="water"/>
        <float name="extIOR" value="1.0"/></bsdf><transform name="toWorld"><translate z="-3"/></transform></shape>
      <emitter type="constant"/>""", version="0.6.0")
    s = f.settings
    assert (s["max_depth"], s["rr_depth"], s["spp"], s["width"], s["height"]) == (3, 2, 9, 20, 10)
    assert f.camera.tan_half_y == pytest.approx(math.tan(math.radians(15)))
    assert f.camera.near == 0.5
    a = f.arrays
    assert a.mat_param[0, 0] == pytest.approx(0.2)
    assert a.mat_param[1, 0] == pytest.approx(1.333)
    np.testing.assert_allclose(a.sph_c, [[0, 0, -3]])


def test_fov_axes_and_focal_length(tmp_path):
    def cam(extra, w=40, h=20):
        return _load(tmp_path, f"""<sensor type="perspective">{extra}
          <transform name="to_world"><lookat origin="0,0,5" target="0,0,0" up="0,1,0"/></transform>
          <film type="hdrfilm"><integer name="width" value="{w}"/><integer name="height" value="{h}"/>
          <rfilter type="box"/></film></sensor><shape type="sphere"/><emitter type="constant"/>""",
                     name="fov.xml").camera
    t = math.tan(math.radians(25))
    assert cam('<float name="fov" value="50"/>').tan_half_x == pytest.approx(t)
    assert cam('<float name="fov" value="50"/><string name="fov_axis" value="y"/>').tan_half_y == pytest.approx(t)
    assert cam('<float name="fov" value="50"/><string name="fov_axis" value="smaller"/>').tan_half_y == \
        pytest.approx(t)
    assert cam('<float name="fov" value="50"/><string name="fov_axis" value="larger"/>').tan_half_x == \
        pytest.approx(t)
    assert cam('<float name="fov" value="50"/><string name="fov_axis" value="smaller"/>', 20, 40).tan_half_x == \
        pytest.approx(t)
    c = cam('<float name="fov" value="50"/><string name="fov_axis" value="diagonal"/>')
    assert math.hypot(c.tan_half_x, c.tan_half_y) == pytest.approx(t)
    c = cam('<string name="focal_length" value="35mm"/>')
    assert math.hypot(c.tan_half_x, c.tan_half_y) == pytest.approx(math.hypot(36, 24) / 70)
    c = cam("")                                    # Mitsuba's default: 50 mm
    assert math.hypot(c.tan_half_x, c.tan_half_y) == pytest.approx(math.hypot(36, 24) / 100)


def test_values_rgb_float_spectrum(tmp_path):
    f = _load(tmp_path, SENSOR + """
      <shape type="sphere"><bsdf type="diffuse"><float name="reflectance" value="0.3"/></bsdf></shape>
      <shape type="sphere"><point name="center" value="2, 0, 0"/>
        <bsdf type="diffuse"><spectrum name="reflectance" value="400:0.5, 500:0.8, 600:0.2, 700:0.3"/></bsdf>
        <emitter type="area"><spectrum name="radiance" value="2"/></emitter></shape>
      <shape type="sphere"><point name="center" value="4 0 0"/><bsdf type="diffuse"><rgb name="reflectance" value="0.1, 0.2, 0.3"/></bsdf>
        <emitter type="area"><spectrum name="radiance" value="400:0.5, 500:1, 600:2, 700:0.3"/></emitter></shape>""")
    a = f.arrays
    np.testing.assert_allclose(a.mat_param[0, :3], 0.3)
    np.testing.assert_allclose(a.mat_param[1, :3], spectrum_to_rgb(wavelengths=[400, 500, 600, 700],
                                                                     values=[0.5, 0.8, 0.2, 0.3]))
    np.testing.assert_allclose(a.mat_param[2, :3], [0.1, 0.2, 0.3])
    np.testing.assert_allclose(a.em_param[0, :3], 2 * np.array([1.20479, 0.948291, 0.908916]), rtol=1e-5)
    np.testing.assert_allclose(a.em_param[1, :3], [2.16376, 1.39619, 0.592397], rtol=2e-5)


def test_materials_and_lights(tmp_path):
    f = _load(tmp_path, SENSOR + """
      <shape type="sphere"><bsdf type="conductor"><rgb name="specular_reflectance" value="0.9"/></bsdf></shape>
      <shape type="sphere"><bsdf type="roughconductor"><string name="distribution" value="ggx"/>
        <float name="alpha_u" value="0.1"/><float name="alpha_v" value="0.3"/></bsdf></shape>
      <shape type="sphere"><bsdf type="thindielectric"/></shape>
      <shape type="sphere"><bsdf type="plastic"><boolean name="nonlinear" value="true"/></bsdf></shape>
      <shape type="sphere"><bsdf type="twosided"><bsdf type="diffuse"/></bsdf></shape>
      <emitter type="point"><point name="position" value="1, 2, 3"/><rgb name="intensity" value="5"/></emitter>
      <emitter type="spot"><transform name="to_world"><lookat origin="0, 4, 0" target="0, 0, 0"/></transform>
        <float name="cutoff_angle" value="40"/></emitter>
      <emitter type="directional"><vector name="direction" value="0, -2, 0"/><rgb name="irradiance" value="3"/></emitter>
      <emitter type="constant"><rgb name="radiance" value="0.1, 0.2, 0.3"/></emitter>""")
    a = f.arrays
    assert a.mat_type.tolist() == [A.MAT_CONDUCTOR, A.MAT_ROUGHCONDUCTOR, A.MAT_THINDIELECTRIC, A.MAT_PLASTIC,
                                   A.MAT_DIFFUSE]
    np.testing.assert_allclose(a.mat_param[0, :3], 0.9)
    np.testing.assert_allclose(a.mat_param[1, 3:6], [0.1, 0.3, 1.0])
    assert a.mat_param[2, 0] == pytest.approx(1.5046 / 1.000277)
    assert a.mat_param[3, 3] == pytest.approx(1.49 / 1.000277) and a.mat_param[3, 5] == 1.0
    assert a.mat_flags[4] & A.MATF_TWOSIDED
    assert a.em_type.tolist() == [A.EM_POINT, A.EM_SPOT, A.EM_DIRECTIONAL, A.EM_CONSTANT] and a.env_em == 3
    np.testing.assert_allclose(a.em_param[0, :6], [5, 5, 5, 1, 2, 3])
    np.testing.assert_allclose(a.em_param[1, 3:9], [0, 4, 0, 0, -1, 0], atol=1e-12)
    np.testing.assert_allclose(a.em_param[1, 9:11], np.radians([40, 30]))       # beam width = 3/4 cutoff
    np.testing.assert_allclose(a.em_param[2, [0, 6, 7, 8]], [3, 0, -1, 0])
    np.testing.assert_allclose(a.em_param[3, :3], [0.1, 0.2, 0.3])


def test_warnings_for_substitutes(tmp_path):
    body = """<sensor type="thinlens"><float name="aperture_radius" value="0.1"/>
        <transform name="to_world"><lookat origin="0,0,5" target="0,0,0" up="0,1,0"/></transform>
        <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/>
        <rfilter type="gaussian"><float name="stddev" value="0.3"/></rfilter></film></sensor>
      <shape type="sphere"><bsdf type="roughconductor"/></shape><emitter type="constant"/>"""
    with pytest.warns(SceneWarning) as rec:
        f = _load(tmp_path, body)
    msgs = " | ".join(str(w.message) for w in rec)
    assert "thinlens" in msgs and "'gaussian'" in msgs and "'beckmann' (Mitsuba default)" in msgs
    assert f.settings["rfilter"] == "gaussian"
    # a film without rfilter: hdrfilm's default Gaussian
    with pytest.warns(SceneWarning, match=r"hdrfilm default"):
        _load(tmp_path, SENSOR.replace('<rfilter type="box"/>', "") + '<shape type="sphere"/>'
              '<emitter type="constant"/>', name="g.xml")
    # none at all for the shared-scene style
    with warnings.catch_warnings():
        warnings.simplefilter("error", SceneWarning)
        _load(tmp_path, SENSOR + '<shape type="sphere"/><emitter type="constant"/>', name="ok.xml")


def test_no_sensor_uses_mitsuba_defaults(tmp_path):
    with pytest.warns(SceneWarning, match="no camera"):
        f = _load(tmp_path, '<shape type="cube"/><emitter type="constant"/>')
    s = f.settings
    assert (s["width"], s["height"], s["spp"], s["max_depth"], s["rr_depth"]) == (768, 576, 4, -1, 5)
    assert f.camera.forward.tolist() == [0.0, 0.0, 1.0]


def test_parse_only_returns_an_editable_scene(tmp_path):
    s = parse_mitsuba(_write(tmp_path / "p.xml", SENSOR + '<shape type="sphere"/><emitter type="constant"/>'))
    s.settings["spp"] = 2
    s.add_point_light((0, 3, 0), 1.0)
    f = s.freeze()
    assert f.settings["spp"] == 2 and f.arrays.em_type.tolist() == [A.EM_POINT, A.EM_CONSTANT]


def test_ply_and_spectrum_file_from_xml(tmp_path):
    (tmp_path / "refl.spd").write_text("# reflectance\n400 0.5\n500 0.8\n600 0.2\n700 0.3\n")
    (tmp_path / "quad.ply").write_text("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                                       "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                                       "end_header\n-1 -1 0\n1 -1 0\n1 1 0\n-1 1 0\n4 0 1 2 3\n")
    f = _load(tmp_path, SENSOR + """
      <shape type="ply"><string name="filename" value="quad.ply"/>
        <bsdf type="diffuse"><spectrum name="reflectance" filename="refl.spd"/></bsdf></shape>
      <emitter type="constant"/>""")
    a = f.arrays
    assert a.n_tri == 2
    np.testing.assert_allclose(a.tri_ng, [[0, 0, 1]] * 2)
    np.testing.assert_allclose(a.mat_param[0, :3], spectrum_to_rgb(wavelengths=[400, 500, 600, 700],
                                                                     values=[0.5, 0.8, 0.2, 0.3]))


# ---- pixel alignment with Mitsuba's reference images -----------------------------------------

def _camera_rays(cam, fx, fy):
    """The camera contract's rays (raylab.camera.generate_ray) for arrays of film positions."""
    x = (2 * fx / cam.width - 1) * cam.tan_half_x
    y = (1 - 2 * fy / cam.height) * cam.tan_half_y
    c = x[:, None] * cam.right + y[:, None] * cam.up + cam.forward
    return cam.origin + c * cam.near, c / np.linalg.norm(c, axis=1, keepdims=True)


def _first_prim(a, o, d, chunk=8192):
    out = np.full(len(o), -1)
    for s in range(0, len(o), chunk):
        oo, dd = o[s:s + chunk], d[s:s + chunk]
        best = np.full(len(oo), np.inf)
        pv = np.cross(dd[:, None], a.tri_e2[None])
        det = np.einsum("ti,nti->nt", a.tri_e1, pv)
        inv = 1 / np.where(np.abs(det) > 1e-14, det, np.nan)
        tv = oo[:, None] - a.tri_p0[None]
        u = np.einsum("nti,nti->nt", tv, pv) * inv
        qv = np.cross(tv, a.tri_e1[None])
        v = np.einsum("ni,nti->nt", dd, qv) * inv
        t = np.einsum("ti,nti->nt", a.tri_e2, qv) * inv
        t = np.where((u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0), t, np.inf)
        j = np.argmin(t, axis=1)
        best = t[np.arange(len(oo)), j]
        res = np.where(np.isfinite(best), j, -1)
        for k in range(a.n_sph):
            oc = oo - a.sph_c[k]
            b = np.einsum("ni,ni->n", oc, dd)
            disc = b * b - (np.einsum("ni,ni->n", oc, oc) - a.sph_r[k] ** 2)
            ts = -b - np.sqrt(np.maximum(disc, 0))
            hit = (disc >= 0) & (ts > 0) & (ts < best)
            best = np.where(hit, ts, best)
            res = np.where(hit, a.n_tri + k, res)
        out[s:s + chunk] = res
    return out


def _covered(f):
    """Per pixel: the primitive seen by the centre and four inner corners, or -2 if they differ."""
    cam = f.camera
    jy, jx = np.mgrid[0:cam.height, 0:cam.width]
    ids = []
    for ox, oy in ((0.5, 0.5), (0.02, 0.02), (0.98, 0.02), (0.02, 0.98), (0.98, 0.98)):
        o, d = _camera_rays(cam, (jx + ox).ravel().astype(float), (jy + oy).ravel().astype(float))
        ids.append(_first_prim(f.arrays, o, d))
    ids = np.array(ids)
    same = np.all(ids == ids[0], axis=0)
    return np.where(same, ids[0], -2).reshape(cam.height, cam.width)


def test_cbox_pixels_line_up_with_the_reference(shared_dir):
    f = load_mitsuba(shared_dir / "scenes" / "cbox.xml")
    ref = np.load(shared_dir / "refs" / "cbox_ref.npy")
    cov = _covered(f)
    owner = np.full(f.arrays.n_prim + 2, "", dtype=object)
    for r in f.shapes:
        owner[r.first_prim:r.first_prim + r.n_prims] = r.name
    light = f.shapes[7]
    on_light = (cov >= light.first_prim) & (cov < light.first_prim + 2)
    assert on_light.sum() > 50
    np.testing.assert_allclose(ref[on_light], np.broadcast_to([18.387, 13.9873, 6.75357], ref[on_light].shape),
                               rtol=2e-3)
    # every pixel Mitsuba shows at the light's radiance is one raylab's camera sees the light in
    bright = ref[..., 0] > 18.0
    assert np.all(on_light | ~bright | (cov == -2))
    left = (cov >= f.shapes[3].first_prim) & (cov < f.shapes[3].first_prim + 2)       # red wall, x = -1
    right = (cov >= f.shapes[4].first_prim) & (cov < f.shapes[4].first_prim + 2)      # green wall, x = +1
    assert left.sum() > 1000 and right.sum() > 1000
    assert np.all(np.nonzero(left)[1] < 128) and np.all(np.nonzero(right)[1] >= 128)  # not mirrored
    assert np.all(ref[left][:, 0] > 2 * ref[left][:, 1]) and np.all(ref[right][:, 1] > 1.5 * ref[right][:, 0])


def test_veach_sphere_lights_line_up_with_the_reference(shared_dir):
    f = load_mitsuba(shared_dir / "scenes" / "veach_mis.xml")
    ref = np.load(shared_dir / "refs" / "veach_mis_ref.npy")
    cov = _covered(f)
    a = f.arrays
    for k in range(a.n_sph):
        seen = cov == a.n_tri + k
        le = a.em_param[a.prim_light[a.n_tri + k], :3]
        if k > 0:
            assert seen.sum() > 3, k
        # a covered pixel shows the light's radiance (a sliver the five probe rays miss may not be covered)
        rel = np.abs(ref[seen] / le - 1).max(axis=1)
        assert np.all(rel < 1e-2) and np.mean(rel < 2e-3) > 0.9, k
