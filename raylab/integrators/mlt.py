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

What one iteration is (``spp`` counts them): ``mutations``·W·H more mutations of **persistent
chains**. The chains are split into ``groups`` (G) independent groups; each group is bootstrapped
once, in the first iteration — ``bootstrap`` independent paths of its own give b̂_g = mean f and
its ``chains``/G chain starts, drawn from them with probability ∝ f — and from then on its chains
only continue: each keeps its state vector, f and current contribution (L, pixel) from one
iteration to the next, and iteration i makes steps i·n .. (i+1)·n − 1 of every chain (the step
index, and so iteration i, enters the counters of its random numbers). Because b̂_g and the
starts come from the same bootstrap, E[b̂_g·h(x̄_t)/f(x̄_t)] = ∫h for every step t of a chain
(the resampled start has the "density" f·b̂/∫f in expectation, which the chain keeps): the
start-up bias is removed exactly, not burnt in, at any chain length. Group g splats into an image
of its own, normalised by its own b̂_g and its own mutation count; the image is the mean of the G
group images and its standard error their spread, σ = std_g / √G (returned by ``finish``: the
groups share nothing, while successive iterations of a chain are correlated, so the driver's
batch means over iterations would underestimate it). Each iteration still writes its part (the
mean over groups of b̂_g × its splats) into the film frame for the progress display; the mean of
those frames is the image, but their spread is not its error (a ``rel_error`` budget stops early);
``finish`` replaces the film's batch means by the G group means (``RenderResult.batch_means``).

Why these defaults: G = 32 groups give an error estimate with 31 degrees of freedom (with 8, a
z of 5.5 in one of 200 pixels is a 1-in-6 event and the error of the error is 25 %) at the cost
of one bootstrap of 262 144 paths in all, 8 192 a group, drawn once. The bootstrap is the one
error that iterations do not reduce: b̂_g scales group g's whole image, so the image keeps a
relative error of about sd(f)/(mean f · sqrt(G · bootstrap)) however long it runs, and with too
few paths a heavy-tailed f makes b̂ and the error estimate unreliable (``veach_mis`` with 1 024
paths a group: the groups agree with each other but not with Mitsuba, mean z² 22; with 8 192,
1.1). On ``gap`` b̂'s relative error is 0.13 a group, 0.02 for the image: 0.2 % of its relMSE at
8 s; raise ``bootstrap`` for long renders. 1000 chains in all (992: 31 a group) are enough
starts to cover the film yet make a thousand steps and more each in seconds (240 chains did as
well on ``gap``, 4000 worse: too few steps each); 16 mutations per pixel per iteration keep the
per-iteration overhead small (at 4, 1000 chains made a third fewer mutations in the same time).

Options (``render(..., option=value)``, ``--opt key=value``):

``mutations``   mutations per pixel per iteration (default 16)
``chains``      persistent chains in all (default min(1000, mutations·W·H), a multiple of ``groups``;
                at least ``groups``)
``groups``      independent groups of chains, each with its own bootstrap and image (default 32, >= 2)
``bootstrap``   bootstrap paths per group, drawn once (default 262 144 / groups: 8 192)
``large_step``  probability of a large step (0.3); ``s1``, ``s2``: Kelemen's 1/1024, 1/64
``pss_bounces`` bounces whose dimensions the chain state holds (6); deeper ones get fresh
                numbers at every proposal (an independence move: still exact)
``expected_values``  record proposal and current state weighted by a, 1 − a (True) or the
                state after the decision (False)
``bidirectional``  run the chains over ``bdpt`` instead of ``pt-mis`` (False; ``pssmlt-bdpt`` is
                ``pssmlt`` with True, Mitsuba 0.6's default): ``raylab.integrators._mltbdpt``
``lens``, ``lens_s2``  with ``bidirectional``: probability of the lens perturbation (0.5; the film
                position moved by Kelemen's step up to ``lens_s2`` = 1/4, every other number
                kept) — the small step takes the rest, 1 − ``large_step`` − ``lens``

Where it wins and where it does not: a chain that found a hard-to-sample path (light through a
narrow gap, a caustic seen in a mirror) explores its neighbourhood with small steps, so such
paths are found once and reused; the price is correlated noise (blotches at short runs), a
brightness that depends on b̂ (each group image's mean is its b̂_g), and cost where paths
are easy. Unbiased in expectation (above) except that non-finite samples are dropped (counted).
Measured (equal-time renders of ``gap`` at 64² as the ``mlt`` suite does, 8 s, seeds 0 and 1,
2 shared, loaded AMD EPYC cores, one run): relMSE 0.21 / 0.26 against pt-mis's 0.18 / 0.18 and
bdpt's 0.10 / 0.096 — 0.76× pt-mis's efficiency 1/(relMSE·t), bdpt 1.8×. The independent runs it
made before (≈ 100 mutations a chain, a bootstrap per iteration) gave 0.43 in the same conditions:
persistent chains double the efficiency, but the target of 3× pt-mis is not met. The error falls
like 1/mutations whatever the chain count (240 to 1000), so on ``gap`` a mutation is worth about
a pt-mis sample while costing more: the chains make 36 % small-step and 3 % large-step
acceptances (35–85 % and 3–50 % over the scenes), and a mutation costs about 1.5× a pt-mis
sample (the eager mutation and the splats). Its errors are honest: MSE/σ² 0.96–1.11 on cbox
(4 renders of 4 s at 64², mean 1.02; relMSE 8e-3) and 0.94–1.04 on ``gap``.

Over BDPT (``pssmlt-bdpt``) the chains win on ``gap``: at its own 256² and 30 s each (``raylab
bench --suite mlt --scene gap --scale 1 --time 30 --seeds 2 --integrator pt-mis --integrator
bdpt --integrator pssmlt --integrator pssmlt-bdpt``, one run) relMSE 0.048 against pt-mis's
0.156, bdpt's 0.056 and 0.124 over pt-mis: **3.1× pt-mis's efficiency** and 1.1× bdpt's. What
makes the difference is the lens perturbation: it moves the film position and keeps the light
sub-path, so the connections of a light path that passed the slit keep their value wherever
the camera vertex goes (small-step acceptance 0.48, large 0.15); without it, the same chains
had 0.6× the efficiency at 64². At 64² and 8 s (the ``mlt`` suite's scale) the chains have
fewer pixels to cover per chain but pay the fixed bootstrap: 2.5× pt-mis, 0.8× bdpt.
Not yet: lazy mutation. ``lectures/13_mlt_erpt.py`` shows it.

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
from raylab.integrators._mltcommon import (MUT_KELEMEN, N_STATS, ST_A_LARGE, ST_A_REST, ST_A_SMALL, ST_BAD,
                                           ST_N_LARGE, ST_N_REST, ST_N_SMALL, ST_RAYS, ST_TRUNC, bootstrap_paths,
                                           iteration_seed, n_cols_for, resample, run_chains, start_chains)
from raylab.integrators.common import check_opts, resolve_depths, scene_features
from raylab.sampling.pss import S1, S2
from raylab.sampling.sampler import make_pss_sampler
from raylab.sampling.streams import MLT_STREAM0

SEGMENT_STEPS = 256
"""Steps a chain makes between two flushes of its splat records to the frame."""
DEFAULT_GROUPS = 32
"""Independent groups of chains (module docstring: the standard error has G − 1 degrees of freedom)."""
DEFAULT_CHAINS = 1000
"""Chains in all (at most the mutations of one iteration), split evenly over the groups."""
DEFAULT_BOOTSTRAP = 262_144
"""Bootstrap paths in all, drawn once and split evenly over the groups."""
DEFAULT_MUTATIONS = 16
"""Mutations per pixel per iteration."""
DEFAULT_LENS = 0.5
"""Chains over bdpt: probability of the lens perturbation (``raylab.integrators._mltbdpt``)."""
DEFAULT_LENS_S2 = 0.25
"""Its largest step, a quarter of the film."""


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
    n_boot: int           # bootstrap paths per group
    expected: int
    n_groups: int         # independent groups of chains (their spread is the standard error)
    bidirectional: int    # 1: the chains run over bdpt (raylab.integrators._mltbdpt), 0: over pt-mis
    p_lens: float         # bidirectional: probability of the lens perturbation (film position only)
    s2_lens: float        # its largest step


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


def make_mlt_params(frozen, opts, name="pssmlt"):
    """``MLTParams`` from the scene settings and ``opts`` (module docstring); ValueError for a bad
    or unknown option (naming ``name``)."""
    check_opts(opts, ("mutations", "chains", "bootstrap", "large_step", "s1", "s2", "pss_bounces",
                      "expected_values", "groups", "bidirectional", "lens", "lens_s2"), name)
    max_depth, rr_depth, nee, s1, s2, n_cols = path_options(frozen, opts, name)
    npix = int(frozen.camera.width) * int(frozen.camera.height)
    m = _opt_int(opts, "mutations", DEFAULT_MUTATIONS, 1, name) * npix
    groups = _opt_int(opts, "groups", DEFAULT_GROUPS, 2, name)
    chains = _opt_int(opts, "chains", groups * max(1, min(DEFAULT_CHAINS, m) // groups), 1, name)
    if chains < groups:
        raise ValueError(f"{name}: chains must be at least groups ({groups}), got {chains!r}")
    per_group = chains // groups
    n_boot = _opt_int(opts, "bootstrap", max(1, DEFAULT_BOOTSTRAP // groups), 1, name)
    p_large = _opt_float(opts, "large_step", 0.3, 0.0, 1.0, name)
    expected = _opt_bool(opts, "expected_values", True, name)
    bidirectional = _opt_bool(opts, "bidirectional", False, name)
    if not bidirectional and (opts.get("lens") is not None or opts.get("lens_s2") is not None):
        raise ValueError(f"{name}: lens and lens_s2 need bidirectional=True (chains over bdpt)")
    p_lens = _opt_float(opts, "lens", DEFAULT_LENS if bidirectional else 0.0, 0.0, 1.0, name)
    if p_large + p_lens > 1.0:
        raise ValueError(f"{name}: large_step + lens must be at most 1, got {p_large} + {p_lens}")
    s2_lens = _opt_float(opts, "lens_s2", DEFAULT_LENS_S2, 0.0, 0.5, name, lo_open=True)
    if not (s1 <= s2_lens < 0.5):
        raise ValueError(f"{name}: need s1 <= lens_s2 < 1/2, got s1={s1}, lens_s2={s2_lens}")
    n_steps = -(-m // (per_group * groups))
    return MLTParams(max_depth, rr_depth, nee, s1, s2, p_large, n_cols, per_group * groups, n_steps, n_boot,
                     int(expected), groups, int(bidirectional), p_lens, s2_lens)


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

    def bootstrap(self, ctx, smp, n, fb, rays):
        """f of ``n`` independent film-wide paths (``bootstrap_paths``)."""
        bootstrap_paths(ctx.arrays, ctx.cam, smp, ctx.params, n, fb, rays)

    def start(self, ctx, smp, n, src):
        """Rows 0 .. n-1 start at the bootstrap paths of streams ``src`` (``start_chains``)."""
        start_chains(ctx.arrays, ctx.cam, smp, ctx.params, n, src, 0, np.full(n, -1, dtype=np.int64), self.u,
                     self.cur, self.fx, self.Lx, self.px, self.stats)

    def run(self, ctx, smp, n, t0, t1, scale, mode, p_choice, expected, sink=None):
        """Steps t0 .. t1-1 of chains 0 .. n-1, their splats added to the frame in chain order
        (or handed to ``sink(self, n)`` after every segment)."""
        done = t0
        while done < t1:
            t_end = min(t1, done + self.cap // (2 if expected else 1))
            with numba.parallel_chunksize(1):     # chains differ in cost: threads take them one by one
                run_chains(ctx.arrays, ctx.cam, smp, ctx.params, n, done, t_end, self.u, self.cur, self.fx, self.Lx,
                           self.px, self.stats, self.rec_pix, self.rec_rgb, self.cap, self.count, scale, mode,
                           p_choice, expected)
            if sink is None:
                add_splat_records(ctx.film.frame, ctx.film.frame_bad, self.rec_pix, self.rec_rgb, self.base[:n],
                                  self.count[:n])
            else:
                sink(self, n)
            done = t_end


class MLTState:
    """The persistent chains of ``G`` groups (rows ``g·C/G ..`` of ``chains``), each group's b̂
    and its splats summed over the iterations (without b̂: ``acc[g]``)."""

    def __init__(self, ctx):
        prm = ctx.params
        if prm.bidirectional:
            from raylab.integrators._mltbdpt import BidirChains
            self.chains = BidirChains(ctx, prm.n_chains, prm.n_cols)
        else:
            self.chains = ChainState(prm.n_chains, prm.n_cols, min(prm.n_steps, SEGMENT_STEPS),
                                     2 if prm.expected else 1)
        G = prm.n_groups
        n = ctx.film.n_pixels
        self.fb = np.zeros(G * prm.n_boot)
        self.rays_b = np.zeros(G * prm.n_boot, dtype=np.int64)
        self.b = np.zeros(G)              # b̂ of every group
        self.acc = np.zeros((G, n, 3))    # Σ over iterations of the group's splats (scale without b̂)
        self.it = np.zeros((G, n, 3))     # this iteration's splats of each group
        self.it_bad = np.zeros((G, n), dtype=np.int64)
        self.started = False
        self.iterations = 0


class PSSMLTMethod:
    """The iterative method behind ``pssmlt`` (registry contract; module docstring)."""

    metropolis = True
    """The pixel values are visit frequencies: exact only in expectation, even in a furnace."""
    bootstrap_normalised = True
    """The whole image of a group is scaled by its b̂: every pixel shares b̂'s error."""

    def init_state(self, ctx):
        return MLTState(ctx)

    def _start(self, ctx, st, n_boot, per_group, force=False):
        """The bootstrap of every group (group g: paths g·n_boot .. of one bootstrap, i.e. streams of
        their own) and its chains' starts resampled ∝ f from it. Returns the rays traced."""
        prm = ctx.params
        ch = st.chains
        G = prm.n_groups
        seed = iteration_seed(ctx.seed, 0)
        smp = ch.sampler(seed)
        nb = G * n_boot
        ch.bootstrap(ctx, smp, nb, st.fb, st.rays_b)
        rays = int(st.rays_b[:nb].sum())
        src = np.zeros(G * per_group, dtype=np.int64)
        for g in range(G):
            fb = st.fb[g * n_boot:(g + 1) * n_boot]
            if force and not np.sum(fb) > 0.0:
                fb[:] = 1.0           # the compile probe: run every kernel once, whatever the path found
            st.b[g] = float(np.sum(fb)) / n_boot
            if st.b[g] > 0.0:
                pick = resample(fb, per_group, iteration_seed(ctx.seed, 0, g + 1))
            else:                     # no light found: the group's image is black (b̂ = 0), its chains idle
                pick = np.zeros(per_group, dtype=np.int64)
            src[g * per_group:(g + 1) * per_group] = MLT_STREAM0 + g * n_boot + pick
        n = G * per_group
        ch.stats[:n, ST_RAYS] = 0.0
        ch.start(ctx, smp, n, src)
        st.started = True
        return rays + int(ch.stats[:n, ST_RAYS].sum())

    def _steps(self, ctx, st, i, per_group, n_steps):
        """Steps i·n_steps .. (i+1)·n_steps − 1 of every chain (the iteration index enters the
        counters), their splats summed per group; the film frame gets the mean over the groups of
        b̂_g times them (an estimate of the image, correlated with the other iterations')."""
        prm = ctx.params
        ch = st.chains
        G = prm.n_groups
        n = G * per_group
        st.it[:] = 0.0
        st.it_bad[:] = 0

        def sink(chs, n_run):
            for g in range(G):
                sl = slice(g * per_group, (g + 1) * per_group)
                add_splat_records(st.it[g], st.it_bad[g], chs.rec_pix, chs.rec_rgb, chs.base[sl], chs.count[sl])

        ch.stats[:n, ST_RAYS] = 0.0
        scale = ctx.film.n_pixels / (per_group * n_steps)
        smp = ch.sampler(iteration_seed(ctx.seed, 0))
        if prm.bidirectional:
            ch.run(ctx, smp, n, i * n_steps, (i + 1) * n_steps, scale, sink)
        else:
            ch.run(ctx, smp, n, i * n_steps, (i + 1) * n_steps, scale, MUT_KELEMEN, prm.p_large, prm.expected, sink)
        st.acc += st.it
        frame = ctx.film.frame
        for g in range(G):
            frame += (st.b[g] / G) * st.it[g]
        ctx.film.frame_bad += st.it_bad.sum(0)
        st.iterations += 1
        return int(ch.stats[:n, ST_RAYS].sum())

    def warmup(self, ctx, st):
        self._start(ctx, st, 1, 1, force=True)
        self._steps(ctx, st, 0, 1, 1)
        st.started = False
        st.iterations = 0
        st.acc[:] = 0.0
        st.b[:] = 0.0
        st.chains.stats[:] = 0.0

    def iterate(self, ctx, st, i):
        prm = ctx.params
        per_group = prm.n_chains // prm.n_groups
        rays = 0 if st.started else self._start(ctx, st, prm.n_boot, per_group)
        return rays + self._steps(ctx, st, i, per_group, prm.n_steps)

    def group_images(self, ctx, st):
        """(G, H, W, 3): every group's image, b̂_g · W·H / M_g · Σ splats (M_g its mutations)."""
        h, w = ctx.film.height, ctx.film.width
        return (st.b[:, None, None] * st.acc / max(st.iterations, 1)).reshape(-1, h, w, 3)

    def finish(self, ctx, st):
        if st.iterations == 0:
            return None
        imgs = self.group_images(ctx, st)
        G = imgs.shape[0]
        # the batch means reported (RenderResult.batch_means) are the groups' image means: independent
        # batches, whose spread is the error of the image mean (the iterations' frames are correlated)
        ctx.film.frame_means = list(imgs.reshape(G, -1, 3).mean(1))
        truncated = int(st.chains.stats[:, ST_TRUNC].sum())
        if truncated:       # as bdpt warns: the chains' paths longer than the capacity are missing
            import warnings
            warnings.warn(f"{ctx.integrator}: {truncated} sub-paths reached the vertex capacity and were cut "
                          f"(their longer paths are missing)", RuntimeWarning, stacklevel=3)
        return imgs.mean(0), imgs.std(0, ddof=1) / math.sqrt(G)   # independent groups: honest errors

    def extras(self, ctx, st):
        s = st.chains.stats.sum(0)
        prm = ctx.params
        lens = {}
        if prm.bidirectional:
            lens = {"acceptance_lens": s[ST_A_REST] / s[ST_N_REST] if s[ST_N_REST] else math.nan,
                    "lens_steps": int(s[ST_N_REST])}
        return {**lens,
            "b": st.b.copy(),
            "acceptance_large": s[ST_A_LARGE] / s[ST_N_LARGE] if s[ST_N_LARGE] else math.nan,
            "acceptance_small": s[ST_A_SMALL] / s[ST_N_SMALL] if s[ST_N_SMALL] else math.nan,
            "large_steps": int(s[ST_N_LARGE]), "small_steps": int(s[ST_N_SMALL]),
            "bad_paths": int(s[ST_BAD]), "truncated": int(s[ST_TRUNC]), "groups": prm.n_groups,
            "chains": prm.n_chains, "mutations_per_chain": prm.n_steps * st.iterations,
            "mutations_per_chain_per_iteration": prm.n_steps, "bootstrap": prm.n_boot,
            "state_columns": prm.n_cols,
        }


registry.register(registry.Integrator(
    name="pssmlt", render_pass=None, make_params=make_mlt_params, unbiased=True,
    description="primary-sample-space Metropolis light transport over pt-mis: bootstrap, large and small "
                "steps, expected values (Lecture §13; Kelemen et al. 2002)",
    kind="iterative", method=PSSMLTMethod(),
    spp_means="iterations: `mutations` (16) more mutations per pixel of the persistent chains (`chains`, in "
              "`groups` independent groups, each bootstrapped once from `bootstrap` paths)"))


def _make_bidir_params(frozen, opts):
    if opts.get("bidirectional") is not None and opts.get("bidirectional") is not True:
        raise ValueError(f"pssmlt-bdpt: bidirectional is always true here, got {opts['bidirectional']!r} "
                         f"(use pssmlt for chains over pt-mis)")
    return make_mlt_params(frozen, {**opts, "bidirectional": True}, "pssmlt-bdpt")


registry.register(registry.Integrator(
    name="pssmlt-bdpt", render_pass=None, make_params=_make_bidir_params, unbiased=True,
    description="pssmlt over bidirectional path tracing, with a lens perturbation (Kelemen et al. 2002; Mitsuba's "
                "pssmlt with bidirectional=true)",
    kind="iterative", method=PSSMLTMethod(),
    spp_means="iterations: `mutations` (16) more mutations per pixel of the persistent chains (`chains`, in "
              "`groups` independent groups, each bootstrapped once from `bootstrap` paths)"))
