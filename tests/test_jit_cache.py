"""The kernel cache folder is keyed by the whole source tree, so a changed callee in another
file can never leave a stale compiled caller behind."""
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
