"""Lecture §9, "Что вычислять и когда остановиться?": accumulate, estimate the error, stop.

The slide: keep the sum of the colours and the sum of their squares; from them
D = (Σ X² − (Σ X)²/n)/(n − 1) and σ = sqrt(D/n); the running mean obeys
C_n = n/(n+1)·C_{n−1} + P_n/(n+1). Stop a pixel when σ/C < tol (or at a sample cap).

The "pixel" here is the irradiance integral of lecture 07, E = ∫ L(ω) cos θ dω = 2π for the
sky L = 1 + 2z² + x, estimated with uniform hemisphere directions (Algorithm 2), so it is
noisy enough to watch. The script shows:

1. one run: C_n by the recurrence with its ±σ band closing in on 2π, and where the rule
   σ/C < tol stops it (``raylab.estimators.estimate_until``);
2. pixels of different noise (skies of different contrast, uniform vs cosine sampling) stop
   at different n for the same tol, and n grows as 1/tol² -- the cost of a digit;
3. over many independent stopped runs, (C − E)/σ is close to N(0, 1): σ from the sums is an
   honest error bar (stopping on σ itself adds only a slight bias).

Run: ``python lectures/09_stopping.py [--fast] [--out DIR] [--seed S]``.
Writes ``09_running_mean.png`` and ``09_stopping.png``.
"""
# %% [markdown]
# # Lecture §9: what to accumulate and when to stop
# Run as a script, or open as a notebook (jupytext percent format).

# %%
import math
import pathlib
import time

import numpy as np

from raylab.lecture import lecture_args

ROOT = pathlib.Path(__file__).resolve().parents[1]


# %%
def main(argv=None):
    args, out, plt = lecture_args(
        "Lecture §9: running mean, sigma and the stopping rule",
        argv,
        default_out=ROOT / "figures",
        fast_help="fewer runs (seconds)",
    )

    from scipy import stats

    from raylab.estimators import (estimate_until, running_stats, stderr_from_sums, variance_from_sums)
    from raylab.sampling import make_sampler, sample_points, warp_pdf, warp_sample

    t0 = time.perf_counter()
    smp = make_sampler("independent", args.seed)
    exact = 2.0 * math.pi

    def pixel(contrast=1.0, warp="uniform_hemisphere", stream=0):
        """batch_fn(start, count) -> samples L cos θ / p of one 'pixel' (indices start ...)."""
        def batch(start, count):
            w = warp_sample(warp, sample_points(smp, count, 2, stream=stream, start=start))
            sky = 1.0 + contrast * (2.0 * w[:, 2] ** 2 + w[:, 0])      # E = π(1 + contrast)
            return sky * w[:, 2] / warp_pdf(warp, w)
        return batch

    # ---- 1. one run, the lecture's accumulators
    n_show = 12000 if args.fast else 40000
    x = pixel()(0, n_show)
    mean, sigma = running_stats(x)                       # C_n by the recurrence, σ_n from the sums
    s1, s2 = float(x.sum()), float(np.dot(x, x))
    print(f"§9 one pixel, n = {n_show}: C = {mean[-1]:.4f} (exact 2π = {exact:.4f}), "
          f"D = {variance_from_sums(s1, s2, n_show):.4f} (np.var: {x.var(ddof=1):.4f}), "
          f"σ = {stderr_from_sums(s1, s2, n_show):.4f}")
    assert abs(variance_from_sums(s1, s2, n_show) - x.var(ddof=1)) < 1e-9 * x.var()
    tol = 0.01
    stop = estimate_until(pixel(), rel_tol=tol, n_max=n_show, batch=16, n_min=32)
    print(f"  stopping rule σ/C < {tol}: stopped at n = {stop.n} ({stop.reason}), "
          f"C = {stop.mean:.4f} ± {stop.sigma:.4f}")

    fig, ax = plt.subplots(1, 2, figsize=(12, 4.2))
    n = np.arange(1, n_show + 1)
    ax[0].semilogx(n, mean, lw=1, label="running mean $C_n$")
    ax[0].fill_between(n[1:], (mean - sigma)[1:], (mean + sigma)[1:], alpha=0.3, label="±σ, σ = sqrt(D/n)")
    ax[0].axhline(exact, color="k", ls="--", lw=1, label="exact 2π")
    ax[0].axvline(stop.n, color="r", lw=1, label=f"σ/C < {tol}: stop at n = {stop.n}")
    ax[0].set_ylim(exact * 0.7, exact * 1.3)
    ax[0].set_xlabel("n")
    ax[0].set_title("$C_n = \\frac{n}{n+1}C_{n-1} + \\frac{1}{n+1}P_n$ and its error bar")
    ax[0].legend(fontsize=8)
    ax[1].loglog(n[1:], (sigma / np.abs(mean))[1:], lw=1, label="σ/C (from sums)")
    ax[1].loglog(n[1:], np.abs(mean - exact)[1:] / exact, lw=0.8, alpha=0.7, label="|C − E|/E (true)")
    ax[1].loglog(n[1:], (sigma[100] / mean[100]) * np.sqrt(101 / n[1:]), "k--", lw=1, label="∝ n^−1/2")
    ax[1].axhline(tol, color="r", lw=1, label=f"tol = {tol}")
    ax[1].set_xlabel("n")
    ax[1].set_title("relative error estimate vs the true error")
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "09_running_mean.png", dpi=80)
    plt.close(fig)

    # ---- 2. different pixels, different stopping points; n ∝ 1/tol²
    pixels = {"low contrast sky, uniform": (0.3, "uniform_hemisphere"),
              "sky, uniform (Alg. 2)": (1.0, "uniform_hemisphere"),
              "sky, cosine (Alg. 3)": (1.0, "cosine_hemisphere")}
    tols = [0.04, 0.02, 0.01, 0.005] if args.fast else [0.04, 0.02, 0.01, 0.005, 0.0025]
    n_stop = {}
    for k, (label, (c, warp)) in enumerate(pixels.items()):
        n_stop[label] = [estimate_until(pixel(c, warp, stream=10 + k), rel_tol=t, n_max=10 ** 7, batch=16,
                                        n_min=32).n for t in tols]
        print(f"  {label:28s} stops at n = {n_stop[label]} for tol = {tols}")
    from raylab.testing.stats import loglog_slope
    for label, ns_ in n_stop.items():
        slope = loglog_slope(np.array(tols), np.array(ns_, float))
        assert -2.6 < slope < -1.4, f"{label}: n should grow as tol^-2, slope {slope:.2f}"
    assert all(a < b for a, b in zip(n_stop["sky, cosine (Alg. 3)"], n_stop["sky, uniform (Alg. 2)"])), \
        "cosine sampling should stop earlier than uniform sampling"

    # ---- 3. calibration over many stopped runs
    runs = 60 if args.fast else 400
    z = []
    for r in range(runs):
        res = estimate_until(pixel(stream=1000 + r), rel_tol=0.02, n_max=10 ** 6, batch=16, n_min=32)
        z.append((res.mean - exact) / res.sigma)
    z = np.array(z)
    inside = float(np.mean(np.abs(z) < 1.96))
    print(f"  {runs} stopped runs (tol 0.02): mean z = {z.mean():+.3f}, sd z = {z.std(ddof=1):.3f}, "
          f"|z| < 1.96 in {100 * inside:.1f} % (95 % for an exact normal error bar)")
    assert 0.8 < inside <= 1.0 and abs(z.mean()) < 0.6 and 0.7 < z.std(ddof=1) < 1.3, "σ should be an honest error bar"

    fig, ax = plt.subplots(1, 2, figsize=(12, 4.2))
    for label, ns_ in n_stop.items():
        ax[0].loglog(tols, ns_, "o-", label=label)
    ax[0].loglog(tols, n_stop["sky, uniform (Alg. 2)"][0] * (np.array(tols) / tols[0]) ** -2, "k--", lw=1,
                 label="∝ tol^−2")
    ax[0].invert_xaxis()
    ax[0].minorticks_off()
    ax[0].set_xticks(tols)
    ax[0].set_xticklabels([f"{t:g}" for t in tols])
    ax[0].set_xlabel("tolerance σ/C")
    ax[0].set_ylabel("samples until the rule stops")
    ax[0].set_title("noisier pixels need more samples; each halving of tol costs 4×", fontsize=10)
    ax[0].legend(fontsize=8)
    ax[1].hist(z, bins=25, density=True, alpha=0.6, label=f"{runs} stopped runs")
    g = np.linspace(-4, 4, 200)
    ax[1].plot(g, stats.norm.pdf(g), "k", lw=1, label="N(0, 1)")
    ax[1].set_xlabel("(C − E)/σ at the stop")
    ax[1].set_title(f"σ is an honest error bar: {100 * inside:.0f} % within ±1.96σ")
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "09_stopping.png", dpi=80)
    plt.close(fig)
    print(f"wrote {out / '09_running_mean.png'} and {out / '09_stopping.png'} in {time.perf_counter() - t0:.1f} s")
    return {"n_stop": n_stop, "z": z}


# %%
if __name__ == "__main__":
    main()
