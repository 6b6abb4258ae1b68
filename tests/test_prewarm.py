"""The two-process cold start (raylab._prewarm): its plans match the code, and it changes nothing
but the time."""
import base64
import json
import os
import pickle
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from numba.core import types

from raylab import _prewarm


def _unit(row, seconds, qualname="f"):
    return {"row": row, "module": "raylab.nowhere", "qualname": qualname, "seconds": seconds,
            "args": [base64.b64encode(pickle.dumps(types.float64)).decode()]}


def test_split_balances_the_shares_and_keeps_the_recorded_order():
    units = [_unit(k, s) for k, s in enumerate([5.0, 1.0, 4.0, 2.0, 3.0, 1.0])]
    theirs, mine = _prewarm.split(units, head_seconds=0.0)
    assert sorted(u["row"] for u in theirs + mine) == list(range(6))
    load = [sum(u["seconds"] for u in share) for share in (theirs, mine)]
    assert abs(load[0] - load[1]) <= 1.0
    for share in (theirs, mine):
        assert [u["row"] for u in share] == sorted(u["row"] for u in share)
    # time this process spends on something else first goes against its share
    theirs, mine = _prewarm.split(units, head_seconds=6.0)
    assert sum(u["seconds"] for u in theirs) - sum(u["seconds"] for u in mine) == pytest.approx(6.0, abs=1.0)


def test_a_stale_unit_is_skipped_not_an_error():
    stale = [_unit(0, 1.0, "gone"), dict(_unit(1, 1.0), module="raylab.render", qualname="render"),
             dict(_unit(2, 1.0), args=["not base64 of a pickle"])]
    assert _prewarm.compile_units(stale) == 0


def test_the_helper_is_off_in_the_test_suite():
    # the suite's workers use both cores already (conftest.py)
    assert not _prewarm.enabled()
    assert _prewarm.start("pt-mis", builds_scene=True) is None


def test_the_plans_are_for_this_numba_and_name_real_kernels():
    import numba
    with open(_prewarm.PLANS_FILE) as fh:
        data = json.load(fh)
    assert data["numba"] == numba.__version__, "re-record: python benchmarks/bench_compile.py --write-plans"
    plans = _prewarm.load_plans()
    assert "pt-mis" in plans
    for name, plan in plans.items():
        assert _prewarm._dispatcher(plan["top"]).py_func is not None, name
        assert [u["row"] for u in plan["units"]] == list(range(len(plan["units"])))
        for u in plan["units"]:
            assert hasattr(_prewarm._dispatcher(u), "compile"), (name, u["qualname"])


def test_the_path_tracer_variants_use_pt_mis_plan():
    plans = _prewarm.load_plans()
    for name in ("pt-nee", "pt-cosine", "pt-uniform"):
        assert _prewarm._plan_of_same_kernel(plans, name) == "pt-mis", name
    assert _prewarm._plan_of_same_kernel(plans, "normals") is None      # another pass kernel


CHILD = textwrap.dedent(r"""
    import pickle, sys
    from numba.core import event
    rec = event.install_recorder("numba:compile"); buf = rec.__enter__()
    from raylab import _prewarm
    from raylab.render import render
    helper_rc = []
    finish = _prewarm.Prewarm.finish
    def finish_and_note(self, arrays):
        t = finish(self, arrays)
        helper_rc.append(self.proc.returncode)
        return t
    _prewarm.Prewarm.finish = finish_and_note
    # pt-nee: it runs pt-mis's pass kernel and so uses pt-mis's plan
    r = render("cornell", integrator="pt-nee", spp=2, width=24, height=24, seed=3, progress=False)
    rec.__exit__(None, None, None)
    stack, events = [], []
    for ts, ev in buf.buffer:
        f = ev.data["dispatcher"].py_func
        name = f.__module__ + "." + f.__qualname__
        if ev.is_start:
            stack.append((ts, name))
            continue
        start, _ = stack.pop()
        # (name, seconds, the outermost compile it happened in, or None for an outermost one)
        events.append((name, ts - start, stack[0][1] if stack else None))
    pickle.dump({"image": r.image, "events": events, "helper_rc": helper_rc}, sys.stdout.buffer)
""")


@pytest.mark.slow
def test_a_cold_start_with_the_helper_compiles_the_plan_ahead_and_renders_the_same_image(tmp_path):
    """A cold render in a fresh process with the helper on (pt-nee, through pt-mis's plan): the
    helper exits cleanly, the plan's units are compiled ahead
    (by the helper or by this process before the render's own compile), so the render's compile
    types only the plan's chain — a unit compiled again inside it means the plan no longer
    matches the code. The image equals the one this process renders without the helper."""
    from raylab.render import render
    env = dict(os.environ, RAYLAB_CACHE_DIR=str(tmp_path / "cache"), RAYLAB_COMPILE_HELPER="1")
    proc = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, timeout=900)
    assert proc.returncode == 0, proc.stderr.decode()[-3000:]
    out = pickle.loads(proc.stdout)
    assert out["helper_rc"] == [0], f"the helper did not run or failed: exit codes {out['helper_rc']}"
    plan = _prewarm.load_plans()["pt-mis"]
    chain = set(plan["chain"])
    units = {u["module"] + "." + u["qualname"] for u in plan["units"]}
    top = plan["chain"][0]
    assert any(name == top and root is None for name, _, root in out["events"]), "the render compiled no top kernel"
    inside = [(name, s) for name, s, root in out["events"]
              if root == top and name.startswith("raylab.") and name not in chain]
    again = sorted({name for name, _ in inside if name in units})
    assert not again, f"compiled again inside the render (re-record the plans): {again}"
    late = sum(s for _, s in inside)
    assert late < 1.0, f"{late:.1f} s of raylab kernels outside the plan compiled inside the render: {inside}"
    expected = render("cornell", integrator="pt-nee", spp=2, width=24, height=24, seed=3, progress=False).image
    np.testing.assert_array_equal(out["image"], expected)
