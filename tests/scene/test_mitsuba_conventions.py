"""raylab's Mitsuba conventions checked against Mitsuba 3 itself (``scalar_rgb``).

Needs the ``mitsuba`` package (the ``peers`` extra, which CI installs): a missing or broken
``mitsuba`` fails these tests instead of skipping them. Compared:
spectrum → RGB conversion, the geometry a file describes (ray hits: distance, geometric and
shading normals, uv), the camera's rays, the light definitions and the BSDF parameters.
"""
import math
import warnings

import numpy as np
import pytest

import mitsuba as mi  # the peers extra: fail, not skip, when it does not import

from raylab.camera import generate_ray  # noqa: E402
from raylab.scene import SceneWarning, load_mitsuba  # noqa: E402
from raylab.scene import arrays as A  # noqa: E402
from raylab.scene import spectrum as sp  # noqa: E402


@pytest.fixture(scope="module", autouse=True)
def _variant():
    mi.set_variant("scalar_rgb")


def _both(tmp_path, body, name="conv.xml"):
    p = tmp_path / name
    p.write_text(f'<?xml version="1.0"?>\n<scene version="3.0.0">\n{body}\n</scene>\n')
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SceneWarning)
        ours = load_mitsuba(p)
    return ours, mi.load_file(str(p))


# ---- spectra ---------------------------------------------------------------------------------

def test_cie_tables_match():
    rng = np.random.default_rng(3)
    for w in np.concatenate([rng.uniform(355, 835, 200), 360 + 5 * np.arange(95)]):
        np.testing.assert_allclose(sp.cie1931_xyz(w), np.array(mi.cie1931_xyz(float(w))), rtol=1e-5, atol=1e-9)
        assert sp.cie_d65(w) == pytest.approx(mi.cie_d65(float(w)), rel=1e-5, abs=1e-9)
    assert sp.CIE_Y_NORMALIZATION == pytest.approx(mi.MI_CIE_Y_NORMALIZATION, rel=1e-7)
    np.testing.assert_allclose(sp.xyz_to_srgb(np.eye(3)).T, np.array([mi.xyz_to_srgb(mi.Color3f(*e))
                                                                      for e in np.eye(3)]).T, rtol=1e-6)


@pytest.mark.filterwarnings("ignore::raylab.scene.errors.SceneWarning")   # out-of-gamut clamping, as Mitsuba
def test_spectrum_list_to_srgb_matches():
    rng = np.random.default_rng(4)
    for _ in range(20):
        n = rng.integers(2, 12)
        wl = np.sort(rng.uniform(350, 850, n))
        val = rng.uniform(0, 1, n)
        for bounded, d65 in ((False, False), (False, True)):
            ours = sp.spectrum_list_to_srgb(wl, val, bounded=bounded, d65=d65)
            theirs = np.array(mi.spectrum_list_to_srgb(wl.tolist(), val.tolist(), bounded, d65))
            np.testing.assert_allclose(ours, theirs, rtol=3e-5, atol=3e-6)


def test_xml_spectra_and_colours_match(tmp_path):
    ours, theirs = _both(tmp_path, """
      <shape type="sphere" id="a"><bsdf type="diffuse"><spectrum name="reflectance" value="400:0.2, 550:0.9, 700:0.4"/></bsdf>
        <emitter type="area"><spectrum name="radiance" value="420:3, 500:1, 650:6"/></emitter></shape>
      <shape type="sphere" id="b"><point name="center" value="3, 0, 0"/><bsdf type="diffuse"><spectrum name="reflectance" value="0.4"/></bsdf>
        <emitter type="area"><spectrum name="radiance" value="2.5"/></emitter></shape>
      <shape type="sphere" id="c"><point name="center" value="6, 0, 0"/><bsdf type="diffuse"><rgb name="reflectance" value="0.1, 0.5, 0.9"/></bsdf>
        <emitter type="area"><rgb name="radiance" value="7, 8, 9"/></emitter></shape>""")
    p = mi.traverse(theirs)
    a = ours.arrays
    for i, sid in enumerate("abc"):
        np.testing.assert_allclose(a.mat_param[a.prim_mat[i], :3], np.broadcast_to(p[f"{sid}.bsdf.reflectance.value"], 3),
                                   rtol=2e-5, atol=1e-6)
        np.testing.assert_allclose(a.em_param[a.prim_light[i], :3],
                                   np.broadcast_to(p[f"{sid}.emitter.radiance.value"], 3), rtol=2e-5, atol=1e-6)


# ---- geometry --------------------------------------------------------------------------------

GEOMETRY = """
  <shape type="rectangle" id="rect"><transform name="to_world"><scale x="0.8" y="0.5"/><rotate x="1" angle="-60"/>
    <translate x="-1" y="0.2" z="0.5"/></transform></shape>
  <shape type="rectangle" id="mirror_rect"><transform name="to_world"><scale x="-0.4" y="0.6"/>
    <rotate y="1" angle="35"/><translate x="1.4" y="1.2" z="-0.3"/></transform></shape>
  <shape type="rectangle" id="flip_rect"><boolean name="flip_normals" value="true"/><transform name="to_world">
    <scale value="0.5"/><translate x="0.2" y="-1.5" z="0.8"/></transform></shape>
  <shape type="cube" id="cube"><transform name="to_world"><scale x="0.3" y="0.5" z="0.2"/><rotate x="0.70710678" y="0.70710678" z="0" angle="30"/>
    <translate x="0.6" y="-0.4" z="-0.6"/></transform></shape>
  <shape type="disk" id="disk"><transform name="to_world"><scale value="0.6"/><rotate x="1" angle="-90"/>
    <translate y="-1.9"/></transform></shape>
  <shape type="sphere" id="ball"><point name="center" value="-0.9, -0.8, -0.5"/><float name="radius" value="0.4"/>
    <transform name="to_world"><scale value="1.5"/><translate y="0.3"/></transform></shape>
  <shape type="sphere" id="inner"><point name="center" value="1.2, 0.9, 1.1"/><float name="radius" value="0.35"/>
    <boolean name="flip_normals" value="true"/></shape>
  <shape type="obj" id="smooth"><string name="filename" value="smooth.obj"/>
    <transform name="to_world"><scale x="0.7" y="0.4" z="0.7"/><translate x="-0.6" y="1.1" z="-0.2"/></transform></shape>
  <shape type="obj" id="vn"><string name="filename" value="vn.obj"/>
    <transform name="to_world"><rotate z="1" angle="20"/><translate x="1.6" y="-0.9" z="0.9"/></transform></shape>
  <shape type="ply" id="ply"><string name="filename" value="n.ply"/>
    <transform name="to_world"><translate x="-1.6" y="-1.4" z="1.3"/></transform></shape>
"""


def _write_meshes(d):
    import trimesh
    ico = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
    lines = [f"v {x:.9f} {y:.9f} {z:.9f}" for x, y, z in ico.vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in ico.faces]
    (d / "smooth.obj").write_text("\n".join(lines) + "\n")
    # a bent quad strip with explicit (deliberately not face-aligned) vn and vt
    (d / "vn.obj").write_text("""v -0.5 -0.5 0
v 0.5 -0.5 0.2
v 0.5 0.5 0
v -0.5 0.5 0.3
v 0 0 0.6
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vt 0.5 0.5
vn 0.1 0 1
vn -0.2 0.1 1
vn 0 0.3 1
vn 0.2 -0.2 1
vn 0 0 1
f 1/1/1 2/2/2 5/5/5
f 2/2/2 3/3/3 5/5/5
f 3/3/3 4/4/4 5/5/5
f 4/4/4 1/1/1 5/5/5
""")
    cyl = trimesh.creation.cylinder(radius=0.3, height=0.5, sections=12)
    vn = np.asarray(cyl.vertex_normals)
    head = ["ply", "format ascii 1.0", f"element vertex {len(cyl.vertices)}", "property float x", "property float y",
            "property float z", "property float nx", "property float ny", "property float nz",
            f"element face {len(cyl.faces)}", "property list uchar int vertex_indices", "end_header"]
    body = [" ".join(f"{x:.7f}" for x in (*p, *n)) for p, n in zip(cyl.vertices, vn)]
    body += [f"3 {a} {b} {c}" for a, b, c in cyl.faces]
    (d / "n.ply").write_text("\n".join(head + body) + "\n")


def _brute_force(a, o, d):
    """Nearest hit of rays (o, d) against every triangle and sphere: (t, prim, b1, b2), prim = -1 on a miss."""
    n = len(o)
    best_t = np.full(n, np.inf)
    best_p = np.full(n, -1)
    best_b = np.zeros((n, 2))
    if a.n_tri:
        p0, e1, e2 = a.tri_p0[None], a.tri_e1[None], a.tri_e2[None]
        dd = d[:, None, :]
        pv = np.cross(dd, e2)
        det = np.einsum("nti,nti->nt", e1 * np.ones_like(pv), pv)
        inv = 1.0 / np.where(np.abs(det) > 1e-14, det, np.nan)
        tv = o[:, None, :] - p0
        u = np.einsum("nti,nti->nt", tv, pv) * inv
        qv = np.cross(tv, e1)
        v = np.einsum("nti,nti->nt", dd * np.ones_like(qv), qv) * inv
        t = np.einsum("nti,nti->nt", e2 * np.ones_like(qv), qv) * inv
        ok = (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-9)
        t = np.where(ok, t, np.inf)
        j = np.argmin(t, axis=1)
        tj = t[np.arange(n), j]
        better = tj < best_t
        best_t[better] = tj[better]
        best_p[better] = j[better]
        best_b[better] = np.stack([u[np.arange(n), j], v[np.arange(n), j]], axis=1)[better]
    for s in range(a.n_sph):
        oc = o - a.sph_c[s]
        b = np.einsum("ni,ni->n", oc, d)
        c = np.einsum("ni,ni->n", oc, oc) - a.sph_r[s] ** 2
        disc = b * b - c
        sq = np.sqrt(np.maximum(disc, 0))
        t0, t1 = -b - sq, -b + sq
        t = np.where(t0 > 1e-9, t0, t1)
        t = np.where((disc >= 0) & (t > 1e-9), t, np.inf)
        better = t < best_t
        best_t[better] = t[better]
        best_p[better] = a.n_tri + s
    return best_t, best_p, best_b


def test_geometry_matches_ray_for_ray(tmp_path):
    _write_meshes(tmp_path)
    ours, theirs = _both(tmp_path, GEOMETRY + '<emitter type="constant"/>')
    a = ours.arrays
    rng = np.random.default_rng(7)
    n = 1500
    o = rng.normal(size=(n, 3))
    o = 6 * o / np.linalg.norm(o, axis=1, keepdims=True)
    d = rng.uniform(-2, 2, (n, 3)) - o
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    t, prim, b = _brute_force(a, o, d)
    owner = {}
    for r in ours.shapes:
        for k in range(r.first_prim, r.first_prim + r.n_prims):
            owner[k] = r.name
    agree = checked = 0
    for i in range(n):
        si = theirs.ray_intersect(mi.Ray3f(mi.Point3f(*o[i]), mi.Vector3f(*d[i])))
        mine = owner.get(int(prim[i])) if prim[i] >= 0 else None
        theirs_id = si.shape.id() if si.is_valid() else None
        if mine != theirs_id:
            continue
        agree += 1
        if mine is None:
            continue
        checked += 1
        assert t[i] == pytest.approx(si.t, rel=2e-5, abs=2e-6), mine
        p = prim[i]
        sh_n = np.array(si.sh_frame.n)
        if p < a.n_tri:
            ng = a.tri_ng[p]
            w = np.array([1 - b[i, 0] - b[i, 1], b[i, 0], b[i, 1]])
            ns = w @ a.tri_n[p]
            ns /= np.linalg.norm(ns)
            uv = w @ a.tri_uv[p]
            # Mitsuba's mesh geometric normal follows the winding and flips under a mirroring
            # transform while its shading normal does not; raylab keeps both on the shading side.
            ref_ng = sh_n if mine == "mirror_rect" else np.array(si.n)
            np.testing.assert_allclose(ng, ref_ng, atol=2e-5, err_msg=mine)
            np.testing.assert_allclose(ns, sh_n, atol=2e-4, err_msg=mine)
            # (the disk's fan uv is approximate; meshes without uvs store 0, where Mitsuba reports (b1, b2))
            if mine not in ("disk", "smooth", "ply"):
                np.testing.assert_allclose(uv, np.array(si.uv), atol=2e-5, err_msg=mine)
        else:
            k = p - a.n_tri
            hit = o[i] + t[i] * d[i]
            ng = (hit - a.sph_c[k]) / a.sph_r[k] * (-1 if a.sph_flip[k] else 1)
            np.testing.assert_allclose(ng, np.array(si.n), atol=2e-5, err_msg=mine)
            np.testing.assert_allclose(ng, sh_n, atol=2e-5, err_msg=mine)
    assert agree >= 0.995 * n           # the disk fan's rim and float32 edge cases may differ
    assert checked > 0.3 * n


def test_shared_scenes_geometry_matches(shared_dir):
    rng = np.random.default_rng(11)
    for xml in ("cbox.xml", "caustic.xml", "veach_mis.xml"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SceneWarning)
            ours = load_mitsuba(shared_dir / "scenes" / xml)
        theirs = mi.load_file(str(shared_dir / "scenes" / xml))
        cam = ours.camera
        # camera rays: Mitsuba's sensor and raylab's camera give the same rays
        sensor = theirs.sensors()[0]
        fx = rng.uniform(0, cam.width, 300)
        fy = rng.uniform(0, cam.height, 300)
        o = np.zeros((300, 3))
        d = np.zeros((300, 3))
        for i in range(300):
            ray, _ = sensor.sample_ray(0.0, 0.5, mi.Point2f(fx[i] / cam.width, fy[i] / cam.height), mi.Point2f(0.5, 0.5))
            ro, rd = generate_ray.py_func(cam, fx[i], fy[i])
            np.testing.assert_allclose(ro, np.array(ray.o), atol=2e-5)
            np.testing.assert_allclose(rd, np.array(ray.d), atol=2e-6)
            o[i], d[i] = ro, rd
        t, prim, _ = _brute_force(ours.arrays, o, d)
        agree = 0
        for i in range(300):
            si = theirs.ray_intersect(mi.Ray3f(mi.Point3f(*o[i]), mi.Vector3f(*d[i])))
            if si.is_valid() != (prim[i] >= 0):
                continue
            if prim[i] >= 0 and abs(si.t - t[i]) > 1e-4 * max(1.0, t[i]):
                continue
            agree += 1
        assert agree >= 297, xml


@pytest.mark.parametrize("axis, w, h", [("x", 40, 20), ("y", 40, 20), ("diagonal", 30, 50), ("smaller", 20, 40),
                                        ("larger", 20, 40), ("smaller", 40, 20)])
def test_camera_fov_axes_and_clip(tmp_path, axis, w, h):
    body = f"""<sensor type="perspective"><float name="fov" value="52"/><string name="fov_axis" value="{axis}"/>
      <float name="near_clip" value="0.3"/>
      <transform name="to_world"><lookat origin="1, 2, 5" target="0, 0.5, 0" up="0.2, 1, 0"/></transform>
      <film type="hdrfilm"><integer name="width" value="{w}"/><integer name="height" value="{h}"/>
      <rfilter type="box"/></film></sensor><shape type="sphere"/>"""
    ours, theirs = _both(tmp_path, body)
    sensor = theirs.sensors()[0]
    for u, v in ((0.0, 0.0), (1.0, 1.0), (0.25, 0.8), (0.5, 0.5), (0.9, 0.1)):
        ray, _ = sensor.sample_ray(0.0, 0.5, mi.Point2f(u, v), mi.Point2f(0.5, 0.5))
        ro, rd = generate_ray.py_func(ours.camera, u * w, v * h)
        np.testing.assert_allclose(rd, np.array(ray.d), atol=3e-6)
        np.testing.assert_allclose(ro, np.array(ray.o), atol=3e-6)


def test_lights_match(tmp_path):
    ours, theirs = _both(tmp_path, """
      <emitter type="point" id="pt"><point name="position" value="1, 2, 3"/><rgb name="intensity" value="4, 5, 6"/></emitter>
      <emitter type="spot" id="sp"><transform name="to_world"><lookat origin="0, 4, 0" target="0.5, 0, 0.2"/></transform>
        <float name="cutoff_angle" value="35"/><float name="beam_width" value="12"/><rgb name="intensity" value="3"/></emitter>
      <emitter type="directional" id="dl"><transform name="to_world"><lookat origin="0,0,0" target="1,-2,0.5" up="0,1,0"/>
        </transform><rgb name="irradiance" value="2, 1, 0.5"/></emitter>
      <shape type="rectangle"/>""")
    a = ours.arrays
    rows = {int(t): e for e, t in enumerate(a.em_type)}
    rng = np.random.default_rng(5)
    em = {e.id(): e for e in theirs.emitters()}
    for _ in range(40):
        x = rng.uniform(-2, 2, 3)
        it = mi.Interaction3f()
        it.p = mi.Point3f(*x)
        it.time = 0.0
        # point: I / d²
        ds, spec = em["pt"].sample_direction(it, mi.Point2f(0.5, 0.5))
        r = a.em_param[rows[A.EM_POINT]]
        dist2 = np.sum((r[3:6] - x) ** 2)
        np.testing.assert_allclose(r[0:3] / dist2, np.array(spec), rtol=1e-4)
        # spot: I · falloff(θ) / d², falloff linear in angle between beam width and cutoff
        ds, spec = em["sp"].sample_direction(it, mi.Point2f(0.5, 0.5))
        r = a.em_param[rows[A.EM_SPOT]]
        v = x - r[3:6]
        dist = np.linalg.norm(v)
        th = math.acos(np.clip(v @ r[6:9] / dist, -1, 1))
        fall = 1.0 if th <= r[10] else max(0.0, (r[9] - th) / (r[9] - r[10]))
        np.testing.assert_allclose(r[0:3] * fall / dist ** 2, np.array(spec), rtol=2e-4, atol=1e-6)
        # directional: arrives from -direction with the given irradiance
        ds, spec = em["dl"].sample_direction(it, mi.Point2f(0.5, 0.5))
        r = a.em_param[rows[A.EM_DIRECTIONAL]]
        np.testing.assert_allclose(-r[6:9], np.array(ds.d), atol=1e-6)
        np.testing.assert_allclose(r[0:3], np.array(spec), rtol=1e-6)


def test_bsdf_parameters_match(tmp_path):
    ours, theirs = _both(tmp_path, """
      <shape type="sphere" id="d"><bsdf type="dielectric"><string name="int_ior" value="diamond"/>
        <float name="ext_ior" value="1.33"/></bsdf></shape>
      <shape type="sphere" id="t"><point name="center" value="3,0,0"/><bsdf type="thindielectric"/></shape>
      <shape type="sphere" id="p"><point name="center" value="6,0,0"/><bsdf type="plastic">
        <rgb name="diffuse_reflectance" value="0.2, 0.4, 0.6"/></bsdf></shape>
      <shape type="sphere" id="r"><point name="center" value="9,0,0"/><bsdf type="roughconductor">
        <string name="distribution" value="ggx"/><float name="alpha_u" value="0.05"/><float name="alpha_v" value="0.2"/>
        <rgb name="specular_reflectance" value="0.9, 0.8, 0.7"/></bsdf></shape>
      <shape type="sphere" id="c"><point name="center" value="12,0,0"/><bsdf type="conductor"/></shape>""")
    p = mi.traverse(theirs)
    a = ours.arrays
    m = {sid: a.mat_param[a.prim_mat[i]] for i, sid in enumerate("dtprc")}
    assert m["d"][0] == pytest.approx(p["d.bsdf.eta"], rel=1e-6)
    assert m["t"][0] == pytest.approx(p["t.bsdf.eta"], rel=1e-6)
    assert m["p"][3] == pytest.approx(p["p.bsdf.eta"], rel=1e-6)
    np.testing.assert_allclose(m["p"][0:3], np.array(p["p.bsdf.diffuse_reflectance.value"]), rtol=1e-6)
    np.testing.assert_allclose(m["r"][3:5], [p["r.bsdf.alpha_u.value"], p["r.bsdf.alpha_v.value"]], rtol=1e-6)
    np.testing.assert_allclose(m["r"][0:3], np.array(p["r.bsdf.specular_reflectance.value"]), rtol=1e-6)
    np.testing.assert_allclose(m["c"][0:3], np.broadcast_to(p["c.bsdf.specular_reflectance.value"], 3))


def test_non_unit_rotation_axis_scales_like_mitsuba(tmp_path):
    body = """<shape type="cube" id="cube"><transform name="to_world"><scale x="0.3" y="0.5" z="0.2"/>
      <rotate x="1" y="1" z="0" angle="30"/><translate x="0.6"/></transform></shape>"""
    p = tmp_path / "rot.xml"
    p.write_text(f'<scene version="3.0.0">{body}<emitter type="constant"/></scene>')
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        ours = load_mitsuba(p)
    assert any("not a unit vector" in str(w.message) for w in rec)
    theirs = mi.load_file(str(p))
    prm = mi.traverse(theirs.shapes()[0])
    v = np.array(prm["vertex_positions"]).reshape(-1, 3)[np.array(prm["faces"]).reshape(-1, 3)]
    a = ours.arrays
    mine = np.stack([a.tri_p0, a.tri_p0 + a.tri_e1, a.tri_p0 + a.tri_e2], axis=1)
    np.testing.assert_allclose(mine, v, atol=1e-6)
