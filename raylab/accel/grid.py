"""Uniform grid with 3D-DDA traversal (Amanatides & Woo 1987) — the lecture's regular subdivision (§6).

The scene box is cut into r_x × r_y × r_z equal cells, about λ·N of them (N primitives,
``density`` λ): r_k = extent_k · (λN/V)^(1/3). Every primitive is listed in each cell its box
overlaps (compressed rows: ``cell_start``, ``cell_prims``). A ray walks the cells it pierces in
order, stepping along the axis whose next cell boundary is nearest (t_max, t_delta of Amanatides &
Woo), and tests the primitives listed there.

A primitive that spans several cells is met more than once, and a hit found in one cell may lie
in a later cell, beyond a closer hit still to be found. The walk therefore keeps the closest hit
over all tested primitives and stops only when that hit lies before the exit of the current cell
(the "t-range check", which replaces mailboxing for correctness; repeated tests are the cost).

Where it breaks: the resolution follows the *average* density. A small detailed object in a large
empty scene ("teapot in a stadium") lands in a handful of cells with thousands of primitives each,
while most cells are empty — irregular structures (kd-tree, BVH) adapt, the grid cannot.

References
----------
.. [1] J. Amanatides, A. Woo, "A Fast Voxel Traversal Algorithm for Ray Tracing", Eurographics 1987.
.. [2] J. G. Cleary, G. Wyvill, "Analysis of an algorithm for fast ray tracing using uniform
       space subdivision", The Visual Computer 4(2), 1988.
"""
import math
from typing import NamedTuple

import numpy as np
from numba import prange

from raylab._jit import njit, pjit
from raylab.accel.aabb import ray_box_tuple, safe_inv_dir, zero_mask
from raylab.accel.bvh import _as_boxes, as_rays, empty_hits
from raylab.accel.kdtree import _tri_arrays
from raylab.geometry.triangle import intersect_triangle_mt

_SHRINK = 1.0 - 8.0 * 2.0 ** -53


class Grid(NamedTuple):
    """A uniform grid (see the module docstring)."""
    lo: np.ndarray          # (3,) grid box
    hi: np.ndarray          # (3,)
    res: np.ndarray         # (3,) int64 cells per axis
    cell_size: np.ndarray   # (3,) float64
    cell_start: np.ndarray  # (C + 1,) int64 row starts into cell_prims, cell id = (z·r_y + y)·r_x + x
    cell_prims: np.ndarray  # (R,) int32 primitive references


@njit
def _cell_range(plo, phi, p, glo, inv_cs, res, pad, k):
    a = int(math.floor((plo[p, k] - pad[k] - glo[k]) * inv_cs[k]))
    b = int(math.floor((phi[p, k] + pad[k] - glo[k]) * inv_cs[k]))
    a = min(max(a, 0), res[k] - 1)
    b = min(max(b, 0), res[k] - 1)
    return a, b


@njit
def _build_grid_kernel(plo, phi, glo, cs, res):
    P = plo.shape[0]
    inv_cs = np.empty(3)
    pad = np.empty(3)
    for k in range(3):
        inv_cs[k] = 1.0 / cs[k]
        # boxes are padded by a tiny fraction of a cell so that the DDA's rounding at cell
        # boundaries can not skip a cell that holds the nearest hit
        pad[k] = 1e-7 * cs[k]
    nc = res[0] * res[1] * res[2]
    counts = np.zeros(nc + 1, np.int64)
    for p in range(P):
        x0, x1 = _cell_range(plo, phi, p, glo, inv_cs, res, pad, 0)
        y0, y1 = _cell_range(plo, phi, p, glo, inv_cs, res, pad, 1)
        z0, z1 = _cell_range(plo, phi, p, glo, inv_cs, res, pad, 2)
        for z in range(z0, z1 + 1):
            for y in range(y0, y1 + 1):
                for x in range(x0, x1 + 1):
                    counts[(z * res[1] + y) * res[0] + x + 1] += 1
    for c in range(nc):
        counts[c + 1] += counts[c]
    fill = counts[:-1].copy()
    refs = np.empty(counts[nc], np.int32)
    for p in range(P):
        x0, x1 = _cell_range(plo, phi, p, glo, inv_cs, res, pad, 0)
        y0, y1 = _cell_range(plo, phi, p, glo, inv_cs, res, pad, 1)
        z0, z1 = _cell_range(plo, phi, p, glo, inv_cs, res, pad, 2)
        for z in range(z0, z1 + 1):
            for y in range(y0, y1 + 1):
                for x in range(x0, x1 + 1):
                    c = (z * res[1] + y) * res[0] + x
                    refs[fill[c]] = p
                    fill[c] += 1
    return counts, refs


def grid_resolution(lo, hi, n_prims, density=2.0, max_cells=1 << 24, max_res=1024):
    """Cells per axis, r_k ≈ extent_k·(λN/V)^(1/3), clamped to [1, max_res] and λN ≤ max_cells.

    A flat axis (zero extent) gets one cell; the other axes share the λN cells.
    """
    ext = np.asarray(hi, np.float64) - np.asarray(lo, np.float64)
    target = min(max(density * n_prims, 1.0), float(max_cells))
    live = ext > 0
    if not live.any():
        return np.ones(3, np.int64)
    k = int(live.sum())
    scale = (target / np.prod(ext[live])) ** (1.0 / k)
    res = np.where(live, np.clip(np.round(ext * scale), 1, max_res), 1).astype(np.int64)
    return res


def build_grid(lo, hi, density=2.0, res=None):
    """Build a uniform grid over P primitive boxes.

    Parameters
    ----------
    lo, hi : (P, 3) array_like
        Primitive boxes.
    density : float
        λ, target cells per primitive (Cleary & Wyvill: a small constant; 2–4 is typical).
    res : (3,) int, optional
        Explicit resolution instead of :func:`grid_resolution`.
    """
    lo, hi = _as_boxes(lo, hi)
    if lo.shape[0] == 0:
        raise ValueError("build_grid: no primitives")
    if not density > 0:
        raise ValueError(f"build_grid: density must be positive, got {density}")
    glo = lo.min(axis=0)
    ghi = hi.max(axis=0)
    if res is None:
        res = grid_resolution(glo, ghi, lo.shape[0], density)
    res = np.asarray(res, np.int64).reshape(3)
    if np.any(res < 1) or int(np.prod(res)) > (1 << 27):
        raise ValueError(f"build_grid: resolution {res.tolist()} must be >= 1 per axis and <= 2^27 cells")
    ext = ghi - glo
    cs = np.where(ext > 0, ext / res, 1.0)
    # the last cell must reach the box's max despite rounding
    ghi = np.where(ext > 0, glo + cs * res, glo + 1.0)
    ghi = np.maximum(ghi, hi.max(axis=0))
    counts, refs = _build_grid_kernel(lo, hi, glo, cs, res)
    return Grid(glo, ghi, res, cs, counts, refs)


@njit(inline="always")
def _axis_init(ok, dk, ik, t0, lok, csk, rk):
    """Cell index, step, t of the next boundary and t per cell along one axis."""
    c = int(math.floor((ok + t0 * dk - lok) / csk))
    c = min(max(c, 0), rk - 1)
    if dk > 0.0:
        return c, 1, (lok + (c + 1) * csk - ok) * ik, csk * ik
    if dk < 0.0:
        return c, -1, (lok + c * csk - ok) * ik, -csk * ik
    return c, 0, np.inf, np.inf


@njit(_nrt=False)
def intersect_grid(g, p0, e1, e2, o, d, tmin, tmax):
    """Closest hit of the ray with the triangles (p0, e1, e2 arrays) through the grid ``g`` (3D-DDA).

    Returns ``(prim, t, b1, b2)``, ``prim = -1`` and ``t = inf`` on a miss.
    """
    inv = safe_inv_dir(d)
    hit, t0, t1 = ray_box_tuple((g.lo[0], g.lo[1], g.lo[2]), (g.hi[0], g.hi[1], g.hi[2]), o, inv, zero_mask(d),
                                tmin, tmax)
    if not hit:
        return -1, np.inf, 0.0, 0.0
    rx = g.res[0]
    ry = g.res[1]
    rz = g.res[2]
    # ---- the cell containing the entry point [Amanatides & Woo, initialisation] ----
    cx, sx, nx, dx = _axis_init(o[0], d[0], inv[0], t0, g.lo[0], g.cell_size[0], rx)
    cy, sy, ny, dy = _axis_init(o[1], d[1], inv[1], t0, g.lo[1], g.cell_size[1], ry)
    cz, sz, nz, dz = _axis_init(o[2], d[2], inv[2], t0, g.lo[2], g.cell_size[2], rz)
    best_t = tmax
    best = -1
    bb1 = 0.0
    bb2 = 0.0
    while True:
        c = (cz * ry + cy) * rx + cx
        for j in range(g.cell_start[c], g.cell_start[c + 1]):
            p = g.cell_prims[j]
            h, t, u, v = intersect_triangle_mt(o, d, (p0[p, 0], p0[p, 1], p0[p, 2]), (e1[p, 0], e1[p, 1], e1[p, 2]),
                                               (e2[p, 0], e2[p, 1], e2[p, 2]), tmin, best_t)
            if h:
                best_t = t
                best = p
                bb1 = u
                bb2 = v
        # ---- step to the neighbour across the nearest boundary ----
        if nx < ny:
            k = 0 if nx < nz else 2
        else:
            k = 1 if ny < nz else 2
        t_exit = nx if k == 0 else (ny if k == 1 else nz)
        # t-range check: nothing in later cells can beat a hit before this cell's exit
        if best_t <= t_exit * _SHRINK or t_exit > t1:
            break
        if k == 0:
            nx += dx
            cx += sx
            if cx < 0 or cx >= rx:
                break
        elif k == 1:
            ny += dy
            cy += sy
            if cy < 0 or cy >= ry:
                break
        else:
            nz += dz
            cz += sz
            if cz < 0 or cz >= rz:
                break
    if best < 0:
        return -1, np.inf, 0.0, 0.0
    return best, best_t, bb1, bb2


@pjit
def _grid_kernel(g, p0, e1, e2, O, D, tmin, tmax, prim, t, b1, b2):
    for i in prange(O.shape[0]):
        p, ti, u, v = intersect_grid(g, p0, e1, e2, (O[i, 0], O[i, 1], O[i, 2]), (D[i, 0], D[i, 1], D[i, 2]),
                                     tmin[i], tmax[i])
        prim[i] = p
        t[i] = ti
        b1[i] = u
        b2[i] = v


def trace_grid(g, p0, e1, e2, o, d, tmin=0.0, tmax=np.inf):
    """Closest hits of many rays through the grid: ``(prim, t, b1, b2)`` arrays."""
    p0, e1, e2 = _tri_arrays(p0, e1, e2)
    if g.cell_prims.shape[0] and int(g.cell_prims.max()) >= p0.shape[0]:
        raise ValueError("trace_grid: the grid references more triangles than given")
    O, D, t0, t1 = as_rays(o, d, tmin, tmax, "trace_grid")
    prim, t, b1, b2 = empty_hits(O.shape[0])
    _grid_kernel(g, p0, e1, e2, O, D, t0, t1, prim, t, b1, b2)
    return prim, t, b1, b2


def grid_stats(g):
    """Cells, empty fraction, references per primitive, mean and max primitives per cell."""
    per = np.diff(g.cell_start)
    n_prims = int(g.cell_prims.max()) + 1 if g.cell_prims.shape[0] else 0
    return {"cells": int(per.shape[0]), "res": [int(r) for r in g.res], "empty_frac": float((per == 0).mean()),
            "refs_per_prim": float(g.cell_prims.shape[0] / max(n_prims, 1)),
            "mean_per_cell": float(per.mean()), "max_per_cell": int(per.max())}
