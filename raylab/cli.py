"""The ``raylab`` command line (also ``python -m raylab``).

::

    raylab render SCENE -o OUT [--integrator NAME] [--spp N | --time SECONDS | --rel-error E]
                  [--seed S] [--threads T] [--width W] [--height H] [--max-depth D]
                  [--rr-depth R] [--sampler NAME] [--adaptive] [--stderr-out FILE]
                  [--opt KEY=VALUE ...] [--quiet]
    raylab scenes                 built-in scene names
    raylab info SCENE             what a scene contains
    raylab integrators            registered integrators
    raylab --version

SCENE is a built-in name (``raylab scenes``) or a Mitsuba 3 XML file; the output format follows
OUT's suffix (``raylab.image.write_image``: .exr, .pfm, .npy linear; .png tone-mapped sRGB).
Every error is one line on stderr and a non-zero exit status (2 for bad arguments, 1 for a
scene, integrator or file that does not work), never a traceback. Outputs are checked before
rendering (the folder must take a new file, ``--stderr-out`` must differ from ``-o``, the film
must fit in memory) and written atomically, so a failed render changes no file. On a cold
kernel cache ``render`` first prints ``raylab: compiling kernels (first run only, about N s)…``.

Each subcommand is a function ``add_parser(subparsers)`` that registers its parser and sets
``func``; :data:`SUBCOMMANDS` lists them, so a new subcommand is one entry there.
"""
import argparse
import math
import os
import pathlib
import sys
import warnings

import raylab
from raylab._argtypes import OneLineParser, depth, nonneg_int, positive_float, positive_int
from raylab.bench import cli as bench_cli


class CLIError(Exception):
    """A user error found by the CLI itself (exit status 1)."""


_Parser = OneLineParser
_positive_int = positive_int
_nonneg_int = nonneg_int
_depth = depth
_positive_float = positive_float


def _option(s):
    key, sep, value = s.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {s!r}")
    value = value.strip()
    low = value.lower()
    if low in ("true", "yes", "on"):
        parsed = True
    elif low in ("false", "no", "off"):
        parsed = False
    else:
        try:
            parsed = int(value)
        except ValueError:
            try:
                parsed = float(value)
            except ValueError:
                parsed = value
    return key.strip().replace("-", "_"), parsed


def _check_writable(path, what):
    """Refuse an output that cannot be written, before anything is rendered: a directory, a
    missing folder, an unknown suffix, or a folder where a file cannot be created (probed by
    creating and removing a temporary file there, which also catches read-only file systems and
    root's writes that ``os.access`` would allow)."""
    import tempfile
    p = pathlib.Path(path)
    parent = p.parent if str(p.parent) else pathlib.Path(".")
    if p.is_dir():
        raise CLIError(f"cannot write {what} {str(p)!r}: it is a directory; expected a file name")
    from raylab.image import SUFFIXES
    if p.suffix.lower() not in SUFFIXES:
        raise CLIError(f"cannot write {what} {str(p)!r}: unknown image format {p.suffix or '(no suffix)'!r}; "
                       f"expected one of {', '.join(SUFFIXES)}")
    if not parent.is_dir():
        kind = "is not a folder" if parent.exists() else "does not exist"
        raise CLIError(f"cannot write {what} {str(p)!r}: folder {str(parent)!r} {kind}")
    if p.exists() and not os.access(p, os.W_OK):
        raise CLIError(f"cannot write {what} {str(p)!r}: permission denied")
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".probe", dir=parent)
    except OSError as e:
        raise CLIError(f"cannot write {what} {str(p)!r}: cannot create a file in {str(parent)!r} "
                       f"({e.strerror or e})") from None
    os.close(fd)
    os.unlink(probe)


def _same_file(a, b):
    """True when paths ``a`` and ``b`` name the same file (existing or not)."""
    try:
        if os.path.exists(a) and os.path.exists(b):
            return os.path.samefile(a, b)
    except OSError:
        pass
    return os.path.realpath(a) == os.path.realpath(b)


class _one_line_warnings(warnings.catch_warnings):
    """Print each warning of a block (scene loader, clip planes, non-finite samples) as one
    ``raylab: warning: ...`` line on stderr when it is issued (a warning about the camera comes
    before the render, not after it)."""

    def __enter__(self):
        out = super().__enter__()
        warnings.simplefilter("always")
        warnings.showwarning = _show_warning
        return out


def _show_warning(message, category, filename, lineno, file=None, line=None):
    text = str(message).strip()
    print(f"raylab: warning: {text.splitlines()[0] if text else category.__name__}", file=sys.stderr, flush=True)


# ---- render ----

def _render_on_dask(args, opts):
    """``raylab render --dask ADDRESS``: the render split into tasks (raylab.cluster)."""
    from raylab import cluster
    from raylab.image import write_image
    if args.time or args.rel_error or args.adaptive:
        raise CLIError("--dask splits a render into sample ranges: give --spp N, not --time, --rel-error or "
                       "--adaptive")
    kw = {k: v for k, v in dict(width=args.width, height=args.height, max_depth=args.max_depth,
                                rr_depth=args.rr_depth, threads=args.threads).items() if v is not None}
    with _one_line_warnings():
        try:
            res = cluster.render(args.scene, integrator=args.integrator, spp=args.spp, seed=args.seed,
                                 dask=args.dask, tasks=args.dask_tasks, sampler=args.sampler, **kw, **opts)
        except (OSError, TimeoutError) as e:
            raise CLIError(f"--dask {args.dask}: cannot reach the scheduler ({e})") from None
    write_image(args.output, res.image)
    if args.stderr_out:
        write_image(args.stderr_out, res.stderr)
    if not args.quiet:
        how = "sample ranges" if res.mode == "samples" else "independent runs"
        print(f"wrote {args.output}: {args.integrator}, {res.samples:,} samples in {res.tasks} tasks ({how}) on "
              f"{args.dask}, {res.wall:.2f} s wall")
    return 0


def add_render_parser(subparsers):
    p = subparsers.add_parser("render", help="render a scene to an image",
                              description="Render SCENE (a built-in name or a Mitsuba XML file) progressively "
                                          "and write the mean image to OUT (format by suffix).")
    p.add_argument("scene", metavar="SCENE", help="built-in scene name (raylab scenes) or Mitsuba XML path")
    p.add_argument("-o", "--output", metavar="OUT", required=True,
                   help="output image: .exr/.pfm/.npy (linear) or .png (tone-mapped sRGB)")
    p.add_argument("--integrator", default="pt-mis", metavar="NAME", help="integrator (raylab integrators); "
                   "default pt-mis")
    stop = p.add_mutually_exclusive_group()
    stop.add_argument("--spp", type=_positive_int, metavar="N", help="samples per pixel (default: the scene's); "
                      "iterations for an iterative integrator (raylab integrators says what one is)")
    stop.add_argument("--time", type=_positive_float, metavar="SECONDS", help="render for this long")
    stop.add_argument("--rel-error", type=_positive_float, metavar="E",
                      help="until the mean relative standard error is below E (e.g. 0.01)")
    p.add_argument("--seed", type=_nonneg_int, default=0, metavar="S", help="random seed (default 0)")
    p.add_argument("--threads", type=_positive_int, metavar="T", help="threads (default: all cores)")
    p.add_argument("--width", type=_positive_int, metavar="W", help="image width (keeps the field of view)")
    p.add_argument("--height", type=_positive_int, metavar="H", help="image height (keeps the field of view)")
    p.add_argument("--max-depth", type=_depth, metavar="D", help="maximum path segments, -1 unlimited")
    p.add_argument("--rr-depth", type=_positive_int, metavar="R", help="depth where Russian roulette starts")
    p.add_argument("--sampler", default="independent", metavar="NAME",
                   help="independent (default), stratified, halton or sobol")
    p.add_argument("--adaptive", action="store_true", help="spend samples where the relative error is high")
    p.add_argument("--stderr-out", metavar="FILE", help="also write the standard-error image")
    p.add_argument("--opt", type=_option, action="append", default=[], metavar="KEY=VALUE",
                   help="integrator option, e.g. --opt distance=0.5 for ao (repeatable)")
    p.add_argument("--dask", metavar="ADDRESS", help="split the samples into tasks on this Dask scheduler "
                   "(needs the 'distributed' package; give --spp; raylab.cluster says how methods split)")
    p.add_argument("--dask-tasks", type=_positive_int, metavar="N", help="tasks for --dask (default: 2 per worker thread)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    p.set_defaults(func=cmd_render)
    return p


def cmd_render(args):
    from raylab.image import write_image
    from raylab.render import render
    _check_writable(args.output, "output")
    if args.stderr_out:
        if _same_file(args.output, args.stderr_out):
            raise CLIError(f"--stderr-out {args.stderr_out!r} names the same file as -o {args.output!r}; "
                           "expected two different files (the standard-error image would replace the render)")
        _check_writable(args.stderr_out, "stderr image")
    opts = dict(args.opt)
    if args.dask:
        return _render_on_dask(args, opts)
    elif args.dask_tasks:
        raise CLIError("--dask-tasks needs --dask ADDRESS")
    with _one_line_warnings():
        result = render(args.scene, integrator=args.integrator, spp=args.spp, time=args.time,
                        rel_error=args.rel_error, seed=args.seed, threads=args.threads, width=args.width,
                        height=args.height, max_depth=args.max_depth, rr_depth=args.rr_depth,
                        sampler=args.sampler, adaptive=args.adaptive, progress=not args.quiet, **opts)
    write_image(args.output, result.image)
    if args.stderr_out:
        write_image(args.stderr_out, result.stderr)
    if not args.quiet:
        s = result.settings
        rate = result.samples / result.elapsed if result.elapsed > 0 else math.inf
        err = f", mean rel. error {100 * result.rel_error:.2f}%" if math.isfinite(result.rel_error) else ""
        work = (f"{result.iterations} iterations" if result.iterations else
                f"{result.samples / (s['width'] * s['height']):.1f} spp")
        print(f"wrote {args.output}: {s['width']}x{s['height']} {result.integrator}, "
              f"{work}, {result.samples:,} samples in "
              f"{result.elapsed:.2f} s ({rate / 1e6:.3f} M samples/s, {s['threads']} threads), "
              f"compile/cache {result.compile_time:.2f} s{err}")
        if args.stderr_out:
            print(f"wrote {args.stderr_out}: standard error")
    return 0


# ---- scenes, info, integrators ----

def add_scenes_parser(subparsers):
    p = subparsers.add_parser("scenes", help="list the built-in scenes",
                              description="List the built-in scene names (usable as SCENE).")
    p.set_defaults(func=cmd_scenes)
    return p


def cmd_scenes(args):
    from raylab.scene import builtin_names
    for name in builtin_names():
        print(name)
    return 0


def add_info_parser(subparsers):
    p = subparsers.add_parser("info", help="describe a scene",
                              description="Load SCENE and print its camera, geometry, materials, lights "
                                          "and the features integrators specialise on.")
    p.add_argument("scene", metavar="SCENE", help="built-in scene name or Mitsuba XML path")
    p.set_defaults(func=cmd_info)
    return p


def cmd_info(args):
    from raylab.integrators.common import scene_features
    from raylab.scene import format_info, load, scene_info
    with _one_line_warnings():
        frozen = load(args.scene)
    print(format_info(scene_info(frozen)))
    feats = scene_features(frozen)
    flags = [k for k, v in feats.items() if isinstance(v, bool) and v]
    print(f"integrator features: {', '.join(flags) if flags else 'none'}")
    return 0


def add_integrators_parser(subparsers):
    p = subparsers.add_parser("integrators", help="list the integrators",
                              description="List the registered integrators (usable with --integrator).")
    p.set_defaults(func=cmd_integrators)
    return p


def cmd_integrators(args):
    from raylab.integrators import registry
    names = registry.names()
    width = max(len(n) for n in names) if names else 0
    for name in names:
        integ = registry.get(name)
        kind = "unbiased" if integ.unbiased else "biased  "
        spp = f" [--spp counts {integ.spp_means}]" if integ.kind != "pixel" else ""
        print(f"{name:<{width}}  {kind}  {integ.description}{spp}")
    return 0


SUBCOMMANDS = [
    add_render_parser,
    add_scenes_parser,
    add_info_parser,
    add_integrators_parser,
    bench_cli.add_parser,
    bench_cli.add_accel_parser,
    bench_cli.add_knn_parser,
    bench_cli.add_ic_parser,
]
"""``add_parser(subparsers)`` functions of the subcommands, in ``--help`` order."""


def build_parser():
    """The ``raylab`` argument parser with every subcommand of :data:`SUBCOMMANDS`."""
    parser = _Parser(prog="raylab", description="raylab: the ray-tracing methods of the lecture "
                     "'Methods for computing the illumination integral based on ray tracing'.")
    parser.add_argument("--version", action="version", version=f"raylab {raylab.__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for add in SUBCOMMANDS:
        add(sub)
    return parser


def main(argv=None):
    """Run the CLI on ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --help, --version and argument errors (already printed)
        return e.code if isinstance(e.code, int) else (0 if e.code is None else 2)
    if getattr(args, "func", None) is None:
        parser.print_help(sys.stderr)
        return 2
    from raylab.scene import SceneError
    try:
        return int(args.func(args) or 0)
    except (CLIError, SceneError, ValueError, OSError) as e:
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        if isinstance(e, OSError) and e.filename and str(e.filename) not in msg:
            msg = f"{msg}: {e.filename}"
        print(f"raylab {args.command}: error: {msg}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"raylab {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
