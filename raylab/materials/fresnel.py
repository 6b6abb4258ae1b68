"""Fresnel equations and Snell refraction for a smooth dielectric interface (Lecture §3, §8).

Kernels work with the cosine of the incident direction measured against the normal of the side it
comes from, and the relative index η = η_t/η_i *in the direction of travel*.
"""
import math

from raylab._jit import njit


@njit(inline="always")
def fresnel_dielectric(cos_i, eta):
    """Exact unpolarised Fresnel reflectance and the transmitted cosine.

    Parameters
    ----------
    cos_i : float
        Cosine between the incident direction and the normal of its own side (>= 0).
    eta : float
        Relative index of refraction η_t/η_i across the interface in the direction of travel.

    Returns
    -------
    F : float
        Reflectance ½(r_s² + r_p²); 1 under total internal reflection.
    cos_t : float
        Cosine of the transmitted direction (>= 0; 0 under total internal reflection).

    Notes
    -----
    r_s = (cos_i − η cos_t)/(cos_i + η cos_t), r_p = (η cos_i − cos_t)/(η cos_i + cos_t),
    sin²θ_t = (1 − cos²θ_i)/η² (Snell). Index-matched (η = 1) gives F = 0 as in Mitsuba's
    ``fresnel``. At normal incidence F = ((η − 1)/(η + 1))².

    References
    ----------
    .. [1] M. Born, E. Wolf, *Principles of Optics*, §1.5.
    """
    cos_i = min(abs(cos_i), 1.0)
    if eta == 1.0:
        return 0.0, cos_i
    sin2_t = (1.0 - cos_i * cos_i) / (eta * eta)
    if sin2_t >= 1.0:
        return 1.0, 0.0
    cos_t = math.sqrt(1.0 - sin2_t)
    rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
    return 0.5 * (rs * rs + rp * rp), cos_t


@njit(inline="always")
def refract_local(wo, cos_t, eta):
    """Refracted direction in a local frame whose +z is the side of ``wo``.

    ``wo`` points away from the surface with ``wo[2] > 0``; the result points into the other side,
    (−wo.x/η, −wo.y/η, −cos_t) (Mitsuba's ``refract``), unit length when ``cos_t`` comes from
    :func:`fresnel_dielectric` with the same η.
    """
    inv = 1.0 / eta
    return (-wo[0] * inv, -wo[1] * inv, -cos_t)


@njit(inline="always")
def thin_reflectance(cos_i, eta):
    """Reflectance of a thin pane with both interfaces: R' = R + TRT + TR³T + … = 2R/(1 + R)."""
    r, _ = fresnel_dielectric(cos_i, eta)
    return 2.0 * r / (1.0 + r)
