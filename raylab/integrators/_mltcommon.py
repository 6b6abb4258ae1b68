"""What ``pssmlt`` and ``erpt`` share: paths as points of primary sample space, the bootstrap,
and one Markov-chain kernel (lecture §13).

A path is the vector of uniforms ``pt-mis`` consumes (``raylab.sampling.sampler``, kind ``pss``):
columns 0 and 2 (dimensions 0 and 1) place the sample on the whole film, at film position
(u₀·W, u₁·H), so one chain wanders over every pixel; the rest are the path tracer's own
dimensions. The function on that space is the path's radiance L(u) (RGB) and the chains' target
is its luminance f(u) = Y(L(u)) (Kelemen et al.'s scalar contribution function).

The chain's state vector holds the first ``n_cols`` columns, enough for ``pss_bounces``
bounces of ``pt-mis``. Longer paths read their further dimensions from independent numbers that
are fresh at every proposal (``make_pss_sampler``): that tail is proposed by an independence
move, which is symmetric, so the acceptance min(1, f(ȳ)/f(x̄)) is still exact; the chain just
does not explore deep bounces locally. The current state is never re-evaluated (its f, L and
pixel are kept), so its tail need not be stored. Mutations are eager
(``raylab.sampling.pss``: every stored column is perturbed, not only those the last path read):
O(n_cols) per proposal; only the even columns (the camera dimensions, all that ``pt-mis``
reads) are mutated.

Random numbers: everything an iteration draws is a function of a seed of its own,
``iteration_seed(seed, i[, batch])``: the bootstrap paths (stream ``MLT_STREAM0 + j``, index 0),
ERPT's path-tracing samples (stream ``MLT_STREAM0 + pixel``, index 1), and per chain row the
mutations, acceptance coins and proposal tails (stream = the row, index = the step). Rows are
processed in parallel, each writing splat records into its own slice, which are added to the
frame in row order: the image is bit-identical for a seed at any thread count.

References
----------
.. [1] C. Kelemen, L. Szirmay-Kalos, G. Antal, F. Csonka, "A simple and robust mutation strategy
   for the Metropolis light transport algorithm", Computer Graphics Forum 21(3), 2002.
.. [2] M. Pharr, W. Jakob, G. Humphreys, "Physically Based Rendering", 4th ed., §13.4
   (``MLTIntegrator``: bootstrap, chains, expected-value splats).
.. [3] E. Veach, PhD thesis, Stanford, 1997, §11.3.3 (start-up bias), §11.5 (expected values).
"""
import math

import numpy as np
from numba import prange

from raylab._jit import njit, pjit
from raylab.camera import generate_ray
from raylab.core.rng import hash_u64, uniform01
from raylab.estimators.metropolis import acceptance
from raylab.integrators._pathcommon import trace_path_mis
from raylab.sampling.pss import large_step, small_step
from raylab.sampling.sampler import pss_column, sample_2d
from raylab.sampling.streams import CAMERA_DIM0, DIMS_PER_BOUNCE, LIGHT_DIM0, MLT_STREAM0

TAG_COIN = np.uint64(0x3C6EF372FE94F82B)     # acceptance coins and step kinds: a hash domain of their own
TAG_ITER = np.uint64(0xA54FF53A5F1D36F1)
LENS_DIMS = 2
"""Dimensions 0–1 (columns 0 and 2), the film position: what ERPT's lens perturbation moves."""

MUT_KELEMEN = 0   # large step with probability p_large, else the small step of every column
MUT_ERPT = 1      # the lens perturbation (film position) with probability p_lens, else the rest

# columns of the per-row statistics
ST_N_LARGE, ST_A_LARGE, ST_N_SMALL, ST_A_SMALL, ST_N_REST, ST_A_REST, ST_RAYS, ST_BAD, ST_TRUNC = range(9)
N_STATS = 9       # ST_TRUNC: sub-paths cut at the vertex capacity (the chains over bdpt)


def iteration_seed(seed, i, batch=0):
    """The seed of iteration ``i`` (and chain batch ``batch``), below 2⁶³ (a PSSSampler seed)."""
    h = hash_u64(np.uint64(seed) ^ TAG_ITER, np.uint64(i), np.uint64(batch), np.uint64(0))
    return int(h >> np.uint64(1))


def n_cols_for(bounces):
    """State columns that hold the camera dimensions of ``bounces`` bounces of ``pt-mis``."""
    return 2 * (CAMERA_DIM0 + DIMS_PER_BOUNCE * int(bounces))


@njit(_nrt=False)
def pss_path(scene, cam, smp, prm, stream, index, fx0, fy0, sx, sy):
    """``pt-mis`` at a point of primary sample space.

    The film position is (fx0 + u₀·sx, fy0 + u₁·sy) with (u₀, u₁) dimensions 0 and 1 of
    (stream, index): (0, 0, W, H) for a point of the whole film, (x, y, 1, 1) for a sample of
    pixel (x, y). Returns (r, g, b, f, pixel, rays, bad): the radiance, its luminance f (0 for a
    non-finite sample, flagged ``bad``), the flat pixel and the rays traced.
    """
    u0, u1 = sample_2d(smp, stream, index, np.int64(0))
    fx = fx0 + u0 * sx
    fy = fy0 + u1 * sy
    o, d = generate_ray(cam, fx, fy)
    L = trace_path_mis(scene, smp, stream, index, o, d, prm.max_depth, prm.rr_depth, prm.nee)
    px = min(max(int(fx), 0), cam.width - 1)
    py = min(max(int(fy), 0), cam.height - 1)
    r = L[0]
    g = L[1]
    b = L[2]
    bad = 0
    f = 0.212671 * r + 0.715160 * g + 0.072169 * b
    if not (math.isfinite(f) and r >= 0.0 and g >= 0.0 and b >= 0.0):
        bad = 1
        f = 0.0
    if not f > 0.0:
        f = 0.0
    return r, g, b, f, py * cam.width + px, L[3], bad


@pjit
def bootstrap_paths(scene, cam, smp, prm, n, fb, rays):
    """Luminance ``fb[j]`` of ``n`` independent paths over the film (stream ``MLT_STREAM0 + j``,
    index 0 of ``smp``'s seed): the bootstrap of the normalisation b = ∫f [Kelemen 2002 §5]."""
    W = float(cam.width)
    H = float(cam.height)
    for j in prange(n):
        res = pss_path(scene, cam, smp, prm, MLT_STREAM0 + j, np.int64(0), 0.0, 0.0, W, H)
        fb[j] = res[3]
        rays[j] = res[5]


@njit(inline="always")
def _dim_of_column(col):
    # inverse of pss_column: even columns camera dims, odd columns light dims
    if col % 2 == 0:
        return col // 2
    return LIGHT_DIM0 + col // 2


@pjit
def start_chains(scene, cam, smp, prm, n, src_stream, src_index, src_pixel, u, cur, fx, Lx, px, stats):
    """Start row ``c < n`` at the path of (``src_stream[c]``, ``src_index``): its state columns
    are that path's numbers, its f, L and pixel those of the path (re-traced, not re-drawn, so
    the start is exactly the sample it was picked from).

    ``src_pixel[c] < 0``: the source is a point of the whole film (a bootstrap path);
    ``>= 0``: a sample of that pixel (ERPT), whose film position is stored as a film-wide
    coordinate.
    """
    W = cam.width
    H = cam.height
    for c in prange(n):
        s = src_stream[c]
        row = u[c]
        for col in range(row.shape[0]):
            row[col] = uniform01(smp.seed, s, src_index, _dim_of_column(col))
        p = src_pixel[c]
        if p < 0:
            res = pss_path(scene, cam, smp, prm, s, src_index, 0.0, 0.0, float(W), float(H))
        else:
            y = p // W
            x = p - y * W
            res = pss_path(scene, cam, smp, prm, s, src_index, float(x), float(y), 1.0, 1.0)
            # the same film position as a film-wide coordinate, below 1
            row[pss_column(0)] = min((x + row[pss_column(0)]) / W, 1.0 - 2.0 ** -53)
            row[pss_column(1)] = min((y + row[pss_column(1)]) / H, 1.0 - 2.0 ** -53)
        cur[c] = c
        fx[c] = res[3]
        Lx[c, 0] = res[0]
        Lx[c, 1] = res[1]
        Lx[c, 2] = res[2]
        px[c] = res[4]
        stats[c, ST_RAYS] += res[5]
        stats[c, ST_BAD] += res[6]


@njit(inline="always")
def _push(rec_pix, rec_rgb, k, pixel, w, r, g, b):
    rec_pix[k] = pixel
    rec_rgb[k, 0] = w * r
    rec_rgb[k, 1] = w * g
    rec_rgb[k, 2] = w * b
    return k + 1


@njit(_nrt=False)
def chain_steps(scene, cam, smp, prm, c, n_rows, t0, t1, u, cur, fx, Lx, px, stats, rec_pix, rec_rgb, base,
                scale, mode, p_choice, expected):
    """Steps ``t0 .. t1-1`` of chain ``c`` (rows ``c`` and ``c + n_rows`` of ``u`` hold its
    state and its proposal): MUTATE, ACCEPTPROB, RANDOM() < a, RECORDSAMPLE.

    Each step records splats (pixel, weight·L/f·``scale``) from ``base`` on and returns how
    many: with ``expected`` the proposal with weight a and the current state with 1 − a
    [Veach 1997 §11.5] (at most 2 per step), else the state after the decision (1 per step,
    ERPT's equal deposition). ``mode`` is ``MUT_KELEMEN`` (large step with probability
    ``p_choice``) or ``MUT_ERPT`` (lens perturbation with probability ``p_choice``).
    """
    s_mut = np.uint64(smp.seed)
    s_coin = s_mut ^ TAG_COIN
    W = float(cam.width)
    H = float(cam.height)
    k = base
    for t in range(t0, t1):
        cr = cur[c]
        pr = cr + n_rows if cr < n_rows else cr - n_rows
        # pt-mis reads camera dimensions only, the even columns (pss_column): the odd ones are
        # never read, so they are not mutated (half the cost of an eager mutation)
        xcur = u[cr][::2]
        xprop = u[pr][::2]
        # ---- MUTATE: the proposal ȳ into the other row ----
        kind = 1
        if uniform01(s_coin, c, t, 0) < p_choice:
            kind = 0
        if mode == MUT_KELEMEN:
            if kind == 0:
                large_step(xprop, s_mut, c, t)
            else:
                small_step(xcur, xprop, s_mut, c, t, prm.s1, prm.s2)
        else:
            nc = min(LENS_DIMS, xcur.shape[0])
            if kind == 0:                    # lens: move the film position, keep the rest
                small_step(xcur[:nc], xprop[:nc], s_mut, c, t, prm.s1, prm.s2)
                for j in range(nc, xcur.shape[0]):
                    xprop[j] = xcur[j]
                kind = 1
            else:                            # caustic-like: keep the film position, move the rest
                for j in range(nc):
                    xprop[j] = xcur[j]
                small_step(xcur[nc:], xprop[nc:], s_mut, c, t, prm.s1, prm.s2)
                kind = 2
        res = pss_path(scene, cam, smp, prm, pr, t, 0.0, 0.0, W, H)
        fy = res[3]
        stats[c, ST_RAYS] += res[5]
        stats[c, ST_BAD] += res[6]
        # ---- ACCEPTPROB: symmetric mutations, a = min(1, f(ȳ)/f(x̄)) ----
        a = acceptance(fx[c], fy, 1.0, 1.0)
        stats[c, 2 * kind] += 1.0
        stats[c, 2 * kind + 1] += a
        # ---- RECORDSAMPLE with expected values ----
        if expected:
            if a > 0.0:
                k = _push(rec_pix, rec_rgb, k, res[4], scale * a / fy, res[0], res[1], res[2])
            if a < 1.0 and fx[c] > 0.0:
                k = _push(rec_pix, rec_rgb, k, px[c], scale * (1.0 - a) / fx[c], Lx[c, 0], Lx[c, 1], Lx[c, 2])
        # ---- accept or keep ----
        if uniform01(s_coin, c, t, 1) < a:
            cur[c] = pr
            fx[c] = fy
            Lx[c, 0] = res[0]
            Lx[c, 1] = res[1]
            Lx[c, 2] = res[2]
            px[c] = res[4]
        if not expected and fx[c] > 0.0:
            k = _push(rec_pix, rec_rgb, k, px[c], scale / fx[c], Lx[c, 0], Lx[c, 1], Lx[c, 2])
    return k - base


@pjit
def run_chains(scene, cam, smp, prm, n, t0, t1, u, cur, fx, Lx, px, stats, rec_pix, rec_rgb, cap, count, scale,
               mode, p_choice, expected):
    """Steps ``t0 .. t1-1`` of chains ``0 .. n-1`` in parallel; chain ``c`` records into
    ``c·cap ..`` and stores its record count in ``count[c]``."""
    n_rows = np.int64(u.shape[0] // 2)
    for c in prange(n):
        ci = np.int64(c)          # a signed index: mixed with a uint64 prange index, ints become floats
        count[ci] = chain_steps(scene, cam, smp, prm, ci, n_rows, t0, t1, u, cur, fx, Lx, px, stats,
                                rec_pix, rec_rgb, ci * cap, scale, mode, p_choice, expected)


def resample(fb, n, seed):
    """Indices of ``n`` bootstrap paths drawn with probability ∝ ``fb`` (the start-up bias
    removed by resampling, Veach 1997 §11.3.3), from ``uniform01(seed ^ TAG_COIN, c, 0, 2)``."""
    from raylab.core.rng import uniform_array
    cdf = np.cumsum(fb)
    xi = uniform_array(int(np.uint64(seed) ^ TAG_COIN) >> 1, n, 1, stream=1 << 20)[:, 0]
    idx = np.searchsorted(cdf, xi * cdf[-1], side="right")
    return np.minimum(idx, fb.shape[0] - 1).astype(np.int64)
