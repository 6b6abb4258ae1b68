"""4×4 affine transforms with Mitsuba 3's conventions (``<transform>`` and its operations).

A ``<transform name="to_world">`` starts from the identity and applies its children in document
order, each one *pre*-multiplied: ``scale``, then ``rotate``, then ``translate`` gives
``M = T · R · S`` (refs/README.md item 1). The operations:

* ``translate`` ``x, y, z`` (default 0) or ``value="x y z"``;
* ``scale`` ``x, y, z`` (default 1) or ``value="s"`` / ``value="x y z"``;
* ``rotate`` by ``angle`` degrees about the axis ``(x, y, z)``, right-handed (Rodrigues; the axis
  is used as given, not normalised, exactly as Mitsuba 3 does);
* ``matrix`` ``value`` = 16 numbers row-major (or 9 for the linear part);
* ``lookat`` ``origin``, ``target``, ``up``: the camera-to-world matrix whose columns are
  ``left = normalize(cross(up, dir))``, ``cross(dir, left)``, ``dir``, ``origin`` (item 2). Without
  ``up`` Mitsuba picks one with ``coordinate_system(dir)`` (Duff et al. 2017).

Points transform with the full matrix, vectors with its linear part, normals with the inverse
transpose of the linear part (then renormalised).
"""
import math

import numpy as np

__all__ = ["identity", "translate", "scale", "rotate", "look_at", "matrix", "coordinate_system",
           "apply_point", "apply_vector", "apply_normal", "parse_floats", "op_matrix", "compose",
           "premultiply", "uniform_scale", "is_rigid"]


def identity():
    return np.eye(4)


def translate(v):
    m = np.eye(4)
    m[:3, 3] = np.asarray(v, dtype=np.float64).reshape(3)
    return m


def scale(v):
    v = np.broadcast_to(np.asarray(v, dtype=np.float64).reshape(-1), (3,))
    return np.diag([v[0], v[1], v[2], 1.0])


def rotate(axis, angle_deg):
    """Right-handed rotation by ``angle_deg`` degrees about ``axis`` (Mitsuba's ``Transform4f::rotate``).

    Notes
    -----
    R = cos θ · I + sin θ · [a]ₓ + (1 − cos θ) · a aᵀ (Rodrigues) with ``a`` as given: like
    Mitsuba 3 (checked against 3.9.1) the axis is *not* normalised, so a non-unit axis also
    scales; the XML loader warns about it.
    """
    a = np.asarray(axis, dtype=np.float64).reshape(3)
    n = np.linalg.norm(a)
    if not np.isfinite(n) or n == 0.0:
        raise ValueError(f"rotation axis must be a non-zero vector, got {a.tolist()}")
    th = math.radians(float(angle_deg))
    c, s = math.cos(th), math.sin(th)
    x, y, z = a
    m = np.eye(4)
    m[:3, :3] = [[x * x * (1 - c) + c, x * y * (1 - c) - z * s, x * z * (1 - c) + y * s],
                 [y * x * (1 - c) + z * s, y * y * (1 - c) + c, y * z * (1 - c) - x * s],
                 [z * x * (1 - c) - y * s, z * y * (1 - c) + x * s, z * z * (1 - c) + c]]
    return m


def coordinate_system(n):
    """Two unit vectors completing ``n`` to an orthonormal basis (Duff et al. 2017, Mitsuba's)."""
    n = np.asarray(n, dtype=np.float64)
    sign = math.copysign(1.0, n[2])
    a = -1.0 / (sign + n[2])
    b = n[0] * n[1] * a
    s = np.array([1.0 + sign * n[0] * n[0] * a, sign * b, -sign * n[0]])
    t = np.array([b, sign + n[1] * n[1] * a, -n[1]])
    return s, t


def look_at(origin, target, up=None):
    """Mitsuba's ``Transform4f::look_at``: camera-local +x = left, +y = up, +z = view direction."""
    o = np.asarray(origin, dtype=np.float64).reshape(3)
    t = np.asarray(target, dtype=np.float64).reshape(3)
    for what, v in (("origin", o), ("target", t)) + ((("up", np.asarray(up, dtype=np.float64).reshape(3)),)
                                                     if up is not None else ()):
        if not np.all(np.isfinite(v)):
            raise ValueError(f"lookat: '{what}' must be 3 finite numbers, got {v.tolist()}")
    with np.errstate(over="ignore", invalid="ignore"):
        d = t - o
        dn = np.linalg.norm(d)
    if dn == 0.0:
        raise ValueError(f"lookat: origin and target must differ, got origin={o.tolist()} target={t.tolist()}")
    if not np.isfinite(dn):
        raise ValueError(f"lookat: origin {o.tolist()} and target {t.tolist()} are too far apart for float64; "
                         "expected coordinates of at most 1e100")
    d = d / dn
    if up is None or np.dot(up, up) == 0.0:
        up = coordinate_system(d)[0]
    up = np.asarray(up, dtype=np.float64).reshape(3)
    with np.errstate(over="ignore", invalid="ignore"):
        left = np.cross(up, d)
        ln = np.linalg.norm(left)
    if not np.isfinite(ln) or ln < 1e-12:
        raise ValueError(f"lookat: 'up' {up.tolist()} is parallel to the view direction {d.tolist()}")
    left = left / ln
    new_up = np.cross(d, left)
    m = np.eye(4)
    m[:3, 0] = left
    m[:3, 1] = new_up
    m[:3, 2] = d
    m[:3, 3] = o
    return m


def matrix(values):
    """A 4×4 from 16 row-major numbers, or the linear part from 9 (last row/column of the identity)."""
    v = np.asarray(values, dtype=np.float64).ravel()
    if v.size == 16:
        return v.reshape(4, 4).copy()
    if v.size == 9:
        m = np.eye(4)
        m[:3, :3] = v.reshape(3, 3)
        return m
    raise ValueError(f"matrix: expected 16 or 9 values, got {v.size}")


def apply_point(m, p):
    """Transform points ``(..., 3)`` by the affine ``m`` (the projective row is assumed [0 0 0 1])."""
    p = np.asarray(p, dtype=np.float64)
    return p @ m[:3, :3].T + m[:3, 3]


def apply_vector(m, v):
    return np.asarray(v, dtype=np.float64) @ m[:3, :3].T


def apply_normal(m, n):
    """Normals by the inverse transpose of the linear part, renormalised (zero stays zero)."""
    inv_t = np.linalg.inv(m[:3, :3]).T
    out = np.asarray(n, dtype=np.float64) @ inv_t.T
    ln = np.linalg.norm(out, axis=-1, keepdims=True)
    return np.divide(out, ln, out=np.zeros_like(out), where=ln > 0)


def parse_floats(text, what="value"):
    """Numbers separated by commas and/or whitespace (Mitsuba's ``string::tokenize``)."""
    toks = [t for t in str(text).replace(",", " ").split() if t]
    try:
        out = [float(t) for t in toks]
    except ValueError:
        raise ValueError(f"could not parse floating point values in {what}={text!r}") from None
    if not all(math.isfinite(v) for v in out):
        raise ValueError(f"{what}={text!r}: expected finite numbers (NaN and Inf are not allowed)")
    return out


def _xyz(attrs, default, op):
    """x/y/z attributes, or ``value`` with 1 or 3 numbers (not both), as Mitsuba's ``expand_value_to_xyz``."""
    if "value" in attrs:
        if any(k in attrs for k in "xyz"):
            raise ValueError(f"<{op}>: can't mix 'value' and 'x'/'y'/'z' attributes")
        v = parse_floats(attrs["value"], "value")
        if len(v) == 1:
            return [v[0]] * 3
        if len(v) == 3:
            return v
        raise ValueError(f"<{op}>: 'value' must have exactly 1 or 3 elements, got {attrs['value']!r}")
    out = []
    for k in "xyz":
        if k in attrs and str(attrs[k]).strip() != "":
            v = parse_floats(attrs[k], k)
            if len(v) != 1:
                raise ValueError(f"<{op}>: '{k}' must be one number, got {attrs[k]!r}")
            out.append(v[0])
        else:
            out.append(default)
    return out


_OP_ATTRS = {"translate": {"x", "y", "z", "value"}, "scale": {"x", "y", "z", "value"},
             "rotate": {"x", "y", "z", "value", "angle"}, "matrix": {"value"},
             "lookat": {"origin", "target", "up"}}


def op_matrix(op, attrs):
    """The 4×4 of one transform operation element (``op`` its tag, ``attrs`` its attributes).

    Raises ``ValueError`` with a message naming the attribute for malformed input, and for
    non-finite numbers or an operation whose matrix overflows float64.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        m = _op_matrix(op, attrs)
    if not np.all(np.isfinite(m)):
        raise ValueError(f"<{op}>: the operation's matrix overflows float64; expected finite entries")
    return m


def _op_matrix(op, attrs):
    op = "lookat" if op == "lookAt" else op
    if op not in _OP_ATTRS:
        raise ValueError(f"unknown transform operation <{op}> (expected one of: {', '.join(sorted(_OP_ATTRS))})")
    extra = set(attrs) - _OP_ATTRS[op]
    if extra:
        raise ValueError(f"<{op}>: unexpected attribute(s) {', '.join(sorted(extra))} "
                         f"(expected: {', '.join(sorted(_OP_ATTRS[op]))})")
    if op == "translate":
        return translate(_xyz(attrs, 0.0, op))
    if op == "scale":
        return scale(_xyz(attrs, 1.0, op))
    if op == "rotate":
        if "angle" not in attrs:
            raise ValueError("<rotate>: missing attribute 'angle'")
        ang = parse_floats(attrs["angle"], "angle")
        if len(ang) != 1:
            raise ValueError(f"<rotate>: 'angle' must be one number, got {attrs['angle']!r}")
        return rotate(_xyz(attrs, 0.0, op), ang[0])
    if op == "matrix":
        if "value" not in attrs:
            raise ValueError("<matrix>: missing attribute 'value'")
        return matrix(parse_floats(attrs["value"], "value"))
    # lookat
    vecs = {}
    for k in ("origin", "target", "up"):
        if k not in attrs:
            if k == "up":
                vecs[k] = None
                continue
            raise ValueError(f"<lookat>: missing attribute '{k}'")
        v = parse_floats(attrs[k], k)
        if len(v) != 3:
            raise ValueError(f"<lookat>: '{k}' must have exactly 3 elements, got {attrs[k]!r}")
        vecs[k] = v
    return look_at(vecs["origin"], vecs["target"], vecs["up"])


def compose(ops):
    """Compose ``[(op, attrs), ...]`` in document order: each new operation pre-multiplies.

    Raises ``ValueError`` when the product overflows (a non-finite entry), without NumPy's
    overflow warnings.
    """
    m = np.eye(4)
    for op, attrs in ops:
        m = premultiply(op_matrix(op, attrs), m)
    return m


def premultiply(op, m):
    """``op @ m``, or ``ValueError`` naming the overflow when the product is not finite."""
    with np.errstate(over="ignore", invalid="ignore"):
        out = op @ m
    if not np.all(np.isfinite(out)):
        raise ValueError("the composed transform overflows (an entry is beyond ±1.8e308 or NaN); "
                         "expected a transform with finite entries")
    return out


def uniform_scale(m, rtol=1e-5):
    """The scale factor of a similarity transform's linear part, or ``None`` if it is not uniform."""
    lin = m[:3, :3]
    norms = np.linalg.norm(lin, axis=0)
    s = float(np.mean(norms))
    if s == 0.0 or not np.isfinite(s):
        return None
    q = lin / s
    if np.allclose(q.T @ q, np.eye(3), atol=rtol * 10):
        return s
    return None


def is_rigid(m, tol=1e-3):
    """True when the linear part is orthonormal within ``tol`` (Mitsuba's camera 'has no scale' test)."""
    lin = m[:3, :3]
    return bool(np.allclose(lin.T @ lin, np.eye(3), atol=tol))
