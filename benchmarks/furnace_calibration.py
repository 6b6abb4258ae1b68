"""False-failure rate of the furnace tests (``tests/integrators/test_furnace.py``), measured.

Reruns every render of the furnace tests with other seeds and evaluates the test's own
statistics (``furnace_statistics`` / ``furnace_failures``): how many renders fail, the spread of
the block z-scores pooled over all renders (a calibrated test has std ≈ 1 and normal tails) and
the largest |z| relative to the threshold. The tests' false-failure probability is designed to
be ~1e-6 per render, which 30–100 seeds cannot show directly; what they show is that the
z-scores are standard normal where it matters (std, |z| > 3 and > 4 fractions), so the
normal-theory threshold applies.

    python benchmarks/furnace_calibration.py --seeds 40     # prints a table, writes benchmarks/furnace_calibration.json
"""
import argparse
import importlib.util
import json
import pathlib
import sys
import time

import numpy as np
from scipy import stats

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _test_module():
    spec = importlib.util.spec_from_file_location("test_furnace", ROOT / "tests" / "integrators" / "test_furnace.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def cases(tf):
    """(name, frozen scene, render options, mask, expected, region) of every statistical furnace render."""
    from raylab.scene import load
    out = []
    for albedo in (1.0, 0.5):
        fr, on, _ = tf.white_furnace(albedo)
        for name in tf.PT:
            out.append((f"white a={albedo} {name}", fr, {}, on, albedo, None))
    fr = load("furnace", albedo=0.5, emission=0.5, width=48, height=48)
    full = np.ones((48, 48), bool)
    for depth in (1, 2, 3, -1):
        for name in tf.PT:
            out.append((f"sphere depth={depth} {name}", fr, {"max_depth": depth}, full,
                        tf._furnace_value(0.5, 0.5, depth), None))
    cube = tf._cube_furnace(0.7, 0.3, 48, 48)
    for name in tf.PT:
        out.append((f"cube rr=1 {name}", cube, {"rr_depth": 1}, full, 0.3 / 0.3, tf.CUBE_REGION))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=40)
    ap.add_argument("--first-seed", type=int, default=1000)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "furnace_calibration.json"))
    a = ap.parse_args(argv)
    from raylab.render import render
    tf = _test_module()
    cs = cases(tf)
    zs, fails, worst, n_renders, exact = [], [], 0.0, 0, 0
    t0 = time.perf_counter()
    for seed in range(a.first_seed, a.first_seed + a.seeds):
        for name, fr, opts, mask, expected, region in cs:
            res = render(fr, integrator=name.split()[-1], spp=64, seed=seed, progress=False, **opts)
            n_renders += 1
            if np.all(res.stderr[mask] <= 1e-12 * np.maximum(np.abs(res.image[mask]), 1.0)):
                exact += 1
                if not np.allclose(res.image[mask], expected, rtol=1e-9, atol=1e-12):
                    fails.append((seed, name, "zero-variance render not exact"))
                continue
            st = tf.furnace_statistics(res, mask, expected, region)
            st["expected"] = expected
            bad = tf.furnace_failures(st)
            if bad:
                fails.append((seed, name, "; ".join(bad)))
            if st["n_blocks"]:
                zs.append(st["z"])
                worst = max(worst, float(np.abs(st["z"]).max()) / tf.furnace_limits(st["n_blocks"])[0])
    z = np.concatenate(zs)
    res = {
        "seeds": a.seeds, "renders": n_renders, "zero_variance_renders": exact, "failed_renders": len(fails),
        "failures": fails[:20], "block_z_count": int(z.size), "z_mean": float(z.mean()), "z_std": float(z.std()),
        "frac_abs_z_gt_3": float(np.mean(np.abs(z) > 3)), "normal_gt_3": float(2 * stats.norm.sf(3)),
        "frac_abs_z_gt_4": float(np.mean(np.abs(z) > 4)), "normal_gt_4": float(2 * stats.norm.sf(4)),
        "max_abs_z": float(np.abs(z).max()), "max_abs_z_over_threshold": worst,
        "seconds": round(time.perf_counter() - t0, 1),
    }
    pathlib.Path(a.out).write_text(json.dumps(res, indent=1) + "\n")
    for k, v in res.items():
        print(f"{k:28s} {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
