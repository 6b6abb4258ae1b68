"""Triangle meshes from files: OBJ and PLY with Mitsuba's semantics, STL and glTF/GLB through trimesh.

Every loader returns a :class:`MeshData` in the file's own (object) space; the scene builder
(:meth:`raylab.scene.Scene.add_mesh`) applies ``to_world``, transforms normals by the inverse
transpose and, when a mesh has no normals and ``face_normals`` is off, computes Mitsuba's vertex
normals *after* the transform (:func:`angle_weighted_normals`), as Mitsuba does.

OBJ (``load_obj``) uses a small dedicated parser rather than trimesh because Mitsuba's semantics
(refs/README.md items 5 and 13) depend on details trimesh's processing changes:

* a mesh vertex is a distinct ``(v, vt, vn)`` index triple of a face corner, numbered in order
  of first use; positions shared by corners with different ``vt`` or ``vn`` are separate vertices
  (so smoothing does not cross uv seams), exactly like Mitsuba's ``obj`` plugin;
* polygons are triangulated as fans ``(0, i, i+1)``; ``o``/``g``/``s``/``usemtl``/``mtllib`` lines
  are ignored, the whole file is one mesh;
* ``vn`` normals are used as given (renormalised); texture ``v`` is flipped (``1 − v``) unless
  ``flip_tex_coords=False`` (Mitsuba's default is to flip);
* negative (relative) indices are accepted (Mitsuba does not; they are standard OBJ).

PLY (``load_ply``) is parsed here too (ASCII and binary, either endianness): ``x y z``, optional
``nx ny nz`` and ``u v`` (or ``s t``, ``texture_u``/``texture_v``), faces from ``vertex_indices``
or ``vertex_index``, polygons as fans; uvs are not flipped unless ``flip_tex_coords=True``
(Mitsuba's PLY default is False).

STL has no shared vertices or normals worth keeping: loaded through trimesh without processing
and rendered with face normals. glTF/GLB go through trimesh (``process=False``); node transforms
are applied, vertex normals and uvs are kept when the file stores them.

Degenerate triangles (zero area) and non-finite data are not dropped here but reported by the
builder, which names the shape.
"""
import os
from typing import NamedTuple, Optional

import numpy as np

from raylab.scene.errors import SceneError

__all__ = ["MeshData", "load_mesh", "load_obj", "load_ply", "parse_obj", "angle_weighted_normals",
           "MESH_EXTENSIONS"]

MESH_EXTENSIONS = (".obj", ".ply", ".stl", ".gltf", ".glb")


class MeshData(NamedTuple):
    """An indexed triangle mesh in object space.

    ``vertices`` (V, 3) float64; ``faces`` (F, 3) int64 indices into vertices; ``normals`` (V, 3)
    unit vertex normals or ``None``; ``uvs`` (V, 2) or ``None``; ``name`` the file's base name;
    ``source`` the path it was read from; ``face_normals`` True when the format carries no
    usable vertex normals and the mesh should be flat-shaded (STL).
    """
    vertices: np.ndarray
    faces: np.ndarray
    normals: Optional[np.ndarray]
    uvs: Optional[np.ndarray]
    name: str
    source: str
    face_normals: bool = False


def _fail(path, msg, line=None):
    raise SceneError(msg, file=path, line=line)


# ---------------------------------------------------------------------------------------------
# OBJ
# ---------------------------------------------------------------------------------------------

def _obj_fast(text, path, flip_tex_coords):
    """Vectorised OBJ parse for the common case (3-number ``v``/``vn``, 2-number ``vt``, triangle
    faces with one corner format); returns ``None`` to fall back to :func:`_obj_general`."""
    lines = [ln.strip() for ln in text.splitlines()]
    vl = [ln[2:] for ln in lines if ln[:2] in ("v ", "v\t")]
    nl = [ln[3:] for ln in lines if ln[:3] in ("vn ", "vn\t")]
    tl = [ln[3:] for ln in lines if ln[:3] in ("vt ", "vt\t")]
    fl = [ln[2:] for ln in lines if ln[:2] in ("f ", "f\t")]
    if not fl:
        return None
    try:
        def floats(rows, k):
            a = np.array(" ".join(rows).split(), dtype=np.float64)
            if a.size != k * len(rows):
                raise ValueError
            return a.reshape(-1, k)
        pos = floats(vl, 3)
        nrm = floats(nl, 3) if nl else np.zeros((0, 3))
        tex = floats(tl, 2) if tl else np.zeros((0, 2))
        corners = " ".join(fl).split()
        if len(corners) != 3 * len(fl):
            return None                                  # polygons: the general parser
        k = corners[0].count("/")
        dbl = "//" in corners[0]
        if any(c.count("/") != k or ("//" in c) != dbl for c in corners):
            return None
        joined = " ".join(corners)
        if dbl:
            joined = joined.replace("//", " 0 ")
        toks = joined.replace("/", " ").split()
        if len(toks) != len(corners) * (k + 1):
            return None                                  # e.g. "1/" corners
        idx = np.array(toks, dtype=np.int64).reshape(len(corners), k + 1)
    except ValueError:
        return None
    if np.any(idx < 0):
        return None        # relative indices count from the lines read so far: the line parser
    keys = np.zeros((len(corners), 3), dtype=np.int64)
    keys[:, :idx.shape[1]] = idx
    for c, count in enumerate((len(pos), len(tex), len(nrm))):
        col = keys[:, c]
        present = c < idx.shape[1] and not (dbl and c == 1)
        if present and np.any((col < 1) | (col > count)):
            return None                                  # let the general parser name the line
    # Mitsuba numbers vertices by first use of each distinct (v, vt, vn) triple
    m1, m2 = len(tex) + 1, len(nrm) + 1
    flat = (keys[:, 0] * m1 + keys[:, 1]) * m2 + keys[:, 2]
    uniq, first, inv = np.unique(flat, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    vid = rank[inv.reshape(-1)]
    ukeys = keys[first[order]]
    vertices = pos[ukeys[:, 0] - 1]
    uvs = None
    if len(tex):
        uvs = np.zeros((len(ukeys), 2))
        has = ukeys[:, 1] > 0
        uvs[has] = tex[ukeys[has, 1] - 1]
        if flip_tex_coords:
            uvs[has, 1] = 1.0 - uvs[has, 1]
    normals = None
    if len(nrm):
        normals = np.full((len(ukeys), 3), np.nan)
        has = ukeys[:, 2] > 0
        normals[has] = nrm[ukeys[has, 2] - 1]
    return MeshData(vertices, vid.reshape(-1, 3), normals, uvs, os.path.basename(str(path)), str(path))


def parse_obj(text, path="<string>", flip_tex_coords=True):
    """Parse OBJ source text with Mitsuba's vertex semantics (see the module docstring).

    A vectorised path handles the common layout (triangles, one corner format); anything else
    (polygons, mixed corner formats, extra vertex components, errors) goes through a line-by-line
    parser that reports the offending line.
    """
    fast = _obj_fast(text, path, flip_tex_coords)
    if fast is not None:
        return fast
    return _obj_general(text, path, flip_tex_coords)


def _obj_general(text, path, flip_tex_coords):
    pos, tex, nrm = [], [], []
    key_to_id = {}
    keys = []
    tris = []
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line[0] == "#":
            continue
        parts = line.split()
        tag = parts[0]
        try:
            if tag == "v":
                if len(parts) < 4:
                    raise ValueError("a vertex needs 3 coordinates")
                pos.append((float(parts[1]), float(parts[2]), float(parts[3])))
            elif tag == "vn":
                if len(parts) < 4:
                    raise ValueError("a normal needs 3 components")
                nrm.append((float(parts[1]), float(parts[2]), float(parts[3])))
            elif tag == "vt":
                if len(parts) < 2:
                    raise ValueError("a texture coordinate needs at least u")
                u = float(parts[1])
                v = float(parts[2]) if len(parts) > 2 else 0.0
                tex.append((u, 1.0 - v if flip_tex_coords else v))
            elif tag == "f":
                corners = []
                for tok in parts[1:]:
                    fields = tok.split("/")
                    if len(fields) > 3 or fields[0] == "":
                        raise ValueError(f"bad face corner {tok!r}")
                    fields += [""] * (3 - len(fields))
                    idx = []
                    for k, count in enumerate((len(pos), len(tex), len(nrm))):
                        fld = fields[k]
                        if fld == "":
                            idx.append(0)
                            continue
                        i = int(fld)
                        if i < 0:
                            i = count + 1 + i          # relative index (standard OBJ)
                        if not 1 <= i <= count:
                            what = ("vertex", "texture coordinate", "normal")[k]
                            raise ValueError(f"reference to invalid {what} {fld} (have {count})")
                        idx.append(i)
                    key = tuple(idx)
                    vid = key_to_id.get(key)
                    if vid is None:
                        vid = len(keys)
                        key_to_id[key] = vid
                        keys.append(key)
                    corners.append(vid)
                if len(corners) < 3:
                    raise ValueError("a face needs at least 3 corners")
                for i in range(1, len(corners) - 1):
                    tris.append((corners[0], corners[i], corners[i + 1]))
            # o, g, s, usemtl, mtllib, l, p, ...: not geometry raylab uses
        except ValueError as e:
            _fail(path, f"OBJ: {e} in line {raw.strip()!r}", lineno)
    if not keys:
        _fail(path, "OBJ: the file has no faces")
    k = np.array(keys, dtype=np.int64)
    vertices = np.asarray(pos, dtype=np.float64)[k[:, 0] - 1]
    uvs = None
    if tex:
        uvs = np.zeros((len(keys), 2))
        has = k[:, 1] > 0
        uvs[has] = np.asarray(tex, dtype=np.float64)[k[has, 1] - 1]
    normals = None
    if nrm:
        normals = np.full((len(keys), 3), np.nan)
        has = k[:, 2] > 0
        n = np.asarray(nrm, dtype=np.float64)[k[has, 2] - 1]
        normals[has] = n
    return MeshData(vertices, np.asarray(tris, dtype=np.int64).reshape(-1, 3), normals, uvs,
                    os.path.basename(str(path)), str(path))


def load_obj(path, flip_tex_coords=True):
    """Load a Wavefront OBJ file (Mitsuba's ``obj`` semantics); see :func:`parse_obj`."""
    path = os.fspath(path)
    text = _read_text(path)
    return parse_obj(text, path, flip_tex_coords)


def _read_text(path):
    try:
        with open(path, "r", encoding="utf-8", errors="replace") as fh:
            return fh.read()
    except FileNotFoundError:
        _fail(path, "mesh file not found")
    except IsADirectoryError:
        _fail(path, "expected a mesh file, got a directory")
    except OSError as e:
        _fail(path, f"cannot read mesh file: {e.strerror}")


# ---------------------------------------------------------------------------------------------
# PLY
# ---------------------------------------------------------------------------------------------

_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
              "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
              "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}


def _ply_header(data, path):
    if not data.startswith(b"ply"):
        _fail(path, "PLY: missing 'ply' magic at the start of the file", 1)
    end = data.find(b"end_header")
    if end < 0:
        _fail(path, "PLY: no 'end_header' line")
    nl = data.find(b"\n", end)
    body_start = len(data) if nl < 0 else nl + 1
    fmt = None
    elements = []   # (name, count, [(prop name, dtype or ('list', count dtype, item dtype))])
    for lineno, raw in enumerate(data[:end].decode("ascii", errors="replace").splitlines(), 1):
        parts = raw.split()
        if not parts or parts[0] in ("ply", "comment", "obj_info"):
            continue
        if parts[0] == "format":
            if len(parts) < 2 or parts[1] not in ("ascii", "binary_little_endian", "binary_big_endian"):
                _fail(path, f"PLY: unknown format line {raw.strip()!r}", lineno)
            fmt = parts[1]
        elif parts[0] == "element":
            if len(parts) != 3:
                _fail(path, f"PLY: bad element line {raw.strip()!r}; expected 'element NAME COUNT'", lineno)
            try:
                count = int(parts[2])
            except ValueError:
                count = -1
            if count < 0:
                _fail(path, f"PLY: element '{parts[1]}' count {parts[2]!r} is not a non-negative integer "
                            f"(line {raw.strip()!r})", lineno)
            elements.append((parts[1], count, []))
        elif parts[0] == "property":
            if not elements:
                _fail(path, "PLY: property before any element", lineno)
            try:
                if parts[1] == "list":
                    elements[-1][2].append((parts[4], ("list", _PLY_TYPES[parts[2]], _PLY_TYPES[parts[3]])))
                else:
                    elements[-1][2].append((parts[2], _PLY_TYPES[parts[1]]))
            except (KeyError, IndexError):
                _fail(path, f"PLY: bad property line {raw.strip()!r}", lineno)
        else:
            _fail(path, f"PLY: unexpected header line {raw.strip()!r}", lineno)
    if fmt is None:
        _fail(path, "PLY: missing 'format' line")
    return fmt, elements, body_start


def _ply_read_binary(data, offset, count, props, endian, path, elem):
    """Read one binary element: fixed records with numpy; list properties vectorised when uniform."""
    has_list = any(isinstance(t, tuple) for _, t in props)
    # smallest record: every scalar plus every list's count field; checked before allocating
    min_record = sum(np.dtype(t[1] if isinstance(t, tuple) else t).itemsize for _, t in props)
    if offset + min_record * count > len(data):
        _fail(path, f"PLY: file ends inside element '{elem}' (the header declares {count} records of at least "
                    f"{min_record} bytes, the file has {len(data) - offset} bytes left)")
    if not has_list:
        dt = np.dtype([(n, endian + t) for n, t in props])
        need = dt.itemsize * count
        if offset + need > len(data):
            _fail(path, f"PLY: file ends inside element '{elem}'")
        rec = np.frombuffer(data, dtype=dt, count=count, offset=offset)
        return {n: rec[n] for n, _ in props}, offset + need
    # Try the common case first: every list has the length of the first record's list.
    out = {}
    fields = []
    first_len = None
    probe = offset
    for n, t in props:
        if isinstance(t, tuple):
            ct = np.dtype(endian + t[1])
            if probe + ct.itemsize > len(data):
                _fail(path, f"PLY: file ends inside element '{elem}'")
            ln = int(np.frombuffer(data, dtype=ct, count=1, offset=probe)[0])
            if first_len is None:
                first_len = ln
            fields.append((n + "_count", endian + t[1]))
            fields.append((n, endian + t[2], (ln,)))
            probe += ct.itemsize + ln * np.dtype(t[2]).itemsize
        else:
            fields.append((n, endian + t))
            probe += np.dtype(t).itemsize
    dt = np.dtype(fields)
    if count == 0:
        return {n: np.zeros((0, 3)) if isinstance(t, tuple) else np.zeros(0) for n, t in props}, offset
    if offset + dt.itemsize * count <= len(data):
        rec = np.frombuffer(data, dtype=dt, count=count, offset=offset)
        uniform = all(np.all(rec[n + "_count"] == rec[n].shape[1]) for n, t in props if isinstance(t, tuple))
        if uniform:
            for n, t in props:
                out[n] = rec[n]
            return out, offset + dt.itemsize * count
    # General case: variable-length lists, record by record.
    lists = {n: [] for n, t in props if isinstance(t, tuple)}
    scal = {n: np.empty(count, dtype=t) for n, t in props if not isinstance(t, tuple)}
    pos = offset
    for i in range(count):
        for n, t in props:
            if isinstance(t, tuple):
                ct, it = np.dtype(endian + t[1]), np.dtype(endian + t[2])
                if pos + ct.itemsize > len(data):
                    _fail(path, f"PLY: file ends inside element '{elem}'")
                ln = int(np.frombuffer(data, dtype=ct, count=1, offset=pos)[0])
                pos += ct.itemsize
                if pos + ln * it.itemsize > len(data):
                    _fail(path, f"PLY: file ends inside element '{elem}'")
                lists[n].append(np.frombuffer(data, dtype=it, count=ln, offset=pos))
                pos += ln * it.itemsize
            else:
                dt1 = np.dtype(endian + t)
                if pos + dt1.itemsize > len(data):
                    _fail(path, f"PLY: file ends inside element '{elem}'")
                scal[n][i] = np.frombuffer(data, dtype=dt1, count=1, offset=pos)[0]
                pos += dt1.itemsize
    out.update(scal)
    out.update(lists)
    return out, pos


def _ply_read_ascii(tokens, tpos, count, props, path, elem):
    has_list = any(isinstance(t, tuple) for _, t in props)
    if not has_list:
        k = len(props)
        if tpos + k * count > len(tokens):
            _fail(path, f"PLY: file ends inside element '{elem}'")
        arr = np.array(tokens[tpos:tpos + k * count], dtype=np.float64).reshape(count, k)
        return {n: arr[:, j] for j, (n, _) in enumerate(props)}, tpos + k * count
    out = {n: [] for n, _ in props}
    for _ in range(count):
        for n, t in props:
            if tpos >= len(tokens):
                _fail(path, f"PLY: file ends inside element '{elem}'")
            if isinstance(t, tuple):
                ln = int(tokens[tpos])
                if ln < 0:
                    raise ValueError(f"list length {ln} is negative")
                if tpos + 1 + ln > len(tokens):
                    _fail(path, f"PLY: file ends inside element '{elem}'")
                out[n].append(np.array(tokens[tpos + 1:tpos + 1 + ln], dtype=np.float64))
                tpos += 1 + ln
            else:
                out[n].append(float(tokens[tpos]))
                tpos += 1
    for n, t in props:
        if not isinstance(t, tuple):
            out[n] = np.array(out[n])
    return out, tpos


def _fan(polys, path):
    """Triangulate a list/array of polygons as fans (0, i, i+1)."""
    if isinstance(polys, np.ndarray) and polys.ndim == 2:
        k = polys.shape[1]
        if k < 3:
            _fail(path, f"PLY: faces with {k} vertices")
        if k == 3:
            return polys.astype(np.int64)
        tri = [np.stack([polys[:, 0], polys[:, i], polys[:, i + 1]], axis=1) for i in range(1, k - 1)]
        return np.stack(tri, axis=1).reshape(-1, 3).astype(np.int64)
    out = []
    for p in polys:
        p = np.asarray(p, dtype=np.int64)
        if p.size < 3:
            _fail(path, f"PLY: a face with {p.size} vertices")
        for i in range(1, p.size - 1):
            out.append((p[0], p[i], p[i + 1]))
    return np.asarray(out, dtype=np.int64).reshape(-1, 3)


def load_ply(path, flip_tex_coords=False):
    """Load a Stanford PLY file (ASCII or binary); see the module docstring."""
    path = os.fspath(path)
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except FileNotFoundError:
        _fail(path, "mesh file not found")
    except IsADirectoryError:
        _fail(path, "expected a mesh file, got a directory")
    except OSError as e:
        _fail(path, f"cannot read mesh file: {e.strerror}")
    fmt, elements, body = _ply_header(data, path)
    parsed = {}
    if fmt == "ascii":
        tokens = data[body:].split()
        tpos = 0
        for name, count, props in elements:
            try:
                parsed[name], tpos = _ply_read_ascii(tokens, tpos, count, props, path, name)
            except ValueError as e:
                _fail(path, f"PLY: bad value in element '{name}': {e}")
    else:
        endian = "<" if fmt == "binary_little_endian" else ">"
        off = body
        for name, count, props in elements:
            parsed[name], off = _ply_read_binary(data, off, count, props, endian, path, name)
    if "vertex" not in parsed:
        _fail(path, "PLY: no 'vertex' element")
    v = parsed["vertex"]
    for c in "xyz":
        if c not in v:
            _fail(path, f"PLY: vertex element has no '{c}' property")
    vertices = np.stack([np.asarray(v[c], dtype=np.float64) for c in "xyz"], axis=1)
    normals = None
    if all(c in v for c in ("nx", "ny", "nz")):
        normals = np.stack([np.asarray(v[c], dtype=np.float64) for c in ("nx", "ny", "nz")], axis=1)
    uvs = None
    for un, vn in (("u", "v"), ("s", "t"), ("texture_u", "texture_v"), ("texture_s", "texture_t")):
        if un in v and vn in v:
            uvs = np.stack([np.asarray(v[un], dtype=np.float64), np.asarray(v[vn], dtype=np.float64)], axis=1)
            if flip_tex_coords:
                uvs[:, 1] = 1.0 - uvs[:, 1]
            break
    if "face" not in parsed:
        _fail(path, "PLY: no 'face' element (point clouds cannot be rendered)")
    f = parsed["face"]
    key = "vertex_indices" if "vertex_indices" in f else "vertex_index" if "vertex_index" in f else None
    if key is None:
        _fail(path, "PLY: face element has neither 'vertex_indices' nor 'vertex_index'")
    faces = _fan(f[key], path)
    if faces.size and (faces.min() < 0 or faces.max() >= len(vertices)):
        _fail(path, f"PLY: face index out of range (have {len(vertices)} vertices)")
    return MeshData(vertices, faces, normals, uvs, os.path.basename(path), path)


# ---------------------------------------------------------------------------------------------
# STL, glTF/GLB through trimesh
# ---------------------------------------------------------------------------------------------

def _check_stl(path):
    """Refuse a file that is neither a binary STL (80-byte header, uint32 triangle count, 50 bytes a
    triangle, the size matching) nor an ASCII one (``solid`` ... ``facet`` ... ``vertex``)."""
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except IsADirectoryError:
        _fail(path, "expected a mesh file, got a directory")
    except OSError as e:
        _fail(path, f"cannot read mesh file: {e.strerror}")
    if len(data) >= 84:
        n = int(np.frombuffer(data, dtype="<u4", count=1, offset=80)[0])
        if len(data) == 84 + 50 * n:
            if n == 0:
                _fail(path, "STL: the file has no triangles")
            return
    head = data[:1024].lstrip().lower()
    if head.startswith(b"solid") and b"facet" in data.lower() and b"vertex" in data.lower():
        return
    _fail(path, f"not a valid STL file: expected a binary STL (80-byte header, triangle count, 50 bytes a "
                f"triangle) or an ASCII STL ('solid' ... 'facet normal' ... 'vertex'), got {len(data)} bytes "
                "of neither")


def _load_trimesh(path):
    import trimesh
    if not os.path.exists(path):
        _fail(path, "mesh file not found")
    ext = os.path.splitext(path)[1].lower()
    if ext == ".stl":
        _check_stl(path)
    try:
        loaded = trimesh.load(path, process=False, force="scene" if ext in (".gltf", ".glb") else None)
    except Exception as e:   # trimesh raises many kinds; name the file and the reason
        _fail(path, f"cannot read mesh: {type(e).__name__}: {e}")
    meshes = []
    if isinstance(loaded, trimesh.Scene):
        # Apply node transforms; keep per-mesh normals/uvs where the file stored them.
        for node in loaded.graph.nodes_geometry:
            transform, geom_name = loaded.graph[node]
            g = loaded.geometry[geom_name]
            if not isinstance(g, trimesh.Trimesh):
                continue
            meshes.append((g, np.asarray(transform, dtype=np.float64)))
    elif isinstance(loaded, trimesh.Trimesh):
        meshes.append((loaded, np.eye(4)))
    if not meshes:
        _fail(path, "the file contains no triangle mesh")
    verts, faces, norms, uvs = [], [], [], []
    any_normals = ext not in (".stl",)
    any_uv = True
    base = 0
    for g, m in meshes:
        v = np.asarray(g.vertices, dtype=np.float64)
        f = np.asarray(g.faces, dtype=np.int64)
        v = v @ m[:3, :3].T + m[:3, 3]
        stored_n = "vertex_normals" in g._cache.cache if any_normals else False
        if stored_n:
            n = np.asarray(g.vertex_normals, dtype=np.float64) @ np.linalg.inv(m[:3, :3])
            norms.append(n)
        else:
            any_normals = False
        uv = getattr(g.visual, "uv", None)
        if uv is not None and len(uv) == len(v):
            uvs.append(np.asarray(uv, dtype=np.float64))
        else:
            any_uv = False
        verts.append(v)
        faces.append(f + base)
        base += len(v)
    return MeshData(np.concatenate(verts), np.concatenate(faces),
                    np.concatenate(norms) if any_normals and norms else None,
                    np.concatenate(uvs) if any_uv and uvs else None,
                    os.path.basename(path), path, face_normals=(ext == ".stl"))


def load_mesh(path, flip_tex_coords=None):
    """Load a triangle mesh file by extension: ``.obj``, ``.ply``, ``.stl``, ``.gltf``, ``.glb``.

    Parameters
    ----------
    path : str or path-like
    flip_tex_coords : bool, optional
        Flip texture v; default as Mitsuba: True for OBJ, False for PLY (ignored for others).

    Returns
    -------
    MeshData
        In object space; see :meth:`raylab.scene.Scene.add_mesh` to place it.

    Raises
    ------
    SceneError
        Missing or unreadable file, unknown extension, malformed content (with the line for
        text formats).
    """
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    if ext == ".obj":
        return load_obj(path, True if flip_tex_coords is None else flip_tex_coords)
    if ext == ".ply":
        return load_ply(path, False if flip_tex_coords is None else flip_tex_coords)
    if ext in (".stl", ".gltf", ".glb"):
        return _load_trimesh(path)
    _fail(path, f"unknown mesh format {ext!r} (expected one of: {', '.join(MESH_EXTENSIONS)})")


def angle_weighted_normals(vertices, faces):
    """Vertex normals as Mitsuba's ``recompute_vertex_normals``: unit face normals weighted by the
    corner angle, summed per vertex and normalised.

    A vertex whose sum vanishes (it only touches degenerate faces, or opposite faces cancel)
    gets ``NaN`` here; the builder then uses the face normal of each triangle instead (Mitsuba
    would use (1, 0, 0)).
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    p0, p1, p2 = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    n = np.cross(p1 - p0, p2 - p0)
    ln = np.linalg.norm(n, axis=1)
    ok = ln > 0
    n = np.divide(n, ln[:, None], out=np.zeros_like(n), where=ok[:, None])
    acc = np.zeros_like(v)
    corners = (p0, p1, p2)
    for j in range(3):
        a = corners[j]
        b = corners[(j + 1) % 3]
        c = corners[(j + 2) % 3]
        d0 = b - a
        d1 = c - a
        l0 = np.linalg.norm(d0, axis=1)
        l1 = np.linalg.norm(d1, axis=1)
        good = ok & (l0 > 0) & (l1 > 0)
        cosang = np.einsum("ij,ij->i", d0, d1) / np.where(good, l0 * l1, 1.0)
        ang = np.where(good, np.arccos(np.clip(cosang, -1.0, 1.0)), 0.0)
        w = n * ang[:, None]
        for c in range(3):
            acc[:, c] += np.bincount(f[:, j], weights=w[:, c], minlength=len(v))
    la = np.linalg.norm(acc, axis=1)
    out = np.full_like(acc, np.nan)
    nz = la > 0
    out[nz] = acc[nz] / la[nz, None]
    return out
