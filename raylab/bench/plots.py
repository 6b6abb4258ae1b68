"""Figures and tables of a benchmark: error against time, equal-time image grids, efficiency."""
import csv
import json
import math
import pathlib

import numpy as np


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def machine_label():
    """Cores and CPU model of this machine, for the figures (timings are only comparable on one)."""
    import os
    model = ""
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{os.cpu_count()} cores, {model or 'unknown CPU'}"


def plot_error_vs_time(result, path, scene):
    """Log-log relative RMSE (√relMSE) against render seconds, one curve per integrator, the
    −1/2 slope every unbiased Monte Carlo method should follow, and the reference's error floor."""
    plt = _plt()
    rows = [r for r in result.table() if r["scene"] == scene and np.isfinite(r["relmse"])]
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for integ in sorted({r["integrator"] for r in rows}):
        rs = sorted((r for r in rows if r["integrator"] == integ), key=lambda r: r["time"])
        t = np.array([r["time"] for r in rs])
        e = np.sqrt([r["relmse"] for r in rs])
        ax.loglog(t, e, "o-", label=integ)
    if rows:
        t_all = np.array([r["time"] for r in rows])
        e_all = np.sqrt([r["relmse"] for r in rows])
        t0, e0 = t_all.min(), np.median(e_all[t_all == t_all.min()])
        ts = np.geomspace(t0, t_all.max(), 16)
        ax.loglog(ts, e0 * (ts / t0) ** -0.5, "k--", lw=1, label="slope −1/2")
        ref = result.references.get(scene)
        if ref is not None:
            ax.axhline(math.sqrt(ref.floor), color="gray", lw=1, ls=":", label="reference noise floor")
    from matplotlib.ticker import NullFormatter
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("render time [s] (compile time excluded)")
    ax.set_ylabel("relative RMSE  √relMSE")
    ax.set_title(f"error vs time: {pathlib.Path(scene).stem}\n{machine_label()}", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_image_grid(result, path, scene, budget_label=None, crop=None):
    """The reference and each integrator's image at one budget, each with a zoomed crop.

    ``crop`` is (y0, y1, x0, x1); by default the 1/4-size window where the reference varies most."""
    from raylab.image import tonemap_srgb
    plt = _plt()
    items = {k: v for k, v in result.images.items() if k[0] == scene}
    if not items:
        return None
    labels = sorted({k[2] for k in items})
    budget_label = budget_label or labels[-1]
    integs = sorted({k[1] for k in items if k[2] == budget_label})
    ref = result.references.get(scene)
    panels = ([("reference", ref.image)] if ref is not None else []) + \
        [(i, items[(scene, i, budget_label)]) for i in integs]
    h, w = panels[0][1].shape[:2]
    if crop is None:
        if ref is not None:   # where the methods differ most from the truth
            score = sum(((img - ref.image) ** 2 / (ref.image ** 2 + 0.01)).mean(-1) for _, img in panels[1:])
        else:                 # where the image has the most structure
            score = np.abs(np.gradient(np.log1p(np.maximum(panels[0][1].mean(-1), 0)))[0])
        y0, x0 = _best_window(score, h // 4, w // 4)
        crop = (y0, y0 + h // 4, x0, x0 + w // 4)
    fig, axes = plt.subplots(2, len(panels), figsize=(2.6 * len(panels), 5.2), squeeze=False)
    for j, (name, img) in enumerate(panels):
        axes[0, j].imshow(tonemap_srgb(img))
        y0, y1, x0, x1 = crop
        axes[0, j].add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec="yellow", lw=1))
        axes[1, j].imshow(tonemap_srgb(img[y0:y1, x0:x1]), interpolation="nearest")
        axes[0, j].set_title(name, fontsize=9)
        for a in axes[:, j]:
            a.set_xticks([]), a.set_yticks([])
    fig.suptitle(f"{pathlib.Path(scene).stem}, equal budget {budget_label}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _best_window(score, wh, ww):
    """Top-left corner of the wh×ww window (on a half-window grid) with the largest total score."""
    best, arg = -1.0, (0, 0)
    for y0 in range(0, score.shape[0] - wh + 1, max(1, wh // 2)):
        for x0 in range(0, score.shape[1] - ww + 1, max(1, ww // 2)):
            v = float(np.sum(score[y0:y0 + wh, x0:x0 + ww]))
            if v > best:
                best, arg = v, (y0, x0)
    return arg


def efficiency_table(result):
    """Markdown table: per scene, integrator and budget, time, spp, relMSE, χ² and 1/(relMSE·t)
    (and the irradiance cache's records after the integrator's name)."""
    lines = ["| scene | integrator | budget | time [s] | spp | Msamples/s | Mrays/s | relMSE | mean σ/μ | MSE/σ² | efficiency 1/(relMSE·t) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(result.table(), key=lambda r: (r["scene"], r["integrator"], r["budget_kind"], r["budget"])):
        spread = f" ± {r['relmse_std']:.1e}" if r["seeds"] > 1 else ""
        records = f" ({r['records']:.0f} records)" if "records" in r else ""
        lines.append(f"| {pathlib.Path(r['scene']).stem} | {r['integrator']}{records} | {r['budget_kind']}={r['budget']:g} "
                     f"| {r['time']:.3f} | {r['spp']:.1f} | {r['samples_per_s'] / 1e6:.2f} | {r['rays_per_s'] / 1e6:.2f} | {r['relmse']:.3e}{spread} "
                     f"| {r['mean_rel_se']:.3f} | {r['mse_over_var']:.2f} | {r['efficiency']:.3g} |")
    for p in result.peers:
        lines.append(f"| {pathlib.Path(p['scene']).stem} | {p['peer']} | spp={p['spp']} | {p['time']:.3f} | {p['spp']} "
                     f"| {p['samples_per_s'] / 1e6:.2f} | | {p['relmse']:.3e} | | | "
                     f"{1.0 / (p['relmse'] * p['time']) if p['relmse'] > 0 else float('nan'):.3g} |")
    return "\n".join(lines)


def write_outputs(result, out_dir, prefix="bench"):
    """Write ``prefix.csv``, ``prefix.json``, ``prefix_efficiency.md`` and the figures; return the paths."""
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    keys = sorted({k for p in result.points for k in p})
    with open(out / f"{prefix}.csv", "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=keys)
        wr.writeheader()
        wr.writerows(result.points)
    paths.append(out / f"{prefix}.csv")
    (out / f"{prefix}.json").write_text(json.dumps({"points": result.points, "table": result.table(),
                                                    "peers": result.peers}, indent=1, default=float))
    paths.append(out / f"{prefix}.json")
    (out / f"{prefix}_efficiency.md").write_text(efficiency_table(result) + "\n")
    paths.append(out / f"{prefix}_efficiency.md")
    for scene in result.references:
        stem = pathlib.Path(scene).stem.replace("-", "_")
        paths.append(plot_error_vs_time(result, out / f"{prefix}_{stem}_error_vs_time.png", scene))
        grid = plot_image_grid(result, out / f"{prefix}_{stem}_grid.png", scene)
        if grid is not None:
            paths.append(grid)
    return paths
