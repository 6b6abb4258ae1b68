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
2. Fig. 1.36: plain path tracing against PT + MIS at an equal time budget (``time=``), with
   each image's σ/μ map.
3. The lecture's weights for a Lambertian receiver under a disk light, p_i = cosθ/π and
   p_e = 1/A converted to solid angle, as functions of the light's size; and for a glossy
   (Phong e = 200) receiver under a large light, where BSDF sampling takes the weight.

On the slide: p_e = 1/A is an area density; the weights need it per steradian,
p_e·d²/cos θ′. Used unconverted, the weights are off (``11_weights.png``, red dotted).

Run: ``python lectures/11_mis.py [--fast] [--out DIR] [--seed S]``.
Writes ``11_veach_mis.png``, ``11_fig136.png`` and ``11_weights.png``.
"""
# %% [markdown]
# # Lecture §11: multiple importance sampling
# Run as a script, or open as a notebook (jupytext percent format).

# %%
import math
import pathlib

import numpy as np

from raylab.lecture import lecture_args

ROOT = pathlib.Path(__file__).resolve().parents[1]


# %%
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

    if ref is not None:
        assert res[2][2] < min(res[0][2], res[1][2]), "MIS should beat both strategies on the Veach scene"

    # ---- 2. Fig. 1.36 at an equal time budget, with σ/μ maps ----
    budget = 1.0 if args.fast else 20.0
    pair = []
    for name, label in (("pt-cosine", "PT"), ("pt-mis", "PT + MIS")):
        r = render("veach-mis", integrator=name, time=budget, width=w, height=h, seed=args.seed, progress=False)
        e = relmse(r.image, ref.image) if ref is not None else float("nan")
        s_ = r.samples / (w * h)
        pair.append((label, s_, r, e))
        print(f"  Fig. 1.36 {label:9s} {budget:g} s budget: {s_:6.1f} spp in {r.elapsed:5.2f} s, relMSE {e:.4g}, "
              f"mean σ/μ {r.rel_error:.3f}")
    assert pair[1][2].rel_error < pair[0][2].rel_error, "PT + MIS should be less noisy than PT at equal time"
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.4))
    for k, (label, s_, r, e) in enumerate(pair):
        axes[0, k].imshow(tonemap_srgb(r.image))
        axes[0, k].set_title(f"{label}: {s_:.0f} spp in {r.elapsed:.1f} s" + (f", relMSE {e:.3g}" if ref is not None else ""),
                             fontsize=9)
        rel = np.where(r.image > 0, r.stderr / np.maximum(r.image, 1e-12), 0.0).mean(axis=2)
        im = axes[1, k].imshow(rel, cmap="magma", vmin=0, vmax=0.5)
        axes[1, k].set_title(f"σ/μ per pixel (mean {r.rel_error:.3f})", fontsize=9)
        fig.colorbar(im, ax=axes[1, k], shrink=0.8, label="relative standard error σ/μ")
    for a in axes.flat:
        a.axis("off")
    fig.suptitle(f"Fig. 1.36: path tracing vs path tracing with MIS at an equal time budget ({budget:g} s each)",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(out / "11_fig136.png", dpi=90)
    plt.close(fig)

    # ---- 3. the lecture's weights: a disk light of radius a at height 1 above the receiver ----
    # p_e = 1/A in area measure = d²/(A cos θ') in solid angle; p_i the BSDF's pdf
    from raylab.literal.timing import on_the_slide
    theta = np.linspace(0.0, 0.5 * math.pi * 0.999, 400)
    d2 = 1.0 / np.cos(theta) ** 2                # a direction at angle θ meets the light plane at distance 1/cos θ
    fig, axes = plt.subplots(1, 2, figsize=(11.5, 3.8))
    ax = axes[0]
    for a, style in ((0.05, "-"), (0.3, "--"), (1.0, ":")):
        A = math.pi * a * a
        p_e = d2 / (A * np.cos(theta))
        p_i = np.cos(theta) / math.pi
        we = np.array([power_heuristic(1.0, x, 1.0, y) for x, y in zip(p_e, p_i)])
        ax.plot(np.degrees(theta), we, style, color="tab:blue", label=f"w_e, light radius {a}")
        ax.plot(np.degrees(theta), 1.0 - we, style, color="tab:orange", label=f"w_i, light radius {a}")
    ax.set_xlabel("angle between the direction and the receiver's normal (degrees)")
    ax.set_ylabel("power-heuristic weight (β = 2)")
    ax.set_title("Lambertian receiver: small lights are left to light sampling", fontsize=9)
    ax.legend(fontsize=7)
    # a glossy receiver (Phong e = 200 about the normal) under a large light: BSDF sampling wins in the lobe
    ax = axes[1]
    a, e, height = 6.0, 200.0, 3.0
    A = math.pi * a * a
    p_e = height ** 2 * d2 / (A * np.cos(theta))
    p_i = (e + 1.0) / (2.0 * math.pi) * np.cos(theta) ** e
    we = np.array([power_heuristic(1.0, x, 1.0, y) for x, y in zip(p_e, p_i)])
    we_slide = np.array([power_heuristic(1.0, 1.0 / A, 1.0, y) for y in p_i])     # p_e = 1/A used as if per sr
    ax.plot(np.degrees(theta), we, color="tab:blue", label="w_e, p_e converted to solid angle")
    ax.plot(np.degrees(theta), 1.0 - we, color="tab:orange", label="w_i (BSDF sampling)")
    ax.plot(np.degrees(theta), we_slide, ":", color="tab:red", label="w_e with p_e = 1/A unconverted (wrong)")
    ax.set_xlim(0, 40)
    ax.set_xlabel("angle between the direction and the lobe axis (degrees)")
    ax.set_ylabel("power-heuristic weight (β = 2)")
    ax.set_title(f"Glossy lobe (Phong e = {e:g}), light radius {a:g} at height {height:g}:\n"
                 "BSDF sampling wins inside the lobe", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "11_weights.png", dpi=90)
    plt.close(fig)
    assert 1.0 - we[0] > 0.99, "inside a narrow glossy lobe BSDF sampling should take the weight"
    k = int(np.argmax(np.abs(we - we_slide)))
    on_the_slide("p_e = 1/A", [
        "p_e = 1/A is a density per unit area; p_i is per steradian. Before w_e = p_e^b/(p_i^b + p_e^b)",
        "convert: p_e,w = p_e * d^2 / cos(theta'), as pt-mis does.",
        f"Glossy lobe, {np.degrees(theta[k]):.1f} deg off the axis: w_e = {we[k]:.3f} converted, {we_slide[k]:.3f} "
        "unconverted (11_weights.png)."])
    assert abs(we[k] - we_slide[k]) > 0.3
    print(f"  wrote {out / '11_veach_mis.png'}, {out / '11_fig136.png'}, {out / '11_weights.png'}")


# %%
if __name__ == "__main__":
    main()
