"""Acceleration-structure benchmarks and test scenes (Lecture §6): ``raylab bench-accel``.

Scenes
    :func:`sphere_mesh` (icosphere, 1 280 … 1 310 720 triangles), :func:`random_soup`,
    :func:`clustered_soup`, :func:`teapot_in_stadium` (a dense small object inside a large sparse
    one: the case where a uniform grid collapses), :func:`lattice_soup` (axis-aligned triangles on
    an integer lattice, for rays that graze boxes and planes exactly).
Rays
    :func:`pinhole_rays` (coherent camera rays through every pixel), :func:`box_rays` (random
    origins inside a box, uniform directions: incoherent).
Measurements
    :func:`bench_bvh` — BVH build rate (triangles/s) and closest-hit throughput (Mrays/s) on 1 and
    more threads, with ``embreex`` (Embree 4 through Python, single rays) on the same rays when it
    is installed; :func:`compare_structures` — build and query time of grid, kd-tree and BVH on the
    same rays (``lectures/06_acceleration.py``); :func:`format_table`.

Timings are the best of ``reps`` wall-clock runs after a warm-up (compilation excluded).
"""
import math
import time

import numpy as np

from raylab._jit import set_threads


# ---- scenes ---------------------------------------------------------------------------------------

def sphere_mesh(n_tri=20480, radius=1.0):
    """Icosphere triangles (T, 3, 3) with 20·4^s ≥ ``n_tri`` faces (the closest level at or above)."""
    import trimesh
    s = max(0, int(math.ceil(math.log(max(n_tri, 20) / 20.0, 4) - 1e-9)))
    m = trimesh.creation.icosphere(subdivisions=s, radius=radius)
    return np.ascontiguousarray(m.vertices[m.faces], dtype=np.float64)


def snap_dyadic(v, bits=32):
    """Round coordinates to multiples of 2^-bits.

    Scenes store triangles as p0, e1 = p1 − p0, e2 = p2 − p0; the watertight test rebuilds the
    vertices as p0 + e1, which equals p1 only when the subtraction is exact. On a dyadic grid
    (|coordinates| < 2^(52 − bits)) it is, so a closed mesh stays exactly closed for the
    watertight traversal (shared vertices stay bitwise shared).
    """
    s = float(2 ** bits)
    return np.round(np.asarray(v, np.float64) * s) / s


def random_soup(n=2000, size=0.15, seed=0, lo=-1.0, hi=1.0):
    """``n`` random triangles: centres uniform in the cube [lo, hi]³, vertices ``size``·N(0, 1) around them."""
    rng = np.random.default_rng(seed)
    c = rng.uniform(lo, hi, (n, 1, 3))
    return c + size * rng.normal(size=(n, 3, 3))


def clustered_soup(n=2000, frac=0.8, cluster=0.02, size=0.15, seed=0):
    """A soup where ``frac`` of the triangles sit in a few tiny clusters and the rest are spread out."""
    rng = np.random.default_rng(seed)
    nc = int(n * frac)
    centres = rng.uniform(-1, 1, (5, 3))
    which = rng.integers(0, 5, nc)
    a = centres[which][:, None, :] + cluster * rng.normal(size=(nc, 1, 3)) + 0.3 * cluster * rng.normal(size=(nc, 3, 3))
    b = random_soup(n - nc, size, seed + 1)
    return np.concatenate([a, b])


def teapot_in_stadium(n_object=20000, stadium=100.0, n_stadium=2000, seed=0):
    """A dense small object (an icosphere of radius 1 with ``n_object`` triangles) in a large,
    sparse "stadium": a ground quad and ``n_stadium`` large triangles ("stands") on a ring of radius
    ``stadium``. Returns (T, 3, 3) vertices; the object's triangles come first.
    """
    rng = np.random.default_rng(seed)
    obj = sphere_mesh(n_object)
    g = stadium * 1.2
    ground = np.array([[[-g, -g, -1.5], [g, -g, -1.5], [g, g, -1.5]], [[-g, -g, -1.5], [g, g, -1.5], [-g, g, -1.5]]])
    ang = rng.uniform(0, 2 * np.pi, n_stadium)
    r = stadium * rng.uniform(0.9, 1.0, n_stadium)
    c = np.stack([r * np.cos(ang), r * np.sin(ang), rng.uniform(0, 0.3 * stadium, n_stadium)], 1)
    stands = c[:, None, :] + 0.05 * stadium * rng.normal(size=(n_stadium, 3, 3))
    return np.concatenate([obj, ground, stands])


def lattice_soup(n=400, extent=6, seed=0):
    """Axis-aligned right triangles with integer vertices (planes x/y/z = const): every box and
    triangle edge lies on the lattice, so lattice-aligned rays graze them exactly."""
    rng = np.random.default_rng(seed)
    tris = np.empty((n, 3, 3))
    for i in range(n):
        ax = rng.integers(0, 3)
        o = rng.integers(-extent, extent, 3).astype(np.float64)
        u, w = [k for k in range(3) if k != ax]
        a, b = rng.integers(1, 3, 2)
        p1 = o.copy()
        p1[u] += a
        p2 = o.copy()
        p2[w] += b
        tris[i] = (o, p1, p2)
    return tris


# ---- rays -----------------------------------------------------------------------------------------

def lattice_rays(n=5000, seed=0, extent=7):
    """Rays for :func:`lattice_soup`: origins on the integer/half-integer lattice, directions along
    an axis (70 %) or a lattice diagonal (30 %), so they run exactly in triangle planes and
    through edges and vertices."""
    rng = np.random.default_rng(seed)
    O = rng.integers(-extent, extent, (n, 3)).astype(float) + rng.choice([0.0, 0.5], (n, 3))
    D = np.zeros((n, 3))
    D[np.arange(n), rng.integers(0, 3, n)] = rng.choice([-1.0, 1.0], n)
    diag = rng.random(n) < 0.3
    D[diag] = rng.choice([-1.0, 0.0, 1.0], (diag.sum(), 3))
    D[~np.any(D != 0, axis=1)] = (0.0, 0.0, 1.0)
    return O, D


def pinhole_rays(v, width=1024, height=None, fov=45.0, distance=2.6, direction=(0.3, 0.4, 1.0)):
    """Coherent camera rays: a pinhole at ``distance``·r from the centre of ``v``'s bounding box
    along ``direction`` (r = half the largest box extent), looking at the centre, one ray per pixel
    centre. With the defaults a sphere fills the view up to its edges (hit fraction ≈ 0.7)."""
    from raylab.camera import camera_rays, look_at
    height = width if height is None else height
    v = np.asarray(v).reshape(-1, 3)
    lo, hi = v.min(0), v.max(0)
    c = 0.5 * (lo + hi)
    r = 0.5 * float(np.max(hi - lo))
    dv = np.asarray(direction, np.float64)
    dv = dv / np.linalg.norm(dv)
    up = np.array([0.0, 1.0, 0.0]) if abs(dv[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    cam = look_at(c + dv * distance * r, c, up, fov, width, height, near=1e-3 * r, far=1e3 * r)
    fx, fy = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    O, D = camera_rays(cam, fx.ravel(), fy.ravel())
    return np.ascontiguousarray(O.reshape(-1, 3)), np.ascontiguousarray(D.reshape(-1, 3))


def box_rays(lo, hi, n=1 << 20, seed=1):
    """Incoherent rays: origins uniform in the box [lo, hi], directions uniform on the sphere."""
    rng = np.random.default_rng(seed)
    O = rng.uniform(np.asarray(lo, np.float64), np.asarray(hi, np.float64), (n, 3))
    D = rng.normal(size=(n, 3))
    D /= np.linalg.norm(D, axis=1, keepdims=True)
    return O, D


# ---- timing ---------------------------------------------------------------------------------------

def best_time(f, reps):
    """``(seconds, result)``: the fastest of ``reps`` wall-clock runs of ``f()`` and its last result."""
    if int(reps) < 1:
        raise ValueError(f"reps must be >= 1, got {reps!r}")
    best = math.inf
    out = None
    for _ in range(reps):
        t0 = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _embree_tracer(v):
    """(build seconds, trace function) through embreex, or None when it is not installed."""
    try:
        from embreex import rtcore_scene as rtcs
        from embreex.mesh_construction import TriangleMesh
    except ImportError:
        return None
    v32 = np.ascontiguousarray(v, dtype=np.float32)
    t0 = time.perf_counter()
    scene = rtcs.EmbreeScene()
    TriangleMesh(scene, v32)
    probe = np.zeros((1, 3), np.float32)
    scene.run(probe, np.array([[0, 0, 1]], np.float32))  # commit (build) happens on the first query
    build = time.perf_counter() - t0

    def trace(O, D):
        return scene.run(np.ascontiguousarray(O, np.float32), np.ascontiguousarray(D, np.float32))
    return build, trace


def bench_bvh(n_tris=(1280, 20480, 327680, 1310720), threads=(1, 2), width=1024, n_random=1 << 20, reps=3,
              embree=True, max_leaf=4, progress=print):
    """Build rate and closest-hit throughput of the BVH on icospheres of growing size.

    Rays: ``width``² coherent camera rays (:func:`pinhole_rays`, the sphere fills most of the image)
    and ``n_random`` incoherent rays from inside the bounding box (:func:`box_rays`). Each row:
    ``tris``, ``build_s``, ``build_mtris_s``, per thread count ``coherent_<k>t`` and ``random_<k>t``
    in Mrays/s, hit fractions, and — when embreex is installed — ``embree_*`` build time and
    single-thread throughput on the same rays and the ratios raylab/embree. ``bvh2_coherent`` /
    ``bvh2_random``: one thread through the binary tree the BVH4 is collapsed from
    (:func:`~raylab.accel.bvh.trace_binary`), the baseline of the wide layout in the same run.
    ``trace`` picks its traversal per chunk of rays: 4×4-ray packets for the camera rays,
    passed as the image they are, 16 rays interleaved for the random ones. One thread, the same
    rays: ``coherent_list`` the camera rays as a flat list (packets of 8 consecutive rays),
    ``single_coherent`` / ``single_random`` one ray at a time (what a renderer tracing one path
    at a time gets).
    """
    from raylab.accel.bvh import build_bvh, bvh_stats, scene_from_triangles, trace, trace_binary
    from raylab.accel.wide import bvh4_stats, collapse_bvh4
    from raylab.geometry.primitives import prim_bounds
    rows = []
    warm = scene_from_triangles(sphere_mesh(80))
    trace(warm, np.zeros((4, 3)), np.ones((4, 3)))
    for nt in n_tris:
        v = sphere_mesh(nt)
        p0 = np.ascontiguousarray(v[:, 0])
        lo, hi = prim_bounds(p0, v[:, 1] - p0, v[:, 2] - p0)
        build_bvh(lo[:64], hi[:64])
        set_threads(1)
        t_build, bvh = best_time(lambda: build_bvh(lo, hi, max_leaf=max_leaf), reps)
        t_collapse, nodes4 = best_time(lambda: collapse_bvh4(bvh, v.shape[0]), reps)
        scene = scene_from_triangles(v, max_leaf=max_leaf)
        row = {"tris": int(v.shape[0]), "build_s": t_build + t_collapse, "collapse_s": t_collapse,
               "build_mtris_s": v.shape[0] / (t_build + t_collapse) / 1e6}
        row.update({f"bvh_{k}": x for k, x in bvh_stats(bvh).items() if k in ("nodes", "depth", "mean_leaf")})
        row.update({k: x for k, x in bvh4_stats(nodes4).items() if k in ("nodes4", "bytes4")})
        rays = {"coherent": pinhole_rays(v, width), "random": box_rays(v.reshape(-1, 3).min(0), v.reshape(-1, 3).max(0),
                                                                      n_random)}
        # the camera rays go to trace() as the image they are (4×4-ray packets); the same rays in
        # the same order as a flat list for the other columns and peers
        image = tuple(a.reshape(width, width, 3) for a in rays["coherent"])
        for k in threads:
            set_threads(k)
            for name, (O, D) in rays.items():
                t, (prim, *_) = best_time(lambda: trace(scene, *(image if name == "coherent" else (O, D))), reps)
                row[f"{name}_{k}t"] = O.shape[0] / t / 1e6
                row[f"{name}_hit"] = float((prim >= 0).mean())
            if k == 1:
                for name, (O, D) in rays.items():
                    t, _ = best_time(lambda: trace_binary(scene, O, D), reps)
                    row[f"bvh2_{name}"] = O.shape[0] / t / 1e6
                    t, _ = best_time(lambda: trace(scene, O, D, mode="single"), reps)
                    row[f"single_{name}"] = O.shape[0] / t / 1e6
                O, D = rays["coherent"]
                t, _ = best_time(lambda: trace(scene, O, D), reps)
                row["coherent_list"] = O.shape[0] / t / 1e6
        set_threads(None)
        if embree:
            em = _embree_tracer(v)
            if em is not None:
                row["embree_build_s"] = em[0]
                for name, (O, D) in rays.items():
                    t, ids = best_time(lambda: em[1](O, D), reps)
                    row[f"embree_{name}"] = O.shape[0] / t / 1e6
                    row[f"ratio_{name}"] = row[f"{name}_1t"] / row[f"embree_{name}"]
                    row[f"embree_{name}_hit"] = float((np.asarray(ids) >= 0).mean())
        rows.append(row)
        if progress:
            progress(format_table([row], header=len(rows) == 1))
    return rows


def compare_structures(v, O, D, kinds=("grid", "kdtree", "bvh", "bvh4"), reps=2, grid_density=2.0):
    """Build and query time of each structure over the triangles ``v`` for the rays (O, D).

    Kinds: ``grid``, ``kdtree``, ``bvh`` (the binary SAH tree, scalar traversal like the other two)
    and ``bvh4`` (the same tree collapsed to 4-wide nodes, what the renderer traverses; its build
    time includes the collapse), all four one ray at a time.
    Returns ``{kind: {"build_s", "query_s", "mrays_s", "hits"}}``;
    the hits of all kinds are checked to agree (same ``t`` for every ray), so the comparison is
    between equal answers.
    """
    from raylab.accel.bvh import build_bvh, scene_from_triangles, trace, trace_binary
    from raylab.accel.grid import build_grid, trace_grid
    from raylab.accel.kdtree import build_kdtree, trace_kdtree
    from raylab.accel.wide import collapse_bvh4
    from raylab.geometry.primitives import prim_bounds
    v = np.ascontiguousarray(v, dtype=np.float64)
    p0 = np.ascontiguousarray(v[:, 0])
    e1 = np.ascontiguousarray(v[:, 1] - p0)
    e2 = np.ascontiguousarray(v[:, 2] - p0)
    lo, hi = prim_bounds(p0, e1, e2)
    out = {}
    ref_t = None
    for kind in kinds:
        if kind == "grid":
            build = lambda: build_grid(lo, hi, density=grid_density)  # noqa: E731
            query = lambda s: trace_grid(s, p0, e1, e2, O, D)  # noqa: E731
        elif kind == "kdtree":
            build = lambda: build_kdtree(lo, hi)  # noqa: E731
            query = lambda s: trace_kdtree(s, p0, e1, e2, O, D)  # noqa: E731
        elif kind in ("bvh", "bvh4"):
            build = lambda: scene_from_triangles(v, reorder=False)  # noqa: E731
            # one ray at a time for both, like the grid and the kd-tree (and the renderer)
            query = (lambda s: trace_binary(s, O, D)) if kind == "bvh" else (  # noqa: E731
                lambda s: trace(s, O, D, mode="single"))
        else:
            raise ValueError(f"compare_structures: unknown structure {kind!r}")
        s = build()          # warm-up / compile
        query(s)
        if kind == "bvh":
            tb, _ = best_time(lambda: build_bvh(lo, hi), reps)
        elif kind == "bvh4":
            tb, _ = best_time(lambda: collapse_bvh4(build_bvh(lo, hi), v.shape[0]), reps)
        else:
            tb, s = best_time(build, reps)
        tq, (prim, t, _, _) = best_time(lambda: query(s), reps)
        if ref_t is None:
            ref_t = t
        elif not np.array_equal(t, ref_t):
            raise AssertionError(f"compare_structures: {kind} disagrees with {kinds[0]} on "
                                 f"{int((t != ref_t).sum())} rays")
        out[kind] = {"build_s": tb, "query_s": tq, "mrays_s": O.shape[0] / tq / 1e6, "hits": int((prim >= 0).sum())}
    return out


def format_table(rows, header=True):
    """Plain-text table of :func:`bench_bvh` rows."""
    cols = [("tris", "{:>9d}"), ("build_s", "{:>8.3f}"), ("build_mtris_s", "{:>8.2f}"),
            ("coherent_1t", "{:>7.2f}"), ("coherent_2t", "{:>7.2f}"), ("random_1t", "{:>7.2f}"),
            ("random_2t", "{:>7.2f}"), ("coherent_list", "{:>7.2f}"), ("single_coherent", "{:>7.2f}"),
            ("single_random", "{:>7.2f}"),
            ("bvh2_coherent", "{:>7.2f}"), ("bvh2_random", "{:>7.2f}"),
            ("embree_build_s", "{:>8.3f}"), ("embree_coherent", "{:>7.2f}"), ("embree_random", "{:>7.2f}"),
            ("ratio_coherent", "{:>6.2f}"), ("ratio_random", "{:>6.2f}")]
    names = {"tris": "tris", "build_s": "build s", "build_mtris_s": "Mtri/s", "coherent_1t": "coh 1t",
             "coherent_2t": "coh 2t", "random_1t": "rnd 1t", "random_2t": "rnd 2t",
             "coherent_list": "coh lst", "single_coherent": "1ray co", "single_random": "1ray rn",
             "bvh2_coherent": "bin coh",
             "bvh2_random": "bin rnd", "embree_build_s": "emb bld",
             "embree_coherent": "emb coh", "embree_random": "emb rnd", "ratio_coherent": "r coh",
             "ratio_random": "r rnd"}
    lines = []
    if header:
        lines.append(" ".join(f"{names[c]:>{len(f.format(0) if 'd' in f else f.format(0.0))}}" for c, f in cols))
    for r in rows:
        cells = []
        for c, f in cols:
            w = len(f.format(0) if "d" in f else f.format(0.0))
            cells.append(f.format(r[c]) if c in r else " " * (w - 1) + "-")
        lines.append(" ".join(cells))
    return "\n".join(lines)


def main(argv=None):
    """Command line of ``benchmarks/bench_accel.py`` and ``raylab bench-accel``: prints the table.

    Options: ``--sizes N ...`` (triangle counts), ``--threads K ...``, ``--width W`` (coherent rays
    W×W), ``--rays N`` (random rays), ``--reps R``, ``--max-leaf L``, ``--no-embree``,
    ``--json PATH``. Returns the rows of :func:`bench_bvh`.
    """
    import json

    from raylab._argtypes import OneLineParser, positive_int
    ap = OneLineParser(prog="raylab bench-accel", description="BVH build and closest-hit throughput vs mesh size")
    ap.add_argument("--sizes", type=positive_int, nargs="+", default=[1280, 20480, 327680, 1310720],
                    help="triangle counts (icosphere levels: 1280 5120 20480 81920 327680 1310720)")
    ap.add_argument("--threads", type=positive_int, nargs="+", default=[1, 2])
    ap.add_argument("--width", type=positive_int, default=1024, help="coherent rays: width x width camera rays")
    ap.add_argument("--rays", type=positive_int, default=1 << 20, help="number of random rays")
    ap.add_argument("--reps", type=positive_int, default=3, help="timed runs per measurement (>= 1)")
    ap.add_argument("--max-leaf", type=positive_int, default=4)
    ap.add_argument("--no-embree", action="store_true", help="skip embreex even when installed")
    ap.add_argument("--json", default=None, help="write the rows as JSON here")
    args = ap.parse_args(argv)
    print("BVH: build + collapse to BVH4 [s, Mtris/s], closest hit [Mrays/s] for coherent (camera) and random "
          "rays (camera rays as an image: 4x4 packets; random rays: 16 interleaved); 1 thread on the same rays: "
          "coh lst = camera rays as a flat list (8-ray packets), 1ray = one ray at a time, bin = the binary "
          "tree, emb = embreex; r = raylab 1t / embree")
    rows = bench_bvh(args.sizes, threads=args.threads, width=args.width, n_random=args.rays, reps=args.reps,
                     embree=not args.no_embree, max_leaf=args.max_leaf, progress=print)
    if len(rows) > 1:
        print("\ngrowth with size (relative to the smallest mesh):")
        base = rows[0]
        for r in rows:
            f = r["tris"] / base["tris"]
            print(f"  {r['tris']:>9d} tris ({f:7.0f}x): build {r['build_s'] / base['build_s']:8.1f}x, "
                  f"coherent ray cost {base['coherent_1t'] / r['coherent_1t']:5.2f}x, "
                  f"random ray cost {base['random_1t'] / r['random_1t']:5.2f}x")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    return rows
