"""Distance kernels of the analytic shapes and the operators on distances (Lecture §5) [Hart96 §3; Quilez].
"""
import math

from raylab._jit import njit


# =========================================================================================
# Distance kernels of the analytic shapes  [Hart96 §3; Quilez, "distance functions"]
# =========================================================================================

@njit(inline="always")
def sd_sphere(p, r):
    """Exact signed distance to a sphere of radius ``r`` at the origin: ``|p| - r``."""
    return math.sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]) - r


@njit(inline="always")
def sd_box(p, bx, by, bz):
    """Exact signed distance to the box ``[-b, b]``: ``|max(q, 0)| + min(max_i q_i, 0)``,
    ``q = |p| - b`` [Quilez]."""
    qx = abs(p[0]) - bx
    qy = abs(p[1]) - by
    qz = abs(p[2]) - bz
    ox = max(qx, 0.0)
    oy = max(qy, 0.0)
    oz = max(qz, 0.0)
    return math.sqrt(ox * ox + oy * oy + oz * oz) + min(max(qx, max(qy, qz)), 0.0)


@njit(inline="always")
def sd_round_box(p, bx, by, bz, r):
    """Exact signed distance to the box ``[-b, b]`` with its edges rounded by radius ``r``
    (``r <= min b``): ``sd_box(p, b - r) - r``."""
    return sd_box(p, bx - r, by - r, bz - r) - r


@njit(inline="always")
def sd_torus(p, R, r):
    """Exact signed distance to a torus around the y axis: ring radius ``R``, tube ``r``."""
    qx = math.sqrt(p[0] * p[0] + p[2] * p[2]) - R
    return math.sqrt(qx * qx + p[1] * p[1]) - r


@njit(inline="always")
def sd_plane(p, nx, ny, nz, h):
    """Exact signed distance to the plane ``n.p = h`` (unit ``n``); the solid is ``n.p < h``."""
    return p[0] * nx + p[1] * ny + p[2] * nz - h


@njit(inline="always")
def sd_capsule(p, ax, ay, az, bx, by, bz, r):
    """Exact signed distance to the capsule of radius ``r`` around the segment ``ab``."""
    pax = p[0] - ax
    pay = p[1] - ay
    paz = p[2] - az
    bax = bx - ax
    bay = by - ay
    baz = bz - az
    h = (pax * bax + pay * bay + paz * baz) / (bax * bax + bay * bay + baz * baz)
    h = min(max(h, 0.0), 1.0)
    dx = pax - bax * h
    dy = pay - bay * h
    dz = paz - baz * h
    return math.sqrt(dx * dx + dy * dy + dz * dz) - r


# =========================================================================================
# Operators  [Hart96 §3.2; Quilez, "smooth minimum"]
# =========================================================================================

@njit(inline="always")
def op_union(a, b):
    """Union of solids: ``min(a, b)`` (a bound if both are; exact outside)."""
    return min(a, b)


@njit(inline="always")
def op_intersection(a, b):
    """Intersection of solids: ``max(a, b)`` (a bound, not exact)."""
    return max(a, b)


@njit(inline="always")
def op_subtraction(a, b):
    """``a`` minus ``b``: ``max(a, -b)`` (a bound)."""
    return max(a, -b)


@njit(inline="always")
def op_smooth_union(a, b, k):
    """Polynomial smooth minimum of radius ``k`` [Quilez]: ``min(a, b) - h^2 k / 4`` with
    ``h = max(k - |a - b|, 0) / k``. Its gradient is a convex blend of the two gradients, so it
    keeps Lipschitz constant 1 (a bound); it lies at most ``k/4`` below ``min(a, b)``."""
    h = max(k - abs(a - b), 0.0) / k
    return min(a, b) - h * h * k * 0.25


@njit(inline="always")
def repeat_cell(x, period, half_count):
    """Cell index along one axis for domain repetition (``half_count < 0``: infinite)."""
    c = math.floor(x / period + 0.5)
    if half_count >= 0.0:
        c = min(max(c, -half_count), half_count)
    return c
