"""Lecture §1, "Генерация лучей": one primary ray per pixel.

The lecture gives two ways to get the direction of the ray through pixel (x, y):

* ``EyeRayDir`` — straight from the field of view: (x + ½ − w/2, y + ½ − h/2, −w/tan(fov/2)),
  normalised (``raylab.camera.eye_ray_dir``);
* ``EyeRayDir2`` — un-project the pixel's normalised device coordinates with the inverse
  view-projection matrix, (mView·mProj)⁻¹, then divide by w (``raylab.camera.eye_ray_dir2``,
  matrices from ``look_at_matrix`` = gluLookAt and ``perspective_matrix`` = gluPerspective).

raylab renders with a look-at pinhole camera that follows Mitsuba 3 (``raylab.camera.look_at`` /
``generate_ray``), because the reference images come from Mitsuba. This script checks that the
three agree to rounding error once two details of the lecture's code are accounted for:

1. its rows count from the bottom (OpenGL's framebuffer order), so lecture row y is raylab
   film row H − y − ½;
2. ``EyeRayDir`` divides w, not w/2, by tan(fov/2): the lecture's fov = 90° renders a 53.13°
   horizontal field of view.

The slide's ``EyeRayDir`` is also written out in plain Python (``raylab.literal.camera``); the
script runs it, then the Numba kernel, checks that they agree and prints the speed ratio.

Then it uses the camera for what it is for: a depth image of two triangles, every ray tested
against every triangle with Möller–Trumbore (§2; the BVH of §6 makes this fast).

Run: ``python lectures/01_ray_generation.py [--fast] [--out DIR] [--seed S]``.
Writes ``01_eye_rays.png`` (directions, the three variants' differences, the frustum),
``01_fov.png`` (the slide's fov erratum: the frustum it asks for and the one it renders) and
``01_depth.png`` (depth and barycentrics of two triangles).

On the slide: ``ray_dir.z = −(w)/tan(fov/2)`` divides w, not w/2, so ``fov = π/2`` renders a
53.13° image; ``−(w/2)/tan(fov/2)`` renders 90° (``01_fov.png``, asserted below).
"""
# %% [markdown]
# # Lecture §1: eye rays
# Run as a script (`python lectures/01_ray_generation.py --fast`) or open as a notebook
# (jupytext percent format: `jupytext --to ipynb`, or open directly in VS Code / JupyterLab).

# %%
import math
import pathlib
import time

import numpy as np

from raylab.lecture import lecture_args

ROOT = pathlib.Path(__file__).resolve().parents[1]


# %% [markdown]
# ## The slide's EyeRayDir, literally, then the kernel
# `raylab.literal.camera.eye_ray_dir` is the slide's five lines in plain Python;
# `raylab.camera.eye_ray_dir_image` is the Numba kernel the rest of the script uses.

# %%
def literal_vs_fast(w, h, repeat):
    """The literal EyeRayDir over a whole image against the kernel: agreement and speed ratio."""
    from raylab.camera import eye_ray_dir_image
    from raylab.literal.camera import eye_ray_dirs
    from raylab.literal.timing import speed_ratio

    tl, tf, ratio, lit, fast = speed_ratio(lambda: np.array(eye_ray_dirs(w, h)),
                                           lambda: eye_ray_dir_image(w, h, math.pi / 2), repeat)
    err = float(np.abs(lit - fast).max())
    print(f"  literal EyeRayDir (plain Python) vs kernel (Numba), {w}x{h}: max |difference| {err:.1e}; "
          f"{tl * 1e3:.1f} ms vs {tf * 1e3:.3f} ms, kernel {ratio:.0f}x faster")
    assert err < 1e-15, "the literal EyeRayDir and the kernel disagree"
    return ratio


# %%
def fov_figure(plt, out, w, h):
    """The slide's fov erratum: the 90° frustum it asks for and the 53° one it renders (top view)."""
    from raylab.camera import eye_ray_dir_fov
    from raylab.literal.camera import eye_ray_dir, eye_ray_dir_fixed
    from raylab.literal.timing import on_the_slide

    half = lambda d: math.degrees(math.atan2(-d[0], -d[2]))      # noqa: E731  (angle of the left edge)
    slide = 2 * half(eye_ray_dir(-0.5, h / 2 - 0.5, w, h))
    fixed = 2 * half(eye_ray_dir_fixed(-0.5, h / 2 - 0.5, w, h))
    on_the_slide("EyeRayDir's fov", [
        "ray_dir.z = -(w) / tan(fov/2) with fov = pi/2 should give a 90 deg image;",
        f"it renders {slide:.2f} deg (= 2 atan(tan(fov/2)/2); eye_ray_dir_fov says {eye_ray_dir_fov(math.pi / 2, w, h)[0]:.2f}).",
        f"-(w/2) / tan(fov/2) renders {fixed:.2f} deg (raylab.literal.camera.eye_ray_dir_fixed)."])
    assert abs(slide - 2 * math.degrees(math.atan(0.5))) < 1e-9 and abs(fixed - 90.0) < 1e-9
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for f, col, label in ((eye_ray_dir, "tab:red", f"slide: −w/tan(fov/2) → {slide:.1f}°"),
                          (eye_ray_dir_fixed, "tab:blue", f"fixed: −(w/2)/tan(fov/2) → {fixed:.1f}°")):
        for x in (-0.5, w - 0.5):
            d = f(x, h / 2 - 0.5, w, h)
            ax.plot([0, d[0] * 2], [0, -d[2] * 2], color=col, label=label if x < 0 else None)
    ax.plot([-2, 2], [1, 1], color="gray", lw=0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x (camera space)")
    ax.set_ylabel("−z (viewing direction)")
    ax.set_title("EyeRayDir with fov = π/2: the image's left and right edge rays (top view)", fontsize=9)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(out / "01_fov.png", dpi=80)
    plt.close(fig)


# %%


def main(argv=None):
    args, out, plt = lecture_args(
        "Lecture §1: eye rays (EyeRayDir, EyeRayDir2, look-at camera)",
        argv,
        default_out=ROOT / "figures",
        seed_help="seed of the random triangle pair's jitter",
    )

    from raylab.camera import (camera_rays, eye_ray_dir_fov, eye_ray_dir2_image, eye_ray_dir_image, look_at,
                               look_at_matrix, perspective_matrix, pixel_centers, view_proj_inv)
    from raylab.geometry.triangle import closest_hits, make_triangle_soup

    w, h = (64, 48) if args.fast else (160, 120)
    fov = math.pi / 2                                   # the lecture's hard-coded value
    print(f"§1 eye rays: {w}x{h} image, lecture fov = 90°")

    # 0. the literal EyeRayDir against the kernel, and the slide's fov
    literal_vs_fast(w, h, 2 if args.fast else 5)
    fov_figure(plt, out, w, h)

    # 1. EyeRayDir, exactly as on the slide
    d1 = eye_ray_dir_image(w, h, fov)                   # d1[y, x] for the lecture's row y (from the bottom)
    fov_x, fov_y = eye_ray_dir_fov(fov, w, h)
    print(f"  EyeRayDir with fov = 90° covers {fov_x:.2f}° x {fov_y:.2f}° (it divides w, not w/2, by tan(fov/2))")

    # 2. EyeRayDir2: gluLookAt at the origin looking down -z, gluPerspective with that vertical fov
    view = look_at_matrix((0, 0, 0), (0, 0, -1), (0, 1, 0))
    proj = perspective_matrix(fov_y, w / h, 0.01, 1e4)
    d2 = eye_ray_dir2_image(w, h, view_proj_inv(view, proj))

    # 3. raylab's Mitsuba-style camera with the same field of view; lecture row y = film row h - y - 1/2
    cam = look_at((0, 0, 0), (0, 0, -1), (0, 1, 0), fov_x, w, h)
    x, y = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    _, d3 = camera_rays(cam, x, h - y)
    err12 = np.abs(d1 - d2).max(axis=2)
    err13 = np.abs(d1 - d3).max(axis=2)
    err23 = np.abs(d2 - d3).max(axis=2)
    print("  max |difference| of the unit directions over all pixels:")
    print(f"    EyeRayDir  vs EyeRayDir2 : {err12.max():.2e}")
    print(f"    EyeRayDir  vs look_at    : {err13.max():.2e}")
    print(f"    EyeRayDir2 vs look_at    : {err23.max():.2e}")
    if max(err12.max(), err13.max(), err23.max()) > 1e-12:
        raise SystemExit("the three eye-ray variants disagree")

    fig = plt.figure(figsize=(13, 7.5))
    ax = fig.add_subplot(2, 3, 1)
    ax.imshow(0.5 + 0.5 * d1, origin="lower")            # the lecture's row 0 is the bottom one
    ax.set_title("EyeRayDir: 0.5 + 0.5·dir as RGB")
    ax.set_xlabel("x")
    ax.set_ylabel("lecture row y (0 = bottom)")
    for k, (e, name) in enumerate([(err13, "|EyeRayDir − look_at|"), (err23, "|EyeRayDir2 − look_at|")]):
        ax = fig.add_subplot(2, 3, 2 + k)
        im = ax.imshow(np.log10(e + 1e-18), vmin=-18, vmax=-14, cmap=plt.get_cmap("viridis", 4),
                       origin="lower", interpolation="nearest")
        ax.set_title(f"log10 {name}\nmax {e.max():.1e}")
        fig.colorbar(im, ax=ax, shrink=0.8, label="log10 max-component difference")
    ax = fig.add_subplot(2, 3, 4)
    for name, d, st in [("EyeRayDir", d1, "-"), ("EyeRayDir2", d2, "--"), ("look_at", d3, ":")]:
        row = d[h // 2]
        ax.plot(np.degrees(np.arctan2(row[:, 0], -row[:, 2])), st, label=name)
    ax.axhline(fov_x / 2, color="gray", lw=0.5)
    ax.axhline(-fov_x / 2, color="gray", lw=0.5)
    ax.set_title("horizontal angle across the middle row")
    ax.set_xlabel("pixel x")
    ax.set_ylabel("degrees")
    ax.legend(fontsize=8)

    # the frustum of a real camera (cbox.xml's) with a few of its rays
    cbox = look_at((0, 0, 3.94), (0, 0, 0), (0, 1, 0), 39.3077, 8, 8)
    fx, fy = pixel_centers(cbox)
    o, d = camera_rays(cbox, fx, fy)
    ax3 = fig.add_subplot(2, 3, (5, 6), projection="3d")
    t = 3.94 / -d[..., 2]                                    # to the plane z = 0
    for i in range(8):
        for j in range(8):
            p = o[i, j] + d[i, j] * t[i, j]
            ax3.plot([o[i, j, 0], p[0]], [o[i, j, 2], p[2]], [o[i, j, 1], p[1]], color=plt.cm.viridis(j / 7), lw=0.6)
    ax3.set_xlabel("x")
    ax3.set_ylabel("z")
    ax3.set_zlabel("y")
    ax3.set_title("cbox camera: rays of an 8x8 image to z = 0\n(colour = column: column 0 on the viewer's left)")
    ax3.view_init(elev=20, azim=-60)
    fig.tight_layout()
    fig.savefig(out / "01_eye_rays.png", dpi=70)
    plt.close(fig)

    # 4. A depth image: every camera ray against two triangles with Möller–Trumbore (brute force)
    rng = np.random.default_rng(args.seed)
    tris = np.array([[[-1.0, -0.8, 0.0], [1.0, -0.8, -0.6], [0.0, 0.9, -0.2]],
                     [[-0.3, -0.2, 0.5], [1.2, 0.3, -1.0], [-0.9, 0.8, -1.2]]])
    tris += rng.normal(scale=0.05, size=tris.shape)
    view_cam = look_at((0.3, 0.4, 3.0), (0, 0, -0.3), (0, 1, 0), 45.0, w, h)
    o, d = camera_rays(view_cam, *pixel_centers(view_cam))
    soup = make_triangle_soup(tris)
    closest_hits(soup, o[:1, :1].reshape(-1, 3), d[:1, :1].reshape(-1, 3), "mt")   # compile outside the timing
    t0 = time.perf_counter()
    prim, t, b1, b2 = closest_hits(soup, o.reshape(-1, 3), d.reshape(-1, 3), "mt")
    el = time.perf_counter() - t0
    print(f"  depth image: {w * h} rays x {len(tris)} triangles in {el * 1e3:.1f} ms, "
          f"{(prim >= 0).mean() * 100:.1f}% of pixels covered")
    depth = np.where(prim >= 0, t, np.nan).reshape(h, w)
    bary = np.stack([1 - b1 - b2, b1, b2], axis=1).reshape(h, w, 3)
    bary[prim.reshape(h, w) < 0] = 1.0
    fig, axs = plt.subplots(1, 2, figsize=(10, 4))
    im = axs[0].imshow(depth, cmap="magma_r")
    axs[0].set_title("t of the closest hit (Möller–Trumbore)")
    fig.colorbar(im, ax=axs[0], shrink=0.8, label="t (distance along the unit ray)")
    axs[1].imshow(np.clip(bary, 0, 1))
    axs[1].set_title("barycentrics (b0, b1, b2) as RGB")
    for a in axs:
        a.set_xticks([])
        a.set_yticks([])
    fig.tight_layout()
    fig.savefig(out / "01_depth.png", dpi=80)
    plt.close(fig)
    print(f"  wrote {out / '01_eye_rays.png'}, {out / '01_fov.png'} and {out / '01_depth.png'}")


# %%
if __name__ == "__main__":
    main()
