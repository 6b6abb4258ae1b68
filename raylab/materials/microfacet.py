"""The GGX (Trowbridge–Reitz) microfacet distribution in a local frame with +z the macro normal.

Used by ``roughconductor`` exactly as Mitsuba 3 does: anisotropic D, the separable Smith masking
G(wi, wo, m) = G1(wi, m)·G1(wo, m), and sampling of either D(m)·cos θm or the distribution of
normals visible from wo (Heitz 2018), whose pdf is D_wo(m) = G1(wo, m)·max(0, wo·m)·D(m)/cos θo.

References
----------
.. [1] B. Walter, S. Marschner, H. Li, K. Torrance, "Microfacet models for refraction through rough
       surfaces", EGSR 2007 (GGX, Smith G1).
.. [2] E. Heitz, "Understanding the masking-shadowing function in microfacet-based BRDFs", JCGT 3(2), 2014.
.. [3] E. Heitz, "Sampling the GGX distribution of visible normals", JCGT 7(4), 2018.
"""
import math

from raylab._jit import njit


@njit(inline="always")
def ggx_d(m, au, av):
    """GGX normal distribution D(m) = 1/(π α_u α_v (m_x²/α_u² + m_y²/α_v² + m_z²)²), 0 below the surface.

    Normalised so that ∫ D(m) cos θm dω_m = 1 [1, eq. 33].
    """
    if m[2] <= 0.0:
        return 0.0
    x = m[0] / au
    y = m[1] / av
    s = x * x + y * y + m[2] * m[2]
    r = 1.0 / (math.pi * au * av * s * s)
    # Mitsuba drops vanishing values the same way to avoid denormal noise.
    return r if r * m[2] > 1e-20 else 0.0


@njit(inline="always")
def ggx_g1(v, m, au, av):
    """Smith masking G1(v, m) = 2/(1 + sqrt(1 + tan²θ_α)) for GGX [2, eq. 72].

    tan²θ_α = (α_u² v_x² + α_v² v_y²)/v_z²; 0 when v sees the back of m or m from behind.
    """
    if (v[0] * m[0] + v[1] * m[1] + v[2] * m[2]) * v[2] <= 0.0:
        return 0.0
    xy = (au * v[0]) ** 2 + (av * v[1]) ** 2
    if xy == 0.0:
        return 1.0
    t2 = xy / (v[2] * v[2])
    return 2.0 / (1.0 + math.sqrt(1.0 + t2))


@njit(inline="always")
def ggx_sample_visible(wo, au, av, u1, u2):
    """A microfacet normal distributed as D_wo(m) ∝ G1(wo, m)·max(0, wo·m)·D(m) [3, listing 1].

    Stretch wo to the unit-roughness configuration, sample the projected hemisphere (a disk whose
    upper half is warped by s = (1 + cos θ)/2), lift to the hemisphere and unstretch.
    """
    # Section 3.2: transform the view direction to the hemisphere configuration
    vx = au * wo[0]
    vy = av * wo[1]
    vz = wo[2]
    inv = 1.0 / math.sqrt(vx * vx + vy * vy + vz * vz)
    vx *= inv
    vy *= inv
    vz *= inv
    # Section 4.1: orthonormal basis (with special case if cross product is zero)
    lensq = vx * vx + vy * vy
    if lensq > 0.0:
        il = 1.0 / math.sqrt(lensq)
        t1x, t1y, t1z = -vy * il, vx * il, 0.0
    else:
        t1x, t1y, t1z = 1.0, 0.0, 0.0
    t2x = vy * t1z - vz * t1y
    t2y = vz * t1x - vx * t1z
    t2z = vx * t1y - vy * t1x
    # Section 4.2: parameterization of the projected area
    r = math.sqrt(u1)
    phi = 2.0 * math.pi * u2
    p1 = r * math.cos(phi)
    p2 = r * math.sin(phi)
    s = 0.5 * (1.0 + vz)
    p2 = (1.0 - s) * math.sqrt(max(0.0, 1.0 - p1 * p1)) + s * p2
    # Section 4.3: reprojection onto hemisphere
    pz = math.sqrt(max(0.0, 1.0 - p1 * p1 - p2 * p2))
    nx = p1 * t1x + p2 * t2x + pz * vx
    ny = p1 * t1y + p2 * t2y + pz * vy
    nz = p1 * t1z + p2 * t2z + pz * vz
    # Section 3.4: transform the normal back to the ellipsoid configuration
    mx = au * nx
    my = av * ny
    mz = max(1e-12, nz)
    il = 1.0 / math.sqrt(mx * mx + my * my + mz * mz)
    return (mx * il, my * il, mz * il)


@njit(inline="always")
def ggx_visible_pdf(wo, m, au, av):
    """Density of :func:`ggx_sample_visible` over microfacet normals: G1(wo, m)·max(0, wo·m)·D(m)/cos θo."""
    if wo[2] <= 0.0:
        return 0.0
    c = wo[0] * m[0] + wo[1] * m[1] + wo[2] * m[2]
    if c <= 0.0:
        return 0.0
    return ggx_g1(wo, m, au, av) * c * ggx_d(m, au, av) / wo[2]


@njit(inline="always")
def ggx_sample_normal(au, av, u1, u2):
    """A microfacet normal with density D(m)·cos θm (the classic, non-visible strategy [1, eq. 35–36]).

    tan φ = (α_v/α_u)·tan 2πu₂, tan²θ = α(φ)²·u₁/(1 − u₁) with 1/α(φ)² = cos²φ/α_u² + sin²φ/α_v².
    """
    a = 2.0 * math.pi * u2
    phi = math.atan2(av * math.sin(a), au * math.cos(a))
    cp = math.cos(phi)
    sp = math.sin(phi)
    alpha2 = 1.0 / (cp * cp / (au * au) + sp * sp / (av * av))
    t2 = alpha2 * u1 / (1.0 - u1)
    ct = 1.0 / math.sqrt(1.0 + t2)
    st = math.sqrt(max(0.0, 1.0 - ct * ct))
    return (st * cp, st * sp, ct)


@njit(inline="always")
def ggx_normal_pdf(m, au, av):
    """Density of :func:`ggx_sample_normal`: D(m)·cos θm."""
    return ggx_d(m, au, av) * max(0.0, m[2])
