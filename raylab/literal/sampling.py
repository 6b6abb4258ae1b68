"""Lecture §8, "Генерация случайного луча": the slides' samplers and frames, as written.

Fast counterparts (Numba, :mod:`raylab.sampling.warp` and :mod:`raylab.core.frame`):
``sample_uniform_sphere`` (= ``MapSamplesToSphere``), ``sample_phong_lobe`` (=
``MapSampleToCosineDistribution`` about +z), ``sample_phong_lobe_lecture`` (the non-diffuse
version with its fixed helper vector and ``invSign`` fold) and ``get_perpendicular``.
"""
import math

import numpy as np

from raylab.literal.vec import add, cross, dot, normalize, scale

HELPER = (1.04, 2.93, -0.6234)
"""The slide's fixed helper vector ``float3(1.04, 2.93f, -0.6234f)``."""


def map_samples_to_sphere(r1, r2):
    """The slide's ``MapSamplesToSphere(r1, r2)``: a uniform direction on the sphere, pdf 1/(4π).

    ::

        phi = r1*3.141592654f*2;  h = r2*2 - 1;
        x = sin_phi*sqrt(1-h*h);  y = cos_phi*sqrt(1-h*h);  z = h;

    z = h is uniform in [−1, 1], and by Archimedes' hat-box theorem so is the area of the sphere
    above any height: that is why this is uniform in solid angle.
    """
    phi = r1 * math.pi * 2.0
    h = r2 * 2.0 - 1.0
    s = math.sqrt(max(0.0, 1.0 - h * h))
    return (math.sin(phi) * s, math.cos(phi) * s, h)


def random_unit_vector_in_hemisphere_of(n, r1, r2):
    """Algorithm 2's ``RandomUnitVectorInHemisphereOf(hit.norm)``: a sphere sample, flipped to n's side.

    Uniform over the hemisphere, pdf 1/(2π) (the flip folds the lower half onto the upper one).
    """
    d = map_samples_to_sphere(r1, r2)
    return d if dot(d, n) >= 0.0 else scale(d, -1.0)


def map_sample_to_cosine_distribution(r1, r2, e=1.0):
    """The slide's ``MapSampleToCosineDistribution(r1, r2)`` about +z (e = 1: cosine; e: Phong lobe).

    ::

        sincosf(2*r1*3.141592654f, &sin_phi, &cos_phi);
        cos_theta = powf(1.0f-r2, 1.0f/(e+1.0f));  sin_theta = sqrtf(1.0f-cos_theta*cos_theta);
        return float3(sin_theta*cos_phi, sin_theta*sin_phi, cos_theta);

    P(cos θ ≤ c) = c^{e+1}, so the pdf in solid angle is (e+1)/(2π)·cos^e θ; for e = 1, cos θ/π.

    On the slide
    ------------
    e = 0 gives cos θ = 1 − r₂, uniform in [0, 1]: the *uniform* hemisphere about the lobe axis
    (pdf 1/(2π)), not a mirror. A mirror is the limit e → ∞. (raylab's lecture material takes
    ``exponent=0`` to mean the mirror; see :func:`raylab.materials.params.lecture`.)
    """
    phi = 2.0 * r1 * math.pi
    cos_theta = math.pow(1.0 - r2, 1.0 / (e + 1.0))
    sin_theta = math.sqrt(max(0.0, 1.0 - cos_theta * cos_theta))
    return (sin_theta * math.cos(phi), sin_theta * math.sin(phi), cos_theta)


def random_cosine_vector_of(n, r1, r2):
    """Algorithm 3's ``RandomCosineVectorOf(hit.norm)``: a cosine sample turned into n's frame.

    The frame is (GetPerpendicular(n), n × it, n) (:func:`frame_gram_schmidt`).
    """
    local = map_sample_to_cosine_distribution(r1, r2, 1.0)
    s, t, n = frame_gram_schmidt(n)
    return to_world(local, s, t, n)


def to_world(local, nx, ny, nz):
    """``nx*local.x + ny*local.y + nz*local.z``."""
    return add(add(scale(nx, local[0]), scale(ny, local[1])), scale(nz, local[2]))


def frame_fixed_helper(direction):
    """The slide's frame for a lobe about ``direction``, with its fixed helper vector.

    ::

        ny = direction;
        nx = normalize(cross(ny, float3(1.04, 2.93f, -0.6234f)));
        nz = normalize(cross(nx, ny));
        swap(ny, nz);

    Returns ``(nx, ny, nz)`` with nz = direction.

    On the slide
    ------------
    It fails for directions near ±HELPER: cross(direction, HELPER) has length |HELPER|·sin α
    (α the angle between them), so the frame loses orthogonality as ε/sin α and is NaN at α = 0.
    ``GetPerpendicular`` (next slide, "Правильная ортогонализация") avoids it by choosing the axis
    least parallel to the direction. ``lectures/08_path_tracing.py`` draws the error against α
    (``08_frames.png``).
    """
    ny = direction
    nx = normalize(cross(ny, HELPER))
    nz = normalize(cross(nx, ny))
    ny, nz = nz, ny
    return nx, ny, nz


def get_perpendicular(a_vec):
    """The slide's ``GetPerpendicular(a_vec)``: a unit vector ⟂ a_vec, by Gram–Schmidt on the best axis.

    ::

        if ((xProjection <= yProjection + 1e-5) && (xProjection <= zProjection + 1e-5))  axis = (1,0,0)
        else if ((yProjection < xProjection + 1e-5) && (yProjection <= zProjection + 1e-5)) axis = (0,1,0)
        else axis = (0,0,1)
        return normalize(cross(a_vec, axis));

    The chosen axis has the smallest |projection| on a_vec, so it is at least ~54.7° away from it
    and the cross product never degenerates.
    """
    x_projection, y_projection, z_projection = abs(a_vec[0]), abs(a_vec[1]), abs(a_vec[2])
    if x_projection <= y_projection + 1e-5 and x_projection <= z_projection + 1e-5:
        least_perpendicular = (1.0, 0.0, 0.0)
    elif y_projection < x_projection + 1e-5 and y_projection <= z_projection + 1e-5:
        least_perpendicular = (0.0, 1.0, 0.0)
    else:
        least_perpendicular = (0.0, 0.0, 1.0)
    return normalize(cross(a_vec, least_perpendicular))


def frame_gram_schmidt(n):
    """(s, t, n) with s = GetPerpendicular(n), t = n × s: right-handed and orthonormal for every n."""
    s = get_perpendicular(n)
    return s, cross(n, s), n


def frame_error(directions, method, dtype=np.float32):
    """How far a frame is from orthonormal, for each row of ``directions`` (N, 3), in ``dtype``.

    ``method`` is ``"fixed-helper"`` (:func:`frame_fixed_helper`) or ``"gram-schmidt"``
    (:func:`frame_gram_schmidt`). Computed with NumPy in ``dtype`` (float32 = the slide's
    ``float``) and returned as max(|nx·ny|, |nx·nz|, |ny·nz|, | |nx| − 1 |) per row (NaN where the
    frame is NaN).
    """
    d = np.asarray(directions, dtype)
    d = d / np.linalg.norm(d, axis=1, keepdims=True).astype(dtype)

    def nrm(v):
        with np.errstate(invalid="ignore", divide="ignore"):
            return v / np.linalg.norm(v, axis=1, keepdims=True).astype(dtype)

    if method == "fixed-helper":
        nx = nrm(np.cross(d, np.array(HELPER, dtype)))
        ny = nrm(np.cross(nx, d))
    elif method == "gram-schmidt":
        a = np.abs(d)
        eps = dtype(1e-5)
        ax = np.where(((a[:, 0] <= a[:, 1] + eps) & (a[:, 0] <= a[:, 2] + eps))[:, None], np.eye(3, dtype=dtype)[0],
                      np.where(((a[:, 1] < a[:, 0] + eps) & (a[:, 1] <= a[:, 2] + eps))[:, None],
                               np.eye(3, dtype=dtype)[1], np.eye(3, dtype=dtype)[2]))
        nx = nrm(np.cross(d, ax))
        ny = np.cross(d, nx)
    else:
        raise ValueError(f"frame_error: method must be 'fixed-helper' or 'gram-schmidt', got {method!r}")
    dots = np.abs(np.stack([np.sum(nx * ny, 1), np.sum(nx * d, 1), np.sum(ny * d, 1),
                            np.linalg.norm(nx, axis=1) - 1], axis=1))
    return dots.max(axis=1).astype(np.float64)
