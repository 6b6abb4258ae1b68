"""The README's set-up commands stay true: CI runs exactly the README's test command."""
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _ci_test_command():
    lines = (ROOT / ".ci" / "run").read_text().splitlines()
    marker = next(i for i, l in enumerate(lines) if l.startswith("# The README's test command"))
    return lines[marker + 1].strip()


def test_ci_runs_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    cmd = _ci_test_command()
    assert cmd.startswith("pip install") and "pytest" in cmd
    assert cmd in readme, f"README does not contain CI's test command: {cmd}"


def test_readme_main_job_is_raylab_render_cornell():
    readme = (ROOT / "README.md").read_text()
    assert re.search(r"raylab render cornell -o \S+\.png", readme)
