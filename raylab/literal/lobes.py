"""Lecture §8, "Не только диффузная BRDF" and "Добавляем цвет": choosing one lobe of kd, ks, kt.

Fast counterpart: the ``MAT_LECTURE`` branch of :func:`raylab.materials.bsdf.bsdf_sample`
(material :func:`raylab.materials.params.lecture`), which uses the max-RGB rule.
"""
import math

from raylab.literal.sampling import map_sample_to_cosine_distribution

DIFFUSE, SPECULAR, TRANSMISSION, ABSORBED = "diffuse", "specular", "transmission", "absorbed"


def choose_lobe_scalar(kd, ks, kt, xi, slide=False):
    """The first slide's rule for scalar kd, ks, kt: ``(lobe, weight)``.

    ::

        Σ = kd + ks + kt;  ξ = rnd(0, 1)
        ξ ∈ [0, kd/Σ] ⇒ diffuse;  ξ ∈ [kd/Σ, (kd + ks)/Σ] ⇒ specular;  ξ ∈ [(kd + ks)/Σ, 1] ⇒ transmission
        "Уже не нужно умножать цвет на коэффициенты kd, ks, kt!"

    The expected weight must be Σ (the material's albedo), so the chosen lobe's weight is
    kd/(kd/Σ) = Σ, whatever the lobe.

    On the slide
    ------------
    "No need to multiply by kd, ks, kt" is true only when Σ = 1. With Σ < 1 (a material that
    absorbs) a weight of 1 makes the surface reflect everything; ``slide=True`` returns that
    weight 1. Either multiply by Σ (here, and what the max-RGB rule does for grey k's), or stop
    the path with probability 1 − Σ (Russian roulette, §9).
    """
    total = kd + ks + kt
    if total <= 0.0:
        return ABSORBED, 0.0
    weight = 1.0 if slide else total
    if xi < kd / total:
        return DIFFUSE, weight
    if xi < (kd + ks) / total:
        return SPECULAR, weight
    return TRANSMISSION, weight


def choose_lobe_max_rgb(kd, ks, kt, xi):
    """The "Добавляем цвет" rule for RGB kd, ks, kt: ``(lobe, colour weight)``.

    ::

        Pd = max(kd.r, kd.g, kd.b);  Ps = max(ks...);  Pt = max(kt...);  Σ = Pd + Ps + Pt
        ξ ∈ [0, Pd/Σ] ⇒ diffuse;  ξ ∈ [Pd/Σ, (Pd + Ps)/Σ] ⇒ specular;  else transmission
        color = color / (Ps/Σ)      (for the chosen lobe; here for specular)

    The chosen lobe's colour k divided by its probability P/Σ: E[weight] = kd + ks + kt per channel.
    For grey k's this is the scalar rule with weight Σ.
    """
    pd, ps, pt = max(kd), max(ks), max(kt)
    total = pd + ps + pt
    if total <= 0.0:
        return ABSORBED, (0.0, 0.0, 0.0)
    if xi < pd / total:
        return DIFFUSE, tuple(c / (pd / total) for c in kd)
    if xi < (pd + ps) / total or pt <= 0.0:
        return SPECULAR, tuple(c / (ps / total) for c in ks)
    return TRANSMISSION, tuple(c / (pt / total) for c in kt)


def sample_lecture_material(kd, ks, kt, eta, wo, xi, r1, r2, radiance=True):
    """Sample the lecture material at a surface with normal +z: ``(lobe, wi, weight)``.

    The lobe comes from :func:`choose_lobe_max_rgb`; then diffuse: cosine direction
    (``MapSampleToCosineDistribution``, e = 1, weight kd/(Pd/Σ) since f·cos/pdf = kd);
    specular: the mirror direction (2·cosθ·n − wo); transmission: Snell's law with η = η_t/η_i
    (total internal reflection mirrors), weight kt/(Pt/Σ), divided by η² for radiance. ``wo``
    points away from the surface; two-sided: seen from below (wo.z < 0) the frame is flipped
    and η inverted.
    """
    lobe, weight = choose_lobe_max_rgb(kd, ks, kt, xi)
    if lobe == ABSORBED:
        return lobe, None, weight
    s = 1.0 if wo[2] >= 0.0 else -1.0          # the side of wo (the lecture's invSign)
    wo_l = (wo[0], wo[1], s * wo[2])
    if lobe == DIFFUSE:
        wi_l = map_sample_to_cosine_distribution(r1, r2, 1.0)
    elif lobe == SPECULAR:
        wi_l = (-wo_l[0], -wo_l[1], wo_l[2])
    else:
        e = eta if s > 0 else 1.0 / eta
        cos_i = wo_l[2]
        sin2_t = (1.0 - cos_i * cos_i) / (e * e)
        if sin2_t >= 1.0:                      # total internal reflection
            wi_l = (-wo_l[0], -wo_l[1], wo_l[2])
        else:
            cos_t = math.sqrt(1.0 - sin2_t)
            wi_l = (-wo_l[0] / e, -wo_l[1] / e, -cos_t)
            if radiance:
                weight = tuple(c / (e * e) for c in weight)
    return lobe, (wi_l[0], wi_l[1], s * wi_l[2]), weight
