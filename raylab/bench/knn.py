"""Photon-store benchmark (Lecture §14): ``raylab bench-knn``.

What it measures, on one thread, on the same points and queries in the same run:

* build: :func:`raylab.photons.kdtree.balance` (the left-balanced heap) against
  ``scipy.spatial.cKDTree(points)`` (its defaults: median splits, ``balanced_tree=True``,
  buckets of ``leafsize=16`` points);
* k-NN: queries per second of :func:`~raylab.photons.kdtree.knn` inside a jitted gather loop (the
  sum of the neighbours' rows and of d² so the search is not optimised away) against
  ``cKDTree.query(q, k, workers=1)``, after checking on the first queries that both return the
  same distances; in random order and sorted along a Morton curve (:func:`morton_order`);
* radius: :func:`~raylab.photons.kdtree.radius_search` (rows written to a buffer) against
  ``cKDTree.query_ball_point(q, r, workers=1, return_length=True)`` (counts only: no Python
  lists), r the median distance of the k-th neighbour;
* gather: the photon map's radiance estimate Σ ΔΦ/(π r²) over the k nearest
  (:func:`raylab.photons.layouts.gather`) on each photon layout (float32 40 B, Jensen's 20 B,
  24 B with ``encodeNormal``), the search reading the positions from the records and the
  decode of power and direction included, with the layout's bytes per photon and the
  estimate's error against the float32 layout.

Photons: ``--scene cornell`` (default) puts them uniformly by area on the five walls of the unit
box and the faces of its two blocks (a photon map is a 2-D manifold: photons lie on surfaces),
the queries likewise, with the surface normals; ``--scene cloud`` uses uniform points in the
unit cube. Times are the best of ``--reps`` wall-clock runs after a warm-up (compilation
excluded). The machine may be shared: the ratios are from one run, the rates are not stable.
"""
import math
import platform
import time

import numpy as np

from raylab._jit import njit, set_threads
from raylab.photons.kdtree import knn, radius_search


# ---- photons on the Cornell box ---------------------------------------------------------------

def _box_faces(lo, hi, skip_bottom=True):
    """Faces of the box [lo, hi] as (origin, edge u, edge v, outward normal)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    out = []
    for ax in range(3):
        u, v = [a for a in range(3) if a != ax]
        for side, c in ((-1.0, lo[ax]), (1.0, hi[ax])):
            if skip_bottom and ax == 1 and side < 0:
                continue
            o = lo.copy()
            o[ax] = c
            eu = np.zeros(3)
            eu[u] = hi[u] - lo[u]
            ev = np.zeros(3)
            ev[v] = hi[v] - lo[v]
            n = np.zeros(3)
            n[ax] = side
            out.append((o, eu, ev, n))
    return out


def cornell_quads():
    """The quads of a Cornell-like box: the 5 walls of [0, 1]³ (open at z = 1, normals inward)
    and the 5 visible faces of a short and a tall block standing on the floor y = 0."""
    walls = [(o, eu, ev, -n) for o, eu, ev, n in _box_faces((0, 0, 0), (1, 1, 1), skip_bottom=False)
             if not (n[2] > 0)]
    short = _box_faces((0.55, 0.0, 0.15), (0.85, 0.3, 0.45))
    tall = _box_faces((0.15, 0.0, 0.45), (0.45, 0.6, 0.75))
    return walls + short + tall


def surface_points(n, seed=0, quads=None):
    """``(pos (n, 3), normal (n, 3))``: points uniform by area on the quads."""
    quads = cornell_quads() if quads is None else quads
    rng = np.random.default_rng(seed)
    area = np.array([np.linalg.norm(np.cross(eu, ev)) for _, eu, ev, _ in quads])
    which = rng.choice(len(quads), n, p=area / area.sum())
    o = np.array([q[0] for q in quads])[which]
    eu = np.array([q[1] for q in quads])[which]
    ev = np.array([q[2] for q in quads])[which]
    nrm = np.array([q[3] for q in quads])[which]
    uv = rng.random((n, 2))
    return o + uv[:, :1] * eu + uv[:, 1:] * ev, nrm


def photon_set(n, scene="cornell", seed=0):
    """``(pos, normal, power, dir)`` of ``n`` photons: positions float32-exact, incident
    directions cosine-distributed into the surface (−n side), power ≈ 1 with a random colour."""
    rng = np.random.default_rng(seed + 1000)
    if scene == "cornell":
        pos, nrm = surface_points(n, seed)
    elif scene == "cloud":
        pos = np.random.default_rng(seed).random((n, 3))
        nrm = rng.normal(size=(n, 3))
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    else:
        raise ValueError(f"bench-knn: unknown scene {scene!r} (cornell, cloud)")
    pos = pos.astype(np.float32).astype(np.float64)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d -= 1.5 * nrm                                                          # mostly against the normal
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    power = rng.uniform(0.2, 1.0, (n, 3))
    return pos, nrm, power, d


def morton_order(points, bits=10):
    """The permutation that sorts ``points`` along a Morton (Z-order) curve of their bounding box:
    consecutive queries then touch the same parts of the tree (what a renderer gets by gathering
    tile by tile)."""
    p = np.asarray(points, np.float64)
    lo, hi = p.min(0), p.max(0)
    q = np.clip(((p - lo) / np.maximum(hi - lo, 1e-300) * (1 << bits)).astype(np.int64), 0, (1 << bits) - 1)
    code = np.zeros(p.shape[0], np.int64)
    for b in range(bits):
        for a in range(3):
            code |= ((q[:, a] >> b) & 1) << (3 * b + a)
    return np.argsort(code, kind="stable")


# ---- timing ---------------------------------------------------------------------------------

def best_time(f, reps):
    best, out = math.inf, None
    for _ in range(reps):
        t0 = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t0)
    return best, out


@njit
def knn_gather_loop(tree, Q, k):
    """The k-NN search in a jitted loop, one query after the other; returns Σ rows + Σ d²."""
    hd = np.empty(k)
    hi = np.empty(k, np.int64)
    s = 0.0
    for q in range(Q.shape[0]):
        c, d2 = knn(tree, Q[q, 0], Q[q, 1], Q[q, 2], k, np.inf, hd, hi)
        for j in range(c):
            s += hi[j] + hd[j]
    return s


@njit
def radius_gather_loop(tree, Q, r2, cap):
    """The radius query in a jitted loop (rows written to a buffer of ``cap``); returns Σ rows + Σ counts."""
    stack = np.empty(64, np.int64)
    buf = np.empty(cap, np.int64)
    s = 0.0
    for q in range(Q.shape[0]):
        c = radius_search(tree, Q[q, 0], Q[q, 1], Q[q, 2], r2, buf, stack)
        s += c
        for j in range(min(c, cap)):
            s += buf[j]
    return s


def cpu_model():
    """The CPU's model name from /proc/cpuinfo (or the platform's processor string)."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _bench_knn(n_points=1_000_000, n_queries=100_000, k=50, scene="cornell", reps=3, seed=0, check=1000,
              progress=print):
    """Build time, k-NN queries per second and layout gather speed against cKDTree (see the module
    docstring). Returns a dict of the measurements."""
    from scipy.spatial import cKDTree

    from raylab.photons.kdtree import balance, knn_batch
    from raylab.photons.layouts import LAYOUTS, gather, pack_heap
    log = progress or (lambda *a: None)
    set_threads(1)
    pos, _, power, dirs = photon_set(n_points, scene, seed)
    qpos, qnrm, _, _ = photon_set(n_queries, scene, seed + 1)
    # warm-up: compile everything on a small set
    wt = balance(pos[:100])
    knn_gather_loop(wt, qpos[:10], k)
    knn_batch(wt, qpos[:10], min(k, 100))
    for name in LAYOUTS:
        gather(pack_heap(name, wt, power[:100], dirs[:100]), wt.axis, qpos[:4], qnrm[:4], min(k, 100))
    out = {"cpu": cpu_model(), "points": int(n_points), "queries": int(n_queries), "k": int(k), "scene": scene,
           "threads": 1}
    # build
    t_ours, tree = best_time(lambda: balance(pos), reps)
    t_ck, ck = best_time(lambda: cKDTree(pos), reps)
    out.update(build_s=t_ours, ckdtree_build_s=t_ck, build_ratio=t_ours / t_ck)
    log(f"build: balance {t_ours:.3f} s, cKDTree {t_ck:.3f} s ({t_ours / t_ck:.2f}x)")
    # the same answers on the first queries
    m = min(check, n_queries)
    d2, _ = knn_batch(tree, qpos[:m], k)
    cd, _ = ck.query(qpos[:m], k=k, workers=1)
    np.testing.assert_allclose(np.sqrt(d2), cd.reshape(m, -1), rtol=1e-12)
    # k-NN rate
    t_q, _ = best_time(lambda: knn_gather_loop(tree, qpos, k), reps)
    t_cq, _ = best_time(lambda: ck.query(qpos, k=k, workers=1), reps)
    out.update(knn_qps=n_queries / t_q, ckdtree_qps=n_queries / t_cq, knn_ratio=t_cq / t_q)
    log(f"k-NN (k={k}): raylab {n_queries / t_q / 1e3:.1f} k queries/s, cKDTree {n_queries / t_cq / 1e3:.1f} "
        f"k queries/s ({t_cq / t_q:.2f}x)")
    # the same queries in Morton order (locality), both sides
    qs = np.ascontiguousarray(qpos[morton_order(qpos)])
    t_s, _ = best_time(lambda: knn_gather_loop(tree, qs, k), reps)
    t_cs, _ = best_time(lambda: ck.query(qs, k=k, workers=1), reps)
    out.update(knn_sorted_qps=n_queries / t_s, ckdtree_sorted_qps=n_queries / t_cs, knn_sorted_ratio=t_cs / t_s)
    # the fixed-radius query, r = the median distance of the k-th neighbour (≈ k photons per query)
    r = float(np.median(cd.reshape(m, -1)[:, -1]))
    radius_gather_loop(tree, qpos[:10], r * r, 4 * k)
    t_r, _ = best_time(lambda: radius_gather_loop(tree, qpos, r * r, 4 * k), reps)
    t_cr, _ = best_time(lambda: ck.query_ball_point(qpos, r, workers=1, return_length=True), reps)
    out.update(radius=r, radius_qps=n_queries / t_r, ckdtree_radius_qps=n_queries / t_cr, radius_ratio=t_cr / t_r)
    # gather on each layout
    est = {}
    out["layouts"] = {}
    for name, dt in LAYOUTS.items():
        rec = pack_heap(name, tree, power, dirs)
        t_g, e = best_time(lambda: gather(rec, tree.axis, qpos, qnrm, k), reps)
        est[name] = e
        out["layouts"][name] = {"bytes": dt.itemsize, "MB": rec.nbytes / 2 ** 20, "gather_qps": n_queries / t_g}
    ref = est["float32"]
    ok = ref > 0
    for name in LAYOUTS:
        rel = np.abs(est[name][ok] / ref[ok] - 1.0)
        row = out["layouts"][name]
        row.update(rel_err_mean=float(rel.mean()) if rel.size else 0.0, rel_err_max=float(rel.max()) if rel.size else 0.0,
                   speed_vs_float32=row["gather_qps"] / out["layouts"]["float32"]["gather_qps"])
    return out


def bench_knn(n_points=1_000_000, n_queries=100_000, k=50, scene="cornell", reps=3, seed=0, check=1000,
              progress=print):
    """Build time, k-NN queries per second and layout gather speed against cKDTree, on one
    thread (the caller's thread count is restored afterwards). Returns a dict of the
    measurements (see the module docstring)."""
    import numba
    prev = numba.get_num_threads()
    try:
        return _bench_knn(n_points, n_queries, k, scene, reps, seed, check, progress)
    finally:
        numba.set_num_threads(prev)


def format_table(r):
    """The plain-text table of :func:`bench_knn`'s result."""
    lines = [f"CPU: {r['cpu']}; {r['points']} photons ({r['scene']}), {r['queries']} queries, k = {r['k']}, 1 thread",
             "",
             f"{'':<28}{'raylab':>12}{'cKDTree':>12}{'ratio':>8}",
             f"{'build [s]':<28}{r['build_s']:>12.3f}{r['ckdtree_build_s']:>12.3f}{r['build_ratio']:>8.2f}",
             f"{'k-NN [k queries/s]':<28}{r['knn_qps'] / 1e3:>12.1f}{r['ckdtree_qps'] / 1e3:>12.1f}"
             f"{r['knn_ratio']:>8.2f}",
             f"{'k-NN, Morton-sorted queries':<28}{r['knn_sorted_qps'] / 1e3:>12.1f}"
             f"{r['ckdtree_sorted_qps'] / 1e3:>12.1f}{r['knn_sorted_ratio']:>8.2f}",
             f"{'radius [k queries/s]':<28}{r['radius_qps'] / 1e3:>12.1f}"
             f"{r['ckdtree_radius_qps'] / 1e3:>12.1f}{r['radius_ratio']:>8.2f}",
             "",
             f"{'gather (decode included)':<28}{'B/photon':>9}{'MB':>8}{'k q/s':>9}{'vs f32':>8}{'err mean':>10}"
             f"{'err max':>10}"]
    for name, x in r["layouts"].items():
        lines.append(f"{name:<28}{x['bytes']:>9d}{x['MB']:>8.1f}{x['gather_qps'] / 1e3:>9.1f}"
                     f"{x['speed_vs_float32']:>8.2f}{x['rel_err_mean']:>10.2e}{x['rel_err_max']:>10.2e}")
    lines.append("build ratio = raylab / cKDTree time; query ratios = raylab / "
                 "cKDTree queries per second; radius: r = median k-th neighbour distance, cKDTree counts only "
                 "(return_length=True), raylab writes the rows; err = relative error of the radiance estimate "
                 "against the float32 layout")
    return "\n".join(lines)


_PASS_SCRIPT = """
import json, resource, sys, time
from raylab.photons.gather import build_map
from raylab.photons.trace import PhotonTracer
from raylab.render import prepare_scene
from raylab.sampling.sampler import make_sampler
from raylab.scene import builtin
frozen = prepare_scene(builtin.cornell())
tracer = PhotonTracer(frozen.arrays, make_sampler("independent", seed=0), -1)
build_map(tracer.trace(1, 0))                  # compile (or load) every kernel first
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t = time.perf_counter()
ph = tracer.trace(int(sys.argv[1]), 1)
t_trace = time.perf_counter() - t
t = time.perf_counter()
pm = build_map(ph)
t_build = time.perf_counter() - t
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
store = sum(a.nbytes for a in (pm.pos, pm.axis, pm.index, pm.power, pm.wi, pm.flag))
print(json.dumps(dict(paths=int(sys.argv[1]), photons=int(ph.pos.shape[0]), trace_s=t_trace, build_s=t_build,
                      rss_before_mb=base / 1024, rss_peak_mb=peak / 1024, store_mb=store / 2**20,
                      bytes_per_photon=store / max(ph.pos.shape[0], 1), threads=__import__("numba").get_num_threads())))
"""


def photon_pass_memory(n_paths=2_000_000):
    """Peak resident memory of a photon pass of ``n_paths`` paths on the Cornell box and its
    balanced map, measured in a fresh process (``ru_maxrss`` after the kernels are loaded and
    after the pass), with the photon count, the times and the store's bytes per photon."""
    import json
    import subprocess
    import sys
    out = subprocess.run([sys.executable, "-c", _PASS_SCRIPT, str(int(n_paths))], capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None):
    """Command line of ``benchmarks/bench_knn.py`` and ``raylab bench-knn``: prints the table.

    Options: ``--points N``, ``--queries M``, ``--k K``, ``--scene cornell|cloud``, ``--reps R``,
    ``--seed S``, ``--json PATH``. Returns the result dict of :func:`bench_knn`.
    """
    import json

    from raylab._argtypes import OneLineParser, nonneg_int, positive_int
    ap = OneLineParser(prog="raylab bench-knn",
                                 description="photon kd-tree: build and k-NN speed against scipy's cKDTree, "
                                             "and the gather speed of the photon layouts (one thread)")
    ap.add_argument("--points", type=positive_int, default=1_000_000, help="number of photons (default 1 M)")
    ap.add_argument("--queries", type=positive_int, default=100_000, help="number of gather queries")
    ap.add_argument("--k", type=positive_int, default=50, help="photons per estimate")
    ap.add_argument("--scene", choices=["cornell", "cloud"], default="cornell")
    ap.add_argument("--reps", type=positive_int, default=3)
    ap.add_argument("--seed", type=nonneg_int, default=0)
    ap.add_argument("--json", default=None, help="write the result as JSON here")
    ap.add_argument("--photon-pass", type=nonneg_int, default=0, metavar="PATHS",
                    help="also measure the peak memory of a photon pass of PATHS paths on the Cornell box (e.g. 2000000)")
    args = ap.parse_args(argv)
    r = bench_knn(args.points, args.queries, args.k, args.scene, args.reps, args.seed, progress=None)
    print(format_table(r))
    if args.photon_pass:
        m = photon_pass_memory(args.photon_pass)
        r["photon_pass"] = m
        print(f"photon pass: {m['paths']} paths -> {m['photons']} photons in {m['trace_s']:.2f} s "
              f"({m['threads']} threads), map built in {m['build_s']:.2f} s; store {m['store_mb']:.1f} MB "
              f"({m['bytes_per_photon']:.1f} B/photon: float32 position, power, direction, int8 flag, the "
              f"tree's axis and index); peak RSS {m['rss_peak_mb']:.0f} MB, {m['rss_peak_mb'] - m['rss_before_mb']:.0f} "
              f"MB above the loaded renderer")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(r, f, indent=1)
    return r
