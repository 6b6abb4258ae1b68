"""Lecture §2, "Пересечение лучей и примитивов": ray–triangle tests, their precision and speed.

The lecture gives two tests:

* **Möller–Trumbore** (``raylab.geometry.triangle.intersect_triangle_mt``): solve
  o + t·d = (1 − u − v)·p0 + u·p1 + v·p2 by Cramer's rule,
  [t, u, v] = [dot(Q, E2), dot(P, T), dot(Q, D)] / dot(P, E1) with P = D × E2, Q = T × E1;
* the **"unit test"** (Baldwin & Weber 2016, ``intersect_triangle_bw``): a precomputed affine
  matrix per triangle maps it to the unit triangle, so the test is t = −o'z/d'z,
  u = o'x + t·d'x, v = o'y + t·d'y.

Beside them raylab has the **watertight** test of Woop, Benthin & Wald 2013
(``intersect_triangle_watertight``), and an **exact** rational reference
(``intersect_triangle_exact``: every float64 is a dyadic rational, so integer arithmetic gives
the true answer). This script measures, on random and adversarial rays (edges, vertices,
grazing rays, tiny and huge triangles, far-away origins and triangles):

1. how often MT and BW agree with each other;
2. the relative error of t against the exact answer, and how often the hit/miss decision
   differs from the exact one (only ever within ~1e-13 of an edge);
3. leaks: rays aimed exactly at an edge shared by two triangles that hit neither;
4. throughput: ray–triangle tests per second of the three tests in the same brute-force loop.

Both slide formulas are also written out in plain Python (``raylab.literal.triangle``): Möller–
Trumbore, and the unit test with the slide's matrix T_Δ⁻¹ = [A − C | B − C | N − C] (+ C),
N one unit off the plane along the normal. The script prints the matrix for one triangle,
checks the literal tests against the kernels and prints the speed ratio; ``02_unit_triangle.png``
draws a triangle and a ray before and after T_Δ (the hit at the aimed barycentrics is asserted).

Run: ``python lectures/02_triangle_intersection.py [--fast] [--out DIR] [--seed S]``.
Writes ``02_unit_triangle.png`` (the unit test's T_Δ drawn), ``02_precision.png`` (error
distributions per case), ``02_condition.png`` (error against the condition number κ =
|d||e1||e2|/|det[d e1 e2]|: every test stays below ~8·ε·κ, except Baldwin–Weber for triangles
far from the origin), ``02_shared_edge.png`` (rays aimed exactly at a shared edge: which
triangle each test reports, the leaks in red) and ``02_throughput.png``.
"""
# %% [markdown]
# # Lecture §2: ray–triangle intersection
# Run as a script, or open as a notebook (jupytext percent format).

# %%
import pathlib
import time

import numpy as np

from raylab.lecture import lecture_args

ROOT = pathlib.Path(__file__).resolve().parents[1]
LABEL = {"mt": "Möller–Trumbore", "bw": "Baldwin–Weber", "watertight": "watertight"}


# %% [markdown]
# ## The slide's formulas, literally, then the kernels

# %%
def literal_vs_fast(n, seed, repeat):
    """Literal Möller–Trumbore and unit test (plain Python) against the Numba kernels."""
    from raylab.geometry.triangle import intersect_pairs, ray_cases
    from raylab.literal.triangle import moller_trumbore, unit_test, unit_triangle_inverse, unit_triangle_matrix
    from raylab.literal.timing import speed_ratio

    A, B, C = np.array([1.0, 0.2, -3.0]), np.array([-0.5, 1.0, -2.5]), np.array([0.0, -0.8, -3.2])
    M, c = unit_triangle_inverse(A, B, C)
    print("  the slide's T_Δ⁻¹ = [A − C | B − C | N − C]·X + C for A, B, C =", A, B, C)
    for row in np.column_stack([M, c]):
        print("      [" + " ".join(f"{v:8.4f}" for v in row) + "]")
    m = unit_triangle_matrix(A, B, C)
    for name, P, want in (("A", A, (1, 0, 0)), ("B", B, (0, 1, 0)), ("C", C, (0, 0, 0))):
        got = m[:, :3] @ P + m[:, 3]
        assert np.allclose(got, want, atol=1e-14)
        print(f"    T_Δ({name}) = ({got[0]:+.1e}, {got[1]:+.1e}, {got[2]:+.1e}) ≈ {want}")
    o, d, tris = ray_cases("random", n, seed)

    def literal():
        out = np.empty((n, 2, 4))
        for i in range(n):
            p0, p1, p2 = (tuple(tris[i, k]) for k in range(3))
            out[i, 0] = moller_trumbore(tuple(o[i]), tuple(d[i]), p0, p1, p2)
            out[i, 1] = unit_test(unit_triangle_matrix(p1, p2, p0), o[i], d[i])
        return out

    tl, tf, ratio, lit, fast = speed_ratio(literal, lambda: intersect_pairs("mt", o, d, tris[:, 0], tris[:, 1],
                                                                           tris[:, 2]), repeat)
    hit_k, t_k = fast[0], fast[1]
    agree_mt = int(np.sum((lit[:, 0, 0] > 0) == hit_k))
    agree_ut = int(np.sum((lit[:, 1, 0] > 0) == hit_k))
    both = hit_k & (lit[:, 0, 0] > 0) & (lit[:, 1, 0] > 0)
    dt = max(np.max(np.abs(lit[both, 0, 1] - t_k[both]) / t_k[both]),
             np.max(np.abs(lit[both, 1, 1] - t_k[both]) / t_k[both]))
    print(f"  literal MT and unit test (plain Python) vs the MT kernel on {n} random rays: hit/miss agree "
          f"{agree_mt}/{n} and {agree_ut}/{n}, max relative |Δt| {dt:.1e}")
    print(f"  time (both literal tests together vs the kernel): {tl * 1e3:.1f} ms vs {tf * 1e3:.3f} ms, "
          f"kernel {ratio:.0f}x faster")
    assert agree_mt >= n - 2 and agree_ut >= n - 2 and dt < 1e-8
    return ratio


# %%
def unit_triangle_figure(plt, out):
    """The unit test drawn: a triangle ABC and a ray in world space, and both after T_Δ.

    T_Δ sends A, B, C to (1,0,0), (0,1,0), (0,0,0) and the normal point N to (0,0,1), so the
    ray meets the triangle's plane where its z is 0 — t = −o'z/d'z — and the hit point's x, y
    are the barycentric weights (u, v) of A and B. An affine map keeps t, so both panels mark
    the same hit point at the same t.
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from raylab.literal.triangle import unit_test, unit_triangle_inverse, unit_triangle_matrix
    A, B, C = np.array([1.0, 0.2, -3.0]), np.array([-0.5, 1.0, -2.5]), np.array([0.0, -0.8, -3.2])
    M, c = unit_triangle_inverse(A, B, C)
    N = M[:, 2] + c
    m = unit_triangle_matrix(A, B, C)
    o = np.array([0.9, 1.1, -1.0])
    target = 0.3 * A + 0.25 * B + 0.45 * C                 # aim at known weights u = 0.3, v = 0.25
    d = (target - o) / np.linalg.norm(target - o)
    hit, t, u, v = unit_test(m, o, d)
    assert hit and abs(u - 0.3) < 1e-12 and abs(v - 0.25) < 1e-12, "the unit test should find the aimed weights"

    def to_unit(P):
        return m[:, :3] @ P + m[:, 3]

    fig = plt.figure(figsize=(11, 4.6))
    panels = (("world space: triangle ABC, N one unit along its normal", lambda P: P),
              ("after T_Δ: the unit triangle, N → (0, 0, 1)", to_unit))
    for k, (title, f) in enumerate(panels):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        tri = np.array([f(A), f(B), f(C), f(A)])
        ax.plot(*tri.T, color="tab:blue", lw=2)
        ax.add_collection3d(Poly3DCollection([tri[:3]], alpha=0.25, color="tab:blue"))
        for name, P in (("A", A), ("B", B), ("C", C), ("N", N)):
            q = f(P)
            ax.scatter(*q, color="k" if name != "N" else "tab:purple", s=18)
            ax.text(*q, f" {name}", fontsize=10)
        ax.plot(*np.array([f(C), f(N)]).T, color="tab:purple", ls="--", lw=1)
        ro, rh = f(o), f(o + t * d)
        ax.plot(*np.array([ro, rh]).T, color="tab:red", lw=1.5)
        ax.scatter(*ro, color="tab:red", s=18)
        ax.text(*ro, " o", color="tab:red", fontsize=10)
        ax.scatter(*rh, color="tab:red", marker="x", s=60)
        label = (f"ray o + t·d hits ABC at t = {t:.3f} (×)" if k == 0 else
                 f"the same ray: t = −o'z/d'z = {t:.3f}, (u, v) = (x, y) = ({u:.2f}, {v:.2f})")
        pts = np.array([f(P) for P in (A, B, C, N, o)])
        ax.set_box_aspect(np.ptp(pts, axis=0))      # equal scales: N is seen one unit off the plane
        ax.set_title(f"{title}\n{label}", fontsize=9)
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_zlabel("z")
    fig.suptitle("The slide's unit test: T_Δ⁻¹ = [A − C | B − C | N − C]·X + C maps the unit triangle to ABC",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "02_unit_triangle.png", dpi=80)
    plt.close(fig)
    print(f"  unit test of a ray aimed at u = 0.3, v = 0.25: t = {t:.4f}, (u, v) = ({u:.3f}, {v:.3f})")


# %%
def shared_edge_figure(plt, out, o, d, ta, tb, shown=120):
    """Which triangle each test reports for rays aimed exactly at a shared edge; leaks in red."""
    from raylab.geometry.triangle import METHODS, intersect_pairs
    fig, ax = plt.subplots(figsize=(10, 2.8))
    colours = {"a": "tab:blue", "b": "tab:orange", "both": "tab:green", "neither": "tab:red"}
    k = min(shown, len(o))
    for row, m in enumerate(METHODS):
        ha = intersect_pairs(m, o[:k], d[:k], ta[:k, 0], ta[:k, 1], ta[:k, 2])[0]
        hb = intersect_pairs(m, o[:k], d[:k], tb[:k, 0], tb[:k, 1], tb[:k, 2])[0]
        kind = np.where(ha & hb, "both", np.where(ha, "a", np.where(hb, "b", "neither")))
        for name, col in colours.items():
            sel = np.flatnonzero(kind == name)
            leak = name == "neither"
            ax.scatter(sel, np.full(len(sel), row), marker="|", s=500 if leak else 200, color=col,
                       linewidths=3 if leak else 1, zorder=3 if leak else 2, label=f"{name}" if row == 0 else None)
        ax.text(k + 3, row, f"{(kind == 'neither').sum()} of {k} leak", va="center", fontsize=8)
    ax.set_yticks(range(len(METHODS)), [LABEL[m] for m in METHODS])
    ax.set_xlim(-2, k + 25)
    ax.set_xlabel(f"ray (the first {k} aimed at rounded points of an edge shared by triangles a and b)")
    ax.set_title("Shared-edge leaks: a red tick is a ray that passes between two triangles sharing an edge",
                 fontsize=9)
    ax.legend(ncol=4, fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.32))
    fig.tight_layout()
    fig.savefig(out / "02_shared_edge.png", dpi=80)
    plt.close(fig)


# %%
def throughput(soup, o, d, method, repeat):
    """Best time of ``repeat`` brute-force closest-hit runs -> (tests/s, rays/s, hit fraction)."""
    from raylab.geometry.triangle import closest_hits
    closest_hits(soup, o[:4], d[:4], method)            # compile (or load from cache) outside the timing
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        prim, _, _, _ = closest_hits(soup, o, d, method)
        best = min(best, time.perf_counter() - t0)
    n_tri = soup.p0.shape[0]
    return len(o) * n_tri / best, len(o) / best, float((prim >= 0).mean())


# %%
def main(argv=None):
    args, out, plt = lecture_args(
        "Lecture §2: Möller–Trumbore vs Baldwin–Weber vs watertight",
        argv,
        default_out=ROOT / "figures",
        fast_help="few rays (seconds)",
    )

    from raylab.geometry.triangle import (METHODS, RAY_CASES, bw_precompute_many, intersect_pairs,
                                          make_triangle_soup, ray_cases, relative_error_t, shared_edge_rays,
                                          triangle_condition, triangle_reference)

    n = 500 if args.fast else 20000
    print(f"§2 ray-triangle tests: {n} rays per case, seed {args.seed}")
    literal_vs_fast(300 if args.fast else 3000, args.seed, 2 if args.fast else 5)
    unit_triangle_figure(plt, out)

    # 1. MT and BW agree (away from edges, to rounding)
    o, d, tris = ray_cases("random", n, args.seed)
    r = {m: intersect_pairs(m, o, d, tris[:, 0], tris[:, 1], tris[:, 2]) for m in METHODS}
    both = r["mt"][0] & r["bw"][0]
    print(f"  MT vs BW on random rays: {(r['mt'][0] != r['bw'][0]).sum()} of {n} decisions differ, "
          f"max |t_MT - t_BW|/t = {np.max(np.abs(r['mt'][1][both] - r['bw'][1][both]) / r['mt'][1][both]):.1e}")

    # 2. precision against the exact rational reference
    print("\n  relative error of t against the exact answer (rays that both the test and the exact answer hit),")
    print("  and hit/miss decisions that differ from the exact ones (with the largest |distance to an edge|"
          " in barycentrics among them):")
    print(f"  {'case':15s} {'exact hits':>10s} | " + " | ".join(f"{LABEL[m]:^33s}" for m in METHODS))
    print(f"  {'':15s} {'':>10s} | " + " | ".join(f"{'max':>8s} {'median':>8s} {'wrong':>6s} {'margin':>8s}"
                                                  for _ in METHODS))
    errors = {}
    scaled = {m: [] for m in METHODS}      # (kappa, relative error) pairs
    for k, case in enumerate(RAY_CASES):
        o, d, tris = ray_cases(case, n, args.seed + 1 + k)
        ref = triangle_reference(o, d, tris[:, 0], tris[:, 1], tris[:, 2])
        kappa = triangle_condition(o, d, tris[:, 0], tris[:, 1], tris[:, 2])
        cells = []
        for m in METHODS:
            hit, t, _, _ = intersect_pairs(m, o, d, tris[:, 0], tris[:, 1], tris[:, 2])
            rel = relative_error_t(np.where(hit & ref.hit, t, np.nan), ref)
            ok = np.isfinite(rel)
            if case != "far-triangles":
                scaled[m].append(np.c_[kappa[ok], rel[ok]])
            rel = rel[ok]
            wrong = hit != ref.hit
            margin = np.abs(ref.margin[wrong]).max() if wrong.any() else 0.0
            errors[case, m] = rel
            cells.append(f"{rel.max():8.1e} {np.median(rel):8.1e} {wrong.sum():6d} {margin:8.1e}")
        print(f"  {case:15s} {ref.hit.mean() * 100:9.1f}% | " + " | ".join(cells))
    eps = 2.0 ** -52
    print("  the errors follow the condition number kappa = |d||e1||e2|/|det[d e1 e2]| (1/cos for grazing rays):")
    for m in METHODS:
        kr = np.concatenate(scaled[m])
        scaled[m] = kr
        print(f"    {LABEL[m]:16s}: max relative error of t / (eps * kappa) = {np.max(kr[:, 1] / (eps * kr[:, 0])):.2f}"
              "  (all cases but far-triangles)")

    fig, axs = plt.subplots(2, 5, figsize=(16, 6.5), sharey=True)
    bins = np.linspace(-19, -1, 73)
    for ax, case in zip(axs.flat, RAY_CASES):
        for m in METHODS:
            e = errors[case, m]
            ax.hist(np.log10(np.maximum(e, 1e-19)), bins=bins, histtype="step", lw=1.3, density=True,
                    label=f"{LABEL[m]} (max {e.max():.0e})")
        ax.set_title(case)
        ax.set_xlabel("log10 relative error of t")
        ax.legend(fontsize=7, loc="upper right")
    axs[0, 0].set_ylabel("density")
    axs[1, 0].set_ylabel("density")
    fig.suptitle("Ray-triangle tests against the exact rational answer (0 error drawn at 1e-19)")
    fig.tight_layout()
    fig.savefig(out / "02_precision.png", dpi=70)
    plt.close(fig)

    fig, axs = plt.subplots(1, 3, figsize=(13, 4), sharey=True)
    rng = np.random.default_rng(args.seed)
    for ax, m in zip(axs, METHODS):
        kr = scaled[m]
        pick = rng.choice(len(kr), size=min(len(kr), 20000), replace=False)
        ax.loglog(kr[pick, 0], np.maximum(kr[pick, 1], 1e-19), ".", ms=1.5, alpha=0.4)
        kk = np.logspace(0, np.log10(kr[:, 0].max()), 10)
        ax.loglog(kk, 8 * eps * kk, "k--", lw=1, label="8·ε·κ")
        ax.set_title(LABEL[m])
        ax.set_xlabel("condition number κ")
        ax.legend()
    axs[0].set_ylabel("relative error of t (0 drawn at 1e-19)")
    fig.suptitle("Error against the exact answer grows with κ (all cases except far-triangles)")
    fig.tight_layout()
    fig.savefig(out / "02_condition.png", dpi=70)
    plt.close(fig)

    # 3. leaks through an edge shared by two triangles
    o, d, ta, tb = shared_edge_rays(n, args.seed + 50)
    print(f"\n  {len(o)} rays aimed exactly at the edge shared by two triangles (no silhouettes):")
    leaks = {}
    for m in METHODS:
        ha = intersect_pairs(m, o, d, ta[:, 0], ta[:, 1], ta[:, 2])[0]
        hb = intersect_pairs(m, o, d, tb[:, 0], tb[:, 1], tb[:, 2])[0]
        leaks[m] = int((~(ha | hb)).sum())
        print(f"    {LABEL[m]:16s}: {leaks[m]:5d} hit neither triangle ({leaks[m] / len(o) * 100:.1f}%), "
              f"{int((ha & hb).sum()):5d} hit both")
    assert leaks["watertight"] == 0, "the watertight test leaked"
    shared_edge_figure(plt, out, o, d, ta, tb)

    # 4. throughput: every ray against every triangle, closest hit kept
    rng = np.random.default_rng(args.seed + 99)
    n_rays = 1 << (12 if args.fast else 16)
    repeat = 2 if args.fast else 7
    o = np.tile([0.0, 0.0, -4.0], (n_rays, 1))
    d = np.c_[rng.uniform(-0.35, 0.35, (n_rays, 2)), np.ones(n_rays)]
    rows = []
    for n_tri in (4, 16, 64) if args.fast else (4, 16, 64, 256):
        # triangles about a BVH leaf's size scattered in the view: each ray hits a few of them
        tris = rng.uniform(-1, 1, (n_tri, 3, 3)) * 0.4 + rng.uniform(-1, 1, (n_tri, 1, 3))
        soup = make_triangle_soup(tris)
        for m in METHODS:
            tests, rays, hitf = throughput(soup, o, d, m, repeat)
            rows.append((n_tri, m, tests, rays, hitf))
    big = rng.uniform(-1, 1, (200_000 if not args.fast else 20_000, 3, 3))
    bw_precompute_many(big[:2])
    pre_ns = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        bw_precompute_many(big)
        pre_ns = min(pre_ns, (time.perf_counter() - t0) / len(big) * 1e9)
    print(f"\n  throughput, single thread, {n_rays} rays x T triangles (brute force, closest hit):")
    print(f"    {'T':>4s} {'test':16s} {'tests/s':>10s} {'rays/s':>10s} {'hit rays':>8s} {'MT / this':>9s}")
    for n_tri, m, tests, rays, hitf in rows:
        mt = next(r[2] for r in rows if r[0] == n_tri and r[1] == "mt")
        print(f"    {n_tri:4d} {LABEL[m]:16s} {tests:10.3g} {rays:10.3g} {hitf * 100:7.1f}% {mt / tests:9.2f}")
    print(f"  BW precompute: {pre_ns:.0f} ns per triangle; storage 96 bytes per triangle "
          f"(12 float64) vs 72 for MT's p0, e1, e2")

    fig, ax = plt.subplots(figsize=(8, 4))
    ts = sorted({r[0] for r in rows})
    width = 0.27
    for k, m in enumerate(METHODS):
        vals = [next(r[2] for r in rows if r[0] == t and r[1] == m) / 1e6 for t in ts]
        ax.bar(np.arange(len(ts)) + (k - 1) * width, vals, width, label=LABEL[m])
    ax.set_xticks(np.arange(len(ts)))
    ax.set_xticklabels([f"T = {t}" for t in ts])
    ax.set_ylabel("million ray-triangle tests / s (1 thread)")
    ax.set_title(f"Brute-force closest hit, {n_rays} rays (time.perf_counter, best of {repeat})")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "02_throughput.png", dpi=80)
    plt.close(fig)
    print(f"  wrote {out / '02_unit_triangle.png'}, {out / '02_precision.png'}, {out / '02_condition.png'}, "
          f"{out / '02_shared_edge.png'} and {out / '02_throughput.png'}")


# %%
if __name__ == "__main__":
    main()
