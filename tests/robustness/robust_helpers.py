"""Helpers of the robustness suite (tests/robustness): run the CLI in-process and check that a bad input failed cleanly.

A clean failure (issue 13) is: a non-zero exit status (or the documented exception from the API),
one error line on stderr that names the file and the element or line and says what was expected,
no traceback, and no output file created or changed. ``raylab: warning: ...`` lines may come
before the error line (a scene the loader would render differently), nothing else may.
"""
import contextlib
import io
import pathlib
import re

import pytest

from raylab.cli import main

SENSOR = ('<sensor type="perspective"><float name="fov" value="{fov}"/>'
          '<float name="near_clip" value="{near}"/><float name="far_clip" value="{far}"/>\n'
          '  <transform name="to_world"><lookat origin="{origin}" target="{target}" up="{up}"/></transform>\n'
          '  <sampler type="independent"><integer name="sample_count" value="{spp}"/></sampler>\n'
          '  <film type="hdrfilm"><integer name="width" value="{width}"/><integer name="height" value="{height}"/>'
          '<rfilter type="box"/></film></sensor>')
SENSOR_DEFAULTS = dict(fov="40", near="0.01", far="1000", origin="0, 0, 6", target="0, 0, 0", up="0, 1, 0",
                       spp="1", width="8", height="8")
LIGHT = ('<shape type="sphere"><float name="radius" value="0.5"/>'
         '<emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>')
FLOOR = ('<shape type="rectangle"><transform name="to_world"><rotate x="1" angle="-90"/>'
         '<translate y="-1"/></transform><bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf></shape>')


def scene_xml(body=None, version="3.0.0", **sensor):
    """A small valid scene (8x8 film, 1 spp, a light sphere over a floor) with ``sensor`` fields
    replaced, and ``body`` in place of the light and floor when given."""
    s = SENSOR.format(**dict(SENSOR_DEFAULTS, **sensor))
    body = LIGHT + "\n" + FLOOR if body is None else body
    return f'<?xml version="1.0"?>\n<scene version="{version}">\n{s}\n{body}\n</scene>\n'


def run_cli(argv):
    """``raylab.cli.main(argv)`` in-process: (exit status, stdout, stderr); SystemExit counts as a return."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in argv])
        except SystemExit as e:   # should not happen: main returns its status
            code = ("SystemExit", e.code)
    return code, out.getvalue(), err.getvalue()


def folder_state(folder):
    """{name: bytes} of every file in ``folder`` (to see that nothing was created or changed)."""
    folder = pathlib.Path(folder)
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()} if folder.is_dir() else {}


def error_line(err):
    """The single error line of ``err`` (warning lines before it are allowed); fails otherwise."""
    assert "Traceback" not in err, err
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("raylab: warning:")]
    assert len(lines) == 1, f"expected one error line, got {len(lines)}:\n{err}"
    return lines[0]


def check_message(msg, names=(), expect=None):
    """``msg`` names each of ``names`` (file, element, line) and matches ``expect`` (what was expected)."""
    for n in names:
        assert n in msg, f"{n!r} not named in: {msg}"
    if expect is not None:
        assert re.search(expect, msg, re.I), f"{expect!r} not in: {msg}"
    assert "\n" not in msg.strip()


def assert_cli_fails(argv, out_dir, names=(), expect=None, status=None):
    """Run the CLI and check the clean failure; returns the error line."""
    before = folder_state(out_dir)
    code, out, err = run_cli(argv)
    assert code != 0 and not isinstance(code, tuple), (code, err)
    if status is not None:
        assert code == status, (code, err)
    line = error_line(err)
    assert "error" in line, line
    check_message(line, names, expect)
    assert folder_state(out_dir) == before, "an output file was created or changed"
    return line


def assert_api_fails(fn, exc, names=(), expect=None, out_dir=None):
    """Call ``fn()`` and check it raises ``exc`` with a one-line message naming ``names``."""
    before = folder_state(out_dir) if out_dir is not None else None
    with pytest.raises(exc) as e:
        fn()
    msg = str(e.value)
    check_message(msg, names, expect)
    if out_dir is not None:
        assert folder_state(out_dir) == before, "an output file was created or changed"
    return msg
