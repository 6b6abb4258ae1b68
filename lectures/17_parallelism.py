"""Lecture §17, "Параллельность": how a Monte Carlo renderer uses several cores.

Every pixel is an independent estimate, so path tracing is "embarrassingly parallel": the
image is split into tiles and threads take tiles from a shared queue. Two things decide how
close to N× the speed-up gets:

1. **Load balance.** Pixels cost very different amounts (a ray into the sky vs. a path that
   bounces ten times). Numba's default ``prange`` schedule gives each thread one contiguous
   block of iterations; raylab's path tracers instead run a work queue
   (:func:`raylab._jit.parallel_blocks`): each thread takes the next chunk of pixels (here: one
   tile) when it finishes the last, so no thread waits at the end of a pass.
2. **Granularity.** Tiny chunks balance best, and each costs a scheduling step (here one
   atomic add, so even a chunk of one pixel is cheap; a queue served from Python paid 90 %
   there); big tiles balance worse. Tile order also keeps neighbouring rays (coherent, touching the same BVH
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
keeps both busy.

How much each schedule can gain is measured without a clock: the film counts the rays every
pixel traced (``Film.acc_rays``), and :func:`schedule_speedup` replays both schedules on those
counts — the static split gives each thread one contiguous half of the tile-ordered pixels, the
dynamic one hands the next tile to whichever thread has done the least work so far. On the
uneven scene the busiest thread of the static split traces most of the rays (a speed-up bound of
about 1.1x on 2 threads), while the dynamic schedule stays within a few per cent of 2x; on the
Cornell box both are close to 2x. Those bounds are asserted (they depend on the seed only), and
drawn over the measured speed-ups. Measured on a 2-core machine (numba 0.68; 128², 16 spp, best
of 3): 1.88x on the Cornell box with either schedule, and on the uneven scene about 1.95x with
the work queue against 1.1x static — both at their ray-count bounds, at every tile size from 1²
to 64² (the queue's counter is an atomic add in compiled code, so a chunk of one pixel costs no
more than a tile). Numba's own ``prange`` with ``set_parallel_chunksize``, which this lecture
measured before, reached about 1.4x there with *either* schedule: it did not make the threads
take chunks as they finished.

Timings are the best of several renders (``repeat``); on a busy machine they still vary, so the
script asserts only what does not depend on timing (identical images, the ray-count bounds),
and prints the rest.

Run: ``python lectures/17_parallelism.py [--fast] [--out DIR] [--seed S] [--integrator NAME]``.
Writes ``17_parallelism.png``: samples/s for 1 and 2 threads, the 2-thread speed-up against
tile size for the dynamic (one tile per chunk) and static (one block per thread) schedules, for
the Cornell box and for the uneven scene, with the speed-up bound of each schedule from the ray
counts; the uneven scene itself and its rays per pixel.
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
    """Best samples/s of ``repeat`` renders, the image, and the rays each pixel traced."""
    from raylab.render import render
    best, image = 0.0, None
    for _ in range(repeat):
        r = render(scene, integrator=integrator, spp=spp, threads=threads, seed=seed, tile=tile, chunk=chunk,
                   progress=False, keep_film=True)
        best = max(best, r.samples / r.elapsed)
        image = r.image
    return best, image, r.extras["film"].acc_rays


# %%
def schedule_speedup(cost, tile, threads, static):
    """The speed-up over one thread that a schedule reaches if a pixel's time is its ray count.

    ``cost`` holds the rays of each pixel in the order the renderer visits them (tiles of
    ``tile``² pixels, :func:`raylab.schedule.tile_order`). The static schedule (Numba's default
    ``prange`` split) gives thread k the k-th contiguous block of pixels; the dynamic one (the
    work queue, one tile a chunk) gives each tile, in order, to the thread that has
    done the least work so far — greedy list scheduling. Either way the render takes as long as
    its busiest thread: the bound is total work / busiest thread's work.
    """
    cost = np.asarray(cost, dtype=np.float64)
    if static:
        work = [b.sum() for b in np.array_split(cost, threads)]
    else:
        work = np.zeros(threads)
        chunk = max(1, tile * tile)
        for start in range(0, len(cost), chunk):
            work[np.argmin(work)] += cost[start:start + chunk].sum()
    return cost.sum() / max(work)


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
    r1, img1, _ = measure(scene, args.integrator, spp, 1, args.seed, repeat)
    r2, img2, _ = measure(scene, args.integrator, spp, threads2, args.seed, repeat)
    same = np.array_equal(img1, img2)
    print(f"  1 thread : {r1 / 1e6:.3f} M samples/s")
    print(f"  {threads2} threads: {r2 / 1e6:.3f} M samples/s  speed-up {r2 / r1:.2f}x  "
          f"(images bit-identical: {same})")
    if not same:
        raise SystemExit("the image changed with the thread count: the renderer is not deterministic")

    # 2. Tile size and schedule on 2 threads, on the even Cornell box and on the uneven scene
    from raylab.image import tonemap_srgb
    from raylab.schedule import tile_order
    uneven = prepare_scene(uneven_scene(size))
    results = {}
    for name, sc in ((args.scene, scene), ("uneven", uneven)):
        ref = None
        dyn, sta, bounds = [], [], []
        for t in tiles:
            rd, imd, rays = measure(sc, args.integrator, spp, threads2, args.seed, repeat, tile=t)
            rs, ims, _ = measure(sc, args.integrator, spp, threads2, args.seed, repeat, tile=t, chunk=0)
            ref = imd if ref is None else ref
            assert np.array_equal(imd, ref) and np.array_equal(ims, ref), "the image changed with the schedule"
            cost = rays[tile_order(size, size, t)]
            bd, bs = (schedule_speedup(cost, t, 2, static) for static in (False, True))
            dyn.append(rd)
            sta.append(rs)
            bounds.append((bd, bs))
            print(f"  {name:8s} tile {t:>2}x{t:<2}: dynamic (chunk = 1 tile) {rd / 1e6:.3f} M/s, "
                  f"static (1 block per thread) {rs / 1e6:.3f} M/s, dynamic/static {rd / rs:.2f}; "
                  f"from the rays per pixel, 2 threads can reach {bd:.2f}x dynamic, {bs:.2f}x static")
        results[name] = (dyn, sta, ref, bounds, rays)
    assert np.array_equal(results[args.scene][2], img1), "the image changed with the tile size"
    # the schedules' bounds at 16² tiles (ray counts, so the seed decides them, not the machine)
    k16 = tiles.index(16)
    (ud, us), (cd, cs) = results["uneven"][3][k16], results[args.scene][3][k16]
    assert us < 1.5 and ud > 1.9, f"uneven scene: static should waste a thread, dynamic not ({us:.2f}, {ud:.2f})"
    assert cd > 1.9 and cs > 1.7, f"{args.scene}: both schedules should balance an even scene ({cs:.2f}, {cd:.2f})"

    # the cost of each half, counted in rays (deterministic, unlike the timings)
    rays_px = results["uneven"][4].reshape(size, size) / spp
    cost = {"sky": rays_px[: size // 8].mean(), "box": rays_px[-size // 8:].mean()}
    print(f"  uneven scene: {cost['sky']:.2f} rays per sample where the camera sees the sky, {cost['box']:.2f} "
          f"where it sees the box; at 16² tiles a static split reaches at most {us:.2f}x on 2 threads, "
          f"a dynamic one {ud:.2f}x")
    assert cost["box"] > 3 * cost["sky"], "the uneven scene should be uneven"

    # speed-ups are measured against one thread on the same scene, so the bounds share the axis
    one = {args.scene: r1, "uneven": measure(uneven, args.integrator, spp, 1, args.seed, repeat)[0]}
    fig, axs = plt.subplots(1, 5, figsize=(19, 3.8), gridspec_kw=dict(width_ratios=[0.7, 1.2, 1.2, 0.8, 0.95]))
    a = axs[0]
    a.bar(["1 thread", f"{threads2} threads"], [r1 / 1e6, r2 / 1e6], color=["#888", "#3a7"])
    a.set_ylabel("M samples / s")
    a.set_title(f"{args.scene}: speed-up {r2 / r1:.2f}x\n(same image, best of {repeat})", fontsize=9)
    x = np.arange(len(tiles))
    for b, name in zip(axs[1:3], results):
        dyn, sta, _, bnd, _ = results[name]
        b.bar(x - 0.2, np.array(dyn) / one[name], 0.4, color="tab:blue", label="dynamic: a tile per chunk")
        b.bar(x + 0.2, np.array(sta) / one[name], 0.4, color="tab:orange", label="static: a block per thread")
        bnd = np.array(bnd)
        b.plot(x - 0.2, bnd[:, 0], "v", color="navy", ms=7, label="dynamic's bound (ray counts)")
        b.plot(x + 0.2, bnd[:, 1], "v", color="saddlebrown", ms=7, label="static's bound (ray counts)")
        b.axhline(threads2, color="k", lw=0.6, ls=":")
        b.set_xticks(x, [f"{t}²" for t in tiles])
        b.set_ylim(0, threads2 * 1.6)
        b.set_xlabel("tile size (pixels)")
        b.set_ylabel(f"speed-up over 1 thread ({threads2} threads)")
        b.set_title(f"{name} (best of {repeat}): measured dynamic / static =\n"
                    + ", ".join(f"{d / s_:.2f}" for d, s_ in zip(dyn, sta)), fontsize=9)
        b.legend(fontsize=7, loc="upper left", ncol=2)
    axs[3].imshow(tonemap_srgb(results["uneven"][2]))
    axs[3].set_title("the uneven scene: the sky above,\nthe inside of a white box below", fontsize=9)
    axs[3].axis("off")
    im = axs[4].imshow(rays_px, cmap="magma")
    axs[4].axhline(size / 2 - 0.5, color="c", lw=1, ls="--")
    axs[4].set_title(f"rays per sample: {cost['sky']:.1f} (sky), {cost['box']:.1f} (box);\n"
                     f"the dashed line splits the static halves", fontsize=9)
    axs[4].axis("off")
    fig.colorbar(im, ax=axs[4], fraction=0.046, pad=0.03, label="rays per sample")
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
