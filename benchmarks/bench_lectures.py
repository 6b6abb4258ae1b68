"""How long each lecture script makes its user wait for the first render, cold and cached.

Usage::

    python benchmarks/bench_lectures.py                              # every lectures/NN_*.py
    python benchmarks/bench_lectures.py --lectures 03,08
    python benchmarks/bench_lectures.py --markdown figures/lecture_first_render.md --timeout 600

Each lecture runs twice in a fresh Python process: first with an empty kernel cache
(``RAYLAB_CACHE_DIR`` a new temporary folder: every kernel is compiled), then with the same
folder again (cached: the kernels load from disk). The child patches ``raylab.render.render``
before the script runs (every lecture, and every raylab helper module, imports ``render``
inside its functions, so they all get the wrapper) and ends the process as soon as the first
call returns; the time is counted from the child's first line, so it covers importing raylab,
building the scene, whatever the script does before its first render, and the render itself.
The render's own ``compile_time`` (its one-sample first pass) is given in parentheses.

Lectures that import ``render`` themselves run with their defaults (the hook stops them after
the first render, so the full-size defaults cost nothing more). The others (their kernels are
not the renderer's) run with ``--fast``; if the hook never fires, the whole script is timed
and the row says so. Every child writes its figures to a temporary ``--out`` folder and runs
in a temporary working directory, so nothing lands in the repository. Children run one after
another, never two at once; one that fails or passes ``--timeout`` is reported in the table
with the last line of its stderr.

raylab keys its kernel cache on a hash of its whole source tree (``raylab/_jit.py``), so an edit
of any ``raylab/*.py`` between the two runs makes the second one cold again; the child reports
the cache folder it used and such a row is marked "source changed between the runs".
"""
import argparse
import datetime
import json
import os
import pathlib
import platform
import re
import signal
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
LECTURES = ROOT / "lectures"

CHILD = r"""
import time
t0 = time.perf_counter()
import functools, json, os, runpy, sys
import raylab.render as R
from raylab._jit import CACHE_DIR

_render = R.render

@functools.wraps(_render)
def render(*args, **kwargs):
    r = _render(*args, **kwargs)
    ct = getattr(r, "compile_time", None)
    print(json.dumps({"first_render": time.perf_counter() - t0, "whole_script": None,
                      "compile": None if ct is None else float(ct), "cache_dir": CACHE_DIR}))
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)

R.render = render
path = sys.argv[1]
sys.argv = [path] + sys.argv[2:]
try:
    runpy.run_path(path, run_name="__main__")
except SystemExit as e:
    if e.code not in (None, 0):
        raise
print(json.dumps({"first_render": None, "whole_script": time.perf_counter() - t0, "compile": None,
                  "cache_dir": CACHE_DIR}))
"""

CALLS_RENDER = re.compile(r"^\s*(from raylab\.render import [^\n]*\brender\b|import raylab\.render\b)", re.M)


def lecture_scripts(selection=None):
    """``lectures/NN_*.py`` in order; ``selection`` is a list of numbers ("3", "03")."""
    scripts = sorted(LECTURES.glob("[0-9][0-9]_*.py"))
    if not selection:
        return scripts
    wanted = [s.strip().zfill(2) for s in selection if s.strip()]
    picked = [p for p in scripts if p.name[:2] in wanted]
    missing = sorted(set(wanted) - {p.name[:2] for p in picked})
    if missing:
        raise SystemExit(f"bench_lectures: no lecture script numbered {', '.join(missing)} in {LECTURES}")
    return picked


def calls_render(script):
    """Whether the script imports raylab's ``render`` itself."""
    return bool(CALLS_RENDER.search(script.read_text()))


def _last_line(text):
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    return lines[-1] if lines else "(no stderr)"


def run_child(script, extra_args, cache, timeout):
    """One lecture in a fresh process with kernel cache ``cache``: its JSON record, or
    ``{"error": ...}``. Output goes to temporary files, not pipes, so a grandchild left behind
    by ``os._exit`` cannot hold the benchmark; the child's whole process group is killed after."""
    with tempfile.TemporaryDirectory(prefix="raylab-lecture-run-") as work:
        work = pathlib.Path(work)
        args = ["--out", str(work / "figures")] + list(extra_args)
        env = dict(os.environ, RAYLAB_CACHE_DIR=cache, NUMBA_CACHE_DIR=cache, MPLBACKEND="Agg",
                   PYTHONPATH=os.pathsep.join([str(ROOT)] + [p for p in [os.environ.get("PYTHONPATH")] if p]))
        with open(work / "stdout.txt", "w+") as out, open(work / "stderr.txt", "w+") as err:
            t0 = time.perf_counter()
            proc = subprocess.Popen([sys.executable, "-c", CHILD, str(script)] + args, cwd=work, env=env,
                                    stdout=out, stderr=err, stdin=subprocess.DEVNULL, start_new_session=True)
            timed_out = False
            try:
                proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                timed_out = True
            wall = time.perf_counter() - t0
            try:
                os.killpg(proc.pid, signal.SIGKILL)    # the child on timeout, else what it left behind
            except (ProcessLookupError, PermissionError):
                pass
            proc.wait()
            out.seek(0)
            err.seek(0)
            stdout, stderr = out.read(), err.read()
    if timed_out:
        return {"error": f"timed out after {timeout:g} s: {_last_line(stderr)}", "process_wall": wall}
    if proc.returncode != 0:
        return {"error": f"exit {proc.returncode}: {_last_line(stderr)}", "process_wall": wall}
    lines = stdout.strip().splitlines()
    try:
        rec = json.loads(lines[-1])
    except (IndexError, ValueError):
        return {"error": f"no JSON line on stdout: {_last_line(stderr)}", "process_wall": wall}
    rec["process_wall"] = wall
    return rec


def bench_lecture(script, timeout):
    """Cold, then cached, run of one lecture; the row's fields."""
    direct = calls_render(script)
    extra = [] if direct else ["--fast"]
    runs = {}
    with tempfile.TemporaryDirectory(prefix="raylab-lecture-cache-") as cache:
        for label in ("cold", "cached"):
            runs[label] = run_child(script, extra, cache, timeout)
            print(f"  {script.name} {label}: {_cell(runs[label])}", file=sys.stderr, flush=True)
    keys = {r.get("cache_dir") for r in runs.values() if "error" not in r}
    if len(keys) > 1:                                   # raylab keys its cache on a hash of its source
        runs["cached"]["note"] = "raylab's source changed between the runs: not a cached run"
    fired = [r.get("first_render") is not None for r in runs.values() if "error" not in r]
    flag = " --fast" if extra else ""
    if not fired:
        mode = "first render" if direct else f"{flag.strip()} (both runs failed)"
    elif not any(fired):
        mode = f"whole script{flag} (no render() call)"
    elif direct:
        mode = "first render"
    else:
        mode = f"first render{flag} (through a raylab helper)"
    return {"script": script.name, "mode": mode, "args": extra, **runs}


def _cell(rec):
    if "error" in rec:
        return "failed: " + rec["error"].replace("|", "\\|")
    if rec.get("first_render") is not None:
        s = f"{rec['first_render']:.1f}"
        if rec.get("compile") is not None:
            s += f" ({rec['compile']:.2f} compile)"
    else:
        s = f"{rec['whole_script']:.1f}"
    if rec.get("note"):
        s += f" ⚠ {rec['note']}"
    return s


def machine_line():
    """CPU model, cores, numba version, date."""
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.lower().startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        from importlib.metadata import version
        numba_version = version("numba")
    except Exception:                                   # noqa: BLE001 - a footer, not a failure
        numba_version = "unknown"
    cores = os.cpu_count()
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = cores
    core_text = f"{cores} cores" + (f" ({usable} usable)" if usable != cores else "")
    return (f"{model}, {core_text}, numba {numba_version}, Python {platform.python_version()}, "
            f"{datetime.date.today().isoformat()}")


def report(rows):
    lines = ["# Lecture scripts: wait for the first render, cold vs cached kernel cache", "",
             "Seconds from the child's first line to the return of its first `render()` call "
             "(in parentheses: that render's `compile_time`, the one-sample first pass), in a fresh "
             "process with an empty `RAYLAB_CACHE_DIR` (cold), then with the same folder (cached).", "",
             "| script | what was timed | cold [s] | cached [s] |", "|---|---|---:|---:|"]
    for r in rows:
        lines.append(f"| `{r['script']}` | {r['mode']} | {_cell(r['cold'])} | {_cell(r['cached'])} |")
    lines += ["", f"Machine: {machine_line()}."]
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lectures", help="comma-separated lecture numbers, e.g. 03,08 (default all)")
    ap.add_argument("--markdown", help="also write the table to this file")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per child process (default 900)")
    args = ap.parse_args(argv)
    scripts = lecture_scripts(args.lectures.split(",") if args.lectures else None)
    rows = []
    for script in scripts:                              # one child at a time: timings must not overlap
        rows.append(bench_lecture(script, args.timeout))
    text = report(rows)
    print(text)
    if args.markdown:
        with open(args.markdown, "w") as fh:
            fh.write(text)
    return rows


if __name__ == "__main__":
    main()
