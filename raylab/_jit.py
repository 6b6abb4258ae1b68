"""The one place raylab configures Numba.

Every kernel is compiled with ``cache=True`` so a second process loads machine code from
``__pycache__`` instead of recompiling; ``error_model="numpy"`` makes 1/0 give inf instead of
raising (kernels check for it explicitly), and ``fastmath`` stays off because it would delete
the NaN/Inf checks the renderer relies on.

Kernels that take the ``SceneArrays`` tuple and allocate nothing are compiled with
``@njit(_nrt=False)``: with the Numba runtime on, every call increments and decrements the
reference counts of all ~30 arrays in the tuple, which measured as most of the time of a BVH
ray query (949 ns -> 183 ns per ray without it). Such a kernel cannot create arrays; the
vectorised ``*_batch`` entry points that do stay on plain ``@njit``.

``NUMBA_DISABLE_JIT=1`` turns every kernel into plain Python for debugging; each jitted
function keeps its ``.py_func`` so tests can compare the two.
"""
import functools

import numba

njit = functools.partial(numba.njit, cache=True, error_model="numpy", nogil=True)
"""Serial kernel: ``@njit`` or ``@njit(inline="always")``."""

pjit = functools.partial(numba.njit, cache=True, error_model="numpy", nogil=True, parallel=True)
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
