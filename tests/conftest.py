"""Shared fixtures: where the Mitsuba scenes and references live, and seeded RNGs."""
import os
import pathlib

import numpy as np
import pytest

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
