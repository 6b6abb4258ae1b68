"""The film: what every integrator writes into, and the statistics read from it (lecture §9).

Two kinds of integrator share one film (``raylab.integrators.registry``):

* a **per-pixel pass** (the path tracers) adds samples to the pixels it owns: per pixel the
  float64 sum and sum of squares of its samples, its sample count, its non-finite samples and
  the rays it traced. Mean, sample variance D and standard error σ = sqrt(D/n) follow per pixel
  (:func:`finish_accumulators`).
* an **iterative method** (light tracing, BDPT, photon passes, Markov chains, a growing cache;
  SmallVCM's ``RunIteration``) writes one complete estimate of the image per iteration into
  ``frame`` — its camera samples and its splats, already normalised by the iteration's number of
  light paths — and the driver commits it (:meth:`Film.commit`): the per-pixel sum and sum of
  squares over iterations. The image is the mean of the iteration estimates and its standard
  error comes from their spread (batch means: the iterations are independent batches of
  samples, so σ² = D_iter / K with K iterations). A method whose iteration estimates are not
  independent (progressive photon mapping shrinks its radius) supplies its own image and error
  instead (``finish`` in the registry contract) and says how.

Splats (light paths landing on any pixel) are recorded per fixed chunk of paths as
(pixel, RGB) records and added to the frame chunk by chunk in chunk order
(:func:`add_splat_records`), so the sum is the same floating-point sum whatever the number of
threads: no atomics and no per-thread films. Measured cost: 0.97 ms to add 200 000 records to a
256² frame (about one BDPT iteration's splats), next to 0.1–0.3 s for the iteration itself.
"""
import math

import numba
import numpy as np

from raylab._jit import njit, parallel_blocks, take_block


# ---------------------------------------------------------------------------------------------
# Memory a film needs, checked before anything is allocated
# ---------------------------------------------------------------------------------------------

FILM_BYTES_PER_PIXEL = 104
"""The accumulators of :class:`Film`: ``acc_sum``, ``acc_sq`` and ``frame`` (3 float64 each) and
``acc_bad``, ``acc_rays``, ``counts`` and ``frame_bad`` (one int64 each)."""
PEAK_BYTES_PER_PIXEL = 232
"""Peak bytes a pixel of a render takes in the driver, measured with ``tracemalloc`` on a
1000×1000 film: the accumulators (104), the tile-ordered pixel list (8), the finished mean,
standard-error, spp and bad images with their NumPy temporaries (105, also reached by every
relative-error check during the render) and the per-pass index temporaries (16). The
integrator's own state (BDPT's splat records and light vertices, photon maps, caches) is not
counted: it depends on the method and its options, not on the film alone."""


def available_memory():
    """Bytes of memory available to a new allocation: Linux's ``MemAvailable`` (free memory plus
    what the kernel can reclaim), else ``os.sysconf`` free pages; ``None`` when neither is known."""
    import os
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return None


def format_bytes(n):
    """``n`` bytes as a short human string (binary units: 1 GiB = 2^30 bytes)."""
    n = float(n)
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024.0 or unit == "PiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024.0


def check_film_memory(width, height, limit=None):
    """Refuse a film whose render would not fit in memory, before anything is allocated.

    Parameters
    ----------
    width, height : int
    limit : int, optional
        Bytes allowed; default :func:`available_memory` (no check when that is unknown).

    Returns
    -------
    int
        The estimate, ``width · height · PEAK_BYTES_PER_PIXEL`` bytes.

    Raises
    ------
    ValueError
        When the estimate is above the limit; the message says how much it needs and what the
        estimate counts.
    """
    need = int(width) * int(height) * PEAK_BYTES_PER_PIXEL
    limit = available_memory() if limit is None else int(limit)
    if limit is not None and need > limit:
        raise ValueError(f"a {int(width)}x{int(height)} film needs about {format_bytes(need)} to render "
                         f"({PEAK_BYTES_PER_PIXEL} bytes a pixel for the accumulators, pixel order and result "
                         f"images; the integrator's own buffers come on top), more than the "
                         f"{format_bytes(limit)} of memory available; expected a smaller film")
    return need


class Film:
    """Accumulators of one render, for ``H·W`` pixels (flat pixel id ``y·W + x``).

    Attributes
    ----------
    width, height : int
    acc_sum, acc_sq : (N, 3) float64
        Per-pixel sums of samples and of their squares (per-pixel passes), or of iteration
        estimates (iterative methods).
    acc_bad : (N,) int64
        Non-finite samples (or non-finite iteration values) per pixel; not added.
    acc_rays : (N,) int64
        Rays traced for each pixel's samples (per-pixel passes; iterative methods count rays in
        ``rays``).
    counts : (N,) int64
        Samples per pixel (per-pixel passes) or iterations committed (iterative methods).
    frame : (N, 3) float64
        The current iteration's image estimate (iterative methods), zeroed by :meth:`commit`.
    frame_bad : (N,) int64
        Non-finite contributions dropped from ``frame`` in this iteration.
    rays : int
        Rays traced by an iterative method.
    frame_means : list of (3,) arrays
        The image mean of every committed iteration: batch means of the whole image, whose
        spread is the standard error of the image mean even where splats make neighbouring
        pixels correlated (the per-pixel errors would underestimate it).
    """

    def __init__(self, width, height):
        self.width = int(width)
        self.height = int(height)
        n = self.width * self.height
        self.acc_sum = np.zeros((n, 3))
        self.acc_sq = np.zeros((n, 3))
        self.acc_bad = np.zeros(n, dtype=np.int64)
        self.acc_rays = np.zeros(n, dtype=np.int64)
        self.counts = np.zeros(n, dtype=np.int64)
        self.frame = np.zeros((n, 3))
        self.frame_bad = np.zeros(n, dtype=np.int64)
        self.rays = 0
        self.frame_means = []
        self._block_sums = None

    @property
    def n_pixels(self):
        return self.width * self.height

    def clear(self):
        """Forget everything (after the compile probe wrote into the real buffers)."""
        for a in (self.acc_sum, self.acc_sq, self.frame):
            a[:] = 0.0
        for a in (self.acc_bad, self.acc_rays, self.counts, self.frame_bad):
            a[:] = 0
        self.rays = 0
        self.frame_means = []

    def commit(self):
        """Add the iteration estimate in ``frame`` to the per-pixel moments, record its image
        mean (``frame_means``) and clear it: in blocks of ``COMMIT_BLOCK`` pixels on every thread
        (:func:`_commit_blocks`)."""
        n = self.n_pixels
        nb = -(-n // COMMIT_BLOCK)
        if self._block_sums is None or self._block_sums.shape[0] != nb:
            self._block_sums = np.zeros((nb, 3))
        with numba.parallel_chunksize(1):
            parallel_blocks(_commit_blocks, nb, (self.frame, self.frame_bad, self.acc_sum, self.acc_sq, self.acc_bad,
                                                 self.counts, self._block_sums), ())
        # the blocks' sums added in block order: the same number at any thread count
        self.frame_means.append(self._block_sums.sum(axis=0) / max(n, 1))

    def estimate(self):
        """(image, stderr, counts, bad): the current mean and its standard error, (H, W, ...)."""
        return finish_accumulators(self.acc_sum, self.acc_sq, self.acc_bad, self.counts, self.width, self.height)

    def rel_error(self):
        """:func:`mean_relative_error` of the current estimate."""
        return mean_relative_error(*self.estimate()[:2])


@njit
def accumulate(acc_sum, acc_sq, acc_bad, pixel, L):
    """Add one RGB sample ``L`` to pixel ``pixel``'s sum and sum of squares (lecture §9).

    A sample with a NaN or infinite channel is not added: ``acc_bad[pixel]`` is incremented
    instead, so the renderer can report it (it then counts as a zero sample of that pixel — the
    convention of Mitsuba, which also zeroes invalid samples — but never silently).

    Parameters
    ----------
    acc_sum, acc_sq : float64[H*W, 3]
    acc_bad : int64[H*W]
    pixel : int
    L : 3-tuple of float
    """
    r = L[0]
    g = L[1]
    b = L[2]
    if math.isfinite(r) and math.isfinite(g) and math.isfinite(b):
        acc_sum[pixel, 0] += r
        acc_sum[pixel, 1] += g
        acc_sum[pixel, 2] += b
        acc_sq[pixel, 0] += r * r
        acc_sq[pixel, 1] += g * g
        acc_sq[pixel, 2] += b * b
    else:
        acc_bad[pixel] += 1


@njit(inline="always")
def set_frame_pixel(frame, frame_bad, pixel, r, g, b):
    """Write one iteration's estimate of ``pixel`` into ``frame``, or count it in ``frame_bad``
    when a channel is NaN or infinite (then the frame keeps 0 there: never a silent NaN)."""
    if math.isfinite(r) and math.isfinite(g) and math.isfinite(b):
        frame[pixel, 0] = r
        frame[pixel, 1] = g
        frame[pixel, 2] = b
    else:
        frame_bad[pixel] += 1


COMMIT_BLOCK = 4096
"""Pixels per block of :meth:`Film.commit`. Fixed, not per thread, so that the image mean is
summed in the same order whatever the number of threads."""


@njit
def _commit_block(frame, frame_bad, acc_sum, acc_sq, acc_bad, counts, lo, hi):
    """Commit pixels lo … hi − 1 of ``frame`` (:func:`accumulate`) and clear them; returns the
    sum of their values (the frame's image mean, read in the same pass)."""
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    for p in range(lo, hi):
        r = frame[p, 0]
        g = frame[p, 1]
        b = frame[p, 2]
        s0 += r
        s1 += g
        s2 += b
        accumulate(acc_sum, acc_sq, acc_bad, p, (r, g, b))
        if frame_bad[p] != 0:
            acc_bad[p] += frame_bad[p]
            frame_bad[p] = 0
        counts[p] += 1
        frame[p, 0] = 0.0
        frame[p, 1] = 0.0
        frame[p, 2] = 0.0
    return s0, s1, s2


@njit
def _commit_blocks(frame, frame_bad, acc_sum, acc_sq, acc_bad, counts, block_sums, counter, size):
    """One thread's share of :meth:`Film.commit` (:func:`raylab._jit.parallel_blocks`).

    Why parallel: serial, the commit of a 256² frame took 2.7 ms (the NumPy image mean 0.9 ms
    of it) while the other core waited, 6–8 % of a BDPT iteration on ``caustic.xml`` at two
    threads; now 1.2 ms. It moves about 170 bytes per pixel, so it is bound by memory, and it is
    one pass that also sums the image mean. On the work queue, not a ``prange``: a ``prange``
    here left libgomp's threads spinning after every iteration, on the cores the next
    iteration's work-queue threads need (perf: 9.7 % of bdpt's time on caustic)."""
    n = frame.shape[0]
    nb = block_sums.shape[0]
    lo, hi = take_block(counter, size, nb)
    while lo < hi:
        for c in range(lo, hi):
            s = _commit_block(frame, frame_bad, acc_sum, acc_sq, acc_bad, counts, c * COMMIT_BLOCK,
                              min(n, (c + 1) * COMMIT_BLOCK))
            block_sums[c, 0] = s[0]
            block_sums[c, 1] = s[1]
            block_sums[c, 2] = s[2]
        lo, hi = take_block(counter, size, nb)


# ---------------------------------------------------------------------------------------------
# Splat records: deterministic splatting from parallel light paths
# ---------------------------------------------------------------------------------------------

@njit(inline="always")
def push_splat(rec_pix, rec_rgb, base, k, cap, pixel, r, g, b):
    """Record a splat of (r, g, b) to flat pixel ``pixel`` in a chunk's record slice.

    The chunk owns records ``base .. base + cap - 1``; ``k`` is how many it holds. Returns the new
    count, or ``cap + 1`` once the slice is full (the driver then re-runs that chunk with a larger
    slice, so nothing is lost). A splat is never dropped silently.
    """
    if k >= cap:
        return cap + 1
    rec_pix[base + k] = pixel
    rec_rgb[base + k, 0] = r
    rec_rgb[base + k, 1] = g
    rec_rgb[base + k, 2] = b
    return k + 1


@njit
def add_splat_records(frame, frame_bad, rec_pix, rec_rgb, chunk_base, chunk_count):
    """Add every chunk's records to ``frame`` in chunk order, then record order (serial).

    A record with a non-finite value is not added; it counts in ``frame_bad`` of its pixel.
    """
    for c in range(chunk_base.shape[0]):
        b0 = chunk_base[c]
        for k in range(b0, b0 + chunk_count[c]):
            p = rec_pix[k]
            r = rec_rgb[k, 0]
            g = rec_rgb[k, 1]
            b = rec_rgb[k, 2]
            if math.isfinite(r) and math.isfinite(g) and math.isfinite(b):
                frame[p, 0] += r
                frame[p, 1] += g
                frame[p, 2] += b
            else:
                frame_bad[p] += 1


class SplatBuffer:
    """Record storage for ``n_chunks`` chunks of ``cap`` records each (see :func:`push_splat`).

    :meth:`run` calls ``kernel(rec_pix, rec_rgb, base, cap, count)``, which traces every chunk
    into its own slice and stores its record count (``cap + 1`` when the slice overflowed).
    After an overflow the capacity doubles and the kernel runs again: it is deterministic per
    chunk, so it reproduces the same paths, and nothing is lost. The capacity it ends with is
    kept for the next iteration, so overflows are rare after the first.
    """

    def __init__(self, n_chunks, cap):
        self.n_chunks = int(n_chunks)
        self.cap = max(int(cap), 1)
        self.reruns = 0
        self._alloc()

    def _alloc(self):
        self.rec_pix = np.zeros(self.n_chunks * self.cap, dtype=np.int64)
        self.rec_rgb = np.zeros((self.n_chunks * self.cap, 3))
        self.base = np.arange(self.n_chunks, dtype=np.int64) * self.cap
        self.count = np.zeros(self.n_chunks, dtype=np.int64)

    def run(self, kernel):
        """Run ``kernel`` until no chunk overflows; returns (rec_pix, rec_rgb, base, count)."""
        while True:
            kernel(self.rec_pix, self.rec_rgb, self.base, self.cap, self.count)
            if int(self.count.max(initial=0)) <= self.cap:
                return self.rec_pix, self.rec_rgb, self.base, self.count
            self.cap *= 2
            self.reruns += 1
            self._alloc()


# ---------------------------------------------------------------------------------------------
# Statistics of the accumulators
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
