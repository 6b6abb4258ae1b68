"""Distance estimators of the Mandelbulb and the Menger sponge (Lecture §5) [Hart89; Quilez].
"""
import math

from raylab._jit import njit
from raylab.geometry.sdf.shapes import sd_box


# =========================================================================================
# Fractal distance estimators  [Hart89; Quilez, "mandelbulb"; "menger fractal"]
# =========================================================================================

@njit
def de_mandelbulb(p, power, iterations, bailout):
    """Distance estimate of the Mandelbulb ``z -> z^power + p`` in spherical coordinates
    (White & Nylander's triplex power), ``0.5 * log(r) * r / dr`` with the running derivative
    ``dr -> power * r^(power-1) * dr + 1`` [Hart89, Quilez].

    Notes
    -----
    An estimate, not a strict bound: :func:`check_sdf` measures its Lipschitz ratio; the
    constructor :func:`mandelbulb` scales it by ``de_scale`` (0.5 by default) so that the
    debug check passes with the default tolerance. Points that never escape get the
    value 0 (the solid of the ``iterations``-step set)."""
    zx = p[0]
    zy = p[1]
    zz = p[2]
    dr = 1.0
    r = math.sqrt(zx * zx + zy * zy + zz * zz)
    escaped = r > bailout
    n_it = int(iterations)
    for _ in range(n_it):
        if escaped:
            break
        if r < 1e-300:
            # z = 0: z^power = 0, so z becomes p again
            zx = p[0]
            zy = p[1]
            zz = p[2]
            dr = 1.0
            r = math.sqrt(zx * zx + zy * zy + zz * zz)
            continue
        theta = math.acos(min(max(zz / r, -1.0), 1.0))
        phi = math.atan2(zy, zx)
        rp1 = r ** (power - 1.0)
        dr = rp1 * power * dr + 1.0
        zr = rp1 * r
        theta *= power
        phi *= power
        st = math.sin(theta)
        zx = zr * st * math.cos(phi) + p[0]
        zy = zr * st * math.sin(phi) + p[1]
        zz = zr * math.cos(theta) + p[2]
        r = math.sqrt(zx * zx + zy * zy + zz * zz)
        escaped = r > bailout
    if not escaped:
        # inside the set of points that survive `iterations` steps: the estimate of a bounded
        # orbit means nothing, and its noise would break the bound, so the solid reads 0
        return 0.0
    return 0.5 * math.log(r) * r / dr


@njit
def de_menger(p, iterations):
    """Signed distance bound of the Menger sponge in ``[-1, 1]^3`` after ``iterations``
    subdivisions: the box intersected with the complements of the cross-shaped holes of
    every level [Quilez, "menger fractal"]. Each level is Lipschitz-1, so is their max."""
    d = sd_box(p, 1.0, 1.0, 1.0)
    s = 1.0
    for _ in range(int(iterations)):
        # a = mod(p*s, 2) - 1 with GLSL's mod (x - 2 floor(x / 2))
        ax = p[0] * s
        ay = p[1] * s
        az = p[2] * s
        ax = ax - 2.0 * math.floor(ax * 0.5) - 1.0
        ay = ay - 2.0 * math.floor(ay * 0.5) - 1.0
        az = az - 2.0 * math.floor(az * 0.5) - 1.0
        s *= 3.0
        rx = abs(1.0 - 3.0 * abs(ax))
        ry = abs(1.0 - 3.0 * abs(ay))
        rz = abs(1.0 - 3.0 * abs(az))
        da = max(rx, ry)
        db = max(ry, rz)
        dc = max(rz, rx)
        c = (min(da, min(db, dc)) - 1.0) / s
        d = max(d, c)
    return d
