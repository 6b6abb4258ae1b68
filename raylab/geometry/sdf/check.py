"""Debug checks that an SDF is a distance bound: the kernels behind :func:`~raylab.geometry.sdf.check_sdf`
and the violation counters debug rows record while rendering.
"""
import math

import numpy as np

from raylab._jit import njit
from raylab.geometry.sdf.encoding import (H_EPS_ABS, H_EPS_REL, H_MAX_STEPS, H_OMEGA, H_SLACK, H_VIOL_COUNT, H_VIOL_P,
                                          H_VIOL_RATIO, SDFBoundError, STATUS_MISS)
from raylab.geometry.sdf.evaluate import sdf_eval, sdf_scratch
from raylab.geometry.sdf.march import ray_box, sphere_trace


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
