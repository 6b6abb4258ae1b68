"""Lecture §11, "Две стратегии сэмплирования": multiple importance sampling (Veach & Guibas 1995).

Direct light can be sampled two ways: *explicitly* (a point on the light, pdf p_e, the shadow
rays of §10) or *implicitly* (a direction from the BSDF, pdf p_i, hoping to hit the light). The
first is good for large rough reflectors and small lights, the second for sharp glossy
reflections of large lights; each fails where the other works. MIS counts both and weights each
sample by the power heuristic (β = 2), w_e = p_e²/(p_e² + p_i²), w_i = p_i²/(p_e² + p_i²), with
both pdfs in solid angle — ``pt-mis``.

1. Veach's scene (``veach-mis`` = shared/scenes/veach_mis.xml): four GGX plates from rough
   (top) to nearly mirror (bottom) reflecting four sphere lights from small (left) to large
   (right) — light sampling only (``pt-nee``), BSDF sampling only (``pt-cosine``), and MIS
   (``pt-mis``), all at the same spp, with relMSE against Mitsuba's reference.
2. Fig. 1.36: plain path tracing at 2N spp against PT + MIS at N spp at about equal time.
3. The lecture's weights for a Lambertian receiver under a disk light, p_i = cosθ/π and
   p_e = 1/A converted to solid angle, as functions of the light's size.

Run: ``python lectures/11_mis.py [--fast] [--out DIR] [--seed S]``.
Writes ``11_veach_mis.png``, ``11_fig136.png`` and ``11_weights.png``.
"""
import math
import pathlib

import numpy as np

from raylab.lecture import lecture_args

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main(argv=None):
    args, out, plt = lecture_args(
        "Lecture §11: MIS on Veach's scene, Fig. 1.36, the weights",
        argv,
        default_out=ROOT / "figures",
    )

    from raylab.bench.metrics import relmse
    from raylab.bench.references import find_shared_reference
    from raylab.image import tonemap_srgb
    from raylab.render import render
    from raylab.sampling.mis import power_heuristic

    w, h = (96, 64) if args.fast else (384, 256)
    spp = 4 if args.fast else 16
    ref = find_shared_reference("veach-mis")
    ref = ref.at_resolution(w, h) if ref is not None else None
    print(f"§11 MIS: veach-mis {w}x{h}, {spp} spp each")

    # ---- 1. the three strategies at equal samples ----
    runs = [("pt-nee", "light sampling only"), ("pt-cosine", "BSDF sampling only"), ("pt-mis", "MIS, power heuristic")]
    res = []
    for name, label in runs:
        r = render("veach-mis", integrator=name, spp=spp, width=w, height=h, seed=args.seed, progress=False)
        e = relmse(r.image, ref.image) if ref is not None else float("nan")
        res.append((label, r, e))
        print(f"  {label:22s} ({name:9s}): {r.elapsed:5.2f} s, relMSE {e:.4g}")
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.2))
    for ax, (label, r, e) in zip(axes, res):
        ax.imshow(tonemap_srgb(r.image))
        ax.set_title(f"{label}, {spp} spp" + (f", relMSE {e:.3g}" if ref is not None else ""), fontsize=9)
        ax.axis("off")
    fig.suptitle("Veach's MIS scene: rough (top) to smooth (bottom) plates, small (left) to large (right) lights",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    fig.savefig(out / "11_veach_mis.png", dpi=100)
    plt.close(fig)

    # ---- 2. Fig. 1.36: PT at 2N spp vs PT + MIS at N spp ----
    n = 8 if args.fast else 32
    pair = []
    for name, s, label in (("pt-cosine", 2 * n, "PT"), ("pt-mis", n, "PT + MIS")):
        r = render("veach-mis", integrator=name, spp=s, width=w, height=h, seed=args.seed, progress=False)
        e = relmse(r.image, ref.image) if ref is not None else float("nan")
        pair.append((label, s, r, e))
        print(f"  Fig. 1.36 {label:9s} {s:3d} spp: {r.elapsed:5.2f} s, relMSE {e:.4g}")
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    for ax, (label, s, r, e) in zip(axes, pair):
        ax.imshow(tonemap_srgb(r.image))
        ax.set_title(f"{label}, {s} spp, {r.elapsed:.1f} s" + (f", relMSE {e:.3g}" if ref is not None else ""),
                     fontsize=9)
        ax.axis("off")
    fig.suptitle("Fig. 1.36: path tracing (2N paths/pixel) vs path tracing with MIS (N paths/pixel)", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    fig.savefig(out / "11_fig136.png", dpi=100)
    plt.close(fig)

    # ---- 3. the lecture's weights: Lambertian receiver, disk light of radius a at height 1 above it ----
    # p_i = cos θ / π (BSDF sampling), p_e = 1/A in area measure = d²/(A cos θ') in solid angle
    theta = np.linspace(0.0, 0.5 * math.pi * 0.999, 200)
    fig, ax = plt.subplots(figsize=(5.5, 3.5))
    for a, style in ((0.05, "-"), (0.3, "--"), (1.0, ":")):
        A = math.pi * a * a
        we = []
        for t in theta:
            # a direction at angle t from the normal meets a light plane at height 1 at distance 1/cos t
            d2 = 1.0 / math.cos(t) ** 2
            p_e = d2 / (A * math.cos(t))
            p_i = math.cos(t) / math.pi
            we.append(power_heuristic(1.0, p_e, 1.0, p_i))
        we = np.array(we)
        ax.plot(np.degrees(theta), we, style, color="tab:blue", label=f"w_e, light radius {a}")
        ax.plot(np.degrees(theta), 1.0 - we, style, color="tab:orange", label=f"w_i, light radius {a}")
    ax.set_xlabel("angle between the direction and the receiver's normal (degrees)")
    ax.set_ylabel("power-heuristic weight (β = 2)")
    ax.set_title("w_e = p_e²/(p_e² + p_i²): small lights are left to light sampling", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "11_weights.png", dpi=100)
    plt.close(fig)
    print(f"  wrote {out / '11_veach_mis.png'}, {out / '11_fig136.png'}, {out / '11_weights.png'}")


if __name__ == "__main__":
    main()
