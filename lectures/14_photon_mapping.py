"""Lecture §14, "Фотонные карты" (photon maps).

The slides' claims, each measured:

1. **Photon tracing with Russian roulette "without changing the photon's power".** ξ ∈ [0, d] →
   diffuse reflection, ξ ∈ (d, s + d] → specular, otherwise absorption: the photon that survives
   keeps its power (on a grey surface exactly; on a coloured one Jensen's rule keeps its largest
   channel and filters the colour). Photons are stored on diffuse surfaces only, several times per
   path. The script traces photons in the Cornell box and prints per bounce how many survive and
   what power they carry, runs a z-test of E[β'] = β ⊙ w on ``photon_roulette`` itself, and draws
   the stored photons of the glass Cornell box coloured by their flag (direct / caustic / indirect)
   — the caustic map is the bright patch under the ball.
2. **The balanced kd-tree and the k-nearest search** (the slide's ``balance`` and
   ``locate_photons``), drawn step by step on 30 points in 2-D: the splitting lines, then the
   nodes visited, the subtrees pruned because δ² ≥ d², the max-heap of the k nearest and the
   search radius d² shrinking once the heap is full.
3. **Direct visualisation of the global map vs final gathering** (the slide's "problems": blotches,
   dark corners): ``pm`` with ``fg=False`` reads the global map at the visible point, ``fg=True``
   reads it at the end of a few BSDF rays; one photon map each, then equal time, with the error
   against Mitsuba's reference, the brightness of three corners against it and the cost per
   iteration. Both take direct light from shadow rays, so the map holds only the indirect light
   and its blotches are faint: direct visualisation brightens the ceiling corner (the k-NN disc
   reaches photons on the other wall), final gathering removes that, at about twice the cost per
   iteration — and at equal time the cheaper direct visualisation can have the lower relMSE.
4. **The caustic map**: the caustic scene rendered with ``pm``, the caustic map's part of the image
   alone (the image minus the same render with the caustic map switched off), and how k and the
   filter (box vs Jensen's cone) trade the caustic's sharpness against noise.
5. **The photon records of the slide** (40-byte float32, Jensen's 20 bytes, the 24 bytes with
   ``encodeNormal``): bytes per photon, gather speed and the estimate's error against float32
   ("compression can slow the gather down!").

Asserted (every mode): the roulette never changes a photon's largest channel; the z-test of
E[β'] = β ⊙ w (|z| < 5); a path stores several photons and a caustic pass only caustic photons, at
most one per path; the k nearest of ``locate_photons`` equal brute force, and it prunes; pm's error
falls from one photon map to the equal-time render, and final gathering traces more rays per
iteration (rays, not seconds); the caustic map carries most of the light around the focus; the cone
filter leaks less light around the caustic than the box (with the reference); the records' sizes
(40, 20, 24 bytes) and their small error. Printed only: the corner brightness and the equal-time
winner of claim 3 (the corner bias is about the size of the noise at these sizes), the peaks of the
k sweep (one noisy pixel each), and every timing.

Run: ``python lectures/14_photon_mapping.py [--fast] [--out DIR] [--seed S]`` (under a minute on
2 cores after the Numba cache is warm; ``--fast`` about 15 s). The gather speeds of claim 5 are
one-thread timings: on a shared machine they move by tens of per cent between runs. Writes ``14_photons.png``,
``14_kdtree.png``, ``14_final_gather.png``, ``14_caustic.png`` and ``14_layouts.png``.
"""
import math
import pathlib

import numpy as np

from raylab.lecture import lecture_args

ROOT = pathlib.Path(__file__).resolve().parents[1]


# ---- 1. photon tracing ----------------------------------------------------------------------

def bounce_table(arrays, smp, n_paths, max_bounces, index=0):
    """Per bounce b = 0, 1, ...: (photons stored at the b-th hit, their summed power R, G, B and
    summed max(β), the run's Photons).

    A photon tracer with ``max_depth = b + 1`` stores the hits 0..b of the same paths (the sampler
    is keyed by path, pass and dimension), so the difference of two runs is the b-th hit alone."""
    from raylab.photons.trace import PhotonTracer
    rows, prev_n, prev_sum = [], 0, np.zeros(4)
    for b in range(max_bounces):
        ph = PhotonTracer(arrays, smp, b + 1).trace(n_paths, index)
        p = ph.power.astype(np.float64)
        s = np.append(p.sum(0), p.max(1).sum())
        rows.append((ph.pos.shape[0] - prev_n, s - prev_sum, ph))
        prev_n, prev_sum = ph.pos.shape[0], s
    return rows


def roulette_ztest(beta, w, n, rng):
    """n calls of ``photon_roulette(beta, w, u)``: (survival rate, mean β', its standard error)."""
    from raylab.photons.trace import photon_roulette
    u = rng.random(n)
    out = np.zeros((n, 3))
    alive = np.zeros(n, bool)
    for i in range(n):
        a, b = photon_roulette(beta, w, float(u[i]))
        alive[i] = a
        if a:
            out[i] = b
    return alive.mean(), out.mean(0), out.std(0, ddof=1) / math.sqrt(n)


def project_points(cam, pos):
    """Film coordinates of world points (``raylab.camera.project`` per point) and an in-view mask."""
    from raylab.camera import project
    xy = np.full((pos.shape[0], 2), np.nan)
    for i in range(pos.shape[0]):
        ok, fx, fy = project(cam, (float(pos[i, 0]), float(pos[i, 1]), float(pos[i, 2])))
        if ok:
            xy[i] = fx, fy
    return xy, np.isfinite(xy[:, 0])


# ---- 2. the kd-tree drawn step by step -------------------------------------------------------

def tree_cells(pos, axis, lo, hi):
    """The box of every heap slot of a 2-D tree of :func:`balance_py` (the root's is [lo, hi])."""
    n = pos.shape[0] - 1
    cells = {1: (np.array(lo, float), np.array(hi, float))}
    for p in range(1, n + 1):
        a = int(axis[p])
        if a < 0:
            continue
        clo, chi = cells[p]
        left_hi, right_lo = chi.copy(), clo.copy()
        left_hi[a] = right_lo[a] = float(pos[p, a])
        if 2 * p <= n:
            cells[2 * p] = (clo, left_hi)
        if 2 * p + 1 <= n:
            cells[2 * p + 1] = (right_lo, chi)
    return cells


def subtree(c, n):
    """The heap slots of the subtree rooted at c."""
    out, stack = [], [c]
    while stack:
        p = stack.pop()
        if p <= n:
            out.append(p)
            stack += [2 * p, 2 * p + 1]
    return out


def search_frames(events):
    """Fold ``locate_trace`` events into snapshots after every insert / reject / prune / shrink."""
    st = {"visited": [], "pruned": [], "heap": [], "d2": math.inf, "cur": None, "note": ""}
    frames = []
    for e in events[1:]:
        kind = e["event"]
        if kind == "visit":
            st["visited"].append(e["slot"])
            st["cur"] = e["slot"]
        elif kind == "prune":
            st["pruned"].append(e["slot"])
            st["note"] = f"prune {e['slot']}: δ²={e['delta'] ** 2:.3f} ≥ d²"
        elif kind == "insert":
            st["heap"] = e["heap"]
            st["note"] = f"insert {e['slot']} (d²={e['dist2']:.3f})"
        elif kind == "reject":
            st["note"] = f"reject {e['slot']} (d²={e['dist2']:.3f})"
        elif kind == "shrink":
            st["d2"] = e["d2"]
            st["note"] = f"heap full: d² ← {e['d2']:.3f}"
        if kind in ("insert", "reject", "prune", "shrink"):
            frames.append(dict(st, visited=list(st["visited"]), pruned=list(st["pruned"]), kind=kind))
    return frames


def draw_kdtree(plt, path, points, q, k, n_panels=12):
    from raylab.photons.kdtree import locate_photons_py, locate_trace
    events = locate_trace(points, q, k)
    tree = events[0]
    pos, axis, index = tree["pos"], tree["axis"], tree["index"]
    n = pos.shape[0] - 1
    lo, hi = points.min(0) - 0.03, points.max(0) + 0.03
    cells = tree_cells(pos, axis, lo, hi)
    frames = search_frames(events)
    # keep every prune and shrink, fill up with the other steps, always the last
    must = [i for i, f in enumerate(frames) if f["kind"] in ("prune", "shrink")] + [len(frames) - 1]
    rest = [i for i in range(len(frames)) if i not in must]
    room = max(n_panels - 1 - len(set(must)), 0)
    pick = sorted(set(must) | set(rest[j] for j in np.linspace(0, len(rest) - 1, room).round().astype(int)
                                   if rest and room)) if room else sorted(set(must))[-(n_panels - 1):]
    frames = [frames[i] for i in pick]
    ncol = 4
    nrow = (1 + len(frames) + ncol - 1) // ncol
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.0 * ncol, 3.1 * nrow))
    axes = axes.ravel()

    def base(ax, lines=True):
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        if lines:
            for p in range(1, n + 1):
                a = int(axis[p])
                if a < 0:
                    continue
                clo, chi = cells[p]
                s = float(pos[p, a])
                if a == 0:
                    ax.plot([s, s], [clo[1], chi[1]], color="0.6", lw=0.7)
                else:
                    ax.plot([clo[0], chi[0]], [s, s], color="0.6", lw=0.7)
        ax.scatter(pos[1:, 0], pos[1:, 1], s=10, color="0.3", zorder=3)

    ax = axes[0]
    base(ax)
    for p in range(1, n + 1):
        ax.text(pos[p, 0] + 0.01, pos[p, 1] + 0.01, str(p), fontsize=6, color="tab:blue")
    ax.plot(*q, marker="*", color="tab:red", ms=10, zorder=4)
    ax.set_title(f"balance: {n} points, heap slots\n(lines: median splits, widest axis)", fontsize=8)
    for j, f in enumerate(frames):
        ax = axes[j + 1]
        base(ax)
        for c in f["pruned"]:
            clo, chi = cells[c]
            ax.add_patch(plt.Rectangle(clo, *(chi - clo), color="tab:gray", alpha=0.35, lw=0))
            sub = subtree(c, n)
            ax.scatter(pos[sub, 0], pos[sub, 1], s=14, marker="x", color="tab:gray", zorder=4)
        vis = f["visited"]
        ax.scatter(pos[vis, 0], pos[vis, 1], s=22, facecolor="none", edgecolor="tab:blue", zorder=4)
        rows = [r for _, r in f["heap"]]
        slot_of = {int(index[p]): p for p in range(1, n + 1)}
        hs = [slot_of[r] for r in rows]
        ax.scatter(pos[hs, 0], pos[hs, 1], s=28, color="tab:orange", zorder=5)
        if f["cur"] is not None:
            ax.scatter(*pos[f["cur"]], s=60, facecolor="none", edgecolor="tab:red", lw=1.5, zorder=6)
        if math.isfinite(f["d2"]):
            ax.add_patch(plt.Circle(q, math.sqrt(f["d2"]), fill=False, color="tab:red", lw=1, ls="--"))
        ax.plot(*q, marker="*", color="tab:red", ms=9, zorder=6)
        heap = ", ".join(f"{d:.3f}" for d, _ in sorted(f["heap"], reverse=True))
        d2 = "∞" if not math.isfinite(f["d2"]) else f"{f['d2']:.3f}"
        ax.set_title(f"{f['note']}\nmax-heap d²: [{heap}]  d²={d2}", fontsize=7)
    for ax in axes[1 + len(frames):]:
        ax.axis("off")
    fig.suptitle(f"locate_photons, k={k}: blue rings visited, orange the max-heap, grey x pruned "
                 f"(δ² ≥ d²), dashed circle the bound d²", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    count = {}
    for e in events[1:]:
        count[e["event"]] = count.get(e["event"], 0) + 1
    brute = sorted(((float(np.sum((points[i].astype(np.float32).astype(np.float64) - np.asarray(q)) ** 2)), i)
                    for i in range(len(points))))[:k]
    found = locate_photons_py((pos, axis, index), q, k)
    return count, [r for _, r in found] == [r for _, r in brute]


# ---- 3, 4: images -----------------------------------------------------------------------------

def luminance(img):
    return img @ np.array([0.2126, 0.7152, 0.0722])


def caustic_focus(cam, size):
    """Film position of the caustic of the caustic scene's ball lens (lamp → ball centre → floor)."""
    from raylab.camera import project
    c, s = np.array([-1.0, 2.2, -1.0]), np.array([0.0, 0.5, 0.0])
    focus = s + (s - c) * (s[1] / (c[1] - s[1]))
    _, fx, fy = project(cam, tuple(focus))
    return int(fy), int(fx)


def main(argv=None):
    args, out, plt = lecture_args("Lecture §14: photon maps", argv, default_out=ROOT / "figures")

    from raylab.bench.metrics import relmse
    from raylab.bench.references import find_shared_reference
    from raylab.image import tonemap_srgb
    from raylab.photons.trace import FLAG_CAUSTIC, FLAG_DIRECT, FLAG_INDIRECT, PhotonTracer
    from raylab.render import render
    from raylab.sampling.sampler import make_sampler
    from raylab.scene import load
    from raylab.testing.stats import z_test

    fast = args.fast
    rng = np.random.default_rng(args.seed)

    # ---- 1. photon tracing with the slide's roulette ----
    n_paths = 50_000 if fast else 200_000
    cornell = load("cornell")
    smp = make_sampler("independent", seed=args.seed)
    B = 6
    rows = bounce_table(cornell.arrays, smp, n_paths, B)
    phi0 = rows[0][1][:3] / rows[0][0]         # the power every photon leaves the light with
    pmax = float(phi0.max())
    print(f"§14 claim 1: {n_paths} photon paths in the Cornell box; the emitted photon carries β = "
          f"({phi0[0]:.3f}, {phi0[1]:.3f}, {phi0[2]:.3f}) (= the lamp's power Φ)")
    print("  bounce  stored   survive   mean β / Φ (R, G, B)     mean max(β) / max(Φ)")
    last = rows[-1][2]
    for b, (cnt, s, _) in enumerate(rows):
        surv = cnt / rows[b - 1][0] if b else 1.0
        mean = s / max(cnt, 1)
        print(f"  {b:6d} {cnt:8d}   {surv:6.3f}    ({mean[0] / phi0[0]:.3f}, {mean[1] / phi0[1]:.3f}, "
              f"{mean[2] / phi0[2]:.3f})            {mean[3] / pmax:.6f}")
    mx = last.power.max(1)
    same = np.isclose(mx, pmax, rtol=1e-5)
    print(f"  all {B} bounces: max(β) = max(Φ) for {same.mean() * 100:.3f}% of the {mx.size} stored photons "
          f"(min {mx.min() / pmax:.6f}, max {mx.max() / pmax:.6f} of Φ): the roulette never changes the power, "
          f"coloured walls only filter the colour; the share stored again one bounce later is the walls' max-channel "
          f"albedo times the share that does not leave through the box's open front")
    assert same.all(), "the roulette should never change a photon's largest channel"

    n_z = 40_000 if fast else 200_000
    for what, beta, w in (("grey surface (d = 0.5)", (1.0, 0.8, 0.6), (0.5, 0.5, 0.5)),
                          ("coloured surface (red)", (1.0, 0.8, 0.6), (0.63, 0.06, 0.05))):
        rate, m, se = roulette_ztest(beta, w, n_z, rng)
        exp = np.array(beta) * np.array(w)
        zs = [z_test(m[c], se[c], exp[c])[0] for c in range(3)]
        q = exp.max() / max(beta)
        print(f"  z-test E[β'] = β⊙w, {what}, {n_z} photons: survival {rate:.4f} (q = {q:.4f}); mean β' "
              f"({m[0]:.4f}, {m[1]:.4f}, {m[2]:.4f}) vs β⊙w ({exp[0]:.4f}, {exp[1]:.4f}, {exp[2]:.4f}); "
              f"z = {zs[0]:+.2f}, {zs[1]:+.2f}, {zs[2]:+.2f} (|z| < 3: {all(abs(z) < 3 for z in zs)})")
        # |z| at most 1.4 over seeds 1-3; asserted at 5 so that the check is not one flaky run in a few hundred
        assert all(abs(z) < 5 for z in zs), f"E[β'] should be β⊙w on the {what} (z = {zs})"

    # the photons of a scene with glass, by flag
    glass = load("cornell-glass", width=256, height=256)
    sg = make_sampler("independent", seed=args.seed)
    n_show = 20_000 if fast else 60_000
    ph = PhotonTracer(glass.arrays, sg, 8).trace(n_show, 0)
    ph_c = PhotonTracer(glass.arrays, sg, 8, FLAG_CAUSTIC, caustic_only=True).trace(4 * n_show, 1)
    nf = {f: int((ph.flag == f).sum()) for f in (FLAG_DIRECT, FLAG_CAUSTIC, FLAG_INDIRECT)}
    print(f"  cornell-glass, {n_show} paths: {ph.pos.shape[0]} photons stored ({ph.pos.shape[0] / n_show:.2f} per "
          f"path): direct {nf[FLAG_DIRECT]}, caustic {nf[FLAG_CAUSTIC]}, indirect {nf[FLAG_INDIRECT]}; a "
          f"caustic-only pass of {4 * n_show} paths stores {ph_c.pos.shape[0]} caustic photons "
          f"({ph_c.rays / 4 / n_show:.2f} rays per path: it stops at the first diffuse hit)")
    assert ph.pos.shape[0] > 1.2 * n_show, "a photon path should store several photons (1.54 per path, seeds 1-3)"
    assert (ph_c.flag == FLAG_CAUSTIC).all() and ph_c.pos.shape[0] <= 4 * n_show, \
        "a caustic pass should store only caustic photons, at most one per path (it stops at the first diffuse hit)"
    fig, axes = plt.subplots(1, 4, figsize=(14, 3.9))
    xy, ok = project_points(glass.camera, ph.pos + ph.origin)
    xyc, okc = project_points(glass.camera, ph_c.pos + ph_c.origin)
    col = {FLAG_DIRECT: "tab:orange", FLAG_CAUSTIC: "cyan", FLAG_INDIRECT: "tab:purple"}
    name = {FLAG_DIRECT: "direct", FLAG_CAUSTIC: "caustic", FLAG_INDIRECT: "indirect"}
    for f in (FLAG_INDIRECT, FLAG_DIRECT, FLAG_CAUSTIC):
        sel = ok & (ph.flag == f)
        axes[0].scatter(xy[sel, 0], xy[sel, 1], s=0.3, color=col[f], label=f"{name[f]} ({sel.sum()})")
    axes[0].legend(fontsize=7, markerscale=12, loc="upper right")
    axes[0].set_title("global map: every stored photon, by flag", fontsize=9)
    for ax, f in zip(axes[1:3], (FLAG_DIRECT, FLAG_INDIRECT)):
        sel = ok & (ph.flag == f)
        ax.scatter(xy[sel, 0], xy[sel, 1], s=0.3, color=col[f])
        ax.set_title(f"{name[f]} photons ({sel.sum()})", fontsize=9)
    axes[3].scatter(xyc[okc, 0], xyc[okc, 1], s=0.3, color=col[FLAG_CAUSTIC])
    axes[3].set_title(f"caustic map: its own pass of {4 * n_show} paths\n({ph_c.pos.shape[0]} photons: "
                      f"light → glass⁺ → diffuse)", fontsize=9)
    for ax in axes:
        ax.set_xlim(0, glass.camera.width)
        ax.set_ylim(glass.camera.height, 0)
        ax.set_aspect("equal")
        ax.set_facecolor("black")
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle("Stored photons of the glass Cornell box, projected into the camera (no occlusion test)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "14_photons.png", dpi=100)
    plt.close(fig)

    # ---- 2. balance and locate_photons, step by step ----
    pts = np.random.default_rng(0).random((30, 2))
    q, k = (0.2, 0.25), 4
    count, same = draw_kdtree(plt, out / "14_kdtree.png", pts, q, k)
    print(f"§14 claim 2: k-NN (k={k}) on {len(pts)} points in 2-D: {count['visit']} of {len(pts)} nodes visited, "
          f"{count.get('prune', 0)} subtrees pruned (δ² ≥ d²), {count.get('insert', 0)} heap insertions, "
          f"d² shrank {count.get('shrink', 0)} times; the k nearest equal brute force: {same}")
    assert same, "locate_photons should find the k nearest points brute force finds"
    assert count["visit"] < len(pts) and count.get("prune", 0) > 0, "the k-NN search should prune subtrees"

    # ---- 3. direct visualisation vs final gathering ----
    size = 64 if fast else 128
    budget = 2.0 if fast else 10.0
    ref = find_shared_reference("cornell")
    ref = None if ref is None else ref.at_resolution(size, size).image
    print(f"§14 claim 3: pm on the Cornell box {size}x{size}, {size * size} photon paths per iteration "
          f"(k = 50): one photon map, then {budget:g} s each")
    runs = {}
    for fg in (False, True):
        one = render("cornell", integrator="pm", spp=1, width=size, height=size, seed=args.seed, progress=False,
                     fg=fg)
        eq = render("cornell", integrator="pm", time=budget, width=size, height=size, seed=args.seed,
                    progress=False, fg=fg)
        runs[fg] = (one, eq)
        if ref is not None:   # one map 0.049-0.076, equal time 0.0006-0.0009 (seeds 1-3)
            assert relmse(eq.image, ref) < 0.5 * relmse(one.image, ref), "pm's error should fall with iterations"
        label = "final gathering (fg=True, 4 rays)" if fg else "direct visualisation (fg=False)"
        err = ""
        if ref is not None:
            err = f"; relMSE one map {relmse(one.image, ref):.4f}, equal time {relmse(eq.image, ref):.4f}"
        print(f"  {label:36s} {eq.elapsed / eq.iterations:.3f} s and {one.rays / size ** 2:.1f} rays per pixel per iteration; "
              f"{eq.iterations} iterations in {eq.elapsed:.1f} s{err}")
    # the corners: where the k-NN disc reaches over the edge of a wall (dark corners, light leaks)
    h = max(size // 8, 4)
    crops = {"top-left corner": (int(0.06 * size), int(0.06 * size)),
             "floor, back-left corner": (int(0.78 * size), int(0.06 * size)),
             "tall block on the floor": (int(0.84 * size), int(0.30 * size))}
    if ref is not None:
        for cname, (y0, x0) in crops.items():
            sl = (slice(y0, y0 + h), slice(x0, x0 + h))
            rr = luminance(ref[sl]).mean()
            vals = ", ".join(f"{'FG' if fg else 'direct'} {luminance(runs[fg][0].image[sl]).mean() / rr:.3f} "
                             f"(one map) {luminance(runs[fg][1].image[sl]).mean() / rr:.3f} (equal time)"
                             for fg in (False, True))
            print(f"  {cname}: brightness / reference: {vals}")
        e = {fg: relmse(runs[fg][1].image, ref) for fg in (False, True)}
        cost = (runs[True][1].elapsed / runs[True][1].iterations) / (runs[False][1].elapsed / runs[False][1].iterations)
        print(f"  at equal time the lower relMSE is {'final gathering' if e[True] < e[False] else 'direct visualisation'}"
              f" ({e[False]:.4f} direct vs {e[True]:.4f} FG); an FG iteration costs {cost:.1f}x a direct one "
              f"(direct light comes from shadow rays in both, so the map holds only the indirect light)")
    # "about twice the cost": counted in rays, not seconds (8.2 vs 4.6 per pixel, seeds 1-3); the seconds
    # per iteration are printed only (they move with the machine's load). The corner brightness and which
    # method has the lower relMSE at equal time are printed only too: direct visualisation's corner bias
    # (+1% to +6% over seeds 1-4, even at 48 iterations each) is about the size of the noise at this size
    ray_ratio = runs[True][0].rays / runs[False][0].rays
    print(f"  final gathering traces {ray_ratio:.2f}x the rays of direct visualisation per iteration")
    assert ray_ratio > 1.3, f"final gathering should cost more rays per iteration ({ray_ratio:.2f}x)"
    fig, axes = plt.subplots(2, 5, figsize=(15, 6.4))
    panels = [("direct visualisation, one map", runs[False][0]), ("final gathering, one map", runs[True][0]),
              (f"direct visualisation, {budget:g} s", runs[False][1]), (f"final gathering, {budget:g} s", runs[True][1])]
    imgs = [(t, r.image, f"\n{r.iterations} it, {r.elapsed / r.iterations:.3f} s/it, "
             f"{r.rays / r.iterations / size ** 2:.0f} rays/px/it") for t, r in panels]
    if ref is not None:
        imgs.append(("Mitsuba 3 reference", ref, ""))
    y0, x0 = crops["top-left corner"]
    hh = size // 3
    for j in range(5):
        axes[0, j].axis("off")
        axes[1, j].axis("off")
    for j, (t, img, extra) in enumerate(imgs):
        e = f"\nrelMSE {relmse(img, ref):.4f}" if ref is not None and img is not ref else ""
        axes[0, j].imshow(tonemap_srgb(img))
        axes[0, j].add_patch(plt.Rectangle((x0 - 0.5, y0 - 0.5), hh, hh, fill=False, color="tab:red", lw=1))
        axes[0, j].set_title(t + extra + e, fontsize=8)
        axes[1, j].imshow(tonemap_srgb(img[y0:y0 + hh, x0:x0 + hh]), interpolation="nearest")
        axes[1, j].set_title("the upper-left corner (red box)", fontsize=8, pad=2)
    fig.suptitle("pm on the Cornell box: reading the global map directly (blotches; dark, leaking corners) "
                 "vs final gathering", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "14_final_gather.png", dpi=100)
    plt.close(fig)

    # ---- 4. the caustic map ----
    csize = 64 if fast else 128
    cit = 2 if fast else 8
    cref = find_shared_reference("caustic")
    cref = None if cref is None else cref.at_resolution(csize, csize).image
    caustic = load("caustic", width=csize, height=csize)
    fy, fx = caustic_focus(caustic.camera, csize)
    ch = max(csize // 10, 4)
    cs = (slice(fy - ch, fy + ch), slice(fx - ch, fx + ch))
    print(f"§14 claim 4: pm on the caustic scene {csize}x{csize}, {cit} iterations of {csize * csize} photon "
          f"paths (global and caustic pass each)")
    base = dict(integrator="pm", spp=cit, seed=args.seed, progress=False, fg=False)
    full = render(caustic, **base)
    none = render(caustic, **base, caustic_radius=1e-9)
    part = full.image - none.image
    share = luminance(part[cs]).sum() / max(luminance(full.image[cs]).sum(), 1e-12)
    print(f"  the caustic map's part (image − the same render with caustic_radius ≈ 0): "
          f"{share * 100:.1f}% of the light around the focus, "
          f"{luminance(part).sum() / luminance(full.image).sum() * 100:.2f}% of the image")
    assert share > 0.5, f"the caustic map should carry the caustic ({share:.1%} of the light around the focus)"
    leaks = {}
    sweep = {}
    ks = (10, 50, 200)
    for filt in ("box", "cone"):
        for kk in ks:
            r = full if (filt, kk) == ("box", 50) else render(caustic, **base, caustic_k=kk, filter=filt)
            sweep[filt, kk] = r
            peak = luminance(r.image[cs]).max()
            err = ""
            if cref is not None:
                lr = luminance(cref[cs])
                dark = lr < 0.1 * lr.max()          # the ball's shadow around the caustic
                leak = luminance(r.image[cs])[dark].mean() / lr[dark].mean()
                leaks[filt, kk] = leak
                err = (f", peak / reference {peak / lr.max():.3f}, the dark pixels around it {leak:.2f}x the "
                       f"reference (blur), relMSE around the caustic {relmse(r.image[cs], cref[cs]):.4f}")
            print(f"  caustic_k = {kk:3d}, {filt:4s} filter: peak {peak:.3f}{err}")
    # the cone filter sharpens: the same photons (same seed), so the comparison is paired; the cone leaks
    # 0.13-0.20 less (in units of the reference) than the box at every k over seeds 1-3. The peaks are printed
    # only: "small k is sharp" holds on average, but the box's k = 10 / k = 200 peak ratio went down to 1.04
    # over seeds 1-9 (at 2 iterations a peak is one noisy pixel; and caustic_radius caps the disc, so k = 50
    # and k = 200 often gather the same photons)
    for kk in ks if leaks else ():
        assert leaks["cone", kk] < leaks["box", kk], \
            f"the cone filter should blur the caustic less than the box (k = {kk}: {leaks['cone', kk]:.2f} vs " \
            f"{leaks['box', kk]:.2f})"
    peak_ref = luminance((cref if cref is not None else full.image)[cs]).max()
    ev = -math.log2(max(peak_ref, 1e-6))          # crops: the reference's peak at white

    fig, axes = plt.subplots(2, 5, figsize=(15, 6.4))
    for ax in axes.ravel():
        ax.axis("off")
    axes[0, 0].imshow(tonemap_srgb(full.image))
    axes[0, 0].add_patch(plt.Rectangle((fx - ch - 0.5, fy - ch - 0.5), 2 * ch, 2 * ch, fill=False, color="tab:red"))
    axes[0, 0].set_title(f"pm, caustic_k = 50, box ({cit} it)", fontsize=8)
    axes[0, 1].imshow(tonemap_srgb(np.maximum(part, 0) * 4))
    axes[0, 1].set_title("its caustic-map part alone (×4)", fontsize=8)
    if cref is not None:
        axes[0, 2].imshow(tonemap_srgb(cref))
        axes[0, 2].set_title("Mitsuba 3 reference", fontsize=8)
        axes[0, 3].imshow(tonemap_srgb(cref[cs], ev), interpolation="nearest")
        axes[0, 3].set_title(f"reference, the caustic ({ev:+.1f} EV)", fontsize=8)
    ax = axes[0, 4]
    ax.axis("on")
    xs = np.arange(2 * ch) - ch
    for filt, ls in (("box", "-"), ("cone", "--")):
        for kk, c in zip(ks, ("tab:blue", "tab:orange", "tab:green")):
            ax.plot(xs, luminance(sweep[filt, kk].image[fy, fx - ch:fx + ch]), ls=ls, color=c, lw=1,
                    label=f"k={kk} {filt}")
    if cref is not None:
        ax.plot(xs, luminance(cref[fy, fx - ch:fx + ch]), color="k", lw=1.5, label="reference")
    ax.set_title("luminance through the caustic's row", fontsize=8)
    ax.legend(fontsize=6)
    for j, (filt, kk) in enumerate((("box", 10), ("box", 50), ("box", 200), ("cone", 10), ("cone", 200))):
        axes[1, j].imshow(tonemap_srgb(sweep[filt, kk].image[cs], ev), interpolation="nearest")
        axes[1, j].set_title(f"caustic_k = {kk}, {filt} filter ({ev:+.1f} EV)", fontsize=8)
    fig.suptitle("The caustic map: small k is sharp and noisy, large k smooth and blurred; the cone filter "
                 "sharpens", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "14_caustic.png", dpi=100)
    plt.close(fig)

    # ---- 5. the photon records ----
    from raylab.bench.knn import bench_knn
    n_pts, n_q = (100_000, 10_000) if fast else (200_000, 20_000)
    b = bench_knn(n_points=n_pts, n_queries=n_q, k=50, reps=2 if fast else 3, seed=args.seed, progress=None)
    print(f"§14 claim 5: the photon records, {n_pts} photons on the Cornell box's walls, {n_q} gathers of k = 50 "
          f"(one thread); balance {b['build_s']:.3f} s (cKDTree {b['ckdtree_build_s']:.3f} s), k-NN "
          f"{b['knn_qps'] / 1e3:.0f} k queries/s (cKDTree {b['ckdtree_qps'] / 1e3:.0f} k)")
    for lname, row in b["layouts"].items():
        print(f"  {lname:9s} {row['bytes']:3d} bytes/photon, {row['MB']:5.1f} MB, gather {row['gather_qps'] / 1e3:6.1f} k "
              f"queries/s ({row['speed_vs_float32']:.2f}x float32), estimate error vs float32: mean "
              f"{row['rel_err_mean']:.1e}, max {row['rel_err_max']:.1e}")
    # the bytes are the layouts' definition; the compressed estimates' mean error is at most 2.1e-4 (seeds 1-3);
    # the gather speeds are printed only: they are one-thread timings on a shared machine
    assert [b["layouts"][m]["bytes"] for m in ("float32", "jensen20", "normal24")] == [40, 20, 24], b["layouts"]
    assert b["layouts"]["float32"]["rel_err_max"] == 0.0
    assert all(row["rel_err_mean"] < 1e-3 for row in b["layouts"].values()), "compressed photons should be accurate"
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.2))
    names = list(b["layouts"])
    axes[0].bar(names, [b["layouts"][m]["bytes"] for m in names], color="tab:blue")
    axes[0].set_title("bytes per photon", fontsize=9)
    axes[1].bar(names, [b["layouts"][m]["gather_qps"] / 1e3 for m in names], color="tab:green")
    axes[1].set_title(f"gather, k queries/s (k=50, {n_pts // 1000} k photons)", fontsize=9)
    axes[2].bar(names, [max(b["layouts"][m]["rel_err_mean"], 1e-9) for m in names], color="tab:red")
    axes[2].set_yscale("log")
    axes[2].set_title("mean relative error of the estimate vs float32", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "14_layouts.png", dpi=100)
    plt.close(fig)
    print(f"  wrote {', '.join(str(out / f'14_{s}.png') for s in ('photons', 'kdtree', 'final_gather', 'caustic', 'layouts'))}")


if __name__ == "__main__":
    main()
