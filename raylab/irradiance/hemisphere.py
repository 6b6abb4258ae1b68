"""One irradiance record from a stratified hemisphere: E, its gradients and the radius R (lecture §16).

Algorithm 5 of the lecture computes a new record by sampling the hemisphere above p. Here that
is the stratified cosine sampling of lecture §7 (Ward & Heckbert 1992): M × N cells of equal
projected solid angle, cell (j, k) covering sin²θ ∈ [j/M, (j+1)/M) and φ ∈ [2πk/N, 2π(k+1)/N),
one jittered direction per cell. With Lⱼₖ the radiance arriving along it and rⱼₖ the distance
to what it hit (∞ for a ray that escaped),

* irradiance          E  = π/(MN) Σⱼₖ Lⱼₖ;
* harmonic mean dist. R  = MN / Σⱼₖ 1/rⱼₖ (Ward et al. 1988): the record's validity scale;
* rotational gradient ∇ᵣE = π/(MN) Σⱼₖ tan θⱼₖ Lⱼₖ vⱼₖ, vⱼₖ = n × ωⱼₖ / sin θⱼₖ, the change of E
  when n turns about an axis (d(n·ω)/dα = (a × n)·ω, estimated with the cosine pdf);
* translational gradient (Ward & Heckbert 1992, eq. 5 in Křivánek & Gautron's notation): the
  change of E when p moves comes from the cell boundaries sweeping over the scene. The boundary
  between cells (j−1, k) and (j, k), at θⱼ₋ with sin²θⱼ₋ = j/M, turns by dθ = cos θⱼ₋ dx / r as
  p moves by dx along uₖ (the in-plane direction of cell k's centre φ), and the boundary
  between (j, k−1) and (j, k), at φₖ₋ = 2πk/N, by dφ = dx / (r sin θ) along vₖ₋ (⊥ to it):

      ∇ₜE = Σₖ uₖ · 2π/N · Σⱼ₌₁ sin θⱼ₋ cos² θⱼ₋ (Lⱼₖ − Lⱼ₋₁,ₖ) / min(rⱼₖ, rⱼ₋₁,ₖ)
          + Σₖ vₖ₋ · Σⱼ₌₀ (sin θⱼ₊ − sin θⱼ₋) (Lⱼₖ − Lⱼ,ₖ₋₁) / min(rⱼₖ, rⱼ,ₖ₋₁)

  with the smaller of the two distances, Ward's conservative choice at occlusion edges.

The derivation's signs are fixed by the unit tests, which compare both gradients with finite
differences of Lambert's exact irradiance from a polygonal emitter (``tests/irradiance``).

Directions are in the record's frame (s, t, n), n the shading normal on the side the record
faces; kernels return the gradients as 3 × 3 arrays ``[channel, axis]`` in world space.

References
----------
.. [1] G. Ward, F. Rubinstein, R. Clear, "A ray tracing solution for diffuse interreflection",
   SIGGRAPH 1988.
.. [2] G. Ward, P. Heckbert, "Irradiance gradients", Eurographics Workshop on Rendering 1992.
.. [3] J. Křivánek, P. Gautron, *Practical Global Illumination with Irradiance Caching*, 2009,
   §2.2 (gradients), §3 (the record's radius).
"""
import math

import numpy as np

from raylab._jit import njit


def strata(rays):
    """(M, N): θ and φ strata of a record of about ``rays`` rays, N ≈ πM so that cells are
    roughly square (Ward & Heckbert), M ≥ 1, N ≥ 3."""
    rays = int(rays)
    if rays < 3:
        raise ValueError(f"an irradiance record needs at least 3 rays, got {rays}")
    M = max(1, int(round(math.sqrt(rays / math.pi))))
    N = max(3, rays // M)
    return M, N


@njit(inline="always")
def cell_direction(j, k, M, N, u1, u2):
    """Local direction (x, y, z) of cell (j, k) jittered by (u1, u2), and its sin θ, cos θ, φ."""
    s2 = (j + u1) / M
    sin_t = math.sqrt(s2)
    cos_t = math.sqrt(max(0.0, 1.0 - s2))
    phi = 2.0 * math.pi * (k + u2) / N
    return (sin_t * math.cos(phi), sin_t * math.sin(phi), cos_t), sin_t, cos_t, phi


@njit(_nrt=False)
def record_from_samples(L, dist, sin_t, cos_t, phi, M, N, s, t, n, grad_r, grad_t):
    """E, R and the gradients of one record from its M·N cell samples (module docstring).

    Parameters
    ----------
    L : float64 (M·N, 3)
        Radiance along cell (j, k)'s ray, row j·N + k.
    dist : float64 (M·N,)
        Distance to the hit, ``inf`` for an escaped ray.
    sin_t, cos_t, phi : float64 (M·N,)
        The rays' own angles (jittered).
    M, N : int
    s, t, n : 3-tuples
        The record's frame (n its normal).
    grad_r, grad_t : float64 (3, 3), out
        Rotational and translational gradients, ``[channel, axis]``, world space.

    Returns
    -------
    (E, R) : (3-tuple, float)
        Irradiance and the harmonic mean distance (``inf`` if every ray escaped).
    """
    e0 = 0.0
    e1 = 0.0
    e2 = 0.0
    inv_sum = 0.0
    # the sums in the local frame, (x, y) in columns 0 and 1 of the outputs (no allocation: the
    # kernel runs without the Numba runtime, see raylab._jit), turned to world space at the end
    gr = grad_r
    gt = grad_t
    for c in range(3):
        for a in range(3):
            gr[c, a] = 0.0
            gt[c, a] = 0.0
    dphi = 2.0 * math.pi / N
    for j in range(M):
        sin_m = math.sqrt(j / M)                    # sin θⱼ₋
        cos_m = math.sqrt(1.0 - j / M)
        sin_p = math.sqrt((j + 1) / M)              # sin θⱼ₊
        for k in range(N):
            i = j * N + k
            e0 += L[i, 0]
            e1 += L[i, 1]
            e2 += L[i, 2]
            if dist[i] < np.inf:
                inv_sum += 1.0 / dist[i]
            # rotational: tan θ · L along v = (−sin φ, cos φ, 0)
            if cos_t[i] > 0.0:
                tan_t = sin_t[i] / cos_t[i]
                vx = -math.sin(phi[i]) * tan_t
                vy = math.cos(phi[i]) * tan_t
                for c in range(3):
                    gr[c, 0] += vx * L[i, c]
                    gr[c, 1] += vy * L[i, c]
            # translational, θ boundary with cell (j−1, k), along u_k (cell centre φ)
            if j > 0:
                o = i - N
                rmin = min(dist[i], dist[o])
                if 0.0 < rmin < np.inf:
                    phc = dphi * (k + 0.5)
                    f = dphi * sin_m * cos_m * cos_m / rmin
                    ux = math.cos(phc) * f
                    uy = math.sin(phc) * f
                    for c in range(3):
                        dl = L[i, c] - L[o, c]
                        gt[c, 0] += ux * dl
                        gt[c, 1] += uy * dl
            # translational, φ boundary with cell (j, k−1), along v_k− = (−sin φₖ₋, cos φₖ₋, 0)
            o = j * N + (k - 1 if k > 0 else N - 1)
            rmin = min(dist[i], dist[o])
            if 0.0 < rmin < np.inf:     # a hit at distance 0 (a corner) has no finite gradient
                phm = dphi * k
                f = (sin_p - sin_m) / rmin
                vx = -math.sin(phm) * f
                vy = math.cos(phm) * f
                for c in range(3):
                    dl = L[i, c] - L[o, c]
                    gt[c, 0] += vx * dl
                    gt[c, 1] += vy * dl
    scale = math.pi / (M * N)
    for c in range(3):
        rx = gr[c, 0] * scale
        ry = gr[c, 1] * scale
        tx = gt[c, 0]
        ty = gt[c, 1]
        for a in range(3):       # local (x, y, 0) -> world x·s + y·t
            grad_r[c, a] = rx * s[a] + ry * t[a]
            grad_t[c, a] = tx * s[a] + ty * t[a]
    R = (M * N) / inv_sum if inv_sum > 0.0 else np.inf
    return (e0 * scale, e1 * scale, e2 * scale), R
