"""Sphere-tracing benchmark: marching steps and time per pixel against the stopping rule.

Usage::

    python benchmarks/bench_sdf.py                      # demo scene + Mandelbulb, 256x160 / 192x192
    python benchmarks/bench_sdf.py --size 128 --repeat 1
    python benchmarks/bench_sdf.py --threads 1 --json out.json

What it measures (``raylab.geometry.sdf_render.sweep_stopping_rule``)
--------------------------------------------------------------------
For the lecture's demo scene (a union of a floor, torus, capsule, smooth-union blob and a row of
repeated spheres) and for the power-8 Mandelbulb, one primary ray per pixel is sphere-traced for
every combination of

* the relative epsilon ``eps_rel`` of the stopping rule ``eps(t) = eps_abs + eps_rel t``,
* the step bound ``max_steps``,
* plain (omega = 1) and over-relaxed (omega = 1.6, Keinert et al. 2014) marching,

and reports the mean number of SDF evaluations per pixel, the fraction of pixels that ran out
of steps, the hit fraction, and the wall time per pixel and per step (best of ``--repeat``;
the first call, which compiles or loads the kernels, is not timed). Writes
``figures/05_bench_steps.png`` (steps and ns/pixel against eps_rel per step bound) unless
``--no-plot``.
"""
import argparse
import json
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main(argv=None):
    ap = argparse.ArgumentParser(description="sphere tracing: steps and time vs eps_rel and the step bound")
    ap.add_argument("--size", type=int, default=256, help="image width of the demo scene (height 5/8 of it)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--json", default=None, help="write the table as JSON here")
    ap.add_argument("--out", default=str(ROOT / "figures"))
    ap.add_argument("--no-plot", action="store_true")
    args = ap.parse_args(argv)

    from raylab._jit import set_threads
    from raylab.geometry import sdf
    from raylab.demos import sdf_render as R

    nthreads = set_threads(args.threads)
    ers = (0.0, 1e-5, 1e-4, 1e-3, 1e-2, 3e-2)
    mss = (16, 32, 64, 128, 256, 1024)
    cases = {
        "demo": (R.demo_scene().encode(), R.demo_camera(args.size, max(1, args.size * 5 // 8))),
        "mandelbulb": (sdf.mandelbulb().encode(), R.mandelbulb_camera(max(1, args.size * 3 // 4), max(1, args.size * 3 // 4))),
    }
    results = {}
    for name, ((row, lo, hi), cam) in cases.items():
        table = R.sweep_stopping_rule(row, cam, eps_rels=ers, max_steps=mss, omegas=(1.0, 1.6),
                                      repeats=args.repeat, lo=lo, hi=hi)
        results[name] = table
        print(f"\n{name}: {cam.width}x{cam.height} pixels, {nthreads} threads")
        print(f"{'eps_rel':>8} {'max':>5} {'omega':>5} {'steps/px':>9} {'out of steps':>12} {'hit':>6} "
              f"{'ns/px':>8} {'ns/step':>8}")
        for r in table:
            print(f"{r['eps_rel']:8.0e} {r['max_steps']:5d} {r['omega']:5.1f} {r['mean_steps']:9.1f} "
                  f"{100 * r['max_steps_fraction']:11.2f}% {r['hit_fraction']:6.3f} {r['ns_per_pixel']:8.0f} "
                  f"{r['ns_per_step']:8.1f}")
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps({"threads": nthreads, "results": results}, indent=1))
    if not args.no_plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        out = pathlib.Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        fig, axes = plt.subplots(2, 2, figsize=(12, 7.5))
        for i, (name, table) in enumerate(results.items()):
            for om, ls in ((1.0, "-"), (1.6, "--")):
                # a colour per step bound, a line style and marker per ω: every series distinct
                for ms, c in zip((32, 128, 1024), ("#7ad151", "#2a788e", "#440154")):
                    rows = [r for r in table if r["max_steps"] == ms and r["omega"] == om]
                    x = [max(r["eps_rel"], 1e-6) for r in rows]
                    kw = dict(ls=ls, marker="o" if om == 1.0 else "s", color=c, label=f"max {ms}, ω {om}")
                    axes[i, 0].semilogx(x, [r["mean_steps"] for r in rows], **kw)
                    axes[i, 1].semilogx(x, [r["ns_per_pixel"] for r in rows], **kw)
            axes[i, 0].set_ylabel(f"{name}: mean steps / pixel")
            axes[i, 1].set_ylabel(f"{name}: ns / pixel ({nthreads} threads)")
            for ax in axes[i]:
                ax.set_xlabel("eps_rel (0 plotted at 1e-6)")
                ax.grid(alpha=0.3)
        axes[0, 0].legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / "05_bench_steps.png", dpi=80)
        plt.close(fig)
        print(f"\nwrote {out / '05_bench_steps.png'}")


if __name__ == "__main__":
    main()
