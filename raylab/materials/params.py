"""Python-side material constructors: validated parameter rows in the layout of ``raylab.scene.arrays``.

Each constructor returns a :class:`MaterialSpec` ``(type, flags, params)`` whose ``params`` is a
float64 vector of length ``MAT_NPARAM`` laid out exactly as documented next to the ``MAT_*`` codes
in :mod:`raylab.scene.arrays`. The scene builder stacks these rows into ``mat_type``,
``mat_flags`` and ``mat_param``; the kernels in :mod:`raylab.materials.bsdf` read them.

Names and defaults follow Mitsuba 3's plugins (``diffuse``, ``conductor`` with ``material="none"``,
``roughconductor``, ``dielectric``, ``thindielectric``, ``plastic``, ``twosided``) so that the
XML loader can pass its attributes straight through; ``phong`` and ``lecture`` are the lecture's
own models (Lecture §8: the normalised Phong lobe and the kd/ks/kt lobe selection).

An index of refraction may be a number or one of Mitsuba's material names (:data:`IOR_TABLE`,
from ``include/mitsuba/render/ior.h``), case-insensitive: ``"bk7"`` is 1.5046, ``"air"`` 1.000277.
"""
from typing import NamedTuple

import numpy as np

from raylab.scene.arrays import (MAT_CONDUCTOR, MAT_DIELECTRIC, MAT_DIFFUSE, MAT_LECTURE, MAT_NPARAM, MAT_PHONG,
                                 MAT_PLASTIC, MAT_ROUGHCONDUCTOR, MAT_THINDIELECTRIC, MATF_TWOSIDED)

__all__ = ["MaterialSpec", "IOR_TABLE", "lookup_ior", "fresnel_diffuse_reflectance", "diffuse", "phong",
           "conductor", "roughconductor", "dielectric", "thindielectric", "plastic", "lecture",
           "twosided", "DEFAULT_MATERIAL"]

IOR_TABLE = {
    # gases
    "vacuum": 1.0, "helium": 1.000036, "hydrogen": 1.000132, "air": 1.000277, "carbon dioxide": 1.00045,
    # liquids
    "water": 1.3330, "acetone": 1.36, "ethanol": 1.361, "carbon tetrachloride": 1.461, "glycerol": 1.4729,
    "benzene": 1.501, "silicone oil": 1.52045, "bromine": 1.661,
    # solids
    "water ice": 1.31, "fused quartz": 1.458, "pyrex": 1.470, "acrylic glass": 1.49, "polypropylene": 1.49,
    "bk7": 1.5046, "sodium chloride": 1.544, "amber": 1.55, "pet": 1.5750, "diamond": 2.419,
}
"""Mitsuba 3's named indices of refraction (Hecht, *Optics*, 4th ed., ~589 nm)."""


class MaterialSpec(NamedTuple):
    """One material row: ``type`` a ``MAT_*`` code, ``flags`` a ``MATF_*`` bit set, ``params`` (16,) float64."""
    type: int
    flags: int
    params: np.ndarray


def lookup_ior(value, what="ior"):
    """An index of refraction from a number or a Mitsuba material name (see :data:`IOR_TABLE`).

    Raises ``ValueError`` naming ``what`` for an unknown name or a non-positive value.
    """
    if isinstance(value, str):
        key = value.strip().lower()
        if key not in IOR_TABLE:
            raise ValueError(f"{what}: unknown material name {value!r}; known names: {', '.join(sorted(IOR_TABLE))}")
        return IOR_TABLE[key]
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{what}: expected a number or a material name, got {value!r}") from None
    if not np.isfinite(v) or v <= 0.0:
        raise ValueError(f"{what}: index of refraction must be a positive finite number, got {value!r}")
    return v


def fresnel_diffuse_reflectance(eta):
    """Diffuse Fresnel reflectance Fdr(η): the fraction of uniformly diffuse light reflected.

    Notes
    -----
    Mitsuba's ``fresnel_diffuse_reflectance``: for η < 1 the fit of Egan & Hilgeman (1973),
    ``-1.4399 η² + 0.7099 η + 0.6681 + 0.0636/η``; for η ≥ 1 the fit of d'Eon & Irving (2011), a
    quintic in 1/η. ``plastic`` uses ``Fdr(1/η)`` for light trapped inside the coating
    (0.5968 for η = 1.5).

    References
    ----------
    .. [1] W. G. Egan, T. W. Hilgeman, *Optical Properties of Inhomogeneous Materials*, 1979.
    .. [2] E. d'Eon, G. Irving, "A quantized-diffusion model for rendering translucent materials", 2011.
    """
    eta = float(eta)
    if eta <= 0.0:
        raise ValueError(f"fresnel_diffuse_reflectance: eta must be positive, got {eta}")
    if eta < 1.0:
        return -1.4399 * eta * eta + 0.7099 * eta + 0.6681 + 0.0636 / eta
    ie = 1.0 / eta
    return (0.919317 - 3.4793 * ie + 6.75335 * ie ** 2 - 7.80989 * ie ** 3
            + 4.98554 * ie ** 4 - 1.36881 * ie ** 5)


def _rgb(value, what, lo=0.0, hi=None):
    """A scalar or 3-sequence as a float64 RGB triple, checked to lie in [lo, hi]."""
    try:
        a = np.asarray(value, dtype=np.float64).reshape(-1) if not isinstance(value, str) else None
    except (TypeError, ValueError):
        a = None
    if a is None or a.size not in (1, 3):
        raise ValueError(f"{what}: expected a number or 3 RGB values, got {value!r}")
    if a.size == 1:
        a = np.repeat(a, 3)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{what}: values must be finite, got {value!r}")
    if lo is not None and np.any(a < lo):
        raise ValueError(f"{what}: values must be >= {lo}, got {value!r}")
    if hi is not None and np.any(a > hi):
        raise ValueError(f"{what}: values must be <= {hi}, got {value!r}")
    return a


def _positive(value, what, allow_zero=False):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{what}: expected a number, got {value!r}") from None
    if not np.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        raise ValueError(f"{what}: expected a {'non-negative' if allow_zero else 'positive'} finite number, "
                         f"got {value!r}")
    return v


def _row():
    return np.zeros(MAT_NPARAM, dtype=np.float64)


def diffuse(reflectance=0.5):
    """Lambertian BRDF f = ρ/π (Mitsuba ``diffuse``, one-sided). Lecture §3, §8."""
    p = _row()
    p[0:3] = _rgb(reflectance, "diffuse.reflectance", 0.0, 1.0)
    return MaterialSpec(MAT_DIFFUSE, 0, p)


def phong(kd=0.5, ks=0.2, exponent=30.0):
    """Lambert plus the lecture's normalised Phong lobe (one-sided).

    f = kd/π + ks · (e + 2)/(2π) · cosᵉα, α the angle between wi and the mirror direction of wo.
    kd + ks must not exceed 1 per channel (energy conservation at normal incidence).
    """
    p = _row()
    kd = _rgb(kd, "phong.kd", 0.0, 1.0)
    ks = _rgb(ks, "phong.ks", 0.0, 1.0)
    if np.any(kd + ks > 1.0 + 1e-12):
        raise ValueError(f"phong: kd + ks must be <= 1 per channel, got kd={kd.tolist()}, ks={ks.tolist()}")
    p[0:3] = kd
    p[3:6] = ks
    p[6] = _positive(exponent, "phong.exponent", allow_zero=True)
    return MaterialSpec(MAT_PHONG, 0, p)


def conductor(specular_reflectance=1.0, material="none"):
    """Perfect mirror with F = specular_reflectance (Mitsuba ``conductor`` with ``material="none"``)."""
    if str(material).lower() != "none":
        raise ValueError(f"conductor: only material='none' (F = specular_reflectance) is supported, got {material!r}")
    p = _row()
    p[0:3] = _rgb(specular_reflectance, "conductor.specular_reflectance", 0.0, 1.0)
    return MaterialSpec(MAT_CONDUCTOR, 0, p)


def roughconductor(alpha=0.1, specular_reflectance=1.0, alpha_v=None, sample_visible=True,
                   distribution="ggx", material="none"):
    """GGX rough conductor (Mitsuba ``roughconductor``, material none): F = specular_reflectance.

    ``alpha`` is α_u (and α_v unless ``alpha_v`` is given); visible-normal sampling by default.
    """
    if str(distribution).lower() != "ggx":
        raise ValueError(f"roughconductor: only distribution='ggx' is supported, got {distribution!r}")
    if str(material).lower() != "none":
        raise ValueError(f"roughconductor: only material='none' is supported, got {material!r}")
    au = _positive(alpha, "roughconductor.alpha")
    av = au if alpha_v is None else _positive(alpha_v, "roughconductor.alpha_v")
    # Below ~1e-4 the GGX peak overflows float64 products; Mitsuba clamps the same way.
    au, av = max(au, 1e-4), max(av, 1e-4)
    p = _row()
    p[0:3] = _rgb(specular_reflectance, "roughconductor.specular_reflectance", 0.0, 1.0)
    p[3] = au
    p[4] = av
    p[5] = 1.0 if sample_visible else 0.0
    return MaterialSpec(MAT_ROUGHCONDUCTOR, 0, p)


def _eta(int_ior, ext_ior, who):
    i = lookup_ior(int_ior, f"{who}.int_ior")
    e = lookup_ior(ext_ior, f"{who}.ext_ior")
    return i / e


def dielectric(int_ior=1.5046, ext_ior=1.000277, specular_reflectance=1.0, specular_transmittance=1.0):
    """Smooth dielectric (Mitsuba ``dielectric``): exact unpolarised Fresnel, η = int_ior/ext_ior."""
    p = _row()
    p[0] = _eta(int_ior, ext_ior, "dielectric")
    p[1:4] = _rgb(specular_reflectance, "dielectric.specular_reflectance", 0.0, 1.0)
    p[4:7] = _rgb(specular_transmittance, "dielectric.specular_transmittance", 0.0, 1.0)
    return MaterialSpec(MAT_DIELECTRIC, MATF_TWOSIDED, p)


def thindielectric(int_ior=1.5046, ext_ior=1.000277, specular_reflectance=1.0, specular_transmittance=1.0):
    """Thin dielectric pane (Mitsuba ``thindielectric``): R' = 2R/(1+R), straight-through transmission."""
    p = _row()
    p[0] = _eta(int_ior, ext_ior, "thindielectric")
    p[1:4] = _rgb(specular_reflectance, "thindielectric.specular_reflectance", 0.0, 1.0)
    p[4:7] = _rgb(specular_transmittance, "thindielectric.specular_transmittance", 0.0, 1.0)
    return MaterialSpec(MAT_THINDIELECTRIC, MATF_TWOSIDED, p)


def plastic(diffuse_reflectance=0.5, int_ior=1.49, ext_ior=1.000277, nonlinear=False, specular_reflectance=1.0):
    """Smooth plastic (Mitsuba ``plastic``, one-sided): Fresnel mirror coat over a diffuse base.

    Stores η, ``fdr_int = Fdr(1/η)`` (Egan–Hilgeman fit, :func:`fresnel_diffuse_reflectance`) and the
    nonlinear flag; see :mod:`raylab.materials.bsdf` for the lobes.
    """
    p = _row()
    eta = _eta(int_ior, ext_ior, "plastic")
    p[0:3] = _rgb(diffuse_reflectance, "plastic.diffuse_reflectance", 0.0, 1.0)
    p[3] = eta
    p[4] = fresnel_diffuse_reflectance(1.0 / eta)
    p[5] = 1.0 if nonlinear else 0.0
    p[6:9] = _rgb(specular_reflectance, "plastic.specular_reflectance", 0.0, 1.0)
    return MaterialSpec(MAT_PLASTIC, 0, p)


def lecture(kd=0.5, ks=0.0, exponent=0.0, kt=0.0, eta=1.5):
    """The lecture's material: diffuse kd, Phong/mirror ks (exponent 0 = perfect mirror), refraction kt.

    Lecture §8 ("Не только диффузная BRDF"): a lobe is chosen with probability P/Σ, P = max(k.r, k.g, k.b),
    Σ = Pd + Ps + Pt, and the chosen lobe's colour is divided by P/Σ. kd + ks + kt ≤ 1 per channel.
    Two-sided: it is evaluated on the side of wo (the lecture's ``invSign``).

    ``exponent=0`` means the perfect (delta) mirror, the limit e → ∞ of the Phong lobe. This is
    raylab's convention, not the slide's: the slide's ``MapSampleToCosineDistribution`` with
    e = 0 draws cos α = 1 − r₂, the *uniform* hemisphere about the mirror direction, i.e. the
    lobe ks/π — to get that lobe use a tiny positive exponent. ``lectures/08_path_tracing.py``
    shows both (Lecture §8 errata, ``08_phong_lobe.png``).
    """
    p = _row()
    kd = _rgb(kd, "lecture.kd", 0.0, 1.0)
    ks = _rgb(ks, "lecture.ks", 0.0, 1.0)
    kt = _rgb(kt, "lecture.kt", 0.0, 1.0)
    if np.any(kd + ks + kt > 1.0 + 1e-12):
        raise ValueError(f"lecture: kd + ks + kt must be <= 1 per channel, got kd={kd.tolist()}, "
                         f"ks={ks.tolist()}, kt={kt.tolist()}")
    p[0:3] = kd
    p[3:6] = ks
    p[6] = _positive(exponent, "lecture.exponent", allow_zero=True)
    p[7:10] = kt
    p[10] = lookup_ior(eta, "lecture.eta")
    return MaterialSpec(MAT_LECTURE, MATF_TWOSIDED, p)


def twosided(spec):
    """Mitsuba ``twosided``: the same BSDF on both sides (the frame flips to the side of wo)."""
    if not isinstance(spec, MaterialSpec):
        raise ValueError(f"twosided: expected a MaterialSpec, got {type(spec).__name__}")
    return MaterialSpec(spec.type, spec.flags | MATF_TWOSIDED, spec.params.copy())


DEFAULT_MATERIAL = diffuse(0.5)
"""What a shape without a BSDF gets: Mitsuba's default, ``diffuse`` with reflectance 0.5 (README item 6)."""
DEFAULT_MATERIAL.params.setflags(write=False)
