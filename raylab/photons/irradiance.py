"""Precomputed irradiance at photons (Christensen 1999): fast final gathering (lecture §14, §16).

A final-gather ray reads the photon map where it lands; with k = 64 nearest photons and a BSDF
evaluation for each, that lookup costs more than the ray. Christensen's observation: on a
Lambertian surface the radiance estimate is ρ/π · E with E the irradiance, so E can be estimated
once at a subset of the photons (every ``every``-th, in emission order) and a gather ray then
needs only the **nearest** such point whose normal agrees with the surface's: one small k-NN
query and no BSDF evaluations.

E at photon j from its k nearest photons i of the global map that lie on a surface facing the
same way (nᵢ·nⱼ > ``NORMAL_COS``; the normals are stored by the photon tracer) and arrive from
its front (ωᵢ·nⱼ > 0):

    Eⱼ = Σᵢ ΔΦᵢ / (π r²),   r the distance to the k-th photon (itself left out, as in
    :func:`raylab.photons.gather.estimate_knn`).

The irradiance points are stored as a :class:`raylab.photons.gather.PhotonMap` whose ``power``
holds E (already divided by N and πr²: ``inv_n`` = 1) and whose ``wi`` holds the normal, so the
same kd-tree serves them. A lookup that finds no point with an agreeing normal within the map's
radius returns False and the caller falls back to the full estimate.

References
----------
.. [1] P. H. Christensen, "Faster photon map global illumination", Journal of Graphics Tools
   4(3), 1999.
.. [2] H. W. Jensen, *Realistic Image Synthesis Using Photon Mapping*, 2001, §9.3.
"""
import math

import numba
import numpy as np
from numba import prange

from raylab._jit import njit, pjit
from raylab.photons.gather import PhotonMap
from raylab.photons.kdtree import balance, knn

NORMAL_COS = 0.9
"""Photons on surfaces turned by more than ~26° from the query's count as another surface."""
LOOKUP_K = 8
"""Irradiance points examined per lookup (the nearest with an agreeing normal wins)."""


@pjit
def _irradiance_at(pm, P, NRM, sel, k, max_d2, E, heap_d2, heap_idx):
    for s in prange(sel.shape[0]):
        tid = numba.get_thread_id()
        j = sel[s]
        hd = heap_d2[tid]
        hi = heap_idx[tid]
        cnt, d2far = knn(pm, float(P[j, 0]), float(P[j, 1]), float(P[j, 2]), k, max_d2, hd, hi)
        r2 = d2far if (cnt >= k or not max_d2 < np.inf) else max_d2
        e0 = 0.0
        e1 = 0.0
        e2 = 0.0
        if cnt > 0 and r2 > 0.0:
            n0 = float(NRM[j, 0])
            n1 = float(NRM[j, 1])
            n2 = float(NRM[j, 2])
            first = 1 if (cnt >= k and r2 == d2far) else 0
            for q in range(first, cnt):
                i = hi[q]
                if NRM[i, 0] * n0 + NRM[i, 1] * n1 + NRM[i, 2] * n2 <= NORMAL_COS:
                    continue
                if pm.wi[i, 0] * n0 + pm.wi[i, 1] * n1 + pm.wi[i, 2] * n2 <= 0.0:
                    continue
                e0 += pm.power[i, 0]
                e1 += pm.power[i, 1]
                e2 += pm.power[i, 2]
            norm = pm.inv_n / (math.pi * r2)
            e0 *= norm
            e1 *= norm
            e2 *= norm
        E[s, 0] = e0
        E[s, 1] = e1
        E[s, 2] = e2


def build_irradiance_map(photons, pm, every=4, k=64, max_d2=np.inf):
    """Irradiance at every ``every``-th photon of ``photons`` (with normals) from the global map
    ``pm`` built from the same photons -> a :class:`PhotonMap` of irradiance points (module
    docstring)."""
    if photons.nrm.shape[0] != photons.pos.shape[0]:
        raise ValueError("build_irradiance_map needs photons traced with store_normals=True")
    n = photons.pos.shape[0]
    sel = np.arange(0, n, max(int(every), 1), dtype=np.int64)
    nthreads = numba.config.NUMBA_NUM_THREADS
    E = np.zeros((sel.size, 3))
    _irradiance_at(pm, photons.pos, photons.nrm, sel, int(k), float(max_d2), E, np.zeros((nthreads, k)),
                   np.zeros((nthreads, k), np.int64))
    if sel.size == 0:        # a valid map without points: one far away with no irradiance
        pos = np.full((1, 3), 1e30, np.float32)
        E = np.zeros((1, 3))
        nrm = np.zeros((1, 3), np.float32)
    else:
        pos = np.ascontiguousarray(photons.pos[sel])
        nrm = np.ascontiguousarray(photons.nrm[sel])
    tree = balance(pos)
    return PhotonMap(tree.pos, tree.axis, tree.index, tree.n, np.ascontiguousarray(E, np.float32), nrm,
                     np.zeros(pos.shape[0], np.int8), 1.0, pm.ox, pm.oy, pm.oz)


@njit(_nrt=False)
def lookup_irradiance(imap, x, n, max_d2, heap_d2, heap_idx):
    """(found, E): the irradiance of the nearest point of ``imap`` within ``max_d2`` whose
    normal agrees with ``n`` (of ``LOOKUP_K`` candidates)."""
    cnt, d2far = knn(imap, x[0] - imap.ox, x[1] - imap.oy, x[2] - imap.oz, LOOKUP_K, max_d2, heap_d2, heap_idx)
    best = -1
    best_d2 = np.inf
    for q in range(cnt):
        i = heap_idx[q]
        if imap.wi[i, 0] * n[0] + imap.wi[i, 1] * n[1] + imap.wi[i, 2] * n[2] > NORMAL_COS and heap_d2[q] < best_d2:
            best_d2 = heap_d2[q]
            best = i
    if best < 0:
        return False, (0.0, 0.0, 0.0)
    return True, (float(imap.power[best, 0]), float(imap.power[best, 1]), float(imap.power[best, 2]))
