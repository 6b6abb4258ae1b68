"""The frozen scene: one NamedTuple of flat arrays that every Numba kernel takes.

This module is the contract between the scene builder / loaders (``raylab.scene``), the
acceleration structures (``raylab.accel``), the materials and lights (``raylab.materials``,
``raylab.lights``) and the integrators. It follows pynndescent's ``FlatTree``: structure of
arrays, float64 for geometry and radiance, int32 for indices, nothing Python-level inside.

Primitive ids
-------------
All geometry lives in one id space so a single BVH covers it:

* ``0 <= prim < n_tri``: triangle ``prim``;
* ``n_tri <= prim < n_tri + n_sph``: sphere ``prim - n_tri``;
* ``n_tri + n_sph <= prim < n_prim``: signed-distance object ``prim - n_tri - n_sph``.

``prim_mat[prim]`` is the material row and ``prim_light[prim]`` the emitter row (-1 if the
primitive does not emit).

Materials
---------
``mat_type[m]`` is one of the ``MAT_*`` codes below and ``mat_param[m, :]`` holds its parameters
in the fixed layout documented next to each code (unused slots are 0). ``mat_flags[m]`` is a bit
set of ``MATF_*``. A one-sided BSDF (``MATF_TWOSIDED`` unset) is black when seen from behind the
geometric normal, as in Mitsuba; two-sided ones flip the frame to the side of ``wo``.

Emitters
--------
``em_type[e]`` is one of ``EM_*``; ``em_param[e, :]`` uses the layout next to each code.
Every emitter, including the environment, is a row; ``em_cdf`` (length ``n_em + 1``, from 0 to 1)
is the discrete distribution next-event estimation picks emitters with (proportional to
power: area × luminance of radiance for area lights, luminance of intensity × 4π for point
lights, and so on), and ``em_pmf[e]`` its probability. An emissive triangle or sphere is its own
row, so a mesh light is as many rows as it has triangles.
"""
from typing import NamedTuple

import numpy as np

# ---- material codes and parameter layouts (mat_param columns) ----
MAT_DIFFUSE = 0          # [0:3] reflectance
MAT_PHONG = 1            # [0:3] kd, [3:6] ks, [6] exponent  (normalised lecture Phong lobe)
MAT_CONDUCTOR = 2        # [0:3] specular_reflectance (perfect mirror; material="none")
MAT_DIELECTRIC = 3       # [0] eta = int_ior/ext_ior, [1:4] specular_reflectance, [4:7] specular_transmittance
MAT_ROUGHCONDUCTOR = 4   # [0:3] specular_reflectance, [3] alpha_u, [4] alpha_v (GGX), [5] sample_visible (1/0)
MAT_PLASTIC = 5          # [0:3] diffuse_reflectance, [3] eta, [4] fdr_int, [5] nonlinear (1/0), [6:9] specular_reflectance
MAT_THINDIELECTRIC = 6   # [0] eta, [1:4] specular_reflectance, [4:7] specular_transmittance
MAT_LECTURE = 7          # [0:3] kd, [3:6] ks, [6] exponent (0 = perfect mirror), [7:10] kt, [10] eta
MAT_NAMES = ("diffuse", "phong", "conductor", "dielectric", "roughconductor", "plastic",
             "thindielectric", "lecture")
MAT_NPARAM = 16

MATF_TWOSIDED = 1

# ---- lobe flags (mat_lobes bits) ----
LOBE_DIFFUSE = 1                 # a Lambertian lobe (diffuse, phong/plastic/lecture kd > 0)
LOBE_GLOSSY = 2                  # non-delta specular: Phong (always), GGX, the lecture's ks lobe with exponent > 0
LOBE_DELTA_REFLECTION = 4        # a mirror direction: conductor, glass, plastic's coat, lecture ks with exponent 0
LOBE_DELTA_TRANSMISSION = 8      # a delta refraction / pass-through: dielectric, thindielectric, lecture kt > 0
LOBE_TRANSMISSION = LOBE_DELTA_TRANSMISSION   # every transmissive lobe raylab has is a delta one
LOBE_NONDELTA = LOBE_DIFFUSE | LOBE_GLOSSY    # lobes bsdf_eval / bsdf_pdf see; NEE and MIS work there
LOBE_DELTA = LOBE_DELTA_REFLECTION | LOBE_DELTA_TRANSMISSION   # lobes only bsdf_sample reaches


def material_lobes(mat_type, mat_param):
    """The ``LOBE_*`` bit set of each material row (``SceneArrays.mat_lobes``).

    Parameters
    ----------
    mat_type : (M,) int
    mat_param : (M, MAT_NPARAM) float

    Returns
    -------
    (M,) int32

    Notes
    -----
    A lobe is present when the model has it, whatever its colour, except where a colour switches
    a lobe of the lecture material (or the diffuse base of plastic) off entirely:

    * diffuse: DIFFUSE; phong: GLOSSY, plus DIFFUSE if kd > 0; roughconductor: GLOSSY;
    * conductor: DELTA_REFLECTION; dielectric, thindielectric: DELTA_REFLECTION | DELTA_TRANSMISSION;
    * plastic: DELTA_REFLECTION (the coat), plus DIFFUSE if the base reflectance is > 0;
    * lecture: DIFFUSE if kd > 0; if ks > 0, DELTA_REFLECTION when exponent = 0 (perfect mirror)
      and GLOSSY otherwise; DELTA_TRANSMISSION if kt > 0 (refraction, or mirroring under total
      internal reflection).

    "> 0" means some RGB channel is positive. A material without a ``LOBE_NONDELTA`` bit is
    delta-only (``mat_is_delta``): next-event estimation and MIS have nothing to evaluate there.
    """
    mat_type = np.asarray(mat_type).reshape(-1)
    p = np.asarray(mat_param, dtype=np.float64).reshape(mat_type.shape[0], -1)
    lobes = np.zeros(mat_type.shape[0], dtype=np.int32)
    for m, t in enumerate(mat_type):
        kd_on = bool(np.max(p[m, 0:3]) > 0.0)
        if t == MAT_DIFFUSE:
            v = LOBE_DIFFUSE
        elif t == MAT_PHONG:
            v = LOBE_GLOSSY | (LOBE_DIFFUSE if kd_on else 0)
        elif t == MAT_ROUGHCONDUCTOR:
            v = LOBE_GLOSSY
        elif t == MAT_CONDUCTOR:
            v = LOBE_DELTA_REFLECTION
        elif t in (MAT_DIELECTRIC, MAT_THINDIELECTRIC):
            v = LOBE_DELTA_REFLECTION | LOBE_DELTA_TRANSMISSION
        elif t == MAT_PLASTIC:
            v = LOBE_DELTA_REFLECTION | (LOBE_DIFFUSE if kd_on else 0)
        elif t == MAT_LECTURE:
            v = LOBE_DIFFUSE if kd_on else 0
            if np.max(p[m, 3:6]) > 0.0:
                v |= LOBE_DELTA_REFLECTION if p[m, 6] <= 0.0 else LOBE_GLOSSY
            if np.max(p[m, 7:10]) > 0.0:
                v |= LOBE_DELTA_TRANSMISSION
        else:
            raise ValueError(f"material_lobes: unknown material type {int(t)} in row {m}")
        lobes[m] = v
    return lobes

# ---- emitter codes and parameter layouts (em_param columns) ----
EM_AREA_TRI = 0      # [0:3] radiance; em_prim = triangle prim id; [11] area
EM_AREA_SPHERE = 1   # [0:3] radiance; em_prim = sphere prim id; [11] area
EM_POINT = 2         # [0:3] intensity (W/sr), [3:6] position
EM_SPOT = 3          # [0:3] intensity, [3:6] position, [6:9] axis (unit), [9] cutoff angle (rad), [10] beam width (rad)
EM_DIRECTIONAL = 4   # [0:3] irradiance, [6:9] direction the light travels (unit)
EM_CONSTANT = 5      # [0:3] radiance of every escaping ray
EM_NAMES = ("area", "area", "point", "spot", "directional", "constant")
EM_NPARAM = 16


class SceneArrays(NamedTuple):
    """A frozen scene. Shapes: T triangles, S spheres, D SDF objects, P = T+S+D prims,
    M materials, E emitters, N BVH nodes."""
    # triangles
    tri_p0: np.ndarray      # (T, 3) first vertex
    tri_e1: np.ndarray      # (T, 3) p1 - p0
    tri_e2: np.ndarray      # (T, 3) p2 - p0
    tri_ng: np.ndarray      # (T, 3) unit geometric normal, normalize(cross(e1, e2)) (negated if flip_normals)
    tri_n: np.ndarray       # (T, 3, 3) per-vertex unit shading normals (copies of tri_ng when the mesh has none)
    tri_uv: np.ndarray      # (T, 3, 2) per-vertex uv (0 when absent)
    # spheres
    sph_c: np.ndarray       # (S, 3) centre
    sph_r: np.ndarray       # (S,) radius
    sph_flip: np.ndarray    # (S,) int8, 1 if normals point inward
    # signed-distance objects (layout owned by raylab.geometry.sdf)
    sdf_code: np.ndarray    # (D, K) float64 program / parameters of each SDF object
    sdf_lo: np.ndarray      # (D, 3) world bounds of each SDF object
    sdf_hi: np.ndarray      # (D, 3)
    # per primitive
    prim_mat: np.ndarray    # (P,) int32
    prim_light: np.ndarray  # (P,) int32, -1 if not emissive
    # materials
    mat_type: np.ndarray    # (M,) int32 MAT_*
    mat_flags: np.ndarray   # (M,) int32 MATF_*
    mat_param: np.ndarray   # (M, MAT_NPARAM) float64
    mat_lobes: np.ndarray   # (M,) int32 LOBE_* bits, material_lobes(mat_type, mat_param)
    # emitters
    em_type: np.ndarray     # (E,) int32 EM_*
    em_prim: np.ndarray     # (E,) int32 primitive id for area emitters, -1 otherwise
    em_param: np.ndarray    # (E, EM_NPARAM) float64
    em_cdf: np.ndarray      # (E + 1,) selection CDF for next-event estimation
    em_pmf: np.ndarray      # (E,) selection probability
    env_em: np.int64        # row of the EM_CONSTANT emitter, -1 if none
    # bounds of all finite geometry (for directional/environment lights and ray offsets)
    bounds_lo: np.ndarray   # (3,)
    bounds_hi: np.ndarray   # (3,)
    # BVH over all primitives (built by raylab.accel.bvh)
    bvh_lo: np.ndarray      # (N, 3) node box min
    bvh_hi: np.ndarray      # (N, 3) node box max
    bvh_offset: np.ndarray  # (N,) int32: leaf -> first index into bvh_prims; interior -> right child (left is i+1)
    bvh_count: np.ndarray   # (N,) int32: leaf -> number of prims (> 0); interior -> 0
    bvh_axis: np.ndarray    # (N,) int32 split axis of an interior node (front-to-back order)
    bvh_prims: np.ndarray   # (P,) int32 prim ids in leaf order
    bvh4_node: np.ndarray   # (N4, 32) int32 the same tree collapsed to 4-wide nodes, which the queries traverse
                            # (float32 child boxes, child refs and counts; layout in raylab.accel.wide)

    @property
    def n_tri(self):
        return self.tri_p0.shape[0]

    @property
    def n_sph(self):
        return self.sph_c.shape[0]

    @property
    def n_sdf(self):
        return self.sdf_code.shape[0]

    @property
    def n_prim(self):
        return self.prim_mat.shape[0]


class SceneArraysNoSDF(SceneArrays):
    """A :class:`SceneArrays` without signed-distance objects (``sdf_code`` has no rows).

    The fields are the same; the class is what differs. Numba types a NamedTuple by its class,
    so kernels compiled for this one leave out the SDF code entirely (the gates are overloads
    that test :func:`skips_sdf` on the scene's Numba type, e.g. ``raylab.accel.bvh._sdf_pass``):
    sphere tracing took 5.9 s of the Cornell box's 37 s cold compile, for a scene that has no
    SDF object ("skip what a scene doesn't need", DESIGN.md). :func:`scene_arrays` picks the
    class; a plain ``SceneArrays`` always works, compiling the SDF branches too.
    """
    __slots__ = ()


def scene_arrays(**fields):
    """A :class:`SceneArraysNoSDF` when ``fields["sdf_code"]`` has no rows, else a :class:`SceneArrays`."""
    cls = SceneArraysNoSDF if np.asarray(fields["sdf_code"]).shape[0] == 0 else SceneArrays
    return cls(**fields)


def skips_sdf(scene_type):
    """True when ``scene_type`` (a Numba type, inside an ``@overload``) is a :class:`SceneArraysNoSDF`:
    the kernel may compile without its SDF branches."""
    cls = getattr(scene_type, "instance_class", None)
    return isinstance(cls, type) and issubclass(cls, SceneArraysNoSDF)
