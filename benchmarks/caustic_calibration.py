"""Calibration of ``tests/integrators/test_caustics_lost.py::test_pt_mis_caustic_matches_mitsuba``.

Reruns the test's z-score (pt-mis's mean over the caustic region against Mitsuba's reference)
over many seeds and reports its spread. A calibrated z has standard deviation ≈ 1 (t(15): 1.07).
The old statistic (the region's own per-pixel standard errors at 256 spp) had 2.26 over 30
seeds, so its "|z| < 6" bound was about 2.7 σ; most of that (√3) was the three channels of a
pixel counted as independent errors, and with them counted once (``image_mean_and_se``) it is
1.31 (``z_old_*``). The test's batch means stay, because they need no assumption on the tails.

    python benchmarks/caustic_calibration.py --seeds 30      # writes benchmarks/caustic_calibration.json
"""
import argparse
import importlib.util
import json
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"


def _test_module():
    spec = importlib.util.spec_from_file_location("test_caustics_lost",
                                                  ROOT / "tests" / "integrators" / "test_caustics_lost.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--first-seed", type=int, default=500)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "caustic_calibration.json"))
    a = ap.parse_args(argv)
    from raylab.render import render
    from raylab.scene import load
    tc = _test_module()
    fr = load("caustic", width=tc.RES, height=tc.RES)
    mask = tc.caustic_mask(fr.camera)
    ref = tc.reference_region(SHARED)
    t0 = time.perf_counter()
    z_new, z_old, ratio, batch_se = [], [], [], []
    for seed in range(a.first_seed, a.first_seed + a.seeds):
        runs = tc.pt_mis_runs(fr, seed)
        z_new.append(tc.caustic_z(runs, mask, ref))
        r = render(fr, integrator="pt-mis", spp=256, seed=seed, progress=False)
        m, s = tc.region_mean(r, mask)
        z_old.append((m - ref[0]) / np.hypot(s, ref[1]))
        b = tc.batch_region_means(runs, mask)
        ratio.append(b.mean() / ref[0])
        batch_se.append(b.std(ddof=1) / np.sqrt(b.size) / ref[0])
    z_new, z_old = np.array(z_new), np.array(z_old)
    out = {"seeds": a.seeds, "z_test_std": float(z_new.std(ddof=1)), "z_test_mean": float(z_new.mean()),
           "z_test_max_abs": float(np.abs(z_new).max()), "threshold": tc.Z_MAX,
           "z_old_std": float(z_old.std(ddof=1)), "z_old_max_abs": float(np.abs(z_old).max()),
           "mean_ratio_to_reference": float(np.mean(ratio)),
           "batch_se_over_reference": float(np.mean(batch_se)), "batches": tc.BATCHES, "batch_spp": tc.BATCH_SPP, "seconds": round(time.perf_counter() - t0, 1)}
    pathlib.Path(a.out).write_text(json.dumps(out, indent=1) + "\n")
    for k, v in out.items():
        print(f"{k:24s} {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
