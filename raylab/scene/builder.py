"""The Python scene builder: collect shapes, materials, lights and a camera, then freeze to arrays.

:class:`Scene` is what the built-in scenes, the Mitsuba loader and user scripts call::

    from raylab.scene import Scene
    from raylab.materials.params import diffuse, dielectric
    s = Scene("demo", width=128, height=128, spp=16)
    s.add_rectangle(to_world=..., material=diffuse(0.8))
    s.add_sphere((0, 0.5, 0), 0.5, material=dielectric(1.5))
    s.add_rectangle(to_world=..., emission=(10, 10, 10))        # an area light
    s.look_at((0, 1, 4), (0, 0.5, 0), fov=40)
    frozen = s.freeze()            # FrozenScene(arrays: SceneArrays, camera, settings, ...)

Geometry is converted to world space when it is added; :meth:`Scene.freeze` validates what is
left, builds the material and emitter tables (with the next-event-estimation CDF), the BVH
(:func:`raylab.accel.bvh.build_bvh`) and returns a :class:`FrozenScene`.

Shapes follow Mitsuba 3's local frames (``shared/refs/README.md`` items 1, 5, 14): a
``rectangle`` is [−1, 1]² at z = 0 facing +z (2 triangles, uv = ((x+1)/2, (y+1)/2)), a ``cube``
[−1, 1]³ with flat outward normals (Mitsuba's 24-vertex, 12-triangle mesh and uvs), a ``disk``
the unit disk at z = 0 facing +z, a ``sphere`` a centre and radius with outward normals. A shape
without a material gets Mitsuba's default ``diffuse(0.5)``.

Normals: vertex normals are transformed by the inverse transpose of ``to_world`` and
renormalised; the geometric normal is the face normal normalize(cross(p1 − p0, p2 − p0)).
Under a mirroring ``to_world`` (det < 0) Mitsuba's mesh geometric normal follows the reversed
winding while its shading normal -- the side its one-sided BSDFs and emitters use -- does not;
raylab reverses such triangles so both normals lie on Mitsuba's shading side (the same image,
consistent normals). A mesh without uvs stores uv = 0 (Mitsuba reports the barycentrics).

The disk is the one shape raylab tessellates: a fan of ``segments`` (default 128) triangles around
the centre whose rim vertices lie at radius r·sqrt(2π / (N·sin(2π/N))), so the polygon has exactly
the disk's area π r² (an emitting disk keeps its power); the rim deviates from the circle by at
most 3·10⁻⁴ r (N = 128).

Emitter selection (``em_cdf``/``em_pmf``) is proportional to each emitter's flux Φ (power),
computed from luminance Y(rgb) = 0.2127 R + 0.7152 G + 0.0722 B:

* area light, one-sided Lambertian of radiance L on area A: Φ = π · A · Y(L) (per triangle or
  sphere row);
* point light of intensity I: Φ = 4π · Y(I);
* spot light with Mitsuba's falloff (1 inside the beam width β, linear in angle to 0 at the
  cutoff γ): Φ = 2π · Y(I) · [1 − (sin γ − sin β)/(γ − β)] (exact integral of the falloff;
  1 − cos γ when β = γ);
* directional light of irradiance E and environment of radiance L, through the disk / sphere
  that bounds the scene (radius r = half the diagonal of its box, as pbrt does):
  Φ = π r² · Y(E) and Φ = 4π² r² · Y(L).

If every emitter has zero flux the selection is uniform.
"""
import math
from typing import NamedTuple, Optional

import numpy as np

from raylab.camera import Camera, look_at as _camera_look_at
from raylab.materials.params import DEFAULT_MATERIAL, MaterialSpec
from raylab.scene import arrays as A
from raylab.scene import transform as T
from raylab.scene.errors import SceneError, scene_warn
from raylab.scene.mesh import angle_weighted_normals, load_mesh

__all__ = ["Scene", "FrozenScene", "ShapeRecord", "perspective_camera", "resize_camera",
           "default_camera", "emitter_power", "DEFAULT_SETTINGS", "DISK_SEGMENTS", "freeze"]

MAX_COORD = 1e100
"""Largest coordinate magnitude a scene may have: the intersection tests multiply up to three
coordinates (a cube of 1e100 is 1e300, still below float64's 1.8e308), so a shape beyond it
would give inf/NaN hits instead of an image. Larger values are refused with a SceneError."""

DEFAULT_SETTINGS = {"width": 256, "height": 256, "spp": 16, "max_depth": -1, "rr_depth": 5}
"""Settings of a new :class:`Scene` (Mitsuba's ``path`` defaults for depth and roulette)."""

DISK_SEGMENTS = 128

_LUM = np.array([0.212671, 0.715160, 0.072169])   # raylab.core.vec.luminance (Mitsuba's weights)


class ShapeRecord(NamedTuple):
    """One shape of a frozen scene: where its primitives are and what it is made of."""
    name: str
    kind: str            # "mesh", "rectangle", "cube", "disk", "sphere", "sdf"
    first_prim: int      # first primitive id
    n_prims: int         # number of primitives (triangles after dropping degenerate ones)
    material: int        # material row
    emitter: bool        # True if it is an area light
    dropped: int         # degenerate triangles removed
    where: tuple         # (file, line, element) it came from, or (None, None, None)


class FrozenScene(NamedTuple):
    """A scene ready to render: the kernels' arrays plus what the Python layer needs.

    ``arrays`` is the :class:`~raylab.scene.arrays.SceneArrays` every kernel takes; ``camera`` a
    :class:`~raylab.camera.Camera`; ``settings`` a dict with at least ``width``, ``height``,
    ``spp``, ``max_depth``, ``rr_depth`` (loaders add e.g. ``sampler``, ``seed``,
    ``mitsuba_integrator``); ``name`` and ``source`` (a built-in's name or the file path);
    ``shapes`` a tuple of :class:`ShapeRecord`.
    """
    arrays: A.SceneArrays
    camera: Camera
    settings: dict
    name: str
    source: str
    shapes: tuple = ()


def _where(where):
    if where is None:
        return (None, None, None)
    w = tuple(where) + (None,) * (3 - len(tuple(where)))
    return w[:3]


def _rgb(value, what, where, allow_negative=False):
    try:
        a = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise SceneError(f"{what}: expected a number or 3 RGB values, got {value!r}", *where) from None
    if a.size == 1:
        a = np.repeat(a, 3)
    if a.size != 3:
        raise SceneError(f"{what}: expected a number or 3 RGB values, got {value!r}", *where)
    if not np.all(np.isfinite(a)):
        raise SceneError(f"{what}: values must be finite, got {a.tolist()}", *where)
    if not allow_negative and np.any(a < 0):
        raise SceneError(f"{what}: values must be >= 0, got {a.tolist()}", *where)
    return a


def _vec3(value, what, where):
    try:
        a = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise SceneError(f"{what}: expected 3 numbers, got {value!r}", *where) from None
    if a.size != 3 or not np.all(np.isfinite(a)):
        raise SceneError(f"{what}: expected 3 finite numbers, got {value!r}", *where)
    return a


def _unit(value, what, where):
    v = _vec3(value, what, where)
    n = np.linalg.norm(v)
    if n == 0:
        raise SceneError(f"{what}: must be a non-zero vector", *where)
    return v / n


def _matrix(to_world, where):
    if to_world is None:
        return np.eye(4)
    m = np.asarray(to_world, dtype=np.float64)
    if m.shape == (3, 4):
        m = np.vstack([m, [0.0, 0.0, 0.0, 1.0]])
    if m.shape == (3, 3):
        mm = np.eye(4)
        mm[:3, :3] = m
        m = mm
    if m.shape != (4, 4):
        raise SceneError(f"to_world: expected a 4x4 matrix, got shape {m.shape}", *where)
    if not np.all(np.isfinite(m)):
        r, c = (int(i) for i in np.argwhere(~np.isfinite(m))[0])
        raise SceneError(f"to_world: expected a finite 4x4 matrix, got {m[r, c]} at row {r}, column {c}", *where)
    if not np.allclose(m[3], [0.0, 0.0, 0.0, 1.0]):
        raise SceneError("to_world: projective transforms are not supported (last row must be 0 0 0 1)", *where)
    with np.errstate(over="ignore", invalid="ignore"):
        det = np.linalg.det(m[:3, :3])
    if abs(det) < 1e-300:
        raise SceneError("to_world: the linear part is singular", *where)
    return m


def _as_spec(material, where):
    if material is None:
        return DEFAULT_MATERIAL
    if isinstance(material, MaterialSpec):
        spec = material
    else:
        try:
            t, f, p = material
        except (TypeError, ValueError):
            raise SceneError(f"material: expected a MaterialSpec (see raylab.materials.params), got "
                             f"{type(material).__name__}", *where) from None
        spec = MaterialSpec(int(t), int(f), np.asarray(p, dtype=np.float64))
    p = np.asarray(spec.params, dtype=np.float64).reshape(-1)
    if p.size > A.MAT_NPARAM or not 0 <= int(spec.type) < len(A.MAT_NAMES) or not np.all(np.isfinite(p)):
        raise SceneError(f"material: invalid MaterialSpec (type {spec.type}, {p.size} finite params expected "
                         f"<= {A.MAT_NPARAM})", *where)
    row = np.zeros(A.MAT_NPARAM)
    row[:p.size] = p
    return MaterialSpec(int(spec.type), int(spec.flags), row)


def luminance(rgb):
    return float(np.dot(_LUM, rgb))


def emitter_power(em_type, param, radius):
    """Flux Φ of one emitter row (see the module docstring); ``radius`` bounds the scene."""
    if em_type in (A.EM_AREA_TRI, A.EM_AREA_SPHERE):
        return math.pi * param[11] * luminance(param[0:3])
    if em_type == A.EM_POINT:
        return 4.0 * math.pi * luminance(param[0:3])
    if em_type == A.EM_SPOT:
        g, b = float(param[9]), float(param[10])
        frac = 1.0 - math.cos(g) if g - b < 1e-12 else 1.0 - (math.sin(g) - math.sin(b)) / (g - b)
        return 2.0 * math.pi * luminance(param[0:3]) * frac
    if em_type == A.EM_DIRECTIONAL:
        return math.pi * radius * radius * luminance(param[0:3])
    if em_type == A.EM_CONSTANT:
        return 4.0 * math.pi * math.pi * radius * radius * luminance(param[0:3])
    raise SceneError(f"unknown emitter type {em_type}")


# ---------------------------------------------------------------------------------------------
# cameras
# ---------------------------------------------------------------------------------------------

def perspective_camera(to_world, fov, width, height, fov_axis="x", near=0.01, far=1e4, where=None):
    """Mitsuba's ``perspective`` sensor from its camera-to-world matrix.

    Camera-local +x is the image's *left*, +y up, +z the view direction (Mitsuba's ``lookat``
    convention, refs/README.md item 2). Like Mitsuba, a to_world with scale or shear is an
    error. A mirroring to_world (det < 0) mirrors the image, as in Mitsuba.
    """
    where = _where(where)
    m = _matrix(to_world, where)
    if not T.is_rigid(m):
        raise SceneError("sensor to_world: scale factors in the camera-to-world transformation are not "
                         "allowed (Mitsuba rejects them too)", *where)
    origin = m[:3, 3]
    if float(np.max(np.abs(origin))) > MAX_COORD:
        raise SceneError(f"sensor: the camera origin {origin.tolist()} is beyond |coordinate| = {MAX_COORD:g}; "
                         "expected a position float64 ray tests can handle", *where)
    fwd = m[:3, 2] / np.linalg.norm(m[:3, 2])
    up = m[:3, 1]
    try:
        cam = _camera_look_at(origin, origin + fwd, up, fov, width, height, fov_axis=fov_axis, near=near, far=far)
    except ValueError as e:
        raise SceneError(f"sensor: {e}", *where) from None
    if np.linalg.det(m[:3, :3]) < 0:
        left = m[:3, 0] / np.linalg.norm(m[:3, 0])
        cam = cam._replace(right=-left)
    return cam


def resize_camera(cam, width, height):
    """The same camera at another film size, keeping the horizontal field of view (Mitsuba's fov_x)."""
    width, height = int(width), int(height)
    if width < 1 or height < 1:
        raise ValueError(f"resize_camera: width and height must be positive, got {width} x {height}")
    return cam._replace(width=width, height=height, tan_half_y=cam.tan_half_x * height / width)


def default_camera(lo, hi, width, height):
    """Mitsuba's camera for a scene without a sensor: 45° fov, on the −z side looking +z at the box."""
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    center = 0.5 * (lo + hi)
    ext = hi - lo
    emax = float(np.max(ext)) if np.all(np.isfinite(ext)) else 1.0
    if emax <= 0:
        emax = 1.0
    distance = emax / (2.0 * math.tan(math.radians(0.5 * 45.0)))
    m = T.translate([center[0], center[1], lo[2] - distance])
    return perspective_camera(m, 45.0, width, height, "x", near=distance / 100.0, far=emax * 5 + distance)


# ---------------------------------------------------------------------------------------------
# the builder
# ---------------------------------------------------------------------------------------------

class _Tris(NamedTuple):
    name: str
    kind: str
    p: np.ndarray        # (T, 3, 3) world positions
    n: np.ndarray        # (T, 3, 3) shading normals
    uv: np.ndarray       # (T, 3, 2)
    ng: np.ndarray       # (T, 3)
    area: np.ndarray     # (T,)
    material: MaterialSpec
    emission: Optional[np.ndarray]
    dropped: int
    where: tuple


class _Sphere(NamedTuple):
    name: str
    center: np.ndarray
    radius: float
    flip: bool
    material: MaterialSpec
    emission: Optional[np.ndarray]
    where: tuple


class _Sdf(NamedTuple):
    name: str
    code: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    material: MaterialSpec
    where: tuple


_RECT_V = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]])
_RECT_F = np.array([[0, 1, 2], [0, 2, 3]])
_RECT_UV = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])

# Mitsuba's cube (src/shapes/cube.cpp): 24 vertices, per-face normals and uvs, 12 triangles.
_CUBE_V = np.array([
    [1, -1, -1], [1, -1, 1], [-1, -1, 1], [-1, -1, -1], [1, 1, -1], [-1, 1, -1], [-1, 1, 1], [1, 1, 1],
    [1, -1, -1], [1, 1, -1], [1, 1, 1], [1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1], [-1, -1, 1],
    [-1, -1, 1], [-1, 1, 1], [-1, 1, -1], [-1, -1, -1], [1, 1, -1], [1, -1, -1], [-1, -1, -1], [-1, 1, -1]],
    dtype=np.float64)
_CUBE_N = np.repeat(np.array([[0, -1, 0], [0, 1, 0], [1, 0, 0], [0, 0, 1], [-1, 0, 0], [0, 0, -1]],
                             dtype=np.float64), 4, axis=0)
_CUBE_UV = np.tile(np.array([[0, 1], [1, 1], [1, 0], [0, 0]], dtype=np.float64), (6, 1))
_CUBE_F = np.array([[0, 1, 2], [3, 0, 2], [4, 5, 6], [7, 4, 6], [8, 9, 10], [11, 8, 10], [12, 13, 14],
                    [15, 12, 14], [16, 17, 18], [19, 16, 18], [20, 21, 22], [23, 20, 22]])


class Scene:
    """A scene under construction (see the module docstring).

    Parameters
    ----------
    name : str
        Shown by ``raylab info``; also the frozen scene's name.
    width, height, spp, max_depth, rr_depth : int
        Initial :attr:`settings` (film size, samples per pixel, path depth as Mitsuba counts it:
        −1 unlimited, 1 only directly visible emitters; Russian roulette from ``rr_depth``).
    source : str
        Where the scene came from (a built-in's name or a file path).

    Attributes
    ----------
    settings : dict
        ``width``, ``height``, ``spp``, ``max_depth``, ``rr_depth`` and anything a loader adds.
    camera : Camera or None
    """

    def __init__(self, name="scene", width=256, height=256, spp=16, max_depth=-1, rr_depth=5, source=None):
        self.name = str(name)
        self.source = str(source if source is not None else name)
        self.settings = dict(DEFAULT_SETTINGS)
        self.settings.update(width=int(width), height=int(height), spp=int(spp), max_depth=int(max_depth),
                             rr_depth=int(rr_depth))
        self.camera = None
        self._tris = []
        self._spheres = []
        self._sdfs = []
        self._lights = []        # (EM_* code, param row, name, where)
        self._env = None         # (param row, where)
        self._counter = 0

    # -- helpers ------------------------------------------------------------------------------
    def _name(self, name, kind):
        self._counter += 1
        return str(name) if name is not None else f"{kind}_{self._counter}"

    def _emission(self, emission, where, what):
        if emission is None:
            return None
        e = _rgb(emission, f"{what}: emission", where)
        return e if np.any(e > 0) else None

    # -- triangle shapes ----------------------------------------------------------------------
    def add_mesh(self, vertices, faces, normals=None, uvs=None, material=None, emission=None, to_world=None,
                 flip_normals=False, name=None, smooth_normals=False, where=None, kind="mesh"):
        """Add an indexed triangle mesh.

        Parameters
        ----------
        vertices : (V, 3) array_like
            Object-space positions.
        faces : (F, 3) array_like of int
            Counter-clockwise seen from the front (the geometric normal is cross(p1−p0, p2−p0)).
        normals : (V, 3) array_like, optional
            Vertex normals (object space; transformed by the inverse transpose of ``to_world``
            and renormalised). Rows that are NaN or zero fall back to the face normal.
        uvs : (V, 2) array_like, optional
        material : MaterialSpec, optional
            Default Mitsuba's ``diffuse(0.5)``.
        emission : float or (3,), optional
            Radiance of a one-sided area light on the front side; every triangle becomes an
            emitter row.
        to_world : (4, 4) array_like, optional
        flip_normals : bool
            Negate geometric and shading normals (Mitsuba's ``flip_normals``).
        name : str, optional
        smooth_normals : bool
            Without ``normals``: compute Mitsuba's angle-weighted vertex normals in world space
            (what ``obj``/``ply`` do without ``face_normals``). Otherwise shading = face normal.
        where : (file, line, element), optional
            Origin for error messages (loaders pass the XML element).
        kind : str
            Recorded in :class:`ShapeRecord` ("mesh", "rectangle", "cube", "disk").

        Raises
        ------
        SceneError
            Non-finite vertices, bad shapes or indices out of range.
        """
        where = _where(where)
        name = self._name(name, kind)
        label = f"{kind} {name!r}"
        try:
            v = np.asarray(vertices, dtype=np.float64)
            f = np.asarray(faces)
        except (TypeError, ValueError):
            raise SceneError(f"{label}: vertices must be numbers and faces integers", *where) from None
        if v.ndim != 2 or v.shape[1] != 3:
            raise SceneError(f"{label}: vertices must have shape (V, 3), got {v.shape}", *where)
        if f.size == 0:
            raise SceneError(f"{label}: the mesh has no faces", *where)
        if f.ndim != 2 or f.shape[1] != 3 or not (np.issubdtype(f.dtype, np.integer)
                                                  or np.all(np.mod(f, 1) == 0)):
            raise SceneError(f"{label}: faces must be integer triples of shape (F, 3), got {f.shape} {f.dtype}", *where)
        f = f.astype(np.int64)
        if f.min() < 0 or f.max() >= len(v):
            raise SceneError(f"{label}: face index out of range [0, {len(v)}) (found {f.min()}..{f.max()})", *where)
        bad = ~np.all(np.isfinite(v), axis=1)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise SceneError(f"{label}: {int(bad.sum())} of {len(v)} vertices are NaN or infinite "
                             f"(first: vertex {i} = {v[i].tolist()}); expected finite coordinates", *where)
        m = _matrix(to_world, where)
        with np.errstate(over="ignore", invalid="ignore"):
            vw = T.apply_point(m, v)
        if not np.all(np.isfinite(vw)):
            raise SceneError(f"{label}: vertices overflow after to_world; expected |coordinates| <= {MAX_COORD:g}",
                             *where)
        big = float(np.max(np.abs(vw)))
        if big > MAX_COORD:
            raise SceneError(f"{label}: a vertex reaches |coordinate| = {big:.3g}"
                             f"{' after to_world' if to_world is not None else ''}; expected <= {MAX_COORD:g} "
                             "(the intersection tests would overflow float64)", *where)
        nw = None
        if normals is not None:
            n = np.asarray(normals, dtype=np.float64)
            if n.shape != v.shape:
                raise SceneError(f"{label}: normals must have the shape of vertices {v.shape}, got {n.shape}", *where)
            nw = T.apply_normal(m, np.nan_to_num(n, nan=0.0, posinf=0.0, neginf=0.0))
            zero = ~np.any(nw != 0, axis=1) | ~np.all(np.isfinite(n), axis=1)
            nw[zero] = np.nan
        elif smooth_normals:
            nw = angle_weighted_normals(vw, f)
        uvw = None
        if uvs is not None:
            uvw = np.asarray(uvs, dtype=np.float64)
            if uvw.shape != (len(v), 2) or not np.all(np.isfinite(uvw)):
                raise SceneError(f"{label}: uvs must be finite with shape ({len(v)}, 2), got {uvw.shape}", *where)
        if np.linalg.det(m[:3, :3]) < 0:
            # A mirroring transform reverses the winding; keep the front side where the
            # (inverse-transpose) transformed normals point, as Mitsuba's analytic shapes do.
            f = f[:, [0, 2, 1]]
        p = vw[f]                                        # (F, 3, 3)
        e1 = p[:, 1] - p[:, 0]
        e2 = p[:, 2] - p[:, 0]
        c = np.cross(e1, e2)
        cl = np.linalg.norm(c, axis=1)
        scale2 = np.maximum(np.einsum("ij,ij->i", e1, e1), np.einsum("ij,ij->i", e2, e2))
        keep = (cl > 1e-14 * scale2) & np.isfinite(cl)
        dropped = int(len(f) - keep.sum())
        f, p, c, cl = f[keep], p[keep], c[keep], cl[keep]
        ng = c / cl[:, None]
        if nw is not None:
            ns = nw[f]                                   # (T, 3, 3)
            miss = ~np.all(np.isfinite(ns), axis=2)
            ns[miss] = np.broadcast_to(ng[:, None, :], ns.shape)[miss]
        else:
            ns = np.repeat(ng[:, None, :], 3, axis=1)
        if flip_normals:
            ng = -ng
            ns = -ns
        uvt = uvw[f] if uvw is not None else np.zeros((len(f), 3, 2))
        self._tris.append(_Tris(name, kind, np.ascontiguousarray(p), np.ascontiguousarray(ns),
                                np.ascontiguousarray(uvt), ng, 0.5 * cl, _as_spec(material, where),
                                self._emission(emission, where, label), dropped, where))
        return name

    def add_mesh_data(self, mesh, material=None, emission=None, to_world=None, flip_normals=False,
                      face_normals=None, name=None, where=None):
        """Add a :class:`~raylab.scene.mesh.MeshData` (from :func:`~raylab.scene.mesh.load_mesh`).

        ``face_normals=True`` discards stored normals (flat shading); by default stored normals
        are used and, without them, Mitsuba's angle-weighted vertex normals are computed
        (formats without usable normals, STL, stay flat).
        """
        if face_normals is None:
            face_normals = bool(mesh.face_normals)
        return self.add_mesh(mesh.vertices, mesh.faces, normals=None if face_normals else mesh.normals,
                             uvs=mesh.uvs, material=material, emission=emission, to_world=to_world,
                             flip_normals=flip_normals, name=name if name is not None else mesh.name,
                             smooth_normals=not face_normals, where=where)

    def add_mesh_file(self, path, material=None, emission=None, to_world=None, flip_normals=False,
                      face_normals=None, flip_tex_coords=None, name=None, where=None):
        """Load a mesh file (OBJ, PLY, STL, glTF/GLB; :func:`~raylab.scene.mesh.load_mesh`) and add it."""
        mesh = load_mesh(path, flip_tex_coords=flip_tex_coords)
        return self.add_mesh_data(mesh, material, emission, to_world, flip_normals, face_normals, name, where)

    def add_rectangle(self, to_world=None, material=None, emission=None, flip_normals=False, name=None, where=None):
        """Mitsuba ``rectangle``: [−1, 1]² at z = 0 facing +z, placed by ``to_world`` (2 triangles)."""
        return self.add_mesh(_RECT_V, _RECT_F, uvs=_RECT_UV, material=material, emission=emission,
                             to_world=to_world, flip_normals=flip_normals, name=name, where=where,
                             kind="rectangle")

    def add_cube(self, to_world=None, material=None, emission=None, flip_normals=False, name=None, where=None):
        """Mitsuba ``cube``: [−1, 1]³ with flat outward normals (12 triangles)."""
        return self.add_mesh(_CUBE_V, _CUBE_F, normals=_CUBE_N, uvs=_CUBE_UV, material=material,
                             emission=emission, to_world=to_world, flip_normals=flip_normals, name=name,
                             where=where, kind="cube")

    def add_disk(self, to_world=None, material=None, emission=None, flip_normals=False, name=None,
                 segments=DISK_SEGMENTS, where=None):
        """Mitsuba ``disk``: the unit disk at z = 0 facing +z, as an area-preserving triangle fan.

        uv: u is the radial coordinate (0 at the centre, 1 on the rim), v = φ/2π.
        """
        n = int(segments)
        if n < 3:
            raise SceneError(f"disk: need at least 3 segments, got {segments}", *_where(where))
        phi = 2.0 * math.pi * np.arange(n + 1) / n
        r = math.sqrt(2.0 * math.pi / (n * math.sin(2.0 * math.pi / n)))
        rim = np.stack([r * np.cos(phi), r * np.sin(phi), np.zeros(n + 1)], axis=1)
        rim[n] = rim[0]
        # Per triangle: centre, rim k, rim k+1 -- separate vertices so uvs can carry φ.
        verts = np.zeros((3 * n, 3))
        uvs = np.zeros((3 * n, 2))
        k = np.arange(n)
        verts[3 * k + 1] = rim[k]
        verts[3 * k + 2] = rim[k + 1]
        uvs[3 * k, 1] = (k + 0.5) / n
        uvs[3 * k + 1] = np.stack([np.ones(n), k / n], axis=1)
        uvs[3 * k + 2] = np.stack([np.ones(n), (k + 1) / n], axis=1)
        faces = np.arange(3 * n).reshape(n, 3)
        normals = np.tile([0.0, 0.0, 1.0], (3 * n, 1))
        return self.add_mesh(verts, faces, normals=normals, uvs=uvs, material=material, emission=emission,
                             to_world=to_world, flip_normals=flip_normals, name=name, where=where, kind="disk")

    # -- analytic shapes ----------------------------------------------------------------------
    def add_sphere(self, center=(0.0, 0.0, 0.0), radius=1.0, material=None, emission=None, flip_normals=False,
                   to_world=None, name=None, where=None):
        """An analytic sphere (Mitsuba ``sphere``: ``to_world`` may translate, rotate and scale uniformly)."""
        where = _where(where)
        name = self._name(name, "sphere")
        c = _vec3(center, f"sphere {name!r}: center", where)
        try:
            r = float(radius)
        except (TypeError, ValueError):
            raise SceneError(f"sphere {name!r}: radius must be a number, got {radius!r}", *where) from None
        if not (math.isfinite(r) and r > 0):
            raise SceneError(f"sphere {name!r}: radius must be positive and finite, got {radius!r}", *where)
        if to_world is not None:
            m = _matrix(to_world, where)
            s = T.uniform_scale(m)
            if s is None:
                raise SceneError(f"sphere {name!r}: to_world must be a similarity (uniform scale, rotation, "
                                 "translation); use a mesh for an ellipsoid", *where)
            with np.errstate(over="ignore", invalid="ignore"):
                c = T.apply_point(m, c)
                r = r * s
        big = float(np.max(np.abs(c))) + r
        if not math.isfinite(big) or big > MAX_COORD:
            raise SceneError(f"sphere {name!r}: reaches |coordinate| = {big:.3g}; expected <= {MAX_COORD:g} "
                             "(the intersection tests would overflow float64)", *where)
        self._spheres.append(_Sphere(name, c, r, bool(flip_normals), _as_spec(material, where),
                                     self._emission(emission, where, f"sphere {name!r}"), where))
        return name

    def add_sdf(self, code_row, lo, hi, material=None, emission=None, name=None, where=None):
        """A signed-distance object: its encoded row (layout of :mod:`raylab.geometry.sdf`) and world box."""
        where = _where(where)
        name = self._name(name, "sdf")
        code = np.asarray(code_row, dtype=np.float64).reshape(-1)
        if code.size == 0 or not np.all(np.isfinite(code)):
            raise SceneError(f"sdf {name!r}: code row must be a non-empty finite float vector", *where)
        lo = _vec3(lo, f"sdf {name!r}: lo", where)
        hi = _vec3(hi, f"sdf {name!r}: hi", where)
        if np.any(lo > hi):
            raise SceneError(f"sdf {name!r}: lo {lo.tolist()} must be <= hi {hi.tolist()}", *where)
        if self._emission(emission, where, f"sdf {name!r}") is not None:
            raise SceneError(f"sdf {name!r}: emissive SDF objects are not supported (no emitter type samples "
                             "them); use a mesh or sphere light", *where)
        self._sdfs.append(_Sdf(name, code, lo, hi, _as_spec(material, where), where))
        return name

    # -- lights -------------------------------------------------------------------------------
    def _light(self, code, row, name, where):
        self._lights.append((code, row, self._name(name, A.EM_NAMES[code]), _where(where)))

    def add_point_light(self, position, intensity=1.0, name=None, where=None):
        """Mitsuba ``point``: irradiance I/d² at distance d (no cosine at the light)."""
        where = _where(where)
        row = np.zeros(A.EM_NPARAM)
        row[0:3] = _rgb(intensity, "point light intensity", where)
        row[3:6] = _vec3(position, "point light position", where)
        self._light(A.EM_POINT, row, name, where)

    def add_spot_light(self, position=None, target=None, intensity=1.0, cutoff_angle=20.0, beam_width=None,
                       to_world=None, name=None, where=None):
        """Mitsuba ``spot``: apex at ``position`` (or the to_world translation), axis towards ``target``
        (or to_world·+z); ``cutoff_angle`` and ``beam_width`` are half-angles in degrees (beam width
        defaults to ¾ of the cutoff)."""
        where = _where(where)
        if to_world is not None:
            if position is not None or target is not None:
                raise SceneError("spot light: give either to_world or position/target, not both", *where)
            m = _matrix(to_world, where)
            pos = m[:3, 3].copy()
            axis = _unit(m[:3, 2], "spot light axis", where)
        else:
            pos = _vec3((0, 0, 0) if position is None else position, "spot light position", where)
            if target is None:
                axis = np.array([0.0, 0.0, 1.0])
            else:
                axis = _unit(_vec3(target, "spot light target", where) - pos, "spot light axis", where)
        try:
            cut = float(cutoff_angle)
            beam = 0.75 * cut if beam_width is None else float(beam_width)
        except (TypeError, ValueError):
            raise SceneError("spot light: cutoff_angle and beam_width must be numbers (degrees)", *where) from None
        if not (0.0 < cut <= 180.0) or not (0.0 <= beam <= cut):
            raise SceneError(f"spot light: need 0 < cutoff_angle <= 180 and 0 <= beam_width <= cutoff_angle "
                             f"(degrees), got cutoff {cut}, beam {beam}", *where)
        row = np.zeros(A.EM_NPARAM)
        row[0:3] = _rgb(intensity, "spot light intensity", where)
        row[3:6] = pos
        row[6:9] = axis
        row[9] = math.radians(cut)
        row[10] = math.radians(beam)
        self._light(A.EM_SPOT, row, name, where)

    def add_directional_light(self, direction, irradiance=1.0, name=None, where=None):
        """Mitsuba ``directional``: light travelling along ``direction``, ``irradiance`` ⟂ to the beam."""
        where = _where(where)
        row = np.zeros(A.EM_NPARAM)
        row[0:3] = _rgb(irradiance, "directional light irradiance", where)
        row[6:9] = _unit(direction, "directional light direction", where)
        self._light(A.EM_DIRECTIONAL, row, name, where)

    def set_environment(self, radiance=1.0, where=None):
        """Mitsuba ``constant``: every escaping ray (camera rays too) sees ``radiance``; replaces a previous one."""
        where = _where(where)
        row = np.zeros(A.EM_NPARAM)
        row[0:3] = _rgb(radiance, "environment radiance", where)
        self._env = (row, where)

    # -- camera -------------------------------------------------------------------------------
    def set_camera(self, camera):
        """Use ``camera`` (a :class:`raylab.camera.Camera`); the film size in :attr:`settings` follows it."""
        if not isinstance(camera, Camera):
            raise SceneError(f"set_camera: expected a raylab.camera.Camera, got {type(camera).__name__}")
        self.camera = camera
        self.settings["width"] = int(camera.width)
        self.settings["height"] = int(camera.height)

    def look_at(self, origin, target, up=(0.0, 1.0, 0.0), fov=39.3077, fov_axis="x", near=0.01, far=1e4,
                width=None, height=None):
        """Set a Mitsuba ``lookat`` pinhole camera (film size from :attr:`settings` unless given)."""
        w = int(self.settings["width"] if width is None else width)
        h = int(self.settings["height"] if height is None else height)
        m = T.look_at(origin, target, up)
        self.set_camera(perspective_camera(m, fov, w, h, fov_axis, near, far))

    # -- freeze -------------------------------------------------------------------------------
    def freeze(self, build_accel=True, check_camera=True):
        """Validate and convert to a :class:`FrozenScene` (arrays for the kernels, BVH included).

        Raises
        ------
        SceneError
            Empty scene (no shapes), more than one environment, invalid settings.

        Warns
        -----
        SceneWarning
            Degenerate triangles dropped (counted per shape), no emitters, no camera (Mitsuba's
            default camera is used), camera inside a closed object.
        """
        return freeze(self, build_accel=build_accel, check_camera=check_camera)


def _check_settings(settings, source=None):
    try:
        return _check_settings_values(settings)
    except SceneError as e:
        if source is None or e.file is not None:
            raise
        raise SceneError(e.message, source) from None


def _check_settings_values(settings):
    out = dict(settings)
    for k in ("width", "height", "spp", "max_depth", "rr_depth"):
        if k not in out:
            out[k] = DEFAULT_SETTINGS[k]
        v = out[k]
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) and not (isinstance(v, float) and v.is_integer()):
            raise SceneError(f"settings[{k!r}] must be an integer, got {v!r}")
        out[k] = int(v)
    for k in ("width", "height", "spp"):
        if out[k] < 1:
            raise SceneError(f"settings[{k!r}] must be >= 1, got {out[k]}")
    if out["max_depth"] < -1 or out["max_depth"] == 0:
        raise SceneError(f"settings['max_depth'] must be -1 (no limit) or >= 1, got {out['max_depth']}")
    if out["rr_depth"] < 1:
        raise SceneError(f"settings['rr_depth'] must be >= 1, got {out['rr_depth']}")
    return out


def _f64(a, shape):
    return np.ascontiguousarray(np.asarray(a, dtype=np.float64).reshape(shape))


def _i32(a):
    return np.ascontiguousarray(np.asarray(a, dtype=np.int32).reshape(-1))


def freeze(scene, build_accel=True, check_camera=True):
    """Freeze a :class:`Scene` (see :meth:`Scene.freeze`)."""
    settings = _check_settings(scene.settings, scene.source)
    tris = scene._tris
    sphs = scene._spheres
    sdfs = scene._sdfs
    n_tri = sum(len(t.p) for t in tris)
    n_sph = len(sphs)
    n_sdf = len(sdfs)
    n_prim = n_tri + n_sph + n_sdf
    for t in tris:
        if t.dropped:
            scene_warn(f"{t.kind} {t.name!r}: dropped {t.dropped} degenerate (zero-area) triangle"
                       f"{'s' if t.dropped > 1 else ''} of {t.dropped + len(t.p)}", *t.where)
    if n_prim == 0:
        raise SceneError(f"scene {scene.name!r} is empty: it has no shapes left to render "
                         "(expected at least one mesh, rectangle, cube, disk, sphere or SDF object)",
                         scene.source if scene.source != scene.name else None)

    # ---- materials: one row per distinct spec, in order of first use ----
    mat_rows, mat_index = [], {}

    def mat_id(spec):
        key = (spec.type, spec.flags, spec.params.tobytes())
        if key not in mat_index:
            mat_index[key] = len(mat_rows)
            mat_rows.append(spec)
        return mat_index[key]

    # ---- triangles ----
    if n_tri:
        P = np.concatenate([t.p for t in tris])
        tri_p0 = _f64(P[:, 0], (n_tri, 3))
        tri_e1 = _f64(P[:, 1] - P[:, 0], (n_tri, 3))
        tri_e2 = _f64(P[:, 2] - P[:, 0], (n_tri, 3))
        tri_ng = _f64(np.concatenate([t.ng for t in tris]), (n_tri, 3))
        tri_n = _f64(np.concatenate([t.n for t in tris]), (n_tri, 3, 3))
        tri_uv = _f64(np.concatenate([t.uv for t in tris]), (n_tri, 3, 2))
        tri_area = np.concatenate([t.area for t in tris])
    else:
        tri_p0 = tri_e1 = tri_e2 = tri_ng = np.zeros((0, 3))
        tri_n = np.zeros((0, 3, 3))
        tri_uv = np.zeros((0, 3, 2))
        tri_area = np.zeros(0)

    prim_mat = np.zeros(n_prim, dtype=np.int32)
    prim_light = np.full(n_prim, -1, dtype=np.int32)
    em_type, em_prim, em_param = [], [], []
    records = []
    base = 0
    for t in tris:
        k = len(t.p)
        mid = mat_id(t.material)
        prim_mat[base:base + k] = mid
        if t.emission is not None:
            for j in range(k):
                row = np.zeros(A.EM_NPARAM)
                row[0:3] = t.emission
                row[11] = tri_area[base + j]
                prim_light[base + j] = len(em_type)
                em_type.append(A.EM_AREA_TRI)
                em_prim.append(base + j)
                em_param.append(row)
        records.append(ShapeRecord(t.name, t.kind, base, k, mid, t.emission is not None, t.dropped, t.where))
        base += k

    # ---- spheres ----
    sph_c = _f64([s.center for s in sphs], (n_sph, 3)) if n_sph else np.zeros((0, 3))
    sph_r = _f64([s.radius for s in sphs], (n_sph,)) if n_sph else np.zeros(0)
    sph_flip = np.ascontiguousarray(np.array([1 if s.flip else 0 for s in sphs], dtype=np.int8))
    for i, s in enumerate(sphs):
        prim = n_tri + i
        mid = mat_id(s.material)
        prim_mat[prim] = mid
        if s.emission is not None:
            row = np.zeros(A.EM_NPARAM)
            row[0:3] = s.emission
            row[11] = 4.0 * math.pi * s.radius * s.radius
            prim_light[prim] = len(em_type)
            em_type.append(A.EM_AREA_SPHERE)
            em_prim.append(prim)
            em_param.append(row)
        records.append(ShapeRecord(s.name, "sphere", prim, 1, mid, s.emission is not None, 0, s.where))

    # ---- SDF objects ----
    if n_sdf:
        K = max(max(len(s.code) for s in sdfs), 1)
        sdf_code = np.zeros((n_sdf, K))
        for i, s in enumerate(sdfs):
            sdf_code[i, :len(s.code)] = s.code
        sdf_lo = _f64([s.lo for s in sdfs], (n_sdf, 3))
        sdf_hi = _f64([s.hi for s in sdfs], (n_sdf, 3))
    else:
        from raylab.geometry.sdf import SDF_ROW
        sdf_code = np.zeros((0, SDF_ROW))
        sdf_lo = sdf_hi = np.zeros((0, 3))
    for i, s in enumerate(sdfs):
        prim = n_tri + n_sph + i
        mid = mat_id(s.material)
        prim_mat[prim] = mid
        records.append(ShapeRecord(s.name, "sdf", prim, 1, mid, False, 0, s.where))

    # ---- bounds of all finite geometry ----
    los, his = [], []
    if n_tri:
        los.append(np.minimum(np.minimum(tri_p0, tri_p0 + tri_e1), tri_p0 + tri_e2).min(axis=0))
        his.append(np.maximum(np.maximum(tri_p0, tri_p0 + tri_e1), tri_p0 + tri_e2).max(axis=0))
    if n_sph:
        los.append((sph_c - sph_r[:, None]).min(axis=0))
        his.append((sph_c + sph_r[:, None]).max(axis=0))
    if n_sdf:
        los.append(sdf_lo.min(axis=0))
        his.append(sdf_hi.max(axis=0))
    bounds_lo = _f64(np.min(los, axis=0), (3,))
    bounds_hi = _f64(np.max(his, axis=0), (3,))
    radius = 0.5 * float(np.linalg.norm(bounds_hi - bounds_lo))

    # ---- point, spot, directional lights, then the environment ----
    for code, row, name, where in scene._lights:
        em_type.append(code)
        em_prim.append(-1)
        em_param.append(row)
    env_em = -1
    if scene._env is not None:
        env_em = len(em_type)
        em_type.append(A.EM_CONSTANT)
        em_prim.append(-1)
        em_param.append(scene._env[0])
    n_em = len(em_type)
    if n_em == 0:
        scene_warn(f"scene {scene.name!r} has no emitters: it will render black")
    em_param_a = _f64(em_param, (n_em, A.EM_NPARAM)) if n_em else np.zeros((0, A.EM_NPARAM))
    power = np.array([emitter_power(em_type[e], em_param_a[e], radius) for e in range(n_em)])
    if n_em and power.sum() > 0 and np.all(np.isfinite(power)):
        pmf = power / power.sum()
    else:
        pmf = np.full(n_em, 1.0 / n_em) if n_em else np.zeros(0)
    cdf = np.concatenate([[0.0], np.cumsum(pmf)])
    if n_em:
        cdf[-1] = 1.0

    mat_type = _i32([m.type for m in mat_rows])
    mat_flags = _i32([m.flags for m in mat_rows])
    mat_param = _f64([m.params for m in mat_rows], (len(mat_rows), A.MAT_NPARAM))

    # ---- camera ----
    cam = scene.camera
    if cam is None:
        scene_warn(f"scene {scene.name!r} has no camera: using Mitsuba's default (45° fov, looking +z at the "
                   "scene's bounding box)")
        cam = default_camera(bounds_lo, bounds_hi, settings["width"], settings["height"])
    elif (cam.width, cam.height) != (settings["width"], settings["height"]):
        cam = resize_camera(cam, settings["width"], settings["height"])

    # ---- BVH ----
    if build_accel:
        from raylab.accel.bvh import build_bvh
        from raylab.accel.wide import collapse_bvh4
        from raylab.geometry.primitives import prim_bounds
        lo, hi = prim_bounds(tri_p0, tri_e1, tri_e2, sph_c, sph_r, sdf_lo, sdf_hi)
        bvh = build_bvh(lo, hi)
        bvh_lo, bvh_hi = _f64(bvh.lo, (-1, 3)), _f64(bvh.hi, (-1, 3))
        bvh_offset, bvh_count, bvh_axis, bvh_prims = _i32(bvh.offset), _i32(bvh.count), _i32(bvh.axis), _i32(bvh.prims)
        bvh4_node = collapse_bvh4(bvh, n_tri)
    else:
        bvh_lo = bvh_hi = np.zeros((0, 3))
        bvh_offset = bvh_count = bvh_axis = bvh_prims = np.zeros(0, dtype=np.int32)
        bvh4_node = np.zeros((0, 32), np.int32)

    arrays = A.scene_arrays(
        tri_p0=tri_p0, tri_e1=tri_e1, tri_e2=tri_e2, tri_ng=tri_ng, tri_n=tri_n, tri_uv=tri_uv,
        sph_c=sph_c, sph_r=sph_r, sph_flip=sph_flip,
        sdf_code=np.ascontiguousarray(sdf_code), sdf_lo=sdf_lo, sdf_hi=sdf_hi,
        prim_mat=np.ascontiguousarray(prim_mat), prim_light=np.ascontiguousarray(prim_light),
        mat_type=mat_type, mat_flags=mat_flags, mat_param=mat_param,
        mat_lobes=A.material_lobes(mat_type, mat_param),
        em_type=_i32(em_type), em_prim=_i32(em_prim), em_param=em_param_a,
        em_cdf=_f64(cdf, (n_em + 1,)), em_pmf=_f64(pmf, (n_em,)), env_em=np.int64(env_em),
        bounds_lo=bounds_lo, bounds_hi=bounds_hi,
        bvh_lo=bvh_lo, bvh_hi=bvh_hi, bvh_offset=bvh_offset, bvh_count=bvh_count, bvh_axis=bvh_axis,
        bvh_prims=bvh_prims, bvh4_node=bvh4_node)

    if check_camera:
        inside = camera_inside(arrays, cam.origin, records)
        if inside:
            scene_warn(f"the camera at {np.round(cam.origin, 6).tolist()} is inside {inside}: the image will "
                       "show its back faces (move the camera or flip the normals)")
    return FrozenScene(arrays, cam, settings, scene.name, scene.source, tuple(records))


def _shape_of(records, prim):
    for r in records:
        if r.first_prim <= prim < r.first_prim + r.n_prims:
            return r
    return None


def camera_inside(arrays, origin, records=()):
    """Describe the closed object the point ``origin`` is inside of, or return ``None``.

    A non-flipped sphere containing the point, an SDF object whose distance is negative there, or
    a triangle mesh for which the nearest hit along each of the six axis directions exists and is
    a back face (the point is enclosed by outward-facing geometry). Brute force in NumPy with a
    per-axis bounding-box prefilter; no kernel is compiled.
    """
    o = np.asarray(origin, dtype=np.float64)
    for i in range(arrays.n_sph):
        if arrays.sph_flip[i] == 0 and np.linalg.norm(o - arrays.sph_c[i]) < arrays.sph_r[i]:
            r = _shape_of(records, arrays.n_tri + i)
            return f"sphere {r.name!r}" if r else f"sphere {i}"
    if arrays.n_sdf:
        inside_box = np.all((arrays.sdf_lo <= o) & (o <= arrays.sdf_hi), axis=1)
        if np.any(inside_box):
            from raylab.geometry.sdf import sdf_eval_points
            for i in np.nonzero(inside_box)[0]:
                if sdf_eval_points(arrays.sdf_code[i], o[None, :])[0] < 0:
                    r = _shape_of(records, arrays.n_tri + arrays.n_sph + i)
                    return f"SDF object {r.name!r}" if r else f"SDF object {i}"
    if arrays.n_tri == 0:
        return None
    p0, e1, e2 = arrays.tri_p0, arrays.tri_e1, arrays.tri_e2
    p1, p2 = p0 + e1, p0 + e2
    lo = np.minimum(np.minimum(p0, p1), p2)
    hi = np.maximum(np.maximum(p0, p1), p2)
    hit_prims = []
    for axis in range(3):
        others = [a for a in range(3) if a != axis]
        cand = np.all((lo[:, others] <= o[others]) & (o[others] <= hi[:, others]), axis=1)
        for sign in (1.0, -1.0):
            d = np.zeros(3)
            d[axis] = sign
            c = cand & ((hi[:, axis] >= o[axis]) if sign > 0 else (lo[:, axis] <= o[axis]))
            idx = np.nonzero(c)[0]
            if idx.size == 0:
                return None
            # Möller–Trumbore on the candidates
            pe1, pe2 = e1[idx], e2[idx]
            pv = np.cross(d, pe2)
            det = np.einsum("ij,ij->i", pe1, pv)
            ok = np.abs(det) > 1e-300
            inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
            tv = o - p0[idx]
            u = np.einsum("ij,ij->i", tv, pv) * inv
            qv = np.cross(tv, pe1)
            v = (qv @ d) * inv
            t = np.einsum("ij,ij->i", pe2, qv) * inv
            hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
            if not np.any(hit):
                return None
            j = np.argmin(np.where(hit, t, np.inf))
            prim = int(idx[j])
            if np.dot(arrays.tri_ng[prim], d) <= 0:     # front face: the point sees an outside
                return None
            hit_prims.append(prim)
    r = _shape_of(records, hit_prims[0])
    return f"the closed {r.kind} {r.name!r}" if r else "a closed mesh"
