"""Where BDPT's error on the caustic scene comes from: the equal-time relMSE split between the
pixels the camera sees through glass or in a mirror and the rest (issue 11's 5× target).

Usage::

    python benchmarks/bench_caustic_regions.py                    # 20 s each: pt-mis, bdpt (1 and ¼), pt-lt
    python benchmarks/bench_caustic_regions.py --time 60 --markdown figures/caustic_regions.md
    python benchmarks/bench_caustic_regions.py --integrator pt-mis --integrator bdpt:light_fraction=0.25

Why. A pixel whose camera ray meets only delta lobes before its first diffuse vertex (the floor
seen through ``caustic.xml``'s glass sphere) sees the caustic along specular–diffuse–specular
paths. For those, every BDPT strategy but s = 0 needs a connection at a delta vertex, so BDPT
is a path tracer there (the s = 0 strategy gets weight 1), with the cost of a BDPT sample. The
error it leaves in those pixels bounds how much more efficient than ``pt-mis`` any BDPT can be
on the whole image, however well it does elsewhere::

    efficiency ratio ≤ relMSE(pt-mis) / relMSE_through_glass(bdpt)          (equal time)

What speed would reach the target. relMSE·spp is a method's per-sample error (constant once
the image has converged past its fireflies), so at equal time the efficiency ratio against the
baseline is (relMSE·spp)_base / (relMSE·spp) × rate / rate_base. The last two columns invert
that: the samples per second, as a multiple of the baseline's, at which the method's measured
per-sample error would give ``--target`` (5×) — with its whole error, and with its error through
the glass alone (no method of its kind can do better there, where only s = 0 works).

The "through glass" mask: the first camera hit at each pixel centre has delta lobes only
(:func:`raylab.integrators.bdpt.delta_pixel_mask`). BDPT's ``delta_samples`` gives those pixels
more camera samples per iteration, which is what took it past 5× (README). relMSE is the shared
references' metric (``shared/refs/README.md``); a region's share is its pixels' sum over the
whole image's.
"""
import argparse
import pathlib
import sys

import numpy as np


def delta_mask(frozen):
    """(H, W) bool: the camera ray through the pixel centre first meets a surface with delta lobes
    only (the pixels ``bdpt``'s ``delta_samples`` applies to)."""
    from raylab.integrators.bdpt import delta_pixel_mask
    cam = frozen.camera
    return delta_pixel_mask(frozen.arrays, cam).reshape(cam.height, cam.width)


def parse_spec(spec):
    """``"bdpt:light_fraction=0.25"`` -> ("bdpt", {"light_fraction": 0.25}); values as numbers."""
    name, _, rest = spec.partition(":")
    opts = {}
    for item in filter(None, rest.split(",")):
        key, _, value = item.partition("=")
        opts[key] = float(value) if "." in value or "e" in value else int(value)
    return name, opts


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default=None, help="Mitsuba XML with a shared reference (default: shared caustic.xml)")
    ap.add_argument("--integrator", action="append",
                    help="NAME or NAME:KEY=VALUE,… (repeatable; default: pt-mis, bdpt:light_fraction=1, bdpt, pt-lt)")
    ap.add_argument("--time", type=float, default=20.0, help="seconds per render")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--markdown", help="also write the table to this file")
    ap.add_argument("--target", type=float, default=5.0, help="efficiency ratio the speed columns are for")
    args = ap.parse_args(argv)
    from raylab.bench import metrics
    from raylab.bench.references import find_shared_reference, shared_dir
    from raylab.render import render
    from raylab.scene import load
    scene = args.scene or str(shared_dir() / "scenes" / "caustic.xml")
    ref = find_shared_reference(scene)
    if ref is None:
        sys.exit(f"{scene}: no reference in shared/refs")
    frozen = load(scene)
    mask = delta_mask(frozen)
    rows = []
    for spec in args.integrator or ["pt-mis", "bdpt:light_fraction=1", "bdpt", "pt-lt"]:
        integ, opts = parse_spec(spec)
        r = render(frozen, integ, time=args.time, seed=args.seed, progress=False, **opts)
        per_pixel = ((r.image - ref.image) ** 2 / (ref.image ** 2 + 0.01)).mean(axis=2)
        total = metrics.relmse(r.image, ref.image)
        inside = float(per_pixel[mask].sum() / per_pixel.size)
        rows.append(dict(integrator=spec, spp=float(np.mean(r.spp)), rate=r.samples / r.elapsed, time=r.elapsed,
                         rays=r.rays / max(r.samples, 1),
                         relmse=total, inside=inside, outside=total - inside))
    base = rows[0]
    lines = [f"{pathlib.Path(scene).name}, {mask.mean() * 100:.1f} % of the pixels seen through delta lobes only; "
             f"{args.time:g} s per render, seed {args.seed}, one run", "",
             "| integrator | spp | M samples/s | rays per sample | relMSE | through glass | elsewhere | efficiency vs "
             f"{base['integrator']} | bound from the glass pixels "
             f"| rate for {args.target:g}× (× {base['integrator']}'s) | the same, through glass alone |",
             "|---|" + "---:|" * 10]
    k_base = base["relmse"] * base["spp"]
    for row in rows:
        eff = (base["relmse"] * base["time"]) / (row["relmse"] * row["time"])
        bound = (base["relmse"] * base["time"]) / (row["inside"] * row["time"]) if row["inside"] > 0 else np.inf
        lines.append(f"| {row['integrator']} | {row['spp']:.0f} | {row['rate'] / 1e6:.2f} | {row['rays']:.2f} | "
                     f"{row['relmse']:.3e} | "
                     f"{row['inside']:.3e} ({row['inside'] / row['relmse'] * 100:.0f} %) | {row['outside']:.3e} | "
                     f"{eff:.2f} | {bound:.2f} | {args.target * row['relmse'] * row['spp'] / k_base:.2f} | "
                     f"{args.target * row['inside'] * row['spp'] / k_base:.2f} |")
    text = "\n".join(lines)
    print(text)
    if args.markdown:
        pathlib.Path(args.markdown).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
