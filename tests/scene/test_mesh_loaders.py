"""Mesh loaders (raylab.scene.mesh): OBJ and PLY with Mitsuba's semantics, STL/glTF via trimesh."""
import warnings

import numpy as np
import pytest
import trimesh

from raylab.scene import Scene, SceneError, SceneWarning, load_mesh
from raylab.scene.mesh import angle_weighted_normals, parse_obj

QUAD_OBJ = """# a unit quad and a triangle sharing an edge
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 2 0.5 0
vt 0 0.25
vt 1 0.25
vt 1 0.75
vt 0 0.75
vn 0 0 2
o first
f 1/1/1 2/2/1 3/3/1 4/4/1
g second
f 2//1 5//1 3//1
"""


def test_obj_polygons_fans_uv_flip_and_vertex_dedup():
    m = parse_obj(QUAD_OBJ)
    # the quad becomes (0,1,2), (0,2,3); corner (2, no vt, vn 1) differs from (2, vt 2, vn 1)
    assert m.faces.tolist() == [[0, 1, 2], [0, 2, 3], [4, 5, 6]]
    assert len(m.vertices) == 7
    np.testing.assert_array_equal(m.vertices[4], [1, 0, 0])
    np.testing.assert_array_equal(m.vertices[5], [2, 0.5, 0])
    # Mitsuba flips v by default; corners without vt get uv (0, 0)
    np.testing.assert_allclose(m.uvs[:4], [[0, 0.75], [1, 0.75], [1, 0.25], [0, 0.25]])
    np.testing.assert_allclose(m.uvs[4:], 0)
    np.testing.assert_allclose(m.normals, np.tile([0, 0, 2.0], (7, 1)))     # renormalised by the builder
    m2 = parse_obj(QUAD_OBJ, flip_tex_coords=False)
    np.testing.assert_allclose(m2.uvs[0], [0, 0.25])


def test_obj_negative_indices_and_errors(tmp_path):
    m = parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n")
    assert m.faces.tolist() == [[0, 1, 2]] and m.normals is None and m.uvs is None
    with pytest.raises(SceneError, match=r"x.obj:3: .*invalid vertex 4"):
        parse_obj("v 0 0 0\nv 1 0 0\nf 1 2 4\n", "x.obj")
    with pytest.raises(SceneError, match=r":2: .*could not convert|:2: OBJ"):
        parse_obj("v 0 0 0\nv 1 zero 0\n", "y.obj")
    with pytest.raises(SceneError, match="no faces"):
        parse_obj("v 0 0 0\n")
    with pytest.raises(SceneError, match="not found"):
        load_mesh(tmp_path / "missing.obj")
    with pytest.raises(SceneError, match="unknown mesh format"):
        load_mesh(tmp_path / "thing.fbx")


def _ply_bytes(fmt, verts, normals, uvs, faces, index_name="vertex_indices"):
    endian = {"binary_little_endian": "<", "binary_big_endian": ">"}.get(fmt)
    head = ["ply", f"format {fmt} 1.0", "comment made by the test", f"element vertex {len(verts)}",
            "property float x", "property float y", "property float z",
            "property float nx", "property float ny", "property float nz", "property float u", "property float v",
            f"element face {len(faces)}", f"property list uchar int {index_name}", "end_header"]
    out = ("\n".join(head) + "\n").encode()
    if endian is None:
        lines = [" ".join(str(x) for x in (*verts[i], *normals[i], *uvs[i])) for i in range(len(verts))]
        lines += [" ".join(str(x) for x in (len(f), *f)) for f in faces]
        return out + ("\n".join(lines) + "\n").encode()
    vd = np.dtype([(k, endian + "f4") for k in ("x", "y", "z", "nx", "ny", "nz", "u", "v")])
    rec = np.zeros(len(verts), vd)
    for j, k in enumerate(("x", "y", "z")):
        rec[k] = verts[:, j]
        rec["n" + k] = normals[:, j]
    rec["u"], rec["v"] = uvs[:, 0], uvs[:, 1]
    out += rec.tobytes()
    for f in faces:
        out += np.array([len(f)], np.uint8).tobytes() + np.array(f, dtype=endian + "i4").tobytes()
    return out


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian", "binary_big_endian"])
@pytest.mark.parametrize("mixed", [False, True])
def test_ply_formats_agree(tmp_path, fmt, mixed):
    rng = np.random.default_rng(1)
    verts = rng.random((6, 3)).astype(np.float32).astype(float)
    normals = np.tile([0.0, 0.0, 1.0], (6, 1))
    uvs = rng.random((6, 2)).astype(np.float32).astype(float)
    faces = [[0, 1, 2], [2, 3, 4, 5]] if mixed else [[0, 1, 2], [3, 4, 5]]
    p = tmp_path / f"m_{fmt}.ply"
    p.write_bytes(_ply_bytes(fmt, verts, normals, uvs, faces, "vertex_index" if mixed else "vertex_indices"))
    m = load_mesh(p)
    np.testing.assert_allclose(m.vertices, verts, rtol=1e-6)
    np.testing.assert_allclose(m.normals, normals)
    np.testing.assert_allclose(m.uvs, uvs, rtol=1e-6)
    expect = [[0, 1, 2], [2, 3, 4], [2, 4, 5]] if mixed else faces
    assert m.faces.tolist() == expect


def test_ply_errors(tmp_path):
    p = tmp_path / "trunc.ply"
    data = _ply_bytes("binary_little_endian", np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 2)), [[0, 1, 2]])
    p.write_bytes(data[:-6])
    with pytest.raises(SceneError, match="trunc.ply: PLY: file ends inside element 'face'"):
        load_mesh(p)
    p.write_bytes(b"not a ply\n")
    with pytest.raises(SceneError, match="magic"):
        load_mesh(p)
    q = tmp_path / "idx.ply"
    q.write_bytes(_ply_bytes("ascii", np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 2)), [[0, 1, 7]]))
    with pytest.raises(SceneError, match="out of range"):
        load_mesh(q)


def test_stl_and_gltf_through_trimesh(tmp_path):
    ico = trimesh.creation.icosphere(subdivisions=1)
    _ = ico.vertex_normals
    (tmp_path / "ico.stl").write_bytes(ico.export(file_type="stl"))
    (tmp_path / "ico.glb").write_bytes(ico.export(file_type="glb", include_normals=True))
    stl = load_mesh(tmp_path / "ico.stl")
    assert stl.face_normals and stl.normals is None and stl.faces.shape == (80, 3)
    glb = load_mesh(tmp_path / "ico.glb")
    assert not glb.face_normals and glb.faces.shape == (80, 3)
    np.testing.assert_allclose(np.linalg.norm(glb.normals, axis=1), 1, atol=1e-6)
    radial = glb.vertices / np.linalg.norm(glb.vertices, axis=1, keepdims=True)
    assert np.min(np.einsum("ij,ij->i", glb.normals, radial)) > 0.99
    # both describe the same surface: equal total area
    def area(m):
        p = m.vertices[m.faces]
        return 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum()
    assert area(stl) == pytest.approx(area(glb), rel=1e-6)
    # STL renders flat: the builder copies the face normal to the corners
    s = Scene()
    s.add_mesh_data(stl)
    s.set_environment(1)
    s.look_at((0, 0, 5), (0, 0, 0))
    a = s.freeze().arrays
    np.testing.assert_allclose(a.tri_n, np.repeat(a.tri_ng[:, None], 3, axis=1), atol=1e-7)


def test_angle_weighted_normals_cube_and_fallback():
    v = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    cube = trimesh.creation.box(extents=(2, 2, 2))
    # map trimesh's box to our vertex order by position
    idx = [int(np.argmin(np.linalg.norm(v - p, axis=1))) for p in cube.vertices]
    faces = np.array(idx)[cube.faces]
    n = angle_weighted_normals(v, faces)
    # each corner sees three faces with equal angles: the diagonal direction
    np.testing.assert_allclose(n, v / np.sqrt(3), atol=1e-12)
    # a vertex touching only a degenerate face gets NaN (the builder then uses the face normal)
    n2 = angle_weighted_normals(np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]]), np.array([[0, 1, 2]]))
    assert np.all(np.isnan(n2))


def test_obj_without_normals_is_smoothed_unless_face_normals(tmp_path):
    ico = trimesh.creation.icosphere(subdivisions=2)
    p = tmp_path / "ico.obj"
    lines = [f"v {x} {y} {z}" for x, y, z in ico.vertices] + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in ico.faces]
    p.write_text("\n".join(lines) + "\n")
    for face_normals in (False, True):
        s = Scene()
        s.add_mesh_file(p, face_normals=face_normals)
        s.set_environment(1)
        s.look_at((0, 0, 5), (0, 0, 0))
        a = s.freeze().arrays
        flat = np.allclose(a.tri_n, np.repeat(a.tri_ng[:, None], 3, axis=1))
        assert flat == face_normals


def test_degenerate_faces_in_a_file_are_counted(tmp_path):
    p = tmp_path / "deg.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 2 4\nf 2 2 3\n")
    s = Scene()
    s.add_mesh_file(p)
    s.set_environment(1)
    s.look_at((0, 0, 5), (0, 0, 0))
    with pytest.warns(SceneWarning, match=r"'deg.obj': dropped 2 degenerate \(zero-area\) triangles of 3"):
        f = s.freeze()
    assert f.arrays.n_tri == 1


def test_nan_vertex_in_a_file(tmp_path):
    p = tmp_path / "nan.obj"
    p.write_text("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n")
    s = Scene()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(SceneError, match=r"'nan.obj': 1 of 3 vertices are NaN"):
            s.add_mesh_file(p)


@pytest.mark.parametrize("fmt", ["{v}", "{v}/{t}", "{v}//{n}", "{v}/{t}/{n}"])
def test_obj_vectorised_and_line_parsers_agree(fmt):
    from raylab.scene.mesh import _obj_fast, _obj_general
    rng = np.random.default_rng(2)
    nv, nt, nn, nf = 30, 12, 9, 60
    lines = [f"v {x} {y} {z}" for x, y, z in rng.random((nv, 3))]
    lines += [f"vt {u} {v}" for u, v in rng.random((nt, 2))]
    lines += [f"vn {x} {y} {z}" for x, y, z in rng.normal(size=(nn, 3))]
    lines.insert(5, "o part")
    for _ in range(nf):
        corner = []
        for _ in range(3):
            v = int(rng.integers(1, nv + 1))
            corner.append(fmt.format(v=v, t=rng.integers(1, nt + 1), n=rng.integers(1, nn + 1)))
        lines.append("f " + " ".join(corner))
    text = "\n".join(lines) + "\n"
    fast = _obj_fast(text, "r.obj", True)
    slow = _obj_general(text, "r.obj", True)
    assert fast is not None
    for a, b in zip(fast[:4], slow[:4]):
        if a is None:
            assert b is None
        else:
            np.testing.assert_array_equal(a, b)


def test_obj_relative_indices_count_from_the_lines_read_so_far():
    # two objects, each indexing its own vertices with -3 -2 -1 (the second must not see the first)
    m = parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 5 0 0\nv 6 0 0\nv 5 1 0\nf -3 -2 -1\n")
    np.testing.assert_array_equal(m.vertices[m.faces[1]], [[5, 0, 0], [6, 0, 0], [5, 1, 0]])


def test_gltf_uvs_are_kept(tmp_path):
    box = trimesh.creation.box()
    uv = np.random.default_rng(0).random((len(box.vertices), 2))
    box.visual = trimesh.visual.TextureVisuals(uv=uv)
    (tmp_path / "uv.glb").write_bytes(box.export(file_type="glb"))
    m = load_mesh(tmp_path / "uv.glb")
    idx = [int(np.argmin(np.linalg.norm(box.vertices - v, axis=1))) for v in m.vertices]
    np.testing.assert_allclose(m.uvs, uv[idx], atol=1e-6)
