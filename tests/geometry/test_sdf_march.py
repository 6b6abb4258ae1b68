"""Sphere tracing against closed-form intersections, thin features, the stopping rule,
over-relaxation, rays leaving a surface, soft shadows, and SDF objects as scene primitives
(Lecture §5; Hart 1996; Keinert et al. 2014)."""
import math

import numpy as np
import pytest

from raylab.geometry import sdf


def _trace(row, lo, hi, O, D, tmin=0.0, tmax=np.inf):
    """March every ray; returns status, t, steps arrays."""
    vs, ps = sdf.sdf_scratch()
    info = np.zeros(8)
    out = np.array([sdf.sdf_intersect(row, tuple(lo), tuple(hi), tuple(o), tuple(d), tmin, tmax, vs, ps, info)
                    for o, d in zip(O, D)])
    return out[:, 0].astype(int), out[:, 1], out[:, 2]


def _normals(row, P):
    vs, ps = sdf.sdf_scratch()
    return np.array([sdf.sdf_normal(row, tuple(p), vs, ps) for p in P])


def _rays_at(rng, lo, hi, n, radius=4.0):
    """Rays from a sphere around the box toward random points of the box grown by 20 %."""
    c = 0.5 * (lo + hi)
    size = hi - lo
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    O = c + radius * u
    T = lo - 0.2 * size + 1.4 * size * rng.random((n, 3))
    D = T - O
    return O, D / np.linalg.norm(D, axis=1, keepdims=True)


# ---- closed forms: smallest t > 0 of each shape (np.inf for a miss) and the outward normal ----

def _sphere_cf(O, D, r):
    b = np.sum(O * D, 1)
    c = np.sum(O * O, 1) - r * r
    disc = b * b - c
    t = np.where(disc >= 0, -b - np.sqrt(np.maximum(disc, 0)), np.inf)
    t = np.where(t > 0, t, np.inf)
    return t, (O + t[:, None] * D) / r


def _box_cf(O, D, b):
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-b - O) / D
        t2 = (b - O) / D
    tn = np.max(np.minimum(t1, t2), 1)
    tf = np.min(np.maximum(t1, t2), 1)
    t = np.where((tn <= tf) & (tn > 0), tn, np.inf)
    P = O + np.where(np.isfinite(t), t, 0)[:, None] * D
    axis = np.argmax(np.abs(P) / b, 1)
    n = np.zeros_like(P)
    n[np.arange(len(P)), axis] = np.sign(P[np.arange(len(P)), axis])
    return t, n


def _torus_cf(O, D, R, r):
    ts = np.full(len(O), np.inf)
    for i, (o, d) in enumerate(zip(O, D)):
        k = o @ o + R * R - r * r
        b = o @ d
        P = np.polynomial.Polynomial([k, 2 * b, 1.0])
        Q = np.polynomial.Polynomial([o[0] ** 2 + o[2] ** 2, 2 * (o[0] * d[0] + o[2] * d[2]), d[0] ** 2 + d[2] ** 2])
        roots = (P * P - 4 * R * R * Q).roots()
        real = roots[np.abs(roots.imag) < 1e-7].real
        real = real[real > 0]
        if real.size:
            t = real.min()
            # polish the root with Newton on the exact quartic
            F = P * P - 4 * R * R * Q
            dF = F.deriv()
            for _ in range(3):
                t -= F(t) / dF(t)
            ts[i] = t
    Pt = O + np.where(np.isfinite(ts), ts, 0)[:, None] * D
    ring = Pt * [1, 0, 1]
    ring = R * ring / np.maximum(np.linalg.norm(ring, axis=1, keepdims=True), 1e-300)
    n = Pt - ring
    return ts, n / np.linalg.norm(n, axis=1, keepdims=True)


def _capsule_cf(O, D, a, b, r):
    L = np.linalg.norm(b - a)
    u = (b - a) / L
    best = np.full(len(O), np.inf)
    oa = O - a
    # infinite cylinder, kept where the projection lies on the segment
    dp = D - (D @ u)[:, None] * u
    op = oa - (oa @ u)[:, None] * u
    A = np.sum(dp * dp, 1)
    B = np.sum(dp * op, 1)
    C = np.sum(op * op, 1) - r * r
    disc = B * B - A * C
    for sgn in (-1, 1):
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (-B + sgn * np.sqrt(np.maximum(disc, 0))) / A
        h = ((oa + t[:, None] * D) @ u)
        ok = (disc >= 0) & (t > 0) & (h >= 0) & (h <= L)
        best = np.where(ok & (t < best), t, best)
    for c, side in ((a, -1), (b, 1)):
        oc = O - c
        bb = np.sum(oc * D, 1)
        cc = np.sum(oc * oc, 1) - r * r
        disc = bb * bb - cc
        for sgn in (-1, 1):
            t = -bb + sgn * np.sqrt(np.maximum(disc, 0))
            h = ((O + t[:, None] * D - a) @ u)
            ok = (disc >= 0) & (t > 0) & ((h <= 0) if side < 0 else (h >= L))
            best = np.where(ok & (t < best), t, best)
    P = O + np.where(np.isfinite(best), best, 0)[:, None] * D
    h = np.clip((P - a) @ u, 0, L)
    n = P - (a + h[:, None] * u)
    return best, n / np.linalg.norm(n, axis=1, keepdims=True)


def _plane_cf(O, D, n, h):
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (h - O @ n) / (D @ n)
    t = np.where(t > 0, t, np.inf)
    return t, np.broadcast_to(n, O.shape)


SHAPES = {
    "sphere": (lambda: sdf.sphere(0.9), lambda O, D: _sphere_cf(O, D, 0.9), None),
    "box": (lambda: sdf.box((0.8, 0.5, 0.3)), lambda O, D: _box_cf(O, D, np.array([0.8, 0.5, 0.3])), None),
    "torus": (lambda: sdf.torus(0.8, 0.25), lambda O, D: _torus_cf(O, D, 0.8, 0.25), None),
    "capsule": (lambda: sdf.capsule((-0.5, -0.3, 0.1), (0.4, 0.5, -0.2), 0.3),
                lambda O, D: _capsule_cf(O, D, np.array([-0.5, -0.3, 0.1]), np.array([0.4, 0.5, -0.2]), 0.3), None),
    "plane": (lambda: sdf.plane((0.3, 1.0, -0.2), 0.1),
              lambda O, D: _plane_cf(O, D, np.array([0.3, 1.0, -0.2]) / np.linalg.norm([0.3, 1.0, -0.2]), 0.1),
              ((-1.5, -1.5, -1.5), (1.5, 1.5, 1.5))),
}


def _grazing_or_clipped(obj, O, D, t_cf, n_cf, bounds):
    """Rays too close to tangency for a fair comparison (the exact distance along a miss dips
    below 1e-3, or the hit is within 0.05 rad of grazing), or whose hit of the infinite plane
    is near or outside its clip box."""
    ts = np.linspace(0, 8, 4001)
    bad = np.zeros(len(O), bool)
    for i in range(len(O)):
        if np.isfinite(t_cf[i]):
            bad[i] = abs(n_cf[i] @ D[i]) < 0.05
        else:
            bad[i] = np.min(np.abs(obj.evaluate(O[i] + ts[:, None] * D[i]))) < 1e-3
    if bounds is not None:
        lo, hi = np.array(bounds[0]), np.array(bounds[1])
        P = O + np.where(np.isfinite(t_cf), t_cf, 0)[:, None] * D
        bad |= np.isfinite(t_cf) & np.any((P < lo + 1e-3) | (P > hi - 1e-3), axis=1)
    return bad


@pytest.mark.parametrize("name", sorted(SHAPES))
@pytest.mark.parametrize("omega", [1.0, 1.6])
def test01_hits_match_closed_forms(name, omega):
    make, cf, bounds = SHAPES[name]
    obj = make()
    row, lo, hi = obj.encode(omega=omega, bounds=bounds, max_steps=512)
    rng = np.random.default_rng(7)
    O, D = _rays_at(rng, lo, hi, 400)
    t_cf, n_cf = cf(O, D)
    keep = ~_grazing_or_clipped(obj, O, D, t_cf, n_cf, bounds)
    status, t, steps = _trace(row, lo, hi, O, D)
    hit = status == sdf.STATUS_HIT
    # hit or miss exactly as the closed form says
    np.testing.assert_array_equal(hit[keep], np.isfinite(t_cf[keep]))
    both = keep & hit
    assert both.sum() > 60
    eps = row[sdf.H_EPS_ABS] + row[sdf.H_EPS_REL] * t_cf[both]
    cos = np.abs(np.sum(n_cf[both] * D[both], 1))
    err = np.abs(t[both] - t_cf[both])
    # the stopping rule's guarantee: within eps(t) of the surface, i.e. eps / cos along the ray ...
    assert np.all(err <= eps / cos)
    # ... and after the Newton refinement, on the surface to ~1e-9 for these smooth shapes
    if name != "box":
        assert np.quantile(err, 0.95) < 1e-8
    P = O[both] + t[both, None] * D[both]
    n = _normals(row, P)
    nerr = np.linalg.norm(n - n_cf[both], axis=1)
    if name == "box":
        # away from edges, where the normal is not defined
        near_edge = np.sum(np.abs(np.abs(P) - [0.8, 0.5, 0.3]) < 1e-3, axis=1) >= 2
        nerr = nerr[~near_edge]
    assert np.max(nerr) < 1e-5


def test02_tetrahedral_normals_agree_with_central_differences():
    obj = sdf.smooth_union(sdf.torus(0.8, 0.25), sdf.sphere(0.5), 0.2)
    rc, lo, hi = obj.encode(normal="central")
    rt, _, _ = obj.encode(normal="tetra")
    rng = np.random.default_rng(2)
    O, D = _rays_at(rng, lo, hi, 200)
    st, t, _ = _trace(rc, lo, hi, O, D)
    P = O[st == 1] + t[st == 1, None] * D[st == 1]
    dots = np.sum(_normals(rc, P) * _normals(rt, P), 1)
    assert len(P) > 50 and np.min(dots) > 1 - 1e-8


# ---- thin features: a valid bound never lets the march step through ----

@pytest.mark.parametrize("omega", [1.0, 1.8])
def test03_thin_slab_at_grazing_angles_is_never_skipped(omega):
    half = 5e-4                                  # a 1 mm slab, 4 m wide
    slab = sdf.rotate(sdf.box((2.0, half, 2.0)), (0, 0, 1), 3.0)
    row, lo, hi = slab.encode(omega=omega, max_steps=100_000)
    n = np.array([-math.sin(math.radians(3)), math.cos(math.radians(3)), 0.0])   # top face normal
    rng = np.random.default_rng(11)
    m = 300
    elev = np.radians(rng.uniform(0.3, 5.0, m))   # angle above the slab's plane
    az = rng.uniform(0, 2 * np.pi, m)
    target = rng.uniform(-1.5, 1.5, (m, 2))
    # directions in the slab's frame, then rotated with it
    tang1 = np.array([math.cos(math.radians(3)), math.sin(math.radians(3)), 0.0])
    tang2 = np.array([0.0, 0.0, 1.0])
    D = -(np.sin(elev)[:, None] * n) + (np.cos(elev) * np.cos(az))[:, None] * tang1 + (np.cos(elev) * np.sin(az))[:, None] * tang2
    Tp = half * n + target[:, :1] * tang1 + target[:, 1:] * tang2        # point on the top face
    O = Tp - 6.0 * D
    status, t, steps = _trace(row, lo, hi, O, D)
    assert np.all(status == sdf.STATUS_HIT)
    t_top = 6.0
    eps = row[sdf.H_EPS_ABS] + row[sdf.H_EPS_REL] * t_top
    # never beyond the slab's bottom face, and at most eps / sin(elev) before the top face
    assert np.all(t <= t_top + 2 * half / np.sin(elev))
    assert np.all(t >= t_top - eps / np.sin(elev) - 1e-9)


def test04_thin_shell_silhouette_is_never_skipped():
    w = 2e-4
    row, lo, hi = sdf.shell(sdf.sphere(1.0), w).encode(omega=1.5, max_steps=20_000)
    b = np.linspace(0.9, 1.0 + 0.9 * w, 400)      # impact parameters up to the outer silhouette
    O = np.stack([b, np.zeros_like(b), np.full_like(b, -5.0)], 1)
    D = np.tile([0.0, 0.0, 1.0], (len(b), 1))
    status, t, _ = _trace(row, lo, hi, O, D)
    assert np.all(status == sdf.STATUS_HIT)
    t_cf = 5.0 - np.sqrt((1.0 + w) ** 2 - b ** 2)
    cos = np.sqrt((1.0 + w) ** 2 - b ** 2) / (1.0 + w)
    eps = row[sdf.H_EPS_ABS] + row[sdf.H_EPS_REL] * 5.0
    assert np.all(np.abs(t - t_cf) <= eps / cos + 1e-9)


# ---- the stopping rule ----

def test05_step_bound_is_a_miss_not_a_false_hit():
    # a 2e-3 gap between two slabs; a ray along the middle of it steps 1e-3 at a time
    gap = sdf.union(sdf.translate(sdf.box((10, 1, 10)), (0, -1, 0)), sdf.translate(sdf.box((10, 1, 10)), (0, 1.002, 0)))
    row, lo, hi = gap.encode(max_steps=64)
    st, t, steps = _trace(row, lo, hi, np.array([[-9.0, 1e-3, 0.0]]), np.array([[1.0, 0.0, 0.0]]))
    assert st[0] == sdf.STATUS_MAX_STEPS and steps[0] == 64


def test06_relative_epsilon_and_over_relaxation_reduce_steps():
    scene = sdf.union(sdf.plane((0, 1, 0), -1.0) & sdf.box(8.0), sdf.torus(1.0, 0.3), sdf.translate(sdf.sphere(0.5), (2, 0, 0)))
    rng = np.random.default_rng(5)
    O = np.tile([0.0, 0.5, -6.0], (300, 1))
    D = np.stack([rng.uniform(-0.6, 0.6, 300), rng.uniform(-0.5, 0.1, 300), np.ones(300)], 1)
    D /= np.linalg.norm(D, axis=1, keepdims=True)
    mean_steps = {}
    hits = {}
    for er in (0.0, 1e-4, 1e-3, 1e-2):
        for om in (1.0, 1.6):
            row, lo, hi = scene.encode(eps_rel=er, eps_abs=1e-5, omega=om, max_steps=4096)
            st, t, steps = _trace(row, lo, hi, O, D)
            mean_steps[er, om] = steps.mean()
            hits[er, om] = (st, t)
    for om in (1.0, 1.6):
        s = [mean_steps[er, om] for er in (0.0, 1e-4, 1e-3, 1e-2)]
        assert all(a >= b for a, b in zip(s, s[1:])), s
    for er in (0.0, 1e-4, 1e-3, 1e-2):
        assert mean_steps[er, 1.6] < mean_steps[er, 1.0]
        st1, t1 = hits[er, 1.0]
        st2, t2 = hits[er, 1.6]
        # every reported hit lies within the stopping rule's eps(t) of the surface
        for st, t in ((st1, t1), (st2, t2)):
            P = O[st == 1] + t[st == 1, None] * D[st == 1]
            assert np.all(np.abs(scene.evaluate(P)) < 1e-5 + er * t[st == 1])
        if er <= 1e-3:
            # over-relaxation finds the same surfaces (with a large eps a grazing ray may count
            # as a hit for one sample sequence and not for another)
            np.testing.assert_array_equal(st1, st2)
            assert np.all(np.abs(t1[st1 == 1] - t2[st2 == 1]) <= 1e-5 + er * t1[st1 == 1] * 20)


# ---- rays that start on, or inside, the surface ----

def test07_rays_leaving_the_surface_do_not_hit_it_again():
    row, lo, hi = sdf.sphere(1.0).encode()
    rng = np.random.default_rng(9)
    n = rng.normal(size=(300, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    w = rng.normal(size=(300, 3))
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    cosw = np.sum(n * w, 1)
    w = np.where(np.abs(cosw)[:, None] > 0.05, w, n)
    cosw = np.sum(n * w, 1)
    for jitter in (0.0, 1e-9, -1e-9, 3e-6):
        P = n * (1.0 + jitter)
        st, t, _ = _trace(row, lo, hi, P, w)
        out = cosw > 0
        assert np.all(st[out] != sdf.STATUS_HIT)                       # reflected / shadow rays escape
        assert np.all(st[~out] == sdf.STATUS_HIT)                      # refracted rays find the far side
        bb = np.sum(P * w, 1)
        far = -bb + np.sqrt(bb * bb - (np.sum(P * P, 1) - 1.0))     # exit of the unit sphere
        np.testing.assert_allclose(t[~out], far[~out], atol=1e-8)


def test08_ray_from_inside_finds_the_exit_and_non_unit_directions_scale_t():
    row, lo, hi = sdf.box((1.0, 2.0, 3.0)).encode()
    st, t, _ = _trace(row, lo, hi, np.array([[0.2, 0.0, 0.0]]), np.array([[1.0, 0.0, 0.0]]))
    assert st[0] == 1 and t[0] == pytest.approx(0.8, abs=1e-9)
    st2, t2, _ = _trace(row, lo, hi, np.array([[0.2, 0.0, 0.0]]), np.array([[2.0, 0.0, 0.0]]))
    assert st2[0] == 1 and t2[0] == pytest.approx(0.4, abs=1e-9)
    st3, _, _ = _trace(row, lo, hi, np.array([[0.2, 0.0, -9.0]]), np.array([[1.0, 0.0, 0.0]]))
    assert st3[0] == sdf.STATUS_MISS       # the box test rejects it without marching


# ---- soft shadows [Quilez] ----

def test09_soft_shadow_estimate_against_the_continuous_penumbra():
    row, lo, hi = sdf.sphere(1.0).encode()
    vs, ps = sdf.sdf_scratch()
    k = 8.0
    xs = np.linspace(0.0, 2.0, 41)
    vis = []
    for x in xs:
        v, _ = sdf.soft_shadow(row, (x, -3.0, 0.0), (0.0, 1.0, 0.0), 1e-3, 10.0, k, 256, vs, ps)
        vis.append(v)
        if x <= 1.0:
            assert v == 0.0                      # the shadow ray hits the sphere
        else:
            ts = np.linspace(1e-3, 10.0, 200_001)
            h = np.sqrt(x * x + (ts - 3.0) ** 2) - 1.0
            cont = min(1.0, k * np.min(h / ts))
            # sphere tracing samples the continuous curve: never darker than it, and close
            assert cont - 1e-9 <= v <= cont + 0.1
    assert np.all(np.diff(vis) >= -1e-12) and vis[-1] == 1.0


# ---- SDF objects as scene primitives (BVH, integrators) ----

def _scene_pair(use_sdf, debug=False, sdf_obj=None):
    from raylab.scene import Scene
    s = Scene(width=24, height=24, spp=8, max_depth=3)
    s.add_rectangle(to_world=_translate(0, -1, 0) @ _rot_x(-90) @ np.diag([4.0, 4.0, 1.0, 1.0]))
    if use_sdf:
        obj = sdf.sphere(1.0) if sdf_obj is None else sdf_obj
        row, lo, hi = obj.encode(debug=debug, check=not debug)
        s.add_sdf(row, lo, hi)
    else:
        s.add_sphere((0.0, 0.0, 0.0), 1.0)
    s.add_rectangle(to_world=_translate(0, 3.0, 0) @ _rot_x(90) @ np.diag([0.5, 0.5, 1.0, 1.0]), emission=(8.0, 8.0, 8.0))
    s.look_at((0.0, 1.0, -5.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), fov=45.0)
    return s.freeze()


def _rot_x(deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _translate(x, y, z):
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def test10_sdf_sphere_through_the_bvh_matches_the_analytic_sphere():
    from raylab.accel.bvh import trace
    from raylab.geometry.primitives import surface_at
    fa = _scene_pair(False)
    fs = _scene_pair(True)
    rng = np.random.default_rng(4)
    O = np.tile([0.0, 1.0, -5.0], (500, 1)) + rng.normal(scale=0.01, size=(500, 3))
    D = np.stack([rng.uniform(-0.3, 0.3, 500), rng.uniform(-0.45, 0.1, 500), np.ones(500)], 1)
    D /= np.linalg.norm(D, axis=1, keepdims=True)
    pa, ta, _, _ = trace(fa.arrays, O, D)
    ps_, ts, _, _ = trace(fs.arrays, O, D)
    sph_a = pa == fa.arrays.n_tri            # the analytic sphere's prim id
    sph_s = ps_ == fs.arrays.n_tri           # the SDF's prim id (no spheres in that scene)
    assert sph_a.sum() > 100
    # grazing rays may differ within eps; compare the rest
    P = O + ta[:, None] * D
    cos = np.abs(np.sum(P * D, 1))
    ok = ~sph_a | (cos > 0.05)
    np.testing.assert_array_equal(sph_a[ok], sph_s[ok])
    both = sph_a & sph_s
    cos_b = cos[both]
    err = np.abs(ts[both] - ta[both])
    assert np.all(err <= (1e-5 + 1e-4 * ta[both]) / cos_b)      # the stopping rule's bound
    assert np.quantile(err, 0.95) < 1e-8                          # refined onto the surface
    # ground hits agree too (the SDF's box does not hide anything)
    ground = (pa < fa.arrays.n_tri) & (ps_ < fs.arrays.n_tri)
    np.testing.assert_allclose(ts[ground], ta[ground], rtol=1e-12)
    for i in np.nonzero(both)[0][:50]:
        o, d = tuple(O[i]), tuple(D[i])
        p1, n1, _, _ = surface_at(fa.arrays, int(pa[i]), o, d, ta[i], 0.0, 0.0)
        p2, n2, _, _ = surface_at(fs.arrays, int(ps_[i]), o, d, ts[i], 0.0, 0.0)
        assert np.linalg.norm(np.subtract(p1, p2)) < 1e-5
        assert np.linalg.norm(np.subtract(n1, n2)) < 1e-5


def test11_debug_rows_report_a_non_bound_after_rendering_through_the_bvh():
    from raylab.accel.bvh import trace
    bad = _scene_pair(True, debug=True, sdf_obj=sdf.scale_distance(sdf.sphere(1.0), 3.0))
    O = np.tile([0.0, 1.0, -5.0], (64, 1))
    D = np.stack([np.linspace(-0.15, 0.15, 64), np.full(64, -0.2), np.ones(64)], 1)
    D /= np.linalg.norm(D, axis=1, keepdims=True)
    sdf.raise_on_violations(bad)                  # nothing recorded yet
    trace(bad.arrays, O, D)
    with pytest.raises(sdf.SDFBoundError, match="SDF object 0 is not a distance bound"):
        sdf.raise_on_violations(bad)
    sdf.reset_violations(bad.arrays.sdf_code)
    sdf.raise_on_violations(bad)
    good = _scene_pair(True, debug=True)
    trace(good.arrays, O, D)
    sdf.raise_on_violations(good)


@pytest.mark.slow
@pytest.mark.statistical
def test12_path_tracers_render_sdf_sphere_like_the_analytic_sphere():
    """Same scene (floor, unit sphere, area light), analytic sphere vs SDF sphere, for pt-mis
    and whitted.

    Same seed: the two renders draw the same random numbers and the hit points agree to
    ~1e-8, so almost every pixel is identical (silhouette and shadow-edge pixels can differ by
    a sample). Different seeds: the difference of the two
    images' sums in units of its standard error is N(0, 1) for a correct SDF primitive
    (|z| < 5 fails with p < 6e-7), and the per-pixel z^2 averages 1 (a lit-or-shadowed
    SDF that was wrong anywhere would push it up)."""
    from raylab.render import render
    fa = _scene_pair(False)
    fs = _scene_pair(True)
    for integ in ("pt-mis", "whitted"):
        ra = render(fa, integrator=integ, spp=64, seed=1, progress=False)
        rs = render(fs, integrator=integ, spp=64, seed=2, progress=False)
        r1 = render(fs, integrator=integ, spp=64, seed=1, progress=False)
        assert ra.bad_samples == 0 and rs.bad_samples == 0
        # same seed: only samples that pass within eps(t) of the silhouette or of a shadow's
        # edge differ (the stopping rule counts them as hits: the SDF is dilated by eps(t))
        same = np.abs(r1.image - ra.image).max(axis=2)
        assert np.mean(same > 1e-6) < 0.05, integ
        assert np.abs(r1.image - ra.image).sum() < 0.01 * ra.image.sum(), integ
        ia, is_ = ra.image.mean(axis=2), rs.image.mean(axis=2)
        va = (ra.stderr ** 2).mean(axis=2)
        vs = (rs.stderr ** 2).mean(axis=2)
        lit = (va + vs) > 0
        z = (ia - is_).sum() / math.sqrt((va + vs).sum())
        assert abs(z) < 5.0, (integ, z)
        chi = np.mean((ia - is_)[lit] ** 2 / (va + vs)[lit])
        assert chi < 1.6, (integ, chi)


def test13_two_sided_soft_shadow_is_half_on_the_shadow_boundary():
    row, lo, hi = sdf.sphere(1.0).encode()
    vs, ps = sdf.sdf_scratch()
    w = 0.05                                   # light of angular radius ~0.05 rad
    xs = np.linspace(0.8, 1.3, 51)
    vis = np.array([sdf.soft_shadow_smooth(row, (x, -3.0, 0.0), (0.0, 1.0, 0.0), 1e-3, 10.0, w, 1e-3, 0.5, 512, vs, ps)[0]
                    for x in xs])
    assert np.all(np.diff(vis) >= -1e-9)                     # brighter the farther the ray passes
    assert vis[0] == 0.0 and vis[-1] == 1.0
    # the ray through x = 1 touches the sphere: half the light is hidden
    assert sdf.soft_shadow_smooth(row, (1.0, -3.0, 0.0), (0.0, 1.0, 0.0), 1e-3, 10.0, w, 1e-4, 0.5, 4096, vs, ps)[0] \
        == pytest.approx(0.5, abs=0.05)


def test14_march_image_agrees_with_single_ray_intersections():
    from raylab.camera import generate_ray
    from raylab.demos import sdf_render as R
    scene = R.demo_scene()
    row, lo, hi = scene.encode()
    cam = R.demo_camera(24, 16)
    m = R.march_image(row, cam, lo, hi)
    assert m.status.shape == (16, 24) and m.steps.dtype == np.int64
    vs, ps = sdf.sdf_scratch()
    info = np.zeros(8)
    for y in range(0, 16, 3):
        for x in range(0, 24, 5):
            o, d = generate_ray(cam, x + 0.5, y + 0.5)
            st, t, k = sdf.sdf_intersect(row, tuple(lo), tuple(hi), o, d, 0.0, np.inf, vs, ps, info)
            assert st == m.status[y, x] and k == m.steps[y, x]
            if st == sdf.STATUS_HIT:
                assert t == pytest.approx(m.t[y, x], rel=1e-13)   # intersect renormalises d
    with pytest.raises(ValueError, match="omega"):
        R.march_image(row, cam, lo, hi, omega=2.0)


def test15_shadow_models_against_the_area_light_reference():
    from raylab.demos import sdf_render as R
    scene = R.demo_scene()
    row, lo, hi = scene.encode()
    cam = R.demo_camera(48, 30)
    light = dict(light_pos=(3.0, 6.0, -2.0), light_radius=0.6, intensity=40.0)
    res = {m: R.shade(row, cam, lo=lo, hi=hi, shadow=m, n_area=64, seed=3, **light) for m in ("none", "hard", "smooth", "area")}
    hit = res["area"].hit
    assert hit.mean() > 0.5 and np.all(np.isnan(res["area"].visibility[~hit]))
    ref = res["area"].visibility[hit]
    assert np.all((ref >= 0) & (ref <= 1))
    rmse = {m: np.sqrt(np.mean((res[m].visibility[hit] - ref) ** 2)) for m in ("none", "hard", "smooth")}
    # a penumbra estimate from one march beats the hard shadow, which beats no shadow at all
    assert rmse["smooth"] < rmse["hard"] < rmse["none"]
    # the area light is seeded by counters: the same seed gives the same image
    again = R.shade(row, cam, lo=lo, hi=hi, shadow="area", n_area=64, seed=3, **light)
    np.testing.assert_array_equal(again.image, res["area"].image)
    with pytest.raises(ValueError, match="shadow must be"):
        R.shade(row, cam, lo=lo, hi=hi, shadow="penumbra")
    with pytest.raises(ValueError, match="light_radius"):
        R.shade(row, cam, lo=lo, hi=hi, shadow="soft", light_radius=0.0)
