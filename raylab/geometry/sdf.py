"""Signed distance functions and distance-aided ray marching (sphere tracing).

Lecture §5 ("Функции расстояния, D = f(x, y, z), Distance-Aided Ray Marching"): a surface is
the zero set of a function ``f`` that bounds the distance to it, ``|f(p)| <= dist(p, surface)``;
a ray advances by ``f`` because the ball of that radius around the current point holds no
surface [Hart96]. Everything a ray marcher needs is here:

* distance kernels of the analytic shapes (sphere, box, rounded box, torus, plane, capsule),
  the operators (union = min, intersection = max, subtraction, smooth union, rounding, shells,
  domain repetition, affine transforms) [Hart96, Quilez] and two fractal distance
  estimators, the power-8 Mandelbulb and the Menger sponge;
* an *encoding* of an SDF object as one flat float64 row: a postfix program of opcodes and
  parameters that :func:`sdf_eval` interprets with fixed-size value and point stacks (no
  recursion, no objects), so SDF objects live in :class:`~raylab.scene.arrays.SceneArrays`
  beside triangles and spheres (``sdf_code``, ``sdf_lo``, ``sdf_hi``) and every integrator can
  hit them through the BVH (:func:`intersect_sdf_prim`, :func:`sdf_prim_normal`);
* sphere tracing with a documented stopping rule and optional over-relaxation [Keinert14]
  (:func:`sphere_trace`), normals from the gradient (central differences or the tetrahedral
  stencil), Quilez's soft-shadow estimate ``min k*h/t`` (:func:`soft_shadow`) and its
  two-sided variant (:func:`soft_shadow_smooth`);
* a debug check that catches a distance function that is *not* a bound (an overshooting step
  or a Lipschitz constant above 1) and reports it as :class:`SDFBoundError` instead of
  rendering garbage (:func:`check_sdf`, the ``debug=True`` encoding, :func:`raise_on_violations`).

Python constructors build a small expression tree and validate it::

    from raylab.geometry import sdf
    obj = sdf.smooth_union(sdf.sphere(1.0), sdf.translate(sdf.box((0.5, 0.5, 0.5)), (1, 0, 0)), k=0.3)
    row, lo, hi = obj.encode()          # validated, bounded, checked (raises SDFBoundError if not a bound)

Row layout (``SDF_HEADER`` = 18 header words, then the program)
------------------------------------------------------------------
=====  =================================================================================
word   meaning
=====  =================================================================================
0      ``n``: number of words used (header + program); words ``n..K-1`` are padding (0)
1      value-stack depth the program needs (<= ``SDF_STACK``)
2      point-stack depth the program needs (<= ``SDF_PSTACK``)
3      ``eps_rel``: relative hit epsilon (see the stopping rule)
4      ``eps_abs``: absolute hit epsilon
5      ``max_steps``: step bound of the march
6      ``omega``: over-relaxation factor in [1, 2) (1 = plain sphere tracing) [Keinert14]
7      normal stencil: 0 central differences (6 evaluations), 1 tetrahedral (4)
8      ``normal_h``: finite-difference step of the normal
9      debug flag: 1 = check every step for a Lipschitz violation while rendering
10     Lipschitz tolerance of the debug check (relative, e.g. 1e-3)
11     violation counter (written by the kernels in debug mode; read by :func:`raise_on_violations`)
12-14  point of the first recorded violation
15     worst observed ratio ``|f(q) - f(p)| / |q - p|`` (> 1 means not a bound)
16     slack ``kappa`` of the debug checks, in units of the hit tolerance ``eps(t)``
17     format version (1)
18..   the program: opcodes (``OP_*``) each followed by its parameters
=====  =================================================================================

A row has any length ``K >= n``; :meth:`SDF.encode` returns ``max(SDF_ROW, n)`` words and
:func:`stack_rows` zero-pads rows of different lengths into one ``(D, K)`` table (a zero word
is ``OP_END``, so padding ends the program).

Program semantics. Leaves push the distance of a shape at the *current point* (the top of the
point stack); binary operators pop two values and push one; ``OP_PUSH_AFFINE`` /
``OP_PUSH_REPEAT`` push a transformed point before the operand's code, and the matching
``OP_POP_*`` after it pops the point and corrects the value (the Lipschitz factor of an affine
map; a repetition jumps back and reruns its operand in the neighbour cells, keeping the
minimum). Parameters per opcode:

=================  ====================================================================
``OP_SPHERE``      r
``OP_BOX``         half extents bx, by, bz
``OP_ROUNDBOX``    half extents bx, by, bz (of the rounded box), corner radius r
``OP_TORUS``       R (ring radius, in the xz plane), r (tube radius); axis y
``OP_PLANE``       unit normal nx, ny, nz, offset h (surface n.p = h, solid below)
``OP_CAPSULE``     a (3), b (3), r
``OP_MANDELBULB``  power, iterations, bailout
``OP_MENGER``      iterations (sponge in [-1, 1]^3)
``OP_UNION``       -- (min)
``OP_INTERSECT``   -- (max)
``OP_SUBTRACT``    -- (max(a, -b): a minus b)
``OP_SMOOTH_UNION`` k (polynomial smooth min [Quilez])
``OP_ROUND``       r (f - r)
``OP_SHELL``       thickness w (|f| - w)
``OP_SCALE_DIST``  c (c * f: c <= 1 keeps a bound, c > 1 breaks it; for the debug demos)
``OP_PUSH_AFFINE`` inverse linear part (9, row-major), translation (3): q = A^-1 (p - t)
``OP_POP_AFFINE``  sigma_min(A): f = sigma_min(A) * f_child(q)
``OP_PUSH_REPEAT`` period (3; 0 = no repetition on that axis), half count (3; -1 = infinite)
``OP_POP_REPEAT``  period (3), half count (3); jumps back to run the operand for each
                   neighbour cell (2^k runs for k repeated axes)
=================  ====================================================================

Stopping rule of the march
--------------------------
At ray parameter ``t`` the hit tolerance is ``eps(t) = eps_abs + eps_rel * t``: it grows with
the distance like a pixel's footprint (cone) so far surfaces do not cost more steps than
they are worth [Hart96 §4; Keinert14 §3]. The march reports a hit when the (signed, side-
corrected) distance drops below ``eps(t)``, a miss when ``t`` leaves ``[t0, t1]`` (the ray
interval clipped to the object's box) or after ``max_steps`` evaluations (Hart's step bound;
counted as a miss). A hit is then refined by at most two safeguarded Newton steps along the
ray, so a hit point lies on the surface to about 1e-8 for smooth surfaces (a refinement that
does not reduce ``|f|`` is rejected). A ray whose origin lies on the surface (``|f(o)| <
eps``, e.g. a reflected, refracted or shadow ray spawned there) first marches off the
surface on the side it is heading into, with a minimum step of ``eps``, before hits count.
Over-relaxation steps ``omega * f``; when the unbounding spheres of two successive points do
not overlap (``|f_i| + |f_{i-1}| < step``) the step could have jumped a surface, so the march
returns to the last safe point, takes the plain step and continues with ``omega = 1``
[Keinert14, Alg. 1]; with a valid bound the over-relaxed march therefore never skips a
surface either.

References
----------
.. [Hart96] J. C. Hart, "Sphere tracing: a geometric method for the antialiased ray tracing of
   implicit surfaces", The Visual Computer 12(10), 1996.
.. [Keinert14] B. Keinert, H. Schaefer, J. Korndoerfer, U. Ganse, M. Stamminger, "Enhanced
   sphere tracing", STAG 2014.
.. [Quilez] I. Quilez, "distance functions", "smooth minimum", "soft shadows in raymarched SDFs"
   (iquilezles.org/articles), 2008-2020.
.. [Hart89] J. C. Hart, D. J. Sandin, L. H. Kauffman, "Ray tracing deterministic 3-D fractals",
   SIGGRAPH 1989 (distance estimators of fractals).
"""
import math

import numpy as np

from raylab._jit import njit

# ---- row layout -------------------------------------------------------------------------
SDF_HEADER = 18
SDF_VERSION = 1
SDF_ROW = 64
SDF_STACK = 32      # value stack size of the interpreter
SDF_PSTACK = 16     # point stack size of the interpreter

H_N, H_VDEPTH, H_PDEPTH, H_EPS_REL, H_EPS_ABS, H_MAX_STEPS, H_OMEGA = 0, 1, 2, 3, 4, 5, 6
H_NORMAL_MODE, H_NORMAL_H, H_DEBUG, H_LIP_TOL, H_VIOL_COUNT, H_VIOL_P, H_VIOL_RATIO = 7, 8, 9, 10, 11, 12, 15
H_SLACK, H_VERSION = 16, 17

# ---- opcodes ----------------------------------------------------------------------------
OP_END = 0
OP_SPHERE = 1
OP_BOX = 2
OP_ROUNDBOX = 3
OP_TORUS = 4
OP_PLANE = 5
OP_CAPSULE = 6
OP_MANDELBULB = 7
OP_MENGER = 8
OP_UNION = 20
OP_INTERSECT = 21
OP_SUBTRACT = 22
OP_SMOOTH_UNION = 23
OP_ROUND = 24
OP_SHELL = 25
OP_SCALE_DIST = 26
OP_PUSH_AFFINE = 40
OP_POP_AFFINE = 41
OP_PUSH_REPEAT = 42
OP_POP_REPEAT = 43

# number of parameters after each opcode; (value-stack pops, pushes); point-stack change
_NPARAM = {OP_SPHERE: 1, OP_BOX: 3, OP_ROUNDBOX: 4, OP_TORUS: 2, OP_PLANE: 4, OP_CAPSULE: 7,
           OP_MANDELBULB: 3, OP_MENGER: 1, OP_UNION: 0, OP_INTERSECT: 0, OP_SUBTRACT: 0,
           OP_SMOOTH_UNION: 1, OP_ROUND: 1, OP_SHELL: 1, OP_SCALE_DIST: 1, OP_PUSH_AFFINE: 12,
           OP_POP_AFFINE: 1, OP_PUSH_REPEAT: 6, OP_POP_REPEAT: 6}
_LEAVES = (OP_SPHERE, OP_BOX, OP_ROUNDBOX, OP_TORUS, OP_PLANE, OP_CAPSULE, OP_MANDELBULB, OP_MENGER)
_BINARY = (OP_UNION, OP_INTERSECT, OP_SUBTRACT, OP_SMOOTH_UNION)
_UNARY = (OP_ROUND, OP_SHELL, OP_SCALE_DIST)

STATUS_MISS, STATUS_HIT, STATUS_MAX_STEPS, STATUS_NOT_BOUND = 0, 1, 2, 3

NORMAL_CENTRAL, NORMAL_TETRA = 0, 1


class SDFError(ValueError):
    """An SDF program or parameter is malformed (bad shape parameter, stack too deep, ...)."""


class SDFBoundError(SDFError):
    """The distance function is not a bound: a step overshoots the surface or the Lipschitz
    constant exceeds 1, so sphere tracing would skip surfaces (Lecture §5; [Hart96] §2)."""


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


# =========================================================================================
# Fractal distance estimators  [Hart89; Quilez, "mandelbulb"; "menger fractal"]
# =========================================================================================

@njit
def de_mandelbulb(p, power, iterations, bailout):
    """Distance estimate of the Mandelbulb ``z -> z^power + p`` in spherical coordinates
    (White & Nylander's triplex power), ``0.5 * log(r) * r / dr`` with the running derivative
    ``dr -> power * r^(power-1) * dr + 1`` [Hart89, Quilez].

    Notes
    -----
    An estimate, not a strict bound: :func:`check_sdf` measures its Lipschitz ratio; the
    constructor :func:`mandelbulb` scales it by ``de_scale`` (0.5 by default) so that the
    debug check passes with the default tolerance. Points that never escape get the
    value 0 (the solid of the ``iterations``-step set)."""
    zx = p[0]
    zy = p[1]
    zz = p[2]
    dr = 1.0
    r = math.sqrt(zx * zx + zy * zy + zz * zz)
    escaped = r > bailout
    n_it = int(iterations)
    for _ in range(n_it):
        if escaped:
            break
        if r < 1e-300:
            # z = 0: z^power = 0, so z becomes p again
            zx = p[0]
            zy = p[1]
            zz = p[2]
            dr = 1.0
            r = math.sqrt(zx * zx + zy * zy + zz * zz)
            continue
        theta = math.acos(min(max(zz / r, -1.0), 1.0))
        phi = math.atan2(zy, zx)
        rp1 = r ** (power - 1.0)
        dr = rp1 * power * dr + 1.0
        zr = rp1 * r
        theta *= power
        phi *= power
        st = math.sin(theta)
        zx = zr * st * math.cos(phi) + p[0]
        zy = zr * st * math.sin(phi) + p[1]
        zz = zr * math.cos(theta) + p[2]
        r = math.sqrt(zx * zx + zy * zy + zz * zz)
        escaped = r > bailout
    if not escaped:
        # inside the set of points that survive `iterations` steps: the estimate of a bounded
        # orbit means nothing, and its noise would break the bound, so the solid reads 0
        return 0.0
    return 0.5 * math.log(r) * r / dr


@njit
def de_menger(p, iterations):
    """Signed distance bound of the Menger sponge in ``[-1, 1]^3`` after ``iterations``
    subdivisions: the box intersected with the complements of the cross-shaped holes of
    every level [Quilez, "menger fractal"]. Each level is Lipschitz-1, so is their max."""
    d = sd_box(p, 1.0, 1.0, 1.0)
    s = 1.0
    for _ in range(int(iterations)):
        # a = mod(p*s, 2) - 1 with GLSL's mod (x - 2 floor(x / 2))
        ax = p[0] * s
        ay = p[1] * s
        az = p[2] * s
        ax = ax - 2.0 * math.floor(ax * 0.5) - 1.0
        ay = ay - 2.0 * math.floor(ay * 0.5) - 1.0
        az = az - 2.0 * math.floor(az * 0.5) - 1.0
        s *= 3.0
        rx = abs(1.0 - 3.0 * abs(ax))
        ry = abs(1.0 - 3.0 * abs(ay))
        rz = abs(1.0 - 3.0 * abs(az))
        da = max(rx, ry)
        db = max(ry, rz)
        dc = max(rz, rx)
        c = (min(da, min(db, dc)) - 1.0) / s
        d = max(d, c)
    return d


# =========================================================================================
# The interpreter
# =========================================================================================

@njit
def sdf_eval(code, p, vs, ps):
    """Evaluate the SDF program in ``code`` (one row, layout in the module docstring) at ``p``.

    Parameters
    ----------
    code : float64[K]
        An encoded row (:meth:`SDF.encode`).
    p : 3-tuple
        The point.
    vs : float64[>= code[1]]
        Value-stack scratch.
    ps : float64[>= code[2] + 1, 6]
        Point-stack scratch (:func:`sdf_scratch`).

    Returns
    -------
    float
        The signed distance bound (negative inside).

    Notes
    -----
    A postfix program runs left to right with a value stack and a point stack; no recursion,
    no allocation. Transforms act on the point before their operand's code runs and correct
    the value after it (Lecture §5).
    """
    n = int(code[0])
    pc = SDF_HEADER
    sv = 0
    sp = 0
    ps[0, 0] = p[0]
    ps[0, 1] = p[1]
    ps[0, 2] = p[2]
    while pc < n:
        op = int(code[pc])
        q = (ps[sp, 0], ps[sp, 1], ps[sp, 2])
        if op == OP_SPHERE:
            vs[sv] = sd_sphere(q, code[pc + 1])
            sv += 1
            pc += 2
        elif op == OP_BOX:
            vs[sv] = sd_box(q, code[pc + 1], code[pc + 2], code[pc + 3])
            sv += 1
            pc += 4
        elif op == OP_ROUNDBOX:
            vs[sv] = sd_round_box(q, code[pc + 1], code[pc + 2], code[pc + 3], code[pc + 4])
            sv += 1
            pc += 5
        elif op == OP_TORUS:
            vs[sv] = sd_torus(q, code[pc + 1], code[pc + 2])
            sv += 1
            pc += 3
        elif op == OP_PLANE:
            vs[sv] = sd_plane(q, code[pc + 1], code[pc + 2], code[pc + 3], code[pc + 4])
            sv += 1
            pc += 5
        elif op == OP_CAPSULE:
            vs[sv] = sd_capsule(q, code[pc + 1], code[pc + 2], code[pc + 3],
                                code[pc + 4], code[pc + 5], code[pc + 6], code[pc + 7])
            sv += 1
            pc += 8
        elif op == OP_MANDELBULB:
            vs[sv] = de_mandelbulb(q, code[pc + 1], code[pc + 2], code[pc + 3])
            sv += 1
            pc += 4
        elif op == OP_MENGER:
            vs[sv] = de_menger(q, code[pc + 1])
            sv += 1
            pc += 2
        elif op == OP_UNION:
            sv -= 1
            vs[sv - 1] = min(vs[sv - 1], vs[sv])
            pc += 1
        elif op == OP_INTERSECT:
            sv -= 1
            vs[sv - 1] = max(vs[sv - 1], vs[sv])
            pc += 1
        elif op == OP_SUBTRACT:
            sv -= 1
            vs[sv - 1] = max(vs[sv - 1], -vs[sv])
            pc += 1
        elif op == OP_SMOOTH_UNION:
            sv -= 1
            vs[sv - 1] = op_smooth_union(vs[sv - 1], vs[sv], code[pc + 1])
            pc += 2
        elif op == OP_ROUND:
            vs[sv - 1] = vs[sv - 1] - code[pc + 1]
            pc += 2
        elif op == OP_SHELL:
            vs[sv - 1] = abs(vs[sv - 1]) - code[pc + 1]
            pc += 2
        elif op == OP_SCALE_DIST:
            vs[sv - 1] = vs[sv - 1] * code[pc + 1]
            pc += 2
        elif op == OP_PUSH_AFFINE:
            # q' = A^-1 (q - t)
            x = q[0] - code[pc + 10]
            y = q[1] - code[pc + 11]
            z = q[2] - code[pc + 12]
            ps[sp + 1, 0] = code[pc + 1] * x + code[pc + 2] * y + code[pc + 3] * z
            ps[sp + 1, 1] = code[pc + 4] * x + code[pc + 5] * y + code[pc + 6] * z
            ps[sp + 1, 2] = code[pc + 7] * x + code[pc + 8] * y + code[pc + 9] * z
            sp += 1
            pc += 13
        elif op == OP_POP_AFFINE:
            # |f(A^-1 x) - f(A^-1 y)| <= |x - y| / sigma_min(A): rescale to Lipschitz 1
            vs[sv - 1] = vs[sv - 1] * code[pc + 1]
            sp -= 1
            pc += 2
        elif op == OP_PUSH_REPEAT:
            # fold into the own cell; the operand's code then runs once per combination of
            # "own cell / neighbour on the point's side" over the repeated axes (OP_POP_REPEAT)
            for a in range(3):
                per = code[pc + 1 + a]
                if per > 0.0:
                    ps[sp + 1, a] = q[a] - per * repeat_cell(q[a], per, code[pc + 4 + a])
                else:
                    ps[sp + 1, a] = q[a]
            ps[sp + 1, 3] = 0.0
            ps[sp + 1, 4] = math.inf
            ps[sp + 1, 5] = pc + 7
            sp += 1
            pc += 7
        elif op == OP_POP_REPEAT:
            # the copy nearest to p is in p's cell or in the neighbour cell on p's side of each
            # repeated axis (any farther copy has a translate in a nearer cell that is closer),
            # so the min over these 2^k cells is the distance to all copies: exact and Lipschitz-1
            sv -= 1
            run = min(ps[sp, 4], vs[sv])
            j = int(ps[sp, 3]) + 1
            while j < 8:
                ok = True
                for a in range(3):
                    if (j >> a) & 1:
                        per = code[pc + 1 + a]
                        if not per > 0.0:
                            ok = False
                            break
                        hc = code[pc + 4 + a]
                        pa = ps[sp - 1, a]
                        c = repeat_cell(pa, per, hc)
                        c += 1.0 if pa - per * c >= 0.0 else -1.0
                        if hc >= 0.0 and (c > hc or c < -hc):
                            ok = False
                            break
                if ok:
                    break
                j += 1
            if j < 8:
                for a in range(3):
                    per = code[pc + 1 + a]
                    pa = ps[sp - 1, a]
                    if per > 0.0:
                        c = repeat_cell(pa, per, code[pc + 4 + a])
                        if (j >> a) & 1:
                            c += 1.0 if pa - per * c >= 0.0 else -1.0
                        ps[sp, a] = pa - per * c
                ps[sp, 3] = j
                ps[sp, 4] = run
                pc = int(ps[sp, 5])
            else:
                vs[sv] = run
                sv += 1
                sp -= 1
                pc += 7
        else:
            # OP_END (zero padding) or an unknown word: stop
            break
    return vs[0]


@njit
def sdf_scratch():
    """Allocate the interpreter's value stack and point stack (columns 0-2 the point, 3-5
    the loop state of a repetition: neighbour combination, running minimum, operand pc)."""
    return np.empty(SDF_STACK), np.empty((SDF_PSTACK, 6))


@njit
def sdf_eval_points(code, pts):
    """Evaluate the program at each row of ``pts`` ``(N, 3)`` -> ``(N,)`` (for tests/plots)."""
    vs, ps = sdf_scratch()
    out = np.empty(pts.shape[0])
    for i in range(pts.shape[0]):
        out[i] = sdf_eval(code, (pts[i, 0], pts[i, 1], pts[i, 2]), vs, ps)
    return out


# =========================================================================================
# Normals from the gradient
# =========================================================================================

@njit
def sdf_gradient(code, p, h, mode, vs, ps):
    """Unnormalised gradient of the SDF at ``p`` by finite differences of step ``h``.

    ``mode`` 0: central differences (6 evaluations, error O(h^2));
    ``mode`` 1: the tetrahedral stencil ``sum_i k_i f(p + h k_i)`` with
    ``k = (1,-1,-1), (-1,-1,1), (-1,1,-1), (1,1,1)`` (4 evaluations, also O(h^2)) [Quilez,
    "normals for an SDF"]. The result is the gradient times ``2h`` (central) or ``4h`` (tetra).
    """
    if mode == NORMAL_TETRA:
        f0 = sdf_eval(code, (p[0] + h, p[1] - h, p[2] - h), vs, ps)
        f1 = sdf_eval(code, (p[0] - h, p[1] - h, p[2] + h), vs, ps)
        f2 = sdf_eval(code, (p[0] - h, p[1] + h, p[2] - h), vs, ps)
        f3 = sdf_eval(code, (p[0] + h, p[1] + h, p[2] + h), vs, ps)
        return (f0 - f1 - f2 + f3, -f0 - f1 + f2 + f3, -f0 + f1 - f2 + f3)
    gx = sdf_eval(code, (p[0] + h, p[1], p[2]), vs, ps) - sdf_eval(code, (p[0] - h, p[1], p[2]), vs, ps)
    gy = sdf_eval(code, (p[0], p[1] + h, p[2]), vs, ps) - sdf_eval(code, (p[0], p[1] - h, p[2]), vs, ps)
    gz = sdf_eval(code, (p[0], p[1], p[2] + h), vs, ps) - sdf_eval(code, (p[0], p[1], p[2] - h), vs, ps)
    return (gx, gy, gz)


@njit
def sdf_normal(code, p, vs, ps):
    """Outward unit normal ``grad f / |grad f|`` at ``p`` with the row's stencil and step
    (header words 7 and 8). A vanishing gradient (a medial point) gives ``(0, 0, 1)``."""
    g = sdf_gradient(code, p, code[H_NORMAL_H], int(code[H_NORMAL_MODE]), vs, ps)
    ln = math.sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2])
    if not ln > 0.0:
        return (0.0, 0.0, 1.0)
    return (g[0] / ln, g[1] / ln, g[2] / ln)


# =========================================================================================
# Sphere tracing
# =========================================================================================

@njit
def _record_violation(code, p, ratio):
    # benign race between threads: any non-zero count means "not a bound"
    if code[H_VIOL_COUNT] == 0.0:
        code[H_VIOL_P] = p[0]
        code[H_VIOL_P + 1] = p[1]
        code[H_VIOL_P + 2] = p[2]
    code[H_VIOL_COUNT] += 1.0
    if ratio > code[H_VIOL_RATIO]:
        code[H_VIOL_RATIO] = ratio


@njit
def _step_ok(code, o, d, sign, t_prev, f_prev, t, f, lip_tol, slack, eps_abs, eps_rel, vs, ps, info):
    """Debug check of one step from ``t_prev`` (side-corrected value ``f_prev > 0``) to ``t``.

    A bound can fall by at most the distance travelled, so at three points inside the safe
    ball (distance ``s <= f_prev``) and at the new point the value must satisfy
    ``f(q) >= f_prev - s (1 + lip_tol) - slack * eps(t_q)``; a smaller value means the step
    could have overshot the surface by more than the hit tolerance (Lecture §5, [Hart96] §2).
    Writes the offending point, its ``t``, both values and the worst ratio into ``info``."""
    worst = 0.0
    ok = True
    for j in range(4):
        if j < 3:
            s = min(f_prev, t - t_prev) * (j + 1) / 4.0
            tq = t_prev + s
            q = (o[0] + d[0] * tq, o[1] + d[1] * tq, o[2] + d[2] * tq)
            g = sign * sdf_eval(code, q, vs, ps)
        else:
            s = t - t_prev
            tq = t
            q = (o[0] + d[0] * tq, o[1] + d[1] * tq, o[2] + d[2] * tq)
            g = f
        if not s > 0.0:
            continue
        drop = f_prev - g
        ratio = drop / s
        allowed = s * (1.0 + lip_tol) + slack * (eps_abs + eps_rel * tq) + 1e-12 * (1.0 + abs(tq))
        if drop > allowed or not (g == g):
            if ok or ratio > worst:
                info[0] = q[0]
                info[1] = q[1]
                info[2] = q[2]
                info[3] = tq
                info[4] = f_prev
                info[5] = g
            ok = False
        worst = max(worst, ratio)
    info[6] = max(info[6], worst)
    return ok


@njit
def sphere_trace(code, o, d, t0, t1, t_origin, eps_rel, eps_abs, max_steps, omega, debug,
                 lip_tol, slack, vs, ps, info):
    """March the ray ``o + t d`` (unit ``d``) over ``[t0, t1]`` against the SDF program.

    Parameters
    ----------
    code : float64[K]
        Encoded SDF row.
    o, d : 3-tuples
        Ray origin and unit direction.
    t0, t1 : float
        The interval to search (usually the ray interval clipped to the object's box).
    t_origin : float
        The ray's own start ``tmin``: if ``|f(o + t_origin d)| < eps`` the ray starts on the
        surface and marches off it before hits count.
    eps_rel, eps_abs : float
        Hit tolerance ``eps(t) = eps_abs + eps_rel * t``.
    max_steps : int
        Step bound (SDF evaluations of the main loop).
    omega : float
        Over-relaxation factor (1 = plain sphere tracing) [Keinert14].
    debug : bool
        Check every step for an overshoot (:func:`_step_ok`).
    lip_tol, slack : float
        Relative tolerance of that check and its absolute slack in units of ``eps(t)``.
    vs, ps : scratch stacks (:func:`sdf_scratch`).
    info : float64[8]
        Debug output: offending point (0:3), its t (3), f before (4) and at it (5), worst
        ratio seen (6).

    Returns
    -------
    (status, t, steps)
        ``status`` is ``STATUS_HIT``, ``STATUS_MISS``, ``STATUS_MAX_STEPS`` or (debug only)
        ``STATUS_NOT_BOUND``; ``t`` the hit distance; ``steps`` the SDF evaluations spent.

    Notes
    -----
    The stopping rule and the over-relaxation fallback are documented in the module
    docstring (Lecture §5; [Hart96] Alg. 1; [Keinert14] Alg. 1).
    """
    steps = 0
    # ---- does the ray start on the surface? ----
    e_org = eps_abs + eps_rel * t_origin
    f_org = sdf_eval(code, (o[0] + d[0] * t_origin, o[1] + d[1] * t_origin, o[2] + d[2] * t_origin), vs, ps)
    steps += 1
    armed = True
    sign = 1.0
    if abs(f_org) < e_org:
        armed = False
        # the side the ray heads into decides whether we march outside or inside
        tau = t_origin + 4.0 * e_org
        f_tau = sdf_eval(code, (o[0] + d[0] * tau, o[1] + d[1] * tau, o[2] + d[2] * tau), vs, ps)
        steps += 1
        sign = 1.0 if f_tau >= 0.0 else -1.0
    elif f_org < 0.0:
        sign = -1.0
    t = t0
    t_prev = t0
    r_prev = 0.0
    f_prev = 0.0
    step = 0.0
    om = omega
    have_prev = False
    while steps < max_steps:
        if om <= 1.0 and t > t1:
            return STATUS_MISS, t, steps
        f = sign * sdf_eval(code, (o[0] + d[0] * t, o[1] + d[1] * t, o[2] + d[2] * t), vs, ps)
        steps += 1
        if not (f == f):
            # NaN from the distance function: nothing sensible to march on
            if debug:
                info[0] = o[0] + d[0] * t
                info[1] = o[1] + d[1] * t
                info[2] = o[2] + d[2] * t
                info[3] = t
                info[4] = f_prev
                info[5] = f
                info[6] = math.inf
                return STATUS_NOT_BOUND, t, steps
            return STATUS_MISS, t, steps
        e = eps_abs + eps_rel * t
        if not armed:
            if f >= e:
                armed = True
            elif f < -e:
                # we were wrong about the side (or crossed at grazing incidence): swap sides
                sign = -sign
                f = -f
                armed = f >= e
            if not armed:
                t += max(f, e)
                continue
            have_prev = False
        r = abs(f)
        # ---- over-relaxation safety: the unbounding spheres must overlap [Keinert14] ----
        if have_prev and om > 1.0 and r + r_prev < step:
            t = t_prev + r_prev
            step = r_prev
            om = 1.0
            continue
        if debug and have_prev:
            if not _step_ok(code, o, d, sign, t_prev, f_prev, t, f, lip_tol, slack, eps_abs, eps_rel, vs, ps, info):
                return STATUS_NOT_BOUND, t, steps
        if t > t1:
            return STATUS_MISS, t, steps
        if f < e:
            return STATUS_HIT, _refine_hit(code, o, d, t, sign * f, t0, t1, e, vs, ps), steps
        t_prev = t
        r_prev = r
        f_prev = f
        have_prev = True
        step = om * f
        t += step
    return STATUS_MAX_STEPS, t, steps


@njit
def _refine_hit(code, o, d, t, f, t0, t1, e, vs, ps):
    """At most two Newton steps on ``g(t) = f(o + t d)`` with ``g'`` from a central difference
    of step ``e``; a step is kept only if it stays within ``100 e`` (incidence down to
    ~0.6 degrees) and in ``[t0, t1]`` and reduces ``|g|`` (so kinks and fractals keep the
    march's own hit)."""
    for _ in range(2):
        if f == 0.0:
            break
        gp = (sdf_eval(code, (o[0] + d[0] * (t + e), o[1] + d[1] * (t + e), o[2] + d[2] * (t + e)), vs, ps)
              - sdf_eval(code, (o[0] + d[0] * (t - e), o[1] + d[1] * (t - e), o[2] + d[2] * (t - e)), vs, ps)) / (2.0 * e)
        if not abs(gp) > 1e-3:
            break
        dt = -f / gp
        if abs(dt) > 100.0 * e or t + dt < t0 or t + dt > t1:
            break
        tn = t + dt
        fn = sdf_eval(code, (o[0] + d[0] * tn, o[1] + d[1] * tn, o[2] + d[2] * tn), vs, ps)
        if not abs(fn) < abs(f):
            break
        t = tn
        f = fn
    return t


@njit(inline="always")
def ray_box(o, d, lo, hi, tmin, tmax):
    """Slab test: clip ``[tmin, tmax]`` to the box ``[lo, hi]``; returns (ok, t0, t1)."""
    t0 = tmin
    t1 = tmax
    for a in range(3):
        if d[a] == 0.0:
            if o[a] < lo[a] or o[a] > hi[a]:
                return False, t0, t1
        else:
            inv = 1.0 / d[a]
            ta = (lo[a] - o[a]) * inv
            tb = (hi[a] - o[a]) * inv
            if ta > tb:
                ta, tb = tb, ta
            t0 = max(t0, ta)
            t1 = min(t1, tb)
    return t0 <= t1, t0, t1


@njit
def sdf_intersect(code, lo, hi, o, d, tmin, tmax, vs, ps, info):
    """Intersect a ray with an encoded SDF object clipped to its box ``[lo, hi]``.

    Uses the row's own marching parameters (header words 3-6, 9-10). ``d`` need not be unit:
    the march runs on the unit direction and ``t`` is returned in the ray's parametrisation.

    Returns
    -------
    (status, t, steps)
        As :func:`sphere_trace`. In debug mode (header word 9) a violation is also recorded in
        the row (words 11-15) for :func:`raise_on_violations`.
    """
    ln = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    du = (d[0] / ln, d[1] / ln, d[2] / ln)
    ok, t0, t1 = ray_box(o, du, lo, hi, tmin * ln, tmax * ln)
    if not ok:
        return STATUS_MISS, tmax, 0
    debug = code[H_DEBUG] != 0.0
    status, t, steps = sphere_trace(code, o, du, t0, t1, tmin * ln, code[H_EPS_REL], code[H_EPS_ABS],
                                    int(code[H_MAX_STEPS]), code[H_OMEGA], debug, code[H_LIP_TOL],
                                    code[H_SLACK], vs, ps, info)
    if status == STATUS_NOT_BOUND:
        _record_violation(code, (info[0], info[1], info[2]), info[6])
    return status, t / ln, steps


@njit
def intersect_sdf_prim(scene, k, o, d, tmin, tmax):
    """Ray vs SDF object ``k`` of the scene (``scene.sdf_code[k]`` clipped to
    ``scene.sdf_lo[k]``, ``scene.sdf_hi[k]``) by sphere tracing (Lecture §5, [Hart96]).

    Returns
    -------
    (hit, t)
        ``hit`` is False on a miss, on reaching the step bound, and (debug rows) when the
        distance function is caught not being a bound (recorded in the row for
        :func:`raise_on_violations`).
    """
    vs, ps = sdf_scratch()
    info = np.zeros(8)
    code = scene.sdf_code[k]
    lo = (scene.sdf_lo[k, 0], scene.sdf_lo[k, 1], scene.sdf_lo[k, 2])
    hi = (scene.sdf_hi[k, 0], scene.sdf_hi[k, 1], scene.sdf_hi[k, 2])
    status, t, _ = sdf_intersect(code, lo, hi, o, d, tmin, tmax, vs, ps, info)
    return status == STATUS_HIT, t


@njit
def sdf_prim_normal(scene, k, p):
    """Outward unit normal of SDF object ``k`` at ``p`` (normalised gradient, Lecture §5)."""
    vs, ps = sdf_scratch()
    return sdf_normal(scene.sdf_code[k], p, vs, ps)


# =========================================================================================
# Soft shadows from the marched distance  [Quilez, "soft shadows in raymarched SDFs"]
# =========================================================================================

@njit
def soft_shadow(code, o, d, tmin, tmax, k, max_steps, vs, ps):
    """Cheap penumbra estimate along a shadow ray: ``min_i clamp(k h_i / t_i, 0, 1)``.

    Sphere-traces from ``o`` toward the light (unit ``d``) over ``[tmin, tmax]``; at each step
    the ratio ``h/t`` of the distance to the nearest surface and the distance travelled is the
    tangent of the angle by which the ray clears that surface, so a light of angular radius
    ``~1/k`` is visible by about ``k h / t`` [Quilez]. Returns 0 when the ray hits, 1 when it
    clears everything by more than ``1/k``. Only the outer half of a penumbra is darkened
    (points inside the geometric shadow are black), unlike a true area light.

    Returns
    -------
    (visibility, steps)
    """
    res = 1.0
    t = tmin
    steps = 0
    e_abs = code[H_EPS_ABS]
    e_rel = code[H_EPS_REL]
    while steps < max_steps and t < tmax:
        h = sdf_eval(code, (o[0] + d[0] * t, o[1] + d[1] * t, o[2] + d[2] * t), vs, ps)
        steps += 1
        if h < e_abs + e_rel * t:
            return 0.0, steps
        res = min(res, k * h / t)
        t += h
    return min(max(res, 0.0), 1.0), steps


@njit
def soft_shadow_smooth(code, o, d, tmin, tmax, w, min_step, max_step, max_steps, vs, ps):
    """Penumbra estimate with both halves: ``smoothstep`` of ``min_i h_i / (w t_i)`` in [-1, 1].

    The march keeps going *into* an occluder (steps clamped to ``[min_step, max_step]``) so
    that ``h`` turns negative inside the geometric shadow; the visibility is
    ``(1 + r)^2 (2 - r) / 4`` of ``r = max(min_i h_i / (w t_i), -1)``: 1/2 on the shadow
    boundary, 0 once the ray is ``w`` (the tangent of the light's angular radius) inside it
    [Quilez, "soft shadows in raymarched SDFs", 2020 variant]. Returns (visibility, steps).
    """
    res = 1.0
    t = tmin
    steps = 0
    while steps < max_steps and t < tmax:
        h = sdf_eval(code, (o[0] + d[0] * t, o[1] + d[1] * t, o[2] + d[2] * t), vs, ps)
        steps += 1
        res = min(res, h / (w * t))
        t += min(max(h, min_step), max_step)
        if res < -1.0:
            break
    res = max(res, -1.0)
    return 0.25 * (1.0 + res) * (1.0 + res) * (2.0 - res), steps


# =========================================================================================
# Debug checks run from Python
# =========================================================================================

@njit
def _gradient_ratio_kernel(code, pts, dirs, hs, slacks, lip_tol):
    """Difference quotients ``|f(x + h u) - f(x)| / h`` at the samples.

    Returns ``(max_ratio, worst, i_worst)``: the largest quotient, and the largest excess
    ``(|df| - h (1 + lip_tol)) / slack_i`` with its sample index (``worst > 1``: a material
    Lipschitz violation; NaN counts as infinite)."""
    vs, ps = sdf_scratch()
    max_ratio = 0.0
    worst = -math.inf
    iw = -1
    for i in range(pts.shape[0]):
        x = (pts[i, 0], pts[i, 1], pts[i, 2])
        h = hs[i]
        y = (x[0] + dirs[i, 0] * h, x[1] + dirs[i, 1] * h, x[2] + dirs[i, 2] * h)
        df = abs(sdf_eval(code, y, vs, ps) - sdf_eval(code, x, vs, ps))
        if not (df == df):
            return math.inf, math.inf, i
        max_ratio = max(max_ratio, df / h)
        ex = (df - h * (1.0 + lip_tol) - 1e-12 * (1.0 + abs(x[0]) + abs(x[1]) + abs(x[2]))) / slacks[i]
        if ex > worst:
            worst = ex
            iw = i
    return max_ratio, worst, iw


@njit
def _march_check_kernel(code, lo, hi, origins, dirs, lip_tol, out):
    """Debug-march each ray; ``out[i] = (status, t, steps, q(3), f_prev, f_q, ratio)``."""
    vs, ps = sdf_scratch()
    info = np.zeros(8)
    for i in range(origins.shape[0]):
        info[:] = 0.0
        o = (origins[i, 0], origins[i, 1], origins[i, 2])
        d = (dirs[i, 0], dirs[i, 1], dirs[i, 2])
        ok, t0, t1 = ray_box(o, d, lo, hi, 0.0, math.inf)
        if not ok:
            out[i, 0] = STATUS_MISS
            continue
        status, t, steps = sphere_trace(code, o, d, t0, t1, 0.0, code[H_EPS_REL], code[H_EPS_ABS],
                                        int(code[H_MAX_STEPS]), code[H_OMEGA], True, lip_tol,
                                        code[H_SLACK], vs, ps, info)
        out[i, 0] = status
        out[i, 1] = t
        out[i, 2] = steps
        out[i, 3:6] = info[0:3]
        out[i, 6] = info[4]
        out[i, 7] = info[5]
        out[i, 8] = info[6]


def _as_row(obj):
    if isinstance(obj, SDF):
        return obj.encode(check=False)
    row = np.ascontiguousarray(obj, dtype=np.float64)
    if row.ndim != 1 or row.shape[0] < SDF_HEADER or not (SDF_HEADER <= row[H_N] <= row.shape[0]):
        raise SDFError(f"not an encoded SDF row (need a 1-D float64 array with a valid header), got shape {row.shape}")
    return row, None, None


def check_sdf(obj, lo=None, hi=None, n_points=4096, n_rays=256, lip_tol=None, slack=None, seed=0):
    """Check that an SDF is a distance *bound* (Lipschitz constant <= 1) around its box.

    Two deterministic tests (for a given ``seed``):

    1. the difference quotient at ``n_points`` random points ``x`` of the box grown by 5 %
       (the march only evaluates the function inside the box), random unit directions ``u`` and log-uniform steps ``h``: it fails if
       ``|f(x + h u) - f(x)| > h (1 + lip_tol) + slack * eps(r)``, with ``eps`` the row's hit
       tolerance at ``r`` = distance from the box centre plus the box radius (about the
       ``t`` of a ray from outside the box);
    2. ``n_rays`` debug marches from a sphere around the box toward random points of it
       (:func:`sphere_trace` with ``debug=True``, see :func:`_step_ok`): a step that could
       overshoot the surface by more than ``slack * eps(t)``.

    ``slack`` (header word 16) is 1 for the exact shapes and their operators, so any
    Lipschitz constant measurably above 1 fails; estimators that are only asymptotically a
    bound (the Mandelbulb DE) ask for more and are accepted while their overshoot stays
    within a few hit tolerances (invisible by the definition of the stopping rule).

    Parameters
    ----------
    obj : SDF or float64[K]
        An :class:`SDF` or an encoded row.
    lo, hi : (3,) arrays, optional
        The box to test in (taken from the SDF when it is one).
    lip_tol, slack : float, optional
        Override the row's header words 10 and 16.

    Returns
    -------
    dict
        ``max_ratio`` (largest difference quotient seen, > 1 means not strictly Lipschitz-1),
        ``excess`` (largest violation in units of the slack; <= 1 passes), ``hit_fraction``
        and ``mean_steps`` of the debug rays.

    Raises
    ------
    SDFBoundError
        Naming the offending point, the two values and the ratio.
    """
    if isinstance(obj, SDF):
        row, lo2, hi2 = obj.encode(check=False)
        lo = lo2 if lo is None else lo
        hi = hi2 if hi is None else hi
    else:
        row, _, _ = _as_row(obj)
    if lo is None or hi is None:
        raise SDFError("check_sdf needs the object's box: pass lo and hi with an encoded row")
    lo = np.asarray(lo, dtype=np.float64).reshape(3)
    hi = np.asarray(hi, dtype=np.float64).reshape(3)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi >= lo)):
        raise SDFError(f"check_sdf needs a finite box with lo <= hi, got lo={lo}, hi={hi}")
    row = row.copy()
    if lip_tol is not None:
        row[H_LIP_TOL] = _positive(lip_tol, "lip_tol", allow_zero=True)
    if slack is not None:
        row[H_SLACK] = _positive(slack, "slack", allow_zero=True)
    tol = float(row[H_LIP_TOL])
    kappa = float(row[H_SLACK])
    rng = np.random.default_rng(seed)
    size = hi - lo
    scale = float(np.max(size)) if np.max(size) > 0 else 1.0
    centre = 0.5 * (lo + hi)
    radius = 0.5 * np.linalg.norm(size)
    glo = lo - 0.05 * size
    ghi = hi + 0.05 * size
    pts = glo + (ghi - glo) * rng.random((n_points, 3))
    dirs = rng.normal(size=(n_points, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    hs = scale * 10.0 ** rng.uniform(-4, -0.5, size=n_points)
    r_cam = np.linalg.norm(pts - centre, axis=1) + radius
    slacks = np.maximum(kappa * (row[H_EPS_ABS] + row[H_EPS_REL] * r_cam), 1e-300)
    max_ratio, excess, iw = _gradient_ratio_kernel(row, pts, dirs, hs, slacks, tol)
    if not excess <= 1.0:
        x = pts[iw]
        y = x + dirs[iw] * hs[iw]
        fx = sdf_eval_points(row, np.array([x, y]))
        ratio = abs(fx[1] - fx[0]) / hs[iw]
        raise SDFBoundError(
            f"distance function is not a bound: |f(y) - f(x)| / |y - x| = {ratio:.4g} > 1 + {tol:g} "
            f"at x={np.round(x, 6).tolist()}, y={np.round(y, 6).tolist()} (f(x)={fx[0]:.6g}, f(y)={fx[1]:.6g}); "
            f"sphere tracing would overshoot the surface. Scale the distance down "
            f"(sdf.scale_distance(obj, {min(1.0, 1.0 / ratio):.3g}) or less)")
    # debug marches from a sphere around the box toward random points inside it
    u = rng.normal(size=(n_rays, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    origins = centre + (radius + 0.5 * scale) * u
    targets = lo + size * rng.random((n_rays, 3))
    rd = targets - origins
    rd /= np.linalg.norm(rd, axis=1, keepdims=True)
    out = np.zeros((n_rays, 9))
    _march_check_kernel(row, lo, hi, origins, rd, tol, out)
    bad = np.nonzero(out[:, 0] == STATUS_NOT_BOUND)[0]
    if bad.size:
        i = bad[np.argmax(out[bad, 8])]
        raise SDFBoundError(
            f"distance function is not a bound: a sphere-tracing step overshoots ({bad.size} of {n_rays} "
            f"debug rays): at q={np.round(out[i, 3:6], 6).tolist()} the value fell from {out[i, 6]:.6g} "
            f"to {out[i, 7]:.6g} faster than the distance travelled (ratio {out[i, 8]:.4g} > 1 + {tol:g}). "
            f"Scale the distance down (sdf.scale_distance) or fix the function")
    hit = out[:, 0] == STATUS_HIT
    return {"max_ratio": float(max(max_ratio, float(np.max(out[:, 8])))), "excess": float(max(excess, 0.0)),
            "hit_fraction": float(np.mean(hit)), "mean_steps": float(np.mean(out[:, 2]))}


def raise_on_violations(scene):
    """Raise :class:`SDFBoundError` if a debug-mode SDF row of ``scene`` (a ``SceneArrays``,
    a frozen scene with ``.arrays``, or a ``(D, K)`` table) recorded a Lipschitz violation
    while rendering; otherwise return None. Kernels cannot raise from parallel loops, so
    debug rows count violations in header words 11-15 instead."""
    arrays = getattr(scene, "arrays", scene)
    table = getattr(arrays, "sdf_code", arrays)
    table = np.asarray(table)
    if table.ndim != 2 or table.shape[0] == 0:
        return None
    for k in range(table.shape[0]):
        if table[k, H_VIOL_COUNT] > 0:
            p = table[k, H_VIOL_P:H_VIOL_P + 3]
            raise SDFBoundError(
                f"SDF object {k} is not a distance bound: {int(table[k, H_VIOL_COUNT])} overshooting "
                f"steps while rendering, first near p={np.round(p, 6).tolist()}, worst ratio "
                f"|f(q)-f(p)|/|q-p| = {table[k, H_VIOL_RATIO]:.4g}")
    return None


def reset_violations(rows):
    """Clear the violation counters (header words 11-15) of a row or a ``(D, K)`` table in place."""
    rows = np.asarray(rows)
    rows[..., H_VIOL_COUNT:H_VIOL_RATIO + 1] = 0.0


def stack_rows(rows):
    """Zero-pad encoded rows of different lengths into one ``(D, K)`` float64 table
    (``K = max(SDF_ROW, longest row)``; zero words are ``OP_END``)."""
    rows = [np.asarray(r, dtype=np.float64).reshape(-1) for r in rows]
    K = max([SDF_ROW] + [r.shape[0] for r in rows])
    out = np.zeros((len(rows), K))
    for i, r in enumerate(rows):
        _as_row(r)
        out[i, :r.shape[0]] = r
    return out


# =========================================================================================
# Python constructors: an expression tree that encodes to a row
# =========================================================================================

def _vec3(x, name):
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 0:
        a = np.full(3, float(a))
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise SDFError(f"{name} must be a finite scalar or 3-vector, got {x!r}")
    return a


def _positive(x, name, allow_zero=False):
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise SDFError(f"{name} must be a number, got {x!r}") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise SDFError(f"{name} must be {'>= 0' if allow_zero else '> 0'} and finite, got {x!r}")
    return v


def _affine_box(lo, hi, A, t):
    """Bounding box of A [lo, hi] + t by interval arithmetic (exact for boxes; infinite ok)."""
    nlo = t.copy()
    nhi = t.copy()
    for i in range(3):
        for j in range(3):
            a = A[i, j]
            if a == 0.0:
                continue
            u, v = a * lo[j], a * hi[j]
            nlo[i] += min(u, v)
            nhi[i] += max(u, v)
    return nlo, nhi


class SDF:
    """A node of an SDF expression (built by the constructors of this module).

    Attributes
    ----------
    op : int
        Opcode (``OP_*``) of the node.
    params : tuple of float
        Its parameters.
    children : tuple of SDF
    lo, hi : (3,) float64
        Conservative bounding box of the solid ``{f <= 0}`` (may be infinite).

    ``a | b`` is :func:`union`, ``a & b`` :func:`intersection`, ``a - b`` :func:`subtraction`.
    """

    __slots__ = ("op", "params", "children", "lo", "hi", "name")

    def __init__(self, op, params, children, lo, hi, name):
        self.op = op
        self.params = tuple(float(x) for x in params)
        self.children = tuple(children)
        self.lo = np.asarray(lo, dtype=np.float64)
        self.hi = np.asarray(hi, dtype=np.float64)
        self.name = name

    def __repr__(self):
        if self.children:
            return f"{self.name}({', '.join(repr(c) for c in self.children)})"
        return f"{self.name}({', '.join(f'{p:g}' for p in self.params)})"

    def __or__(self, other):
        return union(self, other)

    def __and__(self, other):
        return intersection(self, other)

    def __sub__(self, other):
        return subtraction(self, other)

    # ---- code generation ----
    def program(self):
        """The postfix program (list of floats) without the header."""
        out = []
        stack = [(self, 0)]
        # explicit stack: (node, state) with state 0 = enter, 1 = exit
        while stack:
            node, state = stack.pop()
            if node.op == OP_PUSH_AFFINE or node.op == OP_PUSH_REPEAT:
                if state == 0:
                    pre, post = node._wrap_words()
                    out.extend(pre)
                    stack.append((node, 1))
                    stack.append((node.children[0], 0))
                else:
                    out.extend(node._wrap_words()[1])
                continue
            if state == 0 and node.children:
                stack.append((node, 1))
                for c in reversed(node.children):
                    stack.append((c, 0))
                continue
            out.append(float(node.op))
            out.extend(node.params)
        return out

    def _wrap_words(self):
        if self.op == OP_PUSH_AFFINE:
            p = self.params   # 9 inverse matrix, 3 translation, sigma_min
            return [float(OP_PUSH_AFFINE)] + list(p[:12]), [float(OP_POP_AFFINE), p[12]]
        p = self.params       # 3 period, 3 half count
        return [float(OP_PUSH_REPEAT)] + list(p[:6]), [float(OP_POP_REPEAT)] + list(p[:6])

    def encode(self, eps_rel=1e-4, eps_abs=1e-5, max_steps=256, omega=1.0, normal="central",
               normal_h=None, debug=False, lip_tol=1e-3, slack=None, bounds=None, check=True):
        """Encode as a flat row for the interpreter and the scene (layout: module docstring).

        Parameters
        ----------
        eps_rel, eps_abs : float
            Hit tolerance ``eps(t) = eps_abs + eps_rel t`` (stopping rule).
        max_steps : int
            Step bound of the march.
        omega : float
            Over-relaxation factor in [1, 2) [Keinert14].
        normal : {"central", "tetra"}
            Gradient stencil of the normal.
        normal_h : float, optional
            Finite-difference step (default ``1e-5 * max(1, box size)``).
        debug : bool
            Check every rendering step for a Lipschitz violation (see :func:`raise_on_violations`).
        lip_tol : float
            Relative tolerance of the debug checks.
        slack : float, optional
            Absolute slack of the debug checks in units of the hit tolerance ``eps(t)``
            (default: 1, or more for distance *estimators* in the tree, 12 for the
            Mandelbulb; see :func:`check_sdf`).
        bounds : (lo, hi), optional
            Clip box; required when the solid is unbounded (a plane, infinite repetition).
        check : bool
            Run :func:`check_sdf` (raises :class:`SDFBoundError` if the function is not a bound).

        Returns
        -------
        (row, lo, hi)
            ``row`` float64 of length ``max(SDF_ROW, n)``, ``lo``/``hi`` the object's box.
        """
        lo, hi = self.lo.copy(), self.hi.copy()
        if bounds is not None:
            blo = _vec3(bounds[0], "bounds[0]")
            bhi = _vec3(bounds[1], "bounds[1]")
            if np.any(bhi < blo):
                raise SDFError(f"bounds must have lo <= hi, got {blo} and {bhi}")
            lo = np.maximum(lo, blo)
            hi = np.minimum(hi, bhi)
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise SDFError(f"{self.name}: the solid is unbounded (box lo={lo}, hi={hi}); pass bounds=(lo, hi) to clip it")
        if np.any(hi < lo):
            raise SDFError(f"{self.name}: the solid is empty inside the bounds (lo={lo}, hi={hi})")
        eps_rel = _positive(eps_rel, "eps_rel", allow_zero=True)
        eps_abs = _positive(eps_abs, "eps_abs")
        if int(max_steps) != max_steps or max_steps < 1:
            raise SDFError(f"max_steps must be a positive integer, got {max_steps!r}")
        omega = float(omega)
        if not 1.0 <= omega < 2.0:
            raise SDFError(f"omega (over-relaxation) must be in [1, 2), got {omega!r}")
        modes = {"central": NORMAL_CENTRAL, "tetra": NORMAL_TETRA, "tetrahedral": NORMAL_TETRA}
        if normal not in modes:
            raise SDFError(f"normal must be one of {sorted(modes)}, got {normal!r}")
        size = float(np.max(hi - lo))
        h = 1e-5 * max(1.0, size) if normal_h is None else _positive(normal_h, "normal_h")
        lip_tol = _positive(lip_tol, "lip_tol", allow_zero=True)
        prog = self.program()
        vdepth, pdepth = _stack_depths(prog)
        if vdepth > SDF_STACK:
            raise SDFError(f"{self.name}: the program needs a value stack of {vdepth} > SDF_STACK={SDF_STACK}; "
                           f"balance the unions (sdf.union(*parts) builds a balanced tree)")
        if pdepth + 1 > SDF_PSTACK:
            raise SDFError(f"{self.name}: transforms nested {pdepth} deep > {SDF_PSTACK - 1}")
        n = SDF_HEADER + len(prog)
        row = np.zeros(max(SDF_ROW, n))
        row[H_N] = n
        row[H_VDEPTH] = vdepth
        row[H_PDEPTH] = pdepth + 1
        row[H_EPS_REL] = eps_rel
        row[H_EPS_ABS] = eps_abs
        row[H_MAX_STEPS] = int(max_steps)
        row[H_OMEGA] = omega
        row[H_NORMAL_MODE] = modes[normal]
        row[H_NORMAL_H] = h
        row[H_DEBUG] = 1.0 if debug else 0.0
        row[H_LIP_TOL] = lip_tol
        row[H_SLACK] = _tree_slack(self) if slack is None else _positive(slack, "slack", allow_zero=True)
        row[H_VERSION] = SDF_VERSION
        row[SDF_HEADER:n] = prog
        if check:
            check_sdf(row, lo, hi)
        return row, lo, hi

    def evaluate(self, points):
        """Signed distance at ``points`` ``(N, 3)`` (or one point) via the jitted interpreter."""
        pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
        if pts.shape[1] != 3:
            raise SDFError(f"points must have shape (N, 3), got {pts.shape}")
        row = self.encode(check=False, bounds=(np.full(3, -1e300), np.full(3, 1e300)))[0]
        f = sdf_eval_points(row, np.ascontiguousarray(pts))
        return f if np.ndim(points) > 1 else f[0]


# Debug-check slack (in units of eps(t)) that a distance *estimator* needs: the Mandelbulb DE
# scaled by its default de_scale = 0.5 (bailout 4) overshoots by up to 5.4 eps in 4 x 1e6
# sampled pairs (measured, iterations 6-12), so 12 leaves a factor > 2; exact shapes and
# operators need 1.
_SLACK_HINT = {OP_MANDELBULB: 12.0}


def _tree_slack(node):
    out = 1.0
    stack = [node]
    while stack:
        n = stack.pop()
        out = max(out, _SLACK_HINT.get(n.op, 1.0))
        stack.extend(n.children)
    return out


def _stack_depths(prog):
    """Simulate the program's value and point stacks; validate arity; return max depths."""
    pc = 0
    sv = vmax = 0
    sp = pmax = 0
    while pc < len(prog):
        op = int(prog[pc])
        if op not in _NPARAM:
            raise SDFError(f"unknown opcode {prog[pc]!r} at word {pc}")
        if op in _LEAVES:
            sv += 1
        elif op in _BINARY:
            if sv < 2:
                raise SDFError(f"binary opcode {op} at word {pc} needs two operands")
            sv -= 1
        elif op in _UNARY or op in (OP_POP_AFFINE, OP_POP_REPEAT):
            if sv < 1:
                raise SDFError(f"opcode {op} at word {pc} needs an operand")
        if op in (OP_PUSH_AFFINE, OP_PUSH_REPEAT):
            sp += 1
        elif op in (OP_POP_AFFINE, OP_POP_REPEAT):
            sp -= 1
            if sp < 0:
                raise SDFError(f"unbalanced point pop at word {pc}")
        vmax = max(vmax, sv)
        pmax = max(pmax, sp)
        pc += 1 + _NPARAM[op]
    if sv != 1 or sp != 0:
        raise SDFError(f"malformed SDF program: {sv} values and {sp} points left on the stacks")
    return vmax, pmax


# ---- shapes ----

def sphere(r=1.0):
    """Sphere of radius ``r`` at the origin (exact distance)."""
    r = _positive(r, "sphere radius")
    return SDF(OP_SPHERE, (r,), (), -np.full(3, r), np.full(3, r), "sphere")


def box(b=(1.0, 1.0, 1.0)):
    """Axis-aligned box ``[-b, b]`` (half extents ``b``; exact distance)."""
    b = _vec3(b, "box half extents")
    if np.any(b <= 0):
        raise SDFError(f"box half extents must be > 0, got {b}")
    return SDF(OP_BOX, b, (), -b, b, "box")


def rounded_box(b=(1.0, 1.0, 1.0), r=0.1):
    """Box ``[-b, b]`` with edges and corners rounded by radius ``r <= min(b)`` (exact)."""
    b = _vec3(b, "rounded_box half extents")
    r = _positive(r, "rounded_box radius", allow_zero=True)
    if np.any(b <= 0) or r > np.min(b):
        raise SDFError(f"rounded_box needs half extents > 0 and radius <= min(b), got b={b}, r={r}")
    return SDF(OP_ROUNDBOX, (*b, r), (), -b, b, "rounded_box")


def torus(R=1.0, r=0.25):
    """Torus around the y axis: ring radius ``R`` in the xz plane, tube radius ``r`` (exact)."""
    R = _positive(R, "torus ring radius R")
    r = _positive(r, "torus tube radius r")
    e = np.array([R + r, r, R + r])
    return SDF(OP_TORUS, (R, r), (), -e, e, "torus")


def plane(normal=(0.0, 1.0, 0.0), offset=0.0):
    """Half-space ``n.p <= offset`` (surface ``n.p = offset``; ``normal`` is normalised).
    Unbounded unless ``normal`` is an axis: clip it with ``encode(bounds=...)`` or intersect it."""
    n = _vec3(normal, "plane normal")
    ln = np.linalg.norm(n)
    if not ln > 0:
        raise SDFError("plane normal must be non-zero")
    n = n / ln
    off = float(offset)
    if not math.isfinite(off):
        raise SDFError(f"plane offset must be finite, got {offset!r}")
    lo = np.full(3, -np.inf)
    hi = np.full(3, np.inf)
    nz = np.nonzero(n)[0]
    if nz.size == 1:
        a = nz[0]
        if n[a] > 0:
            hi[a] = off
        else:
            lo[a] = -off
    return SDF(OP_PLANE, (*n, off), (), lo, hi, "plane")


def capsule(a=(0.0, -0.5, 0.0), b=(0.0, 0.5, 0.0), r=0.25):
    """Capsule of radius ``r`` around the segment from ``a`` to ``b`` (exact)."""
    a = _vec3(a, "capsule a")
    b = _vec3(b, "capsule b")
    r = _positive(r, "capsule radius")
    if np.allclose(a, b, rtol=0, atol=0):
        raise SDFError("capsule endpoints a and b must differ (use sphere for a point)")
    return SDF(OP_CAPSULE, (*a, *b, r), (), np.minimum(a, b) - r, np.maximum(a, b) + r, "capsule")


def mandelbulb(power=8.0, iterations=8, bailout=4.0, de_scale=0.5):
    """Mandelbulb of the given ``power`` (8 is the classic one) inside ``[-1.25, 1.25]^3``.

    The distance estimator (:func:`de_mandelbulb`) is only asymptotically a bound: its
    difference quotient reaches 4-13 near the set and ``0.5 (log r + 1) > 1`` beyond
    ``r = e``. Multiplied by ``de_scale`` (0.5 by default) it overshoots by at most ~5 hit
    tolerances ``eps(t)`` (measured with :func:`check_sdf`, 4 seeds x 1e6 pairs, iterations
    6-12, bailout 4), which the encoding's debug slack of 12 ``eps`` accepts; ``de_scale=1``
    (the raw estimator, ~30 % fewer steps) fails the check. A bailout of 4 rather than 2
    removes the jump of the estimate at the bailout sphere from the object's box."""
    power = _positive(power, "mandelbulb power")
    if power < 2:
        raise SDFError(f"mandelbulb power must be >= 2, got {power}")
    if int(iterations) != iterations or iterations < 1:
        raise SDFError(f"mandelbulb iterations must be a positive integer, got {iterations!r}")
    bailout = _positive(bailout, "mandelbulb bailout")
    if bailout < 2.0:
        raise SDFError(f"mandelbulb bailout must be >= 2, got {bailout}")
    e = np.full(3, 1.25)
    node = SDF(OP_MANDELBULB, (power, int(iterations), bailout), (), -e, e, "mandelbulb")
    de_scale = _positive(de_scale, "mandelbulb de_scale")
    if de_scale != 1.0:
        node = SDF(OP_SCALE_DIST, (de_scale,), (node,), -e, e, "mandelbulb")
    return node


def menger(iterations=4):
    """Menger sponge in ``[-1, 1]^3`` after ``iterations`` levels of holes (a bound)."""
    if int(iterations) != iterations or not 0 <= iterations <= 12:
        raise SDFError(f"menger iterations must be an integer in [0, 12], got {iterations!r}")
    return SDF(OP_MENGER, (int(iterations),), (), -np.ones(3), np.ones(3), "menger")


# ---- operators ----

def _check_sdf_args(name, *args):
    for a in args:
        if not isinstance(a, SDF):
            raise SDFError(f"{name} expects SDF nodes (from raylab.geometry.sdf constructors), got {type(a).__name__}")


def _balanced(op, name, parts):
    _check_sdf_args(name, *parts)
    if len(parts) == 0:
        raise SDFError(f"{name} needs at least one operand")
    nodes = list(parts)
    while len(nodes) > 1:
        nxt = []
        for i in range(0, len(nodes) - 1, 2):
            a, b = nodes[i], nodes[i + 1]
            if op == OP_UNION:
                lo, hi = np.minimum(a.lo, b.lo), np.maximum(a.hi, b.hi)
            else:
                lo, hi = np.maximum(a.lo, b.lo), np.minimum(a.hi, b.hi)
            nxt.append(SDF(op, (), (a, b), lo, hi, name))
        if len(nodes) % 2:
            nxt.append(nodes[-1])
        nodes = nxt
    return nodes[0]


def union(*parts):
    """Union of solids, ``min`` of the distances (balanced tree for many parts)."""
    return _balanced(OP_UNION, "union", parts)


def intersection(*parts):
    """Intersection of solids, ``max`` of the distances."""
    return _balanced(OP_INTERSECT, "intersection", parts)


def subtraction(a, b):
    """``a`` minus ``b``: ``max(f_a, -f_b)``."""
    _check_sdf_args("subtraction", a, b)
    return SDF(OP_SUBTRACT, (), (a, b), a.lo, a.hi, "subtraction")


def smooth_union(a, b, k=0.1):
    """Smooth union with blend radius ``k`` (polynomial smooth min [Quilez])."""
    _check_sdf_args("smooth_union", a, b)
    k = _positive(k, "smooth_union k")
    return SDF(OP_SMOOTH_UNION, (k,), (a, b), np.minimum(a.lo, b.lo) - 0.25 * k,
               np.maximum(a.hi, b.hi) + 0.25 * k, "smooth_union")


def round_(a, r):
    """Grow the solid by ``r`` (``f - r``): rounds edges of a box, thickens a shape."""
    _check_sdf_args("round", a)
    r = _positive(r, "round radius", allow_zero=True)
    return SDF(OP_ROUND, (r,), (a,), a.lo - r, a.hi + r, "round")


def shell(a, thickness):
    """Hollow shell of half-thickness ``thickness`` around the surface of ``a``: ``|f| - w``."""
    _check_sdf_args("shell", a)
    w = _positive(thickness, "shell thickness")
    return SDF(OP_SHELL, (w,), (a,), a.lo - w, a.hi + w, "shell")


def scale_distance(a, c):
    """Multiply the distance by ``c > 0`` (same surface). ``c <= 1`` stays a bound (more
    steps); ``c > 1`` is *not* a bound, which :func:`check_sdf` reports."""
    _check_sdf_args("scale_distance", a)
    c = _positive(c, "scale_distance factor")
    return SDF(OP_SCALE_DIST, (c,), (a,), a.lo, a.hi, "scale_distance")


def affine(a, matrix, offset=(0.0, 0.0, 0.0)):
    """The solid mapped by ``x -> A x + t``: ``f(p) = sigma_min(A) f_a(A^-1 (p - t))``.

    Multiplying by the smallest singular value keeps a Lipschitz-1 bound for any invertible
    ``A``; the result is exact for rigid motions and uniform scales. Nested affine maps are
    fused into one."""
    _check_sdf_args("affine", a)
    A = np.asarray(matrix, dtype=np.float64)
    t = _vec3(offset, "affine offset")
    if A.shape != (3, 3) or not np.all(np.isfinite(A)):
        raise SDFError(f"affine matrix must be a finite 3x3 array, got shape {A.shape}")
    if a.op == OP_PUSH_AFFINE:
        # fuse: A2 (A1 x + t1) + t2
        A1inv = np.array(a.params[:9]).reshape(3, 3)
        A1 = np.linalg.inv(A1inv)
        t = A @ np.array(a.params[9:12]) + t
        A = A @ A1
        a = a.children[0]
    sv = np.linalg.svd(A, compute_uv=False)
    if not sv[-1] > 1e-12 * max(1.0, sv[0]):
        raise SDFError(f"affine matrix must be invertible, singular values {sv}")
    Ainv = np.linalg.inv(A)
    lo, hi = _affine_box(a.lo, a.hi, A, t)
    return SDF(OP_PUSH_AFFINE, (*Ainv.reshape(-1), *t, sv[-1]), (a,), lo, hi, "affine")


def translate(a, t):
    """Translate by ``t`` (exact)."""
    return affine(a, np.eye(3), t)


def rotate(a, axis, angle_deg):
    """Rotate by ``angle_deg`` degrees about ``axis`` (right-handed, Rodrigues; exact)."""
    u = _vec3(axis, "rotation axis")
    ln = np.linalg.norm(u)
    if not ln > 0:
        raise SDFError("rotation axis must be non-zero")
    u = u / ln
    th = math.radians(float(angle_deg))
    K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    R = np.eye(3) + math.sin(th) * K + (1 - math.cos(th)) * (K @ K)
    return affine(a, R)


def scale(a, s):
    """Scale by ``s`` (scalar: exact; 3-vector: a bound through ``sigma_min``)."""
    s = _vec3(s, "scale")
    if np.any(s == 0):
        raise SDFError(f"scale factors must be non-zero, got {s}")
    return affine(a, np.diag(s))


def repeat(a, period, count=None):
    """Domain repetition: copies of ``a`` every ``period`` along each axis with
    ``period > 0`` (0 = no repetition on that axis), ``2 count + 1`` copies per axis
    (``count=None``: infinitely many; then clip with ``encode(bounds=...)``).

    ``a`` must fit inside its cell ``[-period/2, period/2]``. The value is the minimum of
    ``f_a`` over the point's own cell and, on each repeated axis, the neighbour cell on the
    point's side (2^k evaluations for k repeated axes): a copy farther away always has a
    translate in one of these cells that is closer, so this is the exact distance to all
    copies when ``f_a`` is exact, and Lipschitz-1 when ``f_a`` is. The plain fold
    ``f_a(fold(p))`` alone is not a bound for an operand off the cell's centre."""
    _check_sdf_args("repeat", a)
    P = _vec3(period, "repeat period")
    if np.any(P < 0) or not np.any(P > 0):
        raise SDFError(f"repeat period must be >= 0 with at least one axis > 0, got {P}")
    if count is None:
        N = np.full(3, -1.0)
    else:
        N = np.asarray(count, dtype=np.float64)
        if N.ndim == 0:
            N = np.full(3, float(N))
        if N.shape != (3,) or np.any(N < 0) or np.any(N != np.round(N)):
            raise SDFError(f"repeat count must be a non-negative integer or 3 of them, got {count!r}")
    rep = P > 0
    gaps = np.concatenate([0.5 * P[rep] - a.hi[rep], a.lo[rep] + 0.5 * P[rep]])
    if not np.min(gaps) >= 0:
        raise SDFError(f"repeat: the operand's box lo={a.lo.tolist()}, hi={a.hi.tolist()} does not fit inside "
                       f"the cell +-{(0.5 * P).tolist()} on the repeated axes; the folded distance would "
                       f"not be a bound. Increase the period")
    lo, hi = a.lo.copy(), a.hi.copy()
    for ax in range(3):
        if rep[ax]:
            if N[ax] < 0:
                lo[ax], hi[ax] = -np.inf, np.inf
            else:
                lo[ax] -= N[ax] * P[ax]
                hi[ax] += N[ax] * P[ax]
    return SDF(OP_PUSH_REPEAT, (*P, *N), (a,), lo, hi, "repeat")


def scene_row(obj, **encode_kw):
    """``obj.encode(**encode_kw)`` for an SDF, or validate an already encoded ``(row, lo, hi)``."""
    if isinstance(obj, SDF):
        return obj.encode(**encode_kw)
    row, lo, hi = obj
    _as_row(row)
    return np.asarray(row, dtype=np.float64), np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)


__all__ = [
    "SDF", "SDFError", "SDFBoundError", "SDF_ROW", "SDF_HEADER", "SDF_STACK", "SDF_PSTACK",
    "sphere", "box", "rounded_box", "torus", "plane", "capsule", "mandelbulb", "menger",
    "union", "intersection", "subtraction", "smooth_union", "round_", "shell", "scale_distance",
    "affine", "translate", "rotate", "scale", "repeat",
    "sd_sphere", "sd_box", "sd_round_box", "sd_torus", "sd_plane", "sd_capsule",
    "op_union", "op_intersection", "op_subtraction", "op_smooth_union", "de_mandelbulb", "de_menger",
    "sdf_eval", "sdf_eval_points", "sdf_scratch", "sdf_gradient", "sdf_normal", "sphere_trace",
    "sdf_intersect", "ray_box", "intersect_sdf_prim", "sdf_prim_normal", "soft_shadow", "soft_shadow_smooth",
    "check_sdf", "raise_on_violations", "reset_violations", "stack_rows", "scene_row",
]
