"""Image I/O: EXR, PFM, NPY round trips, sRGB PNG, and the errors write_image/read_image raise."""
import struct

import numpy as np
import pytest

from raylab.image import (ImageError, linear_to_srgb, read_image, srgb_to_linear, tonemap_srgb,
                          write_image)


@pytest.fixture
def hdr(np_rng):
    img = np_rng.lognormal(0.0, 2.0, size=(7, 11, 3)).astype(np.float32)
    img[0, 0] = [0.0, 1e-30, 6e4]           # zero, subnormal-ish, large
    img[1, 2] = [-0.5, 3.0e38, 1.0]         # negative values and float32 range survive
    return img


# ---- 1. tone mapping --------------------------------------------------------------------------------

def test_srgb_oetf_values():
    x = np.array([0.0, 0.0031308, 0.18, 0.5, 1.0])
    v = linear_to_srgb(x)
    np.testing.assert_allclose(v, [0.0, 12.92 * 0.0031308, 0.4613561, 0.7353570, 1.0], rtol=1e-6)
    assert abs(1.055 * 0.0031308 ** (1 / 2.4) - 0.055 - 12.92 * 0.0031308) < 1e-7   # continuous at the knee
    u = np.linspace(0, 1, 1001)
    np.testing.assert_allclose(srgb_to_linear(linear_to_srgb(u)), u, atol=1e-12)


def test_tonemap_exposure_clamp_nonfinite():
    img = np.array([[[0.25, 0.5, 2.0], [np.nan, np.inf, -1.0]]])
    v = tonemap_srgb(img)
    assert v.dtype == np.float32 and v.shape == img.shape
    np.testing.assert_allclose(v[0, 0], linear_to_srgb([0.25, 0.5, 1.0]), rtol=1e-6)
    np.testing.assert_array_equal(v[0, 1], [0.0, 1.0, 0.0])
    np.testing.assert_allclose(tonemap_srgb(img, exposure=1)[0, 0], linear_to_srgb([0.5, 1.0, 1.0]), rtol=1e-6)
    np.testing.assert_allclose(tonemap_srgb(img, exposure=-2)[0, 0], linear_to_srgb([0.0625, 0.125, 0.5]), rtol=1e-6)


# ---- 2. round trips -----------------------------------------------------------------------------------

@pytest.mark.parametrize("suffix", [".exr", ".pfm", ".npy", ".EXR"])
def test_hdr_round_trip_is_exact(tmp_path, hdr, suffix):
    path = write_image(tmp_path / f"img{suffix}", hdr)
    back = read_image(path)
    assert back.dtype == np.float32 and back.shape == hdr.shape
    np.testing.assert_array_equal(back, hdr)


@pytest.mark.parametrize("suffix", [".exr", ".pfm", ".npy"])
@pytest.mark.parametrize("shape", [(5, 4), (5, 4, 1)])
def test_single_channel_round_trip(tmp_path, np_rng, suffix, shape):
    img = np_rng.random(shape).astype(np.float32)
    back = read_image(write_image(tmp_path / f"g{suffix}", img))
    assert back.shape == (5, 4)
    np.testing.assert_array_equal(back, img.reshape(5, 4))


def test_float64_input_is_stored_as_float32(tmp_path, np_rng):
    img = np_rng.random((3, 4, 3))
    back = read_image(write_image(tmp_path / "x.exr", img))
    np.testing.assert_array_equal(back, img.astype(np.float32))
    assert np.load(write_image(tmp_path / "x.npy", img)).dtype == np.float32


def test_pfm_layout_on_disk(tmp_path):
    """Header 'PF', 'W H', negative scale (little endian), rows bottom to top."""
    img = np.zeros((2, 3, 3), np.float32)
    img[0, 0] = [1, 2, 3]            # top-left
    img[1, 2] = [7, 8, 9]            # bottom-right
    raw = write_image(tmp_path / "a.pfm", img).read_bytes()
    assert raw.startswith(b"PF\n3 2\n-1.0\n")
    data = np.frombuffer(raw[len(b"PF\n3 2\n-1.0\n"):], "<f4").reshape(2, 3, 3)
    np.testing.assert_array_equal(data[1, 0], [1, 2, 3])   # the top row is stored last
    np.testing.assert_array_equal(data[0, 2], [7, 8, 9])


@pytest.mark.parametrize("endian,scale", [(">", b"1.0"), ("<", b"-1.0"), (">", b"4.5")])
def test_pfm_reads_both_byte_orders(tmp_path, np_rng, endian, scale):
    img = np_rng.random((4, 5, 3)).astype(np.float32)
    header = b"PF\n5\n4\n" + scale + b"\n"          # W and H on separate lines, as some writers do
    (tmp_path / "b.pfm").write_bytes(header + img[::-1].astype(endian + "f4").tobytes())
    np.testing.assert_array_equal(read_image(tmp_path / "b.pfm"), img)
    grey = img[:, :, 0]
    (tmp_path / "g.pfm").write_bytes(b"Pf 5 4 " + scale + b"\n" + grey[::-1].astype(endian + "f4").tobytes())
    np.testing.assert_array_equal(read_image(tmp_path / "g.pfm"), grey)


def test_exr_is_linear_float32_rgb(tmp_path, hdr):
    import OpenEXR
    path = write_image(tmp_path / "c.exr", hdr)
    with OpenEXR.File(str(path), separate_channels=True) as f:
        ch = f.channels()
        assert sorted(ch) == ["B", "G", "R"]
        assert ch["R"].pixels.dtype == np.float32
        np.testing.assert_array_equal(ch["G"].pixels, hdr[:, :, 1])


def test_exr_reads_half_and_rgba(tmp_path, np_rng):
    import OpenEXR
    rgba = np_rng.random((3, 4, 4)).astype(np.float16)
    with OpenEXR.File({}, {"RGBA": rgba}) as f:
        f.write(str(tmp_path / "h.exr"))
    back = read_image(tmp_path / "h.exr")
    assert back.dtype == np.float32 and back.shape == (3, 4, 3)
    np.testing.assert_array_equal(back, rgba[:, :, :3].astype(np.float32))


def test_png_round_trip_within_quantisation(tmp_path, np_rng):
    img = np_rng.random((6, 9, 3))
    raw = write_image(tmp_path / "p.png", img).read_bytes()
    assert raw[:8] == b"\x89PNG\r\n\x1a\n" and raw[12:16] == b"IHDR"
    w, h, depth, ctype = struct.unpack(">IIBB", raw[16:26])
    assert (w, h, depth, ctype) == (9, 6, 8, 2)
    back = read_image(tmp_path / "p.png")
    assert back.shape == img.shape and back.dtype == np.float32
    # 8-bit sRGB codes: within half a code value of the exact encoding
    assert np.abs(linear_to_srgb(back) - linear_to_srgb(img)).max() <= 0.5 / 255 + 1e-6


def test_png_exposure_and_grey(tmp_path):
    img = np.full((2, 2), 0.25)
    back = read_image(write_image(tmp_path / "e.png", img, exposure=2))       # 0.25 * 4 = 1 -> white
    assert back.shape == (2, 2) and np.all(back == 1.0)
    back = read_image(write_image(tmp_path / "f.png", np.full((2, 2, 3), 8.0), exposure=-3))
    np.testing.assert_allclose(back, 1.0)


# ---- 3. errors ----------------------------------------------------------------------------------------

def test_nonfinite_pixels_are_refused_with_a_count(tmp_path, hdr):
    bad = hdr.copy()
    bad[2, 3, 1] = np.nan
    bad[4, 4] = np.inf
    bad[5, 0, 2] = -np.inf
    for suffix in (".exr", ".pfm", ".npy", ".png"):
        with pytest.raises(ImageError, match=r"3 of 77 pixels are NaN or Inf"):
            write_image(tmp_path / f"bad{suffix}", bad)
        assert not (tmp_path / f"bad{suffix}").exists()
    big = np.ones((2, 2, 3))
    big[0, 0, 0] = 1e300                                     # finite in float64, Inf in float32
    with pytest.raises(ImageError, match="1 of 4 pixels.*overflow float32"):
        write_image(tmp_path / "big.exr", big)


@pytest.mark.parametrize("suffix", [".exr", ".pfm", ".npy"])
def test_allow_nonfinite_keeps_them(tmp_path, hdr, suffix):
    bad = hdr.copy()
    bad[2, 3, 1] = np.nan
    bad[4, 4, 0] = np.inf
    back = read_image(write_image(tmp_path / f"ok{suffix}", bad, allow_nonfinite=True))
    assert np.isnan(back[2, 3, 1]) and back[4, 4, 0] == np.inf
    write_image(tmp_path / "ok.png", bad, allow_nonfinite=True)


@pytest.mark.parametrize("shape", [(4,), (3, 4, 2), (3, 4, 4), (0, 4, 3), (2, 3, 4, 3)])
def test_bad_shape(tmp_path, shape):
    with pytest.raises(ImageError, match=r"\(H, W, 3\)"):
        write_image(tmp_path / "s.exr", np.zeros(shape))


def test_bad_dtype_and_suffix(tmp_path):
    with pytest.raises(ImageError, match="real numbers"):
        write_image(tmp_path / "c.npy", np.zeros((2, 2, 3), complex))
    with pytest.raises(ImageError, match=r"unknown image suffix '\.jpg'.*\.exr, \.pfm, \.npy, \.png"):
        write_image(tmp_path / "x.jpg", np.zeros((2, 2, 3)))
    with pytest.raises(ImageError, match="unknown image suffix '\\(none\\)'"):
        read_image(tmp_path / "noext")


def test_read_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such image"):
        read_image(tmp_path / "missing.exr")
    (tmp_path / "junk.exr").write_bytes(b"not an exr")
    with pytest.raises(ImageError, match="OpenEXR"):
        read_image(tmp_path / "junk.exr")
    (tmp_path / "junk.pfm").write_bytes(b"P6\n2 2\n255\n" + bytes(12))
    with pytest.raises(ImageError, match="not a PFM"):
        read_image(tmp_path / "junk.pfm")
    (tmp_path / "short.pfm").write_bytes(b"PF\n2 2\n-1\n" + bytes(10))
    with pytest.raises(ImageError, match="too short"):
        read_image(tmp_path / "short.pfm")
    np.save(tmp_path / "v.npy", np.zeros(5))
    with pytest.raises(ImageError, match=r"\(H, W, 3\)"):
        read_image(tmp_path / "v.npy")
    (tmp_path / "junk.png").write_bytes(b"\x89PNG garbage")
    with pytest.raises(ImageError, match="PNG"):
        read_image(tmp_path / "junk.png")


def test_creates_parent_folders(tmp_path):
    p = write_image(tmp_path / "a" / "b" / "img.npy", np.zeros((1, 1, 3)))
    assert p.is_file()
