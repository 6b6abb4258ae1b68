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

On the slide: I = ∫∫ L·R·cos dφ dθ estimated by Σ L·R·cos / N lacks both the size of the
domain (the (b − a) of the 1-D formula, here 2π·π/2) and the Jacobian sin θ (dω = sin θ dθ dφ).
``raylab.literal.montecarlo.hemisphere_estimate`` computes it as printed, with the volume only,
and corrected, on the same integral E = 2π (``07_slide_estimator.png``; asserted).

Run: ``python lectures/07_monte_carlo.py [--fast] [--out DIR] [--seed S]``.
Writes ``07_error_vs_n.png``, ``07_point_sets.png`` and ``07_slide_estimator.png``; prints the
measured slopes and asserts them (uniform ≈ −1/2, Sobol' steeper).
"""
# %% [markdown]
# # Lecture §7: the Monte Carlo method
# Run as a script, or open as a notebook (jupytext percent format).

# %%
import math
import pathlib
import time

import numpy as np

from raylab.lecture import lecture_args

ROOT = pathlib.Path(__file__).resolve().parents[1]


# %% [markdown]
# ## The slide's estimator over (φ, θ), as printed and corrected

# %%
def slide_estimator(plt, out, n, seed):
    """Σ L cos / N over uniform (φ, θ), with the volume, and with the volume and sin θ."""
    from raylab.literal.montecarlo import VARIANTS, hemisphere_estimate
    from raylab.literal.timing import on_the_slide

    def integrand(theta, phi):                       # L(ω) cos θ with L = 1 + 2z² + x, E = 2π
        z, x = np.cos(theta), np.sin(theta) * np.cos(phi)
        return (1.0 + 2.0 * z * z + x) * z

    rng = np.random.default_rng(seed)
    est = {v: hemisphere_estimate(integrand, n, rng, v) for v in VARIANTS}
    exact = 2.0 * math.pi
    on_the_slide("I = ∫∫ L R cos dφ dθ ≈ Σ L R cos / N", [
        f"as printed: {est['slide'][0]:.4f}; with the volume 2π·π/2: {est['volume'][0]:.4f}; "
        f"with the volume and sin θ: {est['correct'][0]:.4f} ± {est['correct'][1]:.4f}",
        f"exact E = 2π = {exact:.4f}. dω = sin θ dθ dφ: the slide's double integral needs sin θ, and the",
        "mean needs the domain's size (the (b - a) of ∫ f = (b - a) E f(u)), as the 1-D slide says."])
    assert abs(est["correct"][0] - exact) < 5 * est["correct"][1]
    assert abs(est["slide"][0] - exact) > 10 * est["slide"][1] and abs(est["volume"][0] - exact) > 10 * est["volume"][1]
    fig, ax = plt.subplots(figsize=(6, 3.4))
    labels = ["as printed:\nΣ f / N", "× (2π·π/2):\nno sin θ", "× (2π·π/2), · sin θ:\ncorrect"]
    ax.bar(labels, [est[v][0] for v in VARIANTS], yerr=[3 * est[v][1] for v in VARIANTS],
           color=["tab:red", "tab:orange", "tab:green"], capsize=4)
    ax.axhline(exact, color="k", ls="--", lw=1, label="exact E = 2π")
    ax.set_ylabel(f"estimate of ∫ L cos θ dω (N = {n}, ±3σ)")
    ax.set_title("The slide's estimator over (φ, θ) uniform", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "07_slide_estimator.png", dpi=90)
    plt.close(fig)


# %%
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
    assert -0.7 < slopes[("1D", "uniform  (b−a)/N·Σf(u)")] < -0.3, "plain MC should fall as N^-1/2"
    assert -0.7 < slopes[("2D", "cosine-weighted (Alg. 3)")] < -0.3
    assert slopes[("1D", "uniform, Sobol' points")] < -0.8 and slopes[("2D", "cosine + Sobol'")] < -0.7, \
        "QMC should fall faster than N^-1/2 on smooth integrands"
    assert slopes[("2D", "uniform, clamped at 12 (biased)")] > slopes[("2D", "uniform hemisphere (Alg. 2)")], \
        "the biased estimator's error should stop falling"
    slide_estimator(plt, out, 20_000 if args.fast else 200_000, args.seed)
    print(f"wrote {out / '07_error_vs_n.png'}, {out / '07_point_sets.png'} and {out / '07_slide_estimator.png'} in {time.perf_counter() - t0:.1f} s")
    return slopes


# %%
if __name__ == "__main__":
    main()
