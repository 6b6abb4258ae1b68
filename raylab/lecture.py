"""The shared start of every ``lectures/NN_*.py`` script.

Each lecture takes the same arguments — ``--out DIR`` (default: the repository's ``figures/``),
``--seed S`` and ``--fast`` (the quick mode ``tests/test_lectures.py`` runs) — and draws with a
non-interactive matplotlib, so scripts run the same on a laptop, a server and in CI.

The scripts are also notebooks (jupytext's percent format, ``# %%`` cells): run inside Jupyter,
``lecture_args`` ignores the kernel's own command line and takes the defaults, with
``--fast`` unless the environment sets ``RAYLAB_LECTURE_FULL=1``.
"""
import argparse
import os
import pathlib
import sys


def lecture_args(description, argv=None, default_out="figures", seed_help="sampler seed",
                 fast_help="small images (seconds)", extra=()):
    """Parse a lecture's arguments and prepare its output folder.

    Parameters
    ----------
    description : the script's one-line summary (``--help``).
    argv : argument list (default ``sys.argv[1:]``).
    default_out : the ``--out`` default, normally ``<repo>/figures``.
    extra : ``(flag, kwargs)`` pairs of further ``add_argument`` calls.

    Returns
    -------
    (args, out, plt)
        Parsed arguments, the output folder (created) and ``matplotlib.pyplot`` on the Agg backend.
    """
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--out", default=str(default_out), help="output folder (default figures/)")
    ap.add_argument("--seed", type=int, default=0, help=seed_help)
    ap.add_argument("--fast", action="store_true", help=fast_help)
    for flag, kwargs in extra:
        ap.add_argument(flag, **kwargs)
    in_notebook = argv is None and "ipykernel" in sys.modules
    if in_notebook:
        argv = [] if os.environ.get("RAYLAB_LECTURE_FULL") == "1" else ["--fast"]
    args = ap.parse_args(argv)
    import matplotlib
    if not in_notebook:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    return args, out, plt
