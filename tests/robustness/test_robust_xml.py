"""Malformed and extreme Mitsuba XML scenes: each one fails cleanly, before anything is rendered.

Families: wrong value syntax and NaN/Inf at every kind of number (float, integer, point/vector,
rgb, transform operations), zero, negative and out-of-range sizes, degenerate cameras, broken
structure (root, version, plugins, parameters, ids), missing and unreadable files, truncated
files, and recursion and size bombs (include cycles, self-references, deep nesting, entity
expansion, huge films). Every case goes through ``raylab render FILE -o OUT`` in-process and
checks: exit status 1, one error line naming the file, the line and the element and what was
expected, no traceback, no output written.
"""
import pathlib

import pytest

from robust_helpers import FLOOR, LIGHT, assert_cli_fails, scene_xml

WHERE = r"bad\.xml:\d+: <"          # file:line: <element>: in every loader message

# ---- generated: every kind of number with every kind of bad value ----------------------------------

BAD_FLOAT = {"word": "abc", "empty": "", "nan": "nan", "inf": "inf", "-inf": "-inf", "overflow": "1e999",
             "two-dots": "1..2"}
BAD_INT = {"word": "abc", "empty": "", "fraction": "1.5", "nan": "nan", "exponent": "1e3"}
BAD_VEC = {"word": "abc", "two": "1, 2", "nan": "nan, 0, 0", "inf": "0, inf, 0", "four": "1 2 3 4", "empty": ""}
BAD_RGB = {"word": "abc", "nan": "nan", "two": "1, 2", "inf": "inf, 0, 0", "overflow": "1e999"}
BAD_MATRIX = {"word": "abc", "three": "1 2 3", "nan": "nan 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1",
              "inf": "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 inf", "empty": "", "seventeen": " ".join(["1"] * 17)}


def _sphere(extra="", transform=""):
    t = f'<transform name="to_world">{transform}</transform>' if transform else ""
    return f'<shape type="sphere">{extra}{t}</shape>\n' + LIGHT


def _integrator(name, v):
    return f'<integrator type="path"><integer name="{name}" value="{v}"/></integrator>'


FLOAT_SITES = {
    "fov": lambda v: scene_xml(fov=v),
    "near_clip": lambda v: scene_xml(near=v),
    "far_clip": lambda v: scene_xml(far=v),
    "radius": lambda v: scene_xml(_sphere(f'<float name="radius" value="{v}"/>')),
    "rotate-angle": lambda v: scene_xml(_sphere(transform=f'<rotate x="1" angle="{v}"/>')),
}
INT_SITES = {
    "width": lambda v: scene_xml(width=v),
    "height": lambda v: scene_xml(height=v),
    "sample_count": lambda v: scene_xml(spp=v),
    "max_depth": lambda v: scene_xml(_integrator("max_depth", v) + LIGHT),
    "rr_depth": lambda v: scene_xml(_integrator("rr_depth", v) + LIGHT),
}
VEC_SITES = {
    "lookat-origin": lambda v: scene_xml(origin=v),
    "lookat-target": lambda v: scene_xml(target=v),
    "lookat-up": lambda v: scene_xml(up=v),
    "center": lambda v: scene_xml(_sphere(f'<point name="center" value="{v}"/>')),
    "translate": lambda v: scene_xml(_sphere(transform=f'<translate value="{v}"/>')),
    "scale": lambda v: scene_xml(_sphere(transform=f'<scale value="{v}"/>')),
}
RGB_SITES = {
    "reflectance": lambda v: scene_xml(f'<shape type="sphere"><bsdf type="diffuse"><rgb name="reflectance" '
                                       f'value="{v}"/></bsdf></shape>' + LIGHT),
    "radiance": lambda v: scene_xml(f'<shape type="sphere"><emitter type="area"><rgb name="radiance" '
                                    f'value="{v}"/></emitter></shape>'),
}
MATRIX_SITES = {"matrix": lambda v: scene_xml(_sphere(transform=f'<matrix value="{v}"/>'))}

VALUE_CASES = [pytest.param(site, v, id=f"{site}={name}")
               for sites, bad in ((FLOAT_SITES, BAD_FLOAT), (INT_SITES, BAD_INT), (VEC_SITES, BAD_VEC),
                                  (RGB_SITES, BAD_RGB), (MATRIX_SITES, BAD_MATRIX))
               for site in sites for name, v in bad.items()]
ALL_SITES = {**FLOAT_SITES, **INT_SITES, **VEC_SITES, **RGB_SITES, **MATRIX_SITES}


def _render_fails(tmp_path, outdir, text, expect=None, where=WHERE, name="bad.xml", extra=()):
    p = tmp_path / name
    p.write_text(text)
    return assert_cli_fails(["render", p, "-o", outdir / "new.png", *extra], outdir, expect=where + ".*" +
                            (expect or ""))


@pytest.mark.parametrize("site, value", VALUE_CASES)
def test_bad_value_syntax(site, value, tmp_path, outdir):
    _render_fails(tmp_path, outdir, ALL_SITES[site](value),
                  expect=r"(expected|could not parse|must|requires|needs)")


# ---- zero, negative and out-of-range values, degenerate cameras ------------------------------------

RANGE_CASES = {
    "fov=0": (FLOAT_SITES["fov"], "0"), "fov=-10": (FLOAT_SITES["fov"], "-10"),
    "fov=180": (FLOAT_SITES["fov"], "180"), "fov=360": (FLOAT_SITES["fov"], "360"),
    "near_clip=0": (FLOAT_SITES["near_clip"], "0"), "near_clip=-1": (FLOAT_SITES["near_clip"], "-1"),
    "near_clip>far_clip": (FLOAT_SITES["near_clip"], "5000"), "far_clip<near": (FLOAT_SITES["far_clip"], "0.001"),
    "width=0": (INT_SITES["width"], "0"), "width=-1": (INT_SITES["width"], "-1"),
    "height=0": (INT_SITES["height"], "0"), "height=-8": (INT_SITES["height"], "-8"),
    "sample_count=0": (INT_SITES["sample_count"], "0"), "sample_count=-1": (INT_SITES["sample_count"], "-1"),
    "max_depth=0": (INT_SITES["max_depth"], "0"), "max_depth=-2": (INT_SITES["max_depth"], "-2"),
    "rr_depth=0": (INT_SITES["rr_depth"], "0"), "rr_depth=-1": (INT_SITES["rr_depth"], "-1"),
    "radius=0": (FLOAT_SITES["radius"], "0"), "radius=-1": (FLOAT_SITES["radius"], "-1"),
    "radius=1e300": (FLOAT_SITES["radius"], "1e300"),
    "center=1e300": (VEC_SITES["center"], "1e300, 0, 0"),
    "scale=0": (VEC_SITES["scale"], "0"), "scale=1e300": (VEC_SITES["translate"], "1e300, 0, 0"),
    "lookat-origin=target": (VEC_SITES["lookat-origin"], "0, 0, 0"),
    "lookat-up-parallel": (VEC_SITES["lookat-up"], "0, 0, 1"),
    "lookat-origin-nan": (VEC_SITES["lookat-origin"], "nan, 0, 6"),
    "lookat-origin=1e300": (VEC_SITES["lookat-origin"], "1e300, 0, 6"),
    "reflectance<0": (RGB_SITES["reflectance"], "-0.5"),
    "radiance<0": (RGB_SITES["radiance"], "-1, 0, 0"),
    "matrix-projective": (MATRIX_SITES["matrix"], "1 0 0 0 0 1 0 0 0 0 1 0 1 0 0 1"),
    "matrix-singular": (MATRIX_SITES["matrix"], "0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 1"),
    "rotate-axis-zero": (lambda v: scene_xml(_sphere(transform=f'<rotate angle="{v}"/>')), "30"),
}


@pytest.mark.parametrize("case", list(RANGE_CASES))
def test_out_of_range_values(case, tmp_path, outdir):
    make, v = RANGE_CASES[case]
    _render_fails(tmp_path, outdir, make(v), expect=r"(expected|must|need|not supported|singular|differ|parallel|"
                                                    r"non-zero|projective)")


def test_transform_overflow_names_the_operation(tmp_path, outdir):
    text = scene_xml(_sphere(transform='<scale value="1e300"/><scale value="1e300"/>'))
    line = _render_fails(tmp_path, outdir, text, expect="overflows")
    assert "<scale>" in line and "warning" not in line


# ---- structure -------------------------------------------------------------------------------------

STRUCTURE = {
    "root-not-scene": ('<?xml version="1.0"?><shape type="sphere"/>', "root element must be <scene>"),
    "no-version": ('<?xml version="1.0"?><scene></scene>', "missing version"),
    "bad-version": ('<?xml version="1.0"?><scene version="three"></scene>', "version number"),
    "unknown-plugin": (scene_xml('<shape type="teapot"/>' + LIGHT), "unknown shape plugin"),
    "unsupported-plugin": (scene_xml('<shape type="cylinder"/>' + LIGHT), "not supported"),
    "unknown-parameter": (scene_xml('<shape type="sphere"><float name="radiuss" value="1"/></shape>' + LIGHT),
                          "unknown parameter"),
    "duplicate-parameter": (scene_xml('<shape type="sphere"><float name="radius" value="1"/><float name="radius" '
                                      'value="2"/></shape>' + LIGHT), "duplicate parameter"),
    "wrong-type": (scene_xml('<shape type="sphere"><string name="radius" value="1"/></shape>' + LIGHT),
                   "must be a <float>"),
    "missing-name": (scene_xml('<shape type="sphere"><float value="1"/></shape>' + LIGHT), "missing attribute 'name'"),
    "missing-type": (scene_xml('<shape><float name="radius" value="1"/></shape>' + LIGHT), "missing attribute 'type'"),
    "duplicate-id": (scene_xml('<bsdf type="diffuse" id="m"/><bsdf type="diffuse" id="m"/>' + LIGHT), "duplicate id"),
    "unknown-ref": (scene_xml('<shape type="sphere"><ref id="nothere"/></shape>' + LIGHT), "unknown id"),
    "ref-without-id": (scene_xml('<shape type="sphere"><ref/></shape>' + LIGHT), "needs an 'id'"),
    "alias-to-nothing": (scene_xml('<alias id="a" as="b"/>' + LIGHT), "not found"),
    "text-content": (scene_xml('<shape type="sphere">hello</shape>' + LIGHT), "unexpected text"),
    "unknown-element": (scene_xml('<teapot/>' + LIGHT), "unexpected element"),
    "two-bsdfs": (scene_xml('<shape type="sphere"><bsdf type="diffuse"/><bsdf type="diffuse"/></shape>' + LIGHT),
                  "only one BSDF"),
    "twosided-empty": (scene_xml('<shape type="sphere"><bsdf type="twosided"/></shape>' + LIGHT),
                       "one or two nested"),
    "emitter-unattached": (scene_xml('<emitter type="area" id="e"><rgb name="radiance" value="1"/></emitter>' + LIGHT),
                           "not attached"),
    "undefined-param": (scene_xml('<shape type="sphere"><float name="radius" value="$r"/></shape>' + LIGHT),
                        "undefined parameter"),
    "default-without-value": (scene_xml('<default name="r"/>' + LIGHT), "needs 'name' and 'value'"),
    "include-without-filename": (scene_xml('<include/>' + LIGHT), "needs a 'filename'"),
    "include-missing": (scene_xml('<include filename="gone.xml"/>' + LIGHT), "not found"),
    "mesh-missing": (scene_xml('<shape type="obj"><string name="filename" value="gone.obj"/></shape>' + LIGHT),
                     "not found"),
    "obj-without-filename": (scene_xml('<shape type="obj"/>' + LIGHT), "missing the 'filename'"),
    "spectrum-file-missing": (scene_xml('<shape type="sphere"><bsdf type="diffuse"><spectrum name="reflectance" '
                                        'filename="gone.spd"/></bsdf></shape>' + LIGHT), "not found"),
    "spectrum-bad-pair": (scene_xml('<shape type="sphere"><bsdf type="diffuse"><spectrum name="reflectance" '
                                    'value="400:nan, 500:1"/></bsdf></shape>' + LIGHT), "finite"),
    "media": (scene_xml('<medium type="homogeneous"/>' + LIGHT), "not supported"),
    "unclosed-tag": ('<?xml version="1.0"?>\n<scene version="3.0.0">\n<shape type="sphere">\n</scene>\n',
                     "malformed XML"),
    "empty-file": ("", "malformed XML"),
    "not-xml": ("this is not a scene\n", "malformed XML"),
}


@pytest.mark.parametrize("case", list(STRUCTURE))
def test_broken_structure(case, tmp_path, outdir):
    text, expect = STRUCTURE[case]
    where = r"bad\.xml(:\d+)?: " if case in ("empty-file", "not-xml", "unclosed-tag") else WHERE
    _render_fails(tmp_path, outdir, text, expect=expect, where=where)


def test_binary_garbage_is_malformed_xml(tmp_path, outdir):
    p = tmp_path / "bad.xml"
    p.write_bytes(bytes(range(256)) * 4)
    assert_cli_fails(["render", p, "-o", outdir / "new.png"], outdir, expect=r"bad\.xml:\d+: malformed XML")


@pytest.mark.parametrize("cut", [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.97])
def test_truncated_cornell_box(cut, shared_dir, tmp_path, outdir):
    """The shipped Cornell box cut at 10 places: malformed XML at the line where the file ends."""
    text = (shared_dir / "scenes" / "cbox.xml").read_text()
    (tmp_path / "cube_unit.obj").write_text((shared_dir / "scenes" / "cube_unit.obj").read_text())
    _render_fails(tmp_path, outdir, text[:int(len(text) * cut)], where=r"bad\.xml:\d+: ",
                  expect="malformed XML: (no element found|unclosed token|not well-formed)")


@pytest.mark.parametrize("what", ["missing", "directory", "through-a-file"])
def test_missing_and_unreadable_scene_files(what, tmp_path, outdir):
    if what == "missing":
        p, expect = tmp_path / "gone.xml", "gone.xml: scene file not found"
    elif what == "directory":
        p = tmp_path / "dir.xml"
        p.mkdir()
        expect = "dir.xml: expected an XML scene file, got a directory"
    else:
        (tmp_path / "file").write_text("x")
        p, expect = tmp_path / "file" / "bad.xml", "bad.xml: (scene file not found|cannot read)"
    assert_cli_fails(["render", p, "-o", outdir / "new.png"], outdir, expect=expect)


# ---- recursion and size bombs ----------------------------------------------------------------------

def test_include_of_itself(tmp_path, outdir):
    line = _render_fails(tmp_path, outdir, scene_xml('<include filename="bad.xml"/>' + LIGHT),
                         expect="include cycle: bad.xml -> bad.xml")
    assert "<include>" in line


def test_two_files_including_each_other(tmp_path, outdir):
    (tmp_path / "other.xml").write_text('<?xml version="1.0"?>\n<scene version="3.0.0">\n'
                                        '<include filename="bad.xml"/>\n</scene>\n')
    _render_fails(tmp_path, outdir, scene_xml('<include filename="other.xml"/>' + LIGHT),
                  where=r"other\.xml:\d+: <include>", expect="include cycle: bad.xml -> other.xml -> bad.xml")


def test_long_include_chain_hits_the_nesting_limit(tmp_path, outdir):
    for i in range(150):
        (tmp_path / f"c{i}.xml").write_text(f'<?xml version="1.0"?>\n<scene version="3.0.0">\n'
                                            f'<include filename="c{i + 1}.xml"/>\n</scene>\n')
    (tmp_path / "c150.xml").write_text('<?xml version="1.0"?>\n<scene version="3.0.0"/>\n')
    _render_fails(tmp_path, outdir, scene_xml('<include filename="c0.xml"/>' + LIGHT),
                  where=r"c\d+\.xml:\d+: <", expect="nested deeper than 100")


def test_ref_to_the_bsdf_being_defined(tmp_path, outdir):
    text = scene_xml('<bsdf type="twosided" id="m"><ref id="m"/></bsdf>'
                     '<shape type="sphere"><ref id="m"/></shape>' + LIGHT)
    _render_fails(tmp_path, outdir, text, expect="refers to itself")


def test_two_bsdfs_referring_to_each_other(tmp_path, outdir):
    text = scene_xml('<bsdf type="twosided" id="a"><ref id="b"/></bsdf><bsdf type="twosided" id="b"><ref id="a"/>'
                     '</bsdf><shape type="sphere"><ref id="a"/></shape>' + LIGHT)
    _render_fails(tmp_path, outdir, text, expect="refers to itself")


@pytest.mark.parametrize("depth", [150, 3000])
def test_deeply_nested_twosided(depth, tmp_path, outdir):
    body = ('<shape type="sphere">' + '<bsdf type="twosided">' * depth + '<bsdf type="diffuse"/>'
            + '</bsdf>' * depth + '</shape>' + LIGHT)
    _render_fails(tmp_path, outdir, scene_xml(body), expect="nested deeper than 100 levels")


def test_entity_expansion_bomb(tmp_path, outdir):
    """10 MB of text from 400 bytes ("billion laughs", cut to 10^7): expat's amplification limit."""
    ents = '<!ENTITY a "aaaaaaaaaa">' + "".join(f'<!ENTITY {c} "{("&" + p + ";") * 10}">'
                                                 for p, c in zip("abcdef", "bcdefg"))
    text = f'<?xml version="1.0"?>\n<!DOCTYPE scene [{ents}]>\n<scene version="3.0.0">\n' \
           f'<shape type="sphere"><string name="x" value="&g;"/></shape></scene>\n'
    _render_fails(tmp_path, outdir, text, where=r"bad\.xml:\d+: ", expect="malformed XML")


@pytest.mark.parametrize("w, h", [(100000, 100000), (10 ** 9, 10), (2 ** 31, 2 ** 31)])
def test_huge_film_is_refused_before_allocating(w, h, tmp_path, outdir):
    _render_fails(tmp_path, outdir, scene_xml(width=str(w), height=str(h)), where=r'bad\.xml: <film type="hdrfilm">: ',
                  expect=rf"a {w}x{h} film needs about [\d.]+ [KMGTP]iB to render .* available")


def test_near_clip_beyond_everything_warns(tmp_path, outdir):
    """A scene 1e-5 the size of the default one with the default near clip renders black: warned
    before the render, which then goes on (this is the one case here that renders)."""
    from robust_helpers import run_cli
    body = (LIGHT + FLOOR).replace('value="0.5"/><emitter', 'value="5e-6"/><emitter')
    body = body.replace('<translate y="-1"/>', '<scale value="1e-5"/><translate y="-1e-5"/>')
    p = tmp_path / "tiny.xml"
    p.write_text(scene_xml(body, origin="0, 0, 6e-5", far="1"))
    code, out, err = run_cli(["render", p, "-o", outdir / "tiny.png", "--integrator", "albedo", "-q"])
    assert code == 0, err
    assert "Traceback" not in err
    warn = [ln for ln in err.splitlines() if "near clip" in ln]
    assert len(warn) == 1 and "tiny.xml" in warn[0] and "black" in warn[0], err
    assert pathlib.Path(outdir / "tiny.png").exists()
