"""Lecture §7, "Метод Монте-Карло": the slide's hemisphere estimator, as printed and corrected.

The slide writes the reflected light as an integral over angles,
I = ∫∫ L·R·cos(n, l) dφ dθ, and estimates it by the plain mean Σ L·R·cos / N. Two things are
missing, both shown by :func:`hemisphere_estimate` on an integrand with a known integral:

* the volume of the domain, (b − a) in the 1-D formula ∫ f = (b − a)·E f(u): here 2π·π/2 for
  (φ, θ) uniform in [0, 2π) × [0, π/2);
* the Jacobian sin θ of spherical coordinates: dω = sin θ dθ dφ, so the integral over directions
  is ∫∫ (…) sin θ dφ dθ, not ∫∫ (…) dφ dθ.

Fast counterpart: the warps of :mod:`raylab.sampling.warp` draw directions with a known pdf
in solid angle (uniform hemisphere: 1/(2π)), which carries both factors at once.
"""
import math

import numpy as np

VARIANTS = ("slide", "volume", "correct")


def hemisphere_estimate(f, n, rng, variant="correct"):
    """Estimate ∫_hemisphere f(θ, φ) dω from ``n`` points (φ, θ) uniform in [0, 2π) × [0, π/2).

    ``variant``: ``"slide"`` — Σ f / N, as printed; ``"volume"`` — (2π·π/2)·Σ f / N, with the
    domain's size but still without sin θ; ``"correct"`` — (2π·π/2)·Σ f·sin θ / N.
    ``f`` takes arrays (theta, phi). Returns (estimate, standard error).
    """
    phi = 2.0 * math.pi * rng.random(n)
    theta = 0.5 * math.pi * rng.random(n)
    x = f(theta, phi)
    if variant == "slide":
        s = x
    elif variant == "volume":
        s = (2.0 * math.pi * 0.5 * math.pi) * x
    elif variant == "correct":
        s = (2.0 * math.pi * 0.5 * math.pi) * x * np.sin(theta)
    else:
        raise ValueError(f"hemisphere_estimate: variant must be one of {VARIANTS}, got {variant!r}")
    return float(s.mean()), float(s.std(ddof=1) / math.sqrt(n))
