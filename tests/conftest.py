"""Shared fixtures: where the Mitsuba scenes and references live, and seeded RNGs."""
import os
import pathlib

import numpy as np
import pytest

# The suite runs two workers (pytest -n 2) on two cores: a compile helper per cold render
# (raylab._prewarm) would only compete with them. tests/test_prewarm.py turns it on where it tests it.
os.environ["RAYLAB_COMPILE_HELPER"] = "0"

SHARED = pathlib.Path(os.environ.get("RAYLAB_SHARED", pathlib.Path(__file__).resolve().parents[1].parent / "shared"))


@pytest.fixture(scope="session")
def shared_dir():
    """``../shared`` beside the project (or $RAYLAB_SHARED); tests that need it skip without it."""
    if not (SHARED / "scenes").is_dir():
        pytest.skip(f"shared scenes folder not found at {SHARED}")
    return SHARED


@pytest.fixture
def np_rng():
    return np.random.default_rng(12345)
