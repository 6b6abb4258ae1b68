"""raylab.literal.camera (the slide's EyeRayDir) against the Numba kernel and the look-at camera."""
import math

import numpy as np

from raylab.camera import camera_rays, eye_ray_dir_fov, eye_ray_dir_image, look_at
from raylab.literal.camera import eye_ray_dir, eye_ray_dir_fixed, eye_ray_dirs


def test_eye_ray_dir_matches_kernel():
    w, h = 20, 14
    lit = np.array(eye_ray_dirs(w, h))
    np.testing.assert_allclose(lit, eye_ray_dir_image(w, h, math.pi / 2), rtol=0, atol=1e-15)


def test_eye_ray_dir_matches_look_at_camera():
    w, h = 12, 9
    fov_x, _ = eye_ray_dir_fov(math.pi / 2, w, h)
    cam = look_at((0, 0, 0), (0, 0, -1), (0, 1, 0), fov_x, w, h)
    x, y = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    _, d = camera_rays(cam, x, h - y)               # lecture row y counts from the bottom
    np.testing.assert_allclose(np.array(eye_ray_dirs(w, h)), d, atol=1e-12)


def test_slide_fov_is_not_fov():
    # the slide's 90° renders a 53.13° image; the fixed formula renders 90°
    w, h = 100, 50
    left = eye_ray_dir(-0.5, h / 2 - 0.5, w, h)      # the left image edge, middle row
    assert math.isclose(math.degrees(2 * math.atan2(-left[0], -left[2])), 2 * math.degrees(math.atan(0.5)),
                        rel_tol=1e-12)
    left = eye_ray_dir_fixed(-0.5, h / 2 - 0.5, w, h)
    assert math.isclose(math.degrees(2 * math.atan2(-left[0], -left[2])), 90.0, rel_tol=1e-12)
