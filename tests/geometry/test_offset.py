"""Self-intersection (Lecture §4): Wächter & Binder ray offsets, and the acne they remove."""
import math

import numpy as np
import pytest

from raylab._jit import njit
from raylab.accel.bvh import scene_from_triangles, trace_occluded
from raylab.demos.acne import acne_fraction, acne_scene, shade_point_light
from raylab.geometry.offset import offset_origins, offset_point, offset_ray_origin_eps


def test_integer_ulp_offset_per_axis():
    @njit
    def one(p, n):
        return offset_point(p, n)
    # 256·n ulps away from/towards zero along each axis
    q = one((1.0, -1.0, 1e5), (1.0, 1.0, -1.0))
    assert q[0] == 1.0 + 256 * 2.0 ** -52
    assert q[1] == -1.0 + 256 * 2.0 ** -53          # towards zero: ulps of the binade below
    assert q[2] == 1e5 - 256 * np.spacing(1e5)
    # fractional normals: int(256·n) ulps
    q = one((1.0, 1.0, 1.0), (0.6, 0.0, 0.8))
    assert q[0] == 1.0 + 153 * 2.0 ** -52 and q[1] == 1.0 and q[2] == 1.0 + 204 * 2.0 ** -52
    # near zero: a fixed absolute step 2^-45·n
    q = one((0.0, 1e-3, -0.02), (0.0, 1.0, -1.0))
    assert q[0] == 0.0 and q[1] == 1e-3 + 2.0 ** -45 and q[2] == -0.02 - 2.0 ** -45


def test_side_follows_direction(np_rng):
    P = np_rng.uniform(-1e4, 1e4, (1000, 3))
    N = np_rng.normal(size=(1000, 3))
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    W = np_rng.normal(size=(1000, 3))
    Q = offset_origins(P, N, W)
    side = np.sign(((Q - P) * N).sum(1))
    want = np.sign((W * N).sum(1))
    assert np.all(side == want)


def test_naive_epsilon_offset():
    @njit
    def one(p, n, w, e):
        return offset_ray_origin_eps(p, n, w, e)
    q = one((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, 0.6, -0.8), 1e-3)
    assert np.allclose(q, (0, 0, -1e-3))


@pytest.mark.parametrize("scale,center", [(1.0, (0.0, 0.0, 0.0)), (1.0, (1e5, -7e4, 3e4)), (1e-3, (0.0, 0.0, 0.0)),
                                          (3e-3, (1e3, 2e3, -5e2)), (1e3, (1e6, 0.0, 0.0))])
def test_no_self_intersection_on_random_planes(scale, center):
    """Spawned shadow rays never re-hit their own tessellated plane, at any scale and distance."""
    rng = np.random.default_rng(int(scale * 1e3) % 97)
    c = np.asarray(center)
    hits = 0
    for k in range(4):
        a, b = rng.uniform(0, np.pi, 2)
        n = np.array([math.sin(a) * math.cos(b), math.sin(a) * math.sin(b), math.cos(a)])
        u = np.cross(n, [0.3, 0.5, 0.8])
        u /= np.linalg.norm(u)
        w = np.cross(n, u)
        g = np.linspace(-1, 1, 9)
        X, Y = np.meshgrid(g, g, indexing="ij")
        pts = c + scale * (X[..., None] * u + Y[..., None] * w)
        i, j = np.meshgrid(np.arange(8), np.arange(8), indexing="ij")
        i, j = i.ravel(), j.ravel()
        tris = np.concatenate([np.stack([pts[i, j], pts[i + 1, j], pts[i + 1, j + 1]], 1),
                               np.stack([pts[i, j], pts[i + 1, j + 1], pts[i, j + 1]], 1)])
        scene = scene_from_triangles(tris)
        # points on the plane computed like surface_at does: p0 + b1 e1 + b2 e2
        m = 4000
        t_id = rng.integers(0, scene.tri_p0.shape[0], m)
        bb = rng.random((m, 2))
        bb[bb.sum(1) > 1] = 1 - bb[bb.sum(1) > 1]
        P = scene.tri_p0[t_id] + bb[:, :1] * scene.tri_e1[t_id] + bb[:, 1:] * scene.tri_e2[t_id]
        ng = scene.tri_ng[t_id]
        W = rng.normal(size=(m, 3))
        W *= np.sign((W * ng).sum(1))[:, None]     # leave on the ng side
        naive = trace_occluded(scene, P, W, 0.0, np.inf)
        Q = offset_origins(P, ng, W)
        robust = trace_occluded(scene, Q, W, 0.0, np.inf)
        assert not robust.any(), f"{int(robust.sum())} self-intersections"
        hits += naive.sum()
    assert hits > 1000      # without the offset, many rays hit the surface they leave


@pytest.mark.parametrize("scale,center", [(1.0, (1e5, -7e4, 3e4)), (1e-3, (0.0, 0.0, 0.0))])
def test_acne_fraction_before_and_after(scale, center):
    a = acne_scene(scale, center, width=96, height=72)
    none = acne_fraction(a, "none")
    robust = acne_fraction(a, "robust")
    assert none["n_lit"] > 1000 and none["n_shadow"] > 300
    assert none["acne"] > 0.3            # about half the lit points shadow themselves
    assert robust["acne"] == 0.0 and robust["leak"] == 0.0


def test_fixed_epsilon_fails_at_one_scale_or_the_other():
    far = acne_scene(1.0, (1e5, -7e4, 3e4), width=96, height=72)
    small = acne_scene(1e-3, (0.0, 0.0, 0.0), width=96, height=72)
    assert acne_fraction(far, "epsilon", 1e-12)["acne"] > 0.3        # too small for |p| ~ 1e5
    assert acne_fraction(small, "epsilon", 1e-12)["acne"] == 0.0
    assert acne_fraction(small, "epsilon", 1e-4)["leak"] > 0.05       # too large for a 1e-3 scene
    assert acne_fraction(far, "epsilon", 1e-4)["acne"] == 0.0


def test_shade_point_light_image_and_errors():
    a = acne_scene(1.0, width=40, height=30)
    img, prim, sh, P = shade_point_light(a, "robust")
    assert img.shape == (30, 40) and np.all(img >= 0) and img.max() > 0
    assert np.all(np.isnan(P[prim < 0]))
    with pytest.raises(ValueError, match="mode"):
        shade_point_light(a, "offset")
    with pytest.raises(ValueError, match="eps"):
        shade_point_light(a, "epsilon", eps=-1.0)
    with pytest.raises(ValueError, match="scale"):
        acne_scene(0.0)


def test_old_import_paths_of_the_demos():
    from raylab.demos import acne, sdf_render
    from raylab.geometry import offset, sdf_render as old_render
    assert offset.acne_scene is acne.acne_scene and offset.SPAWN_MODES is acne.SPAWN_MODES
    assert old_render.march_image is sdf_render.march_image
    with pytest.raises(AttributeError):
        offset.no_such_name
