"""Photon records (Lecture §14): exact sizes, and the round-trip error of every encoding."""
import math

import numpy as np
import pytest

from raylab.photons.kdtree import balance
from raylab.photons.layouts import (COS_THETA, LAYOUTS, decode_normal, dir_decode_thetaphi, dir_encode_thetaphi,
                                    encode_normal, gather, half_decode, half_encode, pack, pack_heap, rgbe_decode,
                                    rgbe_encode, unpack, views)


def unit_vectors(n, seed=0):
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    # and the hard places: the poles, the equator (z = 0, ±tiny), the seam φ = ±π, the axes
    t = np.linspace(0, 2 * np.pi, 2001)
    eq = np.stack([np.cos(t), np.sin(t), np.zeros_like(t)], 1)
    near = np.stack([np.cos(t), np.sin(t), np.full_like(t, 1e-4)], 1)
    near /= np.linalg.norm(near, axis=1, keepdims=True)
    seam = np.stack([-np.ones(50), np.linspace(-1e-3, 1e-3, 50), np.linspace(-1, 1, 50)], 1)
    seam /= np.linalg.norm(seam, axis=1, keepdims=True)
    axes = np.concatenate([np.eye(3), -np.eye(3)])
    return np.concatenate([d, eq, near, -near, seam, axes])


def angle(a, b):
    b = b / np.linalg.norm(b, axis=1, keepdims=True)
    c = np.clip((a * b).sum(1), -1.0, 1.0)
    return np.arccos(c)


def test01_itemsizes():
    assert LAYOUTS["float32"].itemsize == 40
    assert LAYOUTS["jensen20"].itemsize == 20
    assert LAYOUTS["normal24"].itemsize == 24
    for name, dt in LAYOUTS.items():
        rec = pack(name, np.zeros((5, 3)), np.ones((5, 3)), np.tile([0, 0, 1.0], (5, 1)))
        assert rec.dtype == dt and rec.nbytes == 5 * dt.itemsize
        w = views(rec)
        assert w["words"].shape == (5, dt.itemsize // 4)


def test02_rgbe_round_trip_within_2_to_minus_8_of_the_max_channel():
    rng = np.random.default_rng(1)
    c = rng.random((20000, 3)) * 10.0 ** rng.uniform(-30, 30, (20000, 1))
    c[:100, 1:] = 0.0                            # single-channel colours
    c[100:200] = c[100:200, :1]                  # grey
    worst = 0.0
    for r, g, b in c:
        R, G, B, E = rgbe_encode(r, g, b)
        assert 0 <= min(R, G, B) and max(R, G, B) <= 255 and 0 < E <= 255 and max(R, G, B) >= 128
        d = np.array(rgbe_decode(R, G, B, E))
        m = max(r, g, b)
        worst = max(worst, np.abs(d - (r, g, b)).max() / m)
    assert worst <= 2.0 ** -8 * (1 + 1e-12)
    assert worst > 2.0 ** -9                    # and the bound is not loose
    assert rgbe_encode(0.0, 0.0, 0.0) == (0, 0, 0, 0) and rgbe_decode(0, 0, 0, 0) == (0.0, 0.0, 0.0)


def test03_thetaphi_round_trip():
    d = unit_vectors(20000)
    dec = np.empty_like(d)
    for i, (x, y, z) in enumerate(d):
        t, p = dir_encode_thetaphi(x, y, z)
        assert 0 <= t <= 255 and 0 <= p <= 255
        dec[i] = dir_decode_thetaphi(t, p)
    err = angle(d, dec)
    # half a bin in θ (π/512) and in φ (π/256, on the equator): at most π/512·√5
    bound = math.pi / 512 * math.sqrt(5.0)
    assert err.max() <= bound * 1.001
    assert err.max() > 0.8 * bound
    np.testing.assert_allclose(np.linalg.norm(dec, axis=1), 1.0, rtol=1e-12)
    assert COS_THETA.shape == (256,)


def test04_encode_normal_round_trip_worst_at_the_equator():
    d = unit_vectors(20000)
    dec = np.array([decode_normal(encode_normal(x, y, z)) for x, y, z in d])
    # x within 1/32767 (even shorts), y within 0.5/32767, the sign of z exact
    assert np.abs(dec[:, 0] - d[:, 0]).max() <= 1.0 / 32767 * (1 + 1e-9)
    assert np.abs(dec[:, 1] - d[:, 1]).max() <= 0.5 / 32767 * (1 + 1e-9)
    assert np.all(np.signbit(dec[:, 2]) == (d[:, 2] < 0))
    err = angle(d, dec)
    eq = np.abs(d[:, 2]) < 0.01
    # measured (200 000 directions): 0.0081 rad at the equator, 1.1e-4 rad for |z| > 0.3, median 2.8e-5
    assert err[eq].max() < 0.0095
    assert err[np.abs(d[:, 2]) > 0.3].max() < 2e-4
    assert err.argmax() in np.flatnonzero(eq)
    u = encode_normal(0.0, 0.0, -1.0)
    assert 0 <= u < 2 ** 32 and decode_normal(u) == (0.0, 0.0, -1.0)


def test05_half_matches_numpy():
    rng = np.random.default_rng(2)
    x = np.concatenate([rng.normal(size=5000) * 10.0 ** rng.uniform(-9, 5, 5000), [0.0, -0.0, 65504.0, 65519.0,
                        65520.0, 1e6, 2.0 ** -24, 2.0 ** -25, 3 * 2.0 ** -26, 2.0 ** -14, 6.1e-5]])
    x = x.astype(np.float32).astype(np.float64)
    with np.errstate(over="ignore"):
        want = x.astype(np.float16).view(np.uint16)
    got = np.array([half_encode(v) for v in x], np.uint16)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(np.array([half_decode(int(h)) for h in want]), want.view(np.float16).astype(float))


def test06_pack_unpack_and_gather_agree_across_layouts():
    rng = np.random.default_rng(3)
    n = 5000
    pos = np.zeros((n, 3))
    pos[:, :2] = rng.random((n, 2))                         # photons on the floor z = 0
    dirs = rng.normal(size=(n, 3))
    dirs[:, 2] = -np.abs(dirs[:, 2]) - 1.0                  # travelling down into it (not grazing) ...
    dirs[:300, 2] *= -1.0                                   # ... except a few from below
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    power = rng.uniform(0.5, 1.5, (n, 3))
    tree = balance(pos)
    Q = np.column_stack([rng.random((200, 2)) * 0.8 + 0.1, np.zeros(200)])
    up = np.tile([0.0, 0.0, 1.0], (200, 1))
    est = {}
    for name in LAYOUTS:
        rec = pack(name, pos, power, dirs, np.arange(n) % 3)
        p, pw, d, f = unpack(rec)
        np.testing.assert_array_equal(p, pos.astype(np.float32))
        np.testing.assert_array_equal(f, np.arange(n) % 3)
        np.testing.assert_allclose(pw, power, rtol=2.0 ** -7)
        assert angle(dirs, d).max() < 0.014
        heap = pack_heap(name, tree, power, dirs)
        assert heap.shape == (n + 1,)
        np.testing.assert_array_equal(heap["pos"], tree.pos)
        np.testing.assert_array_equal(heap["flag"][1:], tree.axis[1:])
        est[name] = gather(heap, tree.axis, Q, up, 50)
    ref = est["float32"]
    assert np.all(ref > 0)
    for name in ("jensen20", "normal24"):
        # the same photons are found (same float32 positions); only the decode differs
        assert np.abs(est[name] / ref - 1).max() < 2.0 ** -7
    # brute force estimate for the float32 layout
    q0 = np.array([0.5, 0.5, 0.0])
    d2 = ((pos.astype(np.float32).astype(float) - q0) ** 2).sum(1)
    nn = np.argsort(d2)[:50]
    front = (dirs[nn, 2].astype(np.float32) < 0)
    want = power.astype(np.float32)[nn][front].astype(float).sum(0) / (math.pi * d2[nn].max())
    got = gather(pack_heap("float32", tree, power, dirs), tree.axis, q0[None], np.array([[0, 0, 1.0]]), 50)[0]
    np.testing.assert_allclose(got, want, rtol=1e-6)


def test07_pack_rejects_unknown_layout():
    with pytest.raises(ValueError):
        pack("float16", np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 3)))
