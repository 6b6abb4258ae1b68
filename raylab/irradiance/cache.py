"""The irradiance cache: records, Ward's weight, gradient interpolation and an octree (lecture §16).

A record i holds a position pᵢ, a normal nᵢ, the irradiance Eᵢ, its radius Rᵢ and the rotational
and translational gradients ∇ᵣEᵢ, ∇ₜEᵢ (:mod:`raylab.irradiance.hemisphere`). At a point p with
normal n, Ward's weight (Ward et al. 1988; the slide's formula)

    wᵢ(p, n) = 1 / ( ‖p − pᵢ‖/Rᵢ + √(1 − n·nᵢ) )

says how well record i predicts E there; the record is **usable** when wᵢ > 1/a, a the accuracy
parameter, and lies not in front of p (Ward's test (p − pᵢ)·(n + nᵢ)/2 ≥ −``FRONT_TOL``·Rᵢ:
a record in front of p sees light that p does not). The interpolated irradiance is

    E(p, n) = Σ wᵢ · max(0, Eᵢ + (nᵢ × n)·∇ᵣEᵢ + (p − pᵢ)·∇ₜEᵢ) / Σ wᵢ

over the usable records (gradients optional, ``gradients=0``: the plain Ward 1988 average;
clamped at 0 per channel as Mitsuba 0.6 does, so an extrapolation never makes light negative).
No usable record: a miss, and Algorithm 5 computes a new record there.

A record can only be usable where ‖p − pᵢ‖ < a·Rᵢ (n = nᵢ), its **sphere of influence**. The
octree (Ward's structure) stores record i in every node, at the depth where the node's edge is
at least 2aRᵢ, whose cube meets that sphere's bounding box (at most 8 nodes): the lookup at p
walks the one root-to-leaf chain of cubes that contain p and tests the records stored along it,
each of them once. Its cost is the depth plus the records tested, against all records for the
brute-force scan :func:`interpolate_brute` (the tests check the two agree exactly; ``raylab
bench-ic`` measures the speed-up).

Records are added **serially**, in the order the caller gives (:func:`insert_records`), each one
after checking that the records already inserted do not make it redundant: with candidates
computed in parallel and inserted in a fixed order the cache is the same for a seed at any
thread count.

Storage: flat arrays in :class:`CacheArrays` (a NamedTuple the kernels take; the Python
:class:`IrradianceCache` grows them by doubling).
"""
import math
from typing import NamedTuple

import numpy as np

from raylab._jit import njit

FRONT_TOL = 0.05
"""Ward's "in front" test tolerance, relative to Rᵢ."""
MAX_DEPTH = 20
"""Octree levels below the root."""
_W_MAX = 1e12   # weight of a query exactly at a record (the formula's 1/0)
_BELOW_ONE = 1.0 - 2.0 ** -53


class CacheArrays(NamedTuple):
    """The records (``count`` rows used of p, n, E (·, 3), R (·,), gr, gt (·, 3, 3)
    ``[record, channel, axis]``) and the octree: ``child`` (nodes, 8) int64 (−1: none), ``head``
    (nodes,) the first entry of a node's list, ``ent_rec`` / ``ent_next`` the entries' record
    and the next entry (−1 ends a list); the root cube's corner ``lo`` and edge ``size``;
    ``counts`` = [records, nodes, entries]."""
    p: np.ndarray
    n: np.ndarray
    E: np.ndarray
    R: np.ndarray
    gr: np.ndarray
    gt: np.ndarray
    child: np.ndarray
    head: np.ndarray
    ent_rec: np.ndarray
    ent_next: np.ndarray
    lo: np.ndarray
    size: float
    counts: np.ndarray


@njit(inline="always")
def ward_weight(p, n, pi, ni, Ri):
    """Ward's wᵢ(p, n) = 1/(‖p − pᵢ‖/Rᵢ + √(1 − n·nᵢ)), and 0 for a record in front of p."""
    dx = p[0] - pi[0]
    dy = p[1] - pi[1]
    dz = p[2] - pi[2]
    # in front: (p − pᵢ)·(n + nᵢ)/2 < −tol·Rᵢ
    if 0.5 * (dx * (n[0] + ni[0]) + dy * (n[1] + ni[1]) + dz * (n[2] + ni[2])) < -FRONT_TOL * Ri:
        return 0.0
    c = n[0] * ni[0] + n[1] * ni[1] + n[2] * ni[2]
    den = math.sqrt(dx * dx + dy * dy + dz * dz) / Ri + math.sqrt(max(0.0, 1.0 - c))
    return 1.0 / den if den > 1.0 / _W_MAX else _W_MAX


@njit(inline="always")
def _record_term(c, i, p, n, w, gradients, acc):
    """Add wᵢ·max(0, Eᵢ + (nᵢ × n)·∇ᵣEᵢ + (p − pᵢ)·∇ₜEᵢ) into ``acc`` (r, g, b)."""
    pi0 = c.p[i, 0]
    pi1 = c.p[i, 1]
    pi2 = c.p[i, 2]
    if gradients:
        ni0 = c.n[i, 0]
        ni1 = c.n[i, 1]
        ni2 = c.n[i, 2]
        # nᵢ × n: the axis (times the sine of the angle) that turns nᵢ into n
        x0 = ni1 * n[2] - ni2 * n[1]
        x1 = ni2 * n[0] - ni0 * n[2]
        x2 = ni0 * n[1] - ni1 * n[0]
        d0 = p[0] - pi0
        d1 = p[1] - pi1
        d2 = p[2] - pi2
        e0 = (c.E[i, 0] + x0 * c.gr[i, 0, 0] + x1 * c.gr[i, 0, 1] + x2 * c.gr[i, 0, 2]
              + d0 * c.gt[i, 0, 0] + d1 * c.gt[i, 0, 1] + d2 * c.gt[i, 0, 2])
        e1 = (c.E[i, 1] + x0 * c.gr[i, 1, 0] + x1 * c.gr[i, 1, 1] + x2 * c.gr[i, 1, 2]
              + d0 * c.gt[i, 1, 0] + d1 * c.gt[i, 1, 1] + d2 * c.gt[i, 1, 2])
        e2 = (c.E[i, 2] + x0 * c.gr[i, 2, 0] + x1 * c.gr[i, 2, 1] + x2 * c.gr[i, 2, 2]
              + d0 * c.gt[i, 2, 0] + d1 * c.gt[i, 2, 1] + d2 * c.gt[i, 2, 2])
        return (acc[0] + w * max(e0, 0.0), acc[1] + w * max(e1, 0.0), acc[2] + w * max(e2, 0.0))
    return (acc[0] + w * c.E[i, 0], acc[1] + w * c.E[i, 1], acc[2] + w * c.E[i, 2])


@njit(_nrt=False)
def interpolate(c, p, n, a, gradients):
    """E(p, n) from the usable records found by the octree.

    Returns (found, (r, g, b), weight sum, records tested).
    """
    inv_a = 1.0 / a
    acc = (0.0, 0.0, 0.0)
    wsum = 0.0
    tested = 0
    if c.counts[1] == 0:
        return False, acc, 0.0, 0
    # a point outside the root cube descends through the boundary cells nearest to it: a record
    # whose sphere reaches the point is linked there (its cell range is clamped the same way)
    q0 = min(max((p[0] - c.lo[0]) / c.size, 0.0), _BELOW_ONE)
    q1 = min(max((p[1] - c.lo[1]) / c.size, 0.0), _BELOW_ONE)
    q2 = min(max((p[2] - c.lo[2]) / c.size, 0.0), _BELOW_ONE)
    node = 0
    for level in range(MAX_DEPTH + 1):
        e = c.head[node]
        while e >= 0:
            i = c.ent_rec[e]
            tested += 1
            w = ward_weight(p, n, (c.p[i, 0], c.p[i, 1], c.p[i, 2]), (c.n[i, 0], c.n[i, 1], c.n[i, 2]), c.R[i])
            if w > inv_a:
                acc = _record_term(c, i, p, n, w, gradients, acc)
                wsum += w
            e = c.ent_next[e]
        if level == MAX_DEPTH:
            break
        scale = float(2 << level)                 # 2^(level+1) cells per axis one level down
        ch = ((int(q0 * scale) & 1) | ((int(q1 * scale) & 1) << 1) | ((int(q2 * scale) & 1) << 2))
        node = c.child[node, ch]
        if node < 0:
            break
    if wsum > 0.0:
        return True, (acc[0] / wsum, acc[1] / wsum, acc[2] / wsum), wsum, tested
    return False, acc, 0.0, tested


@njit(_nrt=False)
def interpolate_brute(c, p, n, a, gradients):
    """:func:`interpolate` by testing every record (the reference the octree is tested against)."""
    inv_a = 1.0 / a
    acc = (0.0, 0.0, 0.0)
    wsum = 0.0
    for i in range(c.counts[0]):
        w = ward_weight(p, n, (c.p[i, 0], c.p[i, 1], c.p[i, 2]), (c.n[i, 0], c.n[i, 1], c.n[i, 2]), c.R[i])
        if w > inv_a:
            acc = _record_term(c, i, p, n, w, gradients, acc)
            wsum += w
    if wsum > 0.0:
        return True, (acc[0] / wsum, acc[1] / wsum, acc[2] / wsum), wsum, c.counts[0]
    return False, acc, 0.0, c.counts[0]


@njit(_nrt=False)
def _new_node(c):
    k = c.counts[1]
    if k >= c.child.shape[0]:
        return -1
    for j in range(8):
        c.child[k, j] = -1
    c.head[k] = -1
    c.counts[1] = k + 1
    return k


@njit(inline="always")
def _cell_range(x, rho, lo, cs, cells):
    """First and last cell index along one axis that [x − ρ, x + ρ] meets, clamped to the grid."""
    i0 = min(max(int(math.floor((x - rho - lo) / cs)), 0), cells - 1)
    i1 = min(max(int(math.floor((x + rho - lo) / cs)), 0), cells - 1)
    return i0, i1


@njit(_nrt=False)
def _octree_add(c, i, a):
    """Link record ``i`` into the nodes that its sphere of influence meets (module docstring).
    Returns False when the node or entry arrays are full (nothing half-linked stays visible:
    the caller grows them and links the record again from scratch)."""
    rho = a * c.R[i]
    if c.counts[1] == 0 and _new_node(c) < 0:
        return False
    depth = MAX_DEPTH
    if rho > 0.0:
        depth = int(math.floor(math.log2(c.size / (2.0 * rho)))) if rho < 0.5 * c.size else 0
        depth = min(max(depth, 0), MAX_DEPTH)
    cells = 1 << depth
    cs = c.size / cells
    x0, x1 = _cell_range(c.p[i, 0], rho, c.lo[0], cs, cells)
    y0, y1 = _cell_range(c.p[i, 1], rho, c.lo[1], cs, cells)
    z0, z1 = _cell_range(c.p[i, 2], rho, c.lo[2], cs, cells)
    # room first, so that a record is linked into all of its nodes or none
    need_nodes = 8 * depth
    need_ent = 8
    if c.counts[1] + need_nodes > c.child.shape[0] or c.counts[2] + need_ent > c.ent_rec.shape[0]:
        return False
    for ix in range(x0, x1 + 1):
        for iy in range(y0, y1 + 1):
            for iz in range(z0, z1 + 1):
                node = 0
                for level in range(depth):
                    sh = depth - 1 - level
                    ch = ((ix >> sh) & 1) | (((iy >> sh) & 1) << 1) | (((iz >> sh) & 1) << 2)
                    nxt = c.child[node, ch]
                    if nxt < 0:
                        nxt = _new_node(c)
                        c.child[node, ch] = nxt
                    node = nxt
                e = c.counts[2]
                c.ent_rec[e] = i
                c.ent_next[e] = c.head[node]
                c.head[node] = e
                c.counts[2] = e + 1
    return True


@njit(_nrt=False)
def insert_records(c, cp, cn, cE, cR, cgr, cgt, start, a):
    """Insert candidates ``start, start+1, ...`` in order, each only if the cache does not already
    cover its point (``interpolate`` finds a usable record: an earlier candidate of the same
    round covers it). Returns (next candidate, records inserted): the next candidate is
    ``len(cR)`` when all were processed, less when the arrays are full (grow and call again)."""
    added = 0
    for k in range(start, cR.shape[0]):
        pk = (cp[k, 0], cp[k, 1], cp[k, 2])
        nk = (cn[k, 0], cn[k, 1], cn[k, 2])
        found, E, ws, t = interpolate(c, pk, nk, a, 0)
        if found:
            continue
        i = c.counts[0]
        if i >= c.R.shape[0]:
            return k, added
        for ax in range(3):
            c.p[i, ax] = cp[k, ax]
            c.n[i, ax] = cn[k, ax]
            c.E[i, ax] = cE[k, ax]
            for ch in range(3):
                c.gr[i, ch, ax] = cgr[k, ch, ax]
                c.gt[i, ch, ax] = cgt[k, ch, ax]
        c.R[i] = cR[k]
        if not _octree_add(c, i, a):
            return k, added
        c.counts[0] = i + 1
        added += 1
    return cR.shape[0], added


class IrradianceCache:
    """The records and their octree, grown on demand (:class:`CacheArrays` for the kernels).

    Parameters
    ----------
    lo, hi : array-like (3,)
        Bounds of the points the cache will hold (the scene's); the root cube encloses them
        with a margin.
    a : float
        Ward's accuracy parameter (the weight threshold 1/a and the spheres of influence aRᵢ).
    capacity : int
        Initial number of records.
    """

    def __init__(self, lo, hi, a, capacity=1024):
        lo = np.asarray(lo, np.float64)
        hi = np.asarray(hi, np.float64)
        size = float(np.max(hi - lo))
        size = size * 1.02 + 1e-9 * max(1.0, float(np.max(np.abs(lo))))
        centre = 0.5 * (lo + hi)
        self.a = float(a)
        cap = int(capacity)
        self.arrays = CacheArrays(np.zeros((cap, 3)), np.zeros((cap, 3)), np.zeros((cap, 3)), np.zeros(cap),
                                  np.zeros((cap, 3, 3)), np.zeros((cap, 3, 3)), np.full((8 * cap, 8), -1, np.int64),
                                  np.full(8 * cap, -1, np.int64), np.zeros(8 * cap, np.int64),
                                  np.zeros(8 * cap, np.int64), centre - 0.5 * size, size, np.zeros(3, np.int64))

    def __len__(self):
        return int(self.arrays.counts[0])

    def insert(self, cp, cn, cE, cR, cgr, cgt):
        """Insert candidate records in order (:func:`insert_records`); returns how many were kept."""
        start = 0
        added = 0
        while True:
            start, k = insert_records(self.arrays, cp, cn, cE, cR, cgr, cgt, start, self.a)
            added += k
            if start >= cR.shape[0]:
                return added
            self._grow()

    def _grow(self):
        c = self.arrays
        n_rec, n_nodes, n_ent = (int(v) for v in c.counts)

        def grown(arr, used, fill=0):
            out = np.full((2 * arr.shape[0] + 64,) + arr.shape[1:], fill, arr.dtype)
            out[:used] = arr[:used]
            return out

        self.arrays = c._replace(p=grown(c.p, n_rec), n=grown(c.n, n_rec), E=grown(c.E, n_rec), R=grown(c.R, n_rec),
                                 gr=grown(c.gr, n_rec), gt=grown(c.gt, n_rec), child=grown(c.child, n_nodes, -1),
                                 head=grown(c.head, n_nodes, -1), ent_rec=grown(c.ent_rec, n_ent),
                                 ent_next=grown(c.ent_next, n_ent))

    def records(self):
        """The records as a dict of arrays (copies): p, n, E, R, gr, gt."""
        k = len(self)
        c = self.arrays
        return {name: getattr(c, name)[:k].copy() for name in ("p", "n", "E", "R", "gr", "gt")}
