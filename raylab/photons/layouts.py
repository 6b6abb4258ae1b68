"""The photon records of Lecture §14: float32, Jensen's 20 bytes, and 24 bytes with ``encodeNormal``.

Three numpy structured dtypes (:data:`LAYOUTS`), each a photon: where it landed, the power it
carries, its incident direction ``dir`` (the unit direction it was travelling in when it hit,
so it points into the surface: the gather keeps photons with dir·n < 0) and a flag.

``float32`` — :data:`F32_PHOTON`, 40 bytes (the reference)
    ``pos`` f4×3, ``power`` f4×3, ``dir`` f4×3, ``flag`` i4 (4 bytes rather than a short: the
    record is then 10 aligned 4-byte words).

``jensen20`` — :data:`JENSEN20_PHOTON`, 20 bytes (Jensen's record [1]_ appendix B)
    ``pos`` f4×3; ``power`` u1×4, Ward's RGBE shared-exponent colour [2]_; ``theta``, ``phi`` u1,
    the incident direction quantised to Jensen's 256×256 table; ``flag`` i2 (Jensen keeps the
    kd-tree's split axis there). The slide lists ``float phi, theta``, which adds up to
    12 + 4 + 8 + 2 = 26 bytes; the 20 bytes of the slide's title are Jensen's ``char theta, phi``,
    which is what we store. Decoding uses the centres of the 256 bins (Jensen's tables use
    their starts, twice the error) and the φ bin is ``floor`` (his ``int()`` truncation makes
    the bin at φ = 0 two bins wide).

``normal24`` — :data:`NORMAL24_PHOTON`, 24 bytes
    ``pos`` f4×3; ``norm`` u4, a unit vector packed by the slide's ``encodeNormal``: x and y times
    32767 in two shorts, the sign of z in the low bit of x (the slide's mask ``0xffffe`` is a typo
    for the 16-bit ``0xfffe``), z = ±√max(1 − x² − y², 0); ``colour`` f2×3 (IEEE half RGB power)
    and ``flag`` i2 in the 4th half's place. The packed unit vector is the photon's incident
    direction (the gather needs it to reject photons from behind the surface and for
    non-diffuse BSDFs). We round x·32767 and y·32767 to nearest (the slide truncates; x rounds to
    an even short so the low bit is free): the error is ≤ 1/32767 in x and ≤ 0.5/32767 in y,
    and grows near the equator, where z = √(1 − x² − y²) amplifies it: measured on 200 000
    directions, at most 0.0081 rad (at z ≈ 0), 1.1e-4 rad for |z| > 0.3, median 2.8e-5 rad.
    The θ/φ bytes: at most π/512·√5 = 0.01372 rad (reached), median 0.0060 rad.
    Half floats hold 6.1e-5…65504 at full precision: store power relative to a map-wide scale
    (for example Φ/N) and multiply it back in the estimate.

Jitted side
    Numba has no float16 and handles structured arrays awkwardly, so kernels see a record array
    as plain views of the same buffer (:func:`views`): ``words`` (N, W) float32 (position in
    words 0..2, which is all the kd-tree search reads), and ``u8`` / ``u16`` / ``u32`` (N, ·)
    for the packed fields. The decoders are scalar ``@njit(_nrt=False)`` functions:
    :func:`rgbe_encode`, :func:`rgbe_decode` (a 256-entry exponent table),
    :func:`dir_encode_thetaphi`, :func:`dir_decode_thetaphi` (256-entry cos/sin tables),
    :func:`encode_normal`, :func:`decode_normal`, :func:`half_encode`, :func:`half_decode`
    (a 32-entry power-of-two table). :func:`gather` runs the photon map's radiance-estimate
    loop on any of the three layouts, decode included (``raylab bench-knn`` times it).

Measured (``raylab bench-knn``: 1 M photons on a Cornell box, 100 k queries, k = 50, one thread,
AMD EPYC, shared machine, two runs): gather 123–146 k queries/s on float32 (40 B, 38 MB),
124–150 k on jensen20 (20 B, 19 MB), 118–142 k on normal24 (24 B, 23 MB): within a few per
cent of each other in the same run. The search prefetches the next two heap levels, which
hides most of the larger records' memory latency (before that prefetch covered every line of
a record, the 20- and 24-byte records were 1.2× faster than float32); what the compact
records buy is memory: half the photons' bytes. Relative error of the estimate against
float32: mean 2.1e-4 / max 1.4e-3 (jensen20), mean 3.4e-5 / max 6.4e-2 (normal24: its maximum
comes from grazing photons whose decoded direction crosses the surface's plane, flipping the
dir·n test).
Half decoding by arithmetic (here) against a 65 536-entry table: the table is 1.2–1.8× faster
per decode in isolation, but the decodes are a few per cent of a gather, and the table would
take 256 KB of cache from the tree.

References
----------
.. [1] H. W. Jensen, "Realistic Image Synthesis Using Photon Mapping", A K Peters, 2001.
.. [2] G. Ward, "Real pixels", Graphics Gems II, 1991 (the RGBE format of Radiance).
"""
import math

import numpy as np

from raylab._jit import njit
from raylab.core.intrinsics import f64_bits
from raylab.photons.kdtree import locate_slots

F32_PHOTON = np.dtype([("pos", "<f4", (3,)), ("power", "<f4", (3,)), ("dir", "<f4", (3,)), ("flag", "<i4")])
JENSEN20_PHOTON = np.dtype([("pos", "<f4", (3,)), ("power", "u1", (4,)), ("theta", "u1"), ("phi", "u1"),
                            ("flag", "<i2")])
NORMAL24_PHOTON = np.dtype([("pos", "<f4", (3,)), ("norm", "<u4"), ("colour", "<f2", (3,)), ("flag", "<i2")])
LAYOUTS = {"float32": F32_PHOTON, "jensen20": JENSEN20_PHOTON, "normal24": NORMAL24_PHOTON}
"""Layout name -> structured dtype (itemsize 40, 20, 24 bytes)."""

# ---- tables (frozen into the kernels as constants) ------------------------------------------------

_RGBE_SCALE = np.array([0.0] + [math.ldexp(1.0, e - 136) for e in range(1, 256)])   # 2^(E − 128 − 8)
_BIN = (np.arange(256) + 0.5) / 256.0
COS_THETA = np.cos(np.pi * _BIN)
SIN_THETA = np.sin(np.pi * _BIN)
COS_PHI = np.cos(2.0 * np.pi * _BIN)
SIN_PHI = np.sin(2.0 * np.pi * _BIN)
_HALF_SCALE = np.array([math.ldexp(1.0, -24)] + [math.ldexp(1.0, e - 25) for e in range(1, 32)])


# ---- RGBE (Ward) -----------------------------------------------------------------------------------

@njit(_nrt=False)
def rgbe_encode(r, g, b):
    """Ward's shared-exponent colour: (R, G, B, E) bytes with v ≈ (byte + 0.5)·2^(E − 136).

    max(r, g, b) = m·2^e with m ∈ [0.5, 1) (frexp); each channel is stored as ⌊c·256/2^e⌋ and
    E = e + 128. Colours below 1e-32 (and negative channels) become 0. The decoded channel
    differs from c by at most 2^-8 · max(r, g, b). [Ward91]
    """
    v = max(r, g, b)
    if not v >= 1e-32:
        return 0, 0, 0, 0
    _, e = math.frexp(v)                 # v = m·2^e, m ∈ [0.5, 1)
    e = min(e, 127)
    s = math.ldexp(256.0, -e)
    return (int(max(r, 0.0) * s), int(max(g, 0.0) * s), int(max(b, 0.0) * s), e + 128)


@njit(_nrt=False, inline="always")
def rgbe_decode(R, G, B, E):
    """(r, g, b) of an RGBE colour: (byte + 0.5)·2^(E − 136), 0 when E = 0 (Radiance's ``colr_color``)."""
    f = _RGBE_SCALE[E]
    return (R + 0.5) * f, (G + 0.5) * f, (B + 0.5) * f


# ---- Jensen's θ, φ bytes -------------------------------------------------------------------------

@njit(_nrt=False)
def dir_encode_thetaphi(x, y, z):
    """A unit vector as two bytes: θ = ⌊acos(z)·256/π⌋, φ = ⌊atan2(y, x)·256/2π⌋ mod 256. [Jensen01 B]"""
    t = int(math.floor(math.acos(min(1.0, max(-1.0, z))) * (256.0 / math.pi)))
    p = int(math.floor(math.atan2(y, x) * (256.0 / (2.0 * math.pi))))
    if p < 0:
        p += 256
    return min(t, 255), min(p, 255)


@njit(_nrt=False, inline="always")
def dir_decode_thetaphi(theta, phi):
    """The unit vector at the centre of bin (θ, φ), from the 256-entry cos/sin tables."""
    s = SIN_THETA[theta]
    return s * COS_PHI[phi], s * SIN_PHI[phi], COS_THETA[theta]


# ---- encodeNormal / decodeNormal -----------------------------------------------------------------

@njit(_nrt=False)
def encode_normal(x, y, z):
    """The slide's ``encodeNormal``: a unit vector in 32 bits (returned as a non-negative int).

    Low short: x·32767 rounded to an even number, its low bit the sign of z (1 for z < 0);
    high short: y·32767 rounded.
    """
    xi = 2 * int(round(min(1.0, max(-1.0, x)) * 16383.5))
    xi = min(32766, max(-32766, xi))
    yi = int(round(min(1.0, max(-1.0, y)) * 32767.0))
    sign = 1 if z < 0.0 else 0
    return ((yi & 0xFFFF) << 16) | (xi & 0xFFFE) | sign


@njit(_nrt=False, inline="always")
def decode_normal(u):
    """The slide's ``decodeNormal``: x = short(u & 0xfffe)/32767, y = short(u >> 16)/32767,
    z = ±√max(1 − x² − y², 0) with the sign from the low bit."""
    xs = u & 0xFFFE
    if xs >= 0x8000:
        xs -= 0x10000
    ys = (u >> 16) & 0xFFFF
    if ys >= 0x8000:
        ys -= 0x10000
    x = xs * (1.0 / 32767.0)
    y = ys * (1.0 / 32767.0)
    z = math.sqrt(max(1.0 - x * x - y * y, 0.0))
    if u & 1:
        z = -z
    return x, y, z


# ---- IEEE half ---------------------------------------------------------------------------------

@njit(_nrt=False)
def half_encode(x):
    """float -> IEEE binary16 bits (round to nearest even, like numpy's ``astype(np.float16)``)."""
    x = float(x)
    b = f64_bits(x)
    sign = 0x8000 if b < 0 else 0
    a = abs(x)
    if a != a:
        return sign | 0x7E00
    if a >= 65520.0:
        return sign | 0x7C00
    if a < 2.0 ** -14:                         # subnormal: multiples of 2^-24
        return sign | int(np.rint(a * 2.0 ** 24))
    e = ((b >> 52) & 0x7FF) - 1023
    mant = b & ((1 << 52) - 1)
    m = mant >> 42
    rem = mant & ((1 << 42) - 1)
    if rem > (1 << 41) or (rem == (1 << 41) and (m & 1)):
        m += 1                                 # a carry moves into the exponent: still right
    return sign | (((e + 15) << 10) + m)


@njit(_nrt=False, inline="always")
def half_decode(h):
    """IEEE binary16 bits -> float (finite values; a 32-entry power-of-two table)."""
    e = (h >> 10) & 0x1F
    m = h & 0x3FF
    if e == 0:
        v = m * _HALF_SCALE[0]
    elif e == 31:
        v = math.inf if m == 0 else math.nan
    else:
        v = (1024 + m) * _HALF_SCALE[e]
    return -v if h & 0x8000 else v


# ---- packing -----------------------------------------------------------------------------------

@njit
def _pack_jensen20(power, dirs, rgbe, tp):
    for i in range(power.shape[0]):
        R, G, B, E = rgbe_encode(power[i, 0], power[i, 1], power[i, 2])
        rgbe[i, 0] = R
        rgbe[i, 1] = G
        rgbe[i, 2] = B
        rgbe[i, 3] = E
        t, p = dir_encode_thetaphi(dirs[i, 0], dirs[i, 1], dirs[i, 2])
        tp[i, 0] = t
        tp[i, 1] = p


@njit
def _pack_normal24(dirs, norm):
    for i in range(dirs.shape[0]):
        norm[i] = encode_normal(dirs[i, 0], dirs[i, 1], dirs[i, 2])


def pack(layout, pos, power, dirs, flags=None):
    """Photon records of ``layout`` ("float32", "jensen20", "normal24") as a structured array.

    ``pos``, ``power`` (N, 3), ``dirs`` (N, 3) unit vectors, ``flags`` (N,) integers (default 0).
    """
    if layout not in LAYOUTS:
        raise ValueError(f"pack: unknown layout {layout!r}; one of {sorted(LAYOUTS)}")
    pos = np.asarray(pos, np.float64).reshape(-1, 3)
    n = pos.shape[0]
    power = np.ascontiguousarray(np.asarray(power, np.float64).reshape(n, 3))
    dirs = np.ascontiguousarray(np.asarray(dirs, np.float64).reshape(n, 3))
    rec = np.zeros(n, LAYOUTS[layout])
    rec["pos"] = pos
    if flags is not None:
        rec["flag"] = np.asarray(flags).reshape(n)
    if layout == "float32":
        rec["power"] = power
        rec["dir"] = dirs
    elif layout == "jensen20":
        rgbe = np.empty((n, 4), np.uint8)
        tp = np.empty((n, 2), np.uint8)
        _pack_jensen20(power, dirs, rgbe, tp)
        rec["power"] = rgbe
        rec["theta"] = tp[:, 0]
        rec["phi"] = tp[:, 1]
    else:
        norm = np.empty(n, np.int64)
        _pack_normal24(dirs, norm)
        rec["norm"] = norm.astype(np.uint32)
        rec["colour"] = power.astype(np.float16)
    return rec


def pack_heap(layout, tree, power, dirs, flags=None):
    """:func:`pack` in the tree's heap order with a zero record in slot 0, so record p is heap
    slot p (what a photon map stores: the records *are* the kd-tree). ``power``, ``dirs``,
    ``flags`` are in input order; ``flags`` defaults to the split axis of each slot (Jensen's use
    of the flag)."""
    rows = tree.index[1:]
    n = tree.n
    pw = np.zeros((n + 1, 3))
    dr = np.zeros((n + 1, 3))
    dr[0, 2] = 1.0
    pw[1:] = np.asarray(power, np.float64)[rows]
    dr[1:] = np.asarray(dirs, np.float64)[rows]
    fl = tree.axis.astype(np.int64) if flags is None else np.concatenate([[0], np.asarray(flags)[rows]])
    return pack(layout, tree.pos, pw, dr, fl)


def unpack(rec):
    """``(pos, power, dirs, flags)`` decoded from records of any layout (float64 arrays)."""
    layout = {v: k for k, v in LAYOUTS.items()}.get(rec.dtype)
    if layout is None:
        raise ValueError(f"unpack: not a photon layout: {rec.dtype}")
    pos = rec["pos"].astype(np.float64)
    if layout == "float32":
        return pos, rec["power"].astype(np.float64), rec["dir"].astype(np.float64), rec["flag"].astype(np.int64)
    n = rec.shape[0]
    power = np.empty((n, 3))
    dirs = np.empty((n, 3))
    w = views(rec)
    _unpack_kernel(layout == "jensen20", w["u8"], w["u16"], w["u32"], power, dirs)
    return pos, power, dirs, rec["flag"].astype(np.int64)


@njit
def _unpack_kernel(is20, u8, u16, u32, power, dirs):
    for i in range(power.shape[0]):
        if is20:
            power[i, 0], power[i, 1], power[i, 2] = rgbe_decode(u8[i, 12], u8[i, 13], u8[i, 14], u8[i, 15])
            dirs[i, 0], dirs[i, 1], dirs[i, 2] = dir_decode_thetaphi(u8[i, 16], u8[i, 17])
        else:
            for c in range(3):
                power[i, c] = half_decode(u16[i, 8 + c])
            dirs[i, 0], dirs[i, 1], dirs[i, 2] = decode_normal(u32[i, 3])


def views(rec):
    """Plain-array views of a record array's buffer for kernels: ``words`` (N, W) float32 (the
    position is words 0..2), ``u8`` (N, bytes), ``u16`` (N, bytes/2), ``u32`` (N, W)."""
    rec = np.ascontiguousarray(rec)
    n, size = rec.shape[0], rec.dtype.itemsize
    raw = rec.view(np.uint8).reshape(n, size)
    return {"words": raw.view(np.float32).reshape(n, size // 4), "u8": raw,
            "u16": raw.view(np.uint16).reshape(n, size // 2), "u32": raw.view(np.uint32).reshape(n, size // 4)}


def memory_per_photon(layout):
    """Bytes per photon record of ``layout``."""
    return LAYOUTS[layout].itemsize


# ---- the gather: a radiance estimate over the k nearest, any layout -------------------------------

FLOAT32, JENSEN20, NORMAL24 = 0, 1, 2
LAYOUT_ID = {"float32": FLOAT32, "jensen20": JENSEN20, "normal24": NORMAL24}


@njit
def _gather_kernel(kind, words, u8, u16, u32, axis, n, Q, N, k, out):
    hd = np.empty(k)
    hs = np.empty(k, np.int64)
    for q in range(Q.shape[0]):
        nx, ny, nz = N[q, 0], N[q, 1], N[q, 2]
        cnt, r2 = locate_slots(words, axis, n, Q[q, 0], Q[q, 1], Q[q, 2], k, np.inf, hd, hs)
        sr = sg = sb = 0.0
        for j in range(cnt):
            p = hs[j]
            # decode the record of photon p
            if kind == FLOAT32:
                pr, pg, pb = words[p, 3], words[p, 4], words[p, 5]
                dx, dy, dz = words[p, 6], words[p, 7], words[p, 8]
            elif kind == JENSEN20:
                pr, pg, pb = rgbe_decode(u8[p, 12], u8[p, 13], u8[p, 14], u8[p, 15])
                dx, dy, dz = dir_decode_thetaphi(u8[p, 16], u8[p, 17])
            else:
                pr, pg, pb = half_decode(u16[p, 8]), half_decode(u16[p, 9]), half_decode(u16[p, 10])
                dx, dy, dz = decode_normal(u32[p, 3])
            # only photons arriving from the front of the surface
            if dx * nx + dy * ny + dz * nz < 0.0:
                sr += pr
                sg += pg
                sb += pb
        # L ≈ Σ ΔΦ / (π r²) (times the BRDF, here 1)
        inv = 1.0 / (math.pi * r2) if r2 > 0.0 else 0.0
        out[q, 0] = sr * inv
        out[q, 1] = sg * inv
        out[q, 2] = sb * inv


def gather(records, axis, queries, normals, k):
    """Photon-map radiance estimate Σ ΔΦ / (π r²) over the k nearest photons at each query.

    ``records``: a record array of any layout in heap order (:func:`pack_heap`); ``axis``: the
    tree's split axes (``tree.axis``); ``queries``, ``normals`` (M, 3). The search reads the
    positions from the records themselves (words 0..2), the decode of power and direction is
    the layout's. Photons with dir·n ≥ 0 (from behind) are skipped. Returns (M, 3). [Jensen01, radiance estimate]
    """
    layout = {v: key for key, v in LAYOUTS.items()}.get(records.dtype)
    if layout is None:
        raise ValueError(f"gather: not a photon layout: {records.dtype}")
    w = views(records)
    Q = np.ascontiguousarray(queries, np.float64).reshape(-1, 3)
    Nn = np.ascontiguousarray(normals, np.float64).reshape(-1, 3)
    out = np.empty((Q.shape[0], 3))
    _gather_kernel(LAYOUT_ID[layout], w["words"], w["u8"], w["u16"], w["u32"], axis, records.shape[0] - 1,
                   Q, Nn, int(k), out)
    return out
