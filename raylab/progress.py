"""The render progress bar: samples done, rate, ETA and the current error estimate.

A thin wrapper over ``tqdm`` that knows the three stopping rules of :func:`raylab.render.render`
and turns each into a projected total, so tqdm's ETA means something in every mode:

* a sample count: the total is known;
* a time budget: total ≈ rate × budget;
* a target relative error: the error of a Monte Carlo mean falls as 1/√N (lecture §9,
  σ = sqrt(D/n)), so total ≈ N · (error / target)².

When several rules are given the smallest projection wins, as the renderer stops at the first
rule met. The postfix shows the mean samples per pixel and the current mean relative standard
error (see ``raylab.render.mean_relative_error``). ``quiet=True`` prints nothing (scripts, tests).
"""
import math
import sys

from tqdm import tqdm


class Progress:
    """Progress of one render.

    Parameters
    ----------
    n_pixels : int
        Pixels in the image (to show samples per pixel).
    total : int, optional
        Total samples when the render stops at a sample count.
    time_budget : float, optional
        Seconds of rendering when it stops at a time budget.
    rel_error : float, optional
        Target relative error when it stops at one.
    quiet : bool
        Print nothing.
    desc : str
        Label in front of the bar.
    file : file-like, optional
        Where to draw (default ``sys.stderr``).
    """

    def __init__(self, n_pixels, total=None, time_budget=None, rel_error=None, quiet=False, desc="render",
                 file=None):
        self.n_pixels = max(int(n_pixels), 1)
        self.total = total
        self.time_budget = time_budget
        self.rel_error = rel_error
        self.quiet = bool(quiet)
        self.samples = 0
        self._bar = None
        if not self.quiet:
            self._bar = tqdm(total=total, desc=desc, unit="spl", unit_scale=True, dynamic_ncols=True,
                             file=file if file is not None else sys.stderr, leave=True,
                             bar_format="{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} "
                                        "[{elapsed}<{remaining}, {rate_fmt}{postfix}]")

    def projected_total(self, samples, elapsed, err=None):
        """Total samples the render will have taken when it stops (see the module docstring)."""
        guesses = []
        if self.total is not None:
            guesses.append(self.total)
        if self.time_budget is not None and elapsed > 0 and samples > 0:
            guesses.append(samples / elapsed * self.time_budget)
        if self.rel_error is not None and err is not None and math.isfinite(err) and err > 0 and samples > 0:
            guesses.append(samples * max(err / self.rel_error, 1.0) ** 2)
        if not guesses:
            return None
        return max(int(math.ceil(min(guesses))), samples)

    def update(self, samples, elapsed, err=None):
        """Report the running totals: ``samples`` taken so far, ``elapsed`` render seconds, ``err``
        the current mean relative standard error (or None when not yet defined)."""
        delta = int(samples) - self.samples
        self.samples = int(samples)
        if self._bar is None:
            return
        total = self.projected_total(samples, elapsed, err)
        if total is not None:
            self._bar.total = total
        post = f"spp={samples / self.n_pixels:.1f}"
        if err is not None and math.isfinite(err):
            post += f", err={100.0 * err:.2f}%"
        self._bar.set_postfix_str(post, refresh=False)
        self._bar.update(delta)

    def note(self, text):
        """Show ``text`` after the bar until the next :meth:`update` (e.g. "compiling kernels")."""
        if self._bar is not None:
            self._bar.set_postfix_str(text, refresh=True)

    def close(self):
        """Finish the bar (it stays on screen)."""
        if self._bar is not None:
            if self.total is None:          # stopped by time or error: what was done is 100 %
                self._bar.total = max(self.samples, 1)
            self._bar.close()
            self._bar = None

    def discard(self):
        """Close the bar and erase its line (the render failed: the error line stands alone)."""
        if self._bar is not None:
            self._bar.leave = False
            self._bar.close()
            self._bar = None

    def __enter__(self):
        return self

    def __exit__(self, exc_type, *exc):
        if exc_type is not None and not issubclass(exc_type, KeyboardInterrupt):
            self.discard()
        self.close()
        return False
