"""Where a cold start's compile time goes: Numba's compile events of one first render, as a tree.

Usage::

    python benchmarks/bench_compile.py                          # cornell, pt-mis
    python benchmarks/bench_compile.py --integrator bdpt --scene caustic
    python benchmarks/bench_compile.py --markdown figures/compile_profile.md
    python benchmarks/bench_compile.py --write-plans              # raylab/compile_plans.json

A fresh Python process with an empty kernel cache (``RAYLAB_CACHE_DIR``) renders 32² at one sample
per pixel while Numba's event API records every ``numba:compile`` event (one per compiled
dispatcher and signature, nested as the callers type their callees) and the time spent holding
the LLVM lock. The report gives each dispatcher's total and *self* time (its total minus the
callees compiled inside it), the tree down to ``--min-seconds``, and the split between LLVM and
Numba's own typing and lowering. ``bench_render.py`` measures the cold and cached first render
as a user sees it; this script says which kernels to attack.

``--write-plans`` records, from such a cold compile of each of ``PLAN_INTEGRATORS``, the plan
``raylab._prewarm`` splits a cold start with between two processes.

Functions compiled with ``inline="always"`` do not appear on their own: Numba types them again
inside every caller, so their cost is in the caller's self time.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

CHILD = r"""
import base64, json, pickle, sys, time
from numba.core import event
t0 = time.perf_counter()
from raylab.render import render
from raylab.scene import load
t_import = time.perf_counter() - t0
kinds = ["numba:compile", "numba:llvm_lock"]
recorders = [event.install_recorder(k) for k in kinds]
bufs = [r.__enter__() for r in recorders]
t1 = time.perf_counter()
r = render(load(sys.argv[1]), integrator=sys.argv[2], spp=1, width=32, height=32, progress=False)
wall = time.perf_counter() - t1
for rec in recorders:
    rec.__exit__(None, None, None)

def intervals(buf):
    stack, out = [], []
    for ts, ev in buf:
        if ev.is_start:
            stack.append([ts, ev, 0.0])
            continue
        start, _, child = stack.pop()
        d = ts - start
        if stack:
            stack[-1][2] += d
        name, module, qualname, args = "", "", "", None
        if ev.data and "dispatcher" in ev.data:
            f = ev.data["dispatcher"].py_func
            module, qualname = f.__module__, f.__qualname__
            name = module + "." + qualname
            try:                # the argument types, for a compile plan (raylab._prewarm)
                args = [base64.b64encode(pickle.dumps(a)).decode() for a in ev.data["args"]]
            except Exception:   # e.g. a type that refers to a function object
                args = None
        out.append({"start": start, "depth": len(stack), "total": d, "self": d - child, "name": name,
                    "module": module, "qualname": qualname, "args": args,
                    "signature": str(tuple(ev.data["args"])) if args else ""})
    return sorted(out, key=lambda e: e["start"])

comp = intervals(bufs[0].buffer)
llvm = sum(e["total"] for e in intervals(bufs[1].buffer) if e["depth"] == 0)
from raylab.render import prepare_scene
print(json.dumps({"import_s": t_import, "wall_s": wall, "compile_s": r.compile_time, "llvm_s": llvm,
                  "arrays": type(prepare_scene(sys.argv[1]).arrays).__name__, "events": comp}))
"""


def profile(scene, integrator):
    """Run the child in a fresh process with an empty cache; return its JSON record."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, RAYLAB_CACHE_DIR=cache, RAYLAB_COMPILE_HELPER="0")
        proc = subprocess.run([sys.executable, "-c", CHILD, scene, integrator], env=env,
                              capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"bench_compile: the child process failed:\n{proc.stderr.strip()}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


PLAN_INTEGRATORS = ["pt-mis", "whitted", "bdpt", "pt-lt", "lt", "pm", "sppm", "ic", "pssmlt-bdpt"]
"""Integrators with a compile plan: the README's first render and each lecture's first method
(pt-nee, pt-cosine and pt-uniform use pt-mis's: the same pass kernel)."""


def children(events, k):
    """Indices of the events compiled directly inside event ``k``."""
    e = events[k]
    end = e["start"] + e["total"]
    return [j for j in range(k + 1, len(events)) if events[j]["depth"] == e["depth"] + 1
            and e["start"] <= events[j]["start"] <= end]


def make_plan(rec, share=0.5, own=0.75):
    """A compile plan (``raylab._prewarm``) from a cold compile's events.

    From the longest top-level compile, follow the *chain* of callees that each hold more than
    ``share`` of their caller's time and spend less than ``own`` of theirs compiling themselves
    (the rest in their own callees); the other raylab callees of every chain member (those with
    picklable argument types) are the units, which two processes can compile apart. The chain
    itself is left to the render's own compile.

    ``own`` is not ``share``: bdpt's kernel spends about half of its compile on itself, and with
    the same threshold for both tests one re-record kept it in the chain (31 units) and another
    made it a unit of its own, a single 52.7 s compile that serialised the cold start."""
    events = rec["events"]
    k = max((j for j, e in enumerate(events) if e["depth"] == 0), key=lambda j: events[j]["total"])
    top = events[k]
    picked = []
    chain = [top]
    while True:
        kids = children(events, k)
        big = max(kids, key=lambda j: events[j]["total"], default=None)
        # go down into a callee that holds most of the time and spends it in its own callees
        deeper = (big is not None and events[big]["total"] > share * events[k]["total"]
                  and events[big]["self"] < own * events[big]["total"])
        picked += [j for j in kids if not (deeper and j == big)]
        if not deeper:
            break
        k = big
        chain.append(events[k])
    units = []
    for j in sorted(picked):
        e = events[j]
        if e["module"].startswith("raylab.") and "<locals>" not in e["qualname"] and e["args"]:
            units.append({"row": len(units), "module": e["module"], "qualname": e["qualname"],
                          "signature": e["signature"], "args": e["args"], "seconds": round(e["total"], 3)})
    bvh = sum(e["total"] for e in events if e["depth"] == 0 and e["module"].startswith("raylab.accel"))
    return {"top": {"module": top["module"], "qualname": top["qualname"]}, "arrays": rec["arrays"],
            "chain": [e["name"] for e in chain], "bvh_seconds": round(bvh, 3), "units": units}


def write_plans(integrators, scene, path):
    """Record a plan per integrator (each from a cold compile in a fresh process) into ``path``."""
    import numba
    plans, types = {}, {}
    for name in integrators:
        rec = profile(scene, name)
        plan = plans[name] = make_plan(rec)
        for u in plan["units"]:     # each argument type stored once (the scene's is ~2 kB)
            u["args"] = [types.setdefault(a, len(types)) for a in u["args"]]
        print(f"{name}: {len(plan['units'])} units, "
              f"{sum(u['seconds'] for u in plan['units']):.1f} s of {rec['compile_s']:.1f} s compiling")
    with open(path, "w") as fh:
        json.dump({"numba": numba.__version__, "scene": scene, "types": list(types), "plans": plans}, fh,
                  indent=1)
        fh.write("\n")
    print(f"wrote {path}")


def report(rec, scene, integrator, min_seconds):
    """Markdown: the totals, the dispatchers by self time, the tree."""
    events = rec["events"]
    top = sum(e["total"] for e in events if e["depth"] == 0)
    by_name = {}
    for e in events:
        s = by_name.setdefault(e["name"], [0.0, 0])
        s[0] += e["self"]
        s[1] += 1
    lines = [f"# Cold compile of `{integrator}` on `{scene}` (32², 1 spp, empty kernel cache)", "",
             f"- first render {rec['wall_s']:.1f} s, of which the first pass (`compile_time`) "
             f"{rec['compile_s']:.1f} s; import {rec['import_s']:.1f} s",
             f"- {len(events)} compiled dispatchers/signatures, {top:.1f} s in all: "
             f"{rec['llvm_s']:.1f} s holding the LLVM lock, {top - rec['llvm_s']:.1f} s of Numba's "
             "typing and lowering", "",
             "| self [s] | compiles | dispatcher |", "|---:|---:|---|"]
    for name, (self_s, n) in sorted(by_name.items(), key=lambda kv: -kv[1][0])[:25]:
        lines.append(f"| {self_s:.2f} | {n} | `{name}` |")
    lines += ["", f"Tree (total / self seconds, entries ≥ {min_seconds} s):", "", "```"]
    for e in events:
        if e["total"] >= min_seconds:
            lines.append("  " * e["depth"] + f"{e['total']:6.2f} / {e['self']:5.2f}  {e['name']}")
    lines.append("```")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="cornell")
    ap.add_argument("--integrator", default="pt-mis")
    ap.add_argument("--min-seconds", type=float, default=0.25, help="smallest tree entry shown")
    ap.add_argument("--markdown", help="also write the report to this file")
    ap.add_argument("--write-plans", action="store_true",
                    help="record the compile plans of PLAN_INTEGRATORS into raylab/compile_plans.json")
    args = ap.parse_args(argv)
    if args.write_plans:
        from raylab._prewarm import PLANS_FILE
        write_plans(PLAN_INTEGRATORS, args.scene, PLANS_FILE)
        return
    text = report(profile(args.scene, args.integrator), args.scene, args.integrator, args.min_seconds)
    print(text)
    if args.markdown:
        with open(args.markdown, "w") as fh:
            fh.write(text)


if __name__ == "__main__":
    main()
