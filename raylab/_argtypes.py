"""Argument types and the one-line-error parser shared by ``raylab`` and its benchmark commands.

Every bad argument is one line on stderr, ``PROG: error: MESSAGE (see 'PROG --help')``, and exit
status 2 (argparse's own convention), never the usage block.
"""
import argparse
import math


class OneLineParser(argparse.ArgumentParser):
    """argparse with one-line errors (the usage is a ``--help`` away)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _int_at_least(s, lo, what):
    try:
        v = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {s!r}") from None
    if v < lo:
        raise argparse.ArgumentTypeError(f"expected {what}, got {s!r}")
    return v


def positive_int(s):
    return _int_at_least(s, 1, "a positive integer")


def nonneg_int(s):
    return _int_at_least(s, 0, "a non-negative integer")


def depth(s):
    try:
        v = int(s)
    except ValueError:
        v = 0
    if v < -1 or v == 0:
        raise argparse.ArgumentTypeError(f"expected -1 (unlimited) or a positive integer, got {s!r}")
    return v


def positive_float(s):
    try:
        v = float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {s!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {s!r}")
    return v
