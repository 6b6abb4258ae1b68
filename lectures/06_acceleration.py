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

Run: ``python lectures/06_acceleration.py [--fast] [--out DIR] [--seed S]``.
Writes ``06_uniform.png`` (build time and ray throughput against scene size),
``06_stadium.png`` (throughput as the object gets more detailed), and prints the tables.
"""
import pathlib

import numpy as np

from raylab.lecture import lecture_args

ROOT = pathlib.Path(__file__).resolve().parents[1]
KINDS = ("grid", "kdtree", "bvh", "bvh4")
LABEL = {"grid": "uniform grid (3D-DDA)", "kdtree": "kd-tree (SAH)", "bvh": "BVH (binned SAH)",
         "bvh4": "BVH4 (4-wide, SIMD)"}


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
    ax[1].set_ylabel("closest-hit throughput [Mrays/s, all threads]")
    ax[1].set_title("query cost, uniform scene (random rays)", fontsize=9)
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
    ax.set_ylabel("throughput [Mrays/s]")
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
    print(f"  wrote {out / '06_uniform.png'} and {out / '06_stadium.png'}")


if __name__ == "__main__":
    main()
