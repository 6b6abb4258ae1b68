"""Fixtures of the robustness suite (its helpers are in ``robust_helpers.py``)."""
import pytest


@pytest.fixture
def outdir(tmp_path):
    """A folder holding an existing output ``old.png`` (which a failed render must not change)."""
    d = tmp_path / "out"
    d.mkdir()
    (d / "old.png").write_bytes(b"previous image")
    return d


@pytest.fixture
def chdir_tmp(tmp_path):
    import os
    old = os.getcwd()
    os.chdir(tmp_path)
    yield tmp_path
    os.chdir(old)
