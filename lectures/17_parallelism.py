"""Lecture §17, "Параллельность": how a Monte Carlo renderer uses several cores.

Every pixel is an independent estimate, so path tracing is "embarrassingly parallel": the
image is split into tiles and threads take tiles from a shared queue. Two things decide how
close to N× the speed-up gets:

1. **Load balance.** Pixels cost very different amounts (a ray into the sky vs. a path that
   bounces ten times). Numba's default ``prange`` schedule gives each thread one contiguous
   block of iterations; with ``numba.set_parallel_chunksize`` threads instead take small
   chunks (here: one tile) as they finish, so no thread waits at the end of a pass.
2. **Granularity.** Tiny chunks balance best but pay a scheduling cost per chunk; big tiles
   balance worse. Tile order also keeps neighbouring rays (coherent, touching the same BVH
   nodes) on the same thread.

And one thing must *not* change: the image. raylab's random numbers are a hash of
(seed, pixel, sample index, dimension), so the image is bit-identical on 1 or 2 threads and for
every tile size — checked below.

The Cornell box costs about the same everywhere, so there the two schedules tie. The script
therefore also builds a scene with *uneven* per-pixel cost (:func:`uneven_scene`): an open-topped
white box seen from inside, the camera tilted up so that the top half of the image looks out
at the sky (one ray per sample) and the bottom half at the box's floor and walls (albedo 0.9,
no Russian roulette: paths bounce until they find the opening). Static scheduling hands the
cheap top half to one thread and the expensive bottom half to the other; dynamic scheduling
keeps both busy. The script counts the rays per sample of each half (deterministic: about 2 for
the sky with pt-mis, about 10 for the box) and from them the best speed-up a static split into
halves can reach on 2 threads (about 1.2x, against 2x for a dynamic one).

Timings are the best of several renders (``repeat``); on a busy machine they still vary, so the
script asserts only what does not depend on timing (identical images), and prints the rest.

Run: ``python lectures/17_parallelism.py [--fast] [--out DIR] [--seed S] [--integrator NAME]``.
Writes ``17_parallelism.png``: samples/s for 1 and 2 threads, samples/s on 2 threads against
tile size for the dynamic (one tile per chunk) and static (one block per thread) schedules, for
the Cornell box and for the uneven scene, and the uneven scene itself.
"""
# %% [markdown]
# # Lecture §17: parallelism
# Run as a script, or open as a notebook (jupytext percent format).

# %%
import pathlib

import numpy as np

from raylab.lecture import lecture_args

ROOT = pathlib.Path(__file__).resolve().parents[1]


# %%
def uneven_scene(size, target=(0.0, 1.05, -1.0)):
    """An open-topped white box seen from inside, looking up: cheap sky above, long paths below.

    ``target`` aims the camera: the default puts the rim across the middle of the image; a
    target high above sees only sky, one low in the box only the box (to measure each half's cost).
    """
    from raylab.materials import params as mat
    from raylab.scene import Scene
    sc = Scene(name="uneven-cost", width=size, height=size, max_depth=48, rr_depth=1 << 20)
    white = mat.diffuse(0.9)
    for m in ([[1, 0, 0, 0], [0, 0, 1, -1], [0, -1, 0, 0], [0, 0, 0, 1]],       # floor y = -1, facing +y
              [[0, 0, 1, -1], [0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1]],       # left wall x = -1, facing +x
              [[0, 0, -1, 1], [0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1]],        # right wall x = 1, facing -x
              [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, -1], [0, 0, 0, 1]],        # back wall z = -1, facing +z
              [[-1, 0, 0, 0], [0, 1, 0, 0], [0, 0, -1, 1], [0, 0, 0, 1]]):      # front wall z = 1, facing -z
        sc.add_rectangle(to_world=np.array(m, float), material=white)
    sc.set_environment((1.0, 0.95, 0.9))
    # from just below the rim, tilted up: the top half of the image sees the sky through the opening
    sc.look_at((0.0, 0.55, 0.95), target, up=(0.0, 1.0, 0.0), fov=70.0)
    return sc.freeze()


# %%
def measure(scene, integrator, spp, threads, seed, repeat, tile=16, chunk=None):
    """Best samples/s of ``repeat`` renders, and the image."""
    from raylab.render import render
    best, image = 0.0, None
    for _ in range(repeat):
        r = render(scene, integrator=integrator, spp=spp, threads=threads, seed=seed, tile=tile, chunk=chunk,
                   progress=False)
        best = max(best, r.samples / r.elapsed)
        image = r.image
    return best, image


# %%
def main(argv=None):
    args, out, plt = lecture_args(
        "Lecture §17: speed-up with threads, tile size and scheduling",
        argv,
        default_out=ROOT / "figures",
        fast_help="tiny image, few samples (seconds)",
        extra=[("--scene", dict(default="cornell")), ("--integrator", dict(default="pt-mis"))],
    )

    import numba

    from raylab.render import prepare_scene

    size, spp, repeat = (32, 16, 1) if args.fast else (128, 16, 3)
    tiles = (4, 16) if args.fast else (1, 4, 8, 16, 32, 64)
    threads2 = min(2, numba.config.NUMBA_NUM_THREADS)
    scene = prepare_scene(args.scene, width=size, height=size)
    print(f"§17 parallelism: {args.scene} {size}x{size}, {args.integrator}, {spp} spp")

    # 1. Threads: the same work on 1 and 2 threads, and the same image
    r1, img1 = measure(scene, args.integrator, spp, 1, args.seed, repeat)
    r2, img2 = measure(scene, args.integrator, spp, threads2, args.seed, repeat)
    same = np.array_equal(img1, img2)
    print(f"  1 thread : {r1 / 1e6:.3f} M samples/s")
    print(f"  {threads2} threads: {r2 / 1e6:.3f} M samples/s  speed-up {r2 / r1:.2f}x  "
          f"(images bit-identical: {same})")
    if not same:
        raise SystemExit("the image changed with the thread count: the renderer is not deterministic")

    # 2. Tile size and schedule on 2 threads, on the even Cornell box and on the uneven scene
    from raylab.image import tonemap_srgb
    uneven = prepare_scene(uneven_scene(size))
    results = {}
    for name, sc in ((args.scene, scene), ("uneven", uneven)):
        ref = None
        dyn, sta = [], []
        for t in tiles:
            rd, imd = measure(sc, args.integrator, spp, threads2, args.seed, repeat, tile=t)
            rs, ims = measure(sc, args.integrator, spp, threads2, args.seed, repeat, tile=t, chunk=0)
            ref = imd if ref is None else ref
            assert np.array_equal(imd, ref) and np.array_equal(ims, ref), "the image changed with the schedule"
            dyn.append(rd)
            sta.append(rs)
            print(f"  {name:8s} tile {t:>2}x{t:<2}: dynamic (chunk = 1 tile) {rd / 1e6:.3f} M/s, "
                  f"static (1 block per thread) {rs / 1e6:.3f} M/s, dynamic/static {rd / rs:.2f}")
        results[name] = (dyn, sta, ref)
    assert np.array_equal(results[args.scene][2], img1), "the image changed with the tile size"

    # the cost of each half, counted in rays (deterministic, unlike the timings)
    from raylab.render import render
    cost = {}
    for part, target in (("sky", (0.0, 6.0, -1.0)), ("box", (0.0, -1.0, -0.6))):
        r = render(uneven_scene(16, target), integrator=args.integrator, spp=spp, seed=args.seed, progress=False)
        cost[part] = r.rays / r.samples
    bound = (cost["sky"] + cost["box"]) / max(cost["sky"], cost["box"])
    print(f"  uneven scene: {cost['sky']:.2f} rays per sample where the camera sees the sky, {cost['box']:.2f} "
          f"where it sees the box; a static split into the top and bottom half can then reach at most "
          f"{bound:.2f}x on 2 threads, a dynamic one 2x")
    assert cost["box"] > 3 * cost["sky"], "the uneven scene should be uneven"

    fig, axs = plt.subplots(1, 4, figsize=(16, 3.6), gridspec_kw=dict(width_ratios=[0.8, 1.2, 1.2, 0.9]))
    a = axs[0]
    a.bar(["1 thread", f"{threads2} threads"], [r1 / 1e6, r2 / 1e6], color=["#888", "#3a7"])
    a.set_ylabel("M samples / s")
    a.set_title(f"{args.scene}: speed-up {r2 / r1:.2f}x\n(same image, best of {repeat})", fontsize=9)
    x = np.arange(len(tiles))
    for b, name in zip(axs[1:3], results):
        dyn, sta, _ = results[name]
        b.bar(x - 0.2, np.array(dyn) / 1e6, 0.4, color="tab:blue", label="dynamic: a tile per chunk")
        b.bar(x + 0.2, np.array(sta) / 1e6, 0.4, color="tab:orange", label="static: a block per thread")
        b.set_xticks(x, [f"{t}²" for t in tiles])
        b.set_xlabel("tile size (pixels)")
        b.set_ylabel("M samples / s")
        b.set_title(f"{name}, {threads2} threads (best of {repeat}):\ndynamic / static = "
                    + ", ".join(f"{d / s_:.2f}" for d, s_ in zip(dyn, sta)), fontsize=9)
        b.legend(fontsize=7, loc="lower right")
    axs[3].imshow(tonemap_srgb(results["uneven"][2]))
    axs[3].set_title(f"the uneven scene: sky above ({cost['sky']:.1f} rays/sample),\n"
                     f"box interior below ({cost['box']:.1f} rays/sample)", fontsize=9)
    axs[3].axis("off")
    fig.suptitle(f"§17 parallelism — {size}², {args.integrator}, {spp} spp (timings on a shared machine vary)",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    path = out / "17_parallelism.png"
    fig.savefig(path, dpi=90)
    print(f"wrote {path}")
    return {"rate_1": r1, "rate_2": r2, "tiles": tiles, "dynamic": dyn, "static": sta}


# %%
if __name__ == "__main__":
    main()
