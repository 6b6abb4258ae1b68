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

Run: ``python lectures/17_parallelism.py [--fast] [--out DIR] [--seed S] [--integrator NAME]``.
Writes ``17_parallelism.png``: samples/s for 1 and 2 threads, and samples/s on 2 threads against
tile size for the dynamic (one tile per chunk) and static (one block per thread) schedules.
"""
import pathlib

import numpy as np

from raylab.lecture import lecture_args

ROOT = pathlib.Path(__file__).resolve().parents[1]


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

    # 2. Tile size and schedule on 2 threads
    dyn, sta = [], []
    for t in tiles:
        rd, imd = measure(scene, args.integrator, spp, threads2, args.seed, repeat, tile=t)
        rs, ims = measure(scene, args.integrator, spp, threads2, args.seed, repeat, tile=t, chunk=0)
        assert np.array_equal(imd, img1) and np.array_equal(ims, img1)
        dyn.append(rd)
        sta.append(rs)
        print(f"  tile {t:>2}x{t:<2}: dynamic (chunk = 1 tile) {rd / 1e6:.3f} M/s, "
              f"static (1 block per thread) {rs / 1e6:.3f} M/s")

    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.4))
    a.bar(["1 thread", f"{threads2} threads"], [r1 / 1e6, r2 / 1e6], color=["#888", "#3a7"])
    a.set_ylabel("M samples / s")
    a.set_title(f"speed-up {r2 / r1:.2f}x (same image)")
    x = np.arange(len(tiles))
    b.bar(x - 0.2, np.array(dyn) / 1e6, 0.4, label="dynamic: a tile per chunk")
    b.bar(x + 0.2, np.array(sta) / 1e6, 0.4, label="static: a block per thread")
    b.set_xticks(x, [f"{t}²" for t in tiles])
    b.set_xlabel("tile size (pixels)")
    b.set_ylabel("M samples / s")
    b.set_title(f"{threads2} threads: tiles and scheduling")
    b.legend(fontsize=8, loc="lower right")
    fig.suptitle(f"§17 parallelism — {args.scene} {size}², {args.integrator}, {spp} spp", fontsize=10)
    fig.tight_layout()
    path = out / "17_parallelism.png"
    fig.savefig(path, dpi=90)
    print(f"wrote {path}")
    return {"rate_1": r1, "rate_2": r2, "tiles": tiles, "dynamic": dyn, "static": sta}


if __name__ == "__main__":
    main()
