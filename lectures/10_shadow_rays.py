"""Lecture §10, "Добавляем теневые лучи": path tracing with shadow rays (Algorithm 4).

Algorithm 3 (``pt-cosine``) finds light only when a cosine-sampled ray happens to hit the lamp,
which for the Cornell box's small ceiling light is rare: most paths carry nothing and a few carry
a lot. Algorithm 4 (``pt-nee``) sends, at every diffuse vertex, a shadow ray to a point sampled on
the light, with the estimator Le·f·cosθ·cosθ'/(p_A·R²) — the slide's
``light.area · cosTheta1 · cosTheta2 / (π R²)`` — and stops counting lamps that sampled rays
run into, since the shadow rays already did. A path costs about twice as many rays, so the slide
compares PT at 64 paths per pixel with PT + shadow rays at 32 at about the same time (Fig. 1.35).

Then "куда делись каустики?": on a glass ball under a small light (``caustic``), the light
focused on the floor arrives along light → glass → glass → floor. The shadow ray from the floor
is blocked by the glass and the sampled ray that does reach the lamp is no longer counted, so
the caustic disappears; ``pt-mis`` (Lecture §11) counts both strategies and brings it back.

The script prints, for each render: seconds, samples/s, relMSE against the Mitsuba reference
(``shared/refs``, when present) and the mean brightness of the caustic.

Run: ``python lectures/10_shadow_rays.py [--fast] [--out DIR] [--seed S]``.
Writes ``10_shadow_rays.png`` (Fig. 1.35) and ``10_caustics.png``.
"""
import pathlib

import numpy as np

from raylab.lecture import lecture_args

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _reference(name, size):
    from raylab.bench.references import find_shared_reference
    ref = find_shared_reference(name)
    return None if ref is None else ref.at_resolution(size, size)


def main(argv=None):
    args, out, plt = lecture_args(
        "Lecture §10: shadow rays (Fig. 1.35) and the lost caustics",
        argv,
        default_out=ROOT / "figures",
    )

    from raylab.bench.metrics import relmse
    from raylab.camera import project
    from raylab.image import tonemap_srgb
    from raylab.render import render

    size = 64 if args.fast else 256
    spp_pt, spp_nee = (16, 8) if args.fast else (64, 32)
    print(f"§10 shadow rays: cornell {size}x{size}; PT {spp_pt} spp vs PT + shadow rays {spp_nee} spp")

    # ---- Fig. 1.35: Algorithm 3 at 2N spp vs Algorithm 4 at N spp ----
    ref = _reference("cornell", size)
    runs = [("pt-cosine", spp_pt, "PT (Alg. 3)"), ("pt-nee", spp_nee, "PT + shadow rays (Alg. 4)")]
    res = {}
    for name, spp, label in runs:
        r = render("cornell", integrator=name, spp=spp, width=size, height=size, seed=args.seed, progress=False)
        e = relmse(r.image, ref.image) if ref is not None else float("nan")
        res[name] = (r, e)
        print(f"  {label:28s} {spp:3d} spp: {r.elapsed:6.2f} s, {r.samples / r.elapsed / 1e6:5.2f} M samples/s, "
              f"relMSE {e:.4g}")
    (r_pt, e_pt), (r_nee, e_nee) = res["pt-cosine"], res["pt-nee"]
    if ref is not None:
        print(f"  at {r_nee.elapsed / r_pt.elapsed:.2f}x the time, shadow rays give {e_pt / e_nee:.1f}x lower relMSE "
              f"(efficiency 1/(relMSE·t) {e_pt * r_pt.elapsed / (e_nee * r_nee.elapsed):.1f}x higher)")

    fig, axes = plt.subplots(1, 2, figsize=(8, 4.3))
    for ax, (name, spp, label) in zip(axes, runs):
        r, e = res[name]
        ax.imshow(tonemap_srgb(r.image))
        extra = f", relMSE {e:.3g}" if ref is not None else ""
        ax.set_title(f"{label}\n{spp} spp, {r.elapsed:.1f} s{extra}", fontsize=9)
        ax.axis("off")
    fig.suptitle("Fig. 1.35: path tracing without and with shadow rays at about equal time", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "10_shadow_rays.png", dpi=100)
    plt.close(fig)

    # ---- where did the caustics go? ----
    csize = 64 if args.fast else 128
    cspp = 64 if args.fast else 512
    from raylab.scene import load
    scene = load("caustic", width=csize, height=csize)
    # a ball lens focuses the light on the line from the light's centre through the ball's centre
    c, s = np.array([-1.0, 2.2, -1.0]), np.array([0.0, 0.5, 0.0])
    focus = s + (s - c) * (s[1] / (c[1] - s[1]))
    ok, fx, fy = project(scene.camera, tuple(focus))
    yy, xx = np.mgrid[0:csize, 0:csize] + 0.5
    mask = (xx - fx) ** 2 + (yy - fy) ** 2 <= (1.5 * csize / 32) ** 2
    cref = _reference("caustic", csize)
    imgs = []
    for name, label in (("pt-nee", "PT + shadow rays (Alg. 4)"), ("pt-mis", "PT + MIS (§11)")):
        r = render(scene, integrator=name, spp=cspp, seed=args.seed, progress=False)
        b = float(r.image[mask].mean())
        imgs.append((label, r, b))
        print(f"  caustic, {label:26s}: caustic brightness {b:.4f} ({r.elapsed:.1f} s)")
    if cref is not None:
        imgs.append(("Mitsuba 3 reference", None, float(cref.image[mask].mean())))
        print(f"  caustic, Mitsuba reference          : caustic brightness {imgs[-1][2]:.4f}")
    fig, axes = plt.subplots(1, len(imgs), figsize=(3.4 * len(imgs), 3.8))
    for ax, (label, r, b) in zip(axes, imgs):
        ax.imshow(tonemap_srgb(r.image if r is not None else cref.image))
        ax.add_patch(plt.Circle((fx - 0.5, fy - 0.5), 1.5 * csize / 32, fill=False, color="tab:red", lw=1))
        ax.set_title(f"{label}\ncaustic (red circle) = {b:.3f}", fontsize=9)
        ax.axis("off")
    fig.suptitle("Where did the caustics go? Shadow rays cannot pass the glass; MIS brings them back", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "10_caustics.png", dpi=100)
    plt.close(fig)
    print(f"  wrote {out / '10_shadow_rays.png'} and {out / '10_caustics.png'}")


if __name__ == "__main__":
    main()
