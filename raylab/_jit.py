"""The one place raylab configures Numba.

Every kernel is compiled with ``cache=True`` so a second process loads machine code from the
cache folder ``CACHE_DIR`` instead of recompiling (see ``_cache_dir``); ``error_model="numpy"``
makes 1/0 give inf instead of raising (kernels check for it explicitly), and ``fastmath`` stays
off because it would delete the NaN/Inf checks the renderer relies on.

Kernels that take the ``SceneArrays`` tuple and allocate nothing are compiled with
``@njit(_nrt=False)``: with the Numba runtime on, every call increments and decrements the
reference counts of all ~30 arrays in the tuple, which measured as most of the time of a BVH
ray query (949 ns -> 183 ns per ray without it). Such a kernel cannot create arrays; the
vectorised ``*_batch`` entry points that do stay on plain ``@njit``.

Python's cyclic garbage collector is paused while Numba compiles (:class:`_GCPausedWhileCompiling`):
typing and lowering allocate millions of objects, and the collections they set off took a fifth
to a quarter of a cold start.

``NUMBA_DISABLE_JIT=1`` turns every kernel into plain Python for debugging; each jitted
function keeps its ``.py_func`` so tests can compare the two.
"""
import concurrent.futures
import functools
import gc
import hashlib
import os
import pathlib

import numba
import numpy as np
from numba.core import event as _numba_event

from raylab.core.intrinsics import fetch_add


def _source_digest():
    """Hash of every raylab source file: the key of this version's kernel cache."""
    root = pathlib.Path(__file__).resolve().parent
    h = hashlib.sha1()
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _cache_dir():
    """``$RAYLAB_CACHE_DIR``, else ``$NUMBA_CACHE_DIR``, else ``~/.cache/raylab/numba``, each
    followed by ``raylab-<source hash>``."""
    base = os.environ.get("RAYLAB_CACHE_DIR") or os.environ.get("NUMBA_CACHE_DIR")
    if not base:
        xdg = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        base = os.path.join(xdg, "raylab", "numba")
    return os.path.join(base, "raylab-" + _source_digest())


# Numba keys a cached function on its own file only: a kernel that inlined a function from
# another file keeps the stale machine code after that file changes (measured; it is documented
# Numba behaviour). A cache folder per version of the whole source tree makes every change of
# raylab recompile what it must. It must be set before the first kernel is decorated.
CACHE_DIR = _cache_dir()
numba.config.CACHE_DIR = CACHE_DIR

COLD_COMPILE_SECONDS = 20
"""What the first render costs in compiling when this machine has not measured it yet: the
compile of ``raylab render cornell`` (pt-mis, with the compile helper of ``raylab._prewarm``)
took 15–17 s on 2 cores, and twice that on a loaded machine; see :func:`cold_compile_estimate`."""


def _compile_record():
    return os.path.join(os.path.dirname(CACHE_DIR), "last_cold_compile_seconds")


def cold_compile_estimate():
    """Seconds the first-run line quotes: the last cold compile measured on this machine (any
    version of raylab, recorded by :func:`record_cold_compile`), else ``COLD_COMPILE_SECONDS``."""
    try:
        with open(_compile_record()) as fh:
            return max(1, round(float(fh.read().strip())))
    except (OSError, ValueError):
        return COLD_COMPILE_SECONDS


def record_cold_compile(seconds):
    """Remember how long a cold compile took (best effort: an unwritable cache folder is ignored)."""
    try:
        os.makedirs(os.path.dirname(_compile_record()), exist_ok=True)
        with open(_compile_record(), "w") as fh:
            fh.write(f"{float(seconds):.1f}\n")
    except OSError:
        pass


def cache_is_cold(dispatcher=None):
    """True when this source version's kernel cache does not hold ``dispatcher`` (a Numba
    dispatcher, e.g. an integrator's ``render_pass``), or holds nothing at all when it is None or
    its cache file cannot be located. Cheap: a few ``stat`` calls, nothing is compiled or loaded.
    """
    if not os.path.isdir(CACHE_DIR):
        return True
    cache = getattr(dispatcher, "_cache", None)
    index = getattr(getattr(cache, "_cache_file", None), "_index_path", None)
    if index is not None:
        return not os.path.exists(index)
    for _dirpath, _dirs, files in os.walk(CACHE_DIR):
        if any(f.endswith(".nbi") for f in files):
            return False
    return True


class _GCPausedWhileCompiling(_numba_event.Listener):
    """Turns Python's cyclic garbage collector off from the start of an outermost Numba compile
    to its end, and back on if it was on (nested compiles, one per callee, count as one; Numba
    compiles under one lock, so they never interleave).

    A cold compile of pt-mis on cornell allocates about 3.7 M objects; the collections they set
    off traverse everything that survived so far, again and again. Measured (32², 1 spp, fresh
    kernel cache, alternating runs): 40–48 s with the collector on, 33–34 s paused; peak memory
    850 MB against 400 MB, given back at the first collection after the compile. Raising the
    thresholds to (20000, 10, 10) gained half as much, and ``gc.freeze()`` nothing.
    """

    def __init__(self):
        self.depth = 0
        self.resume = False

    def on_start(self, event):
        if self.depth == 0:
            self.resume = gc.isenabled()
            gc.disable()
        self.depth += 1

    def on_end(self, event):
        self.depth -= 1
        if self.depth == 0 and self.resume:
            gc.enable()


_numba_event.register("numba:compile", _GCPausedWhileCompiling())


# no_cfunc_wrapper: Numba builds a C-ABI wrapper for every compiled function, used only when a
# dispatcher is passed as a first-class function value, which raylab never does; skipping it
# saves ~0.03 s per compiled function, 2–3 s of the Cornell box's cold compile (measured).
njit = functools.partial(numba.njit, cache=True, error_model="numpy", nogil=True, no_cfunc_wrapper=True)
"""Serial kernel: ``@njit`` or ``@njit(inline="always")``."""

pjit = functools.partial(numba.njit, cache=True, error_model="numpy", nogil=True, parallel=True,
                         no_cfunc_wrapper=True)
"""Parallel driver using ``numba.prange``; the number of threads is set by ``set_threads``."""


def set_threads(n=None):
    """Set the number of Numba threads (``--threads``); ``None`` means all cores."""
    if n is None:
        n = numba.config.NUMBA_NUM_THREADS
    n = int(n)
    if not 1 <= n <= numba.config.NUMBA_NUM_THREADS:
        raise ValueError(f"threads must be between 1 and {numba.config.NUMBA_NUM_THREADS}, got {n}")
    numba.set_num_threads(n)
    return n


_POOL = None


def block_size(n):
    """Items per block of :func:`parallel_blocks` over ``range(n)`` at the current settings."""
    chunk = numba.get_parallel_chunksize()
    return max(1, -(-n // numba.get_num_threads()) if chunk <= 0 else chunk)


def parallel_blocks(kernel, n, head, tail):
    """Run the work-queue kernel ``kernel(*head, counter, size, *tail)`` on
    ``numba.get_num_threads()`` threads (``--threads``) over ``range(n)`` in blocks of ``size``
    items, and return when all are done.

    The blocks are ``numba.get_parallel_chunksize()`` items long (the renderer's ``chunk``, one
    tile by default; 0: one block per thread). Every thread calls ``kernel`` once; the kernel
    takes block after block with :func:`take_block` on the shared ``counter`` (an atomic add)
    until none is left, so a thread that drew cheap pixels takes more of them. ``kernel`` must
    write only what its own items own (pixel rows of an accumulator): the result is then the
    same at any thread count and chunk size. It must be a ``nogil`` kernel (raylab's ``njit``),
    or the threads would take turns.

    This is the parallel loop ``prange`` would give, without the parallel-loop compile (about
    2 s of pt-mis's 28 s cold start, measured in alternating runs), and with a schedule that
    balances, which ``prange`` with ``set_parallel_chunksize`` did not (lecture 17). A queue
    served from Python, one kernel call per block, lost 5–10 % at one tile a block and 90 % at
    one pixel (threads waiting for the GIL between blocks); here Python is left once per thread
    and pass. If a thread raises, the error is raised here after every thread has finished.
    """
    global _POOL
    threads = numba.get_num_threads()
    size = block_size(n)
    counter = np.zeros(1, dtype=np.int64)
    workers = min(threads, -(-n // size))
    if workers <= 1:
        kernel(*head, counter, size, *tail)
        return
    if _POOL is None:
        _POOL = concurrent.futures.ThreadPoolExecutor(max_workers=max(1, numba.config.NUMBA_NUM_THREADS - 1),
                                                      thread_name_prefix="raylab")
    helpers = [_POOL.submit(kernel, *head, counter, size, *tail) for _ in range(workers - 1)]
    try:
        kernel(*head, counter, size, *tail)     # the calling thread is one of the workers
    finally:
        concurrent.futures.wait(helpers)
    for f in helpers:
        f.result()


def block_pass(kernel, doc):
    """A render pass (the registry's contract) that runs the work-queue kernel
    ``kernel(scene, cam, smp, params, pix, start, n, counter, size, acc_sum, acc_sq, acc_bad,
    acc_rays)`` over the listed pixels with :func:`parallel_blocks`; the compiled kernel is the
    pass's ``kernel`` attribute (what :func:`cache_is_cold` asks about)."""
    def render_pass(scene, cam, smp, params, pix, start, n, acc_sum, acc_sq, acc_bad, acc_rays):
        parallel_blocks(kernel, pix.shape[0], (scene, cam, smp, params, pix, start, n),
                        (acc_sum, acc_sq, acc_bad, acc_rays))

    render_pass.kernel = kernel
    render_pass.__doc__ = doc
    render_pass.__name__ = render_pass.__qualname__ = kernel.__name__.lstrip("_").replace("_blocks", "_pass")
    render_pass.__module__ = kernel.__module__
    return render_pass


@njit(inline="always")
def take_block(counter, size, n):
    """The next block [lo, hi) of a :func:`parallel_blocks` queue over ``range(n)``; empty
    (lo ≥ hi) when none is left."""
    lo = fetch_add(counter, 0, 1) * size
    return lo, min(n, lo + size)
