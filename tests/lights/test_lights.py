"""Light sampling: emitter selection, next-event estimates of irradiance against closed forms
(polygon form factor, sphere π L sin²θ, point I cos/d², spot falloff, directional, constant sky),
``light_pdf_w`` against the density of ``sample_light`` (pointwise and by a chi-square test over
the sphere of directions), and ``sample_emission``'s pdfs (emitted power, position and direction
distributions).

Statistical assertions share DEFAULT_ALPHA (1e-6) Šidák-corrected over N_Z z-tests, and the
chi-square tests DEFAULT_CHI2_ALPHA (1e-5) over N_CHI2.
"""
import math

import numpy as np
import pytest
from scipy import integrate

from raylab.lights.sample import (emitted, env_radiance, light_pdf_w, light_pdf_w_batch, sample_emission_batch,
                                  sample_light, sample_light_batch, select_emitter, spot_falloff)
from raylab.scene.arrays import (EM_AREA_SPHERE, EM_AREA_TRI, EM_CONSTANT, EM_DIRECTIONAL, EM_NPARAM, EM_POINT,
                                 EM_SPOT, MAT_NPARAM, SceneArrays, material_lobes)
from raylab.testing.chi2 import DEFAULT_CHI2_ALPHA, ChiSquareTest, PlanarDomain, SphericalDomain
from raylab.testing.stats import DEFAULT_ALPHA, assert_mean_close, sidak_alpha

N_Z = 24
ALPHA = sidak_alpha(DEFAULT_ALPHA, N_Z)
N_CHI2 = 5
N = 200_000


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def make_light_scene(tris=(), spheres=(), emitters=(), weights=None, bounds=((-1, -1, -1), (1, 1, 1))):
    """Minimal SceneArrays for light sampling (BVH empty; one diffuse material).

    tris: [(p0, p1, p2)]; spheres: [(centre, radius, flip)]; emitters: [(EM_*, prim, {slot: values})]
    with slots as in raylab.scene.arrays (0: radiance/intensity, 3: position, 6: axis/direction,
    9: cutoff, 10: beam); weights: selection weights (default uniform).
    """
    T, S = len(tris), len(spheres)
    tri = np.array(tris, dtype=float).reshape(T, 3, 3)
    e1 = tri[:, 1] - tri[:, 0]
    e2 = tri[:, 2] - tri[:, 0]
    ng = np.cross(e1, e2)
    ng = ng / np.maximum(np.linalg.norm(ng, axis=1, keepdims=True), 1e-300)
    E = len(emitters)
    em_type = np.array([em[0] for em in emitters], dtype=np.int32)
    em_prim = np.array([em[1] for em in emitters], dtype=np.int32)
    em_param = np.zeros((E, EM_NPARAM))
    for i, (_, _, slots) in enumerate(emitters):
        for k, v in slots.items():
            v = np.atleast_1d(np.asarray(v, dtype=float))
            em_param[i, k:k + v.size] = v
    w = np.ones(E) if weights is None else np.asarray(weights, dtype=float)
    pmf = w / w.sum() if E else np.zeros(0)
    cdf = np.concatenate([[0.0], np.cumsum(pmf)])
    if E:
        cdf[-1] = 1.0
    env = [i for i, em in enumerate(emitters) if em[0] == EM_CONSTANT]
    prim_light = np.full(T + S, -1, dtype=np.int32)
    for i, em in enumerate(emitters):
        if em[1] >= 0:
            prim_light[em[1]] = i
    z3 = np.zeros((0, 3))
    i32 = np.zeros(0, dtype=np.int32)
    return SceneArrays(
        tri_p0=np.ascontiguousarray(tri[:, 0]), tri_e1=e1, tri_e2=e2, tri_ng=ng,
        tri_n=np.repeat(ng[:, None, :], 3, axis=1), tri_uv=np.zeros((T, 3, 2)),
        sph_c=np.array([s[0] for s in spheres], dtype=float).reshape(S, 3),
        sph_r=np.array([s[1] for s in spheres], dtype=float),
        sph_flip=np.array([s[2] for s in spheres], dtype=np.int8),
        sdf_code=np.zeros((0, 1)), sdf_lo=z3, sdf_hi=z3,
        prim_mat=np.zeros(T + S, dtype=np.int32), prim_light=prim_light,
        mat_type=np.zeros(1, dtype=np.int32), mat_flags=np.zeros(1, dtype=np.int32),
        mat_param=np.full((1, MAT_NPARAM), 0.5), mat_lobes=material_lobes([0], np.full((1, MAT_NPARAM), 0.5)),
        em_type=em_type, em_prim=em_prim, em_param=em_param, em_cdf=cdf, em_pmf=pmf,
        env_em=np.int64(env[0] if env else -1),
        bounds_lo=np.array(bounds[0], dtype=float), bounds_hi=np.array(bounds[1], dtype=float),
        bvh_lo=z3, bvh_hi=z3, bvh_offset=i32, bvh_count=i32, bvh_axis=i32, bvh_prims=i32,
        bvh4_node=np.zeros((0, 32), np.int32))


def polygon_irradiance(L, p, n, verts):
    """Irradiance from a uniform Lambertian polygon (Lambert's form factor formula):
    E = (L/2) |Σ β_i n·γ_i|, β_i the angle subtended by edge i, γ_i its unit plane normal."""
    v = [unit(np.asarray(q, dtype=float) - p) for q in verts]
    tot = 0.0
    for i in range(len(v)):
        a, b = v[i], v[(i + 1) % len(v)]
        c = np.cross(a, b)
        tot += math.acos(np.clip(a @ b, -1, 1)) * (np.asarray(n) @ unit(c))
    return 0.5 * L * abs(tot)


def nee_irradiance(sc, p, n, seed):
    """Per-sample NEE estimates of irradiance at p with normal n: Le·max(0, n·wi)/pdf_w."""
    rng = np.random.default_rng(seed)
    ok, e, wi, dist, Le, pdf, delta = sample_light_batch(sc, tuple(map(float, p)), rng.random((N, 3)))
    c = np.maximum(0.0, wi @ np.asarray(n, dtype=float))
    est = np.where(ok, Le[:, 0] * c / np.where(ok, pdf, 1.0), 0.0)
    return est, ok, e, wi, dist, pdf


RECT = [(-1.0, -1.0, 2.0), (1.0, -1.0, 2.0), (1.0, 1.0, 2.0), (-1.0, 1.0, 2.0)]   # facing -z (towards origin)


def rect_scene(L=3.0):
    a, b, c, d = RECT
    tris = [(a, c, b), (a, d, c)]          # counter-clockwise seen from below: normal -z
    return make_light_scene(tris=tris, emitters=[(EM_AREA_TRI, 0, {0: [L, L, L]}), (EM_AREA_TRI, 1, {0: [L, L, L]})],
                            weights=[2.0, 2.0])


# ---------------------------------------------------------------- cheap checks first

def test_select_emitter_binary_search():
    sc = make_light_scene(emitters=[(EM_POINT, -1, {0: 1.0}), (EM_POINT, -1, {0: 1.0}), (EM_POINT, -1, {0: 1.0}),
                                    (EM_POINT, -1, {0: 1.0})], weights=[0.2, 0.0, 0.5, 0.3])
    u = (np.arange(10000) + 0.5) / 10000
    picks = np.array([select_emitter(sc, x) for x in u])
    np.testing.assert_allclose(np.bincount(picks, minlength=4) / 1e4, [0.2, 0.0, 0.5, 0.3], atol=2e-4)
    assert select_emitter(sc, 0.0) == 0 and select_emitter(sc, 0.2) == 2 and select_emitter(sc, 0.99999999) == 3
    assert select_emitter(make_light_scene(), 0.5) == -1
    assert not sample_light(make_light_scene(), (0.0, 0.0, 0.0), 0.5, 0.5, 0.5)[0]


def test_delta_lights_closed_forms():
    I = np.array([2.0, 3.0, 4.0])
    sc = make_light_scene(emitters=[
        (EM_POINT, -1, {0: I, 3: [0.0, 0.0, 2.0]}),
        (EM_SPOT, -1, {0: I, 3: [0.0, 0.0, 2.0], 6: [0.0, 0.0, -1.0], 9: math.radians(30), 10: math.radians(10)}),
        (EM_DIRECTIONAL, -1, {0: [5.0, 5.0, 5.0], 6: unit([1.0, 0.0, -1.0])}),
    ])
    pmf = 1 / 3
    p = (0.5, 0.0, 0.0)
    ok, e, wi, dist, Le, pdf, delta = sample_light(sc, p, 0.1, 0.3, 0.3)
    d2 = 0.25 + 4.0
    assert ok and e == 0 and delta and pdf == pytest.approx(pmf)
    assert dist == pytest.approx(math.sqrt(d2))
    np.testing.assert_allclose(Le, I / d2)                    # I/d², no cosine at the light
    np.testing.assert_allclose(wi, unit([-0.5, 0.0, 2.0]))
    # spot: full inside the beam, linear in angle between beam and cutoff, zero outside
    th = math.atan2(0.5, 2.0)
    ok, e, wi, dist, Le, pdf, delta = sample_light(sc, p, 0.5, 0.3, 0.3)
    assert ok and e == 1 and delta
    np.testing.assert_allclose(Le, I / d2 * (math.radians(30) - th) / math.radians(20))
    ok, e, wi, dist, Le, pdf, delta = sample_light(sc, (0.2, 0.0, 0.0), 0.5, 0.3, 0.3)
    np.testing.assert_allclose(Le, I / 4.04)
    assert not sample_light(sc, (3.0, 0.0, 0.0), 0.5, 0.3, 0.3)[0]
    assert spot_falloff(math.cos(math.radians(20)), math.radians(30), math.radians(10)) == pytest.approx(0.5)
    # directional: arrives from -direction, irradiance per perpendicular area
    ok, e, wi, dist, Le, pdf, delta = sample_light(sc, p, 0.9, 0.3, 0.3)
    assert ok and e == 2 and delta and dist == math.inf
    np.testing.assert_allclose(wi, unit([-1.0, 0.0, 1.0]))
    np.testing.assert_allclose(Le, 5.0)
    # delta lights cannot be hit by BSDF sampling
    for k in range(3):
        assert light_pdf_w(sc, k, p, (0.0, 0.0, 2.0), (0.0, 0.0, 1.0), wi) == 0.0
        assert emitted(sc, k, p, (0.0, 0.0, 1.0), (0.0, 0.0, 1.0)) == (0.0, 0.0, 0.0)
    assert env_radiance(sc, (0.0, 0.0, 1.0)) == (0.0, 0.0, 0.0)


def test_one_sided_emission_and_environment():
    sc = make_light_scene(tris=[((0, 0, 0), (1, 0, 0), (0, 1, 0))],
                          emitters=[(EM_AREA_TRI, 0, {0: [1.0, 2.0, 3.0]}), (EM_CONSTANT, -1, {0: [0.5, 0.25, 0.125]})])
    n = (0.0, 0.0, 1.0)
    assert emitted(sc, 0, (0.2, 0.2, 0.0), n, unit([0.1, 0.0, 1.0])) == (1.0, 2.0, 3.0)
    assert emitted(sc, 0, (0.2, 0.2, 0.0), n, (0.0, 0.0, -1.0)) == (0.0, 0.0, 0.0)
    assert env_radiance(sc, (0.3, 0.4, -0.5)) == (0.5, 0.25, 0.125)
    assert emitted(sc, 1, (0.0, 0.0, 0.0), n, n) == (0.5, 0.25, 0.125)
    # from behind the triangle no sample succeeds (the back is black but still occludes)
    rng = np.random.default_rng(0)
    ok, e, *_ = sample_light_batch(sc, (0.2, 0.2, -1.0), np.column_stack([np.full(1000, 0.2), rng.random((1000, 2))]))
    assert not ok.any()


# ---------------------------------------------------------------- NEE irradiance against closed forms

@pytest.mark.statistical
@pytest.mark.parametrize("where", ["below-centre", "offset-tilted"])
def test_rectangle_light_irradiance(where):
    sc = rect_scene(L=3.0)
    if where == "below-centre":
        p, n = np.zeros(3), np.array([0.0, 0.0, 1.0])
    else:
        p, n = np.array([0.7, -0.4, 0.3]), unit([0.3, 0.2, 1.0])
    est, ok, e, wi, dist, pdf = nee_irradiance(sc, p, n, seed=1)
    assert_mean_close(est, expected=polygon_irradiance(3.0, p, n, RECT), alpha=ALPHA, what=f"rectangle {where}")
    # sampled points lie on the light, and light_pdf_w reproduces the returned pdf
    x = p + wi[ok] * dist[ok, None]
    np.testing.assert_allclose(x[:, 2], 2.0, atol=1e-12)
    assert np.all(np.abs(x[:, :2]) <= 1 + 1e-12)
    for k in (0, 1):
        sel = e[ok] == k
        nl = np.broadcast_to(sc.tri_ng[k], (sel.sum(), 3))
        np.testing.assert_allclose(light_pdf_w_batch(sc, k, tuple(p), x[sel], nl, wi[ok][sel]), pdf[ok][sel], rtol=1e-9)


@pytest.mark.statistical
@pytest.mark.parametrize("case", ["facing", "tilted", "far-small"])
def test_sphere_light_irradiance(case):
    L = 2.0
    c = np.array([0.0, 0.0, 3.0])
    r = {"facing": 1.0, "tilted": 1.5, "far-small": 0.01}[case]
    sc = make_light_scene(spheres=[(c, r, 0)], emitters=[(EM_AREA_SPHERE, 0, {0: [L, L, L]})])
    p = np.zeros(3)
    n = np.array([0.0, 0.0, 1.0]) if case != "tilted" else unit([0.5, 0.0, 1.0])
    # fully above the horizon: E = π L sin²θ cos β with sin θ = r/d
    expect = math.pi * L * (r / 3.0) ** 2 * (n @ unit(c - p))
    est, ok, e, wi, dist, pdf = nee_irradiance(sc, p, n, seed=2)
    assert_mean_close(est, expected=expect, alpha=ALPHA, what=f"sphere light {case}")
    x = p + wi[ok] * dist[ok, None]
    np.testing.assert_allclose(np.linalg.norm(x - c, axis=1), r, rtol=1e-9)
    nl = (x - c) / r
    np.testing.assert_allclose(light_pdf_w_batch(sc, 0, tuple(p), x, nl, wi[ok]), pdf[ok], rtol=1e-9)
    assert np.all(np.einsum("ij,ij->i", nl, wi[ok]) < 0)      # the near (visible) side


@pytest.mark.statistical
def test_sphere_light_from_inside_falls_back_to_area_sampling():
    L = 1.5
    c = np.array([0.2, -0.1, 0.3])
    inward = make_light_scene(spheres=[(c, 2.0, 1)], emitters=[(EM_AREA_SPHERE, 0, {0: [L, L, L]})])
    outward = make_light_scene(spheres=[(c, 2.0, 0)], emitters=[(EM_AREA_SPHERE, 0, {0: [L, L, L]})])
    p, n = np.array([0.5, 0.4, -0.6]), unit([1.0, -2.0, 0.5])
    # inside a uniformly emitting (inward-facing) sphere, radiance L arrives from everywhere: E = π L
    est, ok, e, wi, dist, pdf = nee_irradiance(inward, p, n, seed=3)
    assert_mean_close(est, expected=math.pi * L, alpha=ALPHA, what="inside an emitting sphere")
    x = p + wi[ok] * dist[ok, None]
    nl = -(x - c) / 2.0
    np.testing.assert_allclose(light_pdf_w_batch(inward, 0, tuple(p), x, nl, wi[ok]), pdf[ok], rtol=1e-9)
    # an outward-facing sphere shows its back to a point inside: nothing arrives
    est, ok, *_ = nee_irradiance(outward, p, n, seed=3)
    assert not ok.any()


@pytest.mark.statistical
def test_point_spot_directional_environment_irradiance():
    L = 0.7
    sc = make_light_scene(emitters=[(EM_CONSTANT, -1, {0: [L, L, L]})])
    n = unit([0.2, -0.3, 1.0])
    est, ok, e, wi, dist, pdf = nee_irradiance(sc, np.zeros(3), n, seed=4)
    assert_mean_close(est, expected=math.pi * L, alpha=ALPHA, what="constant environment E = πL")
    np.testing.assert_allclose(pdf, 1 / (4 * math.pi))
    # several delta lights at once: the NEE estimate averages their I cos/d² through the pmf
    I = 2.0
    sc = make_light_scene(emitters=[
        (EM_POINT, -1, {0: [I, I, I], 3: [0.0, 1.0, 2.0]}),
        (EM_SPOT, -1, {0: [I, I, I], 3: [0.0, 0.0, 3.0], 6: [0.0, 0.0, -1.0], 9: 0.5, 10: 0.2}),
        (EM_DIRECTIONAL, -1, {0: [1.5, 1.5, 1.5], 6: unit([0.0, 1.0, -2.0])})], weights=[1.0, 2.0, 3.0])
    p, n = np.array([0.3, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
    d1 = np.array([0.0, 1.0, 2.0]) - p
    e_point = I * (n @ unit(d1)) / (d1 @ d1)
    d2 = np.array([0.0, 0.0, 3.0]) - p
    e_spot = I * spot_falloff(unit(d2) @ np.array([0, 0, 1.0]), 0.5, 0.2) * (n @ unit(d2)) / (d2 @ d2)
    e_dir = 1.5 * (n @ -unit([0.0, 1.0, -2.0]))
    est, ok, e, wi, dist, pdf = nee_irradiance(sc, p, n, seed=5)
    assert_mean_close(est, expected=e_point + e_spot + e_dir, alpha=ALPHA, what="point + spot + directional")


# ---------------------------------------------------------------- chi-square: light_pdf_w is the density of sample_light

def _ray_triangle(o, d, p0, e1, e2):
    pv = np.cross(d, e2)
    det = pv @ e1
    inv = 1.0 / np.where(np.abs(det) > 1e-300, det, 1.0)
    tv = o - p0
    u = (pv @ tv) * inv
    qv = np.cross(tv, e1)
    v = (d @ qv) * inv
    t = (qv @ e2) * inv
    hit = (np.abs(det) > 1e-14) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
    return hit, t


def _ray_sphere(o, d, c, r):
    oc = o - c
    b = d @ oc
    disc = b * b - (oc @ oc - r * r)
    sq = np.sqrt(np.maximum(disc, 0.0))
    t0 = -b - sq
    t1 = -b + sq
    t = np.where(t0 > 1e-12, t0, t1)
    return (disc > 0) & (t > 1e-12), t


def mixed_scene():
    tris = [((-2.0, -1.0, 1.0), (0.5, -1.5, 1.5), (-0.5, 1.5, 0.7))]     # normal roughly -z (faces p)
    tris = [(a, c, b) for a, b, c in tris]
    return make_light_scene(tris=tris, spheres=[((1.5, 1.0, -1.0), 1.2, 0)],
                            emitters=[(EM_AREA_TRI, 0, {0: [1.0, 1.0, 1.0]}), (EM_AREA_SPHERE, 1, {0: [2.0, 2.0, 2.0]}),
                                      (EM_CONSTANT, -1, {0: [0.1, 0.1, 0.1]})], weights=[2.0, 3.0, 1.0])


def direction_density(sc, p):
    """Σ_e light_pdf_w over the emitters a direction reaches (front side), by ray casting in NumPy."""
    def pdf(w):
        w = np.ascontiguousarray(w)
        tot = np.zeros(w.shape[0])
        for e in range(sc.em_type.shape[0]):
            typ = sc.em_type[e]
            if typ == EM_CONSTANT:
                tot += light_pdf_w_batch(sc, e, tuple(p), w, w, w)
                continue
            if typ == EM_AREA_TRI:
                k = sc.em_prim[e]
                hit, t = _ray_triangle(p, w, sc.tri_p0[k], sc.tri_e1[k], sc.tri_e2[k])
                nl = np.broadcast_to(sc.tri_ng[k], w.shape)
            else:
                k = sc.em_prim[e] - sc.tri_p0.shape[0]
                hit, t = _ray_sphere(p, w, sc.sph_c[k], sc.sph_r[k])
                nl = (p + w * t[:, None] - sc.sph_c[k]) / sc.sph_r[k]
            x = p + w * t[:, None]
            v = light_pdf_w_batch(sc, e, tuple(p), np.ascontiguousarray(x), np.ascontiguousarray(nl), w)
            tot += np.where(hit, v, 0.0)
        return tot
    return pdf


def light_chi2(sc, p, pdf_scale=None, extra_levels=3):
    p = np.asarray(p, dtype=float)

    def sample(u):
        ok, e, wi, dist, Le, pdf, delta = sample_light_batch(sc, tuple(p), np.ascontiguousarray(u))
        wi[~ok] = np.nan
        return wi

    dens = direction_density(sc, p)
    pdf = dens if pdf_scale is None else (lambda w: pdf_scale(w) * dens(w))
    return ChiSquareTest(SphericalDomain(), sample, pdf, sample_dim=3, sample_count=N, res=24, seed=7, max_levels=4,
                         extra_levels=extra_levels)


@pytest.mark.statistical
@pytest.mark.parametrize("where", [(0.0, 0.0, 0.0), (0.8, -0.5, 0.3)])
def test_light_directions_match_light_pdf_w(where):
    t = light_chi2(mixed_scene(), where)
    assert t.run(alpha=DEFAULT_CHI2_ALPHA, test_count=N_CHI2), t.message


@pytest.mark.statistical
def test_wrong_light_pdf_fails():
    """Negative control: forgetting the cosine at the light (pdf_a·d² instead of pdf_a·d²/cos θl)
    on the triangle makes the chi-square test fail."""
    sc = mixed_scene()
    p = np.zeros(3)
    n_l = sc.tri_ng[0]

    def cos_factor(w):
        hit, _ = _ray_triangle(p, w, sc.tri_p0[0], sc.tri_e1[0], sc.tri_e2[0])
        return np.where(hit, np.abs(w @ n_l), 1.0)
    # (no extra refinement of disagreeing cells: it only sharpens the expectation, and here
    # hundreds of cells disagree)
    t = light_chi2(sc, p, pdf_scale=cos_factor, extra_levels=0)
    assert not t.run(alpha=DEFAULT_CHI2_ALPHA, test_count=N_CHI2)


# ---------------------------------------------------------------- sample_emission

def _spot_power(I, cutoff, beam):
    v, _ = integrate.quad(lambda t: spot_falloff(math.cos(t), cutoff, beam) * math.sin(t), 0, cutoff,
                          points=[beam], epsabs=1e-13, epsrel=1e-12)
    return 2 * math.pi * I * v


EMISSION = {
    "triangle": (dict(tris=[((0, 0, 0), (2, 0, 0), (0, 1, 1))], emitters=[(EM_AREA_TRI, 0, {0: 1.5})]),
                 lambda: 1.5 * math.pi * 0.5 * np.linalg.norm(np.cross([2, 0, 0], [0, 1, 1]))),
    "sphere": (dict(spheres=[((0.0, 1.0, 0.0), 0.7, 0)], emitters=[(EM_AREA_SPHERE, 0, {0: 2.0})]),
               lambda: 2.0 * math.pi * 4 * math.pi * 0.49),
    "point": (dict(emitters=[(EM_POINT, -1, {0: 3.0, 3: [0.0, 0.0, 1.0]})]), lambda: 4 * math.pi * 3.0),
    "spot": (dict(emitters=[(EM_SPOT, -1, {0: 3.0, 3: [0.0, 0.0, 1.0], 6: unit([0.0, 1.0, -1.0]), 9: 0.6, 10: 0.25})]),
             lambda: _spot_power(3.0, 0.6, 0.25)),
    "directional": (dict(emitters=[(EM_DIRECTIONAL, -1, {0: 4.0, 6: unit([1.0, 1.0, -1.0])})],
                         bounds=((-1, -2, 0), (3, 1, 2))), lambda: 4.0 * math.pi * (0.5 * math.sqrt(29)) ** 2),
    "environment": (dict(emitters=[(EM_CONSTANT, -1, {0: 0.5})], bounds=((-1, -1, -1), (1, 1, 1))),
                    lambda: 0.5 * 4 * math.pi * math.pi * 3.0),
    "mixed": (dict(tris=[((0, 0, 0), (2, 0, 0), (0, 1, 1))], emitters=[(EM_AREA_TRI, 0, {0: 1.5}),
                                                                      (EM_POINT, -1, {0: 3.0, 3: [0.0, 0.0, 1.0]})],
                   weights=[1.0, 3.0]),
              lambda: 1.5 * math.pi * 0.5 * np.linalg.norm(np.cross([2, 0, 0], [0, 1, 1])) + 4 * math.pi * 3.0),
}


@pytest.mark.statistical
@pytest.mark.parametrize("kind", list(EMISSION))
def test_emission_power(kind):
    """E[Le·|n·w| / (pdf_a·pdf_w)] is the emitted power Φ (area: π A L; point: 4π I; spot: 2π I ∫
    falloff sin θ dθ; directional/environment: the flux through the disk of the bounding sphere)."""
    kw, power = EMISSION[kind]
    sc = make_light_scene(**kw)
    rng = np.random.default_rng(8)
    ok, e, p, n, w, Le, pa, pw = sample_emission_batch(sc, rng.random((N, 5)))
    assert ok.mean() > 0.99
    cos = np.abs(np.einsum("ij,ij->i", n, w))
    est = np.where(ok, Le[:, 0] * cos / np.where(ok, pa * pw, 1.0), 0.0)
    if np.ptp(est) <= 1e-12 * abs(est.mean()):
        # cosine-weighted area emission (and a point's uniform sphere) is perfectly importance
        # sampled: every sample carries exactly the power
        assert est.mean() == pytest.approx(power(), rel=1e-9)
    else:
        assert_mean_close(est, expected=power(), alpha=ALPHA, what=f"emitted power of {kind}")
    if kind in ("triangle", "sphere"):
        assert np.all(np.einsum("ij,ij->i", n[ok], w[ok]) > 0)        # leaves the front side
    if kind == "sphere":
        np.testing.assert_allclose(np.linalg.norm(p[ok] - [0.0, 1.0, 0.0], axis=1), 0.7, rtol=1e-12)
    if kind in ("directional", "environment"):
        # the origins lie one radius behind the bounding sphere's centre, within its radius
        c = 0.5 * (sc.bounds_lo + sc.bounds_hi)
        R = 0.5 * np.linalg.norm(sc.bounds_hi - sc.bounds_lo)
        off = p[ok] - c
        np.testing.assert_allclose(np.einsum("ij,ij->i", off, w[ok]), -R, rtol=1e-9)
        assert np.all(np.linalg.norm(off + R * w[ok], axis=1) <= R * (1 + 1e-9))


@pytest.mark.statistical
def test_emission_distributions():
    """Positions uniform on the triangle (barycentric density 2) and directions cos/π about its
    normal, each checked against the returned pdf by chi-square."""
    kw, _ = EMISSION["triangle"]
    sc = make_light_scene(**kw)
    e1, e2, n = sc.tri_e1[0], sc.tri_e2[0], sc.tri_ng[0]
    A = 0.5 * np.linalg.norm(np.cross(e1, e2))
    M = np.linalg.pinv(np.stack([e1, e2], axis=1))

    def positions(u):
        ok, e, p, nn, w, Le, pa, pw = sample_emission_batch(sc, np.ascontiguousarray(u))
        np.testing.assert_allclose(pa[ok], 1.0 / A)
        return (p - sc.tri_p0[0]) @ M.T                      # barycentric (b1, b2)

    t = ChiSquareTest(PlanarDomain(((0.0, 1.0), (0.0, 1.0))), positions,
                      lambda b: np.where((b[:, 0] + b[:, 1] <= 1.0), 2.0, 0.0), sample_dim=5, sample_count=N,
                      res=20, seed=9, max_levels=4)
    assert t.run(alpha=DEFAULT_CHI2_ALPHA, test_count=N_CHI2), t.message
    s = unit(e1)
    R = np.stack([s, np.cross(n, s), n])

    def directions(u):
        ok, e, p, nn, w, Le, pa, pw = sample_emission_batch(sc, np.ascontiguousarray(u))
        np.testing.assert_allclose(pw[ok], (w[ok] @ n) / math.pi, rtol=1e-12)
        return w @ R.T

    t = ChiSquareTest(SphericalDomain(), directions, lambda v: np.maximum(v[:, 2], 0.0) / math.pi, sample_dim=5,
                      sample_count=N, res=20, seed=10, max_levels=4)
    assert t.run(alpha=DEFAULT_CHI2_ALPHA, test_count=N_CHI2), t.message


@pytest.mark.parametrize("where", [(0.0, 0.0, 0.0), (0.8, -0.5, 0.3), "inside"])
def test_sampled_pdf_is_light_pdf_w(where):
    """The pdf ``sample_light`` returns with a sample (what next-event estimation divides by)
    is ``light_pdf_w`` at that sample (what MIS weighs BSDF hits with), selection pmf included,
    for every emitter of a scene whose lights are chosen with pmfs 1/3, 1/2, 1/6. The chi-square
    test above checks where the samples go, not the value returned with them: a pdf that drops
    the pmf of one kind of light passes it."""
    sc = mixed_scene()
    if where == "inside":
        # inside an inward-facing (flipped) sphere light, which is sampled by area, not by cone
        sc = sc._replace(sph_flip=np.ones_like(sc.sph_flip))
        where = (1.5, 1.2, -0.6)
    p = np.asarray(where, dtype=float)
    u = np.random.default_rng(3).random((4000, 3))
    ok, e, wi, dist, Le, pdf, delta = sample_light_batch(sc, tuple(p), np.ascontiguousarray(u))
    seen = set()
    for k in range(sc.em_type.shape[0]):
        sel = ok & (e == k)
        if not sel.any():
            continue
        seen.add(int(sc.em_type[k]))
        w = np.ascontiguousarray(wi[sel])
        if sc.em_type[k] == EM_CONSTANT:
            x, nl = w, w
        else:
            x = p + w * dist[sel][:, None]
            if sc.em_type[k] == EM_AREA_TRI:
                nl = np.broadcast_to(sc.tri_ng[sc.em_prim[k]], w.shape)
            else:
                j = sc.em_prim[k] - sc.tri_p0.shape[0]
                nl = (x - sc.sph_c[j]) / sc.sph_r[j] * (-1.0 if sc.sph_flip[j] else 1.0)
        want = light_pdf_w_batch(sc, k, tuple(p), np.ascontiguousarray(x), np.ascontiguousarray(nl), w)
        np.testing.assert_allclose(pdf[sel], want, rtol=1e-6, err_msg=f"emitter {k} (type {sc.em_type[k]})")
    assert EM_AREA_SPHERE in seen and EM_CONSTANT in seen
