"""Timing a literal version against its fast kernel: best of several runs, so one noisy run does not count."""
import time


def best_time(fn, repeat=3):
    """Best wall-clock seconds of ``repeat`` calls of ``fn()`` (time.perf_counter), and fn's last result."""
    best, res = float("inf"), None
    for _ in range(max(1, int(repeat))):
        t0 = time.perf_counter()
        res = fn()
        best = min(best, time.perf_counter() - t0)
    return best, res


def speed_ratio(literal, fast, repeat=3, warmup=True):
    """``(t_literal, t_fast, t_literal / t_fast, literal result, fast result)``, best of ``repeat`` each.

    ``fast`` is called once before the timing when ``warmup`` (Numba compiles or loads its cache
    on the first call).
    """
    if warmup:
        fast()
    tl, rl = best_time(literal, repeat)
    tf, rf = best_time(fast, repeat)
    return tl, tf, tl / tf, rl, rf


def on_the_slide(title, lines):
    """Print an "On the slide" box: what the slide says, what is right, and how the code shows it."""
    inner = max(len(title) + 17, *(len(s) for s in lines)) + 2
    print("  ┌─ On the slide: " + title + " " + "─" * (inner - len(title) - 17) + "┐")
    for s in lines:
        print("  │ " + s.ljust(inner - 1) + "│")
    print("  └" + "─" * inner + "┘")
