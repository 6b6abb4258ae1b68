"""Samples per second of integrators as a ratio to a baseline's, rendered in turn in one process.

Usage::

    python benchmarks/bench_rate_ratio.py --scene ../shared/scenes/caustic.xml \\
        --integrator pt-mis --integrator bdpt --integrator bdpt:light_fraction=1

The first ``--integrator`` is the baseline. Each round renders every integrator once (``--spp``
samples per pixel, 2 threads, seed = round), so a baseline render and the renders it is compared
with are seconds apart: on these shared machines the speed drifts by up to 2× within minutes, and
a ratio measured this way drifts much less than the rates themselves. Reports the median rate
and the median, smallest and largest per-round ratio. To compare two versions of the code, run
this once per version, alternating, each with its own ``RAYLAB_CACHE_DIR`` and the other version
as a ``git worktree`` on ``PYTHONPATH``.
"""
import argparse
import statistics
import time

from bench_caustic_regions import parse_spec     # NAME:KEY=VALUE,… as the other benchmarks take it


def rate_ratios(scene, specs, spp, rounds, threads=2):
    """{spec: (rates in M samples/s, ratios to specs[0]'s rate in the same round)}."""
    from raylab.render import render
    parsed = [parse_spec(s) for s in specs]
    for name, opts in parsed:                       # compile or load every kernel first
        render(scene, name, spp=1, threads=threads, seed=0, progress=False, **opts)
    n_pix = scene.camera.width * scene.camera.height
    rates = {s: [] for s in specs}
    for r in range(rounds):
        for spec, (name, opts) in zip(specs, parsed):
            t = time.perf_counter()
            render(scene, name, spp=spp, threads=threads, seed=r + 1, progress=False, **opts)
            rates[spec].append(n_pix * spp / (time.perf_counter() - t) / 1e6)
    base = rates[specs[0]]
    return {s: (rates[s], [a / b for a, b in zip(rates[s], base)]) for s in specs}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", required=True, help="Mitsuba XML or a built-in scene name")
    ap.add_argument("--integrator", action="append", required=True,
                    help="NAME or NAME:KEY=VALUE,… (repeatable; the first is the baseline)")
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args(argv)
    if len(a.integrator) < 2:
        ap.error("give a baseline and at least one integrator to compare with it")
    from raylab.scene import load
    scene = load(a.scene)
    out = rate_ratios(scene, a.integrator, a.spp, a.rounds, a.threads)
    for spec, (rates, ratios) in out.items():
        print(f"{spec:36s} {statistics.median(rates):6.2f} M samples/s   × {a.integrator[0]}: median "
              f"{statistics.median(ratios):.3f} (min {min(ratios):.3f}, max {max(ratios):.3f})")


if __name__ == "__main__":
    main()
