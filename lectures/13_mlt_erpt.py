"""Lecture §13, "MLT, ERPT" (Metropolis light transport, energy redistribution path tracing).

The slides' claims, each measured:

1. **The Metropolis–Hastings loop**, line by line, on a 1-D target first: x̄ ← INITIALPATH(),
   then N times ȳ ← MUTATE(x̄), a ← ACCEPTPROB(ȳ|x̄) = min{1, f(ȳ)T(x̄|ȳ)/(f(x̄)T(ȳ|x̄))},
   x̄ ← ȳ if RANDOM() < a, RECORDSAMPLE(x̄) (``raylab.estimators.metropolis``). One chain's
   trace, and its histogram after 100, 1 000 and 100 000 steps (20 000 with --fast) converging to f/∫f; an
   asymmetric proposal with T in the acceptance and without it (then the chain samples f·T, not
   f); Veach's expected values (record ȳ with weight a and x̄ with 1 − a) against recording x̄
   only, as the variance of the same chains' estimates.
2. **The four images BDPT / MLT / ERPT / MLT at equal time** on a room lit only through a slit
   in its wall (the built-in ``gap``, after Veach's door ajar): ``bdpt``, ``pssmlt`` (Kelemen's
   large step 0.3 and small steps, chains over ``pt-mis``), ``erpt`` and ``pssmlt-bdpt`` (the
   chains over BDPT, with a lens perturbation that moves the film position and keeps the light
   sub-path), with ``pt-mis`` beside them. The slide's renders took ~20 minutes on a
   CPU; here every method gets ``--time`` seconds (60 by default at 256×256; ``--fast``: 1.5 s at
   64×64, which says so on the figure). The relMSE against the cached long-BDPT reference
   (``benchmarks/make_gap_reference.py``) when it exists, else against the mean of all renders.
   **Where MLT's correlated noise shows**: the correlation of the noise of neighbouring pixels,
   measured from two independent renders of each method (their difference is pure noise):
   about 0 for the path tracer, clearly positive for the Metropolis methods, whose chains
   splat nearby pixels one after another — the blotches of a short MLT render.

Asserted (every mode): the chain's histogram gets closer to f/∫f at N = 100, 1 000, 20 000
(TV < 0.1 at the end); with T in the acceptance the asymmetric proposal samples f, without it f·T;
both ways of recording estimate the exact E_f[1(0.6 ≤ x < 0.9)] (|z| < 5) and expected values
have the lower variance; the noise of BDPT and PT is uncorrelated between neighbouring pixels
(|corr| < 0.1), that of the three Metropolis renders positively (> 0.07 with ``--fast``, > 0.03 at
256²). The equal-time relMSE of
claim 2 is printed only: a few seconds are not the slide's 20 minutes, and the ranking depends on
the machine's load.

Run: ``python lectures/13_mlt_erpt.py [--fast] [--out DIR] [--seed S] [--time SECONDS]``
(about 11 minutes by default, ten renders of 60 s, once the Numba cache is warm; ``--fast`` about
30 s). Writes ``13_chain.png`` and ``13_equal_time.png``.
"""
import math
import pathlib

import numpy as np

from raylab.lecture import lecture_args

ROOT = pathlib.Path(__file__).resolve().parents[1]

BUMPS = ((0.2, 0.05, 1.0), (0.75, 0.08, 0.6))      # a two-mode target on [0, 1) with a floor
FLOOR = 0.2


def target(x):
    out = np.full(np.shape(x), FLOOR)
    for m, s, h in BUMPS:
        out = out + h * np.exp(-0.5 * ((x - m) / s) ** 2)
    return out


def random_walk(x, rng):
    """MUTATE: a fresh uniform point with probability 0.3, else a wrapped Gaussian step; symmetric."""
    big = rng.random(x.shape[0]) < 0.3
    y = np.where(big, rng.random(x.shape[0]), np.mod(x + 0.05 * rng.standard_normal(x.shape[0]), 1.0))
    return y, np.ones_like(x), np.ones_like(x)


def independence(x, rng, with_t=True):
    """MUTATE: ȳ ~ q(y) = 0.5 + y whatever x̄ is; T(ȳ|x̄) = q(ȳ) (asymmetric)."""
    y = np.minimum(-0.5 + np.sqrt(0.25 + 2.0 * rng.random(x.shape[0])), np.nextafter(1.0, 0.0))
    if with_t:
        return y, 0.5 + y, 0.5 + x
    return y, np.ones_like(x), np.ones_like(x)


def one_chain(n, seed):
    """The slide's loop for one chain, every state recorded."""
    from raylab.estimators.metropolis import metropolis_hastings
    states = np.empty(n)

    def record(step, x, w):
        states[step] = x[0]
    r = metropolis_hastings(target, random_walk, np.array([0.95]), n, seed=seed, record=record)
    return states, r.accept_rate


def neighbour_correlation(d):
    """Correlation of horizontally adjacent pixels of a noise image d (H, W, 3), channel-averaged luminance."""
    y = d.mean(-1)
    a, b = y[:, :-1].ravel(), y[:, 1:].ravel()
    a, b = a - a.mean(), b - b.mean()
    return float(np.sum(a * b) / math.sqrt(np.sum(a * a) * np.sum(b * b)))


def main(argv=None):
    args, out, plt = lecture_args("Lecture §13: Metropolis light transport and ERPT", argv,
                                  default_out=ROOT / "figures",
                                  extra=(("--time", dict(type=float, default=None,
                                                         help="seconds per method in claim 2 (default 60; --fast 1.5)")),))
    from raylab.bench.metrics import relmse
    from raylab.estimators.metropolis import metropolis_hastings
    from raylab.render import render

    fast = args.fast
    z = FLOOR + sum(h * s * math.sqrt(2 * math.pi) for m, s, h in BUMPS)      # ∫f (the bumps lie inside [0, 1))
    xs = np.linspace(0.0, 1.0, 400)

    # ---- 1. the loop on a 1-D target ----
    print("§13 claim 1: the Metropolis-Hastings loop on f(x) = 0.2 + two Gaussian bumps on [0, 1)")
    for line in ("x ← INITIALPATH()", "for i ← 1 to N:", "    y ← MUTATE(x)", "    a ← ACCEPTPROB(y|x)",
                 "    if RANDOM() < a then x ← y", "    RECORDSAMPLE(image, x)"):
        print("    " + line)
    n_max = 20_000 if fast else 100_000
    states, rate = one_chain(n_max, args.seed)
    print(f"  one chain from x0 = 0.95: acceptance rate {rate:.3f}")
    bins = np.linspace(0.0, 1.0, 41)
    fig, axes = plt.subplots(2, 3, figsize=(14, 7))
    axes[0, 0].plot(states[:2000], lw=0.6)
    axes[0, 0].set_title("one chain, its first 2000 states")
    axes[0, 0].set_xlabel("step")
    marks = [100, 1000, n_max]
    tvs = []
    for ax, n in zip((axes[0, 1], axes[0, 2], axes[1, 0]), marks):
        h, _ = np.histogram(states[:n], bins=bins, density=True)
        ax.bar(bins[:-1], h, width=np.diff(bins), align="edge", alpha=0.5, label=f"first {n} states")
        ax.plot(xs, target(xs) / z, "k", label="f / ∫f")
        tv = 0.5 * np.sum(np.abs(h - target(0.5 * (bins[1:] + bins[:-1])) / z) * np.diff(bins))
        ax.set_title(f"N = {n}: histogram vs f (TV distance {tv:.3f})")
        ax.legend(fontsize=8)
        print(f"  N = {n:6d}: total-variation distance of the histogram to f/∫f: {tv:.3f}")
        tvs.append(tv)
    # seeds 1-6 (--fast): 0.34-0.40, 0.11-0.13, 0.024-0.031 (each at least 2.6x below the one before)
    assert tvs[0] > tvs[1] > tvs[2] and tvs[2] < 0.1, f"the chain's histogram should converge to f/∫f (TV {tvs})"
    # T matters for an asymmetric proposal: many chains, one state each (independent samples)
    n_chains = 50_000 if fast else 200_000
    x0 = np.random.default_rng(args.seed).random(n_chains)
    errs = {}
    for ax, with_t in ((axes[1, 1], True), (axes[1, 2], False)):
        r = metropolis_hastings(target, lambda x, rng: independence(x, rng, with_t), x0, 100, seed=args.seed + 1)
        h, _ = np.histogram(r.x, bins=bins, density=True)
        ax.bar(bins[:-1], h, width=np.diff(bins), align="edge", alpha=0.5, label="chain states")
        ax.plot(xs, target(xs) / z, "k", label="f / ∫f")
        fq = target(xs) * (0.5 + xs)
        ax.plot(xs, fq / (np.sum(fq) * (xs[1] - xs[0])), "r--", label="f·T normalised")
        ax.set_title(f"independence proposal T(y|x) = 0.5 + y, {'with' if with_t else 'WITHOUT'} T in a")
        ax.legend(fontsize=8)
        err = np.abs(h - target(0.5 * (bins[1:] + bins[:-1])) / z).max()
        c = 0.5 * (bins[1:] + bins[:-1])
        fqc = target(c) * (0.5 + c)
        err_fq = np.abs(h - fqc / (np.sum(fqc) * (bins[1] - bins[0]))).max()
        errs[with_t] = (err, err_fq)
        print(f"  asymmetric proposal, {'with   ' if with_t else 'without'} T in the acceptance: "
              f"largest histogram error {err:.3f} (of a density ~1); against f·T normalised {err_fq:.3f}")
    # seeds 1-6 (--fast): with T 0.058-0.091 off f (the histogram's noise); without T 0.71-0.83 off f and
    # 0.06-0.08 off f·T (seeds 1-3)
    assert errs[True][0] < 0.25, f"with T in the acceptance the chain should sample f (error {errs[True][0]:.3f})"
    assert errs[False][0] > 0.4 and errs[False][1] < 0.25, \
        f"without T the chain should sample f·T, not f (errors {errs[False]})"
    fig.tight_layout()
    fig.savefig(out / "13_chain.png", dpi=90)
    plt.close(fig)
    # expected values (Veach §11.5): the same chains recorded both ways
    lo, hi, n_ev, burn, steps = 0.6, 0.9, 2000 if fast else 4000, 100, 200
    ests = {}
    for ev in (False, True):
        acc = np.zeros(n_ev)

        def record(step, x, w):
            if step >= burn:
                acc[:] += w * ((x >= lo) & (x < hi))
        metropolis_hastings(target, independence, np.full(n_ev, 0.05), burn + steps, seed=args.seed + 2,
                            record=record, expected_values=ev)
        ests[ev] = acc / steps
    print(f"  E_f[1(0.6 ≤ x < 0.9)] from {n_ev} chains: current state {ests[False].mean():.4f} ± "
          f"{ests[False].std(ddof=1) / math.sqrt(n_ev):.4f}, expected values {ests[True].mean():.4f} ± "
          f"{ests[True].std(ddof=1) / math.sqrt(n_ev):.4f}; variance ratio EV / current "
          f"{ests[True].var(ddof=1) / ests[False].var(ddof=1):.2f}")
    Phi = lambda u: 0.5 * (1.0 + math.erf(u / math.sqrt(2.0)))      # noqa: E731
    exact = (FLOOR * (hi - lo) + sum(h * s * math.sqrt(2 * math.pi) * (Phi((hi - m) / s) - Phi((lo - m) / s))
                                     for m, s, h in BUMPS)) / z
    zs = [(ests[ev].mean() - exact) / (ests[ev].std(ddof=1) / math.sqrt(n_ev)) for ev in (False, True)]
    print(f"  exact value {exact:.4f}: z = {zs[0]:+.2f} (current state), {zs[1]:+.2f} (expected values)")
    # seeds 1-6 (--fast): |z| at most 2.2; the variance ratio 0.74-0.77 (the same chains, so it hardly varies)
    assert max(abs(v) for v in zs) < 5, f"both ways of recording should estimate E_f (z = {zs})"
    assert ests[True].var(ddof=1) < 0.9 * ests[False].var(ddof=1), "expected values should lower the variance"

    # ---- 2. equal time on the gap scene ----
    size = 64 if fast else 256
    budget = args.time if args.time is not None else (1.5 if fast else 60.0)
    methods = (("bdpt", {}, "BDPT"), ("pssmlt", {}, "MLT (PSSMLT over pt-mis)"),
               ("erpt", {}, "ERPT"), ("pssmlt-bdpt", {}, "MLT over BDPT (pssmlt-bdpt)"),
               ("pt-mis", {}, "path tracing (pt-mis)"))
    print(f"§13 claim 2: equal time on the gap scene {size}x{size}, {budget:g} s per method "
          f"(the slide's ~20 min{'; --fast scales it down' if fast else ''})")
    ref = None
    try:
        from raylab.bench.references import make_reference
        from raylab.bench.suite import SUITES
        from raylab.scene import load
        fr = load("gap")
        s = SUITES["mlt"]
        r = make_reference("gap", width=fr.settings["width"], height=fr.settings["height"],
                           integrator=s["ref_integrator"], time=s["ref_time"], cached_only=True)
        if r is not None:
            ref = r.at_resolution(size, size).image
    except (OSError, ValueError):
        ref = None
    runs = []
    for name, opts, label in methods:
        a = render("gap", integrator=name, time=budget, width=size, height=size, seed=args.seed, progress=False,
                   **opts)
        b = render("gap", integrator=name, time=budget, width=size, height=size, seed=args.seed + 100,
                   progress=False, **opts)
        runs.append((name, opts, label, a, b))
    truth = ref if ref is not None else np.mean([r[3].image for r in runs] + [r[4].image for r in runs], axis=0)
    what = "the long-BDPT reference" if ref is not None else "the mean of all renders (no cached reference)"
    print(f"  relMSE against {what}; noise correlation of neighbouring pixels from two independent renders:")
    rows = []
    for name, opts, label, a, b in runs:
        e = relmse(a.image, truth)
        corr = neighbour_correlation(a.image - b.image)
        acc = ", ".join(f"{k} {v:.3f}" for k, v in (a.extras or {}).items() if k.startswith("acceptance"))
        rows.append((label, e, corr, name))
        print(f"    {label:30s} relMSE {e:.4f}  neighbour correlation {corr:+.3f}  {acc}")
    e_pt = rows[-1][1]
    print("  relMSE of pt-mis / method (efficiency at equal time): "
          + ", ".join(f"{lab} {e_pt / e:.2f}" for lab, e, _, _ in rows[:-1]))
    # the equal-time relMSE ranking is printed only: at a few seconds it is not the slide's ~20 minutes
    # (BDPT beats pt-mis 1.8-2.8x, the Metropolis methods lose, seeds 1-6 --fast) and depends on the load.
    # The noise correlation does not: seeds 1-6 (--fast) gave -0.034..+0.032 for bdpt and pt-mis (noise
    # ~0.02 for 4000 pixel pairs) and +0.144..+0.358 for the three Metropolis renders
    # At 256² (full mode) the estimate's own noise is ~0.004 (65 000 pixel pairs), and pssmlt-bdpt's lens
    # perturbation carries a chain's splats farther: it measured +0.053 there (pssmlt +0.079, erpt +0.109),
    # so the full mode asks for 0.03.
    independent = [c for lab, e, c, name in rows if name in ("bdpt", "pt-mis")]
    metropolis = [c for lab, e, c, name in rows if name not in ("bdpt", "pt-mis")]
    assert max(abs(c) for c in independent) < 0.1, f"BDPT's and PT's pixel noise should be uncorrelated ({independent})"
    assert min(metropolis) > max(0.07 if fast else 0.03, max(independent)), \
        f"MLT's and ERPT's noise should be correlated between neighbouring pixels ({metropolis})"
    fig, axes = plt.subplots(1, len(runs) + 1, figsize=(3.2 * (len(runs) + 1), 3.7))
    from raylab.image import tonemap_srgb
    for ax, (name, opts, label, a, b), (_, e, corr, _) in zip(axes, runs, rows):
        ax.imshow(tonemap_srgb(a.image, 1.0))
        ax.set_title(f"{label}\nrelMSE {e:.3f}, noise corr. {corr:+.2f}", fontsize=8)
        ax.axis("off")
    axes[-1].imshow(tonemap_srgb(truth, 1.0))
    axes[-1].set_title("reference (long BDPT)" if ref is not None else "mean of all renders", fontsize=8)
    axes[-1].axis("off")
    fig.suptitle(f"Equal time, {budget:g} s each at {size}x{size}"
                 + (" (--fast: the slide's ~20 min scaled down)" if fast else " (the slide: ~20 min on a CPU)"),
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "13_equal_time.png", dpi=100)
    plt.close(fig)
    print(f"  wrote {out / '13_chain.png'} and {out / '13_equal_time.png'}")


if __name__ == "__main__":
    main()
