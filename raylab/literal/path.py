"""Lecture §8 and §10: ``TracePath`` — Algorithms 2, 3 and 4 of the slides, as recursive Python.

Fast counterparts: the integrators ``pt-uniform`` (Algorithm 2), ``pt-cosine`` (Algorithm 3) and
``pt-nee`` (Algorithm 4) of :mod:`raylab.integrators.path`, rendered by :func:`raylab.render.render`.
``tests/literal/test_path.py`` checks that both give the same image on
:func:`raylab.literal.scene.box_scene` (a z-test per image region), and
``lectures/08_path_tracing.py`` / ``10_shadow_rays.py`` show them side by side with the speed ratio.

Depths: the slides stop at ``depth == MAX_DEPTH`` counting the camera ray as depth 0, so
Algorithms 2 and 3 count paths of up to MAX_DEPTH segments — Mitsuba's ``max_depth`` — while
Algorithm 4's shadow ray adds one segment beyond the last traced ray: raylab's
``max_depth = MAX_DEPTH + 1`` (:func:`mitsuba_max_depth`).

Materials are diffuse (``m.reflectance`` = albedo ρ, BRDF ρ/π) and one-sided, like Mitsuba's
``diffuse``: a surface hit from behind is black. The lamp is one-sided too (it emits on the side
its normal faces).
"""
import math
import random

import numpy as np

from raylab.literal.camera import eye_ray_dir
from raylab.literal.sampling import random_cosine_vector_of, random_unit_vector_in_hemisphere_of
from raylab.literal.scene import ray_scene_intersection, visibility
from raylab.literal.vec import add, dot, length, mul, normalize, scale, sub

BLACK = (0.0, 0.0, 0.0)
ALGORITHMS = ("uniform", "cosine", "shadow")
"""Algorithm 2, Algorithm 3, Algorithm 4."""


def mitsuba_max_depth(algorithm, max_depth):
    """raylab's (Mitsuba's) ``max_depth`` for the slides' MAX_DEPTH (see the module docstring)."""
    return max_depth + 1 if algorithm == "shadow" else max_depth


def _front_hit(hit, d):
    """The slides never ask; Mitsuba's one-sided surfaces are black from behind."""
    return dot(d, hit.norm) < 0.0


def trace_path_uniform(scene, o, d, depth, rng, max_depth, slide=False):
    """Algorithm 2, "Простейший вид Монте-Карло трассировки путей" (uniform hemisphere).

    ::

        if depth == MAX_DEPTH then return Black
        hit ← RaySceneIntersection(ray);  if not hit.exists then return Black
        m ← hit.material;  if m.IsLight then return m.emittance
        newRay.O ← hit.pos;  newRay.D ← RandomUnitVectorInHemisphereOf(hit.norm)
        cosTheta ← dot(newRay.D, hit.norm);  BRDF ← m.reflectance * cosTheta
        return BRDF * TracePath(newRay, depth + 1)

    On the slide
    ------------
    The estimator of ∫ f·L·cosθ dω with one direction of pdf p is f·L·cosθ / p. Here
    f = ρ/π and p = 1/(2π), so the factor is 2ρ·cosθ, not ρ·cosθ: the slide drops 1/p (and
    takes reflectance for the BRDF), and each bounce comes out 2× too dark. ``slide=True``
    returns the slide's ρ·cosθ.
    """
    if depth == max_depth:
        return BLACK
    hit = ray_scene_intersection(scene, o, d)
    if hit is None or not _front_hit(hit, d):
        return BLACK
    m = hit.material
    if m.is_light:
        return m.emittance
    new_o = hit.pos
    new_d = random_unit_vector_in_hemisphere_of(hit.norm, rng.random(), rng.random())
    cos_theta = dot(new_d, hit.norm)
    if slide:
        brdf = scale(m.reflectance, cos_theta)
    else:
        brdf = scale(m.reflectance, cos_theta / math.pi / (1.0 / (2.0 * math.pi)))   # f·cosθ / pdf
    return mul(brdf, trace_path_uniform(scene, new_o, new_d, depth + 1, rng, max_depth, slide))


def trace_path_cosine(scene, o, d, depth, rng, max_depth, slide=False):
    """Algorithm 3, "Трассировка путей с учетом косинусоидального распределения отраженных лучей".

    ::

        ... as Algorithm 2, then
        newRay.D ← RandomCosineVectorOf(hit.norm);  BRDF ← m.reflectance
        return BRDF * TracePath(newRay, depth + 1)

    With pdf cosθ/π the factor f·cosθ/p = (ρ/π)·cosθ/(cosθ/π) = ρ: the slide is right, and the
    cosine of Algorithm 2 has moved into the sampling. (``slide`` changes nothing here.)
    """
    if depth == max_depth:
        return BLACK
    hit = ray_scene_intersection(scene, o, d)
    if hit is None or not _front_hit(hit, d):
        return BLACK
    m = hit.material
    if m.is_light:
        return m.emittance
    new_o = hit.pos
    new_d = random_cosine_vector_of(hit.norm, rng.random(), rng.random())
    brdf = m.reflectance
    return mul(brdf, trace_path_cosine(scene, new_o, new_d, depth + 1, rng, max_depth, slide))


def light_sample(light, r1, r2):
    """The slides' ``LightSample(light)``: a point uniform on the lamp's area, p_A = 1/area."""
    return add(light.p0, add(scale(light.e1, r1), scale(light.e2, r2)))


def trace_path_shadow(scene, o, d, depth, rng, max_depth, slide=False):
    """Algorithm 4, "Трассировка путей с теневыми лучами".

    ::

        if depth == MAX_DEPTH then return Black
        hit ← RaySceneIntersection(ray);  if not hit.exists then return Black
        m ← hit.material;  if m.IsLight then return Black
        lpos ← LightSample(light);  shadow ← Visibility(hit.pos, lpos)
        R ← dist(hit.pos, lpos);  sdir ← normalize(lpos − hit.pos)
        cosTheta1 ← −dot(sdir, light.norm);  cosTheta2 ← dot(sdir, hit.norm)
        implicitP ← light.area * cosTheta1 * cosTheta2 / (π * R²)
        newRay.O ← hit.pos;  newRay.D ← RandomCosineVectorOf(hit.norm);  BRDF ← m.reflectance
        explicitColor ← shadow * BRDF * light.emittance * implicitP
        return explicitColor + BRDF * TracePath(newRay, depth + 1)

    The shadow ray estimates the direct light ∫_A f·Le·cosθ₂·cosθ₁/R² dA with one point of
    density p_A = 1/A: (ρ/π)·Le·cosθ₁·cosθ₂/(R²·p_A) = ρ·Le·A·cosθ₁·cosθ₂/(π R²) — the slide's
    ``BRDF · light.emittance · implicitP`` with BRDF = ρ.

    On the slide
    ------------
    * ``if m.IsLight then return Black`` is right for the rays the recursion sends (their light
      was already gathered by the shadow ray), but it also blackens the camera ray that sees the
      lamp: a literal Algorithm 4 renders the lamp black. The fix: return ``m.emittance`` when
      depth = 0.
    * cosTheta1 and cosTheta2 need max(0, ·): a point behind the lamp (the ceiling above it) or a
      lamp behind the surface would add negative light where ``shadow`` happens to be 1.
    * The integral printed under the algorithm, ∫ R·L·dA′·cosθ·cosθ′ / ‖x − x′‖, needs the
      distance squared: dω = cosθ′·dA′/‖x − x′‖².
    * p_A = 1/A is a density per unit *area*; the code's ``light.area`` is its reciprocal.

    ``slide=True`` renders the slide verbatim (lamp black, no clamps).
    """
    if depth == max_depth:
        return BLACK
    hit = ray_scene_intersection(scene, o, d)
    if hit is None or not _front_hit(hit, d):
        return BLACK
    m = hit.material
    if m.is_light:
        return m.emittance if (depth == 0 and not slide) else BLACK
    light = scene.light
    lpos = light_sample(light, rng.random(), rng.random())
    shadow = visibility(scene, hit.pos, lpos)
    R = length(sub(lpos, hit.pos))
    sdir = normalize(sub(lpos, hit.pos))
    cos_theta1 = -dot(sdir, light.normal)
    cos_theta2 = dot(sdir, hit.norm)
    if not slide:
        cos_theta1, cos_theta2 = max(0.0, cos_theta1), max(0.0, cos_theta2)
    implicit_p = light.area * cos_theta1 * cos_theta2 / (math.pi * R * R)
    new_o = hit.pos
    new_d = random_cosine_vector_of(hit.norm, rng.random(), rng.random())
    brdf = m.reflectance
    explicit_color = scale(mul(brdf, light.material.emittance), shadow * implicit_p)
    return add(explicit_color, mul(brdf, trace_path_shadow(scene, new_o, new_d, depth + 1, rng, max_depth, slide)))


TRACE = {"uniform": trace_path_uniform, "cosine": trace_path_cosine, "shadow": trace_path_shadow}


def render_literal(scene, width, height, spp, algorithm="cosine", max_depth=4, seed=0, slide=False,
                   fov=math.pi / 2.0):
    """Render ``scene`` with one of the literal ``TracePath`` s: ``(image, stderr)``, (H, W, 3) each.

    Each sample shoots ``EyeRayDir`` through a uniformly jittered point of its pixel; the image
    is the per-pixel mean (box filter), ``stderr`` its standard error σ = sqrt(D/n) (§9), and
    row 0 is the top row (the slides' row y counts from the bottom). ``random.Random(seed)``
    drives everything, so a seed gives one image.
    """
    if algorithm not in TRACE:
        raise ValueError(f"render_literal: algorithm must be one of {ALGORITHMS}, got {algorithm!r}")
    trace = TRACE[algorithm]
    rng = random.Random(seed)
    s1 = np.zeros((height, width, 3))
    s2 = np.zeros((height, width, 3))
    for y in range(height):                         # lecture row, 0 = bottom
        for x in range(width):
            for _ in range(spp):
                d = eye_ray_dir(x + rng.random() - 0.5, y + rng.random() - 0.5, width, height, fov)
                c = trace(scene, (0.0, 0.0, 0.0), d, 0, rng, max_depth, slide)
                s1[height - 1 - y, x] += c
                s2[height - 1 - y, x] += np.square(c)
    mean = s1 / spp
    var = np.maximum(s2 / spp - mean ** 2, 0.0) * spp / max(spp - 1, 1)
    return mean, np.sqrt(var / spp)
