"""The ``raylab`` command line: subcommands, output files and one-line errors.

Most checks call ``raylab.cli.main(argv)`` in-process (the Numba kernels are then compiled or
loaded once for the whole file); two run ``python -m raylab`` in a subprocess to check the
module entry point and that an error there is one line without a traceback.
"""
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import raylab
from raylab.cli import SUBCOMMANDS, build_parser, main

ROOT = pathlib.Path(__file__).resolve().parents[2]
SMALL = ["--width", "16", "--height", "16", "--quiet"]


def _one_line_error(capsys, code):
    out = capsys.readouterr()
    lines = [ln for ln in out.err.splitlines() if ln.strip()]
    assert code != 0
    assert len(lines) == 1, out.err
    assert "Traceback" not in out.err
    return lines[0]


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"raylab {raylab.__version__}"


def test_every_subcommand_is_registered():
    parser = build_parser()
    choices = parser._subparsers._group_actions[0].choices
    assert {"render", "scenes", "info", "integrators"} <= set(choices)
    assert len(choices) == len(SUBCOMMANDS)


def test_no_command_prints_help(capsys):
    assert main([]) == 2
    assert "render" in capsys.readouterr().err


def test_integrators_lists_the_registry(capsys):
    assert main(["integrators"]) == 0
    out = capsys.readouterr().out
    for name in ("ao", "albedo", "depth", "normals"):
        assert any(line.split()[0] == name for line in out.splitlines())


def test_scenes_lists_cornell(capsys):
    assert main(["scenes"]) == 0
    assert "cornell" in capsys.readouterr().out.split()


def test_info_describes_a_scene(capsys):
    assert main(["info", "cornell"]) == 0
    out = capsys.readouterr().out
    assert "integrator features:" in out and "has_lights_for_nee" in out


def test_render_writes_image_and_stderr(tmp_path, capsys):
    out, se = tmp_path / "ao.npy", tmp_path / "ao_se.npy"
    code = main(["render", "cornell", "-o", str(out), "--integrator", "ao", "--spp", "3",
                 "--stderr-out", str(se), "--seed", "2", "--threads", "1", "--opt", "distance=0.5", *SMALL])
    assert code == 0, capsys.readouterr().err
    img, err = np.load(out), np.load(se)
    assert img.shape == (16, 16, 3) and err.shape == (16, 16, 3)
    assert img.dtype == np.float32 and np.all((img >= 0) & (img <= 1)) and img.max() == 1.0
    assert np.all(err >= 0) and err.max() > 0
    assert capsys.readouterr().out == ""          # --quiet


def test_render_summary_and_png(tmp_path, capsys):
    out = tmp_path / "albedo.png"
    assert main(["render", "cornell", "-o", str(out), "--integrator", "albedo", "--time", "0.2",
                 "--width", "16", "--height", "12"]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = capsys.readouterr().out
    assert f"wrote {out}: 16x12 albedo" in summary and "samples/s" in summary


@pytest.mark.parametrize("argv, needle", [
    (["render", "no/such/scene.xml", "-o", "{tmp}/x.png"], "scene.xml"),
    (["render", "no-such-builtin", "-o", "{tmp}/x.png"], "no-such-builtin"),
    (["render", "cornell", "-o", "{tmp}/x.png", "--integrator", "nope"], "unknown integrator"),
    (["render", "cornell", "-o", "{tmp}/x.png", "--spp", "abc"], "--spp"),
    (["render", "cornell", "-o", "{tmp}/x.png", "--spp", "0"], "--spp"),
    (["render", "cornell", "-o", "{tmp}/x.png", "--time", "-1"], "--time"),
    (["render", "cornell", "-o", "{tmp}/x.png", "--rel-error", "nan"], "--rel-error"),
    (["render", "cornell", "-o", "{tmp}/x.png", "--spp", "2", "--time", "1"], "not allowed with"),
    (["render", "cornell", "-o", "{tmp}/x.png", "--max-depth", "-5"], "--max-depth"),
    (["render", "cornell", "-o", "{tmp}/x.png", "--sampler", "bogus", "--spp", "1"], "bogus"),
    (["render", "cornell", "-o", "{tmp}/x.png", "--integrator", "ao", "--opt", "radius=2"], "radius"),
    (["render", "cornell", "-o", "{tmp}/x.png", "--opt", "novalue"], "KEY=VALUE"),
    (["render", "cornell", "-o", "{tmp}/missing/x.png"], "does not exist"),
    (["render", "cornell", "-o", "{tmp}/x.jpg"], ".jpg"),
    (["render", "cornell", "-o", "{tmp}"], "directory"),
    (["render", "cornell"], "-o"),
    (["info", "no/such/scene.xml"], "scene.xml"),
    (["frobnicate"], "frobnicate"),
])
def test_errors_are_one_line(argv, needle, tmp_path, capsys):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    line = _one_line_error(capsys, main(argv + SMALL if argv[0] == "render" else argv))
    assert needle in line, line
    assert not (tmp_path / "x.png").exists()


def test_python_dash_m_entry_point(tmp_path):
    env_run = dict(capture_output=True, text=True, timeout=300, cwd=ROOT)
    ver = subprocess.run([sys.executable, "-m", "raylab", "--version"], **env_run)
    assert ver.returncode == 0 and ver.stdout.strip() == f"raylab {raylab.__version__}"
    bad = subprocess.run([sys.executable, "-m", "raylab", "render", str(tmp_path / "none.xml"), "-o",
                          str(tmp_path / "x.png")], **env_run)
    assert bad.returncode == 1 and "Traceback" not in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1, bad.stderr
    out = tmp_path / "n.pfm"
    ok = subprocess.run([sys.executable, "-m", "raylab", "render", "cornell", "-o", str(out), "--integrator",
                         "normals", "--spp", "1", "--width", "8", "--height", "8", "--quiet"], **env_run)
    assert ok.returncode == 0, ok.stderr
    assert out.read_bytes()[:2] == b"PF"


def test_first_run_says_it_is_compiling(tmp_path, capsys, monkeypatch):
    """On a cold kernel cache the render prints one line before compiling, and not with --quiet."""
    import raylab.render
    monkeypatch.setattr(raylab.render, "cache_is_cold", lambda dispatcher=None: True)
    args = ["render", "cornell", "-o", str(tmp_path / "x.png"), "--integrator", "albedo", "--spp", "1",
            "--width", "8", "--height", "8"]
    assert main(args) == 0
    err = capsys.readouterr().err
    assert err.startswith("raylab: compiling kernels (first run only, about ")
    assert main(args + ["--quiet"]) == 0
    assert "compiling" not in capsys.readouterr().err
