"""Mitsuba spectra as linear RGB, exactly as Mitsuba 3's RGB variants (``scalar_rgb``) convert them.

A ``<spectrum>`` element is either a constant (``value="0.5"``), a list of ``wavelength:value``
pairs (``value="400:0.1, 500:0.6, 600:0.3"``, nm, increasing) or a ``.spd`` file of
``wavelength value`` lines. Mitsuba's parser (``create_texture_from_spectrum``) turns it into an
RGB triple at load time:

* a constant ``c`` is the grey ``(c, c, c)`` -- except inside an ``<emitter>``, where a uniform
  spectrum is not white in sRGB (whose white point is D65) and becomes ``c · xyz_to_srgb(1, 1, 1)``
  ``= c · (1.20479, 0.948291, 0.908916)``;
* pairs are integrated against the CIE 1931 colour matching functions scaled by
  ``MI_CIE_Y_NORMALIZATION`` (1000 points over 360–830 nm, the spectrum linearly interpolated
  between the given points and zero outside them), *times the D65 illuminant* for reflectances
  but not for emitters, then converted with Mitsuba's XYZ → linear sRGB (Rec. 709) matrix
  (``spectrum_list_to_srgb`` of Mitsuba 3.9, which applies the normalisation itself); reflectances are
  clamped to [0, 1], emitters and unbounded quantities (``eta``, ``k``, ``int_ior``, ``ext_ior``,
  ``sigma_t``) only to ≥ 0 (with a warning naming the out-of-gamut colour, as Mitsuba does);
* ``<rgb>`` values are linear RGB as given (inside an emitter too: Mitsuba's ``d65`` plugin is
  the identity in RGB variants).

The tables below are the CIE 1931 2° observer and the CIE D65 illuminant at 5 nm from 360 to
830 nm (95 samples each), the same values Mitsuba stores (checked against ``mitsuba.cie1931_xyz``
and ``mitsuba.cie_d65`` in ``tests/scene/test_spectrum.py`` when the package is installed).

References
----------
.. [1] CIE 015:2004, *Colorimetry*, 3rd ed. (1931 standard observer, D65 illuminant).
.. [2] Mitsuba 3, ``src/core/spectrum.cpp`` (``spectrum_list_to_srgb``) and the XML parser
       (``create_texture_from_spectrum``).
"""
import os

import numpy as np

from raylab.scene.errors import scene_warn

__all__ = ["CIE_MIN", "CIE_MAX", "CIE_Y_NORMALIZATION", "CIE_D65_NORMALIZATION", "XYZ_TO_SRGB",
           "SRGB_TO_XYZ", "UNBOUNDED_NAMES", "cie1931_xyz", "cie_d65", "xyz_to_srgb", "srgb_to_xyz",
           "spectrum_list_to_srgb", "parse_spectrum_pairs", "read_spd", "spectrum_to_rgb"]

CIE_MIN = 360.0
CIE_MAX = 830.0
_CIE_SAMPLES = 95

CIE_Y_NORMALIZATION = 1.0 / 106.75025939941406
"""Scales the CIE curves so that a unit spectrum integrates to luminance 1 (``MI_CIE_Y_NORMALIZATION``)."""
CIE_D65_NORMALIZATION = 0.010101273599490354
"""Scales the D65 table so that D65 integrates to luminance 1 (``MI_CIE_D65_NORMALIZATION``)."""

# Mitsuba's matrices are single-precision constants; keep their float32 values so that the
# conversion agrees with Mitsuba's to the last bit it has.
XYZ_TO_SRGB = np.array([[3.240479, -1.537150, -0.498535],
                        [-0.969256, 1.875991, 0.041556],
                        [0.055648, -0.204043, 1.057311]], dtype=np.float32).astype(np.float64)
SRGB_TO_XYZ = np.array([[0.412453, 0.357580, 0.180423],
                        [0.212671, 0.715160, 0.072169],
                        [0.019334, 0.119193, 0.950227]], dtype=np.float32).astype(np.float64)

UNBOUNDED_NAMES = frozenset({"eta", "k", "int_ior", "ext_ior", "sigma_t"})
"""Parameter names Mitsuba treats as unbounded spectra (not clamped to [0, 1], no D65 weighting rule)."""

_CIE_X = np.array([
    1.299e-04, 2.321e-04, 4.149e-04, 7.416e-04, 1.368e-03, 2.236e-03, 4.243e-03, 7.65e-03,
    1.431e-02, 2.319e-02, 4.351e-02, 7.763e-02, 1.3438e-01, 2.1477e-01, 2.839e-01, 3.285e-01,
    3.4828e-01, 3.4806e-01, 3.362e-01, 3.187e-01, 2.908e-01, 2.511e-01, 1.9536e-01, 1.421e-01,
    9.564e-02, 5.795001e-02, 3.201e-02, 1.47e-02, 4.9e-03, 2.4e-03, 9.3e-03, 2.91e-02,
    6.327e-02, 1.096e-01, 1.655e-01, 2.257499e-01, 2.904e-01, 3.597e-01, 4.334499e-01,
    5.120501e-01, 5.945e-01, 6.784e-01, 7.621e-01, 8.425e-01, 9.163e-01, 9.786e-01, 1.0263e+00,
    1.0567e+00, 1.0622e+00, 1.0456e+00, 1.0026e+00, 9.384e-01, 8.544499e-01, 7.514e-01,
    6.424e-01, 5.419e-01, 4.479e-01, 3.608e-01, 2.835e-01, 2.187e-01, 1.649e-01, 1.212e-01,
    8.74e-02, 6.36e-02, 4.677e-02, 3.29e-02, 2.27e-02, 1.584e-02, 1.135916e-02, 8.110916e-03,
    5.790346e-03, 4.109457e-03, 2.899327e-03, 2.04919e-03, 1.439971e-03, 9.999493e-04,
    6.900786e-04, 4.760213e-04, 3.323011e-04, 2.348261e-04, 1.661505e-04, 1.17413e-04,
    8.307527e-05, 5.870652e-05, 4.150994e-05, 2.935326e-05, 2.067383e-05, 1.455977e-05,
    1.025398e-05, 7.221456e-06, 5.085868e-06, 3.581652e-06, 2.522525e-06, 1.776509e-06,
    1.251141e-06])

_CIE_Y = np.array([
    3.917e-06, 6.965e-06, 1.239e-05, 2.202e-05, 3.9e-05, 6.4e-05, 1.2e-04, 2.17e-04, 3.96e-04,
    6.4e-04, 1.21e-03, 2.18e-03, 4e-03, 7.3e-03, 1.16e-02, 1.684e-02, 2.3e-02, 2.98e-02,
    3.8e-02, 4.8e-02, 6e-02, 7.39e-02, 9.098e-02, 1.126e-01, 1.3902e-01, 1.693e-01, 2.0802e-01,
    2.586e-01, 3.23e-01, 4.073e-01, 5.03e-01, 6.082e-01, 7.1e-01, 7.932e-01, 8.62e-01,
    9.148501e-01, 9.54e-01, 9.803e-01, 9.949501e-01, 1e+00, 9.95e-01, 9.786e-01, 9.52e-01,
    9.154e-01, 8.7e-01, 8.163e-01, 7.57e-01, 6.949e-01, 6.31e-01, 5.668e-01, 5.03e-01,
    4.412e-01, 3.81e-01, 3.21e-01, 2.65e-01, 2.17e-01, 1.75e-01, 1.382e-01, 1.07e-01, 8.16e-02,
    6.1e-02, 4.458e-02, 3.2e-02, 2.32e-02, 1.7e-02, 1.192e-02, 8.21e-03, 5.723e-03, 4.102e-03,
    2.929e-03, 2.091e-03, 1.484e-03, 1.047e-03, 7.4e-04, 5.2e-04, 3.611e-04, 2.492e-04,
    1.719e-04, 1.2e-04, 8.48e-05, 6e-05, 4.24e-05, 3e-05, 2.12e-05, 1.499e-05, 1.06e-05,
    7.4657e-06, 5.2578e-06, 3.7029e-06, 2.6078e-06, 1.8366e-06, 1.2934e-06, 9.1093e-07,
    6.4153e-07, 4.5181e-07])

_CIE_Z = np.array([
    6.061e-04, 1.086e-03, 1.946e-03, 3.486e-03, 6.450001e-03, 1.054999e-02, 2.005001e-02,
    3.621e-02, 6.785001e-02, 1.102e-01, 2.074e-01, 3.713e-01, 6.456e-01, 1.0390501e+00,
    1.3856e+00, 1.62296e+00, 1.74706e+00, 1.7826e+00, 1.77211e+00, 1.7441e+00, 1.6692e+00,
    1.5281e+00, 1.28764e+00, 1.0419e+00, 8.129501e-01, 6.162e-01, 4.6518e-01, 3.533e-01,
    2.72e-01, 2.123e-01, 1.582e-01, 1.117e-01, 7.824999e-02, 5.725001e-02, 4.216e-02, 2.984e-02,
    2.03e-02, 1.34e-02, 8.749999e-03, 5.749999e-03, 3.9e-03, 2.749999e-03, 2.1e-03, 1.8e-03,
    1.650001e-03, 1.4e-03, 1.1e-03, 1e-03, 8e-04, 6e-04, 3.4e-04, 2.4e-04, 1.9e-04, 1e-04,
    4.999999e-05, 3e-05, 2e-05, 1e-05, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])

_D65 = np.array([
    46.6383, 49.3637, 52.0891, 51.0323, 49.9755, 52.3118, 54.6482, 68.7015, 82.7549, 87.1204,
    91.486, 92.4589, 93.4318, 90.057, 86.6823, 95.7736, 104.865, 110.936, 117.008, 117.41,
    117.812, 116.336, 114.861, 115.392, 115.923, 112.367, 108.811, 109.082, 109.354, 108.578,
    107.802, 106.296, 104.79, 106.239, 107.689, 106.047, 104.405, 104.225, 104.046, 102.023,
    100, 98.1671, 96.3342, 96.0611, 95.788, 92.2368, 88.6856, 89.3459, 90.0062, 89.8026,
    89.5991, 88.6489, 87.6987, 85.4936, 83.2886, 83.4939, 83.6992, 81.863, 80.0268, 80.1207,
    80.2146, 81.2462, 82.2778, 80.281, 78.2842, 74.0027, 69.7213, 70.6652, 71.6091, 72.979,
    74.349, 67.9765, 61.604, 65.7448, 69.8856, 72.4863, 75.087, 69.3398, 63.5927, 55.0054,
    46.4182, 56.6118, 66.8054, 65.0941, 63.3828, 63.8434, 64.304, 61.8779, 59.4519, 55.7054,
    51.959, 54.6998, 57.4406, 58.8765, 60.3125])

_CIE_XYZ = np.stack([_CIE_X, _CIE_Y, _CIE_Z], axis=1).astype(np.float32).astype(np.float64)
_D65 = _D65.astype(np.float64)


def _lerp_table(table, w):
    """Linear interpolation on the 5 nm grid, zero outside [360, 830] nm (Mitsuba's ``cie1931_xyz``)."""
    w = np.asarray(w, dtype=np.float64)
    t = (w - CIE_MIN) * ((_CIE_SAMPLES - 1) / (CIE_MAX - CIE_MIN))
    i0 = np.clip(np.floor(t).astype(np.int64), 0, _CIE_SAMPLES - 2)
    w1 = t - i0
    w0 = 1.0 - w1
    if table.ndim == 2:
        v = w0[..., None] * table[i0] + w1[..., None] * table[i0 + 1]
        inside = ((w >= CIE_MIN) & (w <= CIE_MAX))[..., None]
    else:
        v = w0 * table[i0] + w1 * table[i0 + 1]
        inside = (w >= CIE_MIN) & (w <= CIE_MAX)
    return np.where(inside, v, 0.0)


def cie1931_xyz(wavelength):
    """CIE 1931 colour matching functions (x̄, ȳ, z̄) at ``wavelength`` nm; shape ``(..., 3)``."""
    return _lerp_table(_CIE_XYZ, wavelength)


def cie_d65(wavelength):
    """The CIE D65 illuminant at ``wavelength`` nm, normalised to unit luminance (Mitsuba's ``cie_d65``)."""
    return _lerp_table(_D65, wavelength) * CIE_D65_NORMALIZATION


def xyz_to_srgb(xyz):
    """CIE XYZ → linear Rec. 709 RGB (Mitsuba's matrix)."""
    return np.asarray(xyz, dtype=np.float64) @ XYZ_TO_SRGB.T


def srgb_to_xyz(rgb):
    """Linear Rec. 709 RGB → CIE XYZ (Mitsuba's matrix)."""
    return np.asarray(rgb, dtype=np.float64) @ SRGB_TO_XYZ.T


def spectrum_list_to_srgb(wavelengths, values, bounded=True, d65=False, context=None):
    """Integrate a piecewise-linear spectrum to linear sRGB, as Mitsuba's ``spectrum_list_to_srgb``.

    Parameters
    ----------
    wavelengths, values : sequence of float
        Sample points (nm, increasing) and values; the spectrum is linear in between and zero
        outside ``[wavelengths[0], wavelengths[-1]]``.
    bounded : bool
        Clamp the result to [0, 1] (reflectances); otherwise only negative components are clamped.
    d65 : bool
        Weight the integrand by the D65 illuminant (Mitsuba does so for reflectances).
    context : tuple, optional
        ``(file, line, element)`` for the out-of-gamut warning.

    Notes
    -----
    XYZ = N_Y · Σᵢ x̄ȳz̄(λᵢ) · s(λᵢ) · [D65(λᵢ)] · (830 − 360)/1000 over λᵢ = 360 + i·470/999,
    i = 0..999, N_Y = ``CIE_Y_NORMALIZATION`` (so a unit spectrum has luminance ≈ 1; Mitsuba
    divides by the number of points, not of intervals; kept for exactness).
    """
    wl = np.asarray(wavelengths, dtype=np.float64).ravel()
    val = np.asarray(values, dtype=np.float64).ravel()
    if wl.size != val.size or wl.size < 2:
        raise ValueError(f"a spectrum needs at least two wavelength:value pairs, got {wl.size}")
    if np.any(np.diff(wl) < 0):
        raise ValueError("wavelengths must be specified in increasing order")
    steps = 1000
    w = CIE_MIN + (np.arange(steps) / (steps - 1)) * (CIE_MAX - CIE_MIN)
    w = w[(w >= wl[0]) & (w <= wl[-1])]
    # Mitsuba's find_interval: the last i with wl[i] <= w, clamped to [0, n-2].
    idx = np.clip(np.searchsorted(wl, w, side="right") - 1, 0, wl.size - 2)
    w0, w1 = wl[idx], wl[idx + 1]
    v0, v1 = val[idx], val[idx + 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        v = ((w - w1) * v0 + (w0 - w) * v1) / (w0 - w1)
    v = np.where(w0 == w1, v0, v)
    weight = v * (cie_d65(w) if d65 else 1.0)
    xyz = (cie1931_xyz(w) * weight[:, None]).sum(axis=0) * ((CIE_MAX - CIE_MIN) / steps) * CIE_Y_NORMALIZATION
    rgb = xyz_to_srgb(xyz)
    ctx = context or (None, None, None)
    if bounded and np.any((rgb < 0.0) | (rgb > 1.0)):
        scene_warn(f"spectrum: clamping out-of-gamut colour {rgb.tolist()} to [0, 1]", *ctx)
        rgb = np.clip(rgb, 0.0, 1.0)
    elif not bounded and np.any(rgb < 0.0):
        scene_warn(f"spectrum: clamping out-of-gamut colour {rgb.tolist()} to >= 0", *ctx)
        rgb = np.maximum(rgb, 0.0)
    return rgb


def parse_spectrum_pairs(text):
    """``"400:0.1, 500:0.6"`` → (wavelengths, values) arrays; ``ValueError`` on a malformed token."""
    tokens = [t for t in text.replace(",", " ").split() if t]
    wl, val = [], []
    for tok in tokens:
        pair = tok.split(":")
        if len(pair) != 2:
            raise ValueError(f"invalid spectrum token {tok!r} (expected wavelength:value pairs)")
        try:
            wl.append(float(pair[0]))
            val.append(float(pair[1]))
        except ValueError:
            raise ValueError(f"could not parse wavelength:value pair {tok!r}") from None
        if not (np.isfinite(wl[-1]) and np.isfinite(val[-1])):
            raise ValueError(f"wavelength:value pair {tok!r}: expected finite numbers (NaN and Inf are not allowed)")
    return np.array(wl), np.array(val)


def read_spd(path):
    """Read a Mitsuba ``.spd`` file: ``wavelength value`` per line, ``#`` starts a comment."""
    path = os.fspath(path)
    if not path.lower().endswith(".spd"):
        raise ValueError(f"spectrum file {path!r}: only the textual '.spd' format is supported")
    wl, val = [], []
    with open(path, "r", encoding="utf-8") as fh:
        for lineno, line in enumerate(fh, 1):
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            parts = line.split()
            if len(parts) != 2:
                raise ValueError(f"{path}:{lineno}: expected 'wavelength value', got {line!r}")
            try:
                wl.append(float(parts[0]))
                val.append(float(parts[1]))
            except ValueError:
                raise ValueError(f"{path}:{lineno}: could not parse {line!r}") from None
            if not (np.isfinite(wl[-1]) and np.isfinite(val[-1])):
                raise ValueError(f"{path}:{lineno}: expected finite numbers, got {line!r}")
    return np.array(wl), np.array(val)


def spectrum_to_rgb(value=None, wavelengths=None, values=None, within_emitter=False, name="",
                    context=None):
    """The RGB triple Mitsuba's RGB variants give a ``<spectrum>`` (see the module docstring).

    Parameters
    ----------
    value : float, optional
        A constant spectrum.
    wavelengths, values : array_like, optional
        A sampled spectrum (instead of ``value``), raw values as written in the file.
    within_emitter : bool
        The element is a parameter of an ``<emitter>`` (radiance, intensity, irradiance).
    name : str
        Parameter name; ``eta``/``k``/``int_ior``/``ext_ior``/``sigma_t`` are unbounded.
    """
    unbounded = name in UNBOUNDED_NAMES
    if wavelengths is None:
        c = float(value)
        if within_emitter and not unbounded:
            return c * xyz_to_srgb(np.ones(3))
        return np.full(3, c)
    vals = np.asarray(values, dtype=np.float64)
    return spectrum_list_to_srgb(wavelengths, vals, bounded=not (within_emitter or unbounded),
                                 d65=not (within_emitter and not unbounded), context=context)
