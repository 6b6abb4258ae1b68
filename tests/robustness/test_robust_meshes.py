"""Malformed, truncated and extreme mesh files (OBJ, PLY ASCII and binary, STL), through the XML
loader and the CLI: each names the mesh file (and the line for text formats), the shape element
of the scene and what was expected; no traceback, no output written."""
import struct

import numpy as np
import pytest

from robust_helpers import LIGHT, assert_api_fails, assert_cli_fails, scene_xml
from raylab.scene import SceneError
from raylab.scene.mesh import load_mesh

TRI_OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"

OBJ_CASES = {
    "two-coordinates": ("v 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", r":1: .*vertex needs 3 coordinates"),
    "word-coordinate": ("v a b c\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", r":1: .*OBJ"),
    "index-too-large": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99\n", r":4: .*invalid vertex 99 \(have 3\)"),
    "index-zero": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", r":4: .*invalid vertex 0"),
    "relative-too-far": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -9 1 2\n", r":4: .*invalid vertex -9"),
    "two-corners": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", r":4: .*at least 3 corners"),
    "bad-corner": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/2/3/4 2 3\n", r":4: .*bad face corner"),
    "normal-out-of-range": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1//5 2//5 3//5\n", r":4: .*invalid normal 5"),
    "uv-out-of-range": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/7 2/7 3/7\n", r":4: .*invalid texture coordinate 7"),
    "no-faces": ("v 0 0 0\nv 1 0 0\nv 0 1 0\n", r"the file has no faces"),
    "empty": ("", r"the file has no faces"),
    "nan-vertex": ("v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", r"NaN or infinite.*expected finite"),
    "inf-vertex": ("v 1e400 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", r"NaN or infinite.*expected finite"),
    "huge-vertex": ("v 1e300 0 0\nv 0 1e300 0\nv 0 0 1e300\nf 1 2 3\n", r"expected <= 1e\+100"),
    "truncated-face": (TRI_OBJ[:-4], r":4: .*"),
    "truncated-vertex": ("v 0 0 0\nv 1 0 0\nv 0 1", r":3: .*vertex needs 3"),
    "garbage": ("\x00\x01\x02garbage\xff\nf x y z\n", r"OBJ"),
}


def _ply_ascii(header_vertex="element vertex 3", faces="3 0 1 2", nface=1, verts="0 0 0\n1 0 0\n0 1 0\n",
               face_prop="property list uchar int vertex_indices"):
    return (f"ply\nformat ascii 1.0\n{header_vertex}\nproperty float x\nproperty float y\nproperty float z\n"
            f"element face {nface}\n{face_prop}\nend_header\n{verts}{faces}\n")


def _ply_binary(nvert=3, nface=1, data_verts=3, data_faces=1, idx=(0, 1, 2)):
    head = (f"ply\nformat binary_little_endian 1.0\nelement vertex {nvert}\nproperty float x\nproperty float y\n"
            f"property float z\nelement face {nface}\nproperty list uchar int vertex_indices\nend_header\n").encode()
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]] * max(1, data_verts), "<f4")[:data_verts].tobytes()
    f = b"".join(struct.pack("<B3i", 3, *idx) for _ in range(data_faces))
    return head + v + f


PLY_CASES = {
    "count-word": (_ply_ascii("element vertex abc"), r":3: PLY: element 'vertex' count 'abc' is not a non-negative"),
    "count-negative": (_ply_ascii("element vertex -5"), r":3: PLY: element 'vertex' count '-5' is not a non-negative"),
    "count-float": (_ply_ascii("element vertex 2.5"), r":3: .*not a non-negative integer"),
    "element-no-count": (_ply_ascii("element vertex"), r":3: PLY: bad element line"),
    "no-magic": ("plx\n" + _ply_ascii()[4:], r":1: PLY: missing 'ply' magic"),
    "no-end-header": (_ply_ascii().replace("end_header", "end_headr"), r"PLY: no 'end_header'"),
    "bad-format": (_ply_ascii().replace("format ascii 1.0", "format utf8 1.0"), r":2: PLY: unknown format"),
    "bad-property-type": (_ply_ascii().replace("property float x", "property quad x"), r":4: PLY: bad property"),
    "property-first": ("ply\nformat ascii 1.0\nproperty float x\nend_header\n", r":3: PLY: property before"),
    "too-few-vertices": (_ply_ascii(verts="0 0 0\n1 0 0\n"), r"PLY: file ends inside element"),
    "word-value": (_ply_ascii(verts="0 0 0\n1 a 0\n0 1 0\n"), r"PLY: bad value in element 'vertex'"),
    "index-out-of-range": (_ply_ascii(faces="3 0 1 9"), r"PLY: face index out of range \(have 3 vertices\)"),
    "face-two-vertices": (_ply_ascii(faces="2 0 1"), r"PLY: .*face.* 2 vertices"),
    "list-negative": (_ply_ascii(faces="-3 0 1 2"), r"PLY: bad value in element 'face'.*negative"),
    "list-too-long": (_ply_ascii(faces="9 0 1 2"), r"PLY: file ends inside element 'face'"),
    "no-face-element": ("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                        "property float z\nend_header\n0 0 0\n", r"PLY: no 'face' element"),
    "no-x": (_ply_ascii().replace("property float x\n", "property float w\n"), r"PLY: vertex element has no 'x'"),
    "no-indices": (_ply_ascii(face_prop="property list uchar int corners"), r"PLY: face element has neither"),
    "nan-vertex": (_ply_ascii(verts="nan 0 0\n1 0 0\n0 1 0\n"), r"NaN or infinite.*expected finite"),
    "binary-truncated-vertices": (_ply_binary(data_verts=2, data_faces=0), r"PLY: file ends inside element 'vertex'"),
    "binary-truncated-faces": (_ply_binary(data_faces=0), r"PLY: file ends inside element 'face'"),
    "binary-size-bomb": (_ply_binary(nvert=10 ** 12), r"PLY: file ends inside element 'vertex' \(the header declares"),
    "binary-face-bomb": (_ply_binary(nface=10 ** 12), r"PLY: file ends inside element 'face' \(the header declares"),
    "binary-index-out-of-range": (_ply_binary(idx=(0, 1, 77)), r"PLY: face index out of range"),
}


def _stl_binary(n=1, data_tris=1):
    tri = struct.pack("<12fH", 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0)
    return b"\0" * 80 + struct.pack("<I", n) + tri * data_tris


STL_CASES = {
    "garbage": (b"\x00garbage\xff" * 10, r"not a valid STL file"),
    "empty": (b"", r"not a valid STL file"),
    "truncated-binary": (_stl_binary(n=2, data_tris=1)[:-7], r"not a valid STL file"),
    "count-bomb": (_stl_binary(n=10 ** 9, data_tris=1), r"not a valid STL file"),
    "zero-triangles": (_stl_binary(n=0, data_tris=0), r"STL: the file has no triangles"),
    "ascii-without-facets": (b"solid x\nendsolid x\n", r"not a valid STL file"),
    "text": (b"hello world, not a mesh\n" * 10, r"not a valid STL file"),
}


def _mesh_scene(tmp_path, name, data):
    p = tmp_path / name
    if isinstance(data, bytes):
        p.write_bytes(data)
    else:
        p.write_text(data)
    kind = "ply" if name.endswith(".ply") else "obj"
    s = tmp_path / "bad.xml"
    s.write_text(scene_xml(f'<shape type="{kind}"><string name="filename" value="{name}"/></shape>' + LIGHT))
    return s


@pytest.mark.parametrize("fmt, case", [("obj", c) for c in OBJ_CASES] + [("ply", c) for c in PLY_CASES]
                         + [("stl", c) for c in STL_CASES])
def test_bad_mesh_file(fmt, case, tmp_path, outdir):
    data, expect = {"obj": OBJ_CASES, "ply": PLY_CASES, "stl": STL_CASES}[fmt][case]
    name = f"mesh.{fmt}"
    scene = _mesh_scene(tmp_path, name, data)
    line = assert_cli_fails(["render", scene, "-o", outdir / "new.png"], outdir,
                            names=["bad.xml:", "<shape type="], expect=expect)
    assert name in line


@pytest.mark.parametrize("name, expect", [("gone.obj", "mesh file not found"), ("gone.ply", "mesh file not found"),
                                          ("gone.stl", "mesh file not found"), ("mesh.xyz", "unknown mesh format")])
def test_missing_or_unknown_mesh_files_from_the_api(name, expect, tmp_path):
    if name == "mesh.xyz":
        (tmp_path / name).write_text(TRI_OBJ)
    assert_api_fails(lambda: load_mesh(tmp_path / name), SceneError, names=[name], expect=expect)


@pytest.mark.parametrize("fmt", ["obj", "ply", "stl"])
def test_a_directory_is_not_a_mesh(fmt, tmp_path):
    d = tmp_path / f"dir.{fmt}"
    d.mkdir()
    assert_api_fails(lambda: load_mesh(d), SceneError, names=[d.name], expect="expected a mesh file, got a directory")
