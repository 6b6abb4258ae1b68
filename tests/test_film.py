"""The film: iteration moments, splat records in chunk order, overflow re-runs, the registry contract."""
import numpy as np
import pytest

from raylab.film import Film, SplatBuffer, add_splat_records
from raylab.integrators import registry


def test_commit_gives_batch_means_and_clears_the_frame():
    film = Film(3, 2)
    rng = np.random.default_rng(1)
    frames = rng.random((5, 6, 3))
    for f in frames:
        film.frame[:] = f
        film.commit()
        assert np.all(film.frame == 0.0)
    image, se, counts, bad = film.estimate()
    assert np.all(counts == 5) and np.all(bad == 0)
    assert np.allclose(image.reshape(6, 3), frames.mean(0))
    assert np.allclose(se.reshape(6, 3), frames.std(0, ddof=1) / np.sqrt(5))
    assert np.allclose(np.array(film.frame_means), frames.mean(1))


def test_a_non_finite_iteration_value_is_counted_not_added():
    film = Film(2, 1)
    film.frame[0] = (np.nan, 1.0, 1.0)
    film.frame[1] = (2.0, 2.0, 2.0)
    film.commit()
    image, _, counts, bad = film.estimate()
    assert bad.tolist() == [[1, 0]] and counts.tolist() == [[1, 1]]
    assert image[0, 0].tolist() == [0.0, 0.0, 0.0] and image[0, 1].tolist() == [2.0, 2.0, 2.0]


def test_records_are_added_in_chunk_order_and_bad_ones_are_counted():
    frame = np.zeros((4, 3))
    bad = np.zeros(4, dtype=np.int64)
    rec_pix = np.array([1, 1, 0, 3, 2, 0], dtype=np.int64)
    rec_rgb = np.array([[1e16, 0, 0], [1.0, 0, 0], [1, 1, 1], [np.inf, 0, 0], [2, 2, 2], [9, 9, 9]], dtype=float)
    base = np.array([0, 3], dtype=np.int64)
    count = np.array([3, 2], dtype=np.int64)      # record 5 lies outside chunk 1's count: ignored
    add_splat_records(frame, bad, rec_pix, rec_rgb, base, count)
    assert frame[1, 0] == 1e16 + 1.0               # the chunk-order sum, rounding included
    assert frame[0].tolist() == [1, 1, 1] and frame[2].tolist() == [2, 2, 2]
    assert bad.tolist() == [0, 0, 0, 1]


def test_splat_buffer_reruns_with_a_larger_capacity_after_an_overflow():
    calls = []

    def kernel(rec_pix, rec_rgb, base, cap, count):
        calls.append(cap)
        for c in range(count.shape[0]):
            want = 3 if c == 1 else 1               # chunk 1 needs three records
            k = 0
            for j in range(want):
                if k >= cap:
                    k = cap + 1
                    break
                rec_pix[base[c] + k] = c
                rec_rgb[base[c] + k] = (j, 0, 0)
                k += 1
            count[c] = k

    buf = SplatBuffer(2, 1)
    rec_pix, rec_rgb, base, count = buf.run(kernel)
    assert calls == [1, 2, 4] and buf.cap == 4 and buf.reruns == 2
    assert count.tolist() == [1, 3]
    assert rec_pix[base[1]:base[1] + 3].tolist() == [1, 1, 1]


def test_registry_checks_the_iterative_contract():
    with pytest.raises(ValueError, match="iterative method needs"):
        registry.Integrator("x", None, lambda f, o: None, True, "d", kind="iterative", method=object())
    with pytest.raises(ValueError, match="kind"):
        registry.Integrator("x", None, lambda f, o: None, True, "d", kind="wavefront")
    for name in registry.names(kind="iterative"):
        integ = registry.get(name)
        assert integ.spp_means.startswith("iterations"), name
    assert set(registry.names(unbiased=True)) >= {"pt-mis", "lt", "bdpt", "pt-lt"}


def test_film_memory_estimate_covers_the_measured_peak():
    """``PEAK_BYTES_PER_PIXEL`` is at least what the driver's own arrays take at their peak
    (accumulators, tile order, the finished images during a relative-error check), measured."""
    import tracemalloc

    from raylab.film import PEAK_BYTES_PER_PIXEL, check_film_memory
    from raylab.schedule import tile_order
    W, H = 300, 200
    tracemalloc.start()
    try:
        film = Film(W, H)
        order = tile_order(W, H, 16)
        film.rel_error()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert order.size == W * H
    assert peak <= PEAK_BYTES_PER_PIXEL * W * H
    assert check_film_memory(W, H, limit=10 ** 12) == PEAK_BYTES_PER_PIXEL * W * H
    with pytest.raises(ValueError, match=r"a 100000x100000 film needs about 2\.1 TiB .* more than the 1\.0 GiB"):
        check_film_memory(100000, 100000, limit=2 ** 30)
