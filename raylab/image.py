"""Image files: linear HDR (EXR, PFM, NPY) and tone-mapped sRGB PNG, chosen by the file suffix.

Images are linear RGB, H×W×3, row 0 at the top (DESIGN.md); single-channel images (H×W or
H×W×1, e.g. a variance or depth buffer) are accepted too. HDR formats store float32:

* ``.exr`` — OpenEXR via the ``OpenEXR`` package (≥ 3.2 API: ``OpenEXR.File(header, channels)``),
  channels R, G, B (or Y), 32-bit float, ZIP compression. Reading accepts half or float,
  RGB, RGBA (alpha dropped) or Y.
* ``.pfm`` — Portable Float Map: header "PF" (colour) or "Pf" (grey), "W H", and a scale whose
  sign gives the byte order (negative = little endian); rows are stored bottom to top. Both
  byte orders are read; the scale's magnitude is ignored, as Mitsuba, pbrt and OpenCV do.
  Written little endian.
* ``.npy`` — ``numpy.save`` of the float32 array.
* ``.png`` — for looking only: ``tonemap_srgb`` (exposure, clamp to [0, 1], sRGB OETF) and
  8 bits per channel, written by a minimal zlib PNG encoder. Reading a PNG returns the
  display-linear values (sRGB decoded); exposure and clamping can not be undone.

``write_image`` refuses NaN/Inf pixels (they would silently turn into black or white in a
PNG and poison error metrics in an EXR) unless ``allow_nonfinite=True``.
"""
import os
import pathlib
import struct
import tempfile
import zlib

import numpy as np

SUFFIXES = (".exr", ".pfm", ".npy", ".png")


class ImageError(ValueError):
    """A bad image: unknown suffix, wrong shape, non-finite pixels, unreadable file."""


def _suffix(path):
    s = pathlib.Path(path).suffix.lower()
    if s not in SUFFIXES:
        raise ImageError(f"{path}: unknown image suffix {s or '(none)'!r}; expected one of {', '.join(SUFFIXES)}")
    return s


def _check_image(img, what="image"):
    a = np.asarray(img)
    if a.dtype.kind not in "biuf":
        raise ImageError(f"{what} must hold real numbers, got dtype {a.dtype}")
    if a.ndim == 3 and a.shape[2] == 1:
        a = a[:, :, 0]
    if not (a.ndim == 2 or (a.ndim == 3 and a.shape[2] == 3)) or a.shape[0] < 1 or a.shape[1] < 1:
        raise ImageError(f"{what} must have shape (H, W, 3), (H, W, 1) or (H, W) with H, W >= 1; got {a.shape}")
    return a


# ---- tone mapping ----------------------------------------------------------------------------------

def linear_to_srgb(x):
    """sRGB OETF (IEC 61966-2-1): 12.92·x below 0.0031308, else 1.055·x^(1/2.4) − 0.055; x in [0, 1]."""
    x = np.asarray(x, np.float64)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(np.maximum(x, 0.0031308), 1 / 2.4) - 0.055)


def srgb_to_linear(v):
    """Inverse of :func:`linear_to_srgb`: v/12.92 below 0.04045, else ((v + 0.055)/1.055)^2.4."""
    v = np.asarray(v, np.float64)
    return np.where(v <= 0.04045, v / 12.92, np.power((np.maximum(v, 0.04045) + 0.055) / 1.055, 2.4))


def tonemap_srgb(img, exposure=0.0):
    """Display values in [0, 1] of a linear image: scale by 2^exposure, clamp, sRGB OETF.

    NaN maps to 0 and +Inf to 1 (only reachable with ``write_image(..., allow_nonfinite=True)``
    or direct calls). Returns float32 with the input's shape.
    """
    x = np.asarray(img, np.float64) * (2.0 ** float(exposure))
    x = np.clip(np.nan_to_num(x, nan=0.0, posinf=1.0, neginf=0.0), 0.0, 1.0)
    return linear_to_srgb(x).astype(np.float32)


def _bad_pixels(a):
    """(H, W) mask of pixels with any non-finite channel."""
    bad = ~np.isfinite(a)
    return bad.any(axis=2) if bad.ndim == 3 else bad


# ---- writing ---------------------------------------------------------------------------------------

def write_image(path, img, exposure=0.0, allow_nonfinite=False):
    """Write ``img`` to ``path``; the format follows the suffix (.exr, .pfm, .npy, .png).

    Parameters
    ----------
    path : str or Path
        Output file; missing parent folders are created. The file is written atomically (a
        temporary file in the same folder renamed over it): a failed or interrupted write leaves
        an existing file unchanged and no partial file.
    img : array_like
        Linear image (H, W, 3), (H, W, 1) or (H, W); stored as float32 (PNG: tone-mapped 8-bit).
    exposure : float
        Only for PNG: the image is multiplied by 2^exposure before clamping.
    allow_nonfinite : bool
        Write NaN/Inf pixels instead of raising (HDR formats keep them; PNG shows NaN black).

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    ImageError
        Unknown suffix, bad shape or dtype, or non-finite pixels (the message says how many).
    """
    path = pathlib.Path(path)
    suffix = _suffix(path)
    a = _check_image(img)
    with np.errstate(over="ignore"):
        f32 = a.astype(np.float32)
    bad = _bad_pixels(f32)
    nbad = int(bad.sum())
    if nbad and not allow_nonfinite:
        overflow = nbad - int((bad & _bad_pixels(a)).sum())
        extra = f" ({overflow} of them only because they overflow float32)" if overflow else ""
        raise ImageError(f"{path}: {nbad} of {bad.size} pixels are NaN or Inf{extra}; "
                         f"pass allow_nonfinite=True to write them anyway")
    path.parent.mkdir(parents=True, exist_ok=True)
    # Atomic: write a temporary file in the same folder, then rename it over ``path``
    # (os.replace is atomic on POSIX and Windows). A failed or interrupted write leaves ``path``
    # as it was and removes the temporary file.
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{suffix}", dir=path.parent)
    os.close(fd)
    try:
        if suffix == ".exr":
            _write_exr(tmp, f32)
        elif suffix == ".pfm":
            _write_pfm(tmp, f32)
        elif suffix == ".npy":
            np.save(tmp, f32)
        else:
            _write_png(tmp, tonemap_srgb(a, exposure))
        mode = os.stat(path).st_mode & 0o7777 if path.exists() else 0o666 & ~_umask()
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _write_exr(path, a):
    import OpenEXR
    channels = {"RGB": np.ascontiguousarray(a)} if a.ndim == 3 else {"Y": np.ascontiguousarray(a)}
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, channels) as f:
        f.write(str(path))


def _write_pfm(path, a):
    h, w = a.shape[:2]
    kind = b"PF" if a.ndim == 3 else b"Pf"
    data = np.ascontiguousarray(a[::-1], dtype="<f4")  # PFM rows run bottom to top
    with open(path, "wb") as f:
        f.write(kind + b"\n%d %d\n-1.0\n" % (w, h))
        f.write(data.tobytes())


def _png_chunk(tag, data):
    return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)


def _write_png(path, v):
    """Minimal PNG encoder: 8-bit RGB or grey, filter type 0 on every row, one IDAT chunk."""
    q = np.round(np.clip(v, 0.0, 1.0) * 255.0).astype(np.uint8)
    h, w = q.shape[:2]
    color_type = 2 if q.ndim == 3 else 0
    rows = q.reshape(h, -1)
    raw = np.concatenate([np.zeros((h, 1), np.uint8), rows], axis=1).tobytes()
    ihdr = struct.pack(">IIBBBBB", w, h, 8, color_type, 0, 0, 0)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(_png_chunk(b"IHDR", ihdr))
        f.write(_png_chunk(b"IDAT", zlib.compress(raw, 6)))
        f.write(_png_chunk(b"IEND", b""))


# ---- reading ---------------------------------------------------------------------------------------

def read_image(path):
    """Read an image written by :func:`write_image` (or any EXR/PFM/NPY/PNG of that kind).

    Returns float32 (H, W, 3), or (H, W) for single-channel files; row 0 is the top. PNGs come
    back sRGB-decoded (display-linear), other formats as stored.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ImageError
        Unknown suffix, or a file that is not a valid image of its format.
    """
    path = pathlib.Path(path)
    suffix = _suffix(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such image file")
    if suffix == ".exr":
        a = _read_exr(path)
    elif suffix == ".pfm":
        a = _read_pfm(path)
    elif suffix == ".npy":
        try:
            a = np.load(path, allow_pickle=False)
        except Exception as exc:  # a corrupt or pickled file
            raise ImageError(f"{path}: not a readable .npy array ({exc})") from None
        a = _check_image(a, f"{path}: array")
    else:
        a = _read_png(path)
    return np.ascontiguousarray(a, dtype=np.float32)


def _read_exr(path):
    import OpenEXR
    try:
        with OpenEXR.File(str(path), separate_channels=True) as f:
            ch = {name: np.asarray(c.pixels) for name, c in f.channels().items()}
    except Exception as exc:
        raise ImageError(f"{path}: not a readable OpenEXR file ({exc})") from None
    if all(k in ch for k in "RGB"):
        return np.stack([ch["R"], ch["G"], ch["B"]], axis=-1).astype(np.float32)
    if "Y" in ch:
        return ch["Y"].astype(np.float32)
    if len(ch) == 1:
        return next(iter(ch.values())).astype(np.float32)
    raise ImageError(f"{path}: EXR channels {sorted(ch)} are neither R, G, B nor a single channel")


def _read_pfm(path):
    with open(path, "rb") as f:
        data = f.read()
    # header: three whitespace-separated tokens after the magic, then exactly one whitespace byte
    tokens = []
    pos = 0
    n = len(data)
    while len(tokens) < 4:
        while pos < n and data[pos:pos + 1].isspace():
            pos += 1
        start = pos
        while pos < n and not data[pos:pos + 1].isspace():
            pos += 1
        if start == pos:
            raise ImageError(f"{path}: truncated PFM header")
        tokens.append(data[start:pos])
    pos += 1  # the single whitespace byte that ends the header
    magic = tokens[0]
    if magic not in (b"PF", b"Pf"):
        raise ImageError(f"{path}: not a PFM file (magic {magic!r}, expected b'PF' or b'Pf')")
    try:
        w, h, scale = int(tokens[1]), int(tokens[2]), float(tokens[3])
    except ValueError:
        raise ImageError(f"{path}: bad PFM header {b' '.join(tokens)!r}") from None
    if w < 1 or h < 1 or scale == 0 or scale != scale:
        raise ImageError(f"{path}: bad PFM header: width {w}, height {h}, scale {scale}")
    c = 3 if magic == b"PF" else 1
    count = w * h * c
    if n - pos < 4 * count:
        raise ImageError(f"{path}: PFM data too short: {n - pos} bytes for {w}x{h}x{c} floats")
    dtype = "<f4" if scale < 0 else ">f4"
    a = np.frombuffer(data, dtype=dtype, count=count, offset=pos)
    a = a.reshape((h, w, 3) if c == 3 else (h, w))[::-1]  # bottom-to-top on disk
    return a.astype(np.float32)


def _read_png(path):
    from matplotlib import image as mpimg
    try:
        v = np.asarray(mpimg.imread(str(path)), dtype=np.float64)
    except Exception as exc:
        raise ImageError(f"{path}: not a readable PNG ({exc})") from None
    if v.dtype.kind in "ui":
        v = v / np.iinfo(v.dtype).max
    if v.ndim == 3 and v.shape[2] in (2, 4):  # drop alpha
        v = v[:, :, :-1]
    if v.ndim == 3 and v.shape[2] == 1:
        v = v[:, :, 0]
    return srgb_to_linear(v).astype(np.float32)

