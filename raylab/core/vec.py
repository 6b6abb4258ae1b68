"""Vector math on 3-tuples of float64.

Numba keeps ``UniTuple(float64, 3)`` values in registers, so kernels pass points, directions
and RGB colours as plain tuples; nothing here allocates.
"""
import math

from raylab._jit import njit


@njit(inline="always")
def vec3(x, y, z):
    return (float(x), float(y), float(z))


@njit(inline="always")
def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(inline="always")
def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(inline="always")
def mul(a, s):
    """Scale a vector by a scalar."""
    return (a[0] * s, a[1] * s, a[2] * s)


@njit(inline="always")
def hadamard(a, b):
    """Componentwise product (RGB times RGB)."""
    return (a[0] * b[0], a[1] * b[1], a[2] * b[2])


@njit(inline="always")
def madd(a, b, s):
    """a + b*s, the ray equation o + d*t."""
    return (a[0] + b[0] * s, a[1] + b[1] * s, a[2] + b[2] * s)


@njit(inline="always")
def neg(a):
    return (-a[0], -a[1], -a[2])


@njit(inline="always")
def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(inline="always")
def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(inline="always")
def length(a):
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@njit(inline="always")
def normalize(a):
    inv = 1.0 / math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    return (a[0] * inv, a[1] * inv, a[2] * inv)


@njit(inline="always")
def max_comp(a):
    return max(a[0], max(a[1], a[2]))


@njit(inline="always")
def luminance(c):
    """Rec. 709 luminance of a linear RGB colour."""
    return 0.212671 * c[0] + 0.715160 * c[1] + 0.072169 * c[2]


@njit(inline="always")
def reflect(wo, n):
    """Mirror direction of ``wo`` (pointing away from the surface) about ``n``."""
    c = 2.0 * dot(wo, n)
    return (n[0] * c - wo[0], n[1] * c - wo[1], n[2] * c - wo[2])


@njit(inline="always")
def to_world(v, s, t, n):
    """Local (x, y, z) in the frame (s, t, n) to world coordinates."""
    return (s[0] * v[0] + t[0] * v[1] + n[0] * v[2],
            s[1] * v[0] + t[1] * v[1] + n[1] * v[2],
            s[2] * v[0] + t[2] * v[1] + n[2] * v[2])


@njit(inline="always")
def to_local(v, s, t, n):
    """World direction to the local frame (s, t, n)."""
    return (dot(v, s), dot(v, t), dot(v, n))
