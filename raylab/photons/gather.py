"""Gathering: the radiance estimate from a photon map (lecture §14).

The slide's derivation: the reflected radiance L(x, ω_o) = ∫ f(ω_i, ω_o) L_i cos θ_i dω_i, and
L_i cos θ_i dω_i = d²Φ/dA, so L(x, ω_o) = ∫ f d²Φ/dA ≈ (1/πr²) Σ_k f(ω_k, ω_o) ΔΦ_k over the
photons inside the disc of radius r around x: the k nearest (r the distance to the k-th, a
**k-NN** estimate) or all within a fixed r (**fixed radius**).

f is the BSDF of the gather point with the photon's incident direction ω_k. The photon density
is per unit geometric area, so with shading normals a photon adds f·|ω_k·n_s|/|ω_k·n_g|·ΔΦ_k:
``bsdf_eval`` (which is f·|ω_k·n_s|) divided by |ω_k·n_g|; without shading normals, f·ΔΦ_k.
A photon on the back of a one-sided surface, or arriving from below the gather point's surface,
gets f = 0 from the BSDF's side test.

The **cone filter** (Jensen 2001, §7.2.1) weights a photon at distance d by w = 1 − d/(k_c·r) and
normalises by 1 − 2/(3k_c) (k_c = 1 here), sharpening edges of caustics at the cost of noise.
"""
import math
from typing import NamedTuple

import numpy as np

from raylab._jit import njit
from raylab.materials.bsdf import bsdf_eval
from raylab.photons.kdtree import balance, knn, radius_search

FILTER_BOX = 0
FILTER_CONE = 1
FILTERS = {"box": FILTER_BOX, "cone": FILTER_CONE}
CONE_K = 1.0


class PhotonMap(NamedTuple):
    """A balanced photon store: the fields of :class:`raylab.photons.kdtree.PhotonTree` (so the
    map is itself a tree for ``knn`` and ``radius_search``; flat, because Numba's parallel loops
    do not take nested tuples of arrays), the photons' power, direction and flag (in input
    order, the rows the queries return), 1/N (N the photon paths emitted) and the origin
    (ox, oy, oz) the positions are relative to (:class:`raylab.photons.trace.Photons`)."""
    pos: np.ndarray
    axis: np.ndarray
    index: np.ndarray
    n: int
    power: np.ndarray
    wi: np.ndarray
    flag: np.ndarray
    inv_n: float
    ox: float
    oy: float
    oz: float


def build_map(photons, flags=None):
    """Balance the photons (all, or those whose flag has a bit of ``flags``) -> :class:`PhotonMap`.

    An empty selection still gives a valid map (one photon of zero power, far away), so the
    kernels need no special case."""
    keep = slice(None) if flags is None else (photons.flag & flags) != 0
    pos, power, wi, flag = photons.pos[keep], photons.power[keep], photons.wi[keep], photons.flag[keep]
    if pos.shape[0] == 0:
        pos = np.full((1, 3), 1e30, np.float32)     # far from everything
        power = np.zeros((1, 3), np.float32)
        wi = np.zeros((1, 3), np.float32)
        flag = np.zeros(1, np.int8)
    tree = balance(np.ascontiguousarray(pos))
    return PhotonMap(tree.pos, tree.axis, tree.index, tree.n, np.ascontiguousarray(power), np.ascontiguousarray(wi), np.ascontiguousarray(flag),
                     1.0 / max(int(photons.n_emitted), 1), *(float(v) for v in photons.origin))


def empty_map():
    """A map without photons, for a kernel that takes a map it will not read."""
    from raylab.photons.trace import Photons
    z = np.zeros((0, 3), np.float32)
    return build_map(Photons(z, z, z, np.zeros(0, np.int8), 1, 0, 0, np.zeros(3)))


@njit(inline="always")
def photon_f(scene, m, wo, ng, ns, pm, j):
    """f(ω_j, ω_o)·|ω_j·n_s|/|ω_j·n_g| of photon ``j`` at the gather point (module docstring)."""
    w = (float(pm.wi[j, 0]), float(pm.wi[j, 1]), float(pm.wi[j, 2]))
    c = abs(w[0] * ng[0] + w[1] * ng[1] + w[2] * ng[2])
    if not c > 0.0:
        return (0.0, 0.0, 0.0)
    f = bsdf_eval(scene, m, wo, w, ng, ns, 0)
    return (f[0] / c, f[1] / c, f[2] / c)


@njit(_nrt=False)
def estimate_knn(scene, pm, m, x, ng, ns, wo, k, max_d2, mask, filt, heap_d2, heap_idx):
    """The k-NN radiance estimate L ≈ Σ f ΔΦ / (πr²) at ``x`` (module docstring).

    The disc is the k nearest photons' (r² = the k-th distance²; the k-th photon itself is left
    out of the sum [Loftsgaarden & Quesenberry 1965]), or r² = ``max_d2`` when fewer than k lie
    inside it. Only photons with a ``mask`` flag bit add power (the others still set
    the disc: a valid estimate of the masked photons' density). Returns ((r, g, b), r²).
    """
    cnt, d2far = knn(pm, x[0] - pm.ox, x[1] - pm.oy, x[2] - pm.oz, k, max_d2, heap_d2, heap_idx)
    if cnt == 0:
        return (0.0, 0.0, 0.0), max_d2
    r2 = d2far if (cnt >= k or not max_d2 < np.inf) else max_d2
    if not r2 > 0.0:
        return (0.0, 0.0, 0.0), r2
    r = 0.0
    g = 0.0
    b = 0.0
    rad = math.sqrt(r2)
    # a full heap's farthest photon (entry 0) only marks the disc's edge: (k − 1)/(πr²) is the
    # unbiased density of uniformly scattered photons, k/(πr²) overestimates it by k/(k − 1)
    first = 1 if (cnt >= k and r2 == d2far) else 0
    for i in range(first, cnt):
        j = heap_idx[i]
        if (pm.flag[j] & mask) == 0:
            continue
        f = photon_f(scene, m, wo, ng, ns, pm, j)
        w = 1.0
        if filt == FILTER_CONE:
            w = 1.0 - math.sqrt(heap_d2[i]) / (CONE_K * rad)
        r += f[0] * pm.power[j, 0] * w
        g += f[1] * pm.power[j, 1] * w
        b += f[2] * pm.power[j, 2] * w
    norm = pm.inv_n / (math.pi * r2)
    if filt == FILTER_CONE:
        norm /= 1.0 - 2.0 / (3.0 * CONE_K)
    return (r * norm, g * norm, b * norm), r2


@njit(_nrt=False)
def gather_radius(scene, pm, m, x, ng, ns, wo, r2, mask, out_idx, stack):
    """Σ f·power over the photons within r² of ``x`` with a ``mask`` flag bit (not divided by
    N or πr²: PPM keeps these sums) and their number M.

    Returns ((r, g, b), M, total): ``total`` is the number of photons the query found; when it
    exceeds ``len(out_idx)`` the sums are incomplete and the caller must retry with a larger
    buffer.
    """
    total = radius_search(pm, x[0] - pm.ox, x[1] - pm.oy, x[2] - pm.oz, r2, out_idx, stack)
    n = min(total, out_idx.shape[0])
    r = 0.0
    g = 0.0
    b = 0.0
    M = 0
    for i in range(n):
        j = out_idx[i]
        if (pm.flag[j] & mask) == 0:
            continue
        M += 1
        f = photon_f(scene, m, wo, ng, ns, pm, j)
        r += f[0] * pm.power[j, 0]
        g += f[1] * pm.power[j, 1]
        b += f[2] * pm.power[j, 2]
    return (r, g, b), M, total
