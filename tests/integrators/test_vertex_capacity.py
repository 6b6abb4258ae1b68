"""Sub-paths longer than the vertex capacity are cut, and the bidirectional methods say so.

The scene: a camera and a small emitting ball inside an axis-aligned cube of perfect mirrors,
Russian roulette off. Camera and light sub-paths bounce between the mirrors (delta vertices: no
connections to trace; axis-aligned reflections keep the directions exact, so no walk stops for
drift) until they meet the ball, which most do not within ``UNLIMITED_VERTICES`` bounces.
"""
import warnings

import numpy as np
import pytest

from raylab.integrators.subpath import UNLIMITED_VERTICES
from raylab.materials import params as mp
from raylab.render import render
from raylab.scene.builder import Scene
from raylab.scene.errors import SceneWarning


def _mirror_box():
    s = Scene("mirror box", width=4, height=4, spp=1)
    s.add_cube(material=mp.conductor(), flip_normals=True)
    s.add_sphere((0.3, 0.5, -0.2), 0.02, mp.diffuse(0.0), emission=50.0, name="lamp")
    s.look_at((0.1, -0.2, 0.3), (0.5, 0.1, -1.0), fov=60.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SceneWarning)      # "camera inside a closed object": intended
        return s.freeze()


@pytest.mark.parametrize("integrator, opts", [
    ("bdpt", {}),
    ("lt", {}),
    ("pssmlt-bdpt", {"bootstrap": 64, "chains": 4, "mutations": 8, "groups": 2}),
])
def test_cut_sub_paths_are_reported(integrator, opts):
    with pytest.warns(RuntimeWarning, match="reached the vertex capacity"):
        r = render(_mirror_box(), integrator, spp=1, rr_depth=10 * UNLIMITED_VERTICES, progress=False, threads=1,
                   **opts)
    assert r.extras["truncated"] > 0
    assert np.isfinite(r.image).all()
