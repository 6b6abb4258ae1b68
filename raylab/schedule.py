"""The render schedule: pixel order, stopping rules, pass sizing and adaptive allocation.

The driver (:func:`raylab.render.render`) asks a :class:`Schedule` how much work the next step
should do and whether to stop; the schedule knows the three stopping rules of lecture §9 —

* a sample count (``spp``; for iterative methods, a number of iterations),
* a time budget (``time``, checked between steps; steps are sized from the measured rate so
  that one takes about ``pass_seconds``),
* a target relative error (``rel_error``: stop when the mean over non-black pixel channels of
  σ/mean is below the target, :func:`raylab.film.mean_relative_error`),

whichever comes first. Per-pixel passes are further split by :func:`tile_order` (tile by tile,
for coherent rays, lecture §17) and, with adaptive sampling, by :func:`adaptive_allocation`.
"""

import numpy as np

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


class Schedule:
    """When to stop and how big the next step is.

    Parameters
    ----------
    units : int
        Work units of one full sweep: pixels for a per-pixel pass (a unit is a sample), 1 for an
        iterative method (a unit is an iteration).
    spp, time_budget, rel_error : optional
        The stopping rules (``spp`` counts samples per pixel or iterations).
    pass_seconds : float
    min_spp : int
        Samples per pixel (or iterations) before the relative-error rule applies.
    """

    def __init__(self, units, spp=None, time_budget=None, rel_error=None, pass_seconds=PASS_SECONDS,
                 min_spp=MIN_SPP_FOR_ERROR):
        self.units = int(units)
        self.total = spp * self.units if spp is not None else None
        self.time_budget = time_budget
        self.rel_error = rel_error
        self.pass_seconds = pass_seconds
        self.min_spp = min_spp
        self.done = 0
        self.rate = None
        self.last_size = 0

    @property
    def deterministic(self):
        """True when the render stops at a sample count alone (its schedule is then fixed)."""
        return self.total is not None and self.time_budget is None and self.rel_error is None

    def should_stop(self, elapsed, min_count, error_fn, at_sweep_start=True):
        """True when a stopping rule is met. ``error_fn()`` gives the current mean relative
        error (only called when the error rule may apply)."""
        if self.total is not None and self.done >= self.total:
            return True
        if self.time_budget is not None and min_count >= 1 and elapsed >= self.time_budget - 0.002:
            return True
        if self.rel_error is not None and at_sweep_start and min_count >= self.min_spp:
            return error_fn() <= self.rel_error
        return False

    def next_size(self, elapsed, min_count, probe=PROBE_SAMPLES):
        """Units for the next step: a probe first, then rate × pass_seconds (at most 8× the last
        step, and no more than the time budget left), capped by the sample-count budget."""
        if self.rate is None:
            size = min(self.units, probe)
        else:
            size = min(self.rate * self.pass_seconds, 8.0 * self.last_size)
            if self.time_budget is not None and min_count >= 1:
                size = min(size, self.rate * (self.time_budget - elapsed))
        size = max(1, int(size))
        if self.total is not None:
            size = max(1, min(size, self.total - self.done))
        return size

    def record(self, size, seconds):
        """Account a finished step of ``size`` units that took ``seconds``."""
        self.done += size
        self.last_size = size
        self.rate = size / max(seconds, 1e-6)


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
