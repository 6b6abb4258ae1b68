"""Lecture §6, "Ускоряющие структуры": grid vs kd-tree vs BVH, and why the BVH wins in practice.

The lecture's summary:

* irregular subdivisions beat regular ones;
* trees should be unbalanced (built by cost — the surface area heuristic — not by count);
* the BVH is considered the most practical structure.

This script measures all three on the same rays, with the same triangle test (so every structure
returns the same hits, checked): a uniform grid with ~2 cells per triangle and 3D-DDA traversal
(``raylab.accel.grid``), an SAH kd-tree (``raylab.accel.kdtree``) and the binned-SAH BVH
(``raylab.accel.bvh``), all three traversed one box at a time; and the same BVH collapsed into
4-wide nodes whose four boxes are tested in one SIMD sequence (``raylab.accel.wide``), which is
what the renderer traverses.

1. *Uniform* scenes (random triangle soups of growing size): the regular grid is made for this
   case — cheapest to build and as fast as the BVH or faster (overlapping random triangles are the
   BVH's hard case); the kd-tree pays for its duplicated references.
2. *"Teapot in a stadium"*: a detailed object (an icosphere) inside a large, sparse stadium. The
   grid's resolution follows the average density, so the object falls into a handful of cells
   holding thousands of triangles each and every ray through it tests them all; the kd-tree and the
   BVH adapt their subdivision to the geometry and do not care.
3. Build cost: the BVH builds ~5x faster than the kd-tree (no duplicated references to carry down
   the tree) and within a small factor of the grid: adaptive like the kd-tree, nearly as cheap
   as the grid, and good everywhere — "the most practical".
4. Engineering on top of the structure: the BVH4 answers the same queries 1.3–2.0x faster than the
   binary tree it is collapsed from (half the depth, one 128-byte row per node, SIMD box tests).
5. How the rays are fed matters as much, once the mesh outgrows the caches: coherent camera rays
   traced in 4×4 packets share their node visits, incoherent rays traced 16 at a time overlap
   their cache misses — each against tracing one ray at a time (``raylab.accel.trace(mode=...)``;
   every mode returns the same closest hits).

6. *"Trees should be unbalanced"*: the same stadium with a balanced BVH (median split by count,
   ``raylab.literal.bvh.build_bvh_median``) against the SAH BVH, both through the same binary
   traversal: the SAH tree is deeper where the geometry is dense, has a lower SAH cost, and
   traces faster. The 2-D version draws the cells and boxes (``06_cells_2d.png``): the grid
   puts the dense object into a few cells, the median split cuts the empty stadium as finely as
   the object, the SAH tree wraps the object tightly and leaves the empty space in big boxes.

Run: ``python lectures/06_acceleration.py [--fast] [--out DIR] [--seed S]``.
Writes ``06_uniform.png`` (build time and ray throughput against scene size),
``06_stadium.png`` (throughput as the object gets more detailed), ``06_balanced.png`` (median
split vs SAH), ``06_cells_2d.png`` (the structures drawn in 2-D), and prints the tables.
"""
# %% [markdown]
# # Lecture §6: acceleration structures
# Run as a script, or open as a notebook (jupytext percent format).

# %%
import pathlib

import numpy as np

from raylab.lecture import lecture_args

ROOT = pathlib.Path(__file__).resolve().parents[1]
KINDS = ("grid", "kdtree", "bvh", "bvh4")
LABEL = {"grid": "uniform grid (3D-DDA)", "kdtree": "kd-tree (SAH)", "bvh": "BVH (binned SAH)",
         "bvh4": "BVH4 (4-wide, SIMD)"}


# %% [markdown]
# ## "Trees should be unbalanced": the median split against the SAH

# %%
def balanced_vs_sah(plt, out, fast, seed, reps):
    """Median-split (balanced) BVH vs SAH BVH on the teapot in a stadium, same traversal."""
    from raylab.accel.bvh import attach_bvh, build_bvh, scene_from_triangles, trace_binary
    from raylab.bench.accel import best_time, pinhole_rays, teapot_in_stadium
    from raylab.literal.bvh import build_bvh_median, depth_of_leaves, sah_cost

    objs = [1280, 5120] if fast else [1280, 5120, 20480, 81920]
    rows = []
    for n in objs:
        v = teapot_in_stadium(n_object=n, seed=seed)
        lo, hi = v.min(axis=1), v.max(axis=1)
        base = scene_from_triangles(v, reorder=False)
        O, D = pinhole_rays(v[:n], width=64 if fast else 192)
        res = {}
        for name, bvh in (("SAH", build_bvh(lo, hi)), ("median split", build_bvh_median(lo, hi))):
            sc = attach_bvh(base, bvh)
            trace_binary(sc, O[:8], D[:8])
            t, hits = best_time(lambda: trace_binary(sc, O, D), reps + 1)
            d = depth_of_leaves(bvh)
            res[name] = dict(cost=sah_cost(bvh), mrays=len(O) / t / 1e6, hits=hits[0], depth=f"{d.min()}–{d.max()}")
        assert np.array_equal(res["SAH"]["hits"], res["median split"]["hits"]), "the two trees disagree"
        rows.append((n, res))
        print(f"  object {n:6d}: SAH cost {res['SAH']['cost']:7.1f} vs median {res['median split']['cost']:7.1f}; "
              f"leaf depths SAH {res['SAH']['depth']}, median {res['median split']['depth']}; "
              f"{res['SAH']['mrays']:.2f} vs {res['median split']['mrays']:.2f} Mrays/s (best of {reps + 1})")
        assert res["SAH"]["cost"] < res["median split"]["cost"]
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
    for name, col in (("SAH", "tab:blue"), ("median split", "tab:orange")):
        ax[0].semilogx(objs, [r[1][name]["cost"] for r in rows], "o-", color=col, label=name)
        ax[1].semilogx(objs, [r[1][name]["mrays"] for r in rows], "o-", color=col, label=name)
    ax[0].set_ylabel("SAH cost (expected node visits + tests)")
    ax[1].set_ylabel(f"throughput [Mrays/s], best of {reps + 1}")
    for a in ax:
        a.set_xlabel("triangles in the object")
        a.legend(fontsize=8)
    ax[0].set_title("Teapot in a stadium: the tree built by cost is cheaper", fontsize=9)
    ax[1].set_title("... and faster (same binary traversal, same hits)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "06_balanced.png", dpi=90)
    plt.close(fig)


# %%
def cells_2d(plt, out, seed):
    """The grid, the median-split BVH and the SAH BVH drawn on a 2-D teapot in a stadium."""
    from matplotlib.patches import Rectangle

    from raylab.accel.bvh import build_bvh
    from raylab.literal.bvh import build_bvh_median

    rng = np.random.default_rng(seed)
    n_obj, n_sta = 400, 48
    c = np.concatenate([rng.normal(scale=0.6, size=(n_obj, 2)) + (4.0, 3.0),
                        20 * np.c_[np.cos(np.linspace(0, 2 * np.pi, n_sta, endpoint=False)),
                                   np.sin(np.linspace(0, 2 * np.pi, n_sta, endpoint=False))]])
    r = np.concatenate([np.full(n_obj, 0.05), np.full(n_sta, 1.2)])
    lo = np.c_[c - r[:, None], np.zeros(len(c))]
    hi = np.c_[c + r[:, None], np.zeros(len(c))]
    fig, axes = plt.subplots(2, 3, figsize=(13, 8.4))
    # the grid: ~2 cells per primitive over the scene's bounds
    glo, ghi = lo[:, :2].min(0), hi[:, :2].max(0)
    ext = ghi - glo
    res = np.maximum(1, np.round(np.sqrt(2 * len(c) * ext / ext[::-1]))).astype(int)
    for row, (xl, yl) in enumerate(((glo[0], ghi[0]), (2.0, 6.0))):
        ax = axes[row, 0]
        for k in range(res[0] + 1):
            ax.axvline(glo[0] + k * ext[0] / res[0], color="0.7", lw=0.5)
        for k in range(res[1] + 1):
            ax.axhline(glo[1] + k * ext[1] / res[1], color="0.7", lw=0.5)
        cell = np.floor((c - glo) / ext * res).clip(0, res - 1).astype(int)
        occ = np.bincount(cell[:, 0] * res[1] + cell[:, 1], minlength=res[0] * res[1])
        worst = int(occ.max())
        ax.set_title(f"uniform grid {res[0]}×{res[1]} (2 cells per primitive):\n"
                     f"{worst} of {n_obj} object primitives share one cell", fontsize=9)
    for col, (name, bvh) in enumerate((("median split (balanced)", build_bvh_median(lo, hi)),
                                       ("SAH (built by cost)", build_bvh(lo, hi))), start=1):
        depth = np.zeros(len(bvh.lo), int)
        for i in range(len(bvh.lo)):
            if bvh.count[i] == 0:
                depth[i + 1] = depth[i] + 1
                depth[bvh.offset[i]] = depth[i] + 1
        for row in range(2):
            ax = axes[row, col]
            for i in range(len(bvh.lo)):
                if depth[i] <= 9:
                    ax.add_patch(Rectangle(bvh.lo[i, :2], *(bvh.hi[i, :2] - bvh.lo[i, :2]), fill=False,
                                           lw=0.6, color=plt.cm.viridis(min(depth[i], 9) / 9)))
        ld = depth[bvh.count > 0]
        axes[0, col].set_title(f"BVH, {name}\nboxes to depth 9 (colour = depth), leaf depths {ld.min()}–{ld.max()}",
                               fontsize=9)
    for row, (xl, yl) in enumerate(((None, None), ((2.0, 6.0), (1.0, 5.0)))):
        for ax in axes[row]:
            ax.scatter(c[:n_obj, 0], c[:n_obj, 1], s=1, color="tab:red")
            ax.scatter(c[n_obj:, 0], c[n_obj:, 1], s=12, color="k", marker="s")
            ax.set_aspect("equal")
            if xl is not None:
                ax.set_xlim(*xl)
                ax.set_ylim(*yl)
            else:
                ax.set_xlim(glo[0] - 1, ghi[0] + 1)
                ax.set_ylim(glo[1] - 1, ghi[1] + 1)
        if row == 1:
            axes[row, 0].set_ylabel("zoom on the object", fontsize=9)
    fig.suptitle("A 2-D teapot in a stadium: 400 small primitives (red) and 48 large ones (black)", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    fig.savefig(out / "06_cells_2d.png", dpi=80)
    plt.close(fig)
    return worst


# %%
def main(argv=None):
    args, out, plt = lecture_args(
        "Lecture §6: acceleration structures compared",
        argv,
        default_out=ROOT / "figures",
        fast_help="small scenes (seconds)",
    )

    from raylab.bench.accel import box_rays, compare_structures, pinhole_rays, random_soup, teapot_in_stadium

    sizes = [500, 2000, 8000] if args.fast else [1000, 4000, 16000, 64000, 128000]
    n_rays = 20000 if args.fast else 200000
    reps = 1 if args.fast else 2

    # ---- 1. uniform scenes ----
    print(f"§6 acceleration structures, {n_rays} rays per scene (seed {args.seed})")
    print("\n  uniform random soups: build time [s] / throughput [Mrays/s]")
    print("  " + f"{'triangles':>10s}" + "".join(f"{LABEL[k]:>26s}" for k in KINDS))
    uni = {k: {"build": [], "mrays": []} for k in KINDS}
    for n in sizes:
        # triangle size shrinks with density so that the scene keeps a similar depth complexity
        v = random_soup(n, size=0.6 / n ** (1 / 3), seed=args.seed)
        O, D = box_rays([-1.0] * 3, [1.0] * 3, n_rays, seed=args.seed + 1)
        res = compare_structures(v, O, D, KINDS, reps=reps)
        for k in KINDS:
            uni[k]["build"].append(res[k]["build_s"])
            uni[k]["mrays"].append(res[k]["mrays_s"])
        print("  " + f"{n:>10d}" + "".join(f"{res[k]['build_s']:>14.4f} / {res[k]['mrays_s']:>8.3f}" for k in KINDS))

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    for k in KINDS:
        ax[0].loglog(sizes, uni[k]["build"], "o-", label=LABEL[k])
        ax[1].semilogx(sizes, uni[k]["mrays"], "o-", label=LABEL[k])
    ax[0].set_xlabel("triangles")
    ax[0].set_ylabel("build time [s]")
    ax[0].set_title("build cost, uniform scene", fontsize=9)
    ax[1].set_xlabel("triangles")
    ax[1].set_ylabel("closest-hit throughput [Mrays/s]")
    ax[1].set_title(f"query cost, uniform scene (random rays; all threads, best of {reps})", fontsize=9)
    ax[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "06_uniform.png", dpi=90)
    plt.close(fig)

    # ---- 2. teapot in a stadium ----
    objs = [1280, 5120, 20480] if args.fast else [1280, 5120, 20480, 81920]
    print("\n  teapot in a stadium (object of N triangles + 2000 stadium triangles, camera rays at the object):")
    print("  " + f"{'object':>10s}" + "".join(f"{LABEL[k]:>26s}" for k in KINDS))
    sta = {k: [] for k in KINDS}
    w = 96 if args.fast else 256
    for n in objs:
        v = teapot_in_stadium(n_object=n, seed=args.seed)
        O, D = pinhole_rays(v[:n], width=w)        # a camera framing the object, inside the stadium
        res = compare_structures(v, O, D, KINDS, reps=reps)
        for k in KINDS:
            sta[k].append(res[k]["mrays_s"])
        print("  " + f"{n:>10d}" + "".join(f"{res[k]['build_s']:>14.4f} / {res[k]['mrays_s']:>8.3f}" for k in KINDS))
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    for k in KINDS:
        ax.loglog(objs, sta[k], "o-", label=LABEL[k])
    ax.set_xlabel("triangles in the object")
    ax.set_ylabel(f"throughput [Mrays/s], best of {reps}")
    ax.set_title("'Teapot in a stadium': the regular grid collapses", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "06_stadium.png", dpi=90)
    plt.close(fig)

    ratio = np.array(sta["bvh"]) / np.array(sta["grid"])
    print(f"\n  BVH / grid throughput in the stadium: {', '.join(f'{r:.1f}x' for r in ratio)} "
          "(irregular beats regular)")
    bk = np.array(uni["kdtree"]["build"]) / np.array(uni["bvh"]["build"])
    print(f"  kd-tree / BVH build time on uniform scenes: {', '.join(f'{r:.1f}x' for r in bk)} "
          "(the BVH is the practical choice)")
    w4 = np.array(uni["bvh4"]["mrays"]) / np.array(uni["bvh"]["mrays"])
    print(f"  BVH4 / binary BVH throughput on uniform scenes: {', '.join(f'{r:.1f}x' for r in w4)}")

    # ---- 5. one ray at a time, packets, interleaved ----
    from raylab.accel.bvh import scene_from_triangles, trace
    from raylab.bench.accel import best_time, sphere_mesh
    v = sphere_mesh(20480 if args.fast else 327680)
    scene = scene_from_triangles(v)
    w = 128 if args.fast else 512
    cam = tuple(a.reshape(w, w, 3) for a in pinhole_rays(v, width=w))
    rnd = box_rays(v.reshape(-1, 3).min(0), v.reshape(-1, 3).max(0), n_rays, seed=args.seed + 2)
    print(f"\n  feeding the BVH4 ({v.shape[0]} triangles, "
          f"{(scene.bvh4_node.nbytes + 3 * scene.tri_p0.nbytes) / 2 ** 20:.0f} MB): Mrays/s, all threads")
    for name, rays, mode in (("camera rays", cam, "packet"), ("random rays", rnd, "stream")):
        rate = {}
        for m in ("single", mode):
            trace(scene, *rays, mode=m)            # compile / warm up
            t, _ = best_time(lambda: trace(scene, *rays, mode=m), reps + 1)
            rate[m] = rays[0].size / 3 / t / 1e6
        print(f"  {name:>12s}: one at a time {rate['single']:6.2f}, {mode:>6s} {rate[mode]:6.2f} "
              f"({rate[mode] / rate['single']:.2f}x)")
    # ---- 6. trees should be unbalanced ----
    print("\n  trees should be unbalanced: SAH BVH vs a balanced (median-split) BVH, same binary traversal")
    balanced_vs_sah(plt, out, args.fast, args.seed, reps)
    worst = cells_2d(plt, out, args.seed)
    print(f"  2-D teapot in a stadium: the grid puts {worst} of the object's 400 primitives into one cell")
    assert worst > 20, "the grid should fail on the 2-D teapot in a stadium"
    print(f"  wrote {out / '06_uniform.png'}, {out / '06_stadium.png'}, {out / '06_balanced.png'} and "
          f"{out / '06_cells_2d.png'}")


# %%
if __name__ == "__main__":
    main()
