"""Analytic spheres: a robust ray–sphere test, the surface frame, uv and the area.

The lecture's scenes mix triangle meshes with analytic spheres (§2–3); spheres are primitives
``n_tri <= prim < n_tri + n_sph`` of :class:`raylab.scene.arrays.SceneArrays`.

The textbook quadratic loses the intersection when the ray starts far from a small sphere (the
discriminant b² − 4ac cancels catastrophically) and its near root −b + sqrt(...) cancels when
the ray is nearly tangent. :func:`intersect_sphere` follows Haines et al. (Ray Tracing Gems ch. 7):
the discriminant is computed from the squared distance of the centre to the ray line, and the
two roots as c/q and q/a with q = b' + sign(b')·sqrt(Δ), so neither root subtracts nearly equal
numbers.

References
----------
.. [1] E. Haines, J. Günther, T. Akenine-Möller, "Precision Improvements for Ray/Sphere
       Intersection", Ray Tracing Gems, ch. 7, 2019.
.. [2] Mitsuba 3, ``src/shapes/sphere.cpp`` (uv parameterisation).
"""
import math

from raylab._jit import njit


@njit(inline="always")
def intersect_sphere(o, d, c, r, tmin, tmax):
    """Nearest intersection t in [tmin, tmax] of the ray o + t·d with the sphere |x − c| = r.

    Parameters
    ----------
    o, d : 3-tuples
        Ray origin and direction (need not be unit length).
    c : 3-tuple
        Centre.
    r : float
        Radius (> 0).
    tmin, tmax : float
        Closed parametric interval (as :func:`raylab.geometry.triangle.intersect_triangle_mt`);
        the entry root is returned if it lies inside, else the exit
        root (a ray starting inside the sphere hits it from within).

    Returns
    -------
    (hit, t) : (bool, float)

    Notes
    -----
    With f = o − c, a = d·d, b' = −f·d and C = f·f − r², the roots of a t² − 2b' t + C = 0 are
    t = (b' ± sqrt(Δ))/a with Δ = b'² − aC. RTG ch. 7, eq. (7.7): Δ = a·(r² − |f + (b'/a)·d|²),
    the distance of the centre from the ray line, computed without cancellation; then
    q = b' + sign(b')·sqrt(Δ), t₀ = C/q and t₁ = q/a (eq. 7.9).
    """
    fx = o[0] - c[0]
    fy = o[1] - c[1]
    fz = o[2] - c[2]
    a = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
    bp = -(fx * d[0] + fy * d[1] + fz * d[2])
    s = bp / a
    lx = fx + s * d[0]
    ly = fy + s * d[1]
    lz = fz + s * d[2]
    disc = a * (r * r - (lx * lx + ly * ly + lz * lz))
    if not disc >= 0.0:
        return False, tmax
    q = bp + math.copysign(math.sqrt(disc), bp)
    if q == 0.0:
        # tangent ray through t = 0 only
        return False, tmax
    cc = fx * fx + fy * fy + fz * fz - r * r
    t0 = cc / q
    t1 = q / a
    if t0 > t1:
        t0, t1 = t1, t0
    if t0 >= tmin and t0 <= tmax:
        return True, t0
    if t1 >= tmin and t1 <= tmax:
        return True, t1
    return False, tmax


@njit(inline="always")
def sphere_surface(c, r, flip, o, d, t):
    """Hit point, unit normal and uv on the sphere for the ray parameter ``t``.

    Returns ``(p, n, uv)``. The point is re-projected onto the sphere, p = c + r·(x − c)/|x − c|
    with x = o + t·d, which removes the error of the ray evaluation (pbrt-v4 §6.8.5), so the
    error left in ``p`` is a few ulps of its coordinates and :func:`raylab.geometry.offset.offset_ray_origin`
    can spawn from it. ``n`` points outward, or inward when ``flip`` is set.
    uv follows Mitsuba: u = φ/(2π) with φ = atan2(y, x) in [0, 2π), v = θ/π with θ = acos(z)
    in the sphere's local frame (axes = world axes).
    """
    x = o[0] + t * d[0] - c[0]
    y = o[1] + t * d[1] - c[1]
    z = o[2] + t * d[2] - c[2]
    ln = math.sqrt(x * x + y * y + z * z)
    if ln > 0.0:
        nx, ny, nz = x / ln, y / ln, z / ln
    else:
        nx, ny, nz = 0.0, 0.0, 1.0
    p = (c[0] + r * nx, c[1] + r * ny, c[2] + r * nz)
    phi = math.atan2(ny, nx)
    if phi < 0.0:
        phi += 2.0 * math.pi
    theta = math.acos(min(1.0, max(-1.0, nz)))
    uv = (phi / (2.0 * math.pi), theta / math.pi)
    if flip:
        return p, (-nx, -ny, -nz), uv
    return p, (nx, ny, nz), uv


@njit(inline="always")
def sphere_area(r):
    """Surface area 4πr²."""
    return 4.0 * math.pi * r * r
