"""The progressive, parallel render driver (lecture §9 and §17).

:func:`render` runs an integrator's jitted pass (``raylab.integrators.registry``) in
progressive passes over the image and keeps, per pixel, the float64 sum and sum of squares of
its samples and its sample count — nothing per sample. From these every render reports its mean
image, its standard-error image and its per-pixel sample counts, and can stop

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
A pass is one call of the integrator's ``prange`` loop over a list of pixel ids ordered tile by
tile (16×16 by default, :func:`tile_order`), so neighbouring iterations trace coherent rays.
Numba's default schedule splits a ``prange`` into one equal block per thread, which leaves a
thread idle when its half of the image is cheap (sky) and the other half expensive (glass);
the renderer therefore sets ``numba.set_parallel_chunksize`` to one tile, and threads take tiles
dynamically. Every pixel's samples are numbered by the pixel's own counter and the random
numbers depend on (seed, pixel, sample index, dimension) only, so the image is bit-identical
whatever the thread count, tile size or pass schedule (for adaptive sampling: as long as the
schedule is fixed, i.e. when it stops at a sample count alone).

Memory: per-pixel state only — sums and squares (6 float64), the bad-sample and sample counts
and the tile order (3 int64), 72 bytes a pixel, plus a pass's list of pixel ids and their start
indices; nothing per sample.
"""
import dataclasses
import math
import os
import time as _time
import warnings
from typing import NamedTuple

import numba
import numpy as np

from raylab._jit import set_threads
from raylab.integrators import registry
from raylab.integrators.common import scene_features
from raylab.progress import Progress

DEFAULT_SPP = 16
"""Samples per pixel when neither the call nor the scene's settings give a stopping rule."""
PASS_SECONDS = 0.3
"""Target duration of one pass (between 0.2 and 0.5 s: fine-grained time budgets and progress,
negligible per-pass overhead)."""
PROBE_SAMPLES = 4096
"""Samples of the first timed pass, which measures the rate the next passes are sized from."""
MIN_SPP_FOR_ERROR = 8
"""Samples every pixel must have before the relative-error rule may stop a render (below that
σ itself is too noisy: a pixel whose rare bright paths have not yet been found reports σ = 0)."""
ADAPTIVE_PRIOR = 1.0
"""Adaptive sampling adds ``ADAPTIVE_PRIOR × mean(a) / n`` to each pixel's error weight ``a``
(see :func:`adaptive_allocation`): a pixel whose few samples happened to agree (σ̂ = 0) still
gets samples until its count makes that agreement meaningful."""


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
        Number of passes (calls of the integrator's pass, adaptive sub-passes included).
    rays : int
        Rays traced (closest-hit and shadow rays) for the samples taken.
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


# ---------------------------------------------------------------------------------------------
# Statistics of the accumulators (lecture §9)
# ---------------------------------------------------------------------------------------------

def finish_accumulators(acc_sum, acc_sq, acc_bad, counts, width, height):
    """Mean, standard error, spp and bad-sample images from the per-pixel accumulators.

    Parameters
    ----------
    acc_sum, acc_sq : (H*W, 3) float64
        Sums of the samples and of their squares.
    acc_bad : (H*W,) int64
        Non-finite samples per pixel (they were not added: each counts as a zero sample).
    counts : (H*W,) int64
        Samples per pixel, bad ones included.

    Returns
    -------
    image, stderr : (H, W, 3) float64
    spp, bad : (H, W) int64

    Notes
    -----
    mean = S/n, D = (Q − S²/n)/(n − 1) (the lecture's D) and σ = sqrt(D/n), i.e.
    σ² = (Q/n − mean²)/(n − 1). Rounding can make Q/n − mean² slightly negative for a pixel
    whose samples are all equal; it is clamped to 0. Where n < 2 the variance is undefined and
    the standard error is reported as 0 (and the mean as 0 where n = 0): the ``spp`` image says
    which pixels those are, and the images never hold inf or NaN.
    """
    n = np.asarray(counts, dtype=np.int64)
    nf = n.astype(np.float64)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        mean = np.where(nf > 0, acc_sum / np.maximum(nf, 1.0), 0.0)
        var = (acc_sq / np.maximum(nf, 1.0) - mean * mean) / np.maximum(nf - 1.0, 1.0)
    var = np.where(nf >= 2, np.maximum(var, 0.0), 0.0)
    stderr = np.sqrt(var)
    return (mean.reshape(height, width, 3), stderr.reshape(height, width, 3),
            n.reshape(height, width).copy(), np.asarray(acc_bad, dtype=np.int64).reshape(height, width).copy())


def mean_relative_error(image, stderr):
    """The image's relative error: mean of σ/mean over the pixel channels whose mean is > 0.

    This is the lecture's stopping rule "σ/mean < tolerance" (§9) averaged over the image (the
    ``mean_rel_se_nonblack`` of the references in ``shared/refs``). Black channels are left out:
    their relative error is undefined, and a black region has nothing left to estimate. An image
    with no positive channel has error 0.
    """
    image = np.asarray(image, dtype=np.float64)
    stderr = np.asarray(stderr, dtype=np.float64)
    mask = image > 0.0
    if not np.any(mask):
        return 0.0
    return float(np.mean(stderr[mask] / image[mask]))


def bad_sample_message(bad):
    """One-line description of the non-finite samples in the per-pixel count image ``bad``,
    or None if there are none."""
    bad = np.asarray(bad)
    total = int(bad.sum())
    if total == 0:
        return None
    pixels = int(np.count_nonzero(bad))
    ys, xs = np.nonzero(bad.reshape(bad.shape[0], -1) if bad.ndim == 2 else bad.reshape(1, -1))
    first = f" (first at x={int(xs[0])}, y={int(ys[0])})" if xs.size else ""
    return (f"{total} non-finite sample{'s' if total != 1 else ''} in {pixels} pixel{'s' if pixels != 1 else ''}"
            f"{first} were counted as zero; RenderResult.bad has the per-pixel counts")


# ---------------------------------------------------------------------------------------------
# Pixel order and adaptive allocation
# ---------------------------------------------------------------------------------------------

def tile_order(width, height, tile=16):
    """Flat pixel ids (y·W + x) ordered tile by tile: tiles in row-major order, pixels in
    row-major order inside a tile. ``tile`` None or 0 gives plain scanline order."""
    width, height = int(width), int(height)
    if not tile:
        return np.arange(width * height, dtype=np.int64)
    tile = int(tile)
    y, x = np.divmod(np.arange(width * height, dtype=np.int64), width)
    key = ((y // tile) * ((width + tile - 1) // tile) + x // tile) * (tile * tile) + (y % tile) * tile + x % tile
    return np.argsort(key, kind="stable").astype(np.int64)


def neighbour_mean(a, width, height):
    """Mean of ``a`` (flat, H·W) over each pixel's 8 neighbours, the pixel itself left out."""
    img = np.asarray(a, dtype=np.float64).reshape(height, width)
    pad = np.pad(img, 1)
    ones = np.pad(np.ones_like(img), 1)
    total = np.zeros_like(img)
    count = np.zeros_like(img)
    for dy in (0, 1, 2):
        for dx in (0, 1, 2):
            if dy == 1 and dx == 1:
                continue
            total += pad[dy:dy + height, dx:dx + width]
            count += ones[dy:dy + height, dx:dx + width]
    return (total / np.maximum(count, 1.0)).reshape(-1)


def adaptive_allocation(acc_sum, acc_sq, counts, budget, width, height):
    """Split ``budget`` samples among pixels where the relative error is high.

    Parameters
    ----------
    acc_sum, acc_sq : (N, 3) float64
    counts : (N,) int64, all ≥ 2
    budget : int
    width, height : int
        N = width · height (the image layout, for the neighbourhoods).

    Returns
    -------
    (N,) int64 samples per pixel, summing to ``budget``.

    Notes
    -----
    A pixel with per-sample variance D_c and mean μ_c contributes
    a = Σ_c D_c / (μ_c² + 0.01) / n to the expected relMSE (the error measure of DESIGN.md);
    for a fixed total, Σ a/n is smallest with n ∝ sqrt(a) (Lagrange).

    *Unbiasedness.* If a pixel's sample count depended on its own samples, its mean would be
    biased (a stopping-rule effect: a pixel that is 1 with probability 0.95 has 8 agreeing
    samples 2 times in 3, would look noiseless and keep its too-high value; measured: the AO of
    a contact shadow summed over 240 pixels came out ≈ 2 standard errors high at 32 spp). So pixel p's weight uses only its
    neighbours: w_p = sqrt(ā_p + ADAPTIVE_PRIOR·mean(ā)/n_p) with ā_p the mean of a over the
    8 neighbours (noise is spatially coherent, so this predicts p's error well), and the prior
    term keeps flat-looking regions from being starved. A pixel's samples are independent of its
    neighbours' (separate sampler streams), hence of its count, and its mean — the plain mean of
    its own samples — stays unbiased (up to the O(1/N) coupling through the normalisation).

    Each pass moves the counts toward the target (N_done + budget)·w_p/Σw: the budget is split
    in proportion to the shortfalls max(target − n, 0), with largest-remainder rounding and ties
    in pixel order, so the allocation is deterministic.
    """
    n = np.asarray(counts, dtype=np.float64)
    budget = int(budget)
    nn = n[:, None]
    mean = acc_sum / nn
    var = np.maximum((acc_sq - acc_sum * mean) / np.maximum(nn - 1.0, 1.0), 0.0)
    a = neighbour_mean(np.sum(var / (mean * mean + 0.01), axis=1), width, height)
    amean = float(a.mean())
    w = np.sqrt(a + ADAPTIVE_PRIOR * amean / n) if amean > 0.0 else np.ones_like(a)
    target = (n.sum() + budget) * w / w.sum()
    short = np.maximum(target - n, 0.0)
    if not short.sum() > 0.0:
        short = w
    share = budget * short / short.sum()
    k = np.floor(share).astype(np.int64)
    rest = budget - int(k.sum())
    if rest > 0:
        k[np.argsort(-(share - k), kind="stable")[:rest]] += 1
    return k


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


# ---------------------------------------------------------------------------------------------
# The driver
# ---------------------------------------------------------------------------------------------

def render(scene, integrator="pt-mis", spp=None, time=None, rel_error=None, seed=0, threads=None,
           width=None, height=None, max_depth=None, rr_depth=None, sampler="independent", adaptive=False,
           progress=True, *, tile=16, chunk=None, pass_seconds=PASS_SECONDS, min_spp=MIN_SPP_FOR_ERROR,
           **opts):
    """Render ``scene`` with ``integrator`` progressively until a stopping rule is met.

    Parameters
    ----------
    scene : str, path, Scene or FrozenScene
        A built-in scene name or a Mitsuba XML file (``raylab.scene.load``), or a scene object.
    integrator : str
        A registered name (``raylab.integrators.registry.names()``).
    spp : int, optional
        Stop after this many samples per pixel (with ``adaptive``: this many on average).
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
        Pixels a thread takes at a time (``numba.set_parallel_chunksize``); default one tile,
        0 is Numba's static split into one block per thread.
    pass_seconds : float
        Target duration of a pass.
    min_spp : int
        Samples per pixel before the relative-error rule applies.
    **opts
        Options of the integrator (e.g. ``distance`` for ``ao``); unknown ones are an error.

    Returns
    -------
    RenderResult

    Notes
    -----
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
    frozen = prepare_scene(scene, width, height, max_depth, rr_depth)
    if spp is None and time_budget is None and rel_error is None:
        spp = _check_int("scene spp", frozen.settings.get("spp") or DEFAULT_SPP, 1)

    from raylab.sampling.sampler import make_sampler
    smp = make_sampler(sampler, seed=seed, spp=spp if spp is not None else 1)
    user_opts = dict(opts)
    full_opts = dict(user_opts, max_depth=max_depth, rr_depth=rr_depth, features=scene_features(frozen))
    params = integ.make_params(frozen, full_opts)

    cam = frozen.camera
    W, H = int(cam.width), int(cam.height)
    N = W * H
    arrays = frozen.arrays
    order = tile_order(W, H, tile)
    acc_sum = np.zeros((N, 3))
    acc_sq = np.zeros((N, 3))
    acc_bad = np.zeros(N, dtype=np.int64)
    acc_rays = np.zeros(N, dtype=np.int64)
    counts = np.zeros(N, dtype=np.int64)
    render_pass = integ.render_pass
    passes = 0

    def run(pix, n):
        nonlocal passes
        render_pass(arrays, cam, smp, params, pix, counts[pix], int(n), acc_sum, acc_sq, acc_bad, acc_rays)
        counts[pix] += n
        passes += 1

    prev_threads = numba.get_num_threads()
    prev_chunk = None
    try:
        n_threads = set_threads(threads)
        prev_chunk = numba.set_parallel_chunksize(tile * tile if chunk is None and tile else (chunk or 0))
        # First call: Numba compile or cache load, kept out of the rendering time. It writes one
        # sample into the real accumulators, which are then cleared.
        t0 = _time.perf_counter()
        render_pass(arrays, cam, smp, params, order[:1].copy(), np.zeros(1, dtype=np.int64), 1,
                    acc_sum, acc_sq, acc_bad, acc_rays)
        compile_time = _time.perf_counter() - t0
        acc_sum[:] = 0.0
        acc_sq[:] = 0.0
        acc_bad[:] = 0
        acc_rays[:] = 0

        base = 0
        if adaptive:
            base = min(spp, max(2, min(8, spp // 4))) if spp is not None else 8
        deterministic = spp is not None and time_budget is None and rel_error is None
        adaptive_round = max(N, ((spp - base) * N + 7) // 8) if adaptive and spp is not None else None
        total = spp * N if spp is not None else None
        done = 0
        cursor = 0
        rate = None
        last_size = 0
        err = math.nan
        t_err = -math.inf

        bar = Progress(N, total=total, time_budget=time_budget, rel_error=rel_error, quiet=not progress,
                       desc=f"{integrator}")
        t_start = _time.perf_counter()
        with bar:
            while True:
                elapsed = _time.perf_counter() - t_start
                min_count = int(counts.min())
                if total is not None and done >= total:
                    break
                if time_budget is not None and min_count >= 1 and elapsed >= time_budget - 0.002:
                    break
                if rel_error is not None and cursor == 0 and min_count >= min_spp:
                    err = mean_relative_error(*finish_accumulators(acc_sum, acc_sq, acc_bad, counts, W, H)[:2])
                    if err <= rel_error:
                        break
                # Size the pass: a probe first, then rate × pass_seconds (at most 8× the last one)
                if rate is None:
                    size = min(N, PROBE_SAMPLES)
                else:
                    size = min(rate * pass_seconds, 8.0 * last_size)
                    if time_budget is not None and min_count >= 1:
                        size = min(size, rate * (time_budget - elapsed))
                size = max(1, int(size))
                in_base = adaptive and done < base * N
                if adaptive and not in_base:
                    if deterministic:
                        size = adaptive_round
                    if total is not None:
                        size = min(size, total - done)
                    k = adaptive_allocation(acc_sum, acc_sq, counts, size, W, H)
                    tp = _time.perf_counter()
                    kk = k[order]
                    for b in range(int(kk.max()).bit_length()):
                        sel = order[((kk >> b) & 1) == 1]
                        if sel.size:
                            run(sel, 1 << b)
                else:
                    cap = base * N if in_base else total
                    if cap is not None:
                        size = min(size, cap - done)
                    tp = _time.perf_counter()
                    if cursor == 0 and size >= N:
                        size = (size // N) * N
                        run(order, size // N)
                    else:
                        size = min(size, N - cursor)
                        run(order[cursor:cursor + size], 1)
                        cursor = (cursor + size) % N
                dt = _time.perf_counter() - tp
                done += size
                last_size = size
                rate = size / max(dt, 1e-6)
                now = _time.perf_counter()
                if progress and int(counts.min()) >= 2 and now - t_err > 0.5:
                    err = mean_relative_error(*finish_accumulators(acc_sum, acc_sq, acc_bad, counts, W, H)[:2])
                    t_err = now
                bar.update(done, now - t_start, err if int(counts.min()) >= 2 else None)
            elapsed = _time.perf_counter() - t_start
    finally:
        numba.set_num_threads(prev_threads)
        if prev_chunk is not None:
            numba.set_parallel_chunksize(prev_chunk)

    if arrays.n_sdf:
        # Debug-mode SDF rows count overshooting steps while rendering (a kernel cannot raise
        # from a prange loop); an SDF that is not a distance bound must not give a silent image.
        from raylab.geometry.sdf import raise_on_violations
        raise_on_violations(arrays)
    image, stderr, spp_img, bad = finish_accumulators(acc_sum, acc_sq, acc_bad, counts, W, H)
    rel = mean_relative_error(image, stderr) if int(spp_img.min()) >= 2 else math.nan
    msg = bad_sample_message(bad)
    if msg is not None:
        warnings.warn(f"render: {msg}", RuntimeWarning, stacklevel=2)
    settings = {
        "scene": getattr(frozen, "name", None), "source": getattr(frozen, "source", None),
        "integrator": integrator, "width": W, "height": H,
        "max_depth": frozen.settings.get("max_depth"), "rr_depth": frozen.settings.get("rr_depth"),
        "sampler": sampler, "seed": seed, "threads": n_threads, "spp": spp, "time": time_budget,
        "rel_error": rel_error, "adaptive": bool(adaptive), "tile": tile, "opts": user_opts,
        "setup_time": t0 - t_setup,
    }
    return RenderResult(image, stderr, spp_img, elapsed, compile_time, int(done), int(bad.sum()), integrator,
                        settings, bad, rel, passes, int(acc_rays.sum()))
