"""Bad input gets one clear SceneError (or a SceneWarning where rendering can go on) naming the file,
the line or element and what was expected -- never a NumPy/Numba traceback."""
import re

import numpy as np
import pytest

from raylab.scene import Scene, SceneError, SceneWarning, load, load_mitsuba

SENSOR = """<sensor type="perspective"><float name="fov" value="40"/>
  <transform name="to_world"><lookat origin="0, 0, 6" target="0, 0, 0" up="0, 1, 0"/></transform>
  <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="16"/>
  <rfilter type="box"/></film></sensor>"""


def _xml(tmp_path, body, name="bad.xml", version="3.0.0"):
    p = tmp_path / name
    p.write_text(f'<?xml version="1.0"?>\n<scene version="{version}">\n{body}\n</scene>\n')
    return p


def _error(tmp_path, body, **kw):
    with pytest.raises(SceneError) as e:
        load_mitsuba(_xml(tmp_path, body, **kw))
    return e.value


def test_missing_file(tmp_path):
    with pytest.raises(SceneError, match=r"nothere.xml: scene file not found") as e:
        load_mitsuba(tmp_path / "nothere.xml")
    assert e.value.file.endswith("nothere.xml")
    with pytest.raises(SceneError, match="scene file not found"):
        load(str(tmp_path / "nothere.xml"))
    with pytest.raises(SceneError, match="unknown scene 'cornel'.*cornell"):
        load("cornel")


def test_missing_mesh_file_names_the_element_and_folders(tmp_path):
    e = _error(tmp_path, SENSOR + '\n<shape type="obj"><string name="filename" value="gone.obj"/></shape>')
    assert e.line == 7 and "mesh file 'gone.obj' not found (looked in:" in str(e)
    assert str(tmp_path) in str(e) and '<string name="filename">' in str(e)


def test_malformed_xml_gives_the_line(tmp_path):
    p = tmp_path / "broken.xml"
    p.write_text('<scene version="3.0.0">\n  <shape type="sphere">\n  </shap>\n</scene>\n')
    with pytest.raises(SceneError, match=r"broken.xml:3: malformed XML: mismatched tag") as e:
        load_mitsuba(p)
    assert e.value.line == 3
    p.write_text('<scene version="3.0.0">\n  <shape type="sphere"/>\n  stray text\n</scene>\n')
    with pytest.raises(SceneError, match=r"broken.xml:\d: .*unexpected text content 'stray text'"):
        load_mitsuba(p)


def test_unknown_plugin_and_unsupported_plugin(tmp_path):
    e = _error(tmp_path, SENSOR + '\n<shape type="sphrere"/>')
    assert e.line == 7 and "unknown shape plugin 'sphrere'" in str(e) and "sphere" in str(e)
    e = _error(tmp_path, SENSOR + '\n<shape type="sphere"><bsdf type="roughplastic"/></shape>')
    assert "'roughplastic' is not supported by raylab" in str(e) and '<bsdf type="roughplastic">' in str(e)
    e = _error(tmp_path, SENSOR + '\n<emitter type="envmap"><string name="filename" value="sky.exr"/></emitter>')
    assert "emitter plugin 'envmap' is not supported" in str(e)
    e = _error(tmp_path, SENSOR + '\n<shape type="sphere"/><medium type="homogeneous" id="fog"/>')
    assert "media are not supported" in str(e)
    e = _error(tmp_path, SENSOR + '\n<bogus/>')
    assert "unexpected element <bogus>" in str(e)


def test_unknown_or_mistyped_parameter(tmp_path):
    e = _error(tmp_path, SENSOR + '\n<shape type="sphere">\n<float name="radiuss" value="1"/>\n</shape>')
    assert e.line == 8 and "unknown parameter 'radiuss' of <shape type=\"sphere\">" in str(e)
    assert "expected:" in str(e) and "radius" in str(e)
    e = _error(tmp_path, SENSOR + '\n<shape type="sphere"><string name="radius" value="1"/></shape>')
    assert "parameter 'radius' must be a <float>, got <string>" in str(e)
    e = _error(tmp_path, SENSOR + '\n<shape type="sphere"><float name="radius" value="one"/></shape>')
    assert "could not parse floating point value 'one'" in str(e)
    e = _error(tmp_path, SENSOR + '\n<shape type="sphere"><rgb name="x" value="1, 2"/></shape>')
    assert "one or three values" in str(e)
    e = _error(tmp_path, SENSOR + '\n<shape type="sphere"><float name="radius" value="1"/>'
                                  '<float name="radius" value="2"/></shape>')
    assert "duplicate parameter 'radius'" in str(e)


def test_textures_are_refused_by_name(tmp_path):
    e = _error(tmp_path, SENSOR + '\n<shape type="sphere"><bsdf type="diffuse">'
                                  '<texture type="bitmap" name="reflectance"><string name="filename" value="a.png"/>'
                                  '</texture></bsdf></shape>')
    assert "'reflectance' given as a <texture type=\"bitmap\" name=\"reflectance\"> object" in str(e)
    assert "textures" in str(e) and e.line == 7


def test_structural_errors(tmp_path):
    p = tmp_path / "nov.xml"
    p.write_text("<scene><shape type=\"sphere\"/></scene>")
    with pytest.raises(SceneError, match="missing version attribute"):
        load_mitsuba(p)
    p.write_text('<shape version="3.0.0" type="sphere"/>')
    with pytest.raises(SceneError, match="root element must be <scene>"):
        load_mitsuba(p)
    e = _error(tmp_path, SENSOR + '\n<bsdf type="diffuse" id="a"/><bsdf type="diffuse" id="a"/><shape type="sphere"/>')
    assert "duplicate id 'a'" in str(e)
    e = _error(tmp_path, SENSOR + '\n<shape type="sphere"><ref id="nobody"/></shape>')
    assert "reference to unknown id 'nobody'" in str(e)
    e = _error(tmp_path, SENSOR + '\n<shape type="sphere"><emitter type="point"/></shape>')
    assert "only area emitters can be attached to a shape" in str(e)
    e = _error(tmp_path, SENSOR + '\n<emitter type="constant"/><emitter type="constant"/><shape type="sphere"/>')
    assert "only one environment emitter" in str(e)
    e = _error(tmp_path, SENSOR + '\n<shape type="sphere"><transform name="to_world"><shear/></transform></shape>')
    assert "transform operations" in str(e)
    e = _error(tmp_path, SENSOR + '\n<shape type="sphere"><transform name="to_world"><scale x="1" y="2"/>'
                                  '</transform></shape>')
    assert "uniform scale" in str(e)
    e = _error(tmp_path, SENSOR.replace('up="0, 1, 0"', 'up="0, 0, 1"') + '\n<shape type="sphere"/>')
    assert "parallel to the view direction" in str(e)
    e = _error(tmp_path, SENSOR.replace("<lookat", '<scale value="2"/><lookat') + '\n<shape type="sphere"/>')
    assert "scale factors in the camera-to-world" in str(e)
    e = _error(tmp_path, SENSOR + '\n<shape type="sphere"><bsdf type="diffuse"><rgb name="reflectance" '
                                  'value="1.5, 0, 0"/></bsdf></shape>')
    assert "diffuse.reflectance" in str(e) and "<= 1" in str(e) and e.line == 7
    e = _error(tmp_path, SENSOR + '\n<shape type="sphere"><bsdf type="dielectric"><string name="int_ior" '
                                  'value="unobtainium"/></bsdf></shape>')
    assert "unknown material name 'unobtainium'" in str(e)


def test_nan_vertex_mesh(tmp_path):
    (tmp_path / "nan.obj").write_text("v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n")
    e = _error(tmp_path, SENSOR + '\n<shape type="obj"><string name="filename" value="nan.obj"/></shape>')
    assert e.line == 7 and '<shape type="obj">' in str(e)
    assert "1 of 3 vertices are NaN or infinite (first: vertex 1" in str(e) and "expected finite" in str(e)
    with pytest.raises(SceneError, match="NaN"):
        Scene().add_mesh(np.array([[0, 0, 0], [1, np.inf, 0], [0, 1, 0]]), [[0, 1, 2]])


def test_empty_scene(tmp_path):
    e = _error(tmp_path, SENSOR + '\n<emitter type="constant"/>', name="empty.xml")
    assert "is empty" in str(e) and "empty.xml" in str(e)
    with pytest.raises(SceneError, match="is empty"):
        load_mitsuba(_xml(tmp_path, "", name="nothing.xml"))


def test_camera_inside_geometry_warns_and_renders_on(tmp_path):
    body = SENSOR.replace('origin="0, 0, 6"', 'origin="0, 0, 0.5"') + '\n<shape type="sphere" id="ball"/>' \
        '<emitter type="constant"/>'
    with pytest.warns(SceneWarning, match=r"camera at \[0.0, 0.0, 0.5\] is inside sphere 'ball'"):
        f = load_mitsuba(_xml(tmp_path, body))
    assert f.arrays.n_sph == 1


def test_builder_rejects_bad_values_cleanly():
    s = Scene()
    with pytest.raises(SceneError, match="to_world: expected a finite 4x4"):
        s.add_rectangle(to_world=np.full((4, 4), np.nan))
    with pytest.raises(SceneError, match="emission: values must be >= 0"):
        s.add_rectangle(emission=(-1, 0, 0))
    with pytest.raises(SceneError, match="point light position"):
        s.add_point_light((0, np.nan, 0), 1.0)
    with pytest.raises(SceneError, match="beam_width <= cutoff_angle"):
        s.add_spot_light((0, 0, 0), (0, 0, 1), cutoff_angle=10, beam_width=20)
    with pytest.raises(SceneError, match="material: expected a MaterialSpec"):
        s.add_sphere(material="glass")
    with pytest.raises(SceneError, match="set_camera"):
        s.set_camera("camera")


def test_messages_are_one_line(tmp_path):
    cases = [SENSOR + '\n<shape type="sphrere"/>', SENSOR + '\n<shape type="sphere"><float name="q" value="1"/></shape>',
             SENSOR + '\n<emitter type="constant"/>']
    for i, body in enumerate(cases):
        e = _error(tmp_path, body, name=f"c{i}.xml")
        assert "\n" not in str(e)
        assert re.match(r".*c\d.xml(:\d+)?: ", str(e))


def test_spectral_only_plugins_are_refused(tmp_path):
    e = _error(tmp_path, SENSOR + '\n<shape type="sphere"><emitter type="area">'
                                  '<spectrum type="blackbody" name="radiance"><float name="temperature" value="5000"/>'
                                  '</spectrum></emitter></shape>')
    assert "'radiance' given as a <spectrum type=\"blackbody\"" in str(e)
    e = _error(tmp_path, SENSOR + '\n<shape type="sphere"><bsdf type="diffuse"><spectrum name="reflectance" '
                                  'value="400:0.5, 300:0.2"/></bsdf></shape>')
    assert "increasing order" in str(e) and e.line == 7
