"""The user templates in examples/ keep working: the pytest template passes (its wrong-pdf case
failing as expected), and the custom-integrator example renders and benchmarks against pt-mis.

Both run in a subprocess, as a user would run them, against this checkout.
"""
import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))


def test_sampler_template_passes_and_its_wrong_pdf_fails():
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rxX",
                           str(ROOT / "examples" / "test_my_sampler.py")],
                          capture_output=True, text=True, timeout=600, cwd=ROOT, env=ENV)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    assert "1 xfailed" in proc.stdout and "passed" in proc.stdout and "failed," not in proc.stdout, proc.stdout[-2000:]


@pytest.mark.slow
def test_my_integrator_example(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / "my_integrator.py"), "--fast", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=900, cwd=ROOT, env=ENV)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert (tmp_path / "cornell_my-bsdf-pt.png").exists() and (tmp_path / "cornell_pt-mis.png").exists()
    assert "less noisy" in proc.stdout
