"""Spawning secondary rays without self-intersection (Lecture §4, "Проблема точности").

A computed hit point p̃ lies a few ulps off the surface, on either side. A shadow or reflection
ray started at p̃ may therefore hit the very surface it leaves at t ≈ 0 — "shadow acne": about
half of the shading points report themselves in shadow. The textbook fix, starting the ray at
t = ε or at p̃ + ε·n for a fixed ε, only works at one scale: far from the origin the error of p̃
grows with |p̃| and exceeds ε (acne comes back), while in a small scene ε is larger than the
features and lets light leak through contacts (shadows detach, "peter panning").

:func:`offset_ray_origin` is Wächter & Binder's fix (Ray Tracing Gems, ch. 6): move p̃ along the
geometric normal, on the side the new ray leaves to, by a fixed number of *ulps of each
coordinate* — an offset that scales with the magnitude of p̃ exactly as its rounding error does —
and by a small absolute amount for coordinates near zero, where ulps vanish but the error does not.

raylab computes in float64, so the paper's float32 constants are carried over in ulps:
``int_scale`` stays 256 ulps (float64 ulps, relative 2⁻⁴⁴ ≈ 5.7e-14), the near-zero threshold
``origin`` stays 1/32, and ``float_scale`` (1/65536 in float32, i.e. 2⁷ float32 ulps at 1) is
scaled by 2⁻²⁹, the ratio of the two machine epsilons: 2⁻⁴⁵ ≈ 2.8e-14.

The lecture's acne experiment, which compares these spawning rules, is
:mod:`raylab.demos.acne`.

References
----------
.. [1] C. Wächter, N. Binder, "A Fast and Robust Method for Avoiding Self-Intersection",
       Ray Tracing Gems, ch. 6, 2019.
.. [2] M. Pharr, W. Jakob, G. Humphreys, PBRT 4th ed., §6.8.6 (robust spawned ray origins).
"""
import numpy as np

from raylab._jit import njit
from raylab.core.intrinsics import bits_f64, f64_bits

@njit(inline="always")
def _offset_axis(p, n):
    # [Wächter & Binder 2019, listing 6-1], float64 constants (see module docstring)
    of_i = int(256.0 * n)
    if p < 0.0:
        p_i = bits_f64(f64_bits(p) - of_i)
    else:
        p_i = bits_f64(f64_bits(p) + of_i)
    if abs(p) < 0.03125:
        return p + 2.0 ** -45 * n
    return p_i


@njit
def offset_point(p, n):
    """Wächter & Binder's offset of ``p`` along the unit normal ``n`` (towards +n).

    Each coordinate moves by int(256·n_k) ulps of p_k, away from or towards zero as the sign
    of n_k demands (integer arithmetic on the bit pattern), or, when |p_k| < 1/32, by the
    absolute amount 2⁻⁴⁵·n_k.
    """
    return (_offset_axis(p[0], n[0]), _offset_axis(p[1], n[1]), _offset_axis(p[2], n[2]))


@njit
def offset_ray_origin(p, ng, w):
    """Origin for a ray leaving the surface point ``p`` in direction ``w`` (Lecture §4).

    Parameters
    ----------
    p : 3-tuple
        Hit point as computed (:func:`raylab.geometry.primitives.surface_at`).
    ng : 3-tuple
        Unit geometric normal at ``p`` (either orientation).
    w : 3-tuple
        Direction of the new ray; the origin moves to the side of the surface ``w`` points into
        (reflection: the ng side; transmission: the other side).

    Returns
    -------
    3-tuple
        p moved by Wächter & Binder's integer-ulp offset along ±ng (RTG ch. 6): trace the new
        ray from it with tmin = 0. The surface it leaves can not be hit again, for hit points
        whose error is a few ulps of their coordinates (true for raylab's triangles, computed
        from barycentrics, and spheres, re-projected) at any distance from the origin.
    """
    if ng[0] * w[0] + ng[1] * w[1] + ng[2] * w[2] < 0.0:
        return offset_point(p, (-ng[0], -ng[1], -ng[2]))
    return offset_point(p, ng)


@njit
def offset_ray_origin_eps(p, ng, w, eps):
    """The naive fix: p + ε·(±ng) on the side of ``w`` with a fixed ε (for the lecture's comparison).

    Works only when ε exceeds the error of ``p`` (which grows with |p|) and stays below the
    smallest feature of the scene: at a single scale.
    """
    s = eps if ng[0] * w[0] + ng[1] * w[1] + ng[2] * w[2] >= 0.0 else -eps
    return (p[0] + s * ng[0], p[1] + s * ng[1], p[2] + s * ng[2])


@njit
def _offset_many(P, N, W, out):
    for i in range(P.shape[0]):
        q = offset_ray_origin((P[i, 0], P[i, 1], P[i, 2]), (N[i, 0], N[i, 1], N[i, 2]), (W[i, 0], W[i, 1], W[i, 2]))
        out[i, 0] = q[0]
        out[i, 1] = q[1]
        out[i, 2] = q[2]


def offset_origins(p, ng, w):
    """:func:`offset_ray_origin` for arrays: (N, 3) points, normals and directions -> (N, 3) origins."""
    P, N, W = np.broadcast_arrays(*(np.asarray(a, np.float64) for a in (p, ng, w)))
    if P.ndim != 2 or P.shape[1] != 3:
        raise ValueError(f"offset_origins: inputs must broadcast to (N, 3), got {P.shape}")
    out = np.empty(P.shape)
    _offset_many(np.ascontiguousarray(P), np.ascontiguousarray(N), np.ascontiguousarray(W), out)
    return out


_MOVED_TO_DEMOS = ("SPAWN_NONE", "SPAWN_EPSILON", "SPAWN_ROBUST", "SPAWN_MODES", "AcneScene", "acne_scene",
                   "shade_point_light", "true_visibility", "acne_fraction")


def __getattr__(name):
    # the acne experiment moved to raylab.demos.acne; its old import path still works (PEP 562,
    # imported on first use: the demo imports this module)
    if name in _MOVED_TO_DEMOS:
        from raylab.demos import acne
        return getattr(acne, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@njit
def segment_tmax(o, x, n, w, dist, eps_rel):
    """Where a visibility ray from ``o`` along unit ``w`` towards the surface point ``x`` (unit
    normal ``n``, either orientation, ``dist`` from the ray's start point) must stop so that it
    cannot hit the surface of ``x`` itself (Lecture §4).

    The earlier of dist·(1 − eps_rel) — the usual relative shortening — and the ray's crossing of
    the plane of ``x`` moved towards the ray by :func:`offset_point` (256 ulps of each coordinate,
    the rule the ray's origin was offset by), measured from ``o``. Far from the world origin the
    relative rule alone ends the ray inside the rounding error of ``x`` (a Cornell box scaled by
    1e-5 and moved 1e5 away rendered 16 % too dark); at ordinary scales the plane is further than
    dist·(1 − eps_rel) and nothing changes.
    """
    t = dist * (1.0 - eps_rel)
    c = n[0] * w[0] + n[1] * w[1] + n[2] * w[2]
    if c > 0.0:
        n = (-n[0], -n[1], -n[2])          # the side the ray comes from
        c = -c
    if not c < 0.0:
        return t
    q = offset_point(x, n)
    t_plane = ((q[0] - o[0]) * n[0] + (q[1] - o[1]) * n[1] + (q[2] - o[2]) * n[2]) / c
    return min(t, t_plane)
