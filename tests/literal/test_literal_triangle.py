"""raylab.literal.triangle: the slide's Möller–Trumbore and unit-triangle test against the kernels."""
import numpy as np

from raylab.geometry.triangle import intersect_pairs, ray_cases
from raylab.literal.triangle import moller_trumbore, unit_test, unit_triangle_inverse, unit_triangle_matrix


def test_unit_triangle_inverse_maps_the_unit_triangle():
    A, B, C = np.array([1.0, 2.0, 0.5]), np.array([-1.0, 0.3, 2.0]), np.array([0.2, -0.7, 1.1])
    M, c = unit_triangle_inverse(A, B, C)
    np.testing.assert_allclose(M @ [1, 0, 0] + c, A, atol=1e-15)
    np.testing.assert_allclose(M @ [0, 1, 0] + c, B, atol=1e-15)
    np.testing.assert_allclose(M @ [0, 0, 0] + c, C, atol=1e-15)
    N = M @ [0, 0, 1] + c                               # one unit along the normal, not an axis
    np.testing.assert_allclose(np.dot(N - C, A - C), 0, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(N - C), 1, atol=1e-15)
    m = unit_triangle_matrix(A, B, C)
    np.testing.assert_allclose(m[:, :3] @ A + m[:, 3], [1, 0, 0], atol=1e-14)


def test_literal_tests_agree_with_kernels():
    o, d, tris = ray_cases("random", 400, 3)
    hit_k, t_k, u_k, v_k = intersect_pairs("mt", o, d, tris[:, 0], tris[:, 1], tris[:, 2])
    hit_bw = intersect_pairs("bw", o, d, tris[:, 0], tris[:, 1], tris[:, 2])[0]
    n_hits = 0
    for i in range(len(o)):
        p0, p1, p2 = (tuple(tris[i, k]) for k in range(3))
        hit, t, u, v = moller_trumbore(tuple(o[i]), tuple(d[i]), p0, p1, p2)
        # A = p1, B = p2, C = p0: the unit test's (u, v) are the weights of p1 and p2, like MT's
        hit2, t2, u2, v2 = unit_test(unit_triangle_matrix(p1, p2, p0), o[i], d[i])
        margin = min(u_k[i], v_k[i], 1 - u_k[i] - v_k[i])
        if abs(margin) > 1e-9:                          # away from edges the decisions must agree
            assert hit == hit_k[i] == hit2 == hit_bw[i]
        if hit and hit_k[i]:
            n_hits += 1
            np.testing.assert_allclose([t, u, v], [t_k[i], u_k[i], v_k[i]], rtol=1e-9, atol=1e-12)
        if hit2 and hit_k[i]:
            np.testing.assert_allclose([t2, u2, v2], [t_k[i], u_k[i], v_k[i]], rtol=1e-8, atol=1e-10)
    assert n_hits > 50
