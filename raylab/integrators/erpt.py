"""Energy redistribution path tracing, ``erpt`` (lecture §13; Cline, Talbot, Egbert 2005).

A path tracer whose samples are redistributed by short Metropolis chains: every path-tracing
sample x of a pixel (``samples`` per pixel per iteration, ``pt-mis`` in primary sample space,
``raylab.integrators._mltcommon``) carries the energy e = f(x)/(S·W·H) (f the luminance of its
radiance, S·W·H the samples of the film's primary sample space), and starts

    n = ⌊ξ + e / (N·e_d)⌋   chains   (ξ uniform; E[n] = e / (N·e_d))

of N = ``chain_length`` mutations each. Every chain deposits the energy quantum e_d at the state
it is in after each mutation ("equal deposition"), as e_d·W·H·L/f into that state's pixel. The
chains' starts are then distributed ∝ f (a sample's chance to start a chain is proportional to
its energy) and a Metropolis chain keeps that distribution, so every deposit is an unbiased
estimate of its share of the image and the expected total from x is its energy e: the image is
unbiased for any fixed e_d. The quantum is set from an independent pilot (``bootstrap`` paths,
b̂ = mean f) as e_d = b̂ / (N·``chains_per_sample``·S·W·H), so the film gets about
``chains_per_sample`` chains per sample; because the pilot is independent of the samples it
does not bias them. (In the rare iteration whose pilot finds no light, b̂ is taken from the
samples themselves: only then is e_d correlated with them.)

Mutations (no large steps: ERPT's chains stay local, the path tracer supplies the global
exploration): with probability ``lens`` (½) a **lens perturbation** — Kelemen's exponential small
step (s₁, s₂) of the film position (dimensions 0, 1) with every other number kept, so the path is
retraced through a nearby pixel with the same sampling decisions — else a **caustic
perturbation** — the small step of every other number with the film position kept. These are
primary-sample-space versions of Cline et al.'s path-space lens and caustic perturbations (which
move the eye sub-path and the light-side direction of the path); both are symmetric, so
a = min(1, f(ȳ)/f(x̄)).

What one iteration is (``spp`` counts them): S samples per pixel, their chains, and a pilot:
iterations are independent, so the driver's batch means over iterations are the standard error.
Unbiased in expectation (above); non-finite samples are dropped (counted). Where it helps: a
bright, rare path found by the path tracer (a caustic, light through a gap) is spread over its
neighbourhood instead of making a firefly; where it does not: chains of length N cannot carry
energy further than N small steps, so at short chains ERPT is a smoothed path tracer.

Options: ``samples`` (S, 1), ``chain_length`` (32), ``chains_per_sample`` (0.5), ``lens`` (0.5),
``bootstrap`` (default W·H), ``s1``, ``s2``, ``pss_bounces`` (6), ``expected_values`` (False: Cline's deposits
at the current state; True: Veach's expected values).

References
----------
.. [1] D. Cline, J. Talbot, P. Egbert, "Energy redistribution path tracing", SIGGRAPH 2005.
.. [2] E. Veach, PhD thesis, Stanford, 1997, §11.4.2 (lens and caustic perturbations).
.. [3] C. Kelemen et al., Computer Graphics Forum 21(3), 2002 (the small step).
"""
import math
from typing import NamedTuple

import numpy as np
from numba import prange

from raylab._jit import pjit
from raylab.core.rng import uniform_array
from raylab.integrators import registry
from raylab.integrators._mltcommon import (MUT_ERPT, ST_A_REST, ST_A_SMALL, ST_BAD, ST_N_REST, ST_N_SMALL, ST_RAYS,
                                           TAG_COIN, bootstrap_paths, iteration_seed, pss_path, start_chains)
from raylab.integrators.common import check_opts
from raylab.integrators.mlt import SEGMENT_STEPS, ChainState, _opt_bool, _opt_float, _opt_int, path_options
from raylab.sampling.sampler import make_pss_sampler
from raylab.sampling.streams import MLT_STREAM0

MAX_BATCH_RECORDS = 1 << 20
"""Splat records of one batch of chains (32 MiB): chains run in batches of at most this many deposits."""
MAX_BATCH_CHAINS = 16384
"""Chains of one batch (their two state rows: 24 MiB at the default 92 columns)."""


class ERPTParams(NamedTuple):
    """Parameters of ``erpt`` (module docstring)."""
    max_depth: int
    rr_depth: int
    nee: int
    s1: float
    s2: float
    n_cols: int
    n_steps: int            # N, mutations per chain
    chains_per_sample: float
    p_lens: float
    n_boot: int
    expected: int
    samples: int            # path-tracing samples per pixel per iteration


def make_erpt_params(frozen, opts):
    """``ERPTParams`` from the scene settings and ``opts``; ValueError for a bad or unknown option."""
    name = "erpt"
    check_opts(opts, ("chain_length", "chains_per_sample", "lens", "bootstrap", "s1", "s2", "pss_bounces",
                      "expected_values", "samples"), name)
    max_depth, rr_depth, nee, s1, s2, n_cols = path_options(frozen, opts, name)
    npix = int(frozen.camera.width) * int(frozen.camera.height)
    n_steps = _opt_int(opts, "chain_length", 32, 1, name)
    cps = _opt_float(opts, "chains_per_sample", 0.5, 0.0, 1e6, name, lo_open=True)
    p_lens = _opt_float(opts, "lens", 0.5, 0.0, 1.0, name)
    n_boot = _opt_int(opts, "bootstrap", npix, 1, name)
    expected = _opt_bool(opts, "expected_values", False, name)
    samples = _opt_int(opts, "samples", 1, 1, name)
    return ERPTParams(max_depth, rr_depth, nee, s1, s2, n_cols, n_steps, cps, p_lens, n_boot, int(expected),
                      samples)


@pjit
def pixel_samples(scene, cam, smp, prm, n, fs, rays):
    """Luminance ``fs[s]`` of ``pt-mis`` sample s, the ``s % samples``-th of pixel
    ``s // samples`` (stream ``MLT_STREAM0 + s``, index 1 of ``smp``'s seed; the pilot uses
    index 0)."""
    W = cam.width
    for s in prange(n):
        p = s // prm.samples
        y = p // W
        x = p - y * W
        res = pss_path(scene, cam, smp, prm, MLT_STREAM0 + s, np.int64(1), float(x), float(y), 1.0, 1.0)
        fs[s] = res[3]
        rays[s] = res[5]


class ERPTState:
    def __init__(self, ctx):
        prm = ctx.params
        npix = ctx.film.n_pixels
        per_step = 2 if prm.expected else 1
        steps = min(prm.n_steps, SEGMENT_STEPS)
        self.batch = int(max(1, min(MAX_BATCH_RECORDS // (per_step * steps), MAX_BATCH_CHAINS)))
        self.chains = ChainState(self.batch, prm.n_cols, steps, per_step)
        self.fb = np.zeros(prm.n_boot)
        self.rays_b = np.zeros(prm.n_boot, dtype=np.int64)
        self.fs = np.zeros(npix * prm.samples)
        self.rays_s = np.zeros(npix * prm.samples, dtype=np.int64)
        self.n_chains = []            # chains started in every iteration
        self.b = []


class ERPTMethod:
    """The iterative method behind ``erpt`` (registry contract; module docstring)."""

    metropolis = True
    """The pixel values are deposit counts: exact only in expectation, even in a furnace."""

    def init_state(self, ctx):
        return ERPTState(ctx)

    def _iterate(self, ctx, st, i, n_smp, n_boot, force=False):
        prm = ctx.params
        ch = st.chains
        seed_i = iteration_seed(ctx.seed, i)
        smp_i = make_pss_sampler(ch.u, seed_i)
        # ---- the pilot: b̂ = mean f of independent paths, which sets the energy quantum ----
        bootstrap_paths(ctx.arrays, ctx.cam, smp_i, prm, n_boot, st.fb, st.rays_b)
        rays = int(st.rays_b[:n_boot].sum())
        b = float(np.sum(st.fb[:n_boot])) / n_boot
        # ---- ``samples`` path-tracing samples per pixel ----
        pixel_samples(ctx.arrays, ctx.cam, smp_i, prm, n_smp, st.fs, st.rays_s)
        rays += int(st.rays_s[:n_smp].sum())
        fs = st.fs[:n_smp]
        if not b > 0.0:
            b = float(fs.sum()) / n_smp          # no light in the pilot (module docstring)
        if force and not b > 0.0:
            b = 1.0
        st.b.append(b)
        if not b > 0.0:
            st.n_chains.append(0)
            return rays
        # ---- chains per sample: n = ⌊ξ + e/(N·e_d)⌋ = ⌊ξ + chains_per_sample·f/b̂⌋ ----
        xi = uniform_array(int(np.uint64(seed_i) ^ TAG_COIN) >> 1, n_smp, 1, stream=1 << 21)[:, 0]
        n_per = np.floor(xi + prm.chains_per_sample * fs / b).astype(np.int64)
        if force:
            n_per[:] = 1                         # the compile probe: run every kernel once
        src = np.repeat(np.arange(n_smp, dtype=np.int64), n_per)
        st.n_chains.append(int(src.size))
        scale = b / (prm.n_steps * prm.chains_per_sample * prm.samples)       # e_d·W·H
        for k, c0 in enumerate(range(0, src.size, st.batch)):
            part = src[c0:c0 + st.batch]
            n = part.size
            ch.stats[:n, ST_RAYS] = 0.0
            start_chains(ctx.arrays, ctx.cam, smp_i, prm, n, MLT_STREAM0 + part, 1, part // prm.samples, ch.u, ch.cur,
                         ch.fx, ch.Lx, ch.px, ch.stats)
            smp_k = make_pss_sampler(ch.u, iteration_seed(ctx.seed, i, k + 1))
            ch.run(ctx, smp_k, n, 0, prm.n_steps, scale, MUT_ERPT, prm.p_lens, prm.expected)
            rays += int(ch.stats[:n, ST_RAYS].sum())
        return rays

    def warmup(self, ctx, st):
        self._iterate(ctx, st, 0, 1, 1, force=True)
        st.b = []
        st.n_chains = []
        st.chains.stats[:] = 0.0

    def iterate(self, ctx, st, i):
        return self._iterate(ctx, st, i, ctx.film.n_pixels * ctx.params.samples, ctx.params.n_boot)

    def finish(self, ctx, st):
        return None               # independent iterations: the driver's batch means

    def extras(self, ctx, st):
        s = st.chains.stats.sum(0)
        return {
            "b": np.array(st.b), "chains": np.array(st.n_chains),
            "acceptance_lens": s[ST_A_SMALL] / s[ST_N_SMALL] if s[ST_N_SMALL] else math.nan,
            "acceptance_caustic": s[ST_A_REST] / s[ST_N_REST] if s[ST_N_REST] else math.nan,
            "lens_steps": int(s[ST_N_SMALL]), "caustic_steps": int(s[ST_N_REST]), "bad_paths": int(s[ST_BAD]),
            "chain_length": ctx.params.n_steps, "state_columns": ctx.params.n_cols,
        }


registry.register(registry.Integrator(
    name="erpt", render_pass=None, make_params=make_erpt_params, unbiased=True,
    description="energy redistribution path tracing: pt-mis samples spread by short Metropolis chains with "
                "lens and caustic perturbations, equal deposition (Lecture §13; Cline et al. 2005)",
    kind="iterative", method=ERPTMethod(),
    spp_means="iterations: `samples` (1) pt-mis samples per pixel and their chains of `chain_length` mutations"))
