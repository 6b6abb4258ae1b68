"""Lecture §2, "Пересечение лучей и примитивов": the two ray–triangle tests of the slides.

Fast counterparts: :func:`raylab.geometry.triangle.intersect_triangle_mt` (Möller–Trumbore) and
:func:`raylab.geometry.triangle.intersect_triangle_bw` (Baldwin–Weber's unit test, whose matrix
raylab builds from the triangle's largest normal component instead of the slide's N − C column;
both map the triangle to the same unit triangle, so they give the same t, u, v up to rounding).
"""
import numpy as np

from raylab.literal.vec import cross, dot, normalize, sub


def moller_trumbore(p, d, v0, v1, v2):
    """The slide's Möller–Trumbore formula: ``(hit, t, u, v)`` for the ray p + t·d.

    ::

        E1 = v1 − v0,  E2 = v2 − v0,  T = p − v0,  P = cross(D, E2),  Q = cross(T, E1)
        [t, u, v] = [dot(Q, E2), dot(P, T), dot(Q, D)] / dot(P, E1)

    The hit point is (1 − u − v)·v0 + u·v1 + v·v2; the ray hits when u ≥ 0, v ≥ 0, u + v ≤ 1 and
    t > 0. On the slide's previous page the same equation is written with the vertices in another
    order, z(u, v) = (1 − u − v)·v1 + u·v2 + v·v0: only the names of u, v change.
    """
    E1, E2, T = sub(v1, v0), sub(v2, v0), sub(p, v0)
    P, Q = cross(d, E2), cross(T, E1)
    det = dot(P, E1)
    if det == 0.0:                       # ray parallel to the triangle's plane
        return False, np.inf, 0.0, 0.0
    t, u, v = dot(Q, E2) / det, dot(P, T) / det, dot(Q, d) / det
    hit = u >= 0.0 and v >= 0.0 and u + v <= 1.0 and t > 0.0
    return hit, (t if hit else np.inf), u, v


def unit_triangle_inverse(A, B, C):
    """The slide's T_Δ⁻¹: the affine map taking the unit triangle to ABC, as (M, C).

    ::

        T_Δ⁻¹(X) = [A − C | B − C | N − C] · X + C,
        T_Δ⁻¹(1,0,0) = A,  T_Δ⁻¹(0,1,0) = B,  T_Δ⁻¹(0,0,0) = C,  T_Δ⁻¹(0,0,1) = N

    with N = C + normalize((A − C) × (B − C)): a point off the triangle's plane, one unit along
    its normal. Any N off the plane would do: t does not change under an affine map.
    """
    A, B, C = (np.asarray(x, np.float64) for x in (A, B, C))
    N = C + np.asarray(normalize(tuple(np.cross(A - C, B - C))))
    M = np.column_stack([A - C, B - C, N - C])
    return M, C


def unit_triangle_matrix(A, B, C):
    """T_Δ = (T_Δ⁻¹)⁻¹ as a 3×4 matrix m: T_Δ(X) = m[:, :3]·X + m[:, 3]. Precomputed once per triangle."""
    M, C = unit_triangle_inverse(A, B, C)
    Minv = np.linalg.inv(M)
    return np.column_stack([Minv, -Minv @ C])


def unit_test(m, ray_origin, ray_direction):
    """The slide's "unit test" with the matrix of :func:`unit_triangle_matrix`: ``(hit, t, u, v)``.

    ::

        float3 o = mul3x4(m, ray_origin);  float3 d = mul3x3(m, ray_direction);
        float t = -o.z/d.z;  float u = o.x + t*d.x;  float v = o.y + t*d.y;

    In the unit frame the triangle is (1,0,0), (0,1,0), (0,0,0) in the plane z = 0, so the ray
    meets the plane at t = −o.z/d.z, and (u, v) are the weights of A and B (1 − u − v of C).
    """
    o = m[:, :3] @ np.asarray(ray_origin, np.float64) + m[:, 3]
    d = m[:, :3] @ np.asarray(ray_direction, np.float64)
    if d[2] == 0.0:
        return False, np.inf, 0.0, 0.0
    t = -o[2] / d[2]
    u = o[0] + t * d[0]
    v = o[1] + t * d[1]
    hit = bool(u >= 0.0 and v >= 0.0 and u + v <= 1.0 and t > 0.0)
    return hit, (float(t) if hit else np.inf), float(u), float(v)
