"""Irradiance-cache benchmark (lecture §16): ``raylab bench-ic``.

What it measures, in one run:

* **lookup**: the octree (:func:`raylab.irradiance.cache.interpolate`) against testing every
  record (:func:`~raylab.irradiance.cache.interpolate_brute`) on the cache an ``ic`` render of
  the scene built, queried at the records' own points moved within their spheres of influence
  (where a renderer queries), one thread: queries per second and records tested per query;
* **time to error**: for each integrator, the render time at which relMSE against the reference
  first reaches ``--target`` (default 1e-2), found by raising the time budget by √2 from 0.25 s
  and interpolating log-log between the two budgets around the target; the ratio to ``pt-mis``'s
  time is the issue's "reaches relMSE 1e-2 k× sooner". Compile time excluded (a warm-up render
  first), the cache's construction included (it happens inside the render).

Times on a shared machine drift: the ratios are from one run.
"""
import math
import platform
import time

import numpy as np

from raylab._jit import njit, set_threads
from raylab.irradiance.cache import IrradianceCache, interpolate, interpolate_brute


@njit
def _lookups(c, q, qn, a, brute):
    found = 0
    tested = 0
    s = 0.0
    for i in range(q.shape[0]):
        p = (q[i, 0], q[i, 1], q[i, 2])
        n = (qn[i, 0], qn[i, 1], qn[i, 2])
        if brute:
            f, e, w, t = interpolate_brute(c, p, n, a, 1)
        else:
            f, e, w, t = interpolate(c, p, n, a, 1)
        found += f
        tested += t
        s += e[0]
    return found, tested, s


def bench_lookup(scene="cornell", size=128, a=0.3, queries=100_000, reps=3, seed=0):
    """Octree against brute-force lookups on a real cache (module docstring); one thread."""
    from raylab.render import prepare_scene, render
    frozen = prepare_scene(scene)
    res = render(frozen, integrator="ic", spp=1, width=size, height=size, seed=seed, progress=False, a=a)
    rec = res.extras["cache"]
    arr = frozen.arrays
    cache = IrradianceCache(arr.bounds_lo, arr.bounds_hi, a, capacity=len(rec["R"]))
    cache.insert(rec["p"], rec["n"], rec["E"], rec["R"], rec["gr"], rec["gt"])
    rng = np.random.default_rng(seed)
    pick = rng.integers(0, len(rec["R"]), queries)
    n = rec["n"][pick]
    # a random offset in the tangent plane, within the sphere of influence a·R
    d = rng.normal(size=(queries, 3))
    d -= np.sum(d * n, axis=1, keepdims=True) * n
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    q = rec["p"][pick] + d * (a * rec["R"][pick] * np.sqrt(rng.random(queries)))[:, None]
    out = {"scene": scene, "size": size, "a": a, "records": len(cache), "queries": queries,
           "cpu": platform.processor() or platform.machine()}
    old = set_threads(1)
    try:
        for name, brute in (("octree", False), ("brute", True)):
            _lookups(cache.arrays, q[:10], n[:10], a, brute)
            best = math.inf
            for _ in range(reps):
                t0 = time.perf_counter()
                found, tested, _ = _lookups(cache.arrays, q, n, a, brute)
                best = min(best, time.perf_counter() - t0)
            out[name] = {"queries_per_s": queries / best, "tested_per_query": tested / queries,
                         "found": int(found)}
    finally:
        set_threads(old)
    if out["octree"]["found"] != out["brute"]["found"]:
        raise AssertionError("octree and brute-force lookups disagree")
    out["speedup"] = out["octree"]["queries_per_s"] / out["brute"]["queries_per_s"]
    return out


def time_to_error(scene, integrators, target=1e-2, size=256, seed=0, t0=0.25, t_max=64.0, opts=None, log=print):
    """Seconds each integrator needs to reach relMSE ≤ ``target`` on ``scene`` (module
    docstring). Returns {integrator: {"time": s, "budgets": [(t, relMSE), ...]}}; ``time`` is
    inf when ``t_max`` was not enough."""
    from raylab.bench.metrics import relmse
    from raylab.bench.references import find_shared_reference
    from raylab.render import prepare_scene, render
    frozen = prepare_scene(scene)
    ref = find_shared_reference(scene)
    if ref is None:
        raise ValueError(f"no reference for {scene!r} in shared/refs")
    ref_img = ref.at_resolution(size, size).image
    out = {}
    for integ in integrators:
        kw = dict((opts or {}).get(integ, {}))
        render(frozen, integrator=integ, spp=1, width=8, height=8, seed=seed, progress=False, **kw)   # compile
        budgets = []
        t = t0
        while t <= t_max:
            res = render(frozen, integrator=integ, time=t, width=size, height=size, seed=seed, progress=False, **kw)
            e = relmse(res.image, ref_img)
            budgets.append((res.elapsed, e))
            log(f"  {integ}: {res.elapsed:.2f} s -> relMSE {e:.3e}")
            if e <= target:
                break
            t *= math.sqrt(2.0)
        reached = math.inf
        if budgets and budgets[-1][1] <= target:
            if len(budgets) == 1:
                reached = budgets[0][0]
            else:
                (ta, ea), (tb, eb) = budgets[-2], budgets[-1]
                s = (math.log(eb) - math.log(ea)) / (math.log(tb) - math.log(ta))
                reached = ta * math.exp((math.log(target) - math.log(ea)) / s) if s < 0 else tb
        out[integ] = {"time": reached, "budgets": budgets}
    return out


def main(argv=None):
    """Command line of ``raylab bench-ic``; prints both tables and returns the result dict."""
    import json

    from raylab._argtypes import OneLineParser, nonneg_int, positive_float, positive_int
    ap = OneLineParser(prog="raylab bench-ic", description="irradiance cache: octree lookups against brute force, "
                                                           "and the time each method needs to reach a relMSE")
    ap.add_argument("--scene", default="cornell")
    ap.add_argument("--size", type=positive_int, default=256, help="image size of the time-to-error renders")
    ap.add_argument("--queries", type=positive_int, default=100_000)
    ap.add_argument("--target", type=positive_float, default=1e-2, help="relMSE to reach (default 1e-2)")
    ap.add_argument("--integrator", action="append", help="repeatable (default: pt-mis, ic, ic-fg)")
    ap.add_argument("--seed", type=nonneg_int, default=0)
    ap.add_argument("--no-lookup", action="store_true", help="skip the lookup benchmark")
    ap.add_argument("--json", default=None, help="write the result as JSON here")
    args = ap.parse_args(argv)
    out = {}
    if not args.no_lookup:
        lk = bench_lookup(args.scene, queries=args.queries, seed=args.seed)
        out["lookup"] = lk
        print(f"lookup on {lk['records']} records ({lk['scene']} {lk['size']}², a = {lk['a']}), one thread, "
              f"{lk['cpu']}:")
        for name in ("octree", "brute"):
            r = lk[name]
            print(f"  {name:7s} {r['queries_per_s']:12.0f} queries/s, {r['tested_per_query']:8.1f} records tested "
                  f"per query")
        print(f"  octree / brute: {lk['speedup']:.1f}x")
    integs = args.integrator or ["pt-mis", "ic", "ic-fg"]
    tt = time_to_error(args.scene, integs, args.target, args.size, args.seed)
    out["time_to_error"] = tt
    base = tt.get("pt-mis", {}).get("time")
    print(f"time to relMSE {args.target:g} on {args.scene} at {args.size}²:")
    for integ, r in tt.items():
        ratio = f"  ({base / r['time']:.1f}x sooner than pt-mis)" if base and integ != "pt-mis" and r["time"] < math.inf \
            else ""
        print(f"  {integ:14s} {r['time']:8.2f} s{ratio}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1, default=float)
    return out
