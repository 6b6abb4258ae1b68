"""The Python API: :class:`SDF` expression trees, their constructors and operators, validation and
encoding to a row (with :func:`check_sdf`), :func:`stack_rows`, :func:`scene_row`.
"""
import math

import numpy as np

from raylab.geometry.sdf.check import _gradient_ratio_kernel, _march_check_kernel
from raylab.geometry.sdf.encoding import (_BINARY, H_DEBUG, H_EPS_ABS, H_EPS_REL, H_LIP_TOL, H_MAX_STEPS, H_N,
                                          H_NORMAL_H, H_NORMAL_MODE, H_OMEGA, H_PDEPTH, H_SLACK, H_VDEPTH, H_VERSION,
                                          _LEAVES, NORMAL_CENTRAL, NORMAL_TETRA, _NPARAM, OP_BOX, OP_CAPSULE,
                                          OP_INTERSECT, OP_MANDELBULB, OP_MENGER, OP_PLANE, OP_POP_AFFINE,
                                          OP_POP_REPEAT, OP_PUSH_AFFINE, OP_PUSH_REPEAT, OP_ROUND, OP_ROUNDBOX,
                                          OP_SCALE_DIST, OP_SHELL, OP_SMOOTH_UNION, OP_SPHERE, OP_SUBTRACT, OP_TORUS,
                                          OP_UNION, SDF_HEADER, SDF_PSTACK, SDF_ROW, SDF_STACK, SDF_VERSION,
                                          SDFBoundError, SDFError, STATUS_HIT, STATUS_NOT_BOUND, _UNARY)
from raylab.geometry.sdf.evaluate import sdf_eval_points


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
