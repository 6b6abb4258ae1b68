"""The kernel cache folder is keyed by the whole source tree, so a changed callee in another
file can never leave a stale compiled caller behind."""
import threading

import numba

from raylab import _jit


def test_cache_dir_is_keyed_by_source_digest(monkeypatch, tmp_path):
    assert numba.config.CACHE_DIR == _jit.CACHE_DIR
    assert _jit.CACHE_DIR.endswith("raylab-" + _jit._source_digest())
    monkeypatch.setenv("RAYLAB_CACHE_DIR", str(tmp_path))
    assert _jit._cache_dir() == str(tmp_path / ("raylab-" + _jit._source_digest()))


def test_a_kernel_is_cached_in_that_folder():
    from raylab.core.rng import uniform01
    uniform01(1, 2, 3, 4)
    assert uniform01.stats.cache_path.startswith(_jit.CACHE_DIR)


def test_cold_cache_is_detected_without_compiling(monkeypatch, tmp_path):
    """``cache_is_cold``: a missing folder or one without index files is cold; a dispatcher's own
    index file decides for that kernel (what the CLI's first-run line is based on)."""
    from raylab.core.rng import uniform01
    monkeypatch.setattr(_jit, "CACHE_DIR", str(tmp_path / "none"))
    assert _jit.cache_is_cold()
    (tmp_path / "none").mkdir()
    assert _jit.cache_is_cold()
    (tmp_path / "none" / "sub").mkdir()
    (tmp_path / "none" / "sub" / "x.f-1.py311.nbi").write_bytes(b"")
    assert not _jit.cache_is_cold()
    uniform01(1, 2, 3, 4)                      # now in the real cache folder
    monkeypatch.setattr(_jit, "CACHE_DIR", numba.config.CACHE_DIR)
    assert not _jit.cache_is_cold(uniform01)


def _fresh_kernels():
    """Two kernels never compiled before (no cache), the first calling the second."""
    @numba.njit
    def inner(x):
        return x + 1

    @numba.njit
    def outer(x):
        return inner(x) * 2

    return outer


def test_garbage_collector_is_paused_while_numba_compiles_and_restored():
    """The collector is off during a compile (nested callees included) and back on after it,
    also when the compile fails; a collector the caller had turned off stays off."""
    import gc
    from numba.core import event, errors

    seen = []

    class Spy(event.Listener):
        def on_start(self, ev):
            seen.append(gc.isenabled())

        def on_end(self, ev):
            seen.append(gc.isenabled())

    spy = Spy()
    event.register("numba:compile", spy)
    try:
        assert gc.isenabled()
        assert _fresh_kernels()(1) == 4
        # outer's start, its callee's start and end; the pause ends before a listener registered
        # after raylab's hears outer's end
        assert seen == [False, False, False, True]
        assert gc.isenabled()

        @numba.njit
        def bad(x):
            return x + "a"

        try:
            bad(1)
        except errors.TypingError:
            pass
        assert gc.isenabled()

        gc.disable()
        try:
            assert _fresh_kernels()(2) == 6
            assert not gc.isenabled()
        finally:
            gc.enable()
    finally:
        event.unregister("numba:compile", spy)


@numba.njit(nogil=True)
def _mark_blocks(counter, size, out, who):
    n = out.shape[0]
    lo, hi = _jit.take_block(counter, size, n)
    while lo < n:
        for i in range(lo, hi):
            out[i] += 1
            who[i] = lo
        lo, hi = _jit.take_block(counter, size, n)


def test_parallel_blocks_covers_every_item_once_in_blocks_of_the_chunk():
    """The work queue behind the path tracers' pass: every item exactly once, in blocks of
    ``get_parallel_chunksize()`` (chunk 0: one block per thread), at 1 and 2 threads."""
    import numpy as np
    prev_threads, prev_chunk = numba.get_num_threads(), numba.get_parallel_chunksize()
    try:
        for threads in sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)}):
            numba.set_num_threads(threads)
            for n, chunk in ((0, 4), (1, 0), (7, 0), (1000, 0), (100_000, 256), (1000, 1), (5, 16)):
                numba.set_parallel_chunksize(chunk)
                out, who = np.zeros(n, np.int64), np.full(n, -1, np.int64)
                _jit.parallel_blocks(_mark_blocks, n, (), (out, who))
                assert (out == 1).all(), (threads, n, chunk)
                size = max(1, chunk if chunk > 0 else -(-n // threads))
                assert (who == (np.arange(n) // size) * size).all(), (threads, n, chunk)
    finally:
        numba.set_num_threads(prev_threads)
        numba.set_parallel_chunksize(prev_chunk)


def test_parallel_blocks_raises_an_error_after_all_threads_stop():
    import numpy as np
    import pytest

    def kernel(counter, size, out):
        if threading.current_thread() is threading.main_thread():
            raise ValueError("the calling thread failed")
        _mark_blocks(counter, size, out, np.zeros(out.shape[0], np.int64))

    prev_threads, prev_chunk = numba.get_num_threads(), numba.get_parallel_chunksize()
    try:
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        numba.set_parallel_chunksize(10)
        with pytest.raises(ValueError, match="the calling thread failed"):
            _jit.parallel_blocks(kernel, 100, (), (np.zeros(100, np.int64),))
    finally:
        numba.set_num_threads(prev_threads)
        numba.set_parallel_chunksize(prev_chunk)
