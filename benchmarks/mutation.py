"""Mutation check: do the tests catch the bugs they exist for?

Each mutant is one realistic bug (a swapped barycentric, a missing 1/π, an MIS weight on a delta
light's shadow ray, ...) applied to a copy of the package. The relevant test files run against
the copy, one mutant after the other, each in a fresh Numba cache (a mutant recompiles every
kernel its tests touch, 1–2 minutes), and the script writes a table of which tests killed which
mutant and how long that took:

    python benchmarks/mutation.py                      # every mutant -> benchmarks/mutation.{md,csv}
    python benchmarks/mutation.py --only mis-delta rr-no-1/q
    python benchmarks/mutation.py --list

A mutant is *killed* when at least one of its tests fails (pytest exit code 1); the run stops at
the first failure (``-x``), so the table names the first test that caught it, not every one. A
mutant whose edit no longer applies (the source changed) is reported as ``stale`` and fails the
script, so the list keeps up with the code. ``survived`` means every listed test passed on the
bug: a hole in the suite that needs a test. Results are merged into the existing CSV by mutant id,
so a partial run (``--only``) updates just its rows.

Environment of each run: ``PYTHONPATH`` = the copy, ``NUMBA_CACHE_DIR`` = a cache folder of its
own (removed afterwards), ``RAYLAB_SHARED`` = the shared scenes and references.
"""
import argparse
import csv
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET

ROOT = pathlib.Path(__file__).resolve().parents[1]
SHARED = pathlib.Path(os.environ.get("RAYLAB_SHARED", ROOT.parent / "shared"))
OUT_CSV = ROOT / "benchmarks" / "mutation.csv"
OUT_MD = ROOT / "benchmarks" / "mutation.md"

# (id, what the bug is, file, exact text, replacement, test paths/node ids)
MUTANTS = [
    ("uv-swap", "b1 and b2 exchanged in the shading-normal interpolation", "raylab/geometry/primitives.py",
     "sx = b0 * vn[i, 0, 0] + b1 * vn[i, 1, 0] + b2 * vn[i, 2, 0]\n"
     "        sy = b0 * vn[i, 0, 1] + b1 * vn[i, 1, 1] + b2 * vn[i, 2, 1]\n"
     "        sz = b0 * vn[i, 0, 2] + b1 * vn[i, 1, 2] + b2 * vn[i, 2, 2]",
     "sx = b0 * vn[i, 0, 0] + b2 * vn[i, 1, 0] + b1 * vn[i, 2, 0]\n"
     "        sy = b0 * vn[i, 0, 1] + b2 * vn[i, 1, 1] + b1 * vn[i, 2, 1]\n"
     "        sz = b0 * vn[i, 0, 2] + b2 * vn[i, 1, 2] + b1 * vn[i, 2, 2]",
     ["tests/geometry/test_primitives.py"]),
    ("uv-texcoord-swap", "b1 and b2 exchanged in the uv interpolation", "raylab/geometry/primitives.py",
     "uv = (b0 * tuv[i, 0, 0] + b1 * tuv[i, 1, 0] + b2 * tuv[i, 2, 0],\n"
     "              b0 * tuv[i, 0, 1] + b1 * tuv[i, 1, 1] + b2 * tuv[i, 2, 1])",
     "uv = (b0 * tuv[i, 0, 0] + b2 * tuv[i, 1, 0] + b1 * tuv[i, 2, 0],\n"
     "              b0 * tuv[i, 0, 1] + b2 * tuv[i, 1, 1] + b1 * tuv[i, 2, 1])",
     ["tests/geometry/test_primitives.py"]),
    ("mis-delta", "MIS weight applied to shadow rays towards delta lights", "raylab/integrators/_pathcommon.py",
     "if do_mis and not l_delta:", "if do_mis:",
     ["tests/integrators/test_delta_lights.py"]),
    ("balance-in-pt", "balance heuristic instead of the power heuristic in the path tracer",
     "raylab/integrators/_pathcommon.py",
     "from raylab.sampling.mis import power_heuristic",
     "from raylab.sampling.mis import balance_heuristic as power_heuristic",
     ["tests/integrators/test_mis_weights.py"]),
    ("balance-fn", "power_heuristic computes the balance heuristic", "raylab/sampling/mis.py",
     "        r = g / f\n        return 1.0 / (1.0 + r * r)\n    r = f / g\n    return r * r / (1.0 + r * r)",
     "        r = g / f\n        return 1.0 / (1.0 + r)\n    r = f / g\n    return r / (1.0 + r)",
     ["tests/sampling/test_mis.py"]),
    ("lambert-no-inv-pi", "1/π dropped from the Lambertian BSDF", "raylab/materials/bsdf.py",
     "        c = wi_l[2] * _INV_PI\n        f = (p[0] * c, p[1] * c, p[2] * c)",
     "        c = wi_l[2]\n        f = (p[0] * c, p[1] * c, p[2] * c)",
     ["tests/integrators/test_furnace.py::test_closed_sphere_furnace[-1-pt-uniform]",
      "tests/integrators/test_furnace.py::test_closed_sphere_furnace"]),
    ("area-jacobian-no-cos", "cosine at the light missing from the area-to-solid-angle Jacobian",
     "raylab/lights/sample.py",
     "return True, e, wi, dist, _rgb(scene, e, 0), pmf * d2 / (area * cos_l), False\n\n    if typ == EM_AREA_SPHERE",
     "return True, e, wi, dist, _rgb(scene, e, 0), pmf * d2 / area, False\n\n    if typ == EM_AREA_SPHERE",
     ["tests/lights/test_lights.py::test_rectangle_light_irradiance"]),
    ("light-pmf-dropped", "light-selection pmf left out of a sphere light's pdf", "raylab/lights/sample.py",
     "        area = 4.0 * math.pi * r * r\n        return True, e, wi, dist, _rgb(scene, e, 0), pmf * d2 / (area * cos_l), False",
     "        area = 4.0 * math.pi * r * r\n        return True, e, wi, dist, _rgb(scene, e, 0), d2 / (area * cos_l), False",
     ["tests/lights/test_lights.py::test_sphere_light_irradiance",
      "tests/lights/test_lights.py::test_light_directions_match_light_pdf_w",
      "tests/lights/test_lights.py::test_sampled_pdf_is_light_pdf_w"]),
    ("rr-no-1/q", "Russian roulette without its 1/q", "raylab/integrators/_pathcommon.py",
     "            beta = mul(beta, 1.0 / q)\n        dim += DIMS_PER_BOUNCE",
     "            beta = mul(beta, 1.0)\n        dim += DIMS_PER_BOUNCE",
     ["tests/integrators/test_furnace.py::test_closed_cube_furnace_with_roulette_from_depth_1[pt-cosine]",
      "tests/integrators/test_furnace.py::test_closed_cube_furnace_with_roulette_from_depth_1"]),
    ("reused-stratum", "the last sample of a stratified pixel reuses the stratum before it",
     "raylab/sampling/sampler.py",
     "        s = permute_index(index - rnd * n, n, _strata_key(smp.seed, stream, rnd, dim))\n"
     "        return min((s +",
     "        s = permute_index(min(index - rnd * n, n - 2), n, _strata_key(smp.seed, stream, rnd, dim))\n"
     "        return min((s +",
     ["tests/sampling/test_qmc.py"]),
    ("camera-reused-dim", "the pixel jitter uses one dimension for both x and y", "raylab/integrators/common.py",
     "    u, v = sample_2d(smp, pixel, index, 0)\n    return generate_ray(cam, x + u, y + v)",
     "    u, v = sample_2d(smp, pixel, index, 0)\n    return generate_ray(cam, x + u, y + u)",
     ["tests/camera/test_camera.py", "tests/integrators/test_delta_lights.py"]),
    ("se-halved", "standard error halved", "raylab/film.py",
     "    stderr = np.sqrt(var)\n", "    stderr = 0.5 * np.sqrt(var)\n",
     ["tests/integrators/test_furnace.py::test_closed_sphere_furnace"]),
    ("se-doubled", "standard error doubled", "raylab/film.py",
     "    stderr = np.sqrt(var)\n", "    stderr = 2.0 * np.sqrt(var)\n",
     ["tests/integrators/test_furnace.py::test_closed_sphere_furnace[-1-pt-mis]",
      "tests/integrators/test_furnace.py::test_closed_sphere_furnace"]),
    ("fresnel-tir", "total internal reflection returns F = 0 (wrong Fresnel branch)", "raylab/materials/fresnel.py",
     "    if sin2_t >= 1.0:\n        return 1.0, 0.0", "    if sin2_t >= 1.0:\n        return 0.0, 0.0",
     ["tests/materials/test_bsdf_basics.py"]),
    ("bvh-leaf-off-by-one", "BVH traversal skips the last primitive of every leaf", "raylab/accel/wide.py",
     "    last = first + uint64(count if count > 0 else -count)",
     "    last = first + uint64((count if count > 0 else -count) - 1)",
     ["tests/accel/test_bvh.py"]),
    ("ppm-radius", "PPM shrinks r instead of r² by (N + αM)/(N + M)", "raylab/integrators/ppm.py",
     "                r2[p] *= shrink\n", "                r2[p] *= math.sqrt(shrink)\n",
     ["tests/integrators/test_photons.py::test_ppm_radius_update_closed_form"]),
    ("mh-swapped", "MLT acceptance with the current and proposed states swapped", "raylab/integrators/_mltcommon.py",
     "a = acceptance(fx[c], fy, 1.0, 1.0)", "a = acceptance(fy, fx[c], 1.0, 1.0)",
     ["tests/integrators/test_mlt.py::test04_white_furnace_sphere"]),
    ("mh-t-ratio", "Metropolis-Hastings acceptance with the proposal densities inverted",
     "raylab/estimators/metropolis.py",
     "    num = f_y * t_x_given_y\n    den = f_x * t_y_given_x",
     "    num = f_y * t_y_given_x\n    den = f_x * t_x_given_y",
     ["tests/estimators/test_metropolis.py"]),
    ("cosine-pdf", "cosine-hemisphere pdf cos/(2π) instead of cos/π", "raylab/sampling/warp.py",
     "    return max(cos_theta, 0.0) * _INV_PI\n", "    return max(cos_theta, 0.0) * 0.5 * _INV_PI\n",
     ["tests/sampling/test_warp.py"]),
    ("point-light-1/d", "point light falls off as 1/d instead of 1/d²", "raylab/lights/sample.py",
     "        k = 1.0 / d2\n        if typ == EM_SPOT:", "        k = 1.0 / dist\n        if typ == EM_SPOT:",
     ["tests/lights/test_lights.py::test_delta_lights_closed_forms", "tests/integrators/test_delta_lights.py"]),
    ("spot-falloff", "spot falloff measured from the beam width's far side", "raylab/lights/sample.py",
     "    return (cutoff - theta) / (cutoff - beam)", "    return (theta - beam) / (cutoff - beam)",
     ["tests/lights/test_lights.py::test_delta_lights_closed_forms", "tests/integrators/test_delta_lights.py"]),
    ("photon-r-not-r2", "photon density estimate divides by πr instead of πr²", "raylab/photons/gather.py",
     "    norm = pm.inv_n / (math.pi * r2)\n    if filt == FILTER_CONE:",
     "    norm = pm.inv_n / (math.pi * rad)\n    if filt == FILTER_CONE:",
     ["tests/integrators/test_photons.py::test_white_furnace_photon_map_returns_the_analytic_radiance"]),
    ("ward-no-sqrt", "Ward's irradiance-cache weight without the square root of 1 − n·nᵢ",
     "raylab/irradiance/cache.py",
     "math.sqrt(max(0.0, 1.0 - c))", "max(0.0, 1.0 - c)",
     ["tests/irradiance/test_cache.py"]),
    ("lambert-no-inv-pi-uniform", "1/π dropped from Lambert, seen by pt-uniform alone (it diverges: 1e22 ± 1e9)",
     "raylab/materials/bsdf.py",
     "        c = wi_l[2] * _INV_PI\n        f = (p[0] * c, p[1] * c, p[2] * c)",
     "        c = wi_l[2]\n        f = (p[0] * c, p[1] * c, p[2] * c)",
     ["tests/integrators/test_furnace.py::test_closed_sphere_furnace[-1-pt-uniform]"]),
    # the same bugs once more, each against one of the other tests written for it (the runs above
    # stop at the first failing test, so they name one killer only)
    ("uv-swap@icosphere", "b1 and b2 exchanged in the shading-normal interpolation (icosphere tests)",
     "raylab/geometry/primitives.py",
     "sx = b0 * vn[i, 0, 0] + b1 * vn[i, 1, 0] + b2 * vn[i, 2, 0]\n"
     "        sy = b0 * vn[i, 0, 1] + b1 * vn[i, 1, 1] + b2 * vn[i, 2, 1]\n"
     "        sz = b0 * vn[i, 0, 2] + b1 * vn[i, 1, 2] + b2 * vn[i, 2, 2]",
     "sx = b0 * vn[i, 0, 0] + b2 * vn[i, 1, 0] + b1 * vn[i, 2, 0]\n"
     "        sy = b0 * vn[i, 0, 1] + b2 * vn[i, 1, 1] + b1 * vn[i, 2, 1]\n"
     "        sz = b0 * vn[i, 0, 2] + b2 * vn[i, 1, 2] + b1 * vn[i, 2, 2]",
     ["tests/geometry/test_primitives.py::test_tessellated_sphere_vertex_normals_are_the_sphere_normals"]),
    ("uv-swap@render", "b1 and b2 exchanged in the shading-normal interpolation (icosphere render)",
     "raylab/geometry/primitives.py",
     "sx = b0 * vn[i, 0, 0] + b1 * vn[i, 1, 0] + b2 * vn[i, 2, 0]\n"
     "        sy = b0 * vn[i, 0, 1] + b1 * vn[i, 1, 1] + b2 * vn[i, 2, 1]\n"
     "        sz = b0 * vn[i, 0, 2] + b1 * vn[i, 1, 2] + b2 * vn[i, 2, 2]",
     "sx = b0 * vn[i, 0, 0] + b2 * vn[i, 1, 0] + b1 * vn[i, 2, 0]\n"
     "        sy = b0 * vn[i, 0, 1] + b2 * vn[i, 1, 1] + b1 * vn[i, 2, 1]\n"
     "        sz = b0 * vn[i, 0, 2] + b2 * vn[i, 1, 2] + b1 * vn[i, 2, 2]",
     ["tests/integrators/test_delta_lights.py::"
      "test_tessellated_sphere_with_vertex_normals_renders_like_the_analytic_sphere"]),
    ("mis-delta@cornell", "MIS weight on shadow rays towards delta lights (point-lit Cornell box vs lt)",
     "raylab/integrators/_pathcommon.py", "if do_mis and not l_delta:", "if do_mis:",
     ["tests/integrators/test_delta_lights.py::test_point_lit_cornell_box_pt_mis_agrees_with_light_tracing"]),
    ("balance-in-pt@spy", "balance heuristic in the path tracer (the white-box spy test)",
     "raylab/integrators/_pathcommon.py",
     "from raylab.sampling.mis import power_heuristic",
     "from raylab.sampling.mis import balance_heuristic as power_heuristic",
     ["tests/integrators/test_mis_weights.py::test_pt_mis_weights_are_the_power_heuristic"]),
    ("ggx-no-pi", "GGX normal distribution without its 1/π", "raylab/materials/microfacet.py",
     "1.0 / (math.pi * au * av", "1.0 / (au * av",
     ["tests/materials/test_bsdf_energy.py"]),
    ("channel-se-independent", "an image mean's se sums a pixel's channels as independent errors",
     "raylab/testing/stats.py",
     "se_px = se.reshape(-1, img.shape[-1]).mean(axis=1)",
     "se_px = se.reshape(-1)",
     ["tests/testing/test_chi2_harness.py"]),
]


def _apply(tree, path, old, new):
    f = tree / path
    text = f.read_text()
    n = text.count(old)
    if n != 1:
        return False
    f.write_text(text.replace(old, new))
    return True


def _failed_tests(junit):
    try:
        root = ET.parse(junit).getroot()
    except (OSError, ET.ParseError):
        return []
    out = []
    for case in root.iter("testcase"):
        if case.find("failure") is not None or case.find("error") is not None:
            out.append(f"{case.get('classname', '').replace('.', '/')}.py::{case.get('name')}")
    return out


def _ran_tests(junit):
    """Test cases that ran (not skipped): a mutant whose tests all skip has not been tested."""
    try:
        root = ET.parse(junit).getroot()
    except (OSError, ET.ParseError):
        return 0
    return sum(case.find("skipped") is None for case in root.iter("testcase"))


def run_mutant(mid, what, path, old, new, tests, timeout):
    with tempfile.TemporaryDirectory(prefix=f"raylab-mut-{mid.replace('/', '_')}-") as tmp:
        tmp = pathlib.Path(tmp)
        tree = tmp / "tree"
        tree.mkdir()
        shutil.copytree(ROOT / "raylab", tree / "raylab", ignore=shutil.ignore_patterns("__pycache__"))
        shutil.copytree(ROOT / "tests", tree / "tests", ignore=shutil.ignore_patterns("__pycache__"))
        shutil.copy(ROOT / "pyproject.toml", tree / "pyproject.toml")
        if not _apply(tree, path, old, new):
            return {"mutant": mid, "bug": what, "file": path, "status": "stale", "killed_by": "",
                    "seconds": 0.0, "tests": " ".join(tests)}
        env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_CACHE_DIR=str(tmp / "numba"),
                   RAYLAB_SHARED=str(SHARED), PYTHONDONTWRITEBYTECODE="1")
        env.pop("RAYLAB_CACHE_DIR", None)
        junit = tmp / "junit.xml"
        cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-o", "addopts=",
               f"--junitxml={junit}", *tests]
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True, timeout=timeout)
            rc = proc.returncode
        except subprocess.TimeoutExpired:
            rc = -1
        dt = time.perf_counter() - t0
        failed = _failed_tests(junit)
        status = {0: "survived", 1: "killed", -1: "timeout"}.get(rc, f"error (rc {rc})")
        if rc == 0 and _ran_tests(junit) == 0:
            status = "not tested (every test skipped)"
        return {"mutant": mid, "bug": what, "file": path, "status": status, "killed_by": " ".join(failed),
                "seconds": round(dt, 1), "tests": " ".join(tests)}


FIELDS = ["mutant", "bug", "file", "status", "killed_by", "seconds", "tests"]


def _load():
    if not OUT_CSV.exists():
        return {}
    with OUT_CSV.open(newline="") as f:
        return {r["mutant"]: r for r in csv.DictReader(f)}


def _write(rows):
    order = [m[0] for m in MUTANTS]
    rows = [rows[k] for k in order if k in rows]
    with OUT_CSV.open("w", newline="") as f:
        w = csv.DictWriter(f, FIELDS)
        w.writeheader()
        w.writerows(rows)
    killed = sum(r["status"] == "killed" for r in rows)
    lines = ["# Mutation check", "",
             f"{len(rows)} of {len(MUTANTS)} mutants run, {killed} killed "
             f"(`python benchmarks/mutation.py`; each mutant in a fresh Numba cache, tests stop at the first failure).",
             "", "| mutant | bug | killed by | status | s |", "|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| `{r['mutant']}` | {r['bug']} | {('`' + r['killed_by'] + '`') if r['killed_by'] else '—'} "
                     f"| {r['status']} | {r['seconds']} |")
    missing = [m[0] for m in MUTANTS if m[0] not in {r['mutant'] for r in rows}]
    if missing:
        lines += ["", "Not run yet: " + ", ".join(f"`{m}`" for m in missing) + "."]
    OUT_MD.write_text("\n".join(lines) + "\n")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--only", nargs="*", help="mutant ids to run (default: all)")
    ap.add_argument("--skip-done", action="store_true", help="skip mutants already in the CSV")
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per mutant")
    a = ap.parse_args(argv)
    if a.list:
        for m in MUTANTS:
            print(f"{m[0]:22s} {m[1]}  [{' '.join(m[5])}]")
        return 0
    rows = _load()
    todo = [m for m in MUTANTS if not a.only or m[0] in a.only]
    if a.skip_done:
        todo = [m for m in todo if m[0] not in rows or rows[m[0]]["status"] in ("stale",)]
    bad = 0
    for m in todo:
        r = run_mutant(*m, timeout=a.timeout)
        rows[m[0]] = r
        _write(rows)
        print(f"{r['mutant']:22s} {r['status']:10s} {r['seconds']:7.1f} s  {r['killed_by']}", flush=True)
        bad += r["status"] in ("survived", "stale")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
