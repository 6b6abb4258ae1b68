"""Ray–box (slab) tests shared by the BVH, the kd-tree and the grid (Lecture §6).

The slab test intersects the ray o + t·d with the three pairs of planes that bound an axis-aligned
box: on axis k the ray is between the planes for t in [(lo_k − o_k)/d_k, (hi_k − o_k)/d_k]
(swapped if d_k < 0), and the box is hit when the three intervals and [tmin, tmax] overlap.

Two details make it robust:

* **No NaN for zero direction components.** ``1/d_k`` is inf when d_k = 0, and
  (lo_k − o_k)·inf is NaN when the origin lies on the plane. :func:`safe_inv_dir` replaces a
  zero (or subnormal) component by ±1e-300 before inverting, so the inverse is finite and no
  product is 0·inf; and a ray parallel to axis k's slabs (:func:`zero_mask`) is decided by
  comparing o_k with the slab — inside (boundary included) for all t, or for none. Taking
  (b − o)·inv there instead would make a ray that runs *along* a box face leave the box at t = 0.
* **No false misses from rounding.** Each t computed as (b − o)·inv carries a relative error of
  at most γ₃ (three rounded operations including the inverse); Ize's fix scales the far
  distance by 1 + 2γ₃ so that the computed interval always contains the exact one, and a ray
  that grazes a box, or passes through the shared face of two sibling boxes, is never lost.

References
----------
.. [1] T. Ize, "Robust BVH Ray Traversal", JCGT 2(2), 2013.
.. [2] A. Williams et al., "An Efficient and Robust Ray–Box Intersection Algorithm", JGT 10(1), 2005.
.. [3] M. Pharr, W. Jakob, G. Humphreys, PBRT 4th ed., §6.1.2 (Bounds3::IntersectP) and §6.8.
"""
import math

from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from raylab._jit import njit
# the stack and pointer helpers used to live here (old import path); raylab.core.intrinsics has them
from raylab.core.intrinsics import data_ptr, data_ptr_f32, prefetch, stack_f64, stack_i32, stack_i64

__all__ = ["GAMMA3", "FAR_SCALE", "TINY_DIR", "safe_inv_dir", "zero_mask", "ray_box", "ray_box_flat", "ray_box_tuple",
           "ray_box4", "ray_box4_interval",
           "data_ptr", "data_ptr_f32", "prefetch", "stack_f64", "stack_i32", "stack_i64"]

GAMMA3 = 3.0 * 2.0 ** -53 / (1.0 - 3.0 * 2.0 ** -53)
FAR_SCALE = 1.0 + 2.0 * GAMMA3     # Ize 2013: t_far·(1 + 2γ₃) encloses the exact slab interval
TINY_DIR = 1e-300                  # replaces zero direction components before inversion


@njit(inline="always")
def _safe_inv(x):
    if abs(x) < 1e-300:
        # keep the sign of a signed zero so that the ordering of the planes stays consistent
        return 1.0 / math.copysign(1e-300, x)
    return 1.0 / x


@njit(inline="always")
def safe_inv_dir(d):
    """Componentwise 1/d that is finite for every component (±1e300 for a zero component).

    Notes
    -----
    With a finite inverse, (b − o)·inv is never 0·inf, so the slab tests below cannot produce NaN.
    The zero components themselves are handled by :func:`zero_mask` (an origin *on* a slab plane
    would otherwise get the exit distance (b − o)·inv = 0).
    """
    return (_safe_inv(d[0]), _safe_inv(d[1]), _safe_inv(d[2]))


@njit(inline="always")
def zero_mask(d):
    """Bit k set when |d_k| < 1e-300 (the ray is parallel to the slabs of axis k)."""
    m = 0
    if abs(d[0]) < 1e-300:
        m |= 1
    if abs(d[1]) < 1e-300:
        m |= 2
    if abs(d[2]) < 1e-300:
        m |= 4
    return m


@njit(inline="always")
def _slab(lo, hi, ok, ik, zero):
    """(t_near, t_far) of one slab; a parallel ray is inside for all t or for none."""
    if zero:
        if ok >= lo and ok <= hi:
            return -math.inf, math.inf
        return math.inf, -math.inf
    a = (lo - ok) * ik
    b = (hi - ok) * ik
    return min(a, b), max(a, b)


@njit(inline="always")
def ray_box(lo, hi, i, o, inv, zmask, tmin, tmax):
    """Slab test of the ray against box ``i`` of the (N, 3) arrays ``lo``/``hi``.

    Parameters
    ----------
    lo, hi : (N, 3) float64
        Box corners.
    i : int
        Row.
    o, inv : 3-tuples
        Ray origin and :func:`safe_inv_dir` of its direction.
    zmask : int
        :func:`zero_mask` of the direction (0 for almost every ray: the fast path).
    tmin, tmax : float
        Parametric range of the ray.

    Returns
    -------
    (hit, t_near) : (bool, float)
        ``t_near`` is the entry distance clamped to ``tmin`` (meaningful only when hit).

    Notes
    -----
    Boxes are closed: a ray on a face counts as inside. Robust (Ize 2013): the far distances
    are scaled by 1 + 2γ₃, so every box the exact ray meets is reported; NaN-free because ``inv``
    is finite and zero direction components are decided by comparing the origin with the slab.
    """
    if zmask == 0:
        ax = (lo[i, 0] - o[0]) * inv[0]
        bx = (hi[i, 0] - o[0]) * inv[0]
        ay = (lo[i, 1] - o[1]) * inv[1]
        by = (hi[i, 1] - o[1]) * inv[1]
        az = (lo[i, 2] - o[2]) * inv[2]
        bz = (hi[i, 2] - o[2]) * inv[2]
        t0 = max(max(min(ax, bx), min(ay, by)), max(min(az, bz), tmin))
        t1 = min(min(max(ax, bx), max(ay, by)), max(az, bz)) * FAR_SCALE
        t1 = min(t1, tmax)
        return t0 <= t1, t0
    nx, fx = _slab(lo[i, 0], hi[i, 0], o[0], inv[0], zmask & 1)
    ny, fy = _slab(lo[i, 1], hi[i, 1], o[1], inv[1], zmask & 2)
    nz, fz = _slab(lo[i, 2], hi[i, 2], o[2], inv[2], zmask & 4)
    t0 = max(max(nx, ny), max(nz, tmin))
    t1 = min(min(min(fx, fy), fz) * FAR_SCALE, tmax)
    return t0 <= t1, t0


@njit(inline="always")
def ray_box_flat(lof, hif, j, o, inv, zmask, tmin, tmax):
    """:func:`ray_box` on flattened (3N,) corner arrays, box starting at element ``j`` (= 3·row).

    The BVH traversal indexes its node arrays through flat views with unsigned indices: that
    spares the stride multiplications and negative-index wraparound of 2-D indexing (≈15 % of a
    node visit).
    """
    if zmask == 0:
        ax = (lof[j] - o[0]) * inv[0]
        bx = (hif[j] - o[0]) * inv[0]
        ay = (lof[j + 1] - o[1]) * inv[1]
        by = (hif[j + 1] - o[1]) * inv[1]
        az = (lof[j + 2] - o[2]) * inv[2]
        bz = (hif[j + 2] - o[2]) * inv[2]
        t0 = max(max(min(ax, bx), min(ay, by)), max(min(az, bz), tmin))
        t1 = min(min(max(ax, bx), max(ay, by)), max(az, bz)) * FAR_SCALE
        t1 = min(t1, tmax)
        return t0 <= t1, t0
    nx, fx = _slab(lof[j], hif[j], o[0], inv[0], zmask & 1)
    ny, fy = _slab(lof[j + 1], hif[j + 1], o[1], inv[1], zmask & 2)
    nz, fz = _slab(lof[j + 2], hif[j + 2], o[2], inv[2], zmask & 4)
    t0 = max(max(nx, ny), max(nz, tmin))
    t1 = min(min(min(fx, fy), fz) * FAR_SCALE, tmax)
    return t0 <= t1, t0


@njit(inline="always")
def ray_box_tuple(blo, bhi, o, inv, zmask, tmin, tmax):
    """:func:`ray_box` for a single box given as two 3-tuples; returns (hit, t_near, t_far).

    ``t_far`` is the robustly enlarged exit distance clamped to ``tmax``.
    """
    nx, fx = _slab(blo[0], bhi[0], o[0], inv[0], zmask & 1)
    ny, fy = _slab(blo[1], bhi[1], o[1], inv[1], zmask & 2)
    nz, fz = _slab(blo[2], bhi[2], o[2], inv[2], zmask & 4)
    t0 = max(max(nx, ny), max(nz, tmin))
    t1 = min(min(min(fx, fy), fz) * FAR_SCALE, tmax)
    return t0 <= t1, t0, t1


# ---- four boxes at once (SIMD) --------------------------------------------------------------------

def _box4_codegen(interval):
    """LLVM IR of :func:`ray_box4` (``interval=False``: args ``o, inv``) and of
    :func:`ray_box4_interval` (``True``: args ``o_entry, o_exit, inv_lo, inv_hi``)."""

    def codegen(context, builder, signature, args):
        pf, base, near, far = args[:4]
        tmin, tmax = args[-2:]
        i32 = ir.IntType(32)
        f64 = ir.DoubleType()
        v4f = ir.VectorType(ir.FloatType(), 4)
        v4d = ir.VectorType(f64, 4)
        undef = ir.Constant(v4d, ir.Undefined)
        lane0 = ir.Constant(ir.VectorType(i32, 4), [0, 0, 0, 0])
        zero = ir.Constant(v4d, [0.0] * 4)

        def splat(x):
            return builder.shuffle_vector(builder.insert_element(undef, x, ir.Constant(i32, 0)), undef, lane0)

        def dist(rows, axis, entry):
            p = builder.gep(pf, [builder.add(base, builder.extract_value(rows, axis))])
            plane = builder.fpext(builder.load(builder.bitcast(p, v4f.as_pointer()), align=4), v4d)
            if not interval:
                o, inv = args[4:6]
                return builder.fmul(builder.fsub(plane, splat(builder.extract_value(o, axis))),
                                    splat(builder.extract_value(inv, axis)))
            o_entry, o_exit, inv_lo, inv_hi = args[4:8]
            v = builder.fsub(plane, splat(builder.extract_value(o_entry if entry else o_exit, axis)))
            lo = splat(builder.extract_value(inv_lo, axis))
            hi = splat(builder.extract_value(inv_hi, axis))
            pos = builder.fcmp_ordered(">=", v, zero)
            # the smallest entry / largest exit distance over the packet's inverse directions
            return builder.fmul(v, builder.select(pos, lo, hi) if entry else builder.select(pos, hi, lo))

        def vmax(a, b):
            return builder.select(builder.fcmp_ordered(">", a, b), a, b)

        def vmin(a, b):
            return builder.select(builder.fcmp_ordered("<", a, b), a, b)

        t0 = vmax(vmax(dist(near, 0, True), dist(near, 1, True)), vmax(dist(near, 2, True), splat(tmin)))
        t1 = vmin(vmin(dist(far, 0, False), dist(far, 1, False)), dist(far, 2, False))
        t1 = vmin(builder.fmul(t1, splat(ir.Constant(f64, FAR_SCALE))), splat(tmax))
        hit = builder.fcmp_ordered("<=", t0, t1)
        mask = builder.zext(builder.bitcast(hit, ir.IntType(4)), ir.IntType(64))
        tn = [builder.extract_element(t0, ir.Constant(i32, k)) for k in range(4)]
        tup = context.make_tuple(builder, signature.return_type.types[1], tn)
        return context.make_tuple(builder, signature.return_type, [mask, tup])

    return codegen


_BOX4_RESULT = types.Tuple((types.int64, types.UniTuple(types.float64, 4)))


@intrinsic
def ray_box4(typingctx, pf, base, near, far, o, inv, tmin, tmax):
    """Slab test of one ray against the 4 boxes of a BVH4 node, in 4-wide SIMD.

    ``pf[base:base + 24]`` holds the boxes as float32 structure-of-arrays rows
    ``lo_x[4], hi_x[4], lo_y[4], hi_y[4], lo_z[4], hi_z[4]``; ``near``/``far`` are 3-tuples of
    row offsets (``near[k]`` is the lo row of axis k when d_k ≥ 0, else the hi row, so
    ``(plane − o_k)·inv_k`` is the entry distance without a min/max per slab — Williams et al.
    2005). Returns ``(mask, (t0, t1, t2, t3))``: bit i of ``mask`` is set when box i is hit,
    ``t_i`` its entry distance clamped to ``tmin``.

    Same arithmetic as :func:`ray_box` (float64, the far distance scaled by 1 + 2γ₃, Ize 2013),
    for rays whose direction has no zero component (``zero_mask(d) == 0``; the caller uses the
    scalar :func:`_slab` otherwise). Numba has no vector types, so this is written directly in
    LLVM IR: LLVM's vectorisers do not turn the equivalent scalar loop into SIMD code (measured),
    and the vector form made the BVH4 traversal 1.15–1.3× faster on the 1.31 M-triangle sphere.
    """
    return _BOX4_RESULT(pf, base, near, far, o, inv, tmin, tmax), _box4_codegen(False)


@intrinsic
def ray_box4_interval(typingctx, pf, base, near, far, o_entry, o_exit, inv_lo, inv_hi, tmin, tmax):
    """:func:`ray_box4` for a packet of rays at once: bit i is set when *some* ray of the packet
    may hit box i, ``t_i`` is at most the entry distance of every ray (interval arithmetic over
    the packet's bounds; the frustum test of packet tracers, Wald et al. 2001, Reshetov et al. 2005).

    The rays share the sign of each direction component (so ``near``/``far`` are common);
    ``inv_lo``/``inv_hi`` bound their inverse directions per axis, ``o_entry``/``o_exit`` are the
    origin bounds that minimise the entry and maximise the exit distance (the upper origin bound
    on axes with d > 0, the lower one on the others, and the reverse). Each distance is
    ``(plane − o)·inv`` with the extreme o and inv, rounded exactly like one ray's in
    :func:`ray_box4`; rounding is monotone, so the packet's entry is at most, and its exit at
    least, what each ray computes: a box that any ray's own test hits is hit here.
    """
    sig = _BOX4_RESULT(pf, base, near, far, o_entry, o_exit, inv_lo, inv_hi, tmin, tmax)
    return sig, _box4_codegen(True)
