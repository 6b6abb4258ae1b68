"""Brute force: every ray against every primitive — the reference the acceleration structures
are tested against (Lecture §6: "the problem — many triangles").

O(N_rays · P). It uses the same primitive tests as the BVH (:func:`raylab.geometry.primitives.intersect_prim`),
so on the same rays a correct acceleration structure returns bitwise the same ``t``; only the
primitive id may differ when two primitives are hit at exactly the same ``t`` (a ray through a
shared edge).
"""
import numpy as np
from numba import prange

from raylab._jit import njit, pjit
from raylab.accel.bvh import as_rays, empty_hits
from raylab.geometry.primitives import intersect_prim, intersect_prim_watertight


@njit(_nrt=False)
def intersect_brute(scene, o, d, tmin, tmax):
    """Closest hit by testing every primitive; returns ``(prim, t, b1, b2)`` like :func:`raylab.accel.bvh.intersect`."""
    best_t = tmax
    best = -1
    bb1 = 0.0
    bb2 = 0.0
    for p in range(scene.prim_mat.shape[0]):
        h, t, u, v = intersect_prim(scene, p, o, d, tmin, best_t)
        if h:
            best_t = t
            best = p
            bb1 = u
            bb2 = v
    if best < 0:
        return -1, np.inf, 0.0, 0.0
    return best, best_t, bb1, bb2


@njit(_nrt=False)
def intersect_brute_watertight(scene, o, d, tmin, tmax):
    """:func:`intersect_brute` with the watertight triangle test."""
    best_t = tmax
    best = -1
    bb1 = 0.0
    bb2 = 0.0
    for p in range(scene.prim_mat.shape[0]):
        h, t, u, v = intersect_prim_watertight(scene, p, o, d, tmin, best_t)
        if h:
            best_t = t
            best = p
            bb1 = u
            bb2 = v
    if best < 0:
        return -1, np.inf, 0.0, 0.0
    return best, best_t, bb1, bb2


@njit(_nrt=False)
def occluded_brute(scene, o, d, tmin, tmax):
    """Any hit in [tmin, tmax] by testing every primitive."""
    for p in range(scene.prim_mat.shape[0]):
        h, t, u, v = intersect_prim(scene, p, o, d, tmin, tmax)
        if h:
            return True
    return False


@pjit
def _brute_kernel(scene, O, D, tmin, tmax, prim, t, b1, b2):
    for i in prange(O.shape[0]):
        p, ti, u, v = intersect_brute(scene, (O[i, 0], O[i, 1], O[i, 2]), (D[i, 0], D[i, 1], D[i, 2]),
                                      tmin[i], tmax[i])
        prim[i] = p
        t[i] = ti
        b1[i] = u
        b2[i] = v


@pjit
def _brute_kernel_wt(scene, O, D, tmin, tmax, prim, t, b1, b2):
    for i in prange(O.shape[0]):
        p, ti, u, v = intersect_brute_watertight(scene, (O[i, 0], O[i, 1], O[i, 2]), (D[i, 0], D[i, 1], D[i, 2]),
                                                 tmin[i], tmax[i])
        prim[i] = p
        t[i] = ti
        b1[i] = u
        b2[i] = v


@pjit
def _brute_occluded_kernel(scene, O, D, tmin, tmax, out):
    for i in prange(O.shape[0]):
        out[i] = occluded_brute(scene, (O[i, 0], O[i, 1], O[i, 2]), (D[i, 0], D[i, 1], D[i, 2]),
                                tmin[i], tmax[i])


def trace_brute(scene, o, d, tmin=0.0, tmax=np.inf, watertight=False):
    """Closest hits of many rays by brute force: ``(prim, t, b1, b2)`` arrays (see :func:`raylab.accel.bvh.trace`)."""
    O, D, t0, t1 = as_rays(o, d, tmin, tmax, "trace_brute")
    prim, t, b1, b2 = empty_hits(O.shape[0])
    (_brute_kernel_wt if watertight else _brute_kernel)(scene, O, D, t0, t1, prim, t, b1, b2)
    return prim, t, b1, b2


def trace_occluded_brute(scene, o, d, tmin=0.0, tmax=np.inf):
    """Any-hit of many rays by brute force: bool array."""
    O, D, t0, t1 = as_rays(o, d, tmin, tmax, "trace_occluded_brute")
    out = np.empty(O.shape[0], np.bool_)
    _brute_occluded_kernel(scene, O, D, t0, t1, out)
    return out
