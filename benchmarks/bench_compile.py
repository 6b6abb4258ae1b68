"""Where a cold start's compile time goes: Numba's compile events of one first render, as a tree.

Usage::

    python benchmarks/bench_compile.py                          # cornell, pt-mis
    python benchmarks/bench_compile.py --integrator bdpt --scene caustic
    python benchmarks/bench_compile.py --markdown figures/compile_profile.md

A fresh Python process with an empty kernel cache (``RAYLAB_CACHE_DIR``) renders 32² at one sample
per pixel while Numba's event API records every ``numba:compile`` event (one per compiled
dispatcher and signature, nested as the callers type their callees) and the time spent holding
the LLVM lock. The report gives each dispatcher's total and *self* time (its total minus the
callees compiled inside it), the tree down to ``--min-seconds``, and the split between LLVM and
Numba's own typing and lowering. ``bench_render.py`` measures the cold and cached first render
as a user sees it; this script says which kernels to attack.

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
import json, sys, time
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
        name = ""
        if ev.data and "dispatcher" in ev.data:
            f = ev.data["dispatcher"].py_func
            name = f.__module__ + "." + f.__qualname__
        out.append({"start": start, "depth": len(stack), "total": d, "self": d - child, "name": name})
    return sorted(out, key=lambda e: e["start"])

comp = intervals(bufs[0].buffer)
llvm = sum(e["total"] for e in intervals(bufs[1].buffer) if e["depth"] == 0)
print(json.dumps({"import_s": t_import, "wall_s": wall, "compile_s": r.compile_time, "llvm_s": llvm,
                  "events": comp}))
"""


def profile(scene, integrator):
    """Run the child in a fresh process with an empty cache; return its JSON record."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, RAYLAB_CACHE_DIR=cache)
        proc = subprocess.run([sys.executable, "-c", CHILD, scene, integrator], env=env,
                              capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"bench_compile: the child process failed:\n{proc.stderr.strip()}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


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
    args = ap.parse_args(argv)
    text = report(profile(args.scene, args.integrator), args.scene, args.integrator, args.min_seconds)
    print(text)
    if args.markdown:
        with open(args.markdown, "w") as fh:
            fh.write(text)


if __name__ == "__main__":
    main()
