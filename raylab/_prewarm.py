"""A cold start compiled by two processes: the first render of a new version of raylab.

Numba compiles in the thread that calls a kernel, and most of a cold start is Python (typing
and lowering: 19 of 26 s for ``raylab render cornell``, ``figures/compile_profile.md``), so
more threads would not help; a second process does. A kernel types each callee by compiling
it, and a callee compiled with ``cache=True`` is saved to the kernel cache on its own, so
another process that compiles the same (function, signature) first leaves the caller only a
cache load: with the callees of the path tracer's sample loop in the cache, its compile took
4.5 s instead of 15.1 s, and the machine code was the same (same image, same speed).

A *plan* (``compile_plans.json`` beside this file) lists, per integrator, those callees (the
*units*: the callees of the *chain*, the kernels from the top down that hold most of the
compile and spend it in their callees — the pass kernel and the sample loop for pt-mis), their
signatures as pickled Numba types (each type stored once in the file), and the seconds each
took; it is recorded from a cold compile by ``python benchmarks/bench_compile.py
--write-plans``. An integrator without a plan of its own uses the plan of one that runs the same
pass kernel (pt-nee, pt-cosine and pt-uniform use pt-mis's). On a cold render
(:func:`start`) a helper process (``python -m raylab._prewarm``) compiles one share of the
units while this process loads the scene (and compiles the BVH builder), then compiles the
other share (:meth:`Prewarm.finish`); the render's own compile then types only the top.

A plan is a hint, never a dependency: a unit whose function or signature no longer exists is
skipped, a plan for another Numba version or another scene-array type is not used, a helper
that fails or hangs is given up on, and whatever was not compiled ahead is compiled by the
render as before. The test suite checks that the plans match the code
(``tests/test_prewarm.py``). ``RAYLAB_COMPILE_HELPER=0`` turns the helper off (the test suite
does, since its workers already use the cores).
"""
import base64
import importlib
import json
import os
import pickle
import subprocess
import sys
import time

import numba

PLANS_FILE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "compile_plans.json")
HELPER_IMPORT_SECONDS = 0.6
"""What the helper spends starting Python and importing raylab before it compiles (measured
0.6 s): this process uses that time for the scene, so the shares are balanced with it."""
HELPER_TIMEOUT_SECONDS = 600


def load_plans():
    """The recorded plans, {integrator: plan}, or {} when there are none for this Numba. A unit's
    ``args`` are indices into the file's table of pickled argument types; here they are
    replaced by the types' pickles."""
    try:
        with open(PLANS_FILE) as fh:
            data = json.load(fh)
    except (OSError, ValueError):
        return {}
    try:
        if data.get("numba") != numba.__version__:
            return {}
        types = data["types"]
        plans = data["plans"]
        for plan in plans.values():
            for u in plan["units"]:
                u["args"] = [types[k] for k in u["args"]]
    except (AttributeError, KeyError, IndexError, TypeError):     # a file of another format
        return {}
    return plans


def _dispatcher(unit):
    obj = importlib.import_module(unit["module"])
    for part in unit["qualname"].split("."):
        obj = getattr(obj, part)
    return obj


def compile_units(units):
    """Compile each unit (a dispatcher and its argument types) into the kernel cache, or load it
    from there; a unit that no longer matches the code is skipped. Returns how many were done."""
    done = 0
    types = {}
    for unit in units:
        try:
            args = tuple(types[a] if a in types else types.setdefault(a, pickle.loads(base64.b64decode(a)))
                         for a in unit["args"])
            _dispatcher(unit).compile(args)
            done += 1
        except Exception:       # a stale plan entry: the render compiles what it needs itself
            continue
    return done


def split(units, head_seconds):
    """Two shares of ``units`` of about equal seconds, the longest first (LPT), the second one
    starting ``head_seconds`` behind: (helper's, this process's)."""
    shares = ([], [])
    load = [0.0, float(head_seconds)]
    for k in sorted(range(len(units)), key=lambda k: -units[k]["seconds"]):
        j = 0 if load[0] <= load[1] else 1
        shares[j].append(units[k])
        load[j] += units[k]["seconds"]
    # each share in the recorded order, so a unit finds the callees it shares already compiled
    return tuple(sorted(s, key=lambda u: u["row"]) for s in shares)


def enabled():
    return os.environ.get("RAYLAB_COMPILE_HELPER", "1") != "0"


class Prewarm:
    """A running helper and this process's share of one plan (:func:`start`)."""

    def __init__(self, plan, proc, mine):
        self.plan = plan
        self.proc = proc
        self.mine = mine
        self.t0 = time.perf_counter()

    def finish(self, arrays):
        """Compile this process's share and wait for the helper; returns the seconds since
        :func:`start`. Nothing is compiled ahead when the scene's arrays are not the plan's type."""
        if type(arrays).__name__ != self.plan["arrays"]:
            self.cancel()
            return 0.0
        compile_units(self.mine)
        try:
            self.proc.wait(timeout=HELPER_TIMEOUT_SECONDS)
        except subprocess.TimeoutExpired:
            self.cancel()
        return time.perf_counter() - self.t0

    def cancel(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


def _plan_of_same_kernel(plans, integrator):
    """The name of the plan of another per-pixel integrator that runs the same pass kernel
    (pt-nee, pt-cosine and pt-uniform run pt-mis's), or None."""
    from raylab.integrators import registry
    try:
        f = registry.get(integrator).render_pass.kernel.py_func
    except (ValueError, AttributeError):
        return None
    for name, plan in plans.items():
        if (f.__module__, f.__qualname__) == (plan["top"]["module"], plan["top"]["qualname"]):
            return name
    return None


def start(integrator, builds_scene, threads=None):
    """Start the helper for ``integrator``'s plan when the kernel cache lacks the plan's top
    kernel; returns a :class:`Prewarm`, or None (no plan, the helper off, a render on one
    thread — whose user asked for one core —, or nothing to do).

    ``builds_scene``: this process builds a scene meanwhile, so it compiles the BVH builder if
    that is not cached either (its recorded seconds then count against this process's share)."""
    from raylab._jit import cache_is_cold
    from raylab.accel.bvh import _build_kernel
    if not enabled() or (threads if threads is not None else numba.config.NUMBA_NUM_THREADS) < 2:
        return None
    plans = load_plans()
    key = integrator if integrator in plans else _plan_of_same_kernel(plans, integrator)
    plan = plans.get(key)
    if not plan or not plan.get("units"):
        return None
    try:
        top = _dispatcher(plan["top"])
    except (ImportError, AttributeError):
        return None
    if not cache_is_cold(top):
        return None
    bvh = plan.get("bvh_seconds", 0.0) if builds_scene and cache_is_cold(_build_kernel) else 0.0
    theirs, mine = split(plan["units"], bvh - HELPER_IMPORT_SECONDS)
    rows = ",".join(str(u["row"]) for u in theirs)
    # the helper must import this raylab (the kernel cache is keyed on its sources)
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [here, os.environ.get("PYTHONPATH")])))
    try:
        proc = subprocess.Popen([sys.executable, "-m", "raylab._prewarm", key, rows], env=env,
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    except OSError:
        return None
    return Prewarm(plan, proc, mine)


def _helper_main(plan_name, rows):
    units = load_plans()[plan_name]["units"]
    compile_units([units[int(k)] for k in rows.split(",") if k])


if __name__ == "__main__":
    _helper_main(*sys.argv[1:3])
