"""The interpreter of an encoded SDF row (:func:`sdf_eval`) and normals from its gradient.
"""
import math

import numpy as np

from raylab._jit import njit
from raylab.geometry.sdf.encoding import (H_NORMAL_H, H_NORMAL_MODE, NORMAL_TETRA, OP_BOX, OP_CAPSULE, OP_INTERSECT,
                                          OP_MANDELBULB, OP_MENGER, OP_PLANE, OP_POP_AFFINE, OP_POP_REPEAT,
                                          OP_PUSH_AFFINE, OP_PUSH_REPEAT, OP_ROUND, OP_ROUNDBOX, OP_SCALE_DIST,
                                          OP_SHELL, OP_SMOOTH_UNION, OP_SPHERE, OP_SUBTRACT, OP_TORUS, OP_UNION,
                                          SDF_HEADER, SDF_PSTACK, SDF_STACK)
from raylab.geometry.sdf.fractals import de_mandelbulb, de_menger
from raylab.geometry.sdf.shapes import (op_smooth_union, repeat_cell, sd_box, sd_capsule, sd_plane, sd_round_box,
                                        sd_sphere, sd_torus)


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
