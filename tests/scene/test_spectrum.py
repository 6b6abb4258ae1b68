"""Mitsuba spectra → linear RGB (raylab.scene.spectrum), cheapest checks first.

Reference triples marked "Mitsuba 3.9.1" were printed by ``mitsuba.traverse`` of scenes loaded
with the ``scalar_rgb`` variant; tests/scene/test_mitsuba_conventions.py recomputes them with the
installed package when it is importable.
"""
import numpy as np
import pytest

from raylab.scene import spectrum as sp
from raylab.scene.errors import SceneWarning


def test_xyz_srgb_matrices_are_inverse():
    np.testing.assert_allclose(sp.XYZ_TO_SRGB @ sp.SRGB_TO_XYZ, np.eye(3), atol=2e-6)


def test_cie_tables_shape_and_interpolation():
    ws = 360.0 + 5.0 * np.arange(95)
    xyz = sp.cie1931_xyz(ws)
    assert xyz.shape == (95, 3)
    # linear in between the 5 nm samples, zero outside [360, 830]
    mid = sp.cie1931_xyz(ws[:-1] + 2.5)
    np.testing.assert_allclose(mid, 0.5 * (xyz[:-1] + xyz[1:]), rtol=1e-12, atol=1e-15)
    assert np.all(sp.cie1931_xyz(np.array([359.9, 830.1])) == 0.0)
    # ȳ peaks at 555 nm with value 1 (the CIE 1931 standard observer)
    assert sp.cie1931_xyz(555.0)[1] == pytest.approx(1.0)
    assert ws[np.argmax(xyz[:, 1])] == 555.0


def test_normalisations_give_unit_luminance():
    w = np.linspace(360, 830, 47001)
    dw = w[1] - w[0]
    y = sp.cie1931_xyz(w)[:, 1]
    assert np.sum(y) * dw * sp.CIE_Y_NORMALIZATION == pytest.approx(1.0, rel=2e-3)
    assert np.sum(y * sp.cie_d65(w)) * dw * sp.CIE_Y_NORMALIZATION == pytest.approx(1.0, rel=2e-3)


def test_constant_spectrum_reflectance_and_emitter():
    np.testing.assert_array_equal(sp.spectrum_to_rgb(0.3), [0.3, 0.3, 0.3])
    # Inside an emitter a uniform spectrum is not sRGB white: c * xyz_to_srgb(1, 1, 1)
    e = sp.spectrum_to_rgb(2.0, within_emitter=True)
    np.testing.assert_allclose(e, 2.0 * sp.xyz_to_srgb(np.ones(3)))
    np.testing.assert_allclose(e / 2.0, [1.20479, 0.948291, 0.908916], rtol=1e-5)   # Mitsuba 3.9.1
    # an unbounded quantity (an IOR) inside no emitter stays grey
    np.testing.assert_array_equal(sp.spectrum_to_rgb(1.5, name="int_ior"), [1.5, 1.5, 1.5])


def test_flat_sampled_spectrum_is_white_for_reflectance():
    # D65-weighted integration of a flat unit reflectance gives (almost exactly) sRGB white
    rgb = sp.spectrum_to_rgb(wavelengths=[360, 830], values=[1.0, 1.0])
    np.testing.assert_allclose(rgb, [1, 1, 1], atol=2e-3)
    # without D65 (emitters) it matches the constant-emitter conversion
    e = sp.spectrum_to_rgb(wavelengths=[360, 830], values=[1.0, 1.0], within_emitter=True)
    np.testing.assert_allclose(e, sp.spectrum_to_rgb(1.0, within_emitter=True), rtol=2e-3)


def test_known_values_from_mitsuba():
    refl = sp.spectrum_to_rgb(wavelengths=[400, 500, 600, 700], values=[0.5, 0.8, 0.2, 0.3])
    np.testing.assert_allclose(refl, [0.0672221, 0.565654, 0.682615], rtol=2e-5)       # Mitsuba 3.9.1
    em = sp.spectrum_to_rgb(wavelengths=[400, 500, 600, 700], values=[0.5, 1, 2, 0.3], within_emitter=True)
    np.testing.assert_allclose(em, [2.16376, 1.39619, 0.592397], rtol=2e-5)             # Mitsuba 3.9.1


def test_linearity_and_scaling():
    wl = np.array([380.0, 450.0, 520.0, 610.0, 700.0, 780.0])
    a = np.array([0.1, 0.9, 0.3, 0.2, 0.8, 0.4])
    b = np.array([0.5, 0.2, 0.7, 0.6, 0.1, 0.3])
    fa = sp.spectrum_to_rgb(wavelengths=wl, values=a, within_emitter=True)
    fb = sp.spectrum_to_rgb(wavelengths=wl, values=b, within_emitter=True)
    fab = sp.spectrum_to_rgb(wavelengths=wl, values=a + 3 * b, within_emitter=True)
    np.testing.assert_allclose(fab, fa + 3 * fb, rtol=1e-12)


def test_out_of_gamut_reflectance_is_clamped_with_a_warning():
    # a narrow spike at 520 nm is far outside the sRGB gamut (negative red and blue)
    with pytest.warns(SceneWarning, match="out-of-gamut"):
        rgb = sp.spectrum_to_rgb(wavelengths=[515, 520, 525], values=[0, 1, 0])
    assert np.all(rgb >= 0) and np.all(rgb <= 1)
    with pytest.warns(SceneWarning, match="clamping"):
        em = sp.spectrum_to_rgb(wavelengths=[515, 520, 525], values=[0, 50, 0], within_emitter=True)
    assert np.all(em >= 0) and em[1] > 0


def test_parse_pairs_and_errors():
    wl, v = sp.parse_spectrum_pairs("400:0.1, 500:0.2 600:0.3")
    np.testing.assert_array_equal(wl, [400, 500, 600])
    np.testing.assert_array_equal(v, [0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="wavelength:value"):
        sp.parse_spectrum_pairs("400:0.1, 500")
    with pytest.raises(ValueError, match="could not parse"):
        sp.parse_spectrum_pairs("400:abc")
    with pytest.raises(ValueError, match="increasing"):
        sp.spectrum_list_to_srgb([500, 400], [1, 1])


def test_read_spd(tmp_path):
    f = tmp_path / "s.spd"
    f.write_text("# a comment\n400 0.5\n500 0.8 # trailing\n\n600 0.2\n700 0.3\n")
    wl, v = sp.read_spd(f)
    np.testing.assert_array_equal(wl, [400, 500, 600, 700])
    np.testing.assert_array_equal(v, [0.5, 0.8, 0.2, 0.3])
    bad = tmp_path / "bad.spd"
    bad.write_text("400 0.5 7\n")
    with pytest.raises(ValueError, match="bad.spd:1"):
        sp.read_spd(bad)
    with pytest.raises(ValueError, match=".spd"):
        sp.read_spd(tmp_path / "s.txt")
