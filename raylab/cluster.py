"""Renders and benchmarks split into tasks on a Dask ``distributed`` cluster (optional).

``pip install distributed`` (the ``dask`` extra) and a scheduler address, or a
``distributed.Client`` you made (a ``LocalCluster`` for one machine). Nothing else in raylab
needs it.

How a render is split
    **Per-pixel integrators and the iterative methods whose iterations share no state**
    (``ITERATION_SPLIT``: light tracing, BDPT, PT + LT) split into sample ranges: task k renders
    samples (or iterations) ``[first_k, first_k + n_k)`` of every pixel with the same seed
    (``render(first_sample=...)``), and returns its per-pixel sums, sums of squares, counts,
    non-finite counts and rays. Random numbers depend on (seed, pixel or path, sample index,
    dimension) only, so the merged image equals a local render of the same samples to float64
    rounding (the sums are added in another order), and is bit-identical between runs with the
    same split: the client adds the tasks' sums in task order, whichever worker finished first.

    **Methods that carry state between iterations** (PPM and SPPM shrink their radii, Metropolis
    methods keep chains, the irradiance cache grows) split into **independent runs**: task k
    runs the method for ``n_k`` iterations with seed ``seed + k·RUN_SEED_STRIDE``. Their images
    are averaged with weights n_k and their standard errors combined as for independent means.
    This is not the same estimator as one long run: each run is consistent (or unbiased) on its
    own, and a consistent method's bias is that of an ``n_k``-iteration run, not of the total.

A worker that dies mid-task loses nothing: the scheduler runs the task again elsewhere, and
since a task is a pure function of its range the result is the same and counted once.
"""
import math
import uuid

import numpy as np

ITERATION_SPLIT = frozenset({"lt", "bdpt", "pt-lt"})
RUN_SEED_STRIDE = 1_000_003


def _client(dask):
    """A ``distributed.Client`` from an address string, or the client given."""
    try:
        import distributed
    except ImportError:
        raise RuntimeError("--dask needs the 'distributed' package: pip install 'raylab[dask]'") from None
    if isinstance(dask, distributed.Client):
        return dask, False
    return distributed.Client(dask), True


def split(total, tasks):
    """``tasks`` ranges (first, count) covering ``[0, total)`` as evenly as possible, none empty."""
    total, tasks = int(total), int(tasks)
    if total < 1 or tasks < 1:
        raise ValueError(f"split: need total >= 1 and tasks >= 1, got {total} and {tasks}")
    tasks = min(tasks, total)
    edges = [total * k // tasks for k in range(tasks + 1)]
    return [(edges[k], edges[k + 1] - edges[k]) for k in range(tasks)]


def splits_by_samples(integrator):
    """True if ``integrator`` splits into sample ranges (exactly), False if into independent runs."""
    from raylab.integrators import registry
    return registry.get(integrator).kind == "pixel" or integrator in ITERATION_SPLIT


def render_range(scene, integrator, first, count, total, seed, opts):
    """One task: ``count`` samples (iterations) from ``first`` of a ``total``-sample render, or
    (``first`` None) an independent run of ``count`` iterations with ``seed``. Returns arrays only,
    so nothing raylab-specific crosses the wire."""
    from raylab.render import render
    kw = dict(opts)
    kw.update(spp=int(count), seed=int(seed), progress=False)
    if first is not None:
        kw.update(first_sample=int(first), sampler_spp=int(total), keep_film=True)
    res = render(scene, integrator=integrator, **kw)
    out = dict(elapsed=float(res.elapsed), compile_time=float(res.compile_time), samples=int(res.samples),
               rays=int(res.rays), iterations=int(res.iterations))
    if first is not None:
        f = res.extras["film"]
        out.update(acc_sum=f.acc_sum, acc_sq=f.acc_sq, counts=f.counts, acc_bad=f.acc_bad, acc_rays=f.acc_rays,
                   frame_means=np.array(f.frame_means) if f.frame_means else None, film_rays=int(f.rays),
                   width=f.width, height=f.height)
    else:
        out.update(image=np.asarray(res.image), stderr=np.asarray(res.stderr))
    return out


def merge_ranges(parts):
    """The image and standard error of sample-range tasks, their sums added in task order."""
    from raylab.film import Film
    p0 = parts[0]
    film = Film(p0["width"], p0["height"])
    for p in parts:
        film.acc_sum += p["acc_sum"]
        film.acc_sq += p["acc_sq"]
        film.counts += p["counts"]
        film.acc_bad += p["acc_bad"]
        film.acc_rays += p["acc_rays"]
        film.rays += p["film_rays"]
        if p["frame_means"] is not None:
            film.frame_means.extend(p["frame_means"])
    image, stderr, spp, bad = film.estimate()
    return image, stderr, spp, bad


def merge_runs(parts):
    """The iteration-weighted mean of independent runs and its standard error."""
    w = np.array([max(p["iterations"], 1) for p in parts], np.float64)
    w /= w.sum()
    image = sum(wk * p["image"] for wk, p in zip(w, parts))
    stderr = np.sqrt(sum((wk * p["stderr"]) ** 2 for wk, p in zip(w, parts)))
    return image, stderr


class ClusterRender:
    """What :func:`render` returns: the merged image and how the work was split."""

    def __init__(self, image, stderr, spp, parts, mode, wall):
        self.image, self.stderr, self.spp = image, stderr, spp
        self.mode = mode                  # "samples" or "runs"
        self.tasks = len(parts)
        self.wall = wall                  # client seconds from submission to merged image
        self.elapsed = max(p["elapsed"] for p in parts)
        self.task_seconds = [p["elapsed"] + p["compile_time"] for p in parts]
        self.samples = sum(p["samples"] for p in parts)
        self.rays = sum(p["rays"] for p in parts)
        self.bad_samples = int(sum(int(np.sum(p["acc_bad"])) for p in parts if "acc_bad" in p))


def render(scene, integrator="pt-mis", spp=None, seed=0, dask=None, tasks=None, retries=2, **opts):
    """Render ``scene`` (a built-in name or an XML path: workers load it themselves) with ``spp``
    samples per pixel (iterations, for an iterative method) split into ``tasks`` tasks (default:
    twice the cluster's worker threads) on the Dask cluster ``dask`` (address or Client).

    ``opts`` go to every task's :func:`raylab.render.render` (width, height, sampler, threads,
    integrator options...). A time or error budget cannot be split reproducibly: give ``spp``.
    """
    import time

    from raylab.integrators import registry
    if not isinstance(scene, str):
        raise TypeError("cluster.render: give the scene as a built-in name or an XML path, which every worker "
                        f"loads itself; got {type(scene).__name__}")
    for bad in ("time", "rel_error", "adaptive"):
        if opts.get(bad):
            raise ValueError(f"--dask splits a render by samples: give --spp, not {bad.replace('_', '-')}")
        opts.pop(bad, None)
    registry.get(integrator)
    if spp is None:
        from raylab.scene import load
        spp = int(load(scene).settings.get("spp") or 16)
    client, owned = _client(dask)
    try:
        if tasks is None:
            tasks = max(1, 2 * sum(client.nthreads().values()))
        by_samples = splits_by_samples(integrator)
        ranges = split(spp, tasks)
        call = uuid.uuid4().hex
        t0 = time.perf_counter()
        futures = []
        for k, (first, count) in enumerate(ranges):
            args = (scene, integrator, first, count, spp, seed, opts) if by_samples else \
                (scene, integrator, None, count, spp, seed + k * RUN_SEED_STRIDE, opts)
            # a key of this call alone: Dask returns the stored result of a key it already holds
            futures.append(client.submit(render_range, *args, key=f"raylab-render-{integrator}-{k}-{call}",
                                         retries=retries, pure=False))
        parts = client.gather(futures)        # in submission order: the merge order is fixed
        wall = time.perf_counter() - t0
    finally:
        if owned:
            client.close()
    if by_samples:
        image, stderr, spp_img, bad = merge_ranges(parts)
        if int(bad.sum()):
            import warnings
            from raylab.film import bad_sample_message
            warnings.warn(f"cluster render: {bad_sample_message(bad)}", RuntimeWarning, stacklevel=2)
        return ClusterRender(image, stderr, spp_img, parts, "samples", wall)
    image, stderr = merge_runs(parts)
    return ClusterRender(image, stderr, None, parts, "runs", wall)


def bench_point(scene, integ, kind, budget, seed, w, h, threads, sampler, opts):
    """One benchmark task: render and return the image and what ``suite._point`` needs."""
    from raylab.render import render
    kw = dict(spp=budget) if kind == "spp" else dict(time=budget)
    res = render(scene, integrator=integ, width=w, height=h, seed=int(seed), threads=threads, sampler=sampler,
                 progress=False, **kw, **opts)
    warm = render(scene, integrator=integ, spp=1, width=8, height=8, seed=0, threads=threads, sampler=sampler,
                  progress=False, **opts)
    return res._replace(extras={k: v for k, v in res.extras.items() if k != "film"}), float(warm.compile_time)


def run_points(client, jobs, retries=2):
    """Submit benchmark jobs (tuples of :func:`bench_point`'s arguments) and return their results in
    job order."""
    call = uuid.uuid4().hex
    futures = [client.submit(bench_point, *job, key=f"raylab-bench-{k}-{call}", retries=retries, pure=False)
               for k, job in enumerate(jobs)]
    return client.gather(futures)


def overhead(client, n=20):
    """Seconds per task of an empty task's round trip (the per-task overhead of the cluster)."""
    import time
    t0 = time.perf_counter()
    client.gather([client.submit(math.sqrt, float(k), pure=False) for k in range(n)])
    return (time.perf_counter() - t0) / n
