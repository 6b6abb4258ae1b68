"""Distance functions, operators, the row encoding and the bound checks (Lecture §5).

Cheapest first: closed-form distances of the exact shapes, operator algebra, encoding and its
errors, the interpreter against its pure-Python twin, then the Lipschitz / overshoot checks
and the fractal estimators.
"""
import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from raylab.geometry import sdf


def _rand_pts(rng, n, lo=-2.5, hi=2.5):
    return rng.uniform(lo, hi, size=(n, 3))


def _unit(rng, n):
    u = rng.normal(size=(n, 3))
    return u / np.linalg.norm(u, axis=1, keepdims=True)


# ---------------------------------------------------------------------------------------
# 1. exact shapes against independent closed forms / dense surface samples
# ---------------------------------------------------------------------------------------

def test01_sphere_plane_closed_form(np_rng):
    p = _rand_pts(np_rng, 500)
    np.testing.assert_allclose(sdf.sphere(0.7).evaluate(p), np.linalg.norm(p, axis=1) - 0.7, atol=1e-14)
    n = np.array([1.0, -2.0, 0.5])
    pl = sdf.plane(n, 0.3)
    np.testing.assert_allclose(pl.evaluate(p), p @ (n / np.linalg.norm(n)) - 0.3, atol=1e-14)


def test02_box_outside_is_distance_to_clamp_inside_is_face_distance(np_rng):
    b = np.array([0.5, 1.0, 0.25])
    p = _rand_pts(np_rng, 2000)
    f = sdf.box(b).evaluate(p)
    inside = np.all(np.abs(p) < b, axis=1)
    out_d = np.linalg.norm(p - np.clip(p, -b, b), axis=1)
    in_d = -np.min(b - np.abs(p), axis=1)
    np.testing.assert_allclose(f[~inside], out_d[~inside], atol=1e-14)
    np.testing.assert_allclose(f[inside], in_d[inside], atol=1e-14)
    assert inside.any() and (~inside).any()


def _surface_samples(kind, rng, n):
    if kind == "torus":
        R, r = 1.0, 0.3
        th, ph = rng.uniform(0, 2 * np.pi, (2, n))
        x = (R + r * np.cos(ph)) * np.cos(th)
        z = (R + r * np.cos(ph)) * np.sin(th)
        return np.stack([x, r * np.sin(ph), z], axis=1), sdf.torus(R, r)
    if kind == "capsule":
        a, b, r = np.array([-0.4, -0.2, 0.1]), np.array([0.5, 0.6, -0.3]), 0.35
        ax = (b - a) / np.linalg.norm(b - a)
        u = _unit(rng, n)
        cyl = u - (u @ ax)[:, None] * ax                   # perpendicular directions
        cyl /= np.linalg.norm(cyl, axis=1, keepdims=True)
        h = rng.uniform(0, 1, n)[:, None]
        side = a + h * (b - a) + r * cyl
        cap_a = a + r * u[(u @ ax) <= 0]
        cap_b = b + r * u[(u @ ax) >= 0]
        return np.concatenate([side, cap_a, cap_b]), sdf.capsule(a, b, r)
    if kind == "rounded_box":
        # the rounded box is the Minkowski sum of the inner box and a ball of radius r: its
        # surface is {c + r n}, c on the inner box, n in the outward normal cone at c
        b, r = np.array([0.6, 0.4, 0.5]), 0.15
        q = rng.uniform(-1, 1, (n, 3)) * (b + 0.3)
        c = np.clip(q, -(b - r), b - r)
        dq = q - c
        ln = np.linalg.norm(dq, axis=1)
        keep = ln > 1e-9
        return c[keep] + r * dq[keep] / ln[keep, None], sdf.rounded_box(b, r)
    if kind == "sphere":
        return 0.8 * _unit(rng, n), sdf.sphere(0.8)
    raise AssertionError(kind)


@pytest.mark.parametrize("kind", ["sphere", "torus", "capsule", "rounded_box"])
def test03_exact_shapes_match_distance_to_dense_surface_samples(kind, np_rng):
    surf, obj = _surface_samples(kind, np_rng, 400_000)
    tree = cKDTree(surf)
    q = _rand_pts(np_rng, 3000, -1.5, 1.5)
    f = obj.evaluate(q)
    dist, _ = tree.query(q)
    # sampled distance is an upper bound of the true one and within the sample spacing of it
    spacing = 0.02
    assert np.all(np.abs(f) <= dist + 1e-9)
    assert np.max(dist - np.abs(f)) < spacing
    # exact shapes: |f| equals the distance (not only bounds it)
    assert np.median(dist - np.abs(f)) < 0.2 * spacing


def test04_rounded_box_special_values():
    rb = sdf.rounded_box((1.0, 0.5, 0.75), 0.2)
    f = rb.evaluate(np.array([[1.0, 0, 0], [0, 0.5, 0], [0, 0, 0.75], [1.0, 0.5, 0.75], [0, 0, 0]]))
    np.testing.assert_allclose(f[:3], 0.0, atol=1e-15)
    np.testing.assert_allclose(f[3], 0.2 * math.sqrt(3) - 0.2, atol=1e-14)
    np.testing.assert_allclose(f[4], -0.5, atol=1e-15)
    p = np.random.default_rng(3).uniform(-2, 2, (500, 3))
    assert np.all(rb.evaluate(p) >= sdf.box((1.0, 0.5, 0.75)).evaluate(p) - 1e-15)
    np.testing.assert_allclose(sdf.rounded_box((1.0, 0.5, 0.75), 0.0).evaluate(p),
                               sdf.box((1.0, 0.5, 0.75)).evaluate(p), atol=1e-15)


# ---------------------------------------------------------------------------------------
# 2. operators: algebraic properties
# ---------------------------------------------------------------------------------------

@pytest.fixture
def two(np_rng):
    a = sdf.translate(sdf.sphere(0.8), (0.3, 0, 0))
    b = sdf.rotate(sdf.box((0.5, 0.3, 0.9)), (1, 1, 0), 30)
    p = _rand_pts(np_rng, 3000, -2, 2)
    return a, b, p, a.evaluate(p), b.evaluate(p)


def test05_union_intersection_subtraction_are_min_max(two):
    a, b, p, fa, fb = two
    np.testing.assert_array_equal(sdf.union(a, b).evaluate(p), np.minimum(fa, fb))
    np.testing.assert_array_equal((a | b).evaluate(p), (b | a).evaluate(p))
    np.testing.assert_array_equal(sdf.intersection(a, b).evaluate(p), np.maximum(fa, fb))
    np.testing.assert_array_equal((a & b).evaluate(p), np.maximum(fa, fb))
    np.testing.assert_array_equal(sdf.subtraction(a, b).evaluate(p), np.maximum(fa, -fb))
    np.testing.assert_array_equal((a - b).evaluate(p), np.maximum(fa, -fb))
    np.testing.assert_array_equal(sdf.union(a, a).evaluate(p), fa)


def test06_nary_union_is_balanced_and_equals_min(np_rng):
    parts = [sdf.translate(sdf.sphere(0.2 + 0.01 * i), np_rng.uniform(-1, 1, 3)) for i in range(37)]
    u = sdf.union(*parts)
    p = _rand_pts(np_rng, 500, -1.5, 1.5)
    np.testing.assert_allclose(u.evaluate(p), np.min([q.evaluate(p) for q in parts], axis=0), atol=0)
    row, lo, hi = u.encode(check=False)
    assert row[sdf.H_VDEPTH] <= 7                   # ceil(log2(37)) + 1
    # a right-deep chain needs one stack slot per operand: too deep is a clear error
    chain = parts[-1]
    for q in reversed(parts[:-1]):
        chain = sdf.SDF(sdf.OP_UNION, (), (q, chain), np.minimum(q.lo, chain.lo), np.maximum(q.hi, chain.hi), "union")
    with pytest.raises(sdf.SDFError, match="value stack"):
        chain.encode(check=False)


def test07_smooth_union_bounds_and_symmetry(two):
    a, b, p, fa, fb = two
    k = 0.3
    f = sdf.smooth_union(a, b, k).evaluate(p)
    m = np.minimum(fa, fb)
    assert np.all(f <= m + 1e-15) and np.all(f >= m - k / 4 - 1e-15)
    far = np.abs(fa - fb) >= k
    np.testing.assert_array_equal(f[far], m[far])
    np.testing.assert_allclose(sdf.smooth_union(b, a, k).evaluate(p), f, atol=1e-15)
    np.testing.assert_allclose(f[np.abs(fa - fb) < 1e-3], m[np.abs(fa - fb) < 1e-3] - k / 4, atol=1e-3)


def test08_round_shell_scale_distance(two):
    a, b, p, fa, fb = two
    np.testing.assert_allclose(sdf.round_(b, 0.1).evaluate(p), fb - 0.1, atol=1e-15)
    np.testing.assert_allclose(sdf.shell(a, 0.05).evaluate(p), np.abs(fa) - 0.05, atol=1e-15)
    np.testing.assert_allclose(sdf.scale_distance(a, 0.5).evaluate(p), 0.5 * fa, atol=1e-15)


def test09_affine_maps(np_rng):
    bx = sdf.box((0.5, 0.3, 0.2))
    p = _rand_pts(np_rng, 1000, -2, 2)
    t = np.array([0.3, -0.2, 0.7])
    np.testing.assert_allclose(sdf.translate(bx, t).evaluate(p), bx.evaluate(p - t), atol=1e-14)
    # rotation about z by 90 degrees: R^T p = (y, -x, z)
    rz = sdf.rotate(bx, (0, 0, 1), 90)
    np.testing.assert_allclose(rz.evaluate(p), bx.evaluate(np.stack([p[:, 1], -p[:, 0], p[:, 2]], 1)), atol=1e-14)
    # uniform scale is exact: s f(p / s)
    np.testing.assert_allclose(sdf.scale(bx, 2.5).evaluate(p), 2.5 * bx.evaluate(p / 2.5), atol=1e-14)
    # non-uniform scale of a box is a box: the sigma_min rescaled value bounds its exact distance
    ns = sdf.scale(sdf.box(1.0), (2.0, 1.0, 0.5))
    exact = sdf.box((2.0, 1.0, 0.5)).evaluate(p)
    f = ns.evaluate(p)
    assert np.all(np.sign(f) == np.sign(exact))
    assert np.all(np.abs(f) <= np.abs(exact) + 1e-14)
    # nested maps fuse into one push/pop pair and compose correctly
    nested = sdf.translate(sdf.rotate(sdf.translate(bx, (1, 0, 0)), (0, 1, 0), 90), t)
    assert nested.op == sdf.OP_PUSH_AFFINE and nested.children[0] is bx
    q = p - t                                     # undo the outer translate
    q = np.stack([-q[:, 2], q[:, 1], q[:, 0]], 1)  # undo the rotation about y (R^T)
    np.testing.assert_allclose(nested.evaluate(p), bx.evaluate(q - [1, 0, 0]), atol=1e-13)
    assert np.allclose(nested.lo, [t[0] - 0.2, t[1] - 0.3, t[2] - 1.5]) and np.allclose(nested.hi, [t[0] + 0.2, t[1] + 0.3, t[2] - 0.5])


def test10_repetition_bounds_the_distance_to_all_copies(np_rng):
    base = sdf.translate(sdf.sphere(0.2), (0.15, 0.0, 0.0))     # off-centre in its cell: the hard case
    rep = sdf.repeat(base, (1.0, 0.0, 1.0), count=(2, 0, 1))
    centres = np.array([[0.15 + i, 0.0, k] for i in range(-2, 3) for k in range(-1, 2)])
    p = np_rng.uniform(-3, 3, (5000, 3))
    exact = np.min(np.linalg.norm(p[:, None, :] - centres[None], axis=2), axis=1) - 0.2
    # own cell + the neighbour on the point's side: the exact distance to all 15 copies
    np.testing.assert_allclose(rep.evaluate(p), exact, atol=1e-12)
    # the plain fold (no neighbour) would overestimate it for this off-centre operand
    cell = np.clip(np.floor(p / [1.0, 1.0, 1.0] + 0.5), [-2, 0, -1], [2, 0, 1]) * [1, 0, 1]
    fold = np.linalg.norm(p - cell - [0.15, 0, 0], axis=1) - 0.2
    assert np.max(fold - exact) > 0.1
    assert np.allclose(rep.lo, [-2.05, -0.2, -1.2]) and np.allclose(rep.hi, [2.35, 0.2, 1.2])
    with pytest.raises(sdf.SDFError, match="fit inside the cell"):
        sdf.repeat(sdf.sphere(0.6), 1.0)
    inf = sdf.repeat(sdf.sphere(0.2), (1.0, 0, 0))
    with pytest.raises(sdf.SDFError, match="unbounded"):
        inf.encode()
    row, lo, hi = inf.encode(bounds=((-5, -1, -1), (5, 1, 1)))
    np.testing.assert_allclose(lo, [-5, -0.2, -0.2])


# ---------------------------------------------------------------------------------------
# 3. encoding, validation, interpreter
# ---------------------------------------------------------------------------------------

def test11_row_layout_and_stacking():
    obj = sdf.smooth_union(sdf.sphere(1.0), sdf.translate(sdf.box(0.5), (1, 0, 0)), 0.2)
    row, lo, hi = obj.encode(eps_rel=2e-4, eps_abs=3e-6, max_steps=99, omega=1.5, normal="tetra")
    n = int(row[sdf.H_N])
    assert row.shape == (sdf.SDF_ROW,) and n == sdf.SDF_HEADER + len(obj.program())
    assert np.all(row[n:] == 0)
    assert (row[sdf.H_EPS_REL], row[sdf.H_EPS_ABS], row[sdf.H_MAX_STEPS], row[sdf.H_OMEGA]) == (2e-4, 3e-6, 99, 1.5)
    assert row[sdf.H_NORMAL_MODE] == sdf.NORMAL_TETRA and row[sdf.H_VERSION] == sdf.SDF_VERSION
    assert row[sdf.SDF_HEADER] == sdf.OP_SPHERE and row[n - 1] == 0.2 and row[n - 2] == sdf.OP_SMOOTH_UNION
    np.testing.assert_allclose(lo, [-1.05, -1.05, -1.05]) and np.testing.assert_allclose(hi, [1.55, 1.05, 1.05])
    long = sdf.union(*[sdf.translate(sdf.sphere(0.1), (0.3 * i, 0, 0)) for i in range(8)])
    lrow = long.encode(check=False)[0]
    assert lrow.shape[0] > sdf.SDF_ROW
    table = sdf.stack_rows([row, lrow])
    assert table.shape == (2, lrow.shape[0])
    p = np.array([[0.4, 0.1, 0.0], [1.2, 0.0, 0.3]])
    np.testing.assert_array_equal(sdf.sdf_eval_points(table[0], p), sdf.sdf_eval_points(row, p))
    with pytest.raises(sdf.SDFError, match="not an encoded SDF row"):
        sdf.stack_rows([np.zeros(5)])


@pytest.mark.parametrize("make, match", [
    (lambda: sdf.sphere(-1), "sphere radius"),
    (lambda: sdf.sphere(float("nan")), "sphere radius"),
    (lambda: sdf.box((1, 0, 1)), "half extents"),
    (lambda: sdf.rounded_box((1, 1, 1), 2.0), "radius <= min"),
    (lambda: sdf.torus(1.0, -0.1), "tube radius"),
    (lambda: sdf.plane((0, 0, 0)), "non-zero"),
    (lambda: sdf.capsule((0, 0, 0), (0, 0, 0), 0.1), "must differ"),
    (lambda: sdf.mandelbulb(iterations=0), "iterations"),
    (lambda: sdf.menger(2.5), "iterations"),
    (lambda: sdf.smooth_union(sdf.sphere(1), sdf.sphere(1), 0), "smooth_union k"),
    (lambda: sdf.union(sdf.sphere(1), 3.0), "expects SDF nodes"),
    (lambda: sdf.scale(sdf.sphere(1), (1, 0, 1)), "non-zero"),
    (lambda: sdf.affine(sdf.sphere(1), np.ones((3, 3))), "invertible"),
    (lambda: sdf.repeat(sdf.sphere(0.1), (-1, 0, 0)), "period"),
    (lambda: sdf.plane().encode(), "unbounded"),
    (lambda: sdf.sphere(1).encode(omega=2.5), "omega"),
    (lambda: sdf.sphere(1).encode(max_steps=0), "max_steps"),
    (lambda: sdf.sphere(1).encode(normal="sobel"), "normal must be"),
    (lambda: sdf.sphere(1).encode(bounds=((2, 2, 2), (3, 3, 3))), "empty"),
])
def test12_bad_input_is_a_clear_value_error(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test13_interpreter_matches_its_python_twin(np_rng):
    obj = sdf.subtraction(sdf.smooth_union(sdf.torus(0.8, 0.2), sdf.capsule((0, -1, 0), (0, 1, 0), 0.2), 0.2),
                          sdf.repeat(sdf.sphere(0.1), 0.5, count=2))
    obj = sdf.union(obj, sdf.translate(sdf.menger(2), (3, 0, 0)), sdf.plane((0, 1, 0), -1.5) & sdf.box(4))
    row = obj.encode(check=False)[0]
    vs, ps = sdf.sdf_scratch()
    for p in _rand_pts(np_rng, 50, -3, 3):
        p = tuple(p)
        assert sdf.sdf_eval(row, p, vs, ps) == sdf.sdf_eval.py_func(row, p, vs, ps)


def test14_plane_clipped_by_intersection_has_a_finite_box():
    ground = sdf.plane((0, 1, 0), -1.0) & sdf.box((5, 5, 5))
    assert np.all(np.isfinite(ground.lo)) and ground.hi[1] == -1.0
    row, lo, hi = ground.encode()
    np.testing.assert_allclose(hi, [5, -1, 5])


# ---------------------------------------------------------------------------------------
# 4. the bound checks
# ---------------------------------------------------------------------------------------

VALID = {
    "sphere": lambda: sdf.sphere(0.7),
    "box": lambda: sdf.box((0.5, 0.2, 0.9)),
    "rounded_box": lambda: sdf.rounded_box((0.5, 0.4, 0.6), 0.1),
    "torus": lambda: sdf.torus(0.7, 0.1),
    "capsule": lambda: sdf.capsule((0, 0, 0), (1, 1, 0), 0.2),
    "csg": lambda: (sdf.box(0.6) & sdf.sphere(0.8)) - sdf.capsule((-1, 0, 0), (1, 0, 0), 0.3),
    "smooth": lambda: sdf.smooth_union(sdf.sphere(0.5), sdf.translate(sdf.torus(0.6, 0.1), (0.4, 0, 0)), 0.3),
    "affine": lambda: sdf.affine(sdf.box(0.5), [[1.5, 0.3, 0], [0, 0.7, 0.1], [0.2, 0, 1.1]], (0.1, 0.2, 0.3)),
    "repeat": lambda: sdf.repeat(sdf.translate(sdf.sphere(0.15), (0.05, 0, 0)), 0.5, count=3),
    "shell": lambda: sdf.shell(sdf.sphere(1.0), 0.01),
    "menger": lambda: sdf.menger(4),
    "mandelbulb": lambda: sdf.mandelbulb(),
}


@pytest.mark.parametrize("name", sorted(VALID))
def test15_check_passes_valid_bounds(name):
    rep = sdf.check_sdf(VALID[name]())
    assert rep["excess"] <= 1.0
    if name != "mandelbulb":
        assert rep["max_ratio"] <= 1.0 + 1e-6      # exact shapes and operators: Lipschitz 1
    assert rep["hit_fraction"] > 0.2


@pytest.mark.parametrize("make", [
    lambda: sdf.scale_distance(sdf.sphere(1.0), 1.5),
    lambda: sdf.scale_distance(sdf.torus(1.0, 0.3), 1.05),
    lambda: sdf.scale_distance(sdf.box((1, 0.1, 1)), 1.2) | sdf.sphere(0.3),
    lambda: sdf.mandelbulb(de_scale=2.0),
])
def test16_check_fires_on_functions_that_are_not_bounds(make):
    with pytest.raises(sdf.SDFBoundError, match="not a bound"):
        make().encode()
    row, lo, hi = make().encode(check=False)         # explicitly unchecked rows still encode
    assert row[sdf.H_N] > sdf.SDF_HEADER


def test16b_raw_mandelbulb_estimator_is_not_strictly_a_bound():
    # the unscaled estimator overshoots by more than one hit tolerance somewhere ...
    with pytest.raises(sdf.SDFBoundError, match="not a bound"):
        sdf.mandelbulb(de_scale=1.0).encode(slack=1.0)
    # ... and the default scale keeps the overshoot within the estimator's slack of 12 eps
    rep = sdf.check_sdf(sdf.mandelbulb(), n_points=20000, n_rays=512)
    assert rep["excess"] < 0.5 and rep["max_ratio"] > 1.0


def test17_march_check_alone_catches_an_overshooting_step():
    # without the field test: rays toward a sphere whose distance is doubled land inside it
    row, lo, hi = sdf.scale_distance(sdf.sphere(1.0), 2.0).encode(check=False)
    vs, ps = sdf.sdf_scratch()
    info = np.zeros(8)
    status, t, steps = sdf.sphere_trace(row, (0.0, 0.0, -4.0), (0.0, 0.0, 1.0), 0.0, 10.0, 0.0, 1e-4, 1e-5,
                                        100, 1.0, True, 1e-3, 1.0, vs, ps, info)
    assert status == sdf.STATUS_NOT_BOUND
    # f = 2 (|p| - 1) falls at rate 2: the first sample inside the "safe" ball (t = 1.5) already shows it
    assert info[6] == pytest.approx(2.0, rel=1e-9)
    assert info[3] == pytest.approx(1.5) and info[4] == pytest.approx(6.0) and info[5] == pytest.approx(3.0)
    status, t, steps = sdf.sphere_trace(row, (0.0, 0.0, -4.0), (0.0, 0.0, 1.0), 0.0, 10.0, 0.0, 1e-4, 1e-5,
                                        100, 1.0, False, 1e-3, 1.0, vs, ps, info)
    assert status == sdf.STATUS_MISS    # the garbage the check prevents: the ray jumps over the sphere


# ---------------------------------------------------------------------------------------
# 5. fractal distance estimators
# ---------------------------------------------------------------------------------------

def test18_menger_volume_fraction(np_rng):
    for n in (1, 2, 3):
        p = np_rng.uniform(-1, 1, (200_000, 3))
        frac = np.mean(sdf.menger(n).evaluate(p) <= 0)
        assert abs(frac - (20 / 27) ** n) < 0.006      # 6 sigma of the Monte Carlo estimate
    f = sdf.menger(3).evaluate(np.array([[0, 0, 0], [0.99, 0.99, 0.99], [2, 0, 0]]))
    assert f[0] > 0 and f[1] < 0 and f[2] == pytest.approx(1.0)


def test19_mandelbulb_estimate_is_bounded_and_finite(np_rng):
    obj = sdf.mandelbulb()
    p = np_rng.uniform(-1.25, 1.25, (100_000, 3))
    f = obj.evaluate(p)
    assert np.all(np.isfinite(f))
    r = np.linalg.norm(p, axis=1)
    assert np.all(f[r > 1.2] > 0)                   # the set lies inside radius 1.2
    assert np.all(f <= 0.5 * np.maximum(r, 1.0))  # and the estimate never exceeds |p| (scaled)
    assert np.mean(f <= 0) == pytest.approx(0.15, abs=0.03)
    assert obj.evaluate(np.zeros(3)) == 0.0         # the origin never escapes


def test20_mandelbulb_hit_ratio_is_stable_across_iterations_and_scale():
    # a fixed grid of parallel rays through the bulb: the silhouette converges with iterations
    g = np.linspace(-1.3, 1.3, 48)
    X, Y = np.meshgrid(g, g)
    o = np.stack([X.ravel(), Y.ravel(), np.full(X.size, -3.0)], 1)
    d = np.array([0.0, 0.0, 1.0])
    ratios = {}
    for it, sc in ((6, 0.5), (8, 0.5), (10, 0.5), (8, 0.35)):
        row, lo, hi = sdf.mandelbulb(iterations=it, de_scale=sc).encode(max_steps=2000, check=False)
        vs, ps = sdf.sdf_scratch()
        info = np.zeros(8)
        hits = [sdf.sdf_intersect(row, tuple(lo), tuple(hi), tuple(oi), tuple(d), 0.0, np.inf, vs, ps, info)[0]
                for oi in o]
        ratios[(it, sc)] = np.mean(np.array(hits) == sdf.STATUS_HIT)
    base = ratios[(8, 0.5)]
    assert 0.3 < base < 0.7
    for k, v in ratios.items():
        assert abs(v - base) < 0.03, ratios
