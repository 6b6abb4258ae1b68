"""Warps from [0, 1)² to directions and points, with their pdfs and inverses (Lecture §8).

pbrt-style triplets ``sample_x(u1, u2, ...)`` / ``x_pdf(...)`` / ``invert_x_sample(...)``.
Directions are in a local frame with +z the normal (or lobe axis) unless stated; take them to
the world with ``raylab.core.vec.to_world(v, s, t, n)`` and a frame from
``raylab.core.frame``. Solid-angle pdfs (per steradian) unless stated.

* uniform sphere -- the lecture's ``MapSamplesToSphere`` (§8); pdf 1/(4π)
* uniform hemisphere -- ``MapSampleToCosineDistribution`` with e = 0; pdf 1/(2π)
* cosine hemisphere -- ``MapSampleToCosineDistribution``, e = 1; pdf cos θ/π
* Phong power-cosine lobe -- the same map with exponent e; pdf (e+1)/(2π)·cos^e α
* the lecture's Phong sampler with its below-the-surface fix -- the non-diffuse
  ``MapSampleToCosineDistribution(r1, r2, direction, hit_norm, power)``; pdf below
* spherical cap / cone subtended by a sphere (sphere lights); pdf 1/(2π(1 - cos θmax))
* uniform triangle -- Heitz 2019 low-distortion map (pbrt-v4); area pdf 1/area
* uniform disk -- Shirley-Chiu concentric map; area pdf 1/(π r²)
* uniform rectangle / parallelogram p0 + u1·e1 + u2·e2; area pdf 1/|e1 × e2|

The lecture's below-the-surface fix
-----------------------------------
The lecture samples the lobe around ``direction`` in the frame nx = normalize(direction ×
(1.04, 2.93, -0.6234)), ny = normalize(nx × direction), nz = direction (``swap(ny, nz)``),
giving res = nx·x + ny·y + nz·z. If res lies below the surface (on the other side of
``hit_norm`` than ``direction``) it is replaced by res' = -nx·x + ny·y - nz·z, i.e. res is
rotated by 180° about ny. The rotation preserves solid angle, so the output is a genuine
sample of the density

    p(w) = p_e(w·nz)   if w·nz > 0 and w is above the surface           (kept samples)
         + p_e(-w·nz)  if w·nz < 0 and R(w) is below the surface         (rotated samples)

with p_e(c) = (e+1)/(2π) c^e and R the rotation by π about ny (R = R⁻¹). What the fix does
to the pdf: the part of the lobe that fell under the surface is folded onto the mirror image
of the lobe behind the axis (around -direction); it is *not* renormalised onto the visible
part, the pdf is no longer a function of cos α alone, it depends on the lecture's arbitrary
helper vector through ny, and the fix does not always succeed: when ny has a component along
the normal, R(res) can still be below the surface and is returned as is (those samples carry
zero BRDF and are wasted). ``phong_lobe_lecture_pdf`` is this exact density of what
``sample_phong_lobe_lecture`` outputs; ``tests/sampling/test_warp.py`` checks it with the
chi-square harness. The one deviation from the lecture: if ``direction`` is parallel to the
helper vector (the lecture's frame is then NaN) ``get_perpendicular`` supplies nx.

References
----------
.. [1] M. Pharr, W. Jakob, G. Humphreys, "Physically Based Rendering", 4th ed., §A.5
   (``SampleUniformSphere``, ``SampleCosineHemisphere``, ``SampleUniformCone``,
   ``SampleUniformTriangle``, ``SampleUniformDiskConcentric`` and their inverses).
.. [2] P. Shirley, K. Chiu, "A low distortion map between disk and square", JGT 2(3), 1997.
.. [3] E. Heitz, "A low-distortion map between triangle and square", tech. rep., 2019.
.. [4] K. Suffern, "Ray Tracing from the Ground Up", 2007, §7 (the lecture's cosine map).
"""
import math

import numpy as np

from raylab._jit import njit
from raylab.core.frame import get_perpendicular, onb_duff
from raylab.core.vec import cross, dot, normalize, sub, to_local, to_world

_ONE_MINUS_EPS = 1.0 - 2.0 ** -53
_TWO_PI = 2.0 * math.pi
_INV_PI = 1.0 / math.pi
_INV_2PI = 0.5 / math.pi
_INV_4PI = 0.25 / math.pi
_PI_OVER_4 = 0.25 * math.pi


@njit
def _phi01(x, y):
    # azimuth of (x, y) mapped to [0, 1)
    phi = math.atan2(y, x)
    if phi < 0.0:
        phi += _TWO_PI
    return min(phi * _INV_2PI, _ONE_MINUS_EPS)


# ---------------------------------------------------------------- sphere and hemispheres

@njit
def sample_uniform_sphere(u1, u2):
    """Uniform direction on the unit sphere: the lecture's ``MapSamplesToSphere`` (§8).

    Notes
    -----
    φ = 2π·u1, h = 2·u2 - 1, (x, y, z) = (sin φ·√(1-h²), cos φ·√(1-h²), h) -- the lecture's
    exact formula (x uses sin φ and y cos φ).
    """
    phi = u1 * _TWO_PI
    h = u2 * 2.0 - 1.0
    r = math.sqrt(max(0.0, 1.0 - h * h))
    return (math.sin(phi) * r, math.cos(phi) * r, h)


@njit
def uniform_sphere_pdf():
    """1/(4π) per steradian."""
    return _INV_4PI


@njit
def invert_uniform_sphere_sample(w):
    """(u1, u2) with ``sample_uniform_sphere(u1, u2) == w``."""
    return _phi01(w[1], w[0]), min(max(0.5 * (w[2] + 1.0), 0.0), _ONE_MINUS_EPS)


@njit
def sample_phong_lobe(u1, u2, e):
    """Power-cosine lobe around +z: the lecture's ``MapSampleToCosineDistribution`` with ``e``.

    Notes
    -----
    cos α = (1-u2)^{1/(e+1)}, φ = 2π·u1, so P(cos α <= c) = c^{e+1} and the solid-angle pdf is
    p(ω) = (e+1)/(2π) cos^e α (Lecture §8; Suffern 2007). e = 0 is the uniform hemisphere,
    e = 1 the cosine hemisphere. 1-u2 is in (0, 1], so cos α > 0.

    Parameters
    ----------
    u1, u2 : float in [0, 1)
    e : float >= 0

    Returns
    -------
    3-tuple, unit, local frame (+z = lobe axis)
    """
    phi = _TWO_PI * u1
    cos_t = math.pow(1.0 - u2, 1.0 / (e + 1.0))
    sin_t = math.sqrt(max(0.0, 1.0 - cos_t * cos_t))
    return (sin_t * math.cos(phi), sin_t * math.sin(phi), cos_t)


@njit
def phong_lobe_pdf(cos_alpha, e):
    """(e+1)/(2π)·cos^e α for cos α > 0, else 0 (pdf of ``sample_phong_lobe``)."""
    if cos_alpha <= 0.0:
        return 0.0
    return (e + 1.0) * _INV_2PI * math.pow(cos_alpha, e)


@njit
def invert_phong_lobe_sample(w, e):
    """(u1, u2) with ``sample_phong_lobe(u1, u2, e) == w`` (w in the lobe's upper hemisphere)."""
    c = min(max(w[2], 0.0), 1.0)
    return _phi01(w[0], w[1]), min(max(1.0 - math.pow(c, e + 1.0), 0.0), _ONE_MINUS_EPS)


@njit
def sample_uniform_hemisphere(u1, u2):
    """Uniform direction on the +z hemisphere (the lecture's map with e = 0: cos θ = 1-u2)."""
    return sample_phong_lobe(u1, u2, 0.0)


@njit
def uniform_hemisphere_pdf():
    """1/(2π) per steradian (on the +z hemisphere)."""
    return _INV_2PI


@njit
def invert_uniform_hemisphere_sample(w):
    """(u1, u2) with ``sample_uniform_hemisphere(u1, u2) == w``."""
    return _phi01(w[0], w[1]), min(max(1.0 - w[2], 0.0), _ONE_MINUS_EPS)


@njit
def sample_cosine_hemisphere(u1, u2):
    """Cosine-weighted direction: the lecture's ``MapSampleToCosineDistribution`` (e = 1, §8).

    cos θ = √(1-u2), φ = 2π·u1; pdf cos θ/π (Algorithm 3 of the lecture divides by it).
    """
    return sample_phong_lobe(u1, u2, 1.0)


@njit
def cosine_hemisphere_pdf(cos_theta):
    """max(cos θ, 0)/π per steradian."""
    return max(cos_theta, 0.0) * _INV_PI


@njit
def invert_cosine_hemisphere_sample(w):
    """(u1, u2) with ``sample_cosine_hemisphere(u1, u2) == w``: u2 = 1 - cos²θ."""
    c = min(max(w[2], 0.0), 1.0)
    return _phi01(w[0], w[1]), min(max(1.0 - c * c, 0.0), _ONE_MINUS_EPS)


# ---------------------------------------------------------------- the lecture's Phong sampler

@njit
def lecture_lobe_frame(direction):
    """The frame of the lecture's non-diffuse sampler: (nx, ny, nz) with nz = ``direction``.

    nx = normalize(direction × (1.04, 2.93, -0.6234)), ny = normalize(nx × direction) (the
    lecture's ``nz`` before ``swap(ny, nz)``). If ``direction`` is parallel to the helper
    vector, nx = ``get_perpendicular(direction)`` instead of the lecture's NaN.
    """
    c = cross(direction, (1.04, 2.93, -0.6234))
    l2 = dot(c, c)
    if l2 <= 1e-24 * (1.04 * 1.04 + 2.93 * 2.93 + 0.6234 * 0.6234):
        nx = get_perpendicular(direction)
    else:
        inv = 1.0 / math.sqrt(l2)
        nx = (c[0] * inv, c[1] * inv, c[2] * inv)
    ny = normalize(cross(nx, direction))
    return nx, ny, direction


@njit
def sample_phong_lobe_lecture(u1, u2, direction, n, e):
    """The lecture's non-diffuse ``MapSampleToCosineDistribution`` with its below-surface fix.

    Parameters
    ----------
    u1, u2 : float in [0, 1)
    direction : 3-tuple
        Unit lobe axis (e.g. the mirror direction), world space.
    n : 3-tuple
        Unit surface normal ``hit_norm``.
    e : float >= 0
        Phong exponent ``power``.

    Returns
    -------
    3-tuple
        World direction. Its density is ``phong_lobe_lecture_pdf`` (see the module docstring:
        the fold does not renormalise the lobe and can leave samples below the surface).
    """
    d = sample_phong_lobe(u1, u2, e)
    nx, ny, nz = lecture_lobe_frame(direction)
    res = to_world(d, nx, ny, nz)
    inv_sign = 1.0 if dot(direction, n) > 0.0 else -1.0
    if inv_sign * dot(res, n) < 0.0:
        # res = -nx*x + ny*y - nz*z: rotation by pi about ny
        res = to_world((-d[0], d[1], -d[2]), nx, ny, nz)
    return res


@njit
def phong_lobe_lecture_pdf(w, direction, n, e):
    """Exact solid-angle density of ``sample_phong_lobe_lecture`` at the unit direction ``w``.

    p(w) = p_e(w·nz)·[w·nz > 0, s·(w·n) >= 0] + p_e(-w·nz)·[w·nz < 0, s·(R(w)·n) < 0],
    s = sign(direction·n), R = rotation by π about the lecture frame's ny.
    """
    nx, ny, nz = lecture_lobe_frame(direction)
    inv_sign = 1.0 if dot(direction, n) > 0.0 else -1.0
    lx, ly, lz = to_local(w, nx, ny, nz)
    if lz > 0.0:
        if inv_sign * dot(w, n) < 0.0:
            return 0.0
        return phong_lobe_pdf(lz, e)
    if lz < 0.0:
        r = to_world((-lx, ly, -lz), nx, ny, nz)
        if inv_sign * dot(r, n) < 0.0:
            return phong_lobe_pdf(-lz, e)
    return 0.0


@njit
def invert_phong_lobe_lecture_sample(w, direction, n, e):
    """(u1, u2) with ``sample_phong_lobe_lecture(u1, u2, direction, n, e) == w``.

    The fold is injective (kept samples have w·nz > 0, rotated ones w·nz < 0), so undoing
    the rotation for w·nz < 0 and inverting the lobe map recovers u.
    """
    nx, ny, nz = lecture_lobe_frame(direction)
    lx, ly, lz = to_local(w, nx, ny, nz)
    if lz < 0.0:
        lx = -lx
        lz = -lz
    return invert_phong_lobe_sample((lx, ly, lz), e)


# ---------------------------------------------------------------- spherical cap (sphere lights)

@njit
def _sample_cap(u1, u2, one_minus_cos_max):
    # 1 - cos θ = u1·(1 - cos θmax) kept explicit so tiny caps do not cancel
    omc = u1 * one_minus_cos_max
    cos_t = 1.0 - omc
    sin_t = math.sqrt(max(0.0, omc * (2.0 - omc)))
    phi = _TWO_PI * u2
    return (sin_t * math.cos(phi), sin_t * math.sin(phi), cos_t)


@njit
def sample_spherical_cap(u1, u2, cos_theta_max):
    """Uniform direction in the cone θ <= θmax around +z (pbrt-v4 ``SampleUniformCone``).

    cos θ = (1-u1) + u1·cos θmax, φ = 2π·u2; pdf 1/(2π(1 - cos θmax)).
    """
    return _sample_cap(u1, u2, 1.0 - cos_theta_max)


@njit
def spherical_cap_pdf(cos_theta_max):
    """1/(2π(1 - cos θmax)) per steradian inside the cap."""
    return _INV_2PI / (1.0 - cos_theta_max)


@njit
def _invert_cap(w, one_minus_cos_max):
    # 1 - cos θ = sin²θ/(1 + cos θ) is accurate for directions near the axis
    s2 = w[0] * w[0] + w[1] * w[1]
    omc = s2 / (1.0 + w[2]) if w[2] > 0.0 else 1.0 - w[2]
    return min(max(omc / one_minus_cos_max, 0.0), _ONE_MINUS_EPS), _phi01(w[0], w[1])


@njit
def invert_spherical_cap_sample(w, cos_theta_max):
    """(u1, u2) with ``sample_spherical_cap(u1, u2, cos_theta_max) == w``."""
    return _invert_cap(w, 1.0 - cos_theta_max)


@njit
def sphere_cone(p, center, radius):
    """The cone of directions from ``p`` subtended by a sphere.

    Returns
    -------
    (outside, axis, dist, cos_theta_max, one_minus_cos_theta_max)
        ``outside`` is False when p is inside or on the sphere (no cone). sin²θmax = r²/d²;
        1 - cos θmax = sin²θmax/(1 + cos θmax) without cancellation for small (far) spheres.
    """
    d = sub(center, p)
    dist2 = dot(d, d)
    r2 = radius * radius
    # A point on the sphere itself (a receiver on an emitting sphere, as in a closed furnace) may
    # round to just outside it; its "cone" would be a near-hemisphere that misses the sphere's far
    # side. Treat it as on/inside, so callers fall back to area sampling, which covers it.
    if not dist2 > r2 * (1.0 + 1e-9):
        return False, (0.0, 0.0, 1.0), math.sqrt(dist2), -1.0, 2.0
    dist = math.sqrt(dist2)
    axis = (d[0] / dist, d[1] / dist, d[2] / dist)
    sin2 = r2 / dist2
    cos_max = math.sqrt(max(0.0, 1.0 - sin2))
    return True, axis, dist, cos_max, sin2 / (1.0 + cos_max)


@njit
def sample_sphere_cone(u1, u2, p, center, radius):
    """Direction from ``p`` uniformly inside the cone subtended by a sphere (sphere lights).

    Returns
    -------
    (ok, wi, pdf_w, t_hit)
        ``ok`` False if p is inside the sphere. ``pdf_w`` = 1/(2π(1-cos θmax));
        ``t_hit`` the distance along ``wi`` to the near side of the sphere (clamped to the
        tangent point for grazing directions).
    """
    outside, axis, dist, cos_max, omc = sphere_cone(p, center, radius)
    if not outside:
        return False, (0.0, 0.0, 1.0), 0.0, 0.0
    loc = _sample_cap(u1, u2, omc)
    s, t = onb_duff(axis)
    wi = to_world(loc, s, t, axis)
    b = dist * loc[2]
    disc = radius * radius - dist * dist * (loc[0] * loc[0] + loc[1] * loc[1])
    t_hit = b - math.sqrt(max(0.0, disc))
    return True, wi, _INV_2PI / omc, t_hit


@njit
def sphere_cone_pdf(p, center, radius, wi):
    """Solid-angle pdf of ``sample_sphere_cone`` for the unit direction ``wi`` (0 outside the cone)."""
    outside, axis, dist, cos_max, omc = sphere_cone(p, center, radius)
    if not outside:
        return 0.0
    c = dot(wi, axis)
    if c < cos_max:
        return 0.0
    return _INV_2PI / omc


@njit
def invert_sphere_cone_sample(wi, p, center, radius):
    """(u1, u2) with ``sample_sphere_cone(u1, u2, p, center, radius)[1] == wi``."""
    outside, axis, dist, cos_max, omc = sphere_cone(p, center, radius)
    s, t = onb_duff(axis)
    return _invert_cap(to_local(wi, s, t, axis), omc)


# ---------------------------------------------------------------- area sampling

@njit
def sample_uniform_triangle(u1, u2):
    """Uniform barycentrics (b0, b1, b2) on a triangle (Heitz 2019, pbrt-v4).

    The point is b0·p0 + b1·p1 + b2·p2; area pdf 1/area (``uniform_triangle_pdf``).
    """
    if u1 < u2:
        b0 = 0.5 * u1
        b1 = u2 - b0
    else:
        b1 = 0.5 * u2
        b0 = u1 - b1
    return (b0, b1, 1.0 - b0 - b1)


@njit
def uniform_triangle_pdf(area):
    """1/area per unit area."""
    return 1.0 / area


@njit
def invert_uniform_triangle_sample(b):
    """(u1, u2) with ``sample_uniform_triangle(u1, u2) == b`` (b0 < b1 ⇔ u1 < u2)."""
    if b[0] < b[1]:
        return 2.0 * b[0], b[1] + b[0]
    return b[0] + b[1], 2.0 * b[1]


@njit
def sample_uniform_disk_concentric(u1, u2):
    """Uniform point (x, y) on the unit disk, Shirley-Chiu concentric map (pbrt-v4)."""
    ox = 2.0 * u1 - 1.0
    oy = 2.0 * u2 - 1.0
    if ox == 0.0 and oy == 0.0:
        return 0.0, 0.0
    if abs(ox) > abs(oy):
        r = ox
        theta = _PI_OVER_4 * (oy / ox)
    else:
        r = oy
        theta = 0.5 * math.pi - _PI_OVER_4 * (ox / oy)
    return r * math.cos(theta), r * math.sin(theta)


@njit
def uniform_disk_pdf(radius):
    """1/(π r²) per unit area."""
    return _INV_PI / (radius * radius)


@njit
def invert_uniform_disk_concentric_sample(x, y):
    """(u1, u2) with ``sample_uniform_disk_concentric(u1, u2) == (x, y)`` (pbrt-v4)."""
    theta = math.atan2(y, x)
    r = math.sqrt(x * x + y * y)
    if theta < -_PI_OVER_4:
        theta += _TWO_PI
    if theta < _PI_OVER_4:
        a = r
        b = theta * a / _PI_OVER_4
    elif theta < 3.0 * _PI_OVER_4:
        b = r
        a = -(theta - 0.5 * math.pi) * b / _PI_OVER_4
    elif theta < 5.0 * _PI_OVER_4:
        a = -r
        b = (theta - math.pi) * a / _PI_OVER_4
    else:
        b = -r
        a = -(theta - 1.5 * math.pi) * b / _PI_OVER_4
    return (min(max(0.5 * (a + 1.0), 0.0), _ONE_MINUS_EPS),
            min(max(0.5 * (b + 1.0), 0.0), _ONE_MINUS_EPS))


@njit
def sample_uniform_rectangle(u1, u2, p0, e1, e2):
    """Uniform point p0 + u1·e1 + u2·e2 on a parallelogram (rectangle lights)."""
    return (p0[0] + u1 * e1[0] + u2 * e2[0],
            p0[1] + u1 * e1[1] + u2 * e2[1],
            p0[2] + u1 * e1[2] + u2 * e2[2])


@njit
def uniform_rectangle_pdf(e1, e2):
    """1/|e1 × e2| per unit area."""
    c = cross(e1, e2)
    return 1.0 / math.sqrt(dot(c, c))


@njit
def invert_uniform_rectangle_sample(p, p0, e1, e2):
    """(u1, u2) of the point p (least squares in the plane of e1, e2)."""
    d = sub(p, p0)
    g11 = dot(e1, e1)
    g12 = dot(e1, e2)
    g22 = dot(e2, e2)
    r1 = dot(d, e1)
    r2 = dot(d, e2)
    det = g11 * g22 - g12 * g12
    return (g22 * r1 - g12 * r2) / det, (g11 * r2 - g12 * r1) / det


# ---------------------------------------------------------------- vectorised entry points

_UNIFORM_SPHERE, _UNIFORM_HEMISPHERE, _COSINE, _PHONG, _PHONG_LECTURE, _CAP, _CONE, \
    _TRIANGLE, _DISK, _RECTANGLE = range(10)

# name -> (code, output columns, parameters as (name, size, default))
_WARPS = {
    "uniform_sphere": (_UNIFORM_SPHERE, 3, ()),
    "uniform_hemisphere": (_UNIFORM_HEMISPHERE, 3, ()),
    "cosine_hemisphere": (_COSINE, 3, ()),
    "phong_lobe": (_PHONG, 3, (("e", 1, None),)),
    "phong_lobe_lecture": (_PHONG_LECTURE, 3, (("e", 1, None), ("direction", 3, None),
                                                ("normal", 3, None))),
    "spherical_cap": (_CAP, 3, (("cos_theta_max", 1, None),)),
    "sphere_cone": (_CONE, 3, (("p", 3, None), ("center", 3, None), ("radius", 1, None))),
    "uniform_triangle": (_TRIANGLE, 3, (("area", 1, 0.5),)),
    "uniform_disk_concentric": (_DISK, 2, (("radius", 1, 1.0),)),
    "uniform_rectangle": (_RECTANGLE, 3, (("p0", 3, (-1.0, -1.0, 0.0)), ("e1", 3, (2.0, 0.0, 0.0)),
                                          ("e2", 3, (0.0, 2.0, 0.0)))),
}
WARP_NAMES = tuple(_WARPS)
"""Names accepted by ``warp_sample`` / ``warp_pdf`` / ``warp_invert``."""


@njit
def _v3(a, k):
    return (a[k], a[k + 1], a[k + 2])


@njit
def _sample_batch(code, u, prm, out):
    for i in range(u.shape[0]):
        u1 = u[i, 0]
        u2 = u[i, 1]
        if code == _UNIFORM_SPHERE:
            w = sample_uniform_sphere(u1, u2)
        elif code == _UNIFORM_HEMISPHERE:
            w = sample_uniform_hemisphere(u1, u2)
        elif code == _COSINE:
            w = sample_cosine_hemisphere(u1, u2)
        elif code == _PHONG:
            w = sample_phong_lobe(u1, u2, prm[0])
        elif code == _PHONG_LECTURE:
            w = sample_phong_lobe_lecture(u1, u2, _v3(prm, 1), _v3(prm, 4), prm[0])
        elif code == _CAP:
            w = sample_spherical_cap(u1, u2, prm[0])
        elif code == _CONE:
            ok, w, pdf, t = sample_sphere_cone(u1, u2, _v3(prm, 0), _v3(prm, 3), prm[6])
            if not ok:
                w = (np.nan, np.nan, np.nan)
        elif code == _TRIANGLE:
            w = sample_uniform_triangle(u1, u2)
        elif code == _DISK:
            x, y = sample_uniform_disk_concentric(u1, u2)
            w = (x * prm[0], y * prm[0], 0.0)
        else:
            w = sample_uniform_rectangle(u1, u2, _v3(prm, 0), _v3(prm, 3), _v3(prm, 6))
        for k in range(out.shape[1]):
            out[i, k] = w[k]


@njit
def _pdf_batch(code, x, prm, out):
    for i in range(x.shape[0]):
        if code == _DISK:
            r2 = x[i, 0] * x[i, 0] + x[i, 1] * x[i, 1]
            out[i] = uniform_disk_pdf(prm[0]) if r2 <= prm[0] * prm[0] else 0.0
            continue
        w = (x[i, 0], x[i, 1], x[i, 2])
        if code == _UNIFORM_SPHERE:
            p = uniform_sphere_pdf()
        elif code == _UNIFORM_HEMISPHERE:
            p = uniform_hemisphere_pdf() if w[2] > 0.0 else 0.0
        elif code == _COSINE:
            p = cosine_hemisphere_pdf(w[2])
        elif code == _PHONG:
            p = phong_lobe_pdf(w[2], prm[0])
        elif code == _PHONG_LECTURE:
            p = phong_lobe_lecture_pdf(w, _v3(prm, 1), _v3(prm, 4), prm[0])
        elif code == _CAP:
            p = spherical_cap_pdf(prm[0]) if w[2] >= prm[0] else 0.0
        elif code == _CONE:
            p = sphere_cone_pdf(_v3(prm, 0), _v3(prm, 3), prm[6], w)
        elif code == _TRIANGLE:
            inside = w[0] >= 0.0 and w[1] >= 0.0 and w[2] >= 0.0
            p = uniform_triangle_pdf(prm[0]) if inside else 0.0
        else:
            e1 = _v3(prm, 3)
            e2 = _v3(prm, 6)
            s, t = invert_uniform_rectangle_sample(w, _v3(prm, 0), e1, e2)
            q = sample_uniform_rectangle(s, t, _v3(prm, 0), e1, e2)
            off = sub(w, q)
            scale = dot(e1, e1) + dot(e2, e2)
            on_plane = dot(off, off) <= 1e-18 * scale
            p = uniform_rectangle_pdf(e1, e2) if on_plane and 0.0 <= s <= 1.0 and 0.0 <= t <= 1.0 else 0.0
        out[i] = p


@njit
def _invert_batch(code, x, prm, out):
    for i in range(x.shape[0]):
        if code == _DISK:
            a, b = invert_uniform_disk_concentric_sample(x[i, 0] / prm[0], x[i, 1] / prm[0])
            out[i, 0] = a
            out[i, 1] = b
            continue
        w = (x[i, 0], x[i, 1], x[i, 2])
        if code == _UNIFORM_SPHERE:
            a, b = invert_uniform_sphere_sample(w)
        elif code == _UNIFORM_HEMISPHERE:
            a, b = invert_uniform_hemisphere_sample(w)
        elif code == _COSINE:
            a, b = invert_cosine_hemisphere_sample(w)
        elif code == _PHONG:
            a, b = invert_phong_lobe_sample(w, prm[0])
        elif code == _PHONG_LECTURE:
            a, b = invert_phong_lobe_lecture_sample(w, _v3(prm, 1), _v3(prm, 4), prm[0])
        elif code == _CAP:
            a, b = invert_spherical_cap_sample(w, prm[0])
        elif code == _CONE:
            a, b = invert_sphere_cone_sample(w, _v3(prm, 0), _v3(prm, 3), prm[6])
        elif code == _TRIANGLE:
            a, b = invert_uniform_triangle_sample(w)
        else:
            a, b = invert_uniform_rectangle_sample(w, _v3(prm, 0), _v3(prm, 3), _v3(prm, 6))
        out[i, 0] = a
        out[i, 1] = b


def _pack(name, params):
    if name not in _WARPS:
        raise ValueError(f"unknown warp {name!r}; choose one of {list(_WARPS)}")
    code, cols, spec = _WARPS[name]
    known = {p[0] for p in spec}
    extra = set(params) - known
    if extra:
        raise ValueError(f"warp {name!r} takes parameters {sorted(known)}, got unexpected {sorted(extra)}")
    prm = np.zeros(10)
    k = 0
    for pname, size, default in spec:
        v = params.get(pname, default)
        if v is None:
            raise ValueError(f"warp {name!r} needs parameter {pname!r}")
        v = np.asarray(v, dtype=np.float64).reshape(-1)
        if v.size != size or not np.all(np.isfinite(v)):
            raise ValueError(f"warp {name!r}: {pname} must be {size} finite number(s), got {params.get(pname)!r}")
        if pname in ("direction", "normal"):
            ln = np.linalg.norm(v)
            if ln == 0.0:
                raise ValueError(f"warp {name!r}: {pname} must be non-zero")
            v = v / ln
        if pname == "e" and v[0] < 0.0:
            raise ValueError(f"warp {name!r}: exponent e must be >= 0, got {v[0]}")
        if pname == "cos_theta_max" and not -1.0 <= v[0] < 1.0:
            raise ValueError(f"warp {name!r}: cos_theta_max must be in [-1, 1), got {v[0]}")
        if pname in ("radius", "area") and not v[0] > 0.0:
            raise ValueError(f"warp {name!r}: {pname} must be > 0, got {v[0]}")
        prm[k:k + size] = v
        k += size
    if name == "uniform_rectangle" and not np.linalg.norm(np.cross(prm[3:6], prm[6:9])) > 0.0:
        raise ValueError("warp 'uniform_rectangle': e1 and e2 must span a parallelogram")
    return code, cols, prm


def _as_points(x, cols, what):
    x = np.ascontiguousarray(x, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] < cols:
        raise ValueError(f"{what} must have shape (N, {cols}), got {x.shape}")
    return x


def warp_sample(name, u, **params):
    """Vectorised ``sample_*``: map an (N, 2) array of [0, 1)² samples through warp ``name``.

    Parameters
    ----------
    name : str
        One of ``WARP_NAMES``.
    u : array_like, shape (N, 2)
    **params
        ``e`` (phong_lobe, phong_lobe_lecture), ``direction``, ``normal`` (phong_lobe_lecture),
        ``cos_theta_max`` (spherical_cap), ``p``, ``center``, ``radius`` (sphere_cone),
        ``radius`` (uniform_disk_concentric, default 1), ``p0``, ``e1``, ``e2``
        (uniform_rectangle, default the [-1, 1]² square at z = 0), ``area`` (uniform_triangle,
        only used by the pdf; default 0.5, the reference triangle of the (b1, b2) plane).

    Returns
    -------
    numpy.ndarray, shape (N, 3) (directions, barycentrics or points) or (N, 2) for the disk.
        sphere_cone rows are NaN when ``p`` is inside the sphere.
    """
    code, cols, prm = _pack(name, params)
    u = _as_points(u, 2, "u")
    out = np.empty((u.shape[0], cols))
    _sample_batch(code, u, prm, out)
    return out


def warp_pdf(name, x, **params):
    """Vectorised pdf of warp ``name`` at points / directions ``x`` (same layout as ``warp_sample``'s output).

    ``uniform_triangle`` also accepts (N, 2) arrays of (b1, b2) (then b0 = 1 - b1 - b2) and
    returns 1/area inside the triangle, 0 outside.
    """
    code, cols, prm = _pack(name, params)
    x = np.ascontiguousarray(x, dtype=np.float64)
    if code == _TRIANGLE and x.ndim == 2 and x.shape[1] == 2:
        x = np.column_stack([1.0 - x[:, 0] - x[:, 1], x[:, 0], x[:, 1]])
    x = _as_points(x, cols, "x")
    out = np.empty(x.shape[0])
    _pdf_batch(code, x, prm, out)
    return out


def warp_invert(name, x, **params):
    """Vectorised ``invert_*``: the (N, 2) samples u that ``warp_sample`` maps to ``x``."""
    code, cols, prm = _pack(name, params)
    x = _as_points(x, cols, "x")
    out = np.empty((x.shape[0], 2))
    _invert_batch(code, x, prm, out)
    return out
