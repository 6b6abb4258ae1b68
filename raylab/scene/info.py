"""What a scene contains and which features it uses (``raylab info SCENE``).

:func:`scene_info` summarises a :class:`~raylab.scene.builder.FrozenScene` as a plain dict (JSON
friendly: numbers, strings, lists, bools); :func:`format_info` renders it as text. The
``features`` entry lets integrators skip work a scene does not need (no glass: no refraction; no
delta lights: every light can be hit; no environment: escaping rays return 0; ...):

=================  ==========================================================================
feature            true when the scene has
=================  ==========================================================================
``dielectric``     a refracting material: ``dielectric``, ``thindielectric``, ``lecture`` with kt > 0
``glossy``         a non-delta, non-diffuse lobe: ``roughconductor``, ``phong`` or ``lecture`` with
                   ks > 0 and exponent > 0
``delta_bsdf``     a material with a delta (specular) lobe: ``conductor``, ``dielectric``,
                   ``thindielectric``, ``plastic`` (its coat), ``lecture`` with a mirror (ks > 0,
                   exponent 0) or kt > 0
``only_delta_bsdf`` a material with *only* delta lobes (mirror, smooth glass, thin glass)
``diffuse``        a material with a diffuse lobe (diffuse, plastic, phong/lecture with kd > 0)
``delta_lights``   a point, spot or directional light (reached by next-event estimation only)
``area_lights``    an emitting triangle or sphere
``environment``    a constant environment
``spheres``        an analytic sphere
``sdf``            a signed-distance object
``caustics``       a delta or glossy material *and* a light that can be reached through it
                   (any light): paths a pure NEE tracer would miss
=================  ==========================================================================
"""
import numpy as np

from raylab.scene import arrays as A

__all__ = ["scene_info", "format_info"]


def _materials(arr):
    kinds = {}
    feats = dict(dielectric=False, glossy=False, delta_bsdf=False, only_delta_bsdf=False, diffuse=False)
    for m in range(arr.mat_type.shape[0]):
        t = int(arr.mat_type[m])
        p = arr.mat_param[m]
        name = A.MAT_NAMES[t] if 0 <= t < len(A.MAT_NAMES) else f"type{t}"
        if arr.mat_flags[m] & A.MATF_TWOSIDED and t not in (A.MAT_DIELECTRIC, A.MAT_THINDIELECTRIC, A.MAT_LECTURE):
            name = f"twosided {name}"
        kinds[name] = kinds.get(name, 0) + 1
        if t == A.MAT_DIFFUSE:
            feats["diffuse"] = True
        elif t == A.MAT_PHONG:
            feats["diffuse"] |= bool(np.any(p[0:3] > 0))
            feats["glossy"] |= bool(np.any(p[3:6] > 0))
        elif t == A.MAT_CONDUCTOR:
            feats["delta_bsdf"] = feats["only_delta_bsdf"] = True
        elif t in (A.MAT_DIELECTRIC, A.MAT_THINDIELECTRIC):
            feats["delta_bsdf"] = feats["only_delta_bsdf"] = feats["dielectric"] = True
        elif t == A.MAT_ROUGHCONDUCTOR:
            feats["glossy"] = True
        elif t == A.MAT_PLASTIC:
            feats["diffuse"] = feats["delta_bsdf"] = True
        elif t == A.MAT_LECTURE:
            kd, ks, e, kt = np.any(p[0:3] > 0), np.any(p[3:6] > 0), p[6], np.any(p[7:10] > 0)
            feats["diffuse"] |= bool(kd)
            feats["glossy"] |= bool(ks and e > 0)
            delta = bool((ks and e == 0) or kt)
            feats["delta_bsdf"] |= delta
            feats["dielectric"] |= bool(kt)
            feats["only_delta_bsdf"] |= bool(delta and not kd and not (ks and e > 0))
    return kinds, feats


def scene_info(frozen):
    """Summary of a frozen scene as a dict.

    Keys: ``name``, ``source``; ``primitives`` (triangles, spheres, sdf, total); ``shapes``
    (count per kind: rectangle, cube, mesh, disk, sphere, sdf); ``materials`` (rows per kind,
    "twosided diffuse" counted apart from "diffuse"); ``emitters`` (rows per kind: area
    triangles/spheres, point, spot, directional, constant) and ``area_light_shapes``;
    ``bounds`` (lo, hi); ``camera`` (origin, forward, fov_x in degrees, film size);
    ``settings``; ``features`` (see the module docstring); ``bvh_nodes``.
    """
    arr = frozen.arrays
    shapes = {}
    for r in frozen.shapes:
        shapes[r.kind] = shapes.get(r.kind, 0) + 1
    em = {}
    names = {A.EM_AREA_TRI: "area (triangles)", A.EM_AREA_SPHERE: "area (spheres)", A.EM_POINT: "point",
             A.EM_SPOT: "spot", A.EM_DIRECTIONAL: "directional", A.EM_CONSTANT: "constant"}
    for t in arr.em_type:
        k = names.get(int(t), f"type{int(t)}")
        em[k] = em.get(k, 0) + 1
    kinds, feats = _materials(arr)
    et = set(int(t) for t in arr.em_type)
    feats["delta_lights"] = bool(et & {A.EM_POINT, A.EM_SPOT, A.EM_DIRECTIONAL})
    feats["area_lights"] = bool(et & {A.EM_AREA_TRI, A.EM_AREA_SPHERE})
    feats["environment"] = int(arr.env_em) >= 0
    feats["spheres"] = arr.n_sph > 0
    feats["sdf"] = arr.n_sdf > 0
    feats["caustics"] = bool((feats["delta_bsdf"] or feats["glossy"]) and len(et) > 0)
    cam = frozen.camera
    fov_x = float(np.degrees(2.0 * np.arctan(cam.tan_half_x)))
    return {
        "name": frozen.name,
        "source": frozen.source,
        "primitives": {"triangles": int(arr.n_tri), "spheres": int(arr.n_sph), "sdf": int(arr.n_sdf),
                       "total": int(arr.n_prim)},
        "shapes": shapes,
        "degenerate_dropped": int(sum(r.dropped for r in frozen.shapes)),
        "materials": kinds,
        "emitters": em,
        "area_light_shapes": int(sum(1 for r in frozen.shapes if r.emitter)),
        "bounds": {"lo": [float(x) for x in arr.bounds_lo], "hi": [float(x) for x in arr.bounds_hi]},
        "camera": {"origin": [float(x) for x in cam.origin], "forward": [float(x) for x in cam.forward],
                   "up": [float(x) for x in cam.up], "fov_x": fov_x, "width": int(cam.width),
                   "height": int(cam.height), "near": float(cam.near), "far": float(cam.far)},
        "settings": {k: (v if isinstance(v, (int, float, str, bool)) or v is None else str(v))
                     for k, v in frozen.settings.items()},
        "features": {k: bool(v) for k, v in feats.items()},
        "bvh_nodes": int(arr.bvh_lo.shape[0]),
    }


def _fmt_counts(d):
    return ", ".join(f"{v} {k}" for k, v in d.items()) if d else "none"


def _fmt_vec(v):
    return "(" + ", ".join(f"{x:.6g}" for x in v) + ")"


def format_info(info):
    """Readable multi-line text of a :func:`scene_info` dict."""
    p = info["primitives"]
    c = info["camera"]
    s = info["settings"]
    lines = [
        f"scene      {info['name']}  ({info['source']})",
        f"primitives {p['total']}: {p['triangles']} triangles, {p['spheres']} spheres, {p['sdf']} SDF objects"
        + (f"  ({info['degenerate_dropped']} degenerate triangles dropped)" if info.get("degenerate_dropped") else ""),
        f"shapes     {_fmt_counts(info['shapes'])}",
        f"materials  {_fmt_counts(info['materials'])}",
        f"emitters   {_fmt_counts(info['emitters'])}"
        + (f"  ({info['area_light_shapes']} emitting shapes)" if info.get("area_light_shapes") else ""),
        f"bounds     {_fmt_vec(info['bounds']['lo'])} .. {_fmt_vec(info['bounds']['hi'])}",
        f"camera     at {_fmt_vec(c['origin'])} looking {_fmt_vec(c['forward'])}, fov_x {c['fov_x']:.6g}°, "
        f"{c['width']}x{c['height']}",
        "settings   " + ", ".join(f"{k}={v}" for k, v in s.items()),
        "features   " + (", ".join(k for k, v in info["features"].items() if v) or "none"),
        f"bvh        {info['bvh_nodes']} nodes",
    ]
    return "\n".join(lines)
