"""Lecture §5, "Функции расстояния, D = f(x, y, z), Distance-Aided Ray Marching".

A surface can be given by a function that bounds the distance to it. Sphere tracing (Hart 1996)
walks a ray forward by that distance: the ball of radius |f(p)| around p holds no surface, so
the step can never pass through one. This script shows, through ``raylab.geometry.sdf`` and
``raylab.geometry.sdf_render``:

1. the march itself: a 2-D slice of an SDF with the unbounding circles of a plain and an
   over-relaxed march (Keinert et al. 2014). The over-relaxed march's first long step
   overshoots: its unbounding circle does not overlap the previous one, so the point is
   rejected (the red cross), the march returns to the last safe point and continues with plain
   steps (ω = 1) — which is why, on this ray, it visits *more* points than the plain march;
2. where marching is slow: a heat map of the number of steps per pixel (silhouettes, grazing
   floors), and what over-relaxation (ω = 1.6) does to it: its long steps save evaluations
   in open space, but each rejected step sends the ray back and to ω = 1 for the rest of the
   march, so on this scene it does *not* lower the mean (the printed means and the heat
   maps' titles say by how much it changes it);
3. fractals from distance estimators: the power-8 Mandelbulb and the Menger sponge;
4. soft shadows: Quilez's one-ray estimate ``min k h / t`` and its two-sided variant against a
   true spherical area light (many shadow rays), with their error and cost;
5. the cost of the stopping rule: steps and time per pixel against the relative epsilon
   ``eps(t) = eps_abs + eps_rel t`` and the step bound;
6. the debug check: a distance function that is not a bound (here doubled) is reported as an
   error instead of rendering a sphere with holes;
7. SDF objects as scene primitives: an SDF scene path traced (``pt-mis``) next to the same
   scene made of analytic spheres, lit by an area light with true soft shadows.

Run: ``python lectures/05_ray_marching.py [--fast] [--out DIR] [--seed S]``. Writes
``05_sphere_tracing.png``, ``05_steps_heatmap.png``, ``05_fractals.png``, ``05_soft_shadows.png``,
``05_march_cost.png`` and ``05_sdf_scene.png``.
"""
# %% [markdown]
# # Lecture §5: distance functions and sphere tracing
# Run as a script, or open as a notebook (jupytext percent format).

# %%
import pathlib
import time

import numpy as np

from raylab.lecture import lecture_args

ROOT = pathlib.Path(__file__).resolve().parents[1]


# %%
def slice_figure(plt, out):
    """2-D slice z = 0 of a little SDF with the circles of two marches."""
    from raylab.geometry import sdf
    from raylab.demos.sdf_render import march_points
    shape = sdf.union(sdf.translate(sdf.sphere(0.6), (0.6, 0.5, 0.0)),
                      sdf.translate(sdf.rotate(sdf.box((0.5, 0.25, 0.5)), (0, 0, 1), 25), (1.7, -0.5, 0.0)),
                      sdf.translate(sdf.box((0.02, 0.9, 0.5)), (2.6, 0.3, 0.0)))
    row, lo, hi = shape.encode()
    g = np.linspace(-1.0, 3.2, 300)
    X, Y = np.meshgrid(g, np.linspace(-1.6, 1.6, 230))
    F = shape.evaluate(np.stack([X.ravel(), Y.ravel(), np.zeros(X.size)], 1)).reshape(X.shape)
    o = np.array([-0.9, -1.2, 0.0])
    d = np.array([1.0, 0.42, 0.0])
    d /= np.linalg.norm(d)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.9))
    lines = []
    for ax, omega in zip(axes, (1.0, 1.6)):
        ax.contourf(X, Y, F, levels=np.linspace(-0.6, 1.6, 23), cmap="GnBu_r", extend="both")
        ax.contour(X, Y, F, levels=[0.0], colors="k", linewidths=1.5)
        ts, radii, status = march_points(row, o, d, omega=omega, lo=lo, hi=hi)
        P = o + ts[:, None] * d
        for p, r in zip(P, radii):
            ax.add_patch(plt.Circle(p[:2], r, fill=False, color="tab:orange", lw=0.8))
        ax.plot([o[0], P[0, 0]], [o[1], P[0, 1]], "--", color="tab:red", lw=1)   # clipped by the object's box
        back = np.flatnonzero(np.diff(ts) < 0)
        keep = np.setdiff1d(np.arange(len(ts)), back)
        ax.plot(P[keep, 0], P[keep, 1], "o-", color="tab:red", ms=3, lw=1)
        if back.size:
            k = back[0]
            ax.plot(P[k, 0], P[k, 1], "x", color="crimson", ms=10, mew=2,
                    label="rejected over-relaxed step:\ncircles do not overlap → back, ω = 1")
            ax.legend(fontsize=7, loc="upper left")
            assert omega > 1.0
            lines.append(f"  omega={omega}: the step to t = {ts[k]:.3f} is rejected (its circle does not overlap the "
                         f"previous one); the march goes back to t = {ts[k + 1]:.3f} and continues with omega = 1")
        ax.set_aspect("equal")
        ax.set_xlim(g[0], g[-1])
        ax.set_ylim(-1.6, 1.6)
        ax.set_title(f"omega = {omega}: {len(ts)} points, {'hit' if status == sdf.STATUS_HIT else 'miss'}", fontsize=9)
        lines.append(f"  omega={omega}: march visits {len(ts)} points, t_hit = {ts[-1]:.6f}")
    fig.suptitle("Sphere tracing: each step is the radius of a ball that holds no surface (Hart 1996)", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(out / "05_sphere_tracing.png", dpi=80)
    plt.close(fig)
    return lines


# %%
def main(argv=None):
    args, out, plt = lecture_args(
        "Lecture §5: distance functions and sphere tracing",
        argv,
        default_out=ROOT / "figures",
        seed_help="seed of the area-light shadow rays and renders",
        fast_help="tiny images (seconds)",
    )

    from raylab.geometry import sdf
    from raylab.demos import sdf_render as R
    from raylab.image import tonemap_srgb

    W, H = (80, 50) if args.fast else (400, 250)
    print("§5 distance-aided ray marching")

    # 1. the march in a 2-D slice
    for line in slice_figure(plt, out):
        print(line)

    # 2. where marching is slow
    scene = R.demo_scene()
    row, lo, hi = scene.encode()
    cam = R.demo_camera(W, H)
    img = R.shade(row, cam, lo=lo, hi=hi, shadow="smooth")
    R.march_image(row, cam, lo, hi, max_steps=2)          # compile (or load) outside the timing
    m1 = R.march_image(row, cam, lo, hi)
    m2 = R.march_image(row, cam, lo, hi, omega=1.6)
    vmax = np.percentile(m1.steps, 99.5)
    fig, axes = plt.subplots(1, 3, figsize=(15, 3.6))
    axes[0].imshow(tonemap_srgb(img.image))
    axes[0].set_title("the scene (one SDF program)")
    for ax, m, name in ((axes[1], m1, "omega = 1"), (axes[2], m2, "omega = 1.6 (Keinert 2014)")):
        im = ax.imshow(m.steps, cmap="magma", vmin=0, vmax=vmax)
        ax.set_title(f"steps per pixel, {name}: mean {m.steps.mean():.1f}", fontsize=9)
        fig.colorbar(im, ax=ax, fraction=0.03, label="march steps")
    for ax in axes:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(out / "05_steps_heatmap.png", dpi=80)
    plt.close(fig)
    print(f"  demo scene {W}x{H}: mean steps {m1.steps.mean():.1f} (max {m1.steps.max()}), "
          f"over-relaxed {m2.steps.mean():.1f}; {1e9 * m1.elapsed / m1.steps.size:.0f} ns/pixel")
    print(f"  over-relaxation changes the mean step count by {m2.steps.mean() / m1.steps.mean() - 1:+.1%} on this scene "
          "(long steps in open space against rejected steps near surfaces)")

    # 3. fractals
    Wf = 64 if args.fast else 256
    mb_row, mb_lo, mb_hi = sdf.mandelbulb(power=8, iterations=8).encode(eps_rel=2e-3, normal_h=1.5e-3, normal="tetra")
    fcam = R.mandelbulb_camera(Wf, Wf)
    mb = R.shade(mb_row, fcam, lo=mb_lo, hi=mb_hi, shadow="smooth", light_pos=(3, 4, -3), light_radius=0.3,
                 intensity=30, tint=True, albedo=(0.9, 0.8, 0.6))
    mbm = R.march_image(mb_row, fcam, mb_lo, mb_hi)
    sponge = sdf.rotate(sdf.rotate(sdf.menger(4), (0, 1, 0), 30), (1, 0, 0), -20)
    mg_row, mg_lo, mg_hi = sponge.encode(eps_rel=1e-3, normal="tetra")
    from raylab.camera import look_at
    mg = R.shade(mg_row, look_at((0, 0.6, -4.2), (0, 0, 0), (0, 1, 0), 45, Wf, Wf), lo=mg_lo, hi=mg_hi,
                 shadow="soft", light_pos=(-3, 5, -4), light_radius=0.4, intensity=45, albedo=(0.7, 0.75, 0.85))
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.4))
    axes[0].imshow(tonemap_srgb(mb.image))
    axes[0].set_title("Mandelbulb, power 8 (DE x 0.5)")
    im = axes[1].imshow(mbm.steps, cmap="magma")
    axes[1].set_title(f"its steps per pixel: mean {mbm.steps.mean():.1f}")
    fig.colorbar(im, ax=axes[1], fraction=0.045)
    axes[2].imshow(tonemap_srgb(mg.image))
    axes[2].set_title("Menger sponge, 4 levels")
    for ax in axes:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(out / "05_fractals.png", dpi=64)
    plt.close(fig)
    print(f"  Mandelbulb {Wf}x{Wf}: {mb.elapsed:.2f} s with shadows, mean primary steps {mbm.steps.mean():.1f}; "
          f"Menger sponge {mg.elapsed:.2f} s")

    # 4. soft shadows against a true area light
    n_area = 16 if args.fast else 64
    light = dict(light_pos=(3.0, 6.0, -2.0), light_radius=0.6, intensity=40.0)
    scam = R.demo_camera(*((80, 50) if args.fast else (320, 200)))
    res = {mode: R.shade(row, scam, lo=lo, hi=hi, shadow=mode, n_area=n_area, seed=args.seed, **light)
           for mode in ("hard", "soft", "smooth", "area")}
    ref = res["area"].visibility
    hit = res["area"].hit
    # the reference's own noise: two independent references differ by sqrt(2) times it
    ref2 = R.shade(row, scam, lo=lo, hi=hi, shadow="area", n_area=n_area, seed=args.seed + 1, **light).visibility
    noise = float(np.sqrt(np.mean((ref - ref2)[hit] ** 2) / 2))
    fig, axes = plt.subplots(2, 4, figsize=(16, 5.6))
    print(f"  shadows of a spherical light (radius {light['light_radius']}), visibility vs {n_area} stratified "
          f"shadow rays/pixel (the reference's own RMS noise: {noise:.4f}):")
    for j, mode in enumerate(("hard", "soft", "smooth", "area")):
        r = res[mode]
        err = np.where(hit, r.visibility - ref, 0.0)
        rmse = float(np.sqrt(np.mean(err[hit] ** 2))) if mode != "area" else noise
        axes[0, j].imshow(tonemap_srgb(r.image))
        label = {"hard": "hard (1 ray)", "soft": "k h / t (1 march)", "smooth": "two-sided (1 march)",
                 "area": f"area light ({n_area} rays)"}[mode]
        axes[0, j].set_title(f"{label}: {1e3 * r.elapsed:.0f} ms")
        if mode == "area":
            axes[1, j].imshow(np.where(hit, ref - ref2, 0.0), cmap="RdBu", vmin=-1, vmax=1)
            axes[1, j].set_title(f"two references differ: noise {noise:.3f}")
        else:
            axes[1, j].imshow(err, cmap="RdBu", vmin=-1, vmax=1)
            axes[1, j].set_title(f"visibility - reference: RMSE {rmse:.3f}")
        print(f"    {mode:7s} {1e3 * r.elapsed:8.0f} ms   visibility RMSE {rmse:.4f}   "
              f"mean steps/pixel {r.steps.mean():.0f}")
    for ax in axes.ravel():
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(out / "05_soft_shadows.png", dpi=80)
    plt.close(fig)

    # 5. the cost of the stopping rule
    ers = (0.0, 1e-4, 1e-3, 1e-2) if args.fast else (0.0, 3e-5, 1e-4, 3e-4, 1e-3, 3e-3, 1e-2)
    mss = (32, 128, 512) if args.fast else (16, 32, 64, 128, 256, 1024)
    bcam = R.demo_camera(*((80, 50) if args.fast else (160, 100)))   # time per pixel does not need many pixels
    table = R.sweep_stopping_rule(row, bcam, eps_rels=ers, max_steps=mss, omegas=(1.0, 1.6),
                                  repeats=1 if args.fast else 2, lo=lo, hi=hi)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    # one colour per step bound (light to dark as it grows), one line style per ω: every series distinct
    colours = plt.cm.viridis(np.linspace(0.0, 0.85, len(mss)))
    for om, ls in ((1.0, "-"), (1.6, "--")):
        for ms, c in zip(mss, colours):
            rows = [r for r in table if r["max_steps"] == ms and r["omega"] == om]
            x = [max(r["eps_rel"], 1e-6) for r in rows]
            kw = dict(ls=ls, marker="o" if om == 1.0 else "s", ms=4, color=c)
            axes[0].semilogx(x, [r["mean_steps"] for r in rows], label=f"max {ms}, ω {om}", **kw)
            axes[1].semilogx(x, [r["ns_per_pixel"] for r in rows], **kw)
            axes[2].semilogx(x, [r["max_steps_fraction"] for r in rows], **kw)
    axes[0].set_ylabel("mean steps per pixel")
    axes[1].set_ylabel("ns per pixel")
    axes[1].set_title(f"time (2 threads, best of {1 if args.fast else 2}; timings on a shared machine vary)",
                      fontsize=9)
    axes[0].set_title("steps per pixel: fewer with a looser eps_rel", fontsize=9)
    axes[2].set_title("pixels that ran out of steps (small step bounds)", fontsize=9)
    axes[2].set_ylabel("fraction of pixels")
    for ax in axes:
        ax.set_xlabel("eps_rel (0 plotted at 1e-6)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(out / "05_march_cost.png", dpi=80)
    plt.close(fig)
    print("  stopping rule (demo scene, omega 1): eps_rel -> mean steps / ns per pixel at the largest step bound")
    for r in table:
        if r["max_steps"] == mss[-1] and r["omega"] == 1.0:
            print(f"    eps_rel {r['eps_rel']:7.0e}: {r['mean_steps']:6.1f} steps, {r['ns_per_pixel']:7.0f} ns/pixel, "
                  f"{100 * r['max_steps_fraction']:.1f} % out of steps")

    # 6. the debug check
    try:
        sdf.scale_distance(sdf.sphere(1.0), 2.0).encode()
        raise AssertionError("a doubled distance should be reported as not a bound")
    except sdf.SDFBoundError as e:
        print(f"  2 x sphere distance: SDFBoundError: {str(e)[:150]}...")
    bad_row, _, _ = sdf.scale_distance(sdf.sphere(1.0), 2.0).encode(check=False)
    good_row, _, _ = sdf.sphere(1.0).encode()
    dcam = look_at((0, 0, -4), (0, 0, 0), (0, 1, 0), 40, 48, 48)
    box = ((-3.0, -3.0, -3.0), (3.0, 3.0, 3.0))
    good = R.march_image(good_row, dcam, *box)
    bad = R.march_image(bad_row, dcam, *box)
    g = good.status == sdf.STATUS_HIT
    holes = g & (bad.status != sdf.STATUS_HIT)
    both = g & ~holes
    wrong = int(np.sum(np.abs(bad.t[both] - good.t[both]) > 1e-2))
    print(f"    rendered unchecked: of the sphere's {g.sum()} pixels, {holes.sum()} are holes (the steps jump over "
          f"the sphere) and {wrong} hit at a wrong depth")

    # 7. SDF objects in a path-traced scene with a true area light
    scene_figure(plt, out, args.fast, args.seed)
    print(f"  figures in {out}")


# %%
def _sdf_or_sphere_scene(use_sdf, size):
    from raylab.geometry import sdf
    from raylab.materials.params import diffuse
    from raylab.scene import Scene
    s = Scene(name="sdf_demo", width=size[0], height=size[1], max_depth=4)
    floor = np.array([[6.0, 0, 0, 0], [0, 0, 6.0, -1.0], [0, -6.0, 0, 0], [0, 0, 0, 1]])   # rectangle facing +y at y = -1
    s.add_rectangle(to_world=floor, material=diffuse((0.6, 0.6, 0.6)))
    spheres = [((-1.2, -0.3, 0.3), 0.7, (0.8, 0.3, 0.25)), ((0.5, -0.5, -0.3), 0.5, (0.3, 0.6, 0.8))]
    for c, r, alb in spheres:
        if use_sdf:
            row, lo, hi = sdf.translate(sdf.sphere(r), c).encode()
            s.add_sdf(row, lo, hi, material=diffuse(alb))
        else:
            s.add_sphere(c, r, material=diffuse(alb))
    if use_sdf:
        # shapes only an SDF gives: a torus smoothly blended with a rounded box
        blob = sdf.translate(sdf.smooth_union(sdf.rotate(sdf.torus(0.45, 0.15), (1, 0, 0), 90),
                                              sdf.rounded_box((0.25, 0.25, 0.25), 0.08), 0.25), (1.7, -0.4, 0.6))
        row, lo, hi = blob.encode()
        s.add_sdf(row, lo, hi, material=diffuse((0.8, 0.75, 0.4)))
    light = np.array([[0.6, 0, 0, 0.5], [0, 0, -0.6, 3.0], [0, 0.6, 0, -0.5], [0, 0, 0, 1]])   # facing -y
    s.add_rectangle(to_world=light, emission=(30.0, 30.0, 30.0))
    s.set_environment((0.05, 0.06, 0.08))
    s.look_at((0.0, 1.2, -5.5), (0.2, -0.3, 0.0), (0, 1, 0), fov=45.0)
    return s.freeze()


# %%
def scene_figure(plt, out, fast, seed):
    """Path-trace the same spheres as analytic spheres and as SDF objects (plus an SDF blob)."""
    from raylab.image import tonemap_srgb
    from raylab.render import render
    size = (64, 40) if fast else (240, 150)
    spp = 8 if fast else 64
    imgs = {}
    for use_sdf in (False, True):
        frozen = _sdf_or_sphere_scene(use_sdf, size)
        t0 = time.perf_counter()
        r = render(frozen, integrator="pt-mis", spp=spp, seed=seed, progress=False)
        imgs[use_sdf] = (r, time.perf_counter() - t0)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4))
    for ax, use_sdf in zip(axes, (False, True)):
        r, el = imgs[use_sdf]
        ax.imshow(tonemap_srgb(r.image))
        ax.set_title(("SDF objects (sphere tracing) + an SDF blob" if use_sdf else "analytic spheres")
                     + f"\npt-mis, {spp} spp, {el:.1f} s", fontsize=10)
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(out / "05_sdf_scene.png", dpi=72, bbox_inches="tight", pad_inches=0.15)
    plt.close(fig)
    ra, rs = imgs[False][0], imgs[True][0]
    print(f"  path-traced scene {size[0]}x{size[1]} at {spp} spp: analytic spheres {imgs[False][1]:.1f} s, "
          f"SDF objects {imgs[True][1]:.1f} s (mean radiance {ra.image.mean():.4f} vs {rs.image.mean():.4f} "
          f"with the extra SDF blob)")


# %%
if __name__ == "__main__":
    main()
