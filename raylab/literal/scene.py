"""A small box scene in plain Python for the literal path tracers, and the same scene for raylab.

Five diffuse walls (red left, green right), a diffuse ball and a square lamp under the ceiling,
seen by the lecture's ``EyeRayDir`` camera at the origin looking down −z. :func:`to_raylab` builds
the identical scene with :class:`raylab.scene.Scene`, so the literal Algorithms 2–4
(:mod:`raylab.literal.path`) and the fast ``pt-uniform`` / ``pt-cosine`` / ``pt-nee`` kernels
render the same thing.
"""
import math
from typing import NamedTuple

import numpy as np

from raylab.literal.vec import add, cross, dot, length, normalize, scale, sub


class Material(NamedTuple):
    reflectance: tuple       # diffuse albedo ρ (the slide's m.reflectance)
    emittance: tuple = (0.0, 0.0, 0.0)

    @property
    def is_light(self):
        return max(self.emittance) > 0.0


class Quad(NamedTuple):
    """The parallelogram p0 + a·e1 + b·e2, a, b ∈ [0, 1], facing normalize(e1 × e2)."""
    p0: tuple
    e1: tuple
    e2: tuple
    material: Material

    @property
    def normal(self):
        return normalize(cross(self.e1, self.e2))

    @property
    def area(self):
        return length(cross(self.e1, self.e2))


class Sphere(NamedTuple):
    center: tuple
    radius: float
    material: Material


class Hit(NamedTuple):
    t: float
    pos: tuple
    norm: tuple              # the outward (facing) normal of the surface
    material: Material
    shape: object


class LiteralScene(NamedTuple):
    shapes: tuple
    light: Quad              # the one lamp (the slides' ``light``)


def _facing(p0, e1, e2, inside):
    """(p0, e1, e2) ordered so the quad faces the point ``inside``."""
    n = cross(e1, e2)
    centre = add(p0, scale(add(e1, e2), 0.5))
    return (p0, e1, e2) if dot(n, sub(inside, centre)) > 0 else (p0, e2, e1)


def box_scene(emission=12.0, lamp=0.5):
    """The box: x, y ∈ [−1, 1], z ∈ [−4.2, −2.2], open towards the camera; lamp ``lamp`` wide."""
    grey, red, green = Material((0.7, 0.7, 0.7)), Material((0.7, 0.15, 0.15)), Material((0.15, 0.6, 0.15))
    inside = (0.0, 0.0, -3.2)
    walls = [((-1, -1, -2.2), (2, 0, 0), (0, 0, -2), grey),       # floor
             ((-1, 1, -2.2), (2, 0, 0), (0, 0, -2), grey),        # ceiling
             ((-1, -1, -4.2), (2, 0, 0), (0, 2, 0), grey),        # back
             ((-1, -1, -2.2), (0, 0, -2), (0, 2, 0), red),        # left
             ((1, -1, -2.2), (0, 0, -2), (0, 2, 0), green)]       # right
    shapes = [Quad(*_facing(tuple(map(float, p)), tuple(map(float, a)), tuple(map(float, b)), inside), m)
              for p, a, b, m in walls]
    h = lamp / 2.0
    light = Quad(*_facing((-h, 0.98, -3.2 - h), (lamp, 0.0, 0.0), (0.0, 0.0, lamp), (0.0, -1.0, -3.2)),
                 Material((0.0, 0.0, 0.0), (emission,) * 3))
    shapes += [Sphere((0.35, -0.6, -3.4), 0.4, grey), light]
    return LiteralScene(tuple(shapes), light)


def _hit_quad(q, o, d, tmin):
    n = cross(q.e1, q.e2)
    denom = dot(d, n)
    if denom == 0.0:
        return None
    t = dot(sub(q.p0, o), n) / denom
    if not t > tmin:
        return None
    p = add(o, scale(d, t))
    w = sub(p, q.p0)
    # coordinates of p in the basis e1, e2: w = a·e1 + b·e2  (dot with e2 × n and n × e1)
    nn = dot(n, n)
    a = dot(cross(w, q.e2), n) / nn
    b = dot(cross(q.e1, w), n) / nn
    if 0.0 <= a <= 1.0 and 0.0 <= b <= 1.0:
        return t
    return None


def _hit_sphere(s, o, d, tmin):
    oc = sub(o, s.center)
    a = dot(d, d)
    b = dot(oc, d)
    c = dot(oc, oc) - s.radius * s.radius
    disc = b * b - a * c
    if disc < 0.0:
        return None
    r = math.sqrt(disc)
    for t in ((-b - r) / a, (-b + r) / a):
        if t > tmin:
            return t
    return None


def ray_scene_intersection(scene, o, d, tmin=1e-6, tmax=math.inf):
    """The slides' ``RaySceneIntersection(ray)``: the closest :class:`Hit`, or None. Every shape is tested."""
    best, best_t = None, tmax
    for s in scene.shapes:
        t = _hit_quad(s, o, d, tmin) if isinstance(s, Quad) else _hit_sphere(s, o, d, tmin)
        if t is not None and t < best_t:
            best, best_t = s, t
    if best is None:
        return None
    pos = add(o, scale(d, best_t))
    norm = best.normal if isinstance(best, Quad) else normalize(sub(pos, best.center))
    return Hit(best_t, pos, norm, best.material, best)


def visibility(scene, a, b, eps=1e-6):
    """The slides' ``Visibility(a, b)``: 1 if nothing lies strictly between the points a and b, else 0."""
    d = sub(b, a)
    hit = ray_scene_intersection(scene, a, d, tmin=eps, tmax=1.0 - eps)
    return 0.0 if hit is not None else 1.0


def to_raylab(scene, width, height, max_depth, fov=math.pi / 2.0):
    """The same scene as a frozen raylab scene, with the camera of the slide's ``EyeRayDir(fov)``.

    ``max_depth`` is Mitsuba's (path segments); Russian roulette is off, as in the slides.
    """
    from raylab.camera import eye_ray_dir_fov
    from raylab.materials import params as mat
    from raylab.scene import Scene

    sc = Scene(name="literal-box", width=width, height=height, max_depth=max_depth, rr_depth=1 << 20)
    for s in scene.shapes:
        m = mat.diffuse(s.material.reflectance)
        em = s.material.emittance if s.material.is_light else None
        if isinstance(s, Quad):
            c = np.add(s.p0, np.multiply(np.add(s.e1, s.e2), 0.5))
            to_world = np.eye(4)
            to_world[:3, 0] = np.multiply(s.e1, 0.5)
            to_world[:3, 1] = np.multiply(s.e2, 0.5)
            to_world[:3, 2] = s.normal
            to_world[:3, 3] = c
            sc.add_rectangle(to_world=to_world, material=m, emission=em)
        else:
            sc.add_sphere(s.center, s.radius, material=m, emission=em)
    fov_x, _ = eye_ray_dir_fov(fov, width, height)
    sc.look_at((0.0, 0.0, 0.0), (0.0, 0.0, -1.0), (0.0, 1.0, 0.0), fov=fov_x, fov_axis="x")
    return sc.freeze()
