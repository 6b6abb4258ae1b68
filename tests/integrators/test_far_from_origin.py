"""The Cornell box scaled by 1e-5 and moved 1e5 to 1e7 from the origin renders like the unscaled one.

Two failures this guards (issue 13): shadow rays towards an area light hit the light's own
triangles far from the origin when their end is only shortened relative to their length (16 %
too dark with pt-nee / pt-mis; fixed by ``raylab.lights.sample.shadow_ray_tmax``), and photons
stored in float32 world coordinates collapse onto a few float32 points there (22 % too dark with
pm / sppm; fixed by storing them relative to the scene's centre). With the same seed the scaled
and unscaled renders differ by rounding, which changes some random decisions of the photon
paths: their image means agree within 1 % here, asserted within 5 % (the failures were 16–22 %).
BDPT's vertex-to-vertex connections still lose about 5 % at 1e7 (issue 13, left open).
"""
import pathlib
import shutil

import pytest

from raylab.render import render

SCENES = pathlib.Path(__file__).resolve().parents[2].parent / "shared" / "scenes"


def _scaled_cbox(tmp_path, scale, offset):
    """``cbox.xml`` with every shape scaled by ``scale`` and moved by ``offset`` on each axis, the
    camera moved with it (a camera transform may not scale) and its clip distances scaled."""
    src = SCENES / "cbox.xml"
    if not src.exists():
        pytest.skip(f"{src} not found (the shared scenes)")
    head, sep, rest = src.read_text().partition("</sensor>")
    head = head.replace('origin="0, 0, 3.94"', f'origin="{offset}, {offset}, {3.94 * scale + offset}"')
    head = head.replace('target="0, 0, 0"', f'target="{offset}, {offset}, {offset}"')
    head = head.replace('<string name="fov_axis" value="x"/>',
                        f'<string name="fov_axis" value="x"/><float name="near_clip" value="{0.01 * scale}"/>'
                        f'<float name="far_clip" value="{1e4 * scale}"/>')
    rest = rest.replace("</transform>", f'<scale value="{scale}"/>'
                                        f'<translate x="{offset}" y="{offset}" z="{offset}"/></transform>')
    shutil.copy(SCENES / "cube_unit.obj", tmp_path / "cube_unit.obj")
    out = tmp_path / "cbox.xml"
    out.write_text(head + sep + rest)
    return str(out)


@pytest.mark.parametrize("integrator", ["pt-nee", "pt-mis", "pm", "sppm", "pt-ppm"])
def test_tiny_box_far_from_the_origin_renders_like_the_unit_box(tmp_path, integrator):
    kw = dict(integrator=integrator, spp=32, width=32, height=32, seed=1, progress=False)
    base = render(str(SCENES / "cbox.xml") if (SCENES / "cbox.xml").exists() else _scaled_cbox(tmp_path, 1, 0),
                  **kw).image.mean()
    for offset in (1e5, 1e7):
        d = tmp_path / f"o{offset:g}"
        d.mkdir()
        mean = render(_scaled_cbox(d, 1e-5, offset), **kw).image.mean()
        assert abs(mean / base - 1.0) < 0.05, (integrator, offset, mean / base)
