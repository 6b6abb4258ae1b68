"""Orthonormal frames around a unit normal (Lecture §8, "Правильная ортогонализация Грамма-Шмидта").

Every warp in ``raylab.sampling.warp`` works in a local frame with the normal (or lobe axis)
along +z; a frame (s, t, n) takes the local direction to the world with
``raylab.core.vec.to_world(v, s, t, n)``. Two constructions:

* ``get_perpendicular`` / ``onb_gram_schmidt``: the lecture's ``GetPerpendicular`` -- cross
  the normal with the coordinate axis it is least aligned with (ties broken with the lecture's
  1e-5 slack) and normalise; ``t = n × s`` completes a right-handed frame.
* ``onb_duff``: the branchless basis of Duff et al. 2017, a revision of Frisvad's 2012 method
  that stays accurate for n near -z (the sign trick removes the 1/(1+z) singularity).

Both frames are right-handed (s × t = n) and orthonormal to ~1e-15 for unit input normals;
``tests/core/test_frame.py`` checks 1e-12 over millions of random and adversarial normals.

References
----------
.. [1] T. Duff, J. Burgess, P. Christensen, C. Hery, A. Kensler, M. Liani, R. Villemin,
   "Building an orthonormal basis, revisited", JCGT 6(1), 2017, listing 3.
.. [2] J. R. Frisvad, "Building an orthonormal basis from a 3D unit vector without
   normalization", JGT 16(3), 2012.
"""
import math

import numpy as np

from raylab._jit import njit
from raylab.core.vec import cross, normalize


@njit
def get_perpendicular(n):
    """The lecture's ``GetPerpendicular``: a unit vector perpendicular to ``n``.

    Notes
    -----
    Lecture §8 (Gram-Schmidt slide): pick the coordinate axis with the smallest
    |projection| on ``n`` (x preferred within 1e-5, then y, then z, exactly as the lecture's
    comparisons) and return ``normalize(cross(n, axis))``. The chosen axis makes an angle of
    at least ~54.7° with ``n``, so the cross product never degenerates.

    Parameters
    ----------
    n : 3-tuple of float
        Unit vector.

    Returns
    -------
    3-tuple of float
    """
    xp = abs(n[0])
    yp = abs(n[1])
    zp = abs(n[2])
    if xp <= yp + 1e-5 and xp <= zp + 1e-5:
        axis = (1.0, 0.0, 0.0)
    elif yp < xp + 1e-5 and yp <= zp + 1e-5:
        axis = (0.0, 1.0, 0.0)
    else:
        axis = (0.0, 0.0, 1.0)
    return normalize(cross(n, axis))


@njit
def onb_gram_schmidt(n):
    """Right-handed frame (s, t) from the lecture's ``GetPerpendicular``: s ⟂ n, t = n × s.

    Parameters
    ----------
    n : 3-tuple of float
        Unit normal.

    Returns
    -------
    (s, t) : two 3-tuples
        With (s, t, n) orthonormal and s × t = n.
    """
    s = get_perpendicular(n)
    return s, cross(n, s)


@njit
def onb_duff(n):
    """Branchless orthonormal basis (Duff et al. 2017, listing 3).

    Notes
    -----
    With σ = copysign(1, n_z), a = -1/(σ + n_z), b = n_x n_y a:
    s = (1 + σ n_x² a, σ b, -σ n_x), t = (b, σ + n_y² a, -n_y). |σ + n_z| >= 1, so there is no
    cancellation anywhere on the sphere (n_z = -0.0 takes σ = -1 and is fine too).

    Parameters
    ----------
    n : 3-tuple of float
        Unit normal.

    Returns
    -------
    (s, t) : two 3-tuples
        Right-handed: s × t = n.
    """
    sign = math.copysign(1.0, n[2])
    a = -1.0 / (sign + n[2])
    b = n[0] * n[1] * a
    s = (1.0 + sign * n[0] * n[0] * a, sign * b, -sign * n[0])
    t = (b, sign + n[1] * n[1] * a, -n[1])
    return s, t


@njit
def _onb_batch(normals, method, s_out, t_out):
    for i in range(normals.shape[0]):
        n = (normals[i, 0], normals[i, 1], normals[i, 2])
        if method == 0:
            s, t = onb_duff(n)
        else:
            s, t = onb_gram_schmidt(n)
        for k in range(3):
            s_out[i, k] = s[k]
            t_out[i, k] = t[k]


_METHODS = {"duff": 0, "gram_schmidt": 1}


def onb_array(normals, method="duff"):
    """Vectorised frames for an (N, 3) array of unit normals.

    Parameters
    ----------
    normals : array_like, shape (N, 3)
        Unit normals (not renormalised here).
    method : {"duff", "gram_schmidt"}

    Returns
    -------
    s, t : numpy.ndarray, shape (N, 3)
    """
    if method not in _METHODS:
        raise ValueError(f"method must be one of {sorted(_METHODS)}, got {method!r}")
    n = np.ascontiguousarray(normals, dtype=np.float64)
    if n.ndim != 2 or n.shape[1] != 3:
        raise ValueError(f"normals must have shape (N, 3), got {n.shape}")
    s = np.empty_like(n)
    t = np.empty_like(n)
    _onb_batch(n, _METHODS[method], s, t)
    return s, t
