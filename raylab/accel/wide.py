"""The 4-wide BVH the queries traverse: the binary SAH tree collapsed into BVH4 nodes (Lecture §6).

Why a second layout. The binary tree of :mod:`raylab.accel.bvh` is the lecture's structure and
what the SAH build produces; traversing it visits about two nodes per level, each a dependent
memory access. Collapsing it into a tree with 4 children per node (Dammertz et al. 2008;
Wald et al. 2008; the layout Embree traverses) halves the depth, tests the 4 children's boxes
in one SIMD instruction sequence (:func:`raylab.accel.aabb.ray_box4`) and stores them in one
128-byte row (two cache lines) instead of four scattered ones. Measured with
``raylab bench-accel`` (one thread, icospheres of 1 280 to 1.31 M triangles, the binary tree on
the same rays in the same run): 1.5–1.8× its throughput on coherent camera rays and 1.2–1.5× on
random rays, with the same hits.

Collapse — :func:`collapse_bvh4`
    Top-down: a wide node starts with the two children of a binary node and repeatedly replaces
    its interior child of largest surface area by that child's two children, until it has 4
    children or only leaves (the largest child is opened first, as Embree's wide builders do [3]).
    Binary leaves stay leaves. Wide nodes are written in depth-first order, first child next to
    its parent.

Node row — ``SceneArrays.bvh4_node``, int32 (N, 32)
    Words 0–23 are float32 child boxes as structure-of-arrays rows ``lo_x[4], hi_x[4],
    lo_y[4], hi_y[4], lo_z[4], hi_z[4]``, rounded outwards from the float64 boxes (each float32
    box contains its float64 box, so the robust slab test stays conservative and no hit is lost
    to the rounding). Words 24–27 are child references, 28–31 counts:

    * ``count == 0``: interior child, ``child`` is its node row;
    * ``count > 0``: a leaf of the triangles ``child … child + count − 1`` read directly (a leaf
      whose primitives are consecutive triangle ids, which they are after
      :func:`~raylab.accel.bvh.reorder_prims`; saves one dependent load per leaf);
    * ``count < 0``: any other leaf, the primitives ``bvh_prims[child : child − count]``;
    * an unused slot has an empty box (lo = +inf, hi = −inf), which every slab test rejects.

Traversal — three ways, the same closest hits
    :func:`traverse4` answers one ray: the renderer's queries (``bvh.intersect`` /
    ``occluded``), and batches in small scenes.

    :func:`traverse4_packet` answers up to 16 coherent rays (4×4 pixels of an image, or 8
    consecutive rays) together: one frustum test of each node's 4 boxes for the packet, each
    ray's own box test only at nodes with leaf children. Camera rays on the 1.31 M-triangle
    sphere are not waiting on memory (traced twice per scanline, the second pass from cache runs
    only 1.07× faster), they pay for a full node visit each: shared visits make 4×4 packets
    1.45–1.6× faster than a ray at a time (8-ray strips 1.15–1.2×).

    :func:`traverse4_stream` answers a batch with 16 rays in flight, one node visit of each in
    turn, prefetching what each reads next: an incoherent ray waits on memory at almost every
    level of a tree that outgrows the caches, and interleaving overlaps 16 such waits (random
    rays on that sphere 2.3–3.2× a ray at a time; in a scene that stays in cache it costs 15 %).
    On coherent rays it loses the branch predictor, which follows one ray's path well (0.6× a
    ray at a time).

    ``bvh.trace`` picks per chunk of rays. The interleaved traversal makes the same tests in the
    same order per ray (bit-identical results); a packet may report another primitive among
    ones hit at exactly the same t (shared edges).

References
----------
.. [1] H. Dammertz, J. Hanika, A. Keller, "Shallow Bounding Volume Hierarchies for Fast SIMD Ray
       Tracing of Incoherent Rays", EGSR 2008.
.. [2] I. Wald, C. Benthin, S. Boulos, "Getting Rid of Packets — Efficient SIMD Single-Ray
       Traversal using Multi-branching BVHs", IEEE Symposium on Interactive Ray Tracing 2008.
.. [3] I. Wald et al., "Embree: A Kernel Framework for Efficient CPU Ray Tracing", ACM TOG 33(4), 2014.
.. [4] T. Aila, S. Laine, "Understanding the Efficiency of Ray Traversal on GPUs", HPG 2009.
.. [5] R. Barringer, T. Akenine-Möller, "Dynamic Ray Stream Traversal", ACM TOG 33(4), 2014.
.. [6] I. Wald, P. Slusallek, C. Benthin, M. Wagner, "Interactive Rendering with Coherent Ray
       Tracing", Computer Graphics Forum 20(3), 2001 (ray packets).
.. [7] A. Reshetov, A. Soupikov, J. Hurley, "Multi-Level Ray Tracing Algorithm", ACM TOG 24(3),
       2005 (frustum culling of packets).
"""
import numpy as np
from numba import int64, uint64
from numba.cpython.unsafe.numbers import trailing_zeros

from raylab._jit import njit
from raylab.accel.aabb import FAR_SCALE, _slab, ray_box4, ray_box4_interval, safe_inv_dir, zero_mask
from raylab.accel.layout import MAX_DEPTH
from raylab.core.intrinsics import prefetch, stack_f64, stack_i32
from raylab.geometry.sphere import intersect_sphere
from raylab.geometry.triangle import intersect_triangle_mt, intersect_triangle_watertight

WIDTH = 4
"""Children per node."""
ROW = 32
"""int32 words per node row: 24 float32 box words, 4 child references, 4 counts."""
CHILD = 24
COUNT = 28
STACK = 192
"""Traversal stack entries: a visit pushes at most 3, and the tree is at most MAX_DEPTH deep."""


# ---- collapse ------------------------------------------------------------------------------------

@njit(inline="always")
def _f32_down(x):
    """A float32 ≤ x, within 2 ulps of x: float32(x) when that rounded down, else the rounding of
    x − |x|·2⁻²³ − 2⁻¹⁴⁹, which is at least half a float32 spacing below x (also for subnormals)."""
    y = np.float32(x)
    if np.float64(y) > x:
        y = np.float32(x - abs(x) * 2.0 ** -23 - 2.0 ** -149)
    return y


@njit(inline="always")
def _f32_up(x):
    """A float32 ≥ x (the mirror of :func:`_f32_down`)."""
    return -_f32_down(-x)


@njit
def _collapse_kernel(lo, hi, off, cnt, prims, n_tri, max_depth, nodes):
    boxes = nodes.view(np.float32)
    # pending wide nodes: (binary node, parent row, parent slot); DFS keeps the stack short
    cap = 3 * max_depth + 8
    st_b = np.empty(cap, np.int64)
    st_p = np.empty(cap, np.int64)
    st_s = np.empty(cap, np.int64)
    kids = np.empty(WIDTH, np.int64)
    st_b[0] = 0
    st_p[0] = -1
    st_s[0] = 0
    sp = 1
    nw = 0
    while sp > 0:
        sp -= 1
        b = st_b[sp]
        w = nw
        nw += 1
        if st_p[sp] >= 0:
            nodes[st_p[sp], CHILD + st_s[sp]] = w
        if cnt[b] > 0:          # the whole tree is one leaf
            kids[0] = b
            nk = 1
        else:
            kids[0] = b + 1
            kids[1] = off[b]
            nk = 2
            while nk < WIDTH:
                # open the interior child of largest surface area: the likeliest to be entered
                best = -1
                best_area = -1.0
                for k in range(nk):
                    c = kids[k]
                    if cnt[c] == 0:
                        ex = hi[c, 0] - lo[c, 0]
                        ey = hi[c, 1] - lo[c, 1]
                        ez = hi[c, 2] - lo[c, 2]
                        area = ex * ey + ey * ez + ez * ex
                        if area > best_area:
                            best_area = area
                            best = k
                if best < 0:
                    break
                c = kids[best]
                kids[best] = c + 1
                kids[nk] = off[c]
                nk += 1
        for k in range(WIDTH):
            if k >= nk:
                for a in range(3):
                    boxes[w, 8 * a + k] = np.inf
                    boxes[w, 8 * a + 4 + k] = -np.inf
                nodes[w, CHILD + k] = -1
                nodes[w, COUNT + k] = 0
                continue
            c = kids[k]
            for a in range(3):
                boxes[w, 8 * a + k] = _f32_down(lo[c, a])
                boxes[w, 8 * a + 4 + k] = _f32_up(hi[c, a])
            m = cnt[c]
            if m == 0:
                nodes[w, COUNT + k] = 0
                continue        # interior: its row is written into CHILD when it is popped
            first = prims[off[c]]
            direct = first < n_tri
            for j in range(1, m):
                direct = direct and prims[off[c] + j] == first + j and first + j < n_tri
            if direct:
                nodes[w, CHILD + k] = first
                nodes[w, COUNT + k] = m
            else:
                nodes[w, CHILD + k] = off[c]
                nodes[w, COUNT + k] = -m
        for k in range(nk - 1, -1, -1):   # reversed: the first child becomes the next row
            c = kids[k]
            if cnt[c] == 0:
                st_b[sp] = c
                st_p[sp] = w
                st_s[sp] = k
                sp += 1
    return nodes[:nw]


def collapse_bvh4(bvh, n_tri):
    """The BVH4 node rows (int32 (N, 32), layout in the module docstring) of a binary
    :class:`~raylab.accel.bvh.BVH` over primitives whose first ``n_tri`` are triangles."""
    if bvh.lo.shape[0] == 0:
        return np.zeros((0, ROW), np.int32)
    # at most one wide node per binary interior node (+1 for a tree that is a single leaf); every
    # word of a used row is written, and the untouched tail costs no memory
    nodes = _aligned_rows(bvh.lo.shape[0] // 2 + 1)
    return _collapse_kernel(bvh.lo, bvh.hi, bvh.offset, bvh.count, bvh.prims, int(n_tri), MAX_DEPTH, nodes)


def _aligned_rows(n):
    """An uninitialised int32 (n, ROW) array whose rows start on 128-byte boundaries, so that a
    node is exactly two cache lines. (NumPy aligns big buffers to 16 bytes only: rows that
    straddle three lines made random rays 1.45× slower.) NumPy's buffer is on huge pages."""
    buf = np.empty(n * ROW * 4 + 128, np.uint8)
    skip = -buf.ctypes.data % 128
    return buf[skip:skip + n * ROW * 4].view(np.int32).reshape(n, ROW)


def bvh4_stats(nodes):
    """Wide nodes, leaves, mean children per node and the direct-leaf fraction of BVH4 rows."""
    nodes = np.asarray(nodes)
    boxes = nodes[:, :24].view(np.float32).reshape(-1, 3, 2, 4)
    used = boxes[:, 0, 0, :] <= boxes[:, 0, 1, :]
    cnt = nodes[:, COUNT:COUNT + 4]
    leaf = used & (cnt != 0)
    n_leaf = int(leaf.sum())
    return {"nodes4": int(nodes.shape[0]), "leaves4": n_leaf,
            "children_per_node": float(used.sum() / max(nodes.shape[0], 1)),
            "direct_leaf_fraction": float((used & (cnt > 0)).sum() / max(n_leaf, 1)),
            "bytes4": int(nodes.nbytes)}


# ---- traversal -----------------------------------------------------------------------------------

@njit(inline="always")
def _ray_box4_scalar(pf, base, o, inv, zm, tmin, tmax):
    """:func:`ray_box4` for rays with a zero direction component (:func:`_slab` per lane).

    :func:`_slab` orders the two planes itself, so the empty box of an unused slot would read
    as the whole line: those slots are skipped explicitly.
    """
    mask = 0
    t = stack_f64(4)
    for k in range(4):
        kk = uint64(k)
        t[k] = np.inf
        if not pf[base + kk] <= pf[base + uint64(4) + kk]:
            continue
        nx, fx = _slab(np.float64(pf[base + kk]), np.float64(pf[base + uint64(4) + kk]), o[0], inv[0], zm & 1)
        ny, fy = _slab(np.float64(pf[base + uint64(8) + kk]), np.float64(pf[base + uint64(12) + kk]), o[1], inv[1],
                       zm & 2)
        nz, fz = _slab(np.float64(pf[base + uint64(16) + kk]), np.float64(pf[base + uint64(20) + kk]), o[2], inv[2],
                       zm & 4)
        t0 = max(max(nx, ny), max(nz, tmin))
        t1 = min(min(min(fx, fy), fz) * FAR_SCALE, tmax)
        t[k] = t0
        if t0 <= t1:
            mask |= 1 << k
    return mask, (t[0], t[1], t[2], t[3])


@njit(inline="always")
def hit_prim(prim, pp0, pe1, pe2, psc, psr, nt, ns, o, d, tmin, tmax, watertight):
    """``(hit, t, b1, b2)`` of the ray against primitive ``prim`` (a uint64 id) of a leaf:
    triangle ids below ``nt`` (Möller–Trumbore, or the watertight test), then ``ns`` spheres;
    SDF ids never hit here (they are tested after the traversal)."""
    one = uint64(1)
    two = uint64(2)
    three = uint64(3)
    if prim < nt:
        q = prim * three
        p0 = (pp0[q], pp0[q + one], pp0[q + two])
        e1 = (pe1[q], pe1[q + one], pe1[q + two])
        e2 = (pe2[q], pe2[q + one], pe2[q + two])
        if watertight:
            return intersect_triangle_watertight(o, d, p0, (p0[0] + e1[0], p0[1] + e1[1], p0[2] + e1[2]),
                                                 (p0[0] + e2[0], p0[1] + e2[1], p0[2] + e2[2]), tmin, tmax)
        return intersect_triangle_mt(o, d, p0, e1, e2, tmin, tmax)
    if prim < nt + ns:
        q = (prim - nt) * three
        hit, t = intersect_sphere(o, d, (psc[q], psc[q + one], psc[q + two]), psr[prim - nt], tmin, tmax)
        return hit, t, 0.0, 0.0
    return False, np.inf, 0.0, 0.0


@njit(inline="always")
def _insert(ht, hl, nh, t, lane):
    """Insert ``(t, lane)`` into the ``nh`` entries of ``ht``/``hl`` kept sorted by ``t`` (a tie
    keeps the earlier lane first); returns ``nh + 1``."""
    j = nh
    while j > 0 and ht[j - 1] > t:
        ht[j] = ht[j - 1]
        hl[j] = hl[j - 1]
        j -= 1
    ht[j] = t
    hl[j] = lane
    return nh + 1


@njit(inline="always")
def _push_sorted(pn, base, ht, hl, nh, stack_c, stack_k, stack_t, sp, step):
    """Push the hit children ``hl[1:nh]`` farthest first (entries ``sp, sp + step, …``) and
    return ``(hit, child, count, sp)`` of the nearest, ``hl[0]``."""
    for j in range(nh - 1, 0, -1):
        q = base + uint64(hl[j])
        stack_c[sp] = pn[q + uint64(CHILD)]
        stack_k[sp] = pn[q + uint64(COUNT)]
        stack_t[sp] = ht[j]
        sp += step
    if nh == 0:
        return False, int64(0), int64(0), sp
    q = base + uint64(hl[0])
    return True, int64(pn[q + uint64(CHILD)]), int64(pn[q + uint64(COUNT)]), sp


@njit(inline="always")
def _box4(pf, base, near, far, o, inv, zm, tmin, tmax):
    if zm == 0:
        return ray_box4(pf, base, near, far, o, inv, tmin, tmax)
    return _ray_box4_scalar(pf, base, o, inv, zm, tmin, tmax)


@njit(inline="always")
def _visit4(pn, pf, child, near, far, o, inv, zm, tmin, tmax, ht, hl, stack_c, stack_k, stack_t, sp, step):
    """Test the 4 boxes of node ``child``; push every hit child but the nearest (entries
    ``sp, sp + step, …``) and return ``(hit, child, count, sp)`` of the nearest. The hit
    children are sorted near to far by insertion, a branch per lane (predicted well for
    coherent rays, one at a time)."""
    base = uint64(child) * uint64(ROW)
    m, tv = _box4(pf, base, near, far, o, inv, zm, tmin, tmax)
    nh = 0
    for k in range(4):
        if m & (1 << k):
            nh = _insert(ht, hl, nh, tv[k], k)
    return _push_sorted(pn, base, ht, hl, nh, stack_c, stack_k, stack_t, sp, step)


@njit(inline="always")
def _visit4_bits(pn, pf, child, near, far, o, inv, zm, tmin, tmax, ht, hl, t4, stack_c, stack_k, stack_t, sp, step):
    """:func:`_visit4` looping over the set bits of the hit mask only, for incoherent rays.

    Same order and result. For an incoherent ray a branch per lane on the mask is a coin flip;
    this loop made the interleaved traversal of random rays 1.15× faster, and coherent rays one
    at a time 1.7× slower (their per-lane branches are predicted, the loop's trip count less
    so) — hence two versions. ``t4`` holds the entry distances so that a lane is read by index:
    indexing the tuple by a variable compiles to a branch per lane.
    """
    base = uint64(child) * uint64(ROW)
    m, tv = _box4(pf, base, near, far, o, inv, zm, tmin, tmax)
    t4[0] = tv[0]
    t4[1] = tv[1]
    t4[2] = tv[2]
    t4[3] = tv[3]
    nh = 0
    mm = m
    while mm:
        k = trailing_zeros(mm)
        mm &= mm - 1
        nh = _insert(ht, hl, nh, t4[k], k)
    return _push_sorted(pn, base, ht, hl, nh, stack_c, stack_k, stack_t, sp, step)


@njit(inline="always")
def _pop(stack_c, stack_k, stack_t, sp, bottom, step, best_t):
    """Pop the next entry that can still hold a hit closer than ``best_t``:
    ``(found, child, count, sp)``."""
    while sp > bottom:
        sp -= step
        if stack_t[sp] <= best_t:
            return True, int64(stack_c[sp]), int64(stack_k[sp]), sp
    return False, int64(0), int64(0), sp


@njit(inline="always")
def _leaf(child, count, pprims, pp0, pe1, pe2, psc, psr, nt, ns, o, d, tmin, best_prim, best_t, bb1, bb2, any_hit,
          watertight):
    """Test the primitives of a leaf (``count`` > 0: triangles ``child …``; < 0: ids from
    ``bvh_prims``), keeping the closest hit; an any-hit query stops at the first."""
    first = uint64(child)
    last = first + uint64(count if count > 0 else -count)
    for j in range(first, last):
        prim = j if count > 0 else uint64(pprims[j])
        hit, t, u, v = hit_prim(prim, pp0, pe1, pe2, psc, psr, nt, ns, o, d, tmin, best_t, watertight)
        if hit:
            best_t = t
            best_prim = int64(prim)
            bb1 = u
            bb2 = v
            if any_hit:
                break
    return best_prim, best_t, bb1, bb2


@njit(inline="always")
def _planes(inv):
    """Rows of the entry (near) and exit (far) planes per axis, by the sign of the direction."""
    nx = uint64(0) if inv[0] >= 0.0 else uint64(4)
    ny = uint64(8) if inv[1] >= 0.0 else uint64(12)
    nz = uint64(16) if inv[2] >= 0.0 else uint64(20)
    return (nx, ny, nz), (uint64(4) - nx, uint64(20) - ny, uint64(36) - nz)


@njit(_nrt=False)
def traverse4(pn, pf, pprims, pp0, pe1, pe2, psc, psr, nt, ns, o, d, tmin, tmax, any_hit, watertight):
    """Closest (or any) hit by BVH4 stack traversal over raw pointers (``any_hit``, ``watertight``:
    run-time flags; see ``bvh._run``).

    ``pn``/``pf`` point at the node rows as int32 and as float32. At a node the 4 boxes are
    tested at once; the hit children are ordered near to far, the nearest is visited next and
    the others pushed with their entry distance; popped entries farther than the closest hit so
    far are skipped. SDF primitives are skipped here (``bvh._sdf_closest`` tests them).
    Returns ``(prim, t, b1, b2)``, prim = −1 on a miss.
    """
    best_t = tmax
    best_prim = int64(-1)
    bb1 = 0.0
    bb2 = 0.0
    inv = safe_inv_dir(d)
    zm = zero_mask(d)
    near, far = _planes(inv)
    # STACK entries each (the stack intrinsics need an integer literal)
    stack_c = stack_i32(192)
    stack_k = stack_i32(192)
    stack_t = stack_f64(192)
    hl = stack_i32(4)
    ht = stack_f64(4)
    sp = 0
    child = int64(0)
    count = int64(0)
    while True:
        if count == 0:
            hit, child, count, sp = _visit4(pn, pf, child, near, far, o, inv, zm, tmin, best_t, ht, hl, stack_c,
                                            stack_k, stack_t, sp, 1)
            if hit:
                continue
        else:
            best_prim, best_t, bb1, bb2 = _leaf(child, count, pprims, pp0, pe1, pe2, psc, psr, nt, ns, o, d, tmin,
                                                best_prim, best_t, bb1, bb2, any_hit, watertight)
            if any_hit and best_prim >= 0:
                break
        found, child, count, sp = _pop(stack_c, stack_k, stack_t, sp, 0, 1, best_t)
        if not found:
            break
    if best_prim < 0:
        return int64(-1), np.inf, 0.0, 0.0
    return best_prim, best_t, bb1, bb2



@njit(inline="always")
def _write_hit(r, prim, t, b1, b2, prim_out, t_out, b1_out, b2_out):
    """Store ray ``r``'s result as :func:`traverse4` returns it (prim −1, t inf on a miss)."""
    if prim >= 0:
        prim_out[r] = prim
        t_out[r] = t
        b1_out[r] = b1
        b2_out[r] = b2
    else:
        prim_out[r] = -1
        t_out[r] = np.inf
        b1_out[r] = 0.0
        b2_out[r] = 0.0


SLOTS = 16
"""Rays in flight per thread in :func:`traverse4_stream`."""


@njit(inline="always")
def _prefetch_next(pn, pprims, pp0, pe1, pe2, child, count):
    """Ask for the data the next step of a ray reads: the two cache lines of a node row, the
    first and last line of a direct leaf's triangles, or the id list of another leaf."""
    if count == 0:
        base = uint64(child) * uint64(ROW)
        prefetch(pn, base)
        prefetch(pn, base + uint64(16))
    elif count > 0:
        q = uint64(child) * uint64(3)
        q2 = q + uint64(3 * count - 1)
        prefetch(pp0, q)
        prefetch(pe1, q)
        prefetch(pe2, q)
        prefetch(pp0, q2)
        prefetch(pe1, q2)
        prefetch(pe2, q2)
    else:
        prefetch(pprims, uint64(child))


@njit(_nrt=False)
def traverse4_stream(pn, pf, pprims, pp0, pe1, pe2, psc, psr, nt, ns, O, D, T0, T1, lo, hi, prim_out, t_out, b1_out,
                     b2_out, any_hit, watertight):
    """:func:`traverse4` of the rays ``lo … hi − 1`` with SLOTS rays in flight, interleaved
    one node (or leaf) visit at a time; results into the ``*_out`` arrays.

    Why. An incoherent ray's traversal is a chain of dependent loads, each a likely cache miss
    once the tree outgrows the caches; a single ray keeps about one miss in flight. Here each
    step ends by prefetching what that ray reads next and moves on to the next slot, so SLOTS
    misses overlap (memory-level parallelism, the CPU analogue of the many rays in flight on a
    GPU [4, 5]). The hits are exactly those of :func:`traverse4`: same tests, same order per
    ray. It pays off on incoherent rays and costs coherent ones (module docstring);
    :func:`raylab.accel.bvh.trace` picks per chunk.
    """
    s_ray = stack_i32(16)        # SLOTS entries (the stack intrinsics need integer literals)
    s_zm = stack_i32(16)
    s_c = stack_i32(16)
    s_k = stack_i32(16)
    s_sp = stack_i32(16)
    s_prim = stack_i32(16)
    s_tmin = stack_f64(16)
    s_best = stack_f64(16)
    s_b1 = stack_f64(16)
    s_b2 = stack_f64(16)
    s_o = stack_f64(48)
    s_d = stack_f64(48)
    s_inv = stack_f64(48)
    # one traversal stack per slot, interleaved: entry e of slot i at e·SLOTS + i (STACK·SLOTS)
    stack_c = stack_i32(3072)
    stack_k = stack_i32(3072)
    stack_t = stack_f64(3072)
    hl = stack_i32(4)
    ht = stack_f64(4)
    t4 = stack_f64(4)
    K = SLOTS
    nxt = lo
    active = 0
    for i in range(K):
        s_ray[i] = -1
        if nxt < hi:
            _start(i, nxt - lo, O, D, T0, T1, nxt, s_ray, s_zm, s_c, s_k, s_sp, s_prim, s_tmin, s_best, s_o, s_d,
                   s_inv)
            nxt += 1
            active += 1
    while active > 0:
        for i in range(K):
            if s_ray[i] < 0:
                continue
            o = (s_o[3 * i], s_o[3 * i + 1], s_o[3 * i + 2])
            inv = (s_inv[3 * i], s_inv[3 * i + 1], s_inv[3 * i + 2])
            tmin = s_tmin[i]
            best_t = s_best[i]
            child = int64(s_c[i])
            count = int64(s_k[i])
            sp = int64(s_sp[i])
            more = False
            if count == 0:
                near, far = _planes(inv)
                more, child, count, sp = _visit4_bits(pn, pf, child, near, far, o, inv, s_zm[i], tmin, best_t, ht,
                                                      hl, t4, stack_c, stack_k, stack_t, sp, K)
            else:
                d = (s_d[3 * i], s_d[3 * i + 1], s_d[3 * i + 2])
                best_prim, best_t, bb1, bb2 = _leaf(child, count, pprims, pp0, pe1, pe2, psc, psr, nt, ns, o, d, tmin,
                                                    int64(s_prim[i]), best_t, s_b1[i], s_b2[i], any_hit, watertight)
                s_prim[i] = best_prim
                s_b1[i] = bb1
                s_b2[i] = bb2
                if any_hit and best_prim >= 0:
                    sp = i     # an any-hit query is answered: empty the stack
            if not more:
                more, child, count, sp = _pop(stack_c, stack_k, stack_t, sp, i, K, best_t)
            if more:
                _prefetch_next(pn, pprims, pp0, pe1, pe2, child, count)
                s_best[i] = best_t
                s_c[i] = child
                s_k[i] = count
                s_sp[i] = sp
                continue
            # this ray is done: write it out and start the next one in its slot
            _write_hit(lo + s_ray[i], s_prim[i], best_t, s_b1[i], s_b2[i], prim_out, t_out, b1_out, b2_out)
            s_ray[i] = -1
            active -= 1
            if nxt < hi:
                _start(i, nxt - lo, O, D, T0, T1, nxt, s_ray, s_zm, s_c, s_k, s_sp, s_prim, s_tmin, s_best, s_o, s_d,
                       s_inv)
                nxt += 1
                active += 1


@njit(inline="always")
def _start(i, rel, O, D, T0, T1, r, s_ray, s_zm, s_c, s_k, s_sp, s_prim, s_tmin, s_best, s_o, s_d, s_inv):
    """Load ray ``r`` into slot ``i`` of :func:`traverse4_stream`, at the root."""
    d = (D[r, 0], D[r, 1], D[r, 2])
    inv = safe_inv_dir(d)
    for a in range(3):
        s_o[3 * i + a] = O[r, a]
        s_d[3 * i + a] = d[a]
        s_inv[3 * i + a] = inv[a]
    s_ray[i] = rel
    s_zm[i] = zero_mask(d)
    s_c[i] = 0
    s_k[i] = 0
    s_sp[i] = i
    s_prim[i] = -1
    s_tmin[i] = T0[r]
    s_best[i] = T1[r]


PACKET = 16
"""Most rays in a packet of :func:`traverse4_packet`."""


@njit(_nrt=False)
def traverse4_packet(pn, pf, pprims, pp0, pe1, pe2, psc, psr, nt, ns, O, D, T0, T1, idx, n, prim_out, t_out, b1_out,
                     b2_out, watertight):
    """Closest hits of the ``n`` ≤ PACKET coherent rays ``idx[:n]``, traversed as one packet.

    Why. Neighbouring camera rays visit almost the same nodes, and a single ray pays a full
    node visit (box test, ordering, stack) at each. Here the packet pays one: the 4 boxes are
    tested against the packet's bounds (:func:`~raylab.accel.aabb.ray_box4_interval`, a frustum
    test [6, 7]) and the children are ordered by the packet's entry distance. Only at a node with leaf
    children does each ray test the 4 boxes itself (:func:`ray_box4`, with its own closest hit
    as tmax), so a ray tests the triangles of the leaves its own ray hits, as in
    :func:`traverse4`. Measured on the 1.31 M-triangle sphere (1024² camera rays, one thread):
    4×4-pixel packets 1.6–1.7× a ray at a time, 8-ray strips of a scanline 1.2×.

    Every box any ray of the packet hits is visited (the frustum test is conservative) and
    entries are dropped only when they are farther than every ray's closest hit, so each ray
    gets its closest hit; among primitives hit at exactly the same t (a shared edge) it may
    report another one than :func:`traverse4`. Returns False, writing nothing, when the rays do
    not share the sign of every direction component or one has a zero component (the caller
    traces them one at a time).
    """
    r_o = stack_f64(48)          # PACKET rays (the stack intrinsics need integer literals)
    r_d = stack_f64(48)
    r_inv = stack_f64(48)
    r_tmin = stack_f64(16)
    best = stack_f64(16)
    bprim = stack_i32(16)
    bb1 = stack_f64(16)
    bb2 = stack_f64(16)
    q0 = idx[0]
    d0 = (D[q0, 0], D[q0, 1], D[q0, 2])
    if zero_mask(d0) != 0:
        return False
    inv_lo = safe_inv_dir(d0)
    inv_hi = inv_lo
    o_lo = (O[q0, 0], O[q0, 1], O[q0, 2])
    o_hi = o_lo
    tmin = T0[q0]
    for r in range(n):
        q = idx[r]
        d = (D[q, 0], D[q, 1], D[q, 2])
        if zero_mask(d) != 0 or (d[0] > 0.0) != (d0[0] > 0.0) or (d[1] > 0.0) != (d0[1] > 0.0) or \
                (d[2] > 0.0) != (d0[2] > 0.0):
            return False
        inv = safe_inv_dir(d)
        o = (O[q, 0], O[q, 1], O[q, 2])
        for a in range(3):
            r_o[3 * r + a] = o[a]
            r_d[3 * r + a] = d[a]
            r_inv[3 * r + a] = inv[a]
        inv_lo = (min(inv_lo[0], inv[0]), min(inv_lo[1], inv[1]), min(inv_lo[2], inv[2]))
        inv_hi = (max(inv_hi[0], inv[0]), max(inv_hi[1], inv[1]), max(inv_hi[2], inv[2]))
        o_lo = (min(o_lo[0], o[0]), min(o_lo[1], o[1]), min(o_lo[2], o[2]))
        o_hi = (max(o_hi[0], o[0]), max(o_hi[1], o[1]), max(o_hi[2], o[2]))
        r_tmin[r] = T0[q]
        tmin = min(tmin, T0[q])
        best[r] = T1[q]
        bprim[r] = -1
    # the origin bound giving the smallest entry (largest exit) distance on each axis
    o_entry = (o_hi[0] if d0[0] > 0.0 else o_lo[0], o_hi[1] if d0[1] > 0.0 else o_lo[1],
               o_hi[2] if d0[2] > 0.0 else o_lo[2])
    o_exit = (o_lo[0] if d0[0] > 0.0 else o_hi[0], o_lo[1] if d0[1] > 0.0 else o_hi[1],
              o_lo[2] if d0[2] > 0.0 else o_hi[2])
    near, far = _planes(inv_lo)
    t_far = best[0]              # the packet's tmax: the farthest closest hit of its rays
    for r in range(1, n):
        t_far = max(t_far, best[r])
    stack_c = stack_i32(192)     # STACK entries
    stack_k = stack_i32(192)
    stack_m = stack_i32(192)
    stack_t = stack_f64(192)
    hl = stack_i32(4)
    ht = stack_f64(4)
    lm = stack_i32(4)           # rays per lane
    every = (1 << n) - 1
    sp = 0
    child = int64(0)
    count = int64(0)
    rays = every
    while True:
        if count == 0:
            base = uint64(child) * uint64(ROW)
            m, tv = ray_box4_interval(pf, base, near, far, o_entry, o_exit, inv_lo, inv_hi, tmin, t_far)
            leaves = 0
            for k in range(4):
                if (m >> k) & 1 and pn[base + uint64(COUNT + k)] != 0:
                    leaves |= 1 << k
            # rays per child: the whole packet for interior children, for a leaf the rays whose
            # own box test hits it
            m0 = every
            m1 = every
            m2 = every
            m3 = every
            if leaves:
                l0 = 0
                l1 = 0
                l2 = 0
                l3 = 0
                for r in range(n):
                    mr, _ = ray_box4(pf, base, near, far, (r_o[3 * r], r_o[3 * r + 1], r_o[3 * r + 2]),
                                     (r_inv[3 * r], r_inv[3 * r + 1], r_inv[3 * r + 2]), r_tmin[r], best[r])
                    l0 |= (mr & 1) << r
                    l1 |= ((mr >> 1) & 1) << r
                    l2 |= ((mr >> 2) & 1) << r
                    l3 |= ((mr >> 3) & 1) << r
                m0 = l0 if leaves & 1 else every
                m1 = l1 if leaves & 2 else every
                m2 = l2 if leaves & 4 else every
                m3 = l3 if leaves & 8 else every
            lm[0] = m0
            lm[1] = m1
            lm[2] = m2
            lm[3] = m3
            nh = 0
            for k in range(4):
                if (m >> k) & 1 and lm[k] != 0:
                    nh = _insert(ht, hl, nh, tv[k], k)
            for j in range(1, nh):       # the ray masks beside the entries _push_sorted writes
                stack_m[sp + nh - 1 - j] = lm[hl[j]]
            hit, child, count, sp = _push_sorted(pn, base, ht, hl, nh, stack_c, stack_k, stack_t, sp, 1)
            if hit:
                rays = lm[hl[0]]
                continue
        else:
            for r in range(n):
                if (rays >> r) & 1:
                    o = (r_o[3 * r], r_o[3 * r + 1], r_o[3 * r + 2])
                    d = (r_d[3 * r], r_d[3 * r + 1], r_d[3 * r + 2])
                    p, best[r], bb1[r], bb2[r] = _leaf(child, count, pprims, pp0, pe1, pe2, psc, psr, nt, ns, o, d,
                                                       r_tmin[r], int64(bprim[r]), best[r], bb1[r], bb2[r], False,
                                                       watertight)
                    bprim[r] = p
            t_far = best[0]
            for r in range(1, n):
                t_far = max(t_far, best[r])
        found = False
        while sp > 0:
            sp -= 1
            if stack_t[sp] <= t_far:
                child = int64(stack_c[sp])
                count = int64(stack_k[sp])
                rays = stack_m[sp]
                found = True
                break
        if not found:
            break
    for r in range(n):
        _write_hit(idx[r], bprim[r], best[r], bb1[r], bb2[r], prim_out, t_out, b1_out, b2_out)
    return True
