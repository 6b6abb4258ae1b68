"""The progressive, parallel render driver (lecture §9 and §17).

:func:`render` runs an integrator (``raylab.integrators.registry``) progressively: a
per-pixel pass in passes over the image, or an iterative method (light tracing, BDPT, ...)
iteration by iteration. The film (:mod:`raylab.film`) keeps, per pixel, the float64 sum and sum
of squares of its samples (or of the iteration estimates) and their count — nothing per sample.
From these every render reports its mean image, its standard-error image and its per-pixel
sample counts, and the schedule (:mod:`raylab.schedule`) stops it

* at a sample count (``spp``),
* at a time budget (``time``, checked between passes; passes are sized from the measured rate
  so that one takes about ``pass_seconds``), or
* at a target relative error (``rel_error``, the lecture's σ rule applied to the image: stop
  when the mean over non-black pixel channels of σ/mean is below the target; see
  :func:`mean_relative_error`),

whichever comes first when several are given. Optional adaptive sampling spends the samples of
later passes where σ/mean is high (:func:`adaptive_allocation`).

Parallelism (§17)
-----------------
A pass is one call of the integrator's parallel loop over a list of pixel ids ordered tile by
tile (16×16 by default, :func:`tile_order`), so neighbouring iterations trace coherent rays.
A pass is a work queue (:func:`raylab._jit.parallel_blocks`): threads take the next block of
``chunk`` pixels (one tile by default; 0: one block per thread) as they finish, so a thread
whose pixels are cheap (sky) takes more of them than one whose pixels are expensive (glass).
Every pixel's samples are numbered by the pixel's own counter and the random
numbers depend on (seed, pixel, sample index, dimension) only, so the image is bit-identical
whatever the thread count, tile size or pass schedule (for adaptive sampling: as long as the
schedule is fixed, i.e. when it stops at a sample count alone).

Iterative methods parallelise inside ``iterate`` (light paths in fixed chunks, their splats
recorded per chunk and added in chunk order, :mod:`raylab.film`), so they are bit-identical
for a seed at any thread count too.

Memory: per-pixel state only — the film's accumulators (104 bytes a pixel,
``raylab.film.FILM_BYTES_PER_PIXEL``) and the tile order (8), plus a pass's list of pixel ids and
their start indices; nothing per sample. The peak, with the mean and standard-error images, is
about ``raylab.film.PEAK_BYTES_PER_PIXEL`` = 232 bytes a pixel; a film whose peak would exceed
the available memory is refused before anything is allocated (``check_film_memory``), with the
amount in the message. The integrator's own state (splat records, photon maps) comes on top.
"""
import dataclasses
import math
import os
import sys
import time as _time
import warnings
from typing import NamedTuple

import numba
import numpy as np

from raylab import _prewarm
from raylab._jit import cache_is_cold, cold_compile_estimate, record_cold_compile, set_threads
from raylab.film import (PEAK_BYTES_PER_PIXEL, Film, bad_sample_message, check_film_memory,  # noqa: F401
                         finish_accumulators, format_bytes, mean_relative_error)
from raylab.integrators import registry
from raylab.integrators.common import scene_features
from raylab.progress import Progress
from raylab.schedule import (ADAPTIVE_PRIOR, MIN_SPP_FOR_ERROR, PASS_SECONDS, PROBE_SAMPLES,  # noqa: F401
                             Schedule, adaptive_allocation, neighbour_mean, tile_order)

DEFAULT_SPP = 16
"""Samples per pixel when neither the call nor the scene's settings give a stopping rule."""


class RenderResult(NamedTuple):
    """What :func:`render` returns.

    Attributes
    ----------
    image : (H, W, 3) float64
        Mean of each pixel's samples (linear RGB, row 0 at the top).
    stderr : (H, W, 3) float64
        Standard error of that mean, σ = sqrt(D / n) with D the sample variance (lecture §9);
        0 where it is undefined (pixels with fewer than 2 samples).
    spp : (H, W) int64
        Samples taken per pixel.
    elapsed : float
        Rendering seconds, excluding ``compile_time`` and scene loading.
    compile_time : float
        Seconds of the first, one-sample call of the pass: the Numba compile, or loading it from
        the cache.
    samples : int
        Total samples taken.
    bad_samples : int
        Non-finite samples (counted per pixel in ``bad``, each taken as a zero sample).
    integrator : str
    settings : dict
        What was rendered: scene, size, depths, sampler, seed, threads, stopping rule, ...
    bad : (H, W) int64
        Non-finite samples per pixel.
    rel_error : float
        Final mean relative standard error (:func:`mean_relative_error`); NaN if some pixel has
        fewer than 2 samples.
    passes : int
        Number of passes (calls of the integrator's pass, adaptive sub-passes included), or of
        iterations for an iterative method.
    rays : int
        Rays traced (closest-hit and shadow rays) for the samples taken.
    iterations : int
        Iterations of an iterative method (0 for per-pixel passes); ``samples`` is then
        iterations × pixels.
    batch_means : (K, 3) float64 or None
        The image mean of each of the K iterations of an iterative method (``Film.frame_means``):
        ``batch_means.std(0, ddof=1) / sqrt(K)`` is the standard error of the image mean.
    extras : dict
        What an iterative method reports beyond the image (its ``extras(ctx, state)``), e.g.
        BDPT's per-strategy images under ``"pyramid"``.
    """
    image: np.ndarray
    stderr: np.ndarray
    spp: np.ndarray
    elapsed: float
    compile_time: float
    samples: int
    bad_samples: int
    integrator: str
    settings: dict
    bad: np.ndarray
    rel_error: float
    passes: int
    rays: int = 0
    iterations: int = 0
    batch_means: np.ndarray = None
    extras: dict = None


class RenderContext(NamedTuple):
    """What an integrator's ``make_params`` / ``init_state`` / ``iterate`` see of a render.

    frozen : FrozenScene (after the overrides)   arrays : its SceneArrays   cam : Camera
    smp : Sampler   params : the integrator's parameters   film : raylab.film.Film
    seed : int   integrator : str (the registered name)
    first_sample : int (the first sample / iteration number of this render: ``render(first_sample=)``)
    """
    frozen: object
    arrays: object
    cam: object
    smp: object
    params: object
    film: object
    seed: int
    integrator: str
    first_sample: int = 0


# ---------------------------------------------------------------------------------------------
# Scene preparation
# ---------------------------------------------------------------------------------------------

def _check_int(name, v, lo, allow_none=True):
    if v is None and allow_none:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) and not (isinstance(v, float) and v.is_integer()):
        raise ValueError(f"{name} must be an integer, got {v!r}")
    v = int(v)
    if v < lo:
        raise ValueError(f"{name} must be >= {lo}, got {v}")
    return v


def _check_positive(name, v):
    if v is None:
        return None
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {v!r}") from None
    if isinstance(v, bool) or not (math.isfinite(f) and f > 0.0):
        raise ValueError(f"{name} must be a positive finite number, got {v!r}")
    return f


def _replace(obj, **changes):
    if hasattr(obj, "_replace"):
        return obj._replace(**changes)
    if dataclasses.is_dataclass(obj):
        return dataclasses.replace(obj, **changes)
    fields = {k: getattr(obj, k) for k in ("arrays", "camera", "settings", "name", "source")}
    fields.update(changes)
    return type(obj)(**fields)


def resize_camera(cam, width, height, settings=None):
    """The camera ``cam`` rendering ``width`` × ``height`` pixels with the same field of view.

    The same aspect ratio keeps both tangents. Otherwise the field of view is kept along the
    scene's ``fov_axis`` when ``settings`` records ``fov`` and ``fov_axis`` (as Mitsuba does when
    the film changes), and along x otherwise (``raylab.scene.resize_camera``: Mitsuba's default
    axis, which every loaded camera stores as ``tan_half_x``).
    """
    from raylab.camera import fov_x_degrees
    from raylab.scene import resize_camera as resize_keep_x
    W0, H0 = int(cam.width), int(cam.height)
    if width * H0 == height * W0:
        return cam._replace(width=width, height=height)
    settings = settings or {}
    fov, axis = settings.get("fov"), settings.get("fov_axis")
    if fov is None or axis is None:
        return resize_keep_x(cam, width, height)
    tx = math.tan(math.radians(fov_x_degrees(float(fov), width, height, axis)) / 2)
    return cam._replace(width=width, height=height, tan_half_x=tx, tan_half_y=tx * height / width)


def prepare_scene(scene, width=None, height=None, max_depth=None, rr_depth=None):
    """A ``FrozenScene`` from a built-in name, a Mitsuba XML path, a ``Scene`` builder or a
    ``FrozenScene``, with the given overrides applied.

    A width or height override rebuilds the camera with the same field of view
    (:func:`resize_camera`); giving only one of them keeps the aspect ratio. ``max_depth`` and
    ``rr_depth`` overrides go into ``settings``.
    """
    width = _check_int("width", width, 1)
    height = _check_int("height", height, 1)
    max_depth = _check_int("max_depth", max_depth, -1)
    if max_depth == 0:
        raise ValueError("max_depth must be -1 (no limit) or >= 1, got 0")
    rr_depth = _check_int("rr_depth", rr_depth, 1)
    if isinstance(scene, (str, os.PathLike)):
        from raylab.scene import load
        frozen = load(os.fspath(scene))
    elif hasattr(scene, "arrays") and hasattr(scene, "camera"):
        frozen = scene
    elif hasattr(scene, "freeze"):
        frozen = scene.freeze()
    else:
        raise ValueError(f"render: scene must be a built-in name, a Mitsuba XML path, a Scene or a "
                         f"FrozenScene, got {type(scene).__name__}")
    cam = frozen.camera
    if cam is None:
        raise ValueError(f"render: scene {getattr(frozen, 'name', '?')!r} has no camera")
    settings = dict(frozen.settings or {})
    changes = {}
    if width is not None or height is not None:
        W0, H0 = int(cam.width), int(cam.height)
        if width is None:
            width = max(1, round(height * W0 / H0))
        if height is None:
            height = max(1, round(width * H0 / W0))
        if (width, height) != (W0, H0):
            changes["camera"] = resize_camera(cam, width, height, settings)
    settings["width"] = width if width is not None else int(cam.width)
    settings["height"] = height if height is not None else int(cam.height)
    if max_depth is not None:
        settings["max_depth"] = max_depth
    if rr_depth is not None:
        settings["rr_depth"] = rr_depth
    changes["settings"] = settings
    return _replace(frozen, **changes)


def check_clip_planes(frozen):
    """Warn when the camera's clip planes cut away everything: the near plane beyond the farthest
    corner of the scene's bounds, or the far plane before the nearest one (measured along the
    view direction, as the planes are). Such a camera renders a black image (or only the
    environment); the usual cause is a scene scaled down (or up) without its ``near_clip`` /
    ``far_clip``. Returns the warning text or None.
    """
    cam, arrays = frozen.camera, frozen.arrays
    lo, hi = getattr(arrays, "bounds_lo", None), getattr(arrays, "bounds_hi", None)
    if cam is None or lo is None or not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))) or np.any(lo > hi):
        return None
    corners = np.array([[(lo, hi)[i >> k & 1][k] for k in range(3)] for i in range(8)])
    z = (corners - np.asarray(cam.origin)) @ np.asarray(cam.forward)
    src = getattr(frozen, "source", None) or getattr(frozen, "name", None) or "scene"
    msg = None
    if z.max() < cam.near:
        msg = (f"{src}: the camera's near clip {cam.near:g} is larger than the distance to everything in the "
               f"scene (at most {z.max():.3g} along the view direction): the image will be black; expected "
               f"near_clip below {z.max():.3g} (scale it with the scene)")
    elif z.min() > cam.far:
        msg = (f"{src}: the camera's far clip {cam.far:g} is smaller than the distance to anything in the scene "
               f"(at least {z.min():.3g} along the view direction): the image will be black; expected far_clip "
               f"above {z.min():.3g}")
    if msg is not None:
        warnings.warn(msg, RuntimeWarning, stacklevel=3)
    return msg


# ---------------------------------------------------------------------------------------------
# The driver
# ---------------------------------------------------------------------------------------------

def render(scene, integrator="pt-mis", spp=None, time=None, rel_error=None, seed=0, threads=None,
           width=None, height=None, max_depth=None, rr_depth=None, sampler="independent", adaptive=False,
           progress=True, *, tile=16, chunk=None, pass_seconds=PASS_SECONDS, min_spp=MIN_SPP_FOR_ERROR,
           first_sample=0, sampler_spp=None, keep_film=False, **opts):
    """Render ``scene`` with ``integrator`` progressively until a stopping rule is met.

    Parameters
    ----------
    scene : str, path, Scene or FrozenScene
        A built-in scene name or a Mitsuba XML file (``raylab.scene.load``), or a scene object.
    integrator : str
        A registered name (``raylab.integrators.registry.names()``).
    spp : int, optional
        Stop after this many samples per pixel (with ``adaptive``: this many on average); for
        an iterative method (``registry.get(name).spp_means``), after this many iterations.
    time : float, optional
        Stop after this many seconds of rendering (compile time excluded), checked between
        passes; every pixel gets at least one sample.
    rel_error : float, optional
        Stop when :func:`mean_relative_error` ≤ ``rel_error``, checked after full passes once
        every pixel has ``min_spp`` samples. With none of the three, the scene's
        ``settings["spp"]`` (else 16) is used.
    seed : int
        Seed of the sampler; the same seed gives the same image on any number of threads.
    threads : int, optional
        Numba threads (default: all); restored afterwards.
    width, height : int, optional
        Film size override; the camera keeps its field of view.
    max_depth, rr_depth : int, optional
        Path-length and Russian-roulette overrides (Mitsuba conventions), else the scene's.
    sampler : str
        ``raylab.sampling.sampler.SAMPLER_NAMES``: independent, stratified, halton, sobol.
    adaptive : bool
        After a base of min(8, spp/4) (at least 2) samples per pixel, give each pass's samples
        to the pixels with the largest relative error (:func:`adaptive_allocation`).
    progress : bool
        Show a progress bar on stderr (:class:`raylab.progress.Progress`).
    tile : int
        Tile edge in pixels for the pixel order (0: scanlines).
    chunk : int, optional
        Pixels a thread takes at a time (``numba.set_parallel_chunksize``, which the passes'
        work queue reads); default one tile, 0 is the static split into one block per thread.
    pass_seconds : float
        Target duration of a pass.
    min_spp : int
        Samples per pixel before the relative-error rule applies.
    first_sample : int
        Number the samples of every pixel from here (an iterative method: its iterations), so a
        render of ``spp`` samples from ``first_sample`` is one range of a longer render, as
        :mod:`raylab.cluster` splits one across machines.
    sampler_spp : int, optional
        The sample count the sampler is built for (a stratified sampler's strata): the whole
        render's, when this one is a range of it.
    keep_film : bool
        Put the film (per-pixel sums, sums of squares and counts) in ``extras["film"]``.
    **opts
        Options of the integrator (e.g. ``distance`` for ``ao``); unknown ones are an error.

    Returns
    -------
    RenderResult

    Notes
    -----
    The driver is the same for both kinds of integrator (``raylab.integrators.registry``): it
    prepares a :class:`RenderContext`, runs the compile probe, then steps until the
    :class:`raylab.schedule.Schedule` says stop — a per-pixel pass over a tile-ordered pixel
    list, or one or more ``iterate`` calls each committed to the film as one batch.

    A pixel's samples are numbered 0, 1, 2, ... by its own counter, and each pass adds samples
    to a list of distinct pixels, so the result depends on the seed and the per-pixel counts
    only. Non-finite samples are not added to the image: they count as zeros and are reported
    by a ``RuntimeWarning`` and in ``RenderResult.bad``. Lecture §9 (accumulators, σ, the
    stopping rule) and §17 (parallel tiles).
    """
    t_setup = _time.perf_counter()
    integ = registry.get(integrator)
    spp = _check_int("spp", spp, 1)
    time_budget = _check_positive("time", time)
    rel_error = _check_positive("rel_error", rel_error)
    seed = _check_int("seed", seed, 0, allow_none=False)
    tile = _check_int("tile", tile, 0, allow_none=False)
    chunk = _check_int("chunk", chunk, 0)
    pass_seconds = _check_positive("pass_seconds", pass_seconds)
    min_spp = _check_int("min_spp", min_spp, 2, allow_none=False)
    if adaptive and integ.kind != "pixel":
        raise ValueError(f"render: adaptive sampling needs a per-pixel integrator; {integrator!r} is "
                         f"iterative ({integ.spp_means})")
    # a cold start: a helper process compiles part of the kernels while the scene is built
    helper = _prewarm.start(integrator, builds_scene=not hasattr(scene, "arrays"), threads=threads)
    try:
        frozen = prepare_scene(scene, width, height, max_depth, rr_depth)
        cam = frozen.camera
        try:
            check_film_memory(cam.width, cam.height)
        except ValueError as e:
            src = getattr(frozen, "source", None) or getattr(frozen, "name", None)
            if width is not None or height is not None:
                raise ValueError(f"{src}: {e} (the size set by the width/height override)") from None
            film = ' <film type="hdrfilm">:' if str(src).lower().endswith(".xml") else ""
            raise ValueError(f"{src}:{film} {e}") from None
        check_clip_planes(frozen)
        if spp is None and time_budget is None and rel_error is None:
            spp = _check_int("scene spp", frozen.settings.get("spp") or DEFAULT_SPP, 1)

        from raylab.sampling.sampler import make_sampler
        first_sample = _check_int("first_sample", first_sample, 0, allow_none=False)
        smp = make_sampler(sampler, seed=seed, spp=sampler_spp or (spp if spp is not None else 1))
        user_opts = dict(opts)
        full_opts = dict(user_opts, max_depth=max_depth, rr_depth=rr_depth, features=scene_features(frozen))
        params = integ.make_params(frozen, full_opts)
        film = Film(int(cam.width), int(cam.height))
        ctx = RenderContext(frozen, frozen.arrays, cam, smp, params, film, seed, integrator, first_sample)
    except BaseException:
        if helper is not None:
            helper.cancel()
        raise
    setup_time = _time.perf_counter() - t_setup
    prev_threads = numba.get_num_threads()
    prev_chunk = None
    try:
        n_threads = set_threads(threads)
        prev_chunk = numba.set_parallel_chunksize(tile * tile if chunk is None and tile else (chunk or 0))
        # a pass run by raylab._jit.parallel_blocks names its compiled kernel
        kernel = None
        if integ.kind == "pixel":
            pick = getattr(integ.render_pass, "kernel_for", None)
            kernel = pick(ctx.params) if pick else getattr(integ.render_pass, "kernel", integ.render_pass)
        cold = cache_is_cold(kernel)
        if cold and progress:   # the first render of this version of raylab: say why it is silent for a while
            print(f"raylab: compiling kernels (first run only, about {cold_compile_estimate()} s)…",
                  file=sys.stderr, flush=True)
        ahead = helper.finish(ctx.arrays) if helper is not None else 0.0
        bar = Progress(film.n_pixels, total=spp * film.n_pixels if spp is not None else None,
                       time_budget=time_budget, rel_error=rel_error, quiet=not progress,
                       desc=integrator if integ.kind == "pixel" else f"{integrator} (spp = iterations)")
        sched = Schedule(film.n_pixels if integ.kind == "pixel" else 1, spp, time_budget, rel_error,
                         pass_seconds, min_spp)
        run = _run_pixel_passes if integ.kind == "pixel" else _run_iterations
        if cold and progress:
            bar.note("compiling kernels…")
        try:
            compile_time, elapsed, passes, state = run(integ, ctx, sched, bar, progress, tile, adaptive)
            compile_time += ahead
        except MemoryError as e:   # the integrator's own buffers (photons, chains, splats): one clear line
            bar.discard()
            opts_given = ", ".join(f"{k}={v!r}" for k, v in sorted(user_opts.items())) or "none"
            raise ValueError(f"{integrator}: out of memory ({e}) for a {cam.width}x{cam.height} film (about "
                             f"{format_bytes(film.n_pixels * PEAK_BYTES_PER_PIXEL)} for the film) with options "
                             f"{opts_given}; expected smaller options or a smaller film") from None
        if cold and compile_time > 5.0:
            record_cold_compile(compile_time)
    finally:
        if helper is not None:
            helper.cancel()
        numba.set_num_threads(prev_threads)
        if prev_chunk is not None:
            numba.set_parallel_chunksize(prev_chunk)

    if ctx.arrays.n_sdf:
        # Debug-mode SDF rows count overshooting steps while rendering (a kernel cannot raise
        # from a prange loop); an SDF that is not a distance bound must not give a silent image.
        from raylab.geometry.sdf import raise_on_violations
        raise_on_violations(ctx.arrays)
    image, stderr, spp_img, bad = film.estimate()
    finished = integ.method.finish(ctx, state) if integ.kind != "pixel" else None
    extras = {}
    if integ.kind != "pixel" and hasattr(integ.method, "extras"):
        extras = integ.method.extras(ctx, state)
    if finished is not None:
        image, stderr = finished
    if keep_film:
        extras = dict(extras, film=film)
    rel = mean_relative_error(image, stderr) if int(spp_img.min()) >= 2 else math.nan
    msg = bad_sample_message(bad)
    if msg is not None:
        warnings.warn(f"render: {msg}", RuntimeWarning, stacklevel=2)
    iterations = int(film.counts[0]) if integ.kind != "pixel" else 0
    samples = int(sched.done) if integ.kind == "pixel" else iterations * film.n_pixels
    rays = int(film.acc_rays.sum()) if integ.kind == "pixel" else int(film.rays)
    settings = {
        "scene": getattr(frozen, "name", None), "source": getattr(frozen, "source", None),
        "integrator": integrator, "width": film.width, "height": film.height,
        "max_depth": frozen.settings.get("max_depth"), "rr_depth": frozen.settings.get("rr_depth"),
        "sampler": sampler, "seed": seed, "threads": n_threads, "spp": spp, "time": time_budget,
        "rel_error": rel_error, "adaptive": bool(adaptive), "tile": tile, "opts": user_opts,
        "setup_time": setup_time, "spp_means": integ.spp_means,
    }
    return RenderResult(image, stderr, spp_img, elapsed, compile_time, samples, int(bad.sum()), integrator,
                        settings, bad, rel, passes, rays, iterations,
                        np.array(film.frame_means) if integ.kind != "pixel" else None, extras)


def _run_pixel_passes(integ, ctx, sched, bar, progress, tile, adaptive):
    """The per-pixel driver: passes of samples over tile-ordered pixel lists (registry contract
    ``render_pass``). Returns (compile_time, elapsed, passes, None)."""
    film = ctx.film
    W, H, N = film.width, film.height, film.n_pixels
    order = tile_order(W, H, tile)
    render_pass = integ.render_pass
    counts = film.counts
    passes = 0

    def run(pix, n):
        nonlocal passes
        render_pass(ctx.arrays, ctx.cam, ctx.smp, ctx.params, pix, counts[pix] + ctx.first_sample, int(n),
                    film.acc_sum, film.acc_sq, film.acc_bad, film.acc_rays)
        counts[pix] += n
        passes += 1

    # First call: Numba compile or cache load, kept out of the rendering time. It writes one
    # sample into the real accumulators, which are then cleared.
    t0 = _time.perf_counter()
    render_pass(ctx.arrays, ctx.cam, ctx.smp, ctx.params, order[:1].copy(), np.zeros(1, dtype=np.int64), 1,
                film.acc_sum, film.acc_sq, film.acc_bad, film.acc_rays)
    compile_time = _time.perf_counter() - t0
    film.clear()

    spp = sched.total // N if sched.total is not None else None
    base = 0
    if adaptive:
        base = min(spp, max(2, min(8, spp // 4))) if spp is not None else 8
    adaptive_round = max(N, ((spp - base) * N + 7) // 8) if adaptive and spp is not None else None
    cursor = 0
    err = math.nan
    t_err = -math.inf

    def error():
        return film.rel_error()

    t_start = _time.perf_counter()
    with bar:
        while True:
            elapsed = _time.perf_counter() - t_start
            min_count = int(counts.min())
            if sched.should_stop(elapsed, min_count, error, at_sweep_start=cursor == 0):
                break
            size = sched.next_size(elapsed, min_count)
            in_base = adaptive and sched.done < base * N
            if adaptive and not in_base:
                if sched.deterministic:
                    size = min(adaptive_round, sched.total - sched.done)
                k = adaptive_allocation(film.acc_sum, film.acc_sq, counts, size, W, H)
                tp = _time.perf_counter()
                kk = k[order]
                for b in range(int(kk.max()).bit_length()):
                    sel = order[((kk >> b) & 1) == 1]
                    if sel.size:
                        run(sel, 1 << b)
            else:
                if in_base:
                    size = min(size, base * N - sched.done)
                tp = _time.perf_counter()
                if cursor == 0 and size >= N:
                    size = (size // N) * N
                    run(order, size // N)
                else:
                    size = min(size, N - cursor)
                    run(order[cursor:cursor + size], 1)
                    cursor = (cursor + size) % N
            sched.record(size, _time.perf_counter() - tp)
            now = _time.perf_counter()
            if progress and int(counts.min()) >= 2 and now - t_err > 0.5:
                err = film.rel_error()
                t_err = now
            bar.update(sched.done, now - t_start, err if int(counts.min()) >= 2 else None)
        elapsed = _time.perf_counter() - t_start
    return compile_time, elapsed, passes, None


def _run_iterations(integ, ctx, sched, bar, progress, tile, adaptive):
    """The iterative driver: ``init_state``, the ``warmup`` compile probe, then ``iterate``
    calls, each committed to the film as one batch. Returns (compile_time, elapsed, passes,
    state)."""
    method = integ.method
    film = ctx.film
    state = method.init_state(ctx)
    t0 = _time.perf_counter()
    method.warmup(ctx, state)
    film.commit()             # compiles the film's commit here, not in the first timed iteration
    compile_time = _time.perf_counter() - t0
    film.clear()
    i = 0
    err = math.nan
    t_start = _time.perf_counter()
    with bar:
        while True:
            elapsed = _time.perf_counter() - t_start
            if sched.should_stop(elapsed, i, film.rel_error):
                break
            size = sched.next_size(elapsed, i, probe=1)
            tp = _time.perf_counter()
            for _ in range(size):
                film.rays += int(method.iterate(ctx, state, i + ctx.first_sample))
                film.commit()
                i += 1
            sched.record(size, _time.perf_counter() - tp)
            now = _time.perf_counter()
            if progress and i >= 2:
                err = film.rel_error()
            bar.update(i * film.n_pixels, now - t_start, err if i >= 2 else None)
        elapsed = _time.perf_counter() - t_start
    return compile_time, elapsed, i, state
