"""Minimal ``SceneArrays`` for unit-testing kernels in isolation, and checks of query results.

A BSDF kernel only reads the material table, so a test (yours or raylab's) can call
``bsdf_sample(material_scene([diffuse(0.5)]), 0, ...)`` without building geometry.
"""
import numpy as np

from raylab.scene.arrays import EM_NPARAM, SceneArrays, material_lobes


def material_scene(specs):
    """SceneArrays holding only the materials ``specs`` (``MaterialSpec`` rows); geometry,
    emitters and the BVH are empty."""
    z3 = np.zeros((0, 3))
    i32 = np.zeros(0, dtype=np.int32)
    mat_type = np.array([s.type for s in specs], dtype=np.int32)
    mat_param = np.stack([s.params for s in specs])
    return SceneArrays(
        tri_p0=z3, tri_e1=z3, tri_e2=z3, tri_ng=z3, tri_n=np.zeros((0, 3, 3)), tri_uv=np.zeros((0, 3, 2)),
        sph_c=z3, sph_r=np.zeros(0), sph_flip=np.zeros(0, dtype=np.int8),
        sdf_code=np.zeros((0, 1)), sdf_lo=z3, sdf_hi=z3, prim_mat=i32, prim_light=i32,
        mat_type=mat_type, mat_flags=np.array([s.flags for s in specs], dtype=np.int32),
        mat_param=mat_param, mat_lobes=material_lobes(mat_type, mat_param),
        em_type=i32, em_prim=i32, em_param=np.zeros((0, EM_NPARAM)), em_cdf=np.zeros(1), em_pmf=np.zeros(0),
        env_em=np.int64(-1), bounds_lo=np.zeros(3), bounds_hi=np.zeros(3),
        bvh_lo=z3, bvh_hi=z3, bvh_offset=i32, bvh_count=i32, bvh_axis=i32, bvh_prims=i32,
        bvh4_node=np.zeros((0, 32), np.int32))


def prim_distance(scene, prim, o, d, tmin=0.0, tmax=np.inf, watertight=False):
    """Distance along the ray to the one primitive ``prim`` (triangle or sphere) of ``scene``,
    inf on a miss: checks that a primitive a query reports (say one of two hit at the same t on
    a shared edge) is really hit there."""
    from raylab.geometry.sphere import intersect_sphere
    from raylab.geometry.triangle import intersect_triangle_mt, intersect_triangle_watertight
    o, d = tuple(map(float, o)), tuple(map(float, d))
    tmin, tmax = float(tmin), float(tmax)
    if prim < scene.n_tri:
        p0, e1, e2 = (tuple(map(float, a[prim])) for a in (scene.tri_p0, scene.tri_e1, scene.tri_e2))
        if watertight:
            p1 = tuple(a + b for a, b in zip(p0, e1))
            p2 = tuple(a + b for a, b in zip(p0, e2))
            return intersect_triangle_watertight(o, d, p0, p1, p2, tmin, tmax)[1]
        return intersect_triangle_mt(o, d, p0, e1, e2, tmin, tmax)[1]
    k = prim - scene.n_tri
    return intersect_sphere(o, d, tuple(map(float, scene.sph_c[k])), float(scene.sph_r[k]), tmin, tmax)[1]
