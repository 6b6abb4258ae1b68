"""Primary-sample-space Metropolis light transport, ``pssmlt`` (lecture §13; Kelemen et al. 2002).

Markov chains over the vectors of uniforms ``pt-mis`` consumes (``raylab.integrators._mltcommon``)
with the target f(u) = luminance of the path's radiance, run by the slide's loop: MUTATE (a
large step — a fresh uniform vector — with probability ``large_step`` = 0.3, else Kelemen's
exponential small step of every coordinate, s₁ = 1/1024, s₂ = 1/64), ACCEPTPROB
(a = min(1, f(ȳ)/f(x̄)): both mutations are symmetric), RANDOM() < a, RECORDSAMPLE. Recording
uses Veach's expected values: the proposal is splatted with weight a and the current state with
1 − a, each as L/f to the pixel it lands in; with b = ∫f the image is

    I_p ≈ b · W·H / M · Σ_splats w · L/f        (M mutations; W·H because a pixel is 1/(W·H) of
                                                   the film's primary sample space).

What one iteration is (``spp`` counts them): an **independent run** — a bootstrap of
``bootstrap`` independent paths gives b̂ = mean f, ``chains`` chain starts are drawn from them
with probability ∝ f, and the chains make ``mutations``·W·H mutations in all. Because b̂ and the
starts come from the same bootstrap, E[b̂·h(x̄_t)/f(x̄_t)] = ∫h for every step t of a chain
(the resampled start has the "density" f·b̂/∫f in expectation, which the chain keeps): the start-up
bias is removed exactly, not burnt in, and each iteration is an unbiased estimate of the image.
The iterations are independent, so the driver's batch means over iterations (the spread of the
iteration images, ``raylab.film``) are the honest standard error — the per-pixel sample variance
inside a run would not be, its splats are correlated.

Options (``render(..., option=value)``, ``--opt key=value``):

``mutations``   mutations per pixel per iteration (default 4)
``chains``      chains per iteration (default min(1000, mutations·W·H / 100): at least 100 steps each)
``bootstrap``   bootstrap paths per iteration (default 100 000, at most a quarter of the iteration's
                mutations, so the bootstrap costs at most 20 % of the work)
``large_step``  probability of a large step (0.3); ``s1``, ``s2``: Kelemen's 1/1024, 1/64
``pss_bounces`` bounces whose dimensions the chain state holds (6); deeper ones get fresh
                numbers at every proposal (an independence move: still exact)
``expected_values``  record proposal and current state weighted by a, 1 − a (True) or the
                state after the decision (False)

Where it wins and where it does not: a chain that found a hard-to-sample path (light through a
narrow gap, a caustic seen in a mirror) explores its neighbourhood with small steps, so such
paths are found once and reused; the price is correlated noise (blotches at short runs), a
brightness that depends on b̂ (the whole image's mean is b̂ per iteration), and cost where paths
are easy. Unbiased in expectation (above) except that non-finite samples are dropped (counted).
Measured (``raylab bench --suite mlt``, 64², 8 s, 2 shared cores): relMSE 0.46 against pt-mis's
0.18 on ``gap`` (0.27 with ``chains=20, mutations=32``: longer chains help) and 20–30× worse
than pt-mis on cbox, where a fifth of f is the light seen directly; the chains make 35–85 %
small-step and 3–50 % large-step acceptances, and a mutation costs about 1.5× a pt-mis sample
(the eager mutation and the splats). Its errors are honest (MSE/σ² = 0.95–1.05 on every scene).
Not yet: ``pssmlt`` over ``bdpt``; lazy mutation. ``lectures/13_mlt_erpt.py`` shows it.

References
----------
.. [1] C. Kelemen, L. Szirmay-Kalos, G. Antal, F. Csonka, "A simple and robust mutation strategy
   for the Metropolis light transport algorithm", Computer Graphics Forum 21(3), 2002.
.. [2] E. Veach, PhD thesis, Stanford, 1997, ch. 11.
.. [3] M. Pharr, W. Jakob, G. Humphreys, "Physically Based Rendering", 4th ed., §13.4.
"""
import math
from typing import NamedTuple

import numba
import numpy as np

from raylab.film import add_splat_records
from raylab.integrators import registry
from raylab.integrators._mltcommon import (MUT_KELEMEN, N_STATS, ST_A_LARGE, ST_A_SMALL, ST_BAD, ST_N_LARGE,
                                           ST_N_SMALL, ST_RAYS, bootstrap_paths, iteration_seed, n_cols_for,
                                           resample, run_chains, start_chains)
from raylab.integrators.common import check_opts, resolve_depths, scene_features
from raylab.sampling.pss import S1, S2
from raylab.sampling.sampler import make_pss_sampler
from raylab.sampling.streams import MLT_STREAM0

SEGMENT_STEPS = 256
"""Steps a chain makes between two flushes of its splat records to the frame."""


class MLTParams(NamedTuple):
    """Parameters of ``pssmlt`` (and the path part of ``erpt``); see the module docstring."""
    max_depth: int
    rr_depth: int
    nee: int
    s1: float
    s2: float
    p_large: float
    n_cols: int
    n_chains: int
    n_steps: int          # mutations per chain per iteration
    n_boot: int
    expected: int


def _opt_int(opts, key, default, lo, name):
    v = opts.get(key)
    if v is None:
        return default
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or int(v) < lo:
        raise ValueError(f"{name}: {key} must be an integer >= {lo}, got {v!r}")
    return int(v)


def _opt_float(opts, key, default, lo, hi, name, lo_open=False):
    v = opts.get(key)
    if v is None:
        return default
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: {key} must be a number, got {v!r}") from None
    if isinstance(v, bool) or not math.isfinite(f) or f > hi or f < lo or (lo_open and f == lo):
        raise ValueError(f"{name}: {key} must be in {'(' if lo_open else '['}{lo}, {hi}], got {v!r}")
    return f


def _opt_bool(opts, key, default, name):
    v = opts.get(key)
    if v is None:
        return default
    if not isinstance(v, (bool, np.bool_)):
        raise ValueError(f"{name}: {key} must be True or False, got {v!r}")
    return bool(v)


def path_options(frozen, opts, name):
    """(max_depth, rr_depth, nee, s1, s2, n_cols) shared by ``pssmlt`` and ``erpt``."""
    max_depth, rr_depth = resolve_depths(frozen, opts, name)
    features = opts.get("features") or scene_features(frozen)
    s1 = _opt_float(opts, "s1", S1, 0.0, 0.5, name, lo_open=True)
    s2 = _opt_float(opts, "s2", S2, 0.0, 0.5, name, lo_open=True)
    if not (s1 <= s2 < 0.5):
        raise ValueError(f"{name}: need 0 < s1 <= s2 < 1/2, got s1={s1}, s2={s2}")
    bounces = _opt_int(opts, "pss_bounces", 6, 0, name)
    if max_depth >= 0:
        bounces = min(bounces, max(max_depth - 1, 0))
    return max_depth, rr_depth, 1 if features["has_lights_for_nee"] else 0, s1, s2, n_cols_for(bounces)


def make_mlt_params(frozen, opts):
    """``MLTParams`` from the scene settings and ``opts`` (module docstring); ValueError for a bad
    or unknown option."""
    name = "pssmlt"
    check_opts(opts, ("mutations", "chains", "bootstrap", "large_step", "s1", "s2", "pss_bounces",
                      "expected_values"), name)
    max_depth, rr_depth, nee, s1, s2, n_cols = path_options(frozen, opts, name)
    npix = int(frozen.camera.width) * int(frozen.camera.height)
    m = _opt_int(opts, "mutations", 4, 1, name) * npix
    chains = _opt_int(opts, "chains", min(1000, max(1, m // 100)), 1, name)
    chains = min(chains, m)
    n_boot = _opt_int(opts, "bootstrap", min(100_000, max(1, m // 4)), 1, name)
    p_large = _opt_float(opts, "large_step", 0.3, 0.0, 1.0, name)
    expected = _opt_bool(opts, "expected_values", True, name)
    n_steps = -(-m // chains)
    return MLTParams(max_depth, rr_depth, nee, s1, s2, p_large, n_cols, chains, n_steps, n_boot, int(expected))


class ChainState:
    """Arrays of ``n_rows`` chains: two state rows each (current and proposal), the current
    state's f, L and pixel, statistics and splat records for ``steps`` steps."""

    def __init__(self, n_rows, n_cols, steps, per_step):
        self.u = np.zeros((2 * n_rows, max(n_cols, 1)))
        self.cur = np.zeros(n_rows, dtype=np.int64)
        self.fx = np.zeros(n_rows)
        self.Lx = np.zeros((n_rows, 3))
        self.px = np.zeros(n_rows, dtype=np.int64)
        self.stats = np.zeros((n_rows, N_STATS))
        self.cap = per_step * steps
        self.rec_pix = np.zeros(n_rows * self.cap, dtype=np.int64)
        self.rec_rgb = np.zeros((n_rows * self.cap, 3))
        self.base = np.arange(n_rows, dtype=np.int64) * self.cap
        self.count = np.zeros(n_rows, dtype=np.int64)

    def sampler(self, seed):
        return make_pss_sampler(self.u, seed)

    def run(self, ctx, smp, n, t0, t1, scale, mode, p_choice, expected):
        """Steps t0 .. t1-1 of chains 0 .. n-1, their splats added to the frame in chain order."""
        done = t0
        while done < t1:
            t_end = min(t1, done + self.cap // (2 if expected else 1))
            with numba.parallel_chunksize(1):     # chains differ in cost: threads take them one by one
                run_chains(ctx.arrays, ctx.cam, smp, ctx.params, n, done, t_end, self.u, self.cur, self.fx, self.Lx,
                           self.px, self.stats, self.rec_pix, self.rec_rgb, self.cap, self.count, scale, mode,
                           p_choice, expected)
            add_splat_records(ctx.film.frame, ctx.film.frame_bad, self.rec_pix, self.rec_rgb, self.base[:n],
                              self.count[:n])
            done = t_end


class MLTState:
    def __init__(self, ctx):
        prm = ctx.params
        steps = min(prm.n_steps, SEGMENT_STEPS)
        self.chains = ChainState(prm.n_chains, prm.n_cols, steps, 2 if prm.expected else 1)
        self.fb = np.zeros(prm.n_boot)
        self.rays_b = np.zeros(prm.n_boot, dtype=np.int64)
        self.b = []                   # b̂ of every iteration
        self.boot_bad = 0


class PSSMLTMethod:
    """The iterative method behind ``pssmlt`` (registry contract; module docstring)."""

    metropolis = True
    """The pixel values are visit frequencies: exact only in expectation, even in a furnace."""

    def init_state(self, ctx):
        return MLTState(ctx)

    def _iterate(self, ctx, st, i, n_boot, n_chains, n_steps, force=False):
        prm = ctx.params
        ch = st.chains
        seed_i = iteration_seed(ctx.seed, i)
        smp = ch.sampler(seed_i)
        rays = 0
        # ---- the bootstrap: b̂ = mean f of independent paths ----
        fb = st.fb[:n_boot]
        bootstrap_paths(ctx.arrays, ctx.cam, smp, prm, n_boot, st.fb, st.rays_b)
        rays += int(st.rays_b[:n_boot].sum())
        if force and not np.sum(fb) > 0.0:
            fb[:] = 1.0           # the compile probe: run every kernel once, whatever the path found
        b = float(np.sum(fb)) / n_boot
        st.b.append(b)
        if not b > 0.0:
            return rays           # no light found: this iteration's estimate is the black image
        # ---- INITIALPATH: chain starts resampled ∝ f from the bootstrap ----
        pick = resample(fb, n_chains, seed_i)
        ch.stats[:n_chains, ST_RAYS] = 0.0
        start_chains(ctx.arrays, ctx.cam, smp, prm, n_chains, MLT_STREAM0 + pick, 0,
                     np.full(n_chains, -1, dtype=np.int64), ch.u, ch.cur, ch.fx, ch.Lx, ch.px, ch.stats)
        # ---- the chains ----
        scale = b * ctx.film.n_pixels / (n_chains * n_steps)
        ch.run(ctx, smp, n_chains, 0, n_steps, scale, MUT_KELEMEN, prm.p_large, prm.expected)
        rays += int(ch.stats[:n_chains, ST_RAYS].sum())
        return rays

    def warmup(self, ctx, st):
        self._iterate(ctx, st, 0, 1, 1, 1, force=True)
        st.b = []
        st.chains.stats[:] = 0.0

    def iterate(self, ctx, st, i):
        prm = ctx.params
        return self._iterate(ctx, st, i, prm.n_boot, prm.n_chains, prm.n_steps)

    def finish(self, ctx, st):
        return None               # independent iterations: the driver's batch means

    def extras(self, ctx, st):
        s = st.chains.stats.sum(0)
        prm = ctx.params
        return {
            "b": np.array(st.b),
            "acceptance_large": s[ST_A_LARGE] / s[ST_N_LARGE] if s[ST_N_LARGE] else math.nan,
            "acceptance_small": s[ST_A_SMALL] / s[ST_N_SMALL] if s[ST_N_SMALL] else math.nan,
            "large_steps": int(s[ST_N_LARGE]), "small_steps": int(s[ST_N_SMALL]),
            "bad_paths": int(s[ST_BAD]),
            "chains": prm.n_chains, "mutations_per_chain": prm.n_steps, "bootstrap": prm.n_boot,
            "state_columns": prm.n_cols,
        }


registry.register(registry.Integrator(
    name="pssmlt", render_pass=None, make_params=make_mlt_params, unbiased=True,
    description="primary-sample-space Metropolis light transport over pt-mis: bootstrap, large and small "
                "steps, expected values (Lecture §13; Kelemen et al. 2002)",
    kind="iterative", method=PSSMLTMethod(),
    spp_means="iterations: independent runs of `mutations` (4) mutations per pixel over `chains` chains "
              "after a bootstrap of `bootstrap` paths"))
