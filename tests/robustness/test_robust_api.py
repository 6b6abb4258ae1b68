"""Bad arguments of the Python API: ``raylab.render.render``, the scene builder, the loaders and the
image functions raise their documented exception (ValueError, SceneError, ImageError,
FileNotFoundError) with a one-line message naming the argument or file and what was expected, and
write nothing. Every case fails before anything is rendered."""
import math

import numpy as np
import pytest

from robust_helpers import assert_api_fails
from raylab.image import ImageError, read_image, write_image
from raylab.render import render
from raylab.scene import Scene, SceneError, load, load_mitsuba

EXPECT = r"(must|expected|unknown|needs|not|only|has no option)"

RENDER_KWARGS = [
    ("spp", [0, -1, "a", 1.5, True]),
    ("time", [0, -1, math.nan, math.inf, "x"]),
    ("rel_error", [0, -0.5, math.nan]),
    ("seed", [-1, 1.5, None, "0"]),
    ("threads", [0, 9999]),
    ("width", [0, -1, 1.5, "10", 10 ** 6]),
    ("height", [0, -3]),
    ("max_depth", [0, -2, 2.5]),
    ("rr_depth", [0, -1]),
    ("sampler", ["bogus"]),
    ("integrator", ["bogus"]),
    ("tile", [-1]),
    ("chunk", [-1]),
    ("pass_seconds", [0, math.inf]),
    ("min_spp", [1]),
    ("no_such_option", [1]),
]
RENDER_CASES = [pytest.param(k, v, id=f"{k}={v!r}") for k, vals in RENDER_KWARGS for v in vals]


@pytest.mark.parametrize("key, value", RENDER_CASES)
def test_bad_render_argument(key, value):
    kw = {key: value}
    if key not in ("spp", "time", "rel_error"):
        kw.setdefault("spp", 1)
    msg = assert_api_fails(lambda: render("cornell", progress=False, **kw), ValueError, expect=EXPECT + "|film needs")
    name = {"integrator": "integrator", "no_such_option": "no_such_option", "sampler": "bogus"}.get(key, key)
    if key == "width" and value == 10 ** 6:
        name = "1000000x1000000 film"
    assert name in msg, msg


@pytest.mark.parametrize("scene, exc, expect", [
    (42, ValueError, "scene must be a built-in name"),
    ("no-such-builtin", SceneError, "unknown scene 'no-such-builtin'"),
    ("gone.xml", SceneError, "gone.xml: scene file not found"),
])
def test_bad_render_scene(scene, exc, expect):
    assert_api_fails(lambda: render(scene, spp=1, progress=False), exc, expect=expect)


def test_adaptive_needs_a_per_pixel_integrator():
    assert_api_fails(lambda: render("cornell", integrator="bdpt", adaptive=True, spp=1, progress=False), ValueError,
                     expect="adaptive sampling needs a per-pixel integrator")


# ---- the scene builder -----------------------------------------------------------------------------

def _scene():
    s = Scene(width=8, height=8)
    s.look_at((0, 0, 6), (0, 0, 0))
    return s


BUILDER = {
    "sphere-radius-nan": (lambda s: s.add_sphere(radius=math.nan), "radius must be positive and finite"),
    "sphere-radius-0": (lambda s: s.add_sphere(radius=0.0), "radius must be positive"),
    "sphere-radius-word": (lambda s: s.add_sphere(radius="big"), "radius must be a number"),
    "sphere-center-inf": (lambda s: s.add_sphere(center=(math.inf, 0, 0)), "expected 3 finite numbers"),
    "sphere-center-two": (lambda s: s.add_sphere(center=(0, 0)), "expected 3 finite numbers"),
    "sphere-center-1e300": (lambda s: s.add_sphere(center=(1e300, 0, 0)), r"expected <= 1e\+100"),
    "sphere-ellipsoid": (lambda s: s.add_sphere(to_world=np.diag([1.0, 2.0, 1.0, 1.0])), "must be a similarity"),
    "mesh-index-out-of-range": (lambda s: s.add_mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 5]]),
                                "face index out of range"),
    "mesh-negative-index": (lambda s: s.add_mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[-1, 1, 2]]),
                            "face index out of range"),
    "mesh-no-faces": (lambda s: s.add_mesh([[0, 0, 0]], np.zeros((0, 3), int)), "has no faces"),
    "mesh-2d-vertices": (lambda s: s.add_mesh([[0, 0], [1, 0], [0, 1]], [[0, 1, 2]]), r"shape \(V, 3\)"),
    "mesh-nan-vertex": (lambda s: s.add_mesh([[math.nan, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]]),
                        "expected finite coordinates"),
    "mesh-word-vertex": (lambda s: s.add_mesh([["a", 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]]), "must be numbers"),
    "mesh-inf-to-world": (lambda s: s.add_mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]],
                                               to_world=np.diag([1.0, 1.0, 1.0, math.inf])),
                          "expected a finite 4x4 matrix, got inf at row 3, column 3"),
    "mesh-projective": (lambda s: s.add_mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]],
                                             to_world=[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [1, 0, 0, 1]]),
                        "projective transforms are not supported"),
    "mesh-singular": (lambda s: s.add_mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]],
                                           to_world=np.diag([0.0, 1.0, 1.0, 1.0])), "singular"),
    "mesh-overflowing-to-world": (lambda s: s.add_mesh([[1e200, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]],
                                                       to_world=np.diag([1e200, 1.0, 1.0, 1.0])),
                                  "overflow after to_world"),
    "look-at-nan": (lambda s: s.look_at((math.nan, 0, 6), (0, 0, 0)), "'origin' must be 3 finite numbers"),
    "look-at-same": (lambda s: s.look_at((0, 0, 0), (0, 0, 0)), "origin and target must differ"),
    "look-at-up-parallel": (lambda s: s.look_at((0, 0, 6), (0, 0, 0), up=(0, 0, 1)), "parallel to the view"),
    "look-at-fov-0": (lambda s: s.look_at((0, 0, 6), (0, 0, 0), fov=0.0), "fov"),
    "look-at-near-0": (lambda s: s.look_at((0, 0, 6), (0, 0, 0), near=0.0), "0 < near < far"),
    "settings-rr-depth-0": (lambda s: (s.settings.update(rr_depth=0), s.add_sphere(), s.freeze()),
                            "rr_depth'] must be >= 1"),
    "empty-scene": (lambda s: s.freeze(), "empty|no shapes|nothing"),
}


@pytest.mark.parametrize("case", list(BUILDER))
def test_bad_builder_call(case):
    fn, expect = BUILDER[case]
    assert_api_fails(lambda: fn(_scene()), (SceneError, ValueError), expect=expect)


def test_settings_error_names_the_file(tmp_path):
    p = tmp_path / "s.xml"
    p.write_text('<?xml version="1.0"?><scene version="3.0.0"><shape type="sphere"/></scene>')
    from raylab.scene.mitsuba import parse_mitsuba
    s = parse_mitsuba(p)
    s.settings["rr_depth"] = 0
    assert_api_fails(s.freeze, SceneError, names=["s.xml"], expect="rr_depth'] must be >= 1")


def test_unused_override_is_an_error(tmp_path):
    p = tmp_path / "s.xml"
    p.write_text('<?xml version="1.0"?><scene version="3.0.0"><shape type="sphere"/></scene>')
    assert_api_fails(lambda: load_mitsuba(p, spp=4), SceneError, names=["s.xml"], expect="unused override")


def test_load_of_a_missing_file():
    assert_api_fails(lambda: load("gone/scene.xml"), SceneError, names=["scene.xml"], expect="scene file not found")


# ---- images ----------------------------------------------------------------------------------------

WRITE = {
    "jpg": ("x.jpg", np.zeros((2, 2, 3)), r"unknown image suffix '\.jpg'; expected one of"),
    "no-suffix": ("x", np.zeros((2, 2, 3)), "unknown image suffix"),
    "nan-pixels": ("x.png", np.full((2, 2, 3), np.nan), "4 of 4 pixels are NaN or Inf"),
    "inf-pixels": ("x.exr", np.full((2, 2, 3), np.inf), "pixels are NaN or Inf"),
    "overflow-float32": ("x.pfm", np.full((2, 2, 3), 1e300), "only because they overflow float32"),
    "empty": ("x.npy", np.zeros((0, 5, 3)), r"must have shape \(H, W, 3\)"),
    "four-channels": ("x.png", np.zeros((2, 2, 4)), r"must have shape"),
    "one-dimensional": ("x.png", np.zeros(5), r"must have shape"),
    "strings": ("x.png", np.array([["a"]]), "must hold real numbers"),
}


@pytest.mark.parametrize("case", list(WRITE))
def test_bad_write_image(case, tmp_path):
    name, img, expect = WRITE[case]
    assert_api_fails(lambda: write_image(tmp_path / name, img), ImageError, expect=expect, out_dir=tmp_path)
    assert list(tmp_path.iterdir()) == []


READ = {
    "pfm-magic": ("x.pfm", b"P6\n2 2\n255\n" + bytes(12), "not a PFM file"),
    "pfm-truncated-header": ("x.pfm", b"PF\n2", "truncated PFM header"),
    "pfm-bad-size": ("x.pfm", b"PF\n-2 2\n-1.0\n" + bytes(48), "bad PFM header"),
    "pfm-nan-scale": ("x.pfm", b"PF\n2 2\nnan\n" + bytes(48), "bad PFM header"),
    "pfm-short-data": ("x.pfm", b"PF\n2 2\n-1.0\n" + bytes(20), "PFM data too short"),
    "npy-garbage": ("x.npy", b"garbage", "not a readable .npy array"),
    "png-garbage": ("x.png", b"garbage", "not a readable PNG"),
    "exr-garbage": ("x.exr", b"garbage", "not a readable OpenEXR file"),
    "jpg": ("x.jpg", b"", "unknown image suffix"),
}


@pytest.mark.parametrize("case", list(READ))
def test_bad_read_image(case, tmp_path):
    name, data, expect = READ[case]
    (tmp_path / name).write_bytes(data)
    assert_api_fails(lambda: read_image(tmp_path / name), ImageError, names=[name], expect=expect)


def test_read_missing_image(tmp_path):
    assert_api_fails(lambda: read_image(tmp_path / "gone.exr"), FileNotFoundError, names=["gone.exr"],
                     expect="no such image file")


@pytest.mark.parametrize("clip, expect", [({"near": 10.0}, "near clip 10 is larger than the distance to everything"),
                                          ({"far": 1.0}, "far clip 1 is smaller than the distance to anything")])
def test_clip_planes_that_cut_away_everything_warn(clip, expect):
    import warnings

    from raylab.render import check_clip_planes
    s = Scene(width=8, height=8, name="clipped")
    s.look_at((0, 0, 6), (0, 0, 0), **clip)
    s.add_sphere(emission=1.0)
    frozen = s.freeze()
    with pytest.warns(RuntimeWarning, match=expect):
        check_clip_planes(frozen)
    ok = Scene(width=8, height=8)
    ok.look_at((0, 0, 6), (0, 0, 0))
    ok.add_sphere(emission=1.0)
    frozen = ok.freeze()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert check_clip_planes(frozen) is None
