"""Ray–triangle intersection: Möller–Trumbore, the lecture's "unit triangle" transform, watertight.

Lecture §2 ("Пересечение лучей и примитивов") gives two tests, and a third is here for
robustness. All three return ``(hit, t, b1, b2)``: the ray parameter and the barycentric
weights of p1 and p2 (the hit point is (1 − b1 − b2)·p0 + b1·p1 + b2·p2 = o + t·d). Edges and
vertices count as inside (b ≥ 0, b1 + b2 ≤ 1), t must lie in [tmin, tmax], and a ray parallel
to the triangle's plane (including one lying in it) misses.

:func:`intersect_triangle_mt` — Möller & Trumbore 1997, the lecture's formula
    [t, b1, b2] = 1/dot(P, E1) · [dot(Q, E2), dot(P, T), dot(Q, D)] with E1 = p1 − p0,
    E2 = p2 − p0, T = o − p0, P = cross(D, E2), Q = cross(T, E1). Needs only the vertex p0 and
    the two edges, which the scene stores (``SceneArrays.tri_p0/e1/e2``); the BVH's inner loop.
    Failure modes: (1) the determinant dot(P, E1) = −dot(D, n) → 0 for rays nearly parallel to
    the plane: the relative error of t grows like ε·κ with κ = |D||E1||E2|/|det|
    (:func:`triangle_condition`; ~1e-2 at cos = 1e-12 to the plane); (2) the edge tests are
    made on rounded quantities, so a ray through an edge shared by two triangles can miss both
    (a "leak": ~9 % of rays aimed exactly at shared edges) or hit both; (3) T = o − p0 cancels
    when the ray starts far away relative to the triangle's size, which costs digits of b1, b2
    (~1e-8 at 1e6 sizes away) but not of t.

:func:`intersect_triangle_bw` — the lecture's "unit test" (Baldwin & Weber 2016): a per-triangle
    affine map M takes the triangle to the unit triangle (p1 → (1,0,0), p2 → (0,1,0), p0 → 0,
    and a free point off the plane to (0,0,1)); then t = −o'z/d'z, b1 = o'x + t·d'x,
    b2 = o'y + t·d'y with o' = M·o, d' = M·d. Baldwin & Weber pick the free vector as the
    coordinate axis of the normal's largest component, which makes M a closed form and its
    third row the plane equation scaled to that axis. Failure modes: (1) the precompute costs
    a division and ~40 flops per triangle and the matrix takes 12 float64 = 96 bytes per triangle
    (vs 72 for p0/e1/e2, which the scene keeps anyway for shading and sampling), and it must be
    recomputed whenever the geometry moves; (2) M's offsets are |p0|/ℓ times larger than its
    entries (ℓ the edge length), so for triangles far from the world origin o' = M·o cancels:
    unit triangles at 1e5 from the origin get t errors ~1e-8 relative and barycentric errors
    ~1e-5, where MT and the watertight test stay at ~1e-12; (3) like MT it is not watertight
    (~11 % leaks at shared edges), and d'z → 0 for near-parallel rays (same ε·κ growth);
    (4) degenerate (zero-area) triangles get an all-NaN matrix and never hit.

:func:`intersect_triangle_watertight` — Woop, Benthin & Wald 2013: shear/permute space so the
    ray is the +z axis, then 2D edge functions U, V, W of the transformed vertices. The edge
    function of an edge depends only on its two vertices and the ray, and is computed with the
    same operations (up to sign) by both triangles sharing it, so a ray through the edge can not
    slip between them: no leaks inside closed meshes, and a ray hits both neighbours only when
    exactly on their edge. When an edge function rounds to exactly 0 it is recomputed exactly
    (Dekker's two-product), the float64 analogue of the paper's double-precision fallback.
    Costs about 1.5–2× MT per test; t and the barycentrics have MT-like accuracy (ε·κ). It is
    watertight, not exact: rays aimed at a vertex are accepted by more triangles around it than
    the exact answer would be.

:func:`intersect_triangle_exact` is the exact rational reference (Python integers);
:func:`ray_cases` and :func:`shared_edge_rays` generate the adversarial rays with which the tests
and ``lectures/02_triangle_intersection.py`` measure the three (numbers above are from there).

References
----------
.. [1] T. Möller, B. Trumbore, "Fast, Minimum Storage Ray/Triangle Intersection", JGT 2(1), 1997.
.. [2] D. Baldwin, M. Weber, "Fast Ray-Triangle Intersections by Coordinate Transformation",
   JCGT 5(3), 2016.
.. [3] S. Woop, C. Benthin, I. Wald, "Watertight Ray/Triangle Intersection", JCGT 2(1), 2013.
"""
import math
from fractions import Fraction
from typing import NamedTuple

import numpy as np

from raylab._jit import njit

INF = math.inf


# ---- Möller–Trumbore ------------------------------------------------------------------------------

@njit(inline="always")
def intersect_triangle_mt(o, d, p0, e1, e2, tmin, tmax):
    """Möller–Trumbore ray–triangle test, the lecture's formula (§2).

    Parameters
    ----------
    o, d : 3-tuples
        Ray origin and direction (any length; t is in units of |d|).
    p0, e1, e2 : 3-tuples
        First vertex and the edges e1 = p1 − p0, e2 = p2 − p0.
    tmin, tmax : float
        Accepted range of t (inclusive); tmax may be inf.

    Returns
    -------
    hit : bool
    t, b1, b2 : float
        Ray parameter and barycentric weights of p1, p2 (inf, 0, 0 on a miss).

    Notes
    -----
    [t, b1, b2] = [dot(Q, E2), dot(P, T), dot(Q, D)] / dot(P, E1), P = cross(D, E2),
    T = o − p0, Q = cross(T, E1) (Möller & Trumbore 1997). The tests are made on the scaled
    quantities (0 ≤ dot(P,T) ≤ det, ...) after making det positive, so a miss costs no
    division and a hit one reciprocal; every comparison is written so that NaN fails it.
    """
    # P = D x E2, det = P . E1
    px = d[1] * e2[2] - d[2] * e2[1]
    py = d[2] * e2[0] - d[0] * e2[2]
    pz = d[0] * e2[1] - d[1] * e2[0]
    det = px * e1[0] + py * e1[1] + pz * e1[2]
    # T = o - p0
    tx = o[0] - p0[0]
    ty = o[1] - p0[1]
    tz = o[2] - p0[2]
    u = px * tx + py * ty + pz * tz  # det * b1
    if det < 0.0:
        det = -det
        u = -u
        sgn = -1.0
    else:
        sgn = 1.0
    if not (det > 0.0 and u >= 0.0 and u <= det):
        return False, INF, 0.0, 0.0
    # Q = T x E1
    qx = ty * e1[2] - tz * e1[1]
    qy = tz * e1[0] - tx * e1[2]
    qz = tx * e1[1] - ty * e1[0]
    v = (qx * d[0] + qy * d[1] + qz * d[2]) * sgn  # det * b2
    if not (v >= 0.0 and u + v <= det):
        return False, INF, 0.0, 0.0
    tt = (qx * e2[0] + qy * e2[1] + qz * e2[2]) * sgn  # det * t
    if not (tt >= tmin * det and tt <= tmax * det):
        return False, INF, 0.0, 0.0
    inv = 1.0 / det
    return True, tt * inv, u * inv, v * inv


# ---- Baldwin–Weber: the lecture's "unit triangle" transform -----------------------------------------

@njit(inline="always")
def bw_matrix(p0, p1, p2):
    """Baldwin–Weber precompute for one triangle as a 12-tuple (row-major 3×4 matrix M).

    M maps world space to the triangle's unit-triangle frame: M·p1 = (1,0,0), M·p2 = (0,1,0),
    M·p0 = 0, and M·(p0 + a_k) = (0,0,1) for the free vector a_k, the coordinate axis of the
    largest component of n = cross(p1 − p0, p2 − p0). It is the inverse of the lecture's
    T_Δ⁻¹(X) = [A − C, B − C, N − C]·X + C with A = p1, B = p2, C = p0, N = C + a_k:
    rows cross(e2, a_k)/n_k, cross(a_k, e1)/n_k, n/n_k and offsets −row·p0 (the first two
    written as (p2 × p0)_k/n_k and −(p1 × p0)_k/n_k as in the paper). Degenerate triangles
    (n = 0 or non-finite) give all-NaN, which never hits.
    """
    e1x = p1[0] - p0[0]
    e1y = p1[1] - p0[1]
    e1z = p1[2] - p0[2]
    e2x = p2[0] - p0[0]
    e2y = p2[1] - p0[1]
    e2z = p2[2] - p0[2]
    nx = e1y * e2z - e1z * e2y
    ny = e1z * e2x - e1x * e2z
    nz = e1x * e2y - e1y * e2x
    ax = abs(nx)
    ay = abs(ny)
    az = abs(nz)
    if not (ax + ay + az > 0.0 and math.isfinite(ax + ay + az) and math.isfinite(p0[0] + p0[1] + p0[2])):
        nan = math.nan
        return (nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan)
    if ax > ay and ax > az:
        r = 1.0 / nx
        x1 = p1[1] * p0[2] - p1[2] * p0[1]
        x2 = p2[1] * p0[2] - p2[2] * p0[1]
        return (0.0, e2z * r, -e2y * r, x2 * r,
                0.0, -e1z * r, e1y * r, -x1 * r,
                1.0, ny * r, nz * r, -(nx * p0[0] + ny * p0[1] + nz * p0[2]) * r)
    if ay > az:
        r = 1.0 / ny
        x1 = p1[2] * p0[0] - p1[0] * p0[2]
        x2 = p2[2] * p0[0] - p2[0] * p0[2]
        return (-e2z * r, 0.0, e2x * r, x2 * r,
                e1z * r, 0.0, -e1x * r, -x1 * r,
                nx * r, 1.0, nz * r, -(nx * p0[0] + ny * p0[1] + nz * p0[2]) * r)
    r = 1.0 / nz
    x1 = p1[0] * p0[1] - p1[1] * p0[0]
    x2 = p2[0] * p0[1] - p2[1] * p0[0]
    return (e2y * r, -e2x * r, 0.0, x2 * r,
            -e1y * r, e1x * r, 0.0, -x1 * r,
            nx * r, ny * r, 1.0, -(nx * p0[0] + ny * p0[1] + nz * p0[2]) * r)


@njit
def _bw_precompute_many(tris, out):
    for i in range(tris.shape[0]):
        m = bw_matrix((tris[i, 0, 0], tris[i, 0, 1], tris[i, 0, 2]),
                      (tris[i, 1, 0], tris[i, 1, 1], tris[i, 1, 2]),
                      (tris[i, 2, 0], tris[i, 2, 1], tris[i, 2, 2]))
        for k in range(12):
            out[i, k] = m[k]


def _as_tris(tris, name="tris"):
    a = np.ascontiguousarray(tris, dtype=np.float64)
    if a.ndim != 3 or a.shape[1:] != (3, 3):
        raise ValueError(f"{name} must have shape (T, 3, 3) (T triangles × 3 vertices × xyz), got {a.shape}")
    return a


def bw_precompute(p0, p1, p2):
    """Baldwin–Weber matrix of one triangle as a float64 array of 12 (see :func:`bw_matrix`)."""
    t = np.stack([np.asarray(p, np.float64) for p in (p0, p1, p2)])
    if t.shape != (3, 3):
        raise ValueError(f"bw_precompute: p0, p1, p2 must each be 3 numbers, got shape {t.shape}")
    out = np.empty((1, 12))
    _bw_precompute_many(t[None], out)
    return out[0]


def bw_precompute_many(tris):
    """Baldwin–Weber matrices of T triangles: (T, 3, 3) vertices → (T, 12) float64."""
    a = _as_tris(tris)
    out = np.empty((a.shape[0], 12))
    _bw_precompute_many(a, out)
    return out


@njit(inline="always")
def intersect_triangle_bw(o, d, m, tmin, tmax):
    """The lecture's "unit test" (Baldwin & Weber 2016) with a precomputed matrix ``m``.

    ``m`` is the 12-element row-major 3×4 matrix of :func:`bw_matrix` / :func:`bw_precompute`
    (a tuple or a 1-D array). Returns ``(hit, t, b1, b2)`` as :func:`intersect_triangle_mt`.

    Notes
    -----
    The lecture's code: o' = M·(o, 1), d' = M·d, t = −o'z/d'z, u = o'x + t·d'x,
    v = o'y + t·d'y; hit if t ∈ [tmin, tmax], u, v ≥ 0, u + v ≤ 1. The z row comes first so
    that a ray whose plane hit is out of range pays for 6 multiply-adds and one division only.
    """
    oz = m[8] * o[0] + m[9] * o[1] + m[10] * o[2] + m[11]
    dz = m[8] * d[0] + m[9] * d[1] + m[10] * d[2]
    if dz == 0.0:
        return False, INF, 0.0, 0.0
    t = -oz / dz
    if not (t >= tmin and t <= tmax):
        return False, INF, 0.0, 0.0
    ox = m[0] * o[0] + m[1] * o[1] + m[2] * o[2] + m[3]
    dx = m[0] * d[0] + m[1] * d[1] + m[2] * d[2]
    u = ox + t * dx
    if not (u >= 0.0 and u <= 1.0):
        return False, INF, 0.0, 0.0
    oy = m[4] * o[0] + m[5] * o[1] + m[6] * o[2] + m[7]
    dy = m[4] * d[0] + m[5] * d[1] + m[6] * d[2]
    v = oy + t * dy
    if not (v >= 0.0 and u + v <= 1.0):
        return False, INF, 0.0, 0.0
    return True, t, u, v


# ---- watertight (Woop, Benthin, Wald 2013) ---------------------------------------------------------

@njit(inline="always")
def _two_product_err(a, b):
    """Rounding error of a·b (a·b = fl(a·b) + err exactly), Dekker/Veltkamp, no FMA needed."""
    p = a * b
    c = 134217729.0 * a  # 2^27 + 1
    ah = c - (c - a)
    al = a - ah
    c = 134217729.0 * b
    bh = c - (c - b)
    bl = b - bh
    return ((ah * bh - p) + ah * bl + al * bh) + al * bl


@njit(inline="always")
def _edge_function(ax, ay, bx, by):
    """ax·by − ay·bx, with an exact sign when the rounded value is 0."""
    r = ax * by - ay * bx
    if r == 0.0:
        # fl(p) == fl(q): the exact difference is the difference of the rounding errors
        r = _two_product_err(ax, by) - _two_product_err(ay, bx)
    return r


@njit(inline="always")
def intersect_triangle_watertight(o, d, p0, p1, p2, tmin, tmax):
    """Watertight ray–triangle test (Woop, Benthin & Wald 2013), two-sided.

    Returns ``(hit, t, b1, b2)`` as :func:`intersect_triangle_mt`. Rays through an edge shared by
    two triangles hit at least one of them (and both only when exactly on the edge).

    Notes
    -----
    k_z = argmax |d|, k_x, k_y the next two axes (swapped if d[k_z] < 0 to keep the winding);
    shear S = (d_kx/d_kz, d_ky/d_kz, 1/d_kz); for each vertex p: a = p − o,
    (a_kx − S_x a_kz, a_ky − S_y a_kz, S_z a_kz). Edge functions U = C_x B_y − C_y B_x,
    V = A_x C_y − A_y C_x, W = B_x A_y − B_y A_x (A = p0, B = p1, C = p2); miss if they have
    mixed signs; det = U + V + W; t = (U A_z + V B_z + W C_z)/det; b1 = V/det, b2 = W/det.
    """
    adx = abs(d[0])
    ady = abs(d[1])
    adz = abs(d[2])
    if adx > ady and adx > adz:
        kz = 0
    elif ady > adz:
        kz = 1
    else:
        kz = 2
    kx = kz + 1
    if kx == 3:
        kx = 0
    ky = kx + 1
    if ky == 3:
        ky = 0
    dz = d[kz]
    if dz < 0.0:
        kx, ky = ky, kx
    if not dz != 0.0:  # zero or NaN direction
        return False, INF, 0.0, 0.0
    sx = d[kx] / dz
    sy = d[ky] / dz
    sz = 1.0 / dz
    a_x = p0[kx] - o[kx]
    a_y = p0[ky] - o[ky]
    a_z = p0[kz] - o[kz]
    b_x = p1[kx] - o[kx]
    b_y = p1[ky] - o[ky]
    b_z = p1[kz] - o[kz]
    c_x = p2[kx] - o[kx]
    c_y = p2[ky] - o[ky]
    c_z = p2[kz] - o[kz]
    ax = a_x - sx * a_z
    ay = a_y - sy * a_z
    bx = b_x - sx * b_z
    by = b_y - sy * b_z
    cx = c_x - sx * c_z
    cy = c_y - sy * c_z
    u = _edge_function(cx, cy, bx, by)
    v = _edge_function(ax, ay, cx, cy)
    w = _edge_function(bx, by, ax, ay)
    if (u < 0.0 or v < 0.0 or w < 0.0) and (u > 0.0 or v > 0.0 or w > 0.0):
        return False, INF, 0.0, 0.0
    det = u + v + w
    if not det != 0.0:  # ray in the triangle's plane (or NaN)
        return False, INF, 0.0, 0.0
    tt = u * (sz * a_z) + v * (sz * b_z) + w * (sz * c_z)
    if det < 0.0:
        adet = -det
        att = -tt
    else:
        adet = det
        att = tt
    if not (att >= tmin * adet and att <= tmax * adet):
        return False, INF, 0.0, 0.0
    inv = 1.0 / det
    return True, tt * inv, v * inv, w * inv


# ---- batch entry points (tests, lecture scripts, brute-force tracing) ------------------------------

class TriangleSoup(NamedTuple):
    """T triangles with everything the three tests need: vertices, MT edges, BW matrices."""
    p0: np.ndarray   # (T, 3)
    p1: np.ndarray   # (T, 3)
    p2: np.ndarray   # (T, 3)
    e1: np.ndarray   # (T, 3) p1 - p0
    e2: np.ndarray   # (T, 3) p2 - p0
    bw: np.ndarray   # (T, 12) Baldwin-Weber matrices


def make_triangle_soup(tris):
    """A :class:`TriangleSoup` from (T, 3, 3) vertices (precomputes edges and BW matrices)."""
    a = _as_tris(tris)
    p0 = np.ascontiguousarray(a[:, 0])
    p1 = np.ascontiguousarray(a[:, 1])
    p2 = np.ascontiguousarray(a[:, 2])
    return TriangleSoup(p0, p1, p2, p1 - p0, p2 - p0, bw_precompute_many(a))


METHODS = ("mt", "bw", "watertight")
_METHOD_CODE = {"mt": 0, "bw": 1, "watertight": 2}


@njit
def _t3(a, i):
    return (a[i, 0], a[i, 1], a[i, 2])


@njit
def _pairs_kernel(method, O, D, P0, P1, P2, E1, E2, M, tmin, tmax, hit, t, b1, b2):
    for i in range(O.shape[0]):
        o = _t3(O, i)
        d = _t3(D, i)
        if method == 0:
            h, ti, u, v = intersect_triangle_mt(o, d, _t3(P0, i), _t3(E1, i), _t3(E2, i), tmin, tmax)
        elif method == 1:
            h, ti, u, v = intersect_triangle_bw(o, d, M[i], tmin, tmax)
        else:
            h, ti, u, v = intersect_triangle_watertight(o, d, _t3(P0, i), _t3(P1, i), _t3(P2, i), tmin, tmax)
        hit[i] = h
        t[i] = ti
        b1[i] = u
        b2[i] = v


def _rays(o, d):
    o = np.asarray(o, np.float64)
    d = np.asarray(d, np.float64)
    if o.shape[-1:] != (3,) or d.shape[-1:] != (3,):
        raise ValueError(f"ray origins and directions must have a last axis of 3, got {o.shape} and {d.shape}")
    return o, d


def _method_code(method):
    if method not in _METHOD_CODE:
        raise ValueError(f"unknown triangle test {method!r}; expected one of {', '.join(METHODS)}")
    return _METHOD_CODE[method]


def intersect_pairs(method, o, d, p0, p1, p2, tmin=0.0, tmax=INF):
    """Ray i against triangle i for arrays of rays and triangles (all broadcast to (N, 3)).

    ``method`` is "mt", "bw" or "watertight". MT gets the rounded edges p1 − p0, p2 − p0 and BW
    its precomputed matrix, as a renderer would store them. Returns ``(hit, t, b1, b2)`` arrays
    of shape (N,).
    """
    code = _method_code(method)
    o, d = _rays(o, d)
    arrs = np.broadcast_arrays(o, d, *(np.asarray(p, np.float64) for p in (p0, p1, p2)))
    if arrs[0].ndim != 2 or arrs[0].shape[1] != 3:
        raise ValueError(f"intersect_pairs: inputs must broadcast to (N, 3), got {arrs[0].shape}")
    O, D, P0, P1, P2 = (np.ascontiguousarray(a) for a in arrs)
    n = O.shape[0]
    if code == 1:
        M = bw_precompute_many(np.stack([P0, P1, P2], axis=1))
    else:
        M = np.empty((n, 12))
    hit = np.empty(n, np.bool_)
    t = np.empty(n)
    b1 = np.empty(n)
    b2 = np.empty(n)
    _pairs_kernel(code, O, D, P0, P1, P2, P1 - P0, P2 - P0, M, float(tmin), float(tmax), hit, t, b1, b2)
    return hit, t, b1, b2


@njit
def _closest_mt(O, D, P0, E1, E2, tmin, tmax, prim, t, b1, b2):
    for i in range(O.shape[0]):
        o = (O[i, 0], O[i, 1], O[i, 2])
        d = (D[i, 0], D[i, 1], D[i, 2])
        best = tmax
        bp = -1
        bu = 0.0
        bv = 0.0
        for j in range(P0.shape[0]):
            h, tj, u, v = intersect_triangle_mt(o, d, (P0[j, 0], P0[j, 1], P0[j, 2]),
                                                (E1[j, 0], E1[j, 1], E1[j, 2]),
                                                (E2[j, 0], E2[j, 1], E2[j, 2]), tmin, best)
            if h:
                best = tj
                bp = j
                bu = u
                bv = v
        prim[i] = bp
        t[i] = best if bp >= 0 else INF
        b1[i] = bu
        b2[i] = bv


@njit
def _closest_bw(O, D, M, tmin, tmax, prim, t, b1, b2):
    for i in range(O.shape[0]):
        o = (O[i, 0], O[i, 1], O[i, 2])
        d = (D[i, 0], D[i, 1], D[i, 2])
        best = tmax
        bp = -1
        bu = 0.0
        bv = 0.0
        for j in range(M.shape[0]):
            h, tj, u, v = intersect_triangle_bw(o, d, M[j], tmin, best)
            if h:
                best = tj
                bp = j
                bu = u
                bv = v
        prim[i] = bp
        t[i] = best if bp >= 0 else INF
        b1[i] = bu
        b2[i] = bv


@njit
def _closest_watertight(O, D, P0, P1, P2, tmin, tmax, prim, t, b1, b2):
    for i in range(O.shape[0]):
        o = (O[i, 0], O[i, 1], O[i, 2])
        d = (D[i, 0], D[i, 1], D[i, 2])
        best = tmax
        bp = -1
        bu = 0.0
        bv = 0.0
        for j in range(P0.shape[0]):
            h, tj, u, v = intersect_triangle_watertight(o, d, (P0[j, 0], P0[j, 1], P0[j, 2]),
                                                        (P1[j, 0], P1[j, 1], P1[j, 2]),
                                                        (P2[j, 0], P2[j, 1], P2[j, 2]), tmin, best)
            if h:
                best = tj
                bp = j
                bu = u
                bv = v
        prim[i] = bp
        t[i] = best if bp >= 0 else INF
        b1[i] = bu
        b2[i] = bv


def closest_hits(soup, o, d, method="mt", tmin=0.0, tmax=INF):
    """Brute force: every ray against every triangle of ``soup``, keeping the closest hit.

    Returns ``(prim, t, b1, b2)`` arrays of shape (N,), ``prim = -1`` and ``t = inf`` on a miss.
    O(N·T): for small scenes in lecture scripts and for measuring the tests' throughput (the
    renderer uses the BVH).
    """
    code = _method_code(method)
    if not isinstance(soup, TriangleSoup):
        soup = make_triangle_soup(soup)
    o, d = _rays(o, d)
    O = np.ascontiguousarray(o.reshape(-1, 3))
    D = np.ascontiguousarray(d.reshape(-1, 3))
    if O.shape != D.shape:
        raise ValueError(f"closest_hits: {O.shape[0]} origins but {D.shape[0]} directions")
    n = O.shape[0]
    prim = np.empty(n, np.int64)
    t = np.empty(n)
    b1 = np.empty(n)
    b2 = np.empty(n)
    if code == 0:
        _closest_mt(O, D, soup.p0, soup.e1, soup.e2, float(tmin), float(tmax), prim, t, b1, b2)
    elif code == 1:
        _closest_bw(O, D, soup.bw, float(tmin), float(tmax), prim, t, b1, b2)
    else:
        _closest_watertight(O, D, soup.p0, soup.p1, soup.p2, float(tmin), float(tmax), prim, t, b1, b2)
    return prim, t, b1, b2


# ---- adversarial test rays (shared by the tests and lectures/02_triangle_intersection.py) -----------

RAY_CASES = ("random", "tiny", "huge", "edges", "vertices", "grazing-1e-4", "grazing-1e-8", "grazing-1e-12",
             "far-origin", "far-triangles")


def ray_cases(kind, n=1000, seed=0):
    """``n`` rays and triangles of one adversarial kind: ``(o, d, tris)``, shapes (n,3), (n,3), (n,3,3).

    Triangles have N(0, 1) vertices unless stated. Kinds:

    * "random": rays from ~3 units away through points with barycentrics uniform in
      [−0.2, 1.2]² (about a quarter hit);
    * "tiny" / "huge": the same at scale 1e-6 / 1e6 (triangles and distances scaled);
    * "edges" / "vertices": aimed at points of an edge / at a vertex (rounded, so the exact
      answer is a coin flip decided ~1e-16 from the boundary);
    * "grazing-1e-k": through interior points at angle ~1e-k to the plane (cos to the plane
      1e-k), the near-parallel case;
    * "far-origin": as "random" but starting 1e6 away (unit direction);
    * "far-triangles": as "random" with every triangle translated by (1e5, 1e5, 1e5).
    """
    rng = np.random.default_rng(seed)
    tris = rng.normal(size=(n, 3, 3))

    def through(tris, bary, spread):
        p0, p1, p2 = tris[:, 0], tris[:, 1], tris[:, 2]
        pt = p0 + bary[:, :1] * (p1 - p0) + bary[:, 1:] * (p2 - p0)
        o = pt + rng.normal(size=pt.shape) * spread
        return o, pt - o

    if kind == "random":
        o, d = through(tris, rng.uniform(-0.2, 1.2, (n, 2)), 3.0)
    elif kind in ("tiny", "huge"):
        s = 1e-6 if kind == "tiny" else 1e6
        tris = tris * s + rng.normal(size=(n, 1, 3)) * 3 * s
        o, d = through(tris, rng.uniform(-0.2, 1.2, (n, 2)), 3.0 * s)
    elif kind in ("edges", "vertices"):
        k = rng.integers(0, 3, n)
        a = tris[np.arange(n), k]
        if kind == "edges":
            b = tris[np.arange(n), (k + 1) % 3]
            a = a + rng.uniform(0, 1, (n, 1)) * (b - a)
        o = a + rng.normal(size=a.shape) * 3
        d = a - o
    elif kind.startswith("grazing-"):
        cos = float(kind.split("-", 1)[1])
        nrm = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        pt = np.einsum("nk,nkj->nj", rng.dirichlet([4, 4, 4], n), tris)
        w = rng.normal(size=(n, 3))
        w -= (w * nrm).sum(1, keepdims=True) * nrm
        w /= np.linalg.norm(w, axis=1, keepdims=True)
        d = w + cos * nrm
        o = pt - 2 * d
    elif kind == "far-origin":
        o, d = through(tris, rng.uniform(-0.2, 1.2, (n, 2)), 1.0)
        u = d / np.linalg.norm(d, axis=1, keepdims=True)
        o, d = o + d - 1e6 * u, u
    elif kind == "far-triangles":
        tris = tris + 1e5
        o, d = through(tris, rng.uniform(-0.2, 1.2, (n, 2)), 3.0)
    else:
        raise ValueError(f"unknown ray case {kind!r}; expected one of {', '.join(RAY_CASES)}")
    return o, d, tris


def shared_edge_rays(n=1000, seed=0):
    """Rays aimed at (rounded) points of an edge shared by two triangles: ``(o, d, tris_a, tris_b)``.

    Triangle a = (p, q, r) and b = (q, p, s) share the edge pq (walked in opposite directions, as
    in a consistently oriented mesh). Only rays whose origin sees r and s on opposite sides of
    the edge are kept (no silhouette edges, as inside a closed mesh), so in exact arithmetic
    every ray crosses a ∪ b; a float test that misses both has a leak. Returns fewer than ``n``
    rays (about 40 % survive the filter).
    """
    rng = np.random.default_rng(seed)
    a, b, c, e = (rng.normal(size=(n, 3)) for _ in range(4))
    pt = a + rng.uniform(0, 1, (n, 1)) * (b - a)
    o = pt + rng.normal(size=(n, 3)) * 3
    plane = np.cross(a - o, b - o)
    pn = np.linalg.norm(plane, axis=1)
    sc = np.einsum("ij,ij->i", plane, c - o) / (pn * np.linalg.norm(c - o, axis=1))
    se = np.einsum("ij,ij->i", plane, e - o) / (pn * np.linalg.norm(e - o, axis=1))
    keep = sc * se < -1e-6
    o, pt, a, b, c, e = (x[keep] for x in (o, pt, a, b, c, e))
    return o, pt - o, np.stack([a, b, c], 1), np.stack([b, a, e], 1)


# ---- exact rational reference ----------------------------------------------------------------------

def _dyadic_ints(values):
    """Scale floats to integers by one common power of two (exact: every float is dyadic)."""
    ratios = [float(v).as_integer_ratio() for v in values]
    shift = max(den.bit_length() - 1 for _, den in ratios)
    return [num << (shift - (den.bit_length() - 1)) for num, den in ratios]


class ExactHit(NamedTuple):
    """Exact answer for one ray and triangle: Fractions (None when the ray is parallel)."""
    hit: bool
    t: object
    b1: object
    b2: object
    parallel: bool


def intersect_triangle_exact(o, d, p0, p1, p2, tmin=0.0, tmax=INF):
    """Exact ray–triangle intersection of float64 inputs, in rational arithmetic.

    Every float64 is a dyadic rational, so after scaling all 15 coordinates by one power of two
    they are Python integers and Cramer's rule is exact: det = dot(cross(d, e2), e1),
    t = dot(cross(T, e1), e2)/det, b1 = dot(cross(d, e2), T)/det, b2 = dot(cross(T, e1), d)/det
    with the exact e1 = p1 − p0, e2 = p2 − p0, T = o − p0. Edges and vertices are inside; a ray
    parallel to the plane (det = 0, including rays in the plane) is a miss, as in the float
    tests. Returns :class:`ExactHit` with Fraction t, b1, b2 (None if parallel).
    """
    vals = [*o, *d, *p0, *p1, *p2]
    if len(vals) != 15 or not all(math.isfinite(float(v)) for v in vals):
        raise ValueError("intersect_triangle_exact: o, d, p0, p1, p2 must be 3 finite numbers each")
    ox, oy, oz, dx, dy, dz, ax, ay, az, bx, by, bz, cx, cy, cz = _dyadic_ints(vals)
    e1 = (bx - ax, by - ay, bz - az)
    e2 = (cx - ax, cy - ay, cz - az)
    tv = (ox - ax, oy - ay, oz - az)
    p = (dy * e2[2] - dz * e2[1], dz * e2[0] - dx * e2[2], dx * e2[1] - dy * e2[0])
    det = p[0] * e1[0] + p[1] * e1[1] + p[2] * e1[2]
    if det == 0:
        return ExactHit(False, None, None, None, True)
    q = (tv[1] * e1[2] - tv[2] * e1[1], tv[2] * e1[0] - tv[0] * e1[2], tv[0] * e1[1] - tv[1] * e1[0])
    u = p[0] * tv[0] + p[1] * tv[1] + p[2] * tv[2]
    v = q[0] * dx + q[1] * dy + q[2] * dz
    tt = q[0] * e2[0] + q[1] * e2[1] + q[2] * e2[2]
    t = Fraction(tt, det)
    b1 = Fraction(u, det)
    b2 = Fraction(v, det)
    lo = Fraction(tmin) if math.isfinite(tmin) else None
    hi = Fraction(tmax) if math.isfinite(tmax) else None
    hit = (b1 >= 0 and b2 >= 0 and b1 + b2 <= 1
           and (t >= lo if lo is not None else tmin < 0) and (t <= hi if hi is not None else tmax > 0))
    return ExactHit(bool(hit), t, b1, b2, False)


class TriangleReference(NamedTuple):
    """Exact answers for N rays (see :func:`triangle_reference`)."""
    hit: np.ndarray        # (N,) bool
    t: np.ndarray          # (N,) float64, exact t rounded to nearest (nan if parallel)
    b1: np.ndarray         # (N,) float64 (nan if parallel)
    b2: np.ndarray         # (N,) float64
    parallel: np.ndarray   # (N,) bool
    margin: np.ndarray     # (N,) float64: min(b0, b1, b2), signed distance from the edges in barycentrics
    t_exact: list          # N Fractions (None if parallel)


def triangle_reference(o, d, p0, p1, p2, tmin=0.0, tmax=INF):
    """:func:`intersect_triangle_exact` for arrays of rays and triangles (broadcast to (N, 3)).

    Pure Python: about 20 µs per ray, fine for ~1e5 rays.
    """
    arrs = np.broadcast_arrays(*(np.asarray(a, np.float64) for a in (o, d, p0, p1, p2)))
    if arrs[0].ndim != 2 or arrs[0].shape[1] != 3:
        raise ValueError(f"triangle_reference: inputs must broadcast to (N, 3), got {arrs[0].shape}")
    n = arrs[0].shape[0]
    rows = [a.tolist() for a in arrs]
    hit = np.zeros(n, np.bool_)
    par = np.zeros(n, np.bool_)
    t = np.full(n, np.nan)
    b1 = np.full(n, np.nan)
    b2 = np.full(n, np.nan)
    margin = np.full(n, np.nan)
    t_exact = [None] * n
    for i in range(n):
        r = intersect_triangle_exact(rows[0][i], rows[1][i], rows[2][i], rows[3][i], rows[4][i], tmin, tmax)
        hit[i] = r.hit
        par[i] = r.parallel
        if not r.parallel:
            t[i] = float(r.t)
            b1[i] = float(r.b1)
            b2[i] = float(r.b2)
            margin[i] = float(min(1 - r.b1 - r.b2, r.b1, r.b2))
            t_exact[i] = r.t
    return TriangleReference(hit, t, b1, b2, par, margin, t_exact)


def triangle_condition(o, d, p0, p1, p2):
    """Condition number κ = |d|·|e1|·|e2| / |det[d, e1, e2]| of each ray–triangle system (arrays (N, 3)).

    κ = 1/(|cos∠(d, n)|·sin∠(e1, e2)): large for grazing rays and for slivers. Measured on every
    case of :func:`ray_cases` (``tests/geometry/test_triangle.py``): the relative error of t is
    below ~3·ε·κ for MT and the watertight test and ~8·ε·κ for Baldwin–Weber (ε = 2⁻⁵²), whose
    error grows by a further factor 1 + |p0|/ℓ for triangles far from the world origin (ℓ the
    shorter edge); barycentric
    errors stay below ~ε·κ·(1 + |o − p0|/ℓ) (times (1 + |p0|/ℓ)² for Baldwin–Weber).
    """
    d = np.asarray(d, np.float64)
    p0 = np.asarray(p0, np.float64)
    e1 = np.asarray(p1, np.float64) - p0
    e2 = np.asarray(p2, np.float64) - p0
    det = np.abs(np.einsum("...j,...j->...", np.cross(d, e2), e1))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.linalg.norm(d, axis=-1) * np.linalg.norm(e1, axis=-1) * np.linalg.norm(e2, axis=-1) / det


def relative_error_t(t, ref):
    """Exact relative error |t − t_exact|/|t_exact| of float results ``t`` against ``ref``.

    NaN where the reference is parallel or t_exact = 0 or ``t`` is not finite.
    """
    t = np.asarray(t, np.float64)
    out = np.full(t.shape, np.nan)
    for i, te in enumerate(ref.t_exact):
        if te is None or te == 0 or not math.isfinite(t[i]):
            continue
        out[i] = float(abs(Fraction(float(t[i])) - te) / abs(te))
    return out
