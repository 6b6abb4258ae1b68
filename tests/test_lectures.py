"""Every lecture script runs in its fast mode and writes at least one figure.

Lecture scripts are stories told through raylab calls; running them here keeps them from
drifting away from the library they import.
"""
import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
LECTURES = sorted((ROOT / "lectures").glob("[0-9][0-9]_*.py"))


def test_lectures_exist():
    assert LECTURES, "no lecture scripts found in lectures/"


NOTEBOOKS = [p for p in LECTURES if p.name[:2] in {f"{k:02d}" for k in (*range(1, 12), 17)}]


@pytest.mark.parametrize("script", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_lecture_is_a_percent_notebook(script):
    # jupytext's percent format: a markdown title cell, code cells, and the script still runs as one
    text = script.read_text(encoding="utf-8")
    assert "\n# %% [markdown]\n# # Lecture" in text, f"{script.name}: no markdown title cell"
    assert text.count("\n# %%\n") >= 3, f"{script.name}: fewer than three code cells"
    compile(text, str(script), "exec")


def test_figures_command_runs_every_lecture():
    from raylab.figures import lecture_scripts
    assert lecture_scripts(ROOT) == LECTURES


@pytest.mark.slow
@pytest.mark.parametrize("script", LECTURES, ids=[p.stem for p in LECTURES])
def test_lecture_fast_mode(script, tmp_path):
    # the script's own folder comes first on sys.path: point ``import raylab`` at this checkout,
    # not at whichever one the environment has installed
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    proc = subprocess.run([sys.executable, str(script), "--fast", "--out", str(tmp_path), "--seed", "1"],
                          capture_output=True, text=True, timeout=600, cwd=ROOT, env=env)
    assert proc.returncode == 0, f"{script.name} failed:\n{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}"
    pngs = list(tmp_path.glob("*.png"))
    assert pngs, f"{script.name} wrote no figure into --out"
    prefix = script.stem[:2]
    assert all(p.name.startswith(prefix + "_") for p in pngs), \
        f"{script.name} wrote figures not named {prefix}_*.png: {[p.name for p in pngs]}"
