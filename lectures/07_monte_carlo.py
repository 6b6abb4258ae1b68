"""Lecture §7, "Метод Монте-Карло": error against the number of samples.

The slide's estimator: u uniform on [a, b], then ∫_a^b f(x) dx = (b − a)·E f(u) ≈ (b − a)/N·Σ f(u_i).
It is unbiased and its error falls as N^−1/2 whatever the dimension. The slide lists three
things one can change, and this script measures each on the same integrals:

* importance sampling: draw x from a pdf p shaped like f and average f/p — same N^−1/2
  slope, a smaller constant (zero when p ∝ f);
* a biased estimator (here: clamping the samples f/p at a threshold, a common
  "firefly" cure) — its error stops falling at the bias;
* deterministic (quasi-random) points behind the same interface (``raylab.sampling``):
  stratified, Halton and Owen-scrambled Sobol' — steeper slopes on smooth integrands.

Two integrals: the 1D ∫_0^π sin x dx = 2 and the illumination integral of §7 over the
hemisphere, E = ∫ L(ω) cos θ dω with a smooth sky L(ω) = 1 + 2z² + x, E = 2π, sampled
uniformly (the lecture's Algorithm 2), cosine-weighted (Algorithm 3) and with QMC points
mapped by the same cosine warp. RMSE over independent randomisations (streams), log-log,
with the −1/2 slope drawn.

Run: ``python lectures/07_monte_carlo.py [--fast] [--out DIR] [--seed S]``.
Writes ``07_error_vs_n.png`` and ``07_point_sets.png``; prints the measured slopes.
"""
import math
import pathlib
import time

import numpy as np

from raylab.lecture import lecture_args

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main(argv=None):
    args, out, plt = lecture_args(
        "Lecture §7: Monte Carlo error vs N (uniform, importance, biased, QMC)",
        argv,
        default_out=ROOT / "figures",
        fast_help="fewer N and streams (seconds)",
    )

    from raylab.estimators import integrate_importance, integrate_uniform, rmse_vs_n
    from raylab.sampling import make_sampler, sample_points, warp_pdf, warp_sample
    from raylab.testing.stats import loglog_slope

    ns = 2 ** np.arange(2, 11 if args.fast else 15)
    streams = 16 if args.fast else 64
    seed = args.seed
    t0 = time.perf_counter()

    # ---- 1D: ∫_0^π sin x dx = 2
    def tent_sample(u):          # pdf 4x/π² on [0, π/2], mirrored: a rough importance pdf
        return np.where(u < 0.5, 0.5 * math.pi * np.sqrt(2 * u), math.pi - 0.5 * math.pi * np.sqrt(2 * (1 - u)))

    def tent_pdf(x):
        return 4.0 / math.pi ** 2 * np.minimum(x, math.pi - x)

    curves_1d = {
        "uniform  (b−a)/N·Σf(u)": lambda n, s: integrate_uniform(np.sin, 0.0, math.pi, n, seed=seed, stream0=s).value,
        "importance, tent pdf": lambda n, s: integrate_importance(np.sin, tent_sample, tent_pdf, n, seed=seed,
                                                                  stream0=s).value,
        "uniform, Sobol' points": lambda n, s: integrate_uniform(np.sin, 0.0, math.pi, n, sampler="sobol",
                                                                 seed=seed, stream0=s).value,
    }
    exact_1d = 2.0
    r = integrate_importance(np.sin, lambda u: np.arccos(1 - 2 * u), lambda x: 0.5 * np.sin(x), 64)
    print(f"§7 1D: importance sampling with p = sin(x)/2 (∝ f): {r.value:.15f} ± {r.stderr:.1e} (zero variance)")

    # ---- 2D: the illumination integral over the hemisphere, L(ω) = 1 + 2z² + x, E = 2π
    def sky(w):
        return 1.0 + 2.0 * w[:, 2] ** 2 + w[:, 0]

    def irr(w):
        return sky(w) * w[:, 2]

    def hemi(name, sampler="independent", clamp=None):
        def est(n, s):
            f = irr if clamp is None else (lambda w: np.minimum(irr(w) / warp_pdf(name, w), clamp) * warp_pdf(name, w))
            return integrate_importance(f, lambda u: warp_sample(name, u), lambda w: warp_pdf(name, w), n,
                                        sample_dim=2, sampler=sampler, seed=seed, stream0=s).value
        return est

    curves_2d = {
        "uniform hemisphere (Alg. 2)": hemi("uniform_hemisphere"),
        "cosine-weighted (Alg. 3)": hemi("cosine_hemisphere"),
        "uniform, clamped at 12 (biased)": hemi("uniform_hemisphere", clamp=12.0),
        "cosine + stratified": hemi("cosine_hemisphere", "stratified"),
        "cosine + Halton": hemi("cosine_hemisphere", "halton"),
        "cosine + Sobol'": hemi("cosine_hemisphere", "sobol"),
    }
    exact_2d = 2.0 * math.pi

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    slopes = {}
    for ax, key, curves, exact, title in ((axes[0], "1D", curves_1d, exact_1d, r"$\int_0^\pi \sin x\,dx = 2$"),
                                          (axes[1], "2D", curves_2d, exact_2d,
                                           "E = ∫ L(ω) cos θ dω = 2π, L = 1 + 2z² + x")):
        ref = None
        for label, est in curves.items():
            err = rmse_vs_n(est, exact, ns, streams)
            ref = err[0] if ref is None else ref          # anchor the N^-1/2 line at plain MC
            fit = ns >= 16
            slopes[(key, label)] = loglog_slope(ns[fit], err[fit])
            ax.loglog(ns, err, "o-", ms=3, label=f"{label}: slope {slopes[(key, label)]:+.2f}")
        ax.loglog(ns, ref * (ns / ns[0]) ** -0.5, "k--", lw=1, label="N^−1/2")
        ax.set_xlabel("N (samples per estimate)")
        ax.set_ylabel(f"RMSE over {streams} streams")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Lecture §7: Monte Carlo error vs N — importance sampling lowers the constant, "
                 "QMC the slope, a biased estimator stops improving")
    fig.tight_layout()
    fig.savefig(out / "07_error_vs_n.png", dpi=80)
    plt.close(fig)

    # ---- the point sets themselves
    fig, axes = plt.subplots(1, 4, figsize=(12, 3.2))
    for ax, name in zip(axes, ("independent", "stratified", "halton", "sobol")):
        p = sample_points(make_sampler(name, seed, spp=256), 256, 2, stream=0)
        ax.plot(p[:, 0], p[:, 1], ".", ms=3)
        ax.set_xticks(np.linspace(0, 1, 17), minor=True)
        ax.set_yticks(np.linspace(0, 1, 17), minor=True)
        ax.grid(True, which="minor", alpha=0.25)
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)
        ax.set_aspect("equal")
        ax.set_title(f"{name}, 256 points")
    fig.tight_layout()
    fig.savefig(out / "07_point_sets.png", dpi=80)
    plt.close(fig)

    print("measured RMSE slopes (fit over N >= 16):")
    for (which, label), s in slopes.items():
        print(f"  {which} {label:34s} {s:+.3f}")
    print(f"wrote {out / '07_error_vs_n.png'} and {out / '07_point_sets.png'} in {time.perf_counter() - t0:.1f} s")
    return slopes


if __name__ == "__main__":
    main()
