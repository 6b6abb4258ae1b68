"""Precision far from the unit scale: the Cornell box scaled and moved, rendered by every method.

Floating-point error grows with the coordinates' magnitude, not with the scene's size, so a
small scene far from the origin is where self-intersection and shadow-ray leaks show (lecture
§4, issue 13). :func:`scaled_cbox` writes ``cbox.xml`` (the shared Mitsuba scene) with every
shape scaled by ``scale`` and moved by ``offset`` along each axis, the camera moved with it (a
camera transform may not scale) and its clip distances scaled; :func:`precision_grid` renders
it on the grid of scales × offsets with one seed and reports each image mean over the unit
box's at the same seed, with a standard error of that ratio.

    python benchmarks/bench_precision.py            # the whole grid, every radiance method

The same seed makes the scaled and the unit render share their random numbers, so a ratio
differs from 1 only by what rounding changes: a decision (a Russian-roulette draw, a photon's
kd-tree cell) that flips, or light lost to a leak or an occluded shadow ray. The standard error
(:func:`ratio_se`) is the bound on the first kind, from the render's own error estimate.
"""
import math
import pathlib
import shutil
import tempfile

SCALES = (1e-5, 1e-3, 1.0, 1e3)
OFFSETS = (0.0, 1e3, 1e5, 1e7)


def cbox_path():
    """``cbox.xml`` of the shared scenes, or None when the shared folder is absent."""
    from raylab.bench.references import shared_dir
    p = pathlib.Path(shared_dir()) / "scenes" / "cbox.xml"
    return p if p.exists() else None


def scaled_cbox(dst_dir, scale, offset, src=None):
    """Write ``cbox.xml`` scaled by ``scale`` and moved by ``offset`` on each axis into ``dst_dir``
    (with the mesh it includes) and return its path."""
    src = pathlib.Path(src or cbox_path())
    text = src.read_text()
    head, sep, rest = text.partition("</sensor>")
    for old, new in (('origin="0, 0, 3.94"', f'origin="{offset}, {offset}, {3.94 * scale + offset}"'),
                     ('target="0, 0, 0"', f'target="{offset}, {offset}, {offset}"'),
                     ('<string name="fov_axis" value="x"/>',
                      f'<string name="fov_axis" value="x"/><float name="near_clip" value="{0.01 * scale}"/>'
                      f'<float name="far_clip" value="{1e4 * scale}"/>')):
        if old not in head:
            raise ValueError(f"{src}: expected {old!r} in the sensor, the scaled box is built from it")
        head = head.replace(old, new)
    rest = rest.replace("</transform>", f'<scale value="{scale}"/>'
                                        f'<translate x="{offset}" y="{offset}" z="{offset}"/></transform>')
    dst = pathlib.Path(dst_dir)
    dst.mkdir(parents=True, exist_ok=True)
    shutil.copy(src.parent / "cube_unit.obj", dst / "cube_unit.obj")
    out = dst / "cbox.xml"
    out.write_text(head + sep + rest)
    return out


def ratio_se(res, base):
    """Standard error of mean(res) / mean(base) from the two renders' own errors, as if they were
    independent — an upper bound for renders that share their random numbers."""
    from raylab.testing.stats import image_mean_and_se
    (m, s), (mb, sb) = image_mean_and_se(res.image, res.stderr), image_mean_and_se(base.image, base.stderr)
    return (m / mb) * math.hypot(s / m, sb / mb) if m > 0 and mb > 0 else math.inf


def precision_grid(integrators, scales=SCALES, offsets=OFFSETS, size=32, spp=32, seed=1, src=None, progress=None,
                   cells=None):
    """Render the scaled box for every (integrator, scale, offset): ``{integrator: {(scale,
    offset): (ratio, se)}}``, the ratio of the image mean to the unscaled box's.

    ``spp`` means samples per pixel, or iterations for an iterative method. ``cells`` picks some
    (scale, offset) pairs of the grid (default all). ``progress`` is called with (integrator,
    scale, offset, ratio, se) after each render.
    """
    from raylab.render import render
    src = src or cbox_path()
    if src is None:
        raise FileNotFoundError("the precision grid is built from shared/scenes/cbox.xml, which was not found")
    kw = dict(spp=spp, width=size, height=size, seed=seed, progress=False)
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        keys = cells if cells is not None else [(s, o) for s in scales for o in offsets]
        paths = {(s, o): scaled_cbox(pathlib.Path(tmp) / f"s{s:g}_o{o:g}", s, o, src) for s, o in keys}
        for integ in integrators:
            base = render(str(src), integrator=integ, **kw)
            mb = base.image.mean()
            out[integ] = {}
            for key, path in paths.items():
                res = render(str(path), integrator=integ, **kw)
                ratio = res.image.mean() / mb if mb > 0 else math.nan
                out[integ][key] = (ratio, ratio_se(res, base))
                if progress:
                    progress(integ, *key, *out[integ][key])
    return out


def grid_markdown(grid, scales=SCALES, offsets=OFFSETS, z_max=5.0, tol=0.02):
    """The grid as Markdown tables, one per integrator: the ratio in each cell, marked ✗ where it
    is off by more than ``tol`` and more than ``z_max`` standard errors."""
    lines = []
    for integ, cells in grid.items():
        lines += [f"**{integ}** (image mean / unit box's)", "",
                  "| scale \\ offset | " + " | ".join(f"{o:g}" for o in offsets) + " |",
                  "|---|" + "---|" * len(offsets)]
        for s in scales:
            row = []
            for o in offsets:
                r, se = cells[(s, o)]
                bad = abs(r - 1.0) > max(tol, z_max * se)
                row.append(f"{r:.4f}{' ✗' if bad else ''}")
            lines.append(f"| {s:g} | " + " | ".join(row) + " |")
        lines.append("")
    return "\n".join(lines)
