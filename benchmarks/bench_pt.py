"""Path-tracer benchmark on cbox: samples/s, equal-time error, relMSE × seconds against Mitsuba 3.

Usage::

    python benchmarks/bench_pt.py                          # 256², every PT variant, 4/16/64 spp
    python benchmarks/bench_pt.py --samplers independent,sobol --integrators pt-mis
    python benchmarks/bench_pt.py --times 1,2,4,8          # equal-time budgets instead of spp
    python benchmarks/bench_pt.py --mitsuba                # + Mitsuba's path at the same spp (if installed)
    python benchmarks/bench_pt.py --specialise             # run-time strategy flag vs compiled-in
    python benchmarks/bench_pt.py --quick                  # 64², seconds (a smoke run)

What it measures (``shared/refs/README.md`` has Mitsuba's side)
---------------------------------------------------------------
* **samples/s** of each variant (render time only; compile/cache-load time is reported apart).
* **relMSE** against ``shared/refs/cbox_ref.npy`` and the figure of merit **relMSE × seconds**
  (constant for an unbiased method as the budget grows; lower is better). Mitsuba 3's ``path``
  on this 2-core machine: ≈ 8e-3 s (``scalar_rgb``, 1.67 M samples/s) and ≈ 2.1e-3 s
  (``llvm_ad_rgb``, 6.4 M samples/s); the issue's target for ``pt-mis`` is the first.
* **variance ratio**: relMSE divided by what an estimator with Mitsuba's per-sample variance
  reaches at the same spp (``metrics.expected_relmse``) — 1 means Mitsuba's noise per sample, < 1
  less (QMC), ≫ 1 a worse estimator (pt-uniform, pt-cosine find the small light rarely).
* the mean over pixels of (x − ref)² / (se_x² + se_ref²) (``chi2``; ≈ 1 when unbiased and the
  render's standard-error image is right; single pixels at low spp are heavy-tailed, so it runs
  somewhat above 1 for the implicit-only tracers).
* ``--specialise``: CPU time per sample of the shared pass with ``strategy`` as a run-time
  integer against ``path_pass_mis`` with the strategy compiled in. Measured (cbox 256², one
  thread): 3.006 vs 3.013 µs/sample — no difference, so one pass serves all four variants.

Writes ``figures/bench_pt_cbox.png`` (log-log relMSE against seconds, with Mitsuba's
relMSE·t = const lines) and, with ``--json``, every point.
"""
import argparse
import json
import math
import os
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
MITSUBA_SCALAR = 8e-3      # relMSE × s of Mitsuba 3 scalar_rgb on cbox (shared/refs/README.md)
MITSUBA_LLVM = 2.1e-3      # ... llvm_ad_rgb


MITSUBA_CHILD = r"""
import json, sys, time
import numpy as np
import mitsuba as mi
variant, path, out, spps, seeds = sys.argv[1], sys.argv[2], sys.argv[3], json.loads(sys.argv[4]), json.loads(sys.argv[5])
mi.set_variant(variant)
sc = mi.load_file(path)
mi.render(sc, spp=1, seed=0)                 # JIT / warm-up, not timed
res = []
for spp in spps:
    for seed in seeds:
        c0 = time.process_time(); t0 = time.perf_counter()
        img = np.array(mi.render(sc, spp=int(spp), seed=int(seed)))[..., :3].astype(np.float64)
        dt = time.perf_counter() - t0; cpu = time.process_time() - c0
        f = f"{out}_{spp}_{seed}.npy"
        np.save(f, img)
        res.append(dict(spp=spp, seed=seed, time=dt, cpu=cpu, file=f))
print(json.dumps(res))
"""


def mitsuba_peer(scene_path, size, spp_list, seeds, ref, variants=("scalar_rgb", "llvm_ad_rgb")):
    """Mitsuba 3's ``path`` on the same XML at the same spp, per variant (rows like ours), or [].

    Runs in a child process: Dr.Jit's LLVM and Numba's llvmlite crash when loaded together."""
    import subprocess
    import tempfile
    from raylab.bench import metrics
    import glob
    from raylab.bench.suite import LLVM_GLOBS
    env = dict(os.environ)
    if "DRJIT_LIBLLVM_PATH" not in env:     # llvm_ad_rgb needs LLVM 19 (apt-get install libllvm19)
        lib = next((p for g in LLVM_GLOBS for p in sorted(glob.glob(g))), None)
        if lib:
            env["DRJIT_LIBLLVM_PATH"] = lib
    rows = []
    with tempfile.TemporaryDirectory(prefix="raylab-mitsuba-") as tmp:
        for variant in variants:
            proc = subprocess.run([sys.executable, "-c", MITSUBA_CHILD, variant, str(scene_path), f"{tmp}/{variant}",
                                   json.dumps(list(spp_list)), json.dumps(list(seeds))],
                                  capture_output=True, text=True, env=env)
            if proc.returncode != 0:
                last = (proc.stderr.strip().splitlines() or ["?"])[-1]
                print(f"mitsuba {variant}: not available ({last[:120]})")
                continue
            for m in json.loads(proc.stdout.strip().splitlines()[-1]):
                img = np.load(m["file"])
                n = img.shape[0] * img.shape[1] * m["spp"]
                k = img.shape[1] // size
                if k > 1:
                    img = metrics.block_mean(img, k)
                e = metrics.relmse(img, ref.image)
                expect = metrics.expected_relmse(ref.image, ref.stderr, ref.spp, m["spp"] * k * k)
                rows.append(dict(integrator=f"mitsuba {variant}", sampler="independent", budget_kind="spp",
                                 budget=m["spp"], seed=m["seed"], spp=m["spp"], time=m["time"], cpu=m["cpu"],
                                 samples=n, samples_per_s=n / m["time"], cpu_us=m["cpu"] / n * 1e6, relmse=e,
                                 relmse_x_s=e * m["time"], relmse_x_cpu2=e * m["cpu"] / 2.0, expected_mitsuba=expect,
                                 variance_ratio=e / expect, chi2=math.nan, compile_time=math.nan))
    return rows


def specialise(size, spp, repeat=3):
    """CPU µs per sample of the run-time-flag pass vs the compiled-in pt-mis pass (one thread)."""
    import numba
    from raylab.integrators import _pathcommon as pc
    from raylab.integrators.common import scene_features
    from raylab.render import prepare_scene
    from raylab.sampling.sampler import make_sampler
    fr = prepare_scene("cornell", size, size, None, None)
    a, cam = fr.arrays, fr.camera
    n_pix = cam.width * cam.height
    params = pc.make_path_params(fr, dict(max_depth=None, rr_depth=None, features=scene_features(fr)), "mis")
    smp = make_sampler("independent", 0, spp)
    pix = np.arange(n_pix, dtype=np.int64)
    start = np.zeros(n_pix, np.int64)
    acc, sq, bad = np.zeros((n_pix, 3)), np.zeros((n_pix, 3)), np.zeros(n_pix, np.int64)
    prev = numba.get_num_threads()
    numba.set_num_threads(1)
    out = {}
    try:
        for name, fn in (("run-time flag (path_pass)", pc.path_pass), ("compiled in (path_pass_mis)", pc.path_pass_mis)):
            fn(a, cam, smp, params, pix[:4], start[:4], 1, acc, sq, bad)
            best = math.inf
            for _ in range(repeat):
                t = time.process_time()
                fn(a, cam, smp, params, pix, start, spp, acc, sq, bad)
                best = min(best, time.process_time() - t)
            out[name] = best / (n_pix * spp) * 1e6
    finally:
        numba.set_num_threads(prev)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description="Path-tracer benchmark on cbox against Mitsuba 3's figures")
    ap.add_argument("--integrators", default="pt-uniform,pt-cosine,pt-nee,pt-mis")
    ap.add_argument("--samplers", default="independent,sobol")
    ap.add_argument("--spp", default="4,16,64", help="comma-separated spp budgets")
    ap.add_argument("--times", default="", help="comma-separated time budgets in seconds (equal-time points)")
    ap.add_argument("--size", type=int, default=256, help="film size (256 = the reference's)")
    ap.add_argument("--seeds", default="0")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--mitsuba", action="store_true", help="also run Mitsuba 3's path (if installed)")
    ap.add_argument("--specialise", action="store_true", help="measure run-time vs compiled-in strategy")
    ap.add_argument("--quick", action="store_true", help="64², small budgets (seconds)")
    ap.add_argument("--out", default=str(ROOT / "figures"))
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)

    from raylab.bench import metrics
    from raylab.bench.references import find_shared_reference, shared_dir
    from raylab.render import render
    from raylab.scene import load

    size = 64 if args.quick else args.size
    spp = [int(s) for s in args.spp.split(",") if s] if not args.quick else [4, 16]
    times = [float(t) for t in args.times.split(",") if t]
    seeds = [int(s) for s in args.seeds.split(",")]
    integrators = [s for s in args.integrators.split(",") if s]
    samplers = [s for s in args.samplers.split(",") if s]
    scene = shared_dir() / "scenes" / "cbox.xml"
    ref = find_shared_reference(str(scene))
    if not scene.is_file() or ref is None:
        print(f"cbox.xml or its reference not found under {shared_dir()}: set RAYLAB_SHARED", file=sys.stderr)
        return 2
    ref = ref.at_resolution(size, size)
    frozen = load(str(scene))
    budgets = [("spp", n) for n in spp] + [("time", t) for t in times]
    rows = []
    for smp in samplers:
        for integ in integrators:
            warm = render(frozen, integrator=integ, spp=1, width=8, height=8, sampler=smp, progress=False)
            for kind, budget in budgets:
                for seed in seeds:
                    kw = dict(spp=budget) if kind == "spp" else dict(time=budget)
                    c0 = time.process_time()
                    r = render(frozen, integrator=integ, width=size, height=size, seed=seed, sampler=smp,
                               threads=args.threads, progress=False, **kw)
                    cpu = time.process_time() - c0
                    img, se = np.asarray(r.image), np.asarray(r.stderr)
                    mean_spp = float(np.mean(r.spp))
                    e = metrics.relmse(img, ref.image)
                    expect = metrics.expected_relmse(ref.image, ref.stderr, ref.spp, mean_spp)
                    rows.append(dict(integrator=integ, sampler=smp, budget_kind=kind, budget=budget, seed=seed,
                                     spp=mean_spp, time=r.elapsed, cpu=cpu, samples=r.samples,
                                     samples_per_s=r.samples / r.elapsed, cpu_us=cpu / r.samples * 1e6,
                                     relmse=e, relmse_x_s=e * r.elapsed, relmse_x_cpu2=e * cpu / 2.0,
                                     expected_mitsuba=expect, variance_ratio=e / expect,
                                     chi2=metrics.chi2_per_pixel(img, se, ref.image, ref.stderr),
                                     compile_time=warm.compile_time))
    if args.mitsuba:
        rows.extend(mitsuba_peer(scene, size, spp, seeds, ref))
        ours = {(r["spp"], r["sampler"]): r for r in rows if r["integrator"] == "pt-mis"}
        for m in [r for r in rows if r["integrator"].startswith("mitsuba")]:
            for smp in samplers:
                o = ours.get((m["spp"], smp))
                if o is not None and size == 256:       # same film, same spp: like for like
                    print(f"pt-mis ({smp}) / {m['integrator']} at {m['spp']:.0f} spp: samples/s ratio "
                          f"{o['samples_per_s'] / m['samples_per_s']:.2f}, relMSE ratio {o['relmse'] / m['relmse']:.2f}, "
                          f"relMSE×s ratio {o['relmse_x_s'] / m['relmse_x_s']:.2f}")

    print(f"cbox {size}x{size}; Mitsuba on this machine: relMSE×s ≈ {MITSUBA_SCALAR:g} (scalar_rgb), "
          f"{MITSUBA_LLVM:g} (llvm_ad_rgb)")
    hdr = (f"{'integrator':>22} {'sampler':>11} {'budget':>9} {'spp':>6} {'time s':>8} {'Msamp/s':>8} "
           f"{'cpu us/s':>8} {'relMSE':>10} {'relMSE*s':>10} {'rel*cpu/2':>10} {'var/Mitsuba':>11} {'chi2':>8}")
    print(hdr)
    for r in rows:
        budget = f"{r['budget_kind']}={r['budget']:g}"
        print(f"{r['integrator']:>22} {r['sampler']:>11} {budget:>9} {r['spp']:6.1f} {r['time']:8.3f} "
              f"{r['samples_per_s'] / 1e6:8.3f} {r['cpu_us']:8.3f} {r['relmse']:10.4g} {r['relmse_x_s']:10.4g} "
              f"{r['relmse_x_cpu2']:10.4g} {r['variance_ratio']:11.3f} {r['chi2']:8.2f}")
    print("cpu us/s = CPU microseconds per sample (all threads); rel*cpu/2 = relMSE × CPU seconds / 2, the "
          "relMSE×s two idle cores would give (the machine is shared, so wall time varies with load)")
    best = [r for r in rows if r["integrator"] == "pt-mis" and np.isfinite(r["relmse_x_s"])]
    if size != 256:
        print("(Mitsuba's relMSE×s figures are for 256²: use --size 256 to compare)")
    elif best:
        b = min(best, key=lambda r: r["relmse_x_s"])
        print(f"best pt-mis: relMSE×s = {b['relmse_x_s']:.4g} ({b['sampler']}, {b['spp']:.0f} spp): "
              f"{b['relmse_x_s'] / MITSUBA_SCALAR:.2f}× Mitsuba scalar_rgb, {b['relmse_x_s'] / MITSUBA_LLVM:.2f}× "
              f"llvm_ad_rgb; relMSE×CPU-s/2 = {b['relmse_x_cpu2']:.4g} ({b['relmse_x_cpu2'] / MITSUBA_SCALAR:.2f}× scalar_rgb)")

    if args.specialise:
        sp = specialise(size, 2 if size >= 256 else 8)
        for k, v in sp.items():
            print(f"specialisation: {k:30s} {v:.3f} µs/sample (CPU, 1 thread)")

    # ---- plot: relMSE vs time, log-log ----
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    groups = {}
    for r in rows:
        if np.isfinite(r["relmse"]):
            groups.setdefault((r["integrator"], r["sampler"]), []).append(r)
    for (integ, smp), rs in sorted(groups.items()):
        rs.sort(key=lambda r: r["time"])
        ax.loglog([r["time"] for r in rs], [r["relmse"] for r in rs], "o-" if smp != "sobol" else "s--",
                  label=f"{integ} ({smp})" if smp != "-" else integ, ms=4)
    t_all = [r["time"] for r in rows if np.isfinite(r["relmse"])]
    if t_all and size == 256:
        ts = np.geomspace(min(t_all) / 2, max(t_all) * 2, 20)
        ax.loglog(ts, MITSUBA_SCALAR / ts, "k:", lw=1, label="Mitsuba scalar_rgb, idle machine (relMSE·t = 8e-3 s)")
        ax.loglog(ts, MITSUBA_LLVM / ts, "k-.", lw=1, label="Mitsuba llvm_ad_rgb, idle machine (2.1e-3 s)")
    ax.set_xlabel("render time [s] (compile time excluded)")
    ax.set_ylabel("relMSE vs Mitsuba reference")
    ax.set_title(f"cbox {size}×{size}: error vs time", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = out / "bench_pt_cbox.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"wrote {path}")
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(rows, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
