"""Lecture §1, "Генерация лучей": ``EyeRayDir`` as on the slide.

Fast counterpart: :func:`raylab.camera.eye_ray_dir` / :func:`raylab.camera.eye_ray_dir_image`
(Numba), and the Mitsuba-style camera :func:`raylab.camera.look_at` that raylab renders with.
"""
import math

from raylab.literal.vec import normalize


def eye_ray_dir(x, y, w, h, fov=math.pi / 2.0):
    """The slide's ``EyeRayDir(x, y, w, h)``, line by line.

    ::

        float fov = 3.141592654f / (2.0f);
        ray_dir.x = x + 0.5f - (w / 2.0f);
        ray_dir.y = y + 0.5f - (h / 2.0f);
        ray_dir.z = -(w) / tan(fov / 2.0f);
        return normalize(ray_dir);

    Row ``y`` counts from the bottom (OpenGL), the camera looks down −z.

    On the slide
    ------------
    ``−w / tan(fov/2)`` puts the image plane at distance w/tan(fov/2), twice as far as the field
    of view asks for: the half-width of the image is w/2, so the horizontal half-angle is
    atan(tan(fov/2)/2). With the slide's fov = 90° the image spans 53.13°, not 90°
    (:func:`raylab.camera.eye_ray_dir_fov`). The field of view the code means is
    ``−(w/2) / tan(fov/2)``; pass ``fov`` of your choice and correct it with
    :func:`eye_ray_dir_fixed`.
    """
    ray_dir = (x + 0.5 - (w / 2.0), y + 0.5 - (h / 2.0), -w / math.tan(fov / 2.0))
    return normalize(ray_dir)


def eye_ray_dir_fixed(x, y, w, h, fov=math.pi / 2.0):
    """``EyeRayDir`` with the image plane at (w/2)/tan(fov/2): the horizontal field of view is ``fov``."""
    return normalize((x + 0.5 - (w / 2.0), y + 0.5 - (h / 2.0), -(w / 2.0) / math.tan(fov / 2.0)))


def eye_ray_dirs(w, h, fov=math.pi / 2.0, fixed=False):
    """Every pixel's direction, ``dirs[y][x]`` (lecture row y from the bottom), as nested lists."""
    f = eye_ray_dir_fixed if fixed else eye_ray_dir
    return [[f(x, y, w, h, fov) for x in range(w)] for y in range(h)]
