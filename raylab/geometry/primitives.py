"""One primitive id space for triangles, spheres and SDF objects: intersection, surface, bounds.

:class:`raylab.scene.arrays.SceneArrays` numbers all geometry together (Lecture §2, §5, §6):

* ``0 <= prim < n_tri``: triangle ``prim`` (Möller–Trumbore, :mod:`raylab.geometry.triangle`);
* ``n_tri <= prim < n_tri + n_sph``: sphere ``prim − n_tri`` (:mod:`raylab.geometry.sphere`);
* ``n_tri + n_sph <= prim``: signed-distance object ``prim − n_tri − n_sph``
  (:mod:`raylab.geometry.sdf`, sphere tracing).

The BVH stores these ids in its leaves and calls :func:`intersect_prim` on them; integrators call
:func:`surface_at` once per accepted hit. :func:`prim_bounds` gives the boxes the BVH is built
over. Triangles come first so the common case is the first branch.

The kernels that take the whole scene are compiled with ``_nrt=False`` (no reference counting of
the scene's ~30 arrays on every call; see :mod:`raylab.accel.bvh`).
"""
import math
from typing import NamedTuple

import numpy as np

from numba.extending import overload

from raylab._jit import njit
from raylab.geometry.sdf import intersect_sdf_prim, sdf_prim_normal
from raylab.geometry.sphere import intersect_sphere, sphere_area, sphere_surface
from raylab.geometry.triangle import intersect_triangle_mt, intersect_triangle_watertight
from raylab.scene.arrays import skips_sdf


@njit(inline="always")
def _row3(a, i):
    return (a[i, 0], a[i, 1], a[i, 2])


@njit(inline="always")
def intersect_triangle_row(scene, i, o, d, tmin, tmax):
    """Möller–Trumbore against triangle row ``i`` of ``scene`` (the BVH's inner loop)."""
    return intersect_triangle_mt(o, d, _row3(scene.tri_p0, i), _row3(scene.tri_e1, i),
                                 _row3(scene.tri_e2, i), tmin, tmax)


@njit(inline="always")
def intersect_triangle_row_watertight(scene, i, o, d, tmin, tmax):
    """Watertight test (Woop et al. 2013) against triangle row ``i``.

    The vertices are rebuilt as p1 = p0 + e1, p2 = p0 + e2 from the stored edges; two triangles
    sharing an edge then see bitwise identical edge vertices only when those sums reproduce the
    mesh's vertices exactly (true whenever p1 − p0 is exact, e.g. for vertices on a dyadic grid
    or Sterbenz-close coordinates). That is the condition for the no-leak guarantee.
    """
    p0 = _row3(scene.tri_p0, i)
    e1 = _row3(scene.tri_e1, i)
    e2 = _row3(scene.tri_e2, i)
    p1 = (p0[0] + e1[0], p0[1] + e1[1], p0[2] + e1[2])
    p2 = (p0[0] + e2[0], p0[1] + e2[1], p0[2] + e2[2])
    return intersect_triangle_watertight(o, d, p0, p1, p2, tmin, tmax)


@njit(_nrt=True)
def _sdf_hit(scene, k, o, d, tmin, tmax):
    # The SDF interpreter allocates scratch stacks, so it runs with the Numba runtime even when
    # called from the runtime-free traversal (an explicit _nrt=True is not inherited from callers).
    return intersect_sdf_prim(scene, k, o, d, tmin, tmax)


@njit(_nrt=True)
def _sdf_normal_kernel(scene, k, p):
    return sdf_prim_normal(scene, k, p)


def _sdf_normal(scene, k, p):
    """Normal of SDF object ``k`` at ``p``; a :class:`~raylab.scene.arrays.SceneArraysNoSDF` compiles
    none of the SDF code (it has no prim ids past its spheres, so the NaN it gets is unreachable)."""
    return _sdf_normal_kernel(scene, k, p)


@overload(_sdf_normal, inline="always")
def _ov_sdf_normal(scene, k, p):
    if skips_sdf(scene):
        return lambda scene, k, p: (np.nan, np.nan, np.nan)
    return _sdf_normal


class SdfView(NamedTuple):
    """The three SDF fields of a scene: what :func:`raylab.geometry.sdf.intersect_sdf_prim` reads.

    Hot kernels pass this small tuple instead of the whole scene (a Numba call passes a
    NamedTuple argument by value, field by field: ~250 machine words for a SceneArrays).
    """
    sdf_code: np.ndarray
    sdf_lo: np.ndarray
    sdf_hi: np.ndarray


@njit(inline="always")
def sdf_view(scene):
    """:class:`SdfView` of a scene (inside kernels)."""
    return SdfView(scene.sdf_code, scene.sdf_lo, scene.sdf_hi)


@njit(_nrt=False)
def intersect_sdf_view(sdf, k, o, d, tmin, tmax):
    """SDF object ``k`` of an :class:`SdfView` (sphere tracing, :func:`raylab.geometry.sdf.intersect_sdf_prim`)."""
    return _sdf_hit(sdf, k, o, d, tmin, tmax)


@njit(_nrt=False)
def intersect_nontri(sph_c, sph_r, sdf, k, o, d, tmin, tmax):
    """Sphere ``k`` (k < n_sph) or SDF object ``k − n_sph`` — a non-triangle primitive, by arrays.

    ``k = prim − n_tri``; ``sdf`` is an :class:`SdfView`. Returns ``(hit, t, 0, 0)``. For the
    BVH's inner loop, which does not carry the whole scene.
    """
    if k < sph_c.shape[0]:
        h, t = intersect_sphere(o, d, (sph_c[k, 0], sph_c[k, 1], sph_c[k, 2]), sph_r[k], tmin, tmax)
        return h, t, 0.0, 0.0
    h, t = _sdf_hit(sdf, k - sph_c.shape[0], o, d, tmin, tmax)
    return h, t, 0.0, 0.0


@njit(inline="always")
def _intersect_other(scene, prim, o, d, tmin, tmax):
    """Spheres and SDF objects (prim >= n_tri)."""
    k = prim - scene.tri_p0.shape[0]
    if k < scene.sph_c.shape[0]:
        h, t = intersect_sphere(o, d, _row3(scene.sph_c, k), scene.sph_r[k], tmin, tmax)
        return h, t, 0.0, 0.0
    h, t = _sdf_hit(scene, k - scene.sph_c.shape[0], o, d, tmin, tmax)
    return h, t, 0.0, 0.0


@njit(_nrt=False)
def intersect_prim(scene, prim, o, d, tmin, tmax):
    """Intersect the ray o + t·d, t in [tmin, tmax], with primitive ``prim`` of ``scene``.

    Returns
    -------
    (hit, t, b1, b2)
        ``b1, b2`` are the barycentrics of p1, p2 for triangles and 0 for other primitives.

    Notes
    -----
    Triangles use Möller–Trumbore (Lecture §2), spheres the Ray Tracing Gems ch. 7 quadratic,
    SDF objects sphere tracing (§5, :func:`raylab.geometry.sdf.intersect_sdf_prim`).
    """
    if prim < scene.tri_p0.shape[0]:
        return intersect_triangle_row(scene, prim, o, d, tmin, tmax)
    return _intersect_other(scene, prim, o, d, tmin, tmax)


@njit(_nrt=False)
def intersect_prim_watertight(scene, prim, o, d, tmin, tmax):
    """:func:`intersect_prim` with the watertight triangle test (no leaks through shared edges)."""
    if prim < scene.tri_p0.shape[0]:
        return intersect_triangle_row_watertight(scene, prim, o, d, tmin, tmax)
    return _intersect_other(scene, prim, o, d, tmin, tmax)


@njit(_nrt=False)
def surface_at(scene, prim, o, d, t, b1, b2):
    """Surface data at the hit (prim, t, b1, b2) of the ray o + t·d.

    Returns
    -------
    p : 3-tuple
        Hit point. Triangles: p0 + b1·e1 + b2·e2 (from the barycentrics, not o + t·d, so the
        error is a few ulps of the vertex coordinates however far the ray came from); spheres:
        re-projected onto the sphere; SDF: o + t·d.
    ng : 3-tuple
        Stored unit geometric normal (triangles: ``tri_ng``, already negated for flipped
        meshes; spheres: outward, inward if ``sph_flip``; SDF: the normalised gradient). Not
        flipped toward the ray.
    ns : 3-tuple
        Unit shading normal on the same side as ``ng`` (triangles: barycentric blend of
        ``tri_n``; others: ``ng``).
    uv : 2-tuple
        Interpolated ``tri_uv`` for triangles, Mitsuba's (φ/2π, θ/π) for spheres, (0, 0) for SDF.
    """
    nt = scene.tri_p0.shape[0]
    if prim < nt:
        i = prim
        b0 = 1.0 - b1 - b2
        p0 = _row3(scene.tri_p0, i)
        e1 = _row3(scene.tri_e1, i)
        e2 = _row3(scene.tri_e2, i)
        p = (p0[0] + b1 * e1[0] + b2 * e2[0],
             p0[1] + b1 * e1[1] + b2 * e2[1],
             p0[2] + b1 * e1[2] + b2 * e2[2])
        ng = _row3(scene.tri_ng, i)
        vn = scene.tri_n
        sx = b0 * vn[i, 0, 0] + b1 * vn[i, 1, 0] + b2 * vn[i, 2, 0]
        sy = b0 * vn[i, 0, 1] + b1 * vn[i, 1, 1] + b2 * vn[i, 2, 1]
        sz = b0 * vn[i, 0, 2] + b1 * vn[i, 1, 2] + b2 * vn[i, 2, 2]
        ln = math.sqrt(sx * sx + sy * sy + sz * sz)
        if ln > 0.0 and math.isfinite(ln):
            ns = (sx / ln, sy / ln, sz / ln)
            if ns[0] * ng[0] + ns[1] * ng[1] + ns[2] * ng[2] < 0.0:
                ns = (-ns[0], -ns[1], -ns[2])
        else:
            ns = ng
        tuv = scene.tri_uv
        uv = (b0 * tuv[i, 0, 0] + b1 * tuv[i, 1, 0] + b2 * tuv[i, 2, 0],
              b0 * tuv[i, 0, 1] + b1 * tuv[i, 1, 1] + b2 * tuv[i, 2, 1])
        return p, ng, ns, uv
    k = prim - nt
    if k < scene.sph_c.shape[0]:
        p, n, uv = sphere_surface(_row3(scene.sph_c, k), scene.sph_r[k], scene.sph_flip[k] != 0, o, d, t)
        return p, n, n, uv
    p = (o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2])
    n = _sdf_normal(scene, k - scene.sph_c.shape[0], p)
    return p, n, n, (0.0, 0.0)


@njit(_nrt=False)
def prim_area(scene, prim):
    """Surface area of ``prim``: |e1 × e2|/2 for triangles, 4πr² for spheres.

    SDF objects have no closed-form area and cannot be area emitters; their area is reported
    as 0.0.
    """
    nt = scene.tri_p0.shape[0]
    if prim < nt:
        e1 = _row3(scene.tri_e1, prim)
        e2 = _row3(scene.tri_e2, prim)
        cx = e1[1] * e2[2] - e1[2] * e2[1]
        cy = e1[2] * e2[0] - e1[0] * e2[2]
        cz = e1[0] * e2[1] - e1[1] * e2[0]
        return 0.5 * math.sqrt(cx * cx + cy * cy + cz * cz)
    k = prim - nt
    if k < scene.sph_c.shape[0]:
        return sphere_area(scene.sph_r[k])
    return 0.0


def _outward(lo, hi, ulps=2):
    """Widen boxes by a few ulps so that they contain the exact primitive (rounded vertices)."""
    for _ in range(ulps):
        lo = np.nextafter(lo, -np.inf)
        hi = np.nextafter(hi, np.inf)
    return lo, hi


def _f64(a, shape_tail, name):
    a = np.ascontiguousarray(a, dtype=np.float64)
    if a.ndim != 1 + len(shape_tail) or a.shape[1:] != shape_tail:
        raise ValueError(f"prim_bounds: {name} must have shape (N, {', '.join(map(str, shape_tail))}), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"prim_bounds: {name} contains NaN or inf")
    return a


def prim_bounds(tri_p0, tri_e1, tri_e2, sph_c=None, sph_r=None, sdf_lo=None, sdf_hi=None):
    """Axis-aligned boxes of all primitives in prim-id order (triangles, spheres, SDFs).

    Parameters
    ----------
    tri_p0, tri_e1, tri_e2 : (T, 3) array_like
        Triangles as stored in :class:`~raylab.scene.arrays.SceneArrays`.
    sph_c, sph_r : (S, 3), (S,) array_like, optional
        Sphere centres and radii.
    sdf_lo, sdf_hi : (D, 3) array_like, optional
        World bounds of the SDF objects.

    Returns
    -------
    lo, hi : (T + S + D, 3) float64
        Boxes widened outward by 2 ulps, so they contain the triangle that Möller–Trumbore
        actually intersects (p0 + u·e1 + v·e2 with rounded p0 + e1) — the BVH's box tests must
        never reject a ray that the exact primitive test would accept.

    Raises
    ------
    ValueError
        On wrong shapes, non-finite coordinates or negative radii.
    """
    p0 = _f64(tri_p0, (3,), "tri_p0")
    e1 = _f64(tri_e1, (3,), "tri_e1")
    e2 = _f64(tri_e2, (3,), "tri_e2")
    if not (p0.shape == e1.shape == e2.shape):
        raise ValueError(f"prim_bounds: tri_p0 {p0.shape}, tri_e1 {e1.shape}, tri_e2 {e2.shape} differ")
    p1 = p0 + e1
    p2 = p0 + e2
    los = [np.minimum(np.minimum(p0, p1), p2)]
    his = [np.maximum(np.maximum(p0, p1), p2)]
    if sph_c is not None and len(sph_c):
        c = _f64(sph_c, (3,), "sph_c")
        r = np.ascontiguousarray(sph_r, dtype=np.float64).reshape(-1)
        if r.shape[0] != c.shape[0] or not np.all(np.isfinite(r)) or np.any(r <= 0):
            raise ValueError(f"prim_bounds: sph_r must be {c.shape[0]} finite positive radii")
        los.append(c - r[:, None])
        his.append(c + r[:, None])
    if sdf_lo is not None and len(sdf_lo):
        slo = _f64(sdf_lo, (3,), "sdf_lo")
        shi = _f64(sdf_hi, (3,), "sdf_hi")
        if slo.shape != shi.shape or np.any(slo > shi):
            raise ValueError("prim_bounds: sdf_lo/sdf_hi must have equal shapes and lo <= hi")
        los.append(slo)
        his.append(shi)
    lo, hi = _outward(np.concatenate(los), np.concatenate(his))
    return np.ascontiguousarray(lo), np.ascontiguousarray(hi)


def scene_prim_bounds(scene):
    """:func:`prim_bounds` of every primitive of a :class:`~raylab.scene.arrays.SceneArrays`."""
    return prim_bounds(scene.tri_p0, scene.tri_e1, scene.tri_e2, scene.sph_c, scene.sph_r,
                       scene.sdf_lo, scene.sdf_hi)
