"""Built-in scenes, built with the Python API and reachable by name: ``raylab.scene.load("cornell")``.

``cornell``, ``caustic`` and ``veach-mis`` are the scenes of ``shared/scenes/`` (``cbox.xml``,
``caustic.xml``, ``veach_mis.xml``) rebuilt shape for shape, in the files' order, with the same
transforms, materials, camera and settings; the tests check that they freeze to the same arrays
as the loaded XML files, so the references in ``shared/refs/`` apply to them. They do not need
``shared/`` (the unit cube OBJ of the Cornell box is embedded).

The others serve the lectures (§3 Whitted, §6 acceleration, §7–§8 path tracing, §10 caustics,
§14 photon maps) and the analytic tests:

* ``furnace`` — the camera inside a closed sphere whose inside is diffuse (albedo ρ = 0.5) and
  emits Le = 0.5: every pixel is L = Le / (1 − ρ) = 1 exactly (all bounces count; pbrt's test);
* ``furnace-env`` — a diffuse sphere (ρ = 0.5) in a constant environment L = 1: a convex
  object sees only the environment, so sphere pixels are ρ·L = 0.5 and the background 1;
* ``cornell-point`` — the Cornell box lit by a point light of the area light's power;
* ``cornell-glass`` — the empty Cornell box with a glass sphere (caustic on the floor);
* ``cornell-mirror`` — a mirror sphere and the short box in the Cornell box;
* ``cornell-spheres`` — mirror and glass spheres (Jensen's photon-mapping box);
* ``spheres`` — Whitted's scene: glass, mirror, Phong and diffuse spheres on a checkered floor,
  a point light and a sky;
* ``gap`` — a room lit only through a narrow slit in its wall to a lit room (a door ajar, after
  Veach's scene): where Metropolis sampling wins (lecture §13);
* ``teapot-in-stadium`` — a dense mesh (icosphere, 81,920 triangles by default) on a 200 × 200
  ground ringed by far stands: most of the bounding box is empty (the uniform grid's worst
  case, Lecture §6).

Overrides: every scene accepts ``width``, ``height``, ``spp``, ``max_depth``, ``rr_depth`` (a new
film size keeps the horizontal field of view); some accept more (listed by
:func:`describe_builtin`).
"""
import math
import os

import numpy as np

from raylab.materials import params as mp
from raylab.scene import transform as T
from raylab.scene.builder import Scene
from raylab.scene.errors import SceneError
from raylab.scene.mesh import MESH_EXTENSIONS, parse_obj

__all__ = ["builtin_names", "describe_builtin", "load_builtin", "load", "BUILTINS", "CUBE_UNIT_OBJ"]

CUBE_UNIT_OBJ = """# unit cube [-1,1]^3
# 8 vertices, 12 triangles, CCW = outward
v -1 -1 -1
v -1 -1 1
v -1 1 -1
v -1 1 1
v 1 -1 -1
v 1 -1 1
v 1 1 -1
v 1 1 1
f 1 2 4
f 5 7 8
f 1 5 6
f 3 4 8
f 1 3 7
f 2 6 8
f 1 4 3
f 5 8 6
f 1 6 2
f 3 8 7
f 1 7 5
f 2 8 4
"""
"""``shared/scenes/cube_unit.obj``, embedded so ``cornell`` needs no files."""

_SETTINGS = ("width", "height", "spp", "max_depth", "rr_depth")


def _tf(*ops):
    """Compose transform operations in document order, exactly as the XML loader does."""
    m = np.eye(4)
    for op in ops:
        m = op @ m
    return m


def _rot(axis, angle):
    return T.rotate(axis, angle)


def _mitsuba_settings(s, width, height, spp):
    s.settings.update(width=width, height=height, spp=spp, max_depth=-1, rr_depth=5,
                      mitsuba_integrator="path", sampler="independent", seed=0, rfilter="box")


# ---- the Cornell box of shared/scenes/cbox.xml ------------------------------------------------

_WHITE = (0.725, 0.71, 0.68)
_RED = (0.63, 0.065, 0.05)
_GREEN = (0.14, 0.45, 0.091)
_CBOX_LE = (18.387, 13.9873, 6.75357)


def _cornell_walls(s):
    white = mp.twosided(mp.diffuse(_WHITE))
    s.add_rectangle(_tf(_rot((1, 0, 0), -90), T.translate((0, -1, 0))), white, name="floor")
    s.add_rectangle(_tf(_rot((1, 0, 0), 90), T.translate((0, 1, 0))), white, name="ceiling")
    s.add_rectangle(_tf(T.translate((0, 0, -1))), white, name="back")
    s.add_rectangle(_tf(_rot((0, 1, 0), 90), T.translate((-1, 0, 0))), mp.twosided(mp.diffuse(_RED)), name="left")
    s.add_rectangle(_tf(_rot((0, 1, 0), -90), T.translate((1, 0, 0))), mp.twosided(mp.diffuse(_GREEN)),
                    name="right")


def _cornell_tall_box(s):
    m = _tf(T.scale((0.3, 0.6, 0.3)), _rot((0, 1, 0), 17), T.translate((-0.35, -0.4, -0.3)))
    s.add_mesh_data(parse_obj(CUBE_UNIT_OBJ, "cube_unit.obj"), material=mp.twosided(mp.diffuse(_WHITE)),
                    to_world=m, face_normals=True, name="tall box")


def _cornell_short_box(s):
    m = _tf(T.scale((0.3, 0.3, 0.3)), _rot((0, 1, 0), -17), T.translate((0.35, -0.7, 0.35)))
    s.add_cube(m, mp.twosided(mp.diffuse(_WHITE)), name="short box")


def _cornell_light(s):
    m = _tf(T.scale((0.235, 0.19, 1)), _rot((1, 0, 0), 90), T.translate((0, 0.99, 0)))
    s.add_rectangle(m, mp.diffuse((0, 0, 0)), emission=_CBOX_LE, name="light")


def _cornell_camera(s):
    s.look_at((0, 0, 3.94), (0, 0, 0), (0, 1, 0), fov=39.3077, fov_axis="x")


def _cornell_base(name):
    s = Scene(name, source=name)
    _mitsuba_settings(s, 256, 256, 64)
    _cornell_walls(s)
    return s


def cornell():
    s = _cornell_base("cornell")
    _cornell_tall_box(s)
    _cornell_short_box(s)
    _cornell_light(s)
    _cornell_camera(s)
    return s


def cornell_point():
    s = _cornell_base("cornell-point")
    _cornell_tall_box(s)
    _cornell_short_box(s)
    # Same flux as the area light: Φ = π·A·L (one-sided) = 4π·I  →  I = A·L/4, A = 0.47·0.38.
    area = 0.47 * 0.38
    s.add_point_light((0.0, 0.9, 0.0), tuple(area * c / 4.0 for c in _CBOX_LE), name="point light")
    _cornell_camera(s)
    return s


def cornell_glass():
    s = _cornell_base("cornell-glass")
    s.add_sphere((0.0, -0.6, 0.0), 0.4, mp.dielectric(1.5, 1.0), name="glass sphere")
    _cornell_light(s)
    _cornell_camera(s)
    return s


def cornell_mirror():
    s = _cornell_base("cornell-mirror")
    s.add_sphere((-0.4, -0.6, -0.35), 0.4, mp.conductor(1.0), name="mirror sphere")
    _cornell_short_box(s)
    _cornell_light(s)
    _cornell_camera(s)
    return s


def cornell_spheres():
    s = _cornell_base("cornell-spheres")
    s.add_sphere((-0.45, -0.65, -0.35), 0.35, mp.conductor(1.0), name="mirror sphere")
    s.add_sphere((0.45, -0.65, 0.3), 0.35, mp.dielectric(1.5, 1.0), name="glass sphere")
    _cornell_light(s)
    _cornell_camera(s)
    return s


def cornell_glossy():
    s = _cornell_base("cornell-glossy")
    s.add_sphere((-0.4, -0.6, -0.3), 0.4, mp.roughconductor(0.15, (0.9, 0.9, 0.9)), name="glossy sphere")
    _cornell_short_box(s)
    _cornell_light(s)
    _cornell_camera(s)
    return s


# ---- shared/scenes/caustic.xml and veach_mis.xml ----------------------------------------------

def caustic():
    s = Scene("caustic", source="caustic")
    _mitsuba_settings(s, 256, 256, 64)
    s.add_rectangle(_tf(T.scale((4, 4, 1)), _rot((1, 0, 0), -90)), mp.twosided(mp.diffuse((0.8, 0.8, 0.8))),
                    name="floor")
    s.add_rectangle(_tf(T.scale((4, 4, 1)), T.translate((0, 4, -2))), mp.twosided(mp.diffuse((0.6, 0.65, 0.7))),
                    name="back wall")
    s.add_sphere((0, 0.5, 0), 0.5, mp.dielectric(1.5, 1.0), name="glass sphere")
    m = T.matrix([0.1414214, 0.10872, 0.4522156, -1, 0, 0.1279059, -0.7687666, 2.2,
                  -0.1414214, 0.10872, 0.4522156, -1, 0, 0, 0, 1])
    s.add_rectangle(_tf(m), mp.diffuse((0, 0, 0)), emission=(50, 50, 50), name="light")
    s.look_at((0, 1.6, 3.8), (0, 0.35, 0), (0, 1, 0), fov=40, fov_axis="x")
    return s


def caustic_mirror():
    """Caustics seen in a mirror (Lecture §18's SDS paths): the ``caustic`` scene's glass sphere
    raised to float 0.5 above the floor, so its caustic spreads into a wide bright disc, and a
    mirror ceiling at y = 3 the camera looks up into. Every pixel sees the floor, the disc and
    the sphere by reflection — light → glass → floor → mirror → eye. A path tracer finds these
    paths only by BSDF-sampling the small light through the sphere from the floor; next-event
    estimation alone never does; light tracing cannot connect them to the eye at all; photon
    methods gather them at the floor."""
    s = Scene("caustic-mirror", source="caustic-mirror")
    _mitsuba_settings(s, 256, 256, 64)
    s.add_rectangle(_tf(T.scale((4, 4, 1)), _rot((1, 0, 0), -90)), mp.twosided(mp.diffuse((0.8, 0.8, 0.8))),
                    name="floor")
    s.add_rectangle(_tf(T.scale((4, 4, 1)), T.translate((0, 4, -2))), mp.twosided(mp.diffuse((0.6, 0.65, 0.7))),
                    name="back wall")
    s.add_rectangle(_tf(T.scale((4, 4, 1)), _rot((1, 0, 0), 90), T.translate((0, 3, 0))), mp.conductor(0.9),
                    name="ceiling mirror")
    s.add_sphere((0, 1.0, 0), 0.5, mp.dielectric(1.5, 1.0), name="glass sphere")
    m = T.matrix([0.1414214, 0.10872, 0.4522156, -1, 0, 0.1279059, -0.7687666, 2.2,
                  -0.1414214, 0.10872, 0.4522156, -1, 0, 0, 0, 1])
    s.add_rectangle(_tf(m), mp.diffuse((0, 0, 0)), emission=(50, 50, 50), name="light")
    # looking at the mirror point of the caustic disc's centre (≈ (0.6, 0, 0.6) on the floor)
    s.look_at((1.15, 1.5, 1.15), (0.96, 3, 0.96), (0, 0, -1), fov=32, fov_axis="x")
    return s


_VEACH_PLATES = (
    (0.3, [4, 0, 0, 0, 0, 0.2084574, 0.9377063, -2, 0, -0.5626238, 0.3474291, 0.2, 0, 0, 0, 1]),
    (0.1, [4, 0, 0, 0, 0, 0.140627, 0.9721454, -2.5, 0, -0.5832873, 0.2343784, 1.45, 0, 0, 0, 1]),
    (0.03, [4, 0, 0, 0, 0, 0.0922242, 0.9881165, -3, 0, -0.5928699, 0.153707, 2.7, 0, 0, 0, 1]),
    (0.005, [4, 0, 0, 0, 0, 0.05133031, 0.9963338, -3.5, 0, -0.5978003, 0.08555052, 3.95, 0, 0, 0, 1]),
)
_VEACH_LIGHTS = (
    ((-3.75, 0.5, -1.5), 0.0333333, (900, 495, 270)),
    ((-1.25, 0.5, -1.5), 0.1, (50, 100, 40)),
    ((1.25, 0.5, -1.5), 0.3, (3.88889, 6.11111, 11.1111)),
    ((3.75, 0.5, -1.5), 0.9, (1.23457, 1.11111, 0.925926)),
)


def veach_mis():
    s = Scene("veach-mis", source="veach-mis")
    _mitsuba_settings(s, 384, 256, 64)
    dark = mp.twosided(mp.diffuse((0.05, 0.05, 0.05)))
    s.add_rectangle(_tf(T.scale((20, 20, 1)), _rot((1, 0, 0), -90), T.translate((0, -4, 0))), dark, name="floor")
    s.add_rectangle(_tf(T.scale((20, 20, 1)), T.translate((0, 0, -4))), dark, name="back wall")
    for alpha, mat in _VEACH_PLATES:
        s.add_rectangle(_tf(T.matrix(mat)), mp.roughconductor(alpha, (0.9, 0.9, 0.9), alpha_v=alpha),
                        name=f"plate alpha={alpha}")
    for c, r, le in _VEACH_LIGHTS:
        s.add_sphere(c, r, mp.diffuse((0, 0, 0)), emission=le, name=f"light r={r}")
    s.look_at((0, 2, 15), (0, -1.21, 3.44), (0, 1, 0), fov=40, fov_axis="x")
    return s


# ---- a room lit through a gap (lecture §13) ----------------------------------------------------

GAP_WIDTH = 0.04
"""Width of the slit in the wall between the two rooms of ``gap`` (the rooms are 2 units wide)."""


def gap(slit=GAP_WIDTH):
    """Two rooms, side by side: the camera's room x ∈ [−1, 1] and, behind the wall x = 1, a lit
    room x ∈ [1, 3] with a small area light on its ceiling. The wall has a vertical slit of width
    ``GAP_WIDTH`` (a door ajar, after Veach's scene, thesis fig. 11.6): nearly all the light of the
    camera's room comes through it after a bounce in the lit room, so a path tracer must find
    the slit by chance at its first bounce and a light path must pass it too, while a
    Metropolis chain that found it explores its neighbourhood. The camera stands by the slit's
    wall and looks away from it: everything it sees is lit through the slit. ``slit`` is the
    slit's width (an override: ``load("gap", slit=0.01)``)."""
    s = Scene("gap", source="gap")
    _mitsuba_settings(s, 256, 256, 64)
    white = mp.twosided(mp.diffuse((0.7, 0.7, 0.7)))
    for cx, name in ((0.0, "room"), (2.0, "lit room")):
        s.add_rectangle(_tf(_rot((1, 0, 0), -90), T.translate((cx, -1, 0))), white, name=f"{name} floor")
        s.add_rectangle(_tf(_rot((1, 0, 0), 90), T.translate((cx, 1, 0))), white, name=f"{name} ceiling")
        s.add_rectangle(_tf(T.translate((cx, 0, -1))), white, name=f"{name} back")
        s.add_rectangle(_tf(T.translate((cx, 0, 1))), white, name=f"{name} front")
    s.add_rectangle(_tf(_rot((0, 1, 0), 90), T.translate((-1, 0, 0))), mp.twosided(mp.diffuse((0.7, 0.45, 0.3))),
                    name="room left wall")
    s.add_rectangle(_tf(_rot((0, 1, 0), 90), T.translate((3, 0, 0))), white, name="lit room far wall")
    # the wall between the rooms, x = 1, cut by the slit z ∈ [zg − w/2, zg + w/2]
    zg, w = 0.3, float(slit)
    for z0, z1, name in ((-1.0, zg - w / 2, "wall left of the slit"), (zg + w / 2, 1.0, "wall right of the slit")):
        s.add_rectangle(_tf(T.scale((0.5 * (z1 - z0), 1, 1)), _rot((0, 1, 0), -90), T.translate((1, 0, 0.5 * (z0 + z1)))),
                        white, name=name)
    s.add_rectangle(_tf(T.scale((0.25, 0.25, 1)), _rot((1, 0, 0), 90), T.translate((2.4, 0.99, -0.4))),
                    mp.diffuse((0, 0, 0)), emission=(1600.0, 1520.0, 1360.0), name="light")
    s.look_at((0.9, 0.2, -0.6), (-1.0, -0.35, 0.35), (0, 1, 0), fov=75, fov_axis="x")
    return s


# ---- analytic and lecture scenes --------------------------------------------------------------

def furnace(albedo=0.5, emission=0.5):
    s = Scene("furnace", width=64, height=64, spp=16, source="furnace")
    s.add_sphere((0, 0, 0), 1.0, mp.diffuse(albedo), emission=emission, flip_normals=True, name="furnace sphere")
    s.look_at((0, 0, 0), (0, 0, -1), (0, 1, 0), fov=90)
    return s


def furnace_env(albedo=0.5, radiance=1.0):
    s = Scene("furnace-env", width=64, height=64, spp=16, source="furnace-env")
    s.add_sphere((0, 0, 0), 1.0, mp.diffuse(albedo), name="sphere")
    s.set_environment(radiance)
    s.look_at((0, 0, 4), (0, 0, 0), (0, 1, 0), fov=40)
    return s


def spheres():
    s = Scene("spheres", width=320, height=240, spp=16, max_depth=8, source="spheres")
    red, yellow = mp.diffuse((0.7, 0.1, 0.05)), mp.diffuse((0.8, 0.7, 0.1))
    n = 10                       # 10 x 10 unit tiles on y = 0, x and z in [-5, 5]
    for i in range(n):
        for j in range(n):
            m = _tf(T.scale((0.5, 0.5, 1.0)), _rot((1, 0, 0), -90), T.translate((i - n / 2 + 0.5, 0.0, j - n / 2 + 0.5)))
            s.add_rectangle(m, red if (i + j) % 2 == 0 else yellow, name=f"tile {i},{j}")
    s.add_sphere((0.0, 1.0, 0.5), 1.0, mp.dielectric(1.5, 1.0), name="glass sphere")
    s.add_sphere((-1.6, 0.8, -1.8), 0.8, mp.conductor(0.9), name="mirror sphere")
    s.add_sphere((1.9, 0.6, -1.2), 0.6, mp.phong((0.15, 0.25, 0.5), (0.4, 0.4, 0.4), 60.0), name="phong sphere")
    s.add_sphere((2.2, 0.4, 1.6), 0.4, mp.diffuse((0.6, 0.6, 0.6)), name="diffuse sphere")
    s.add_point_light((4.0, 7.0, 5.0), (80.0, 80.0, 80.0), name="point light")
    s.set_environment((0.12, 0.16, 0.24))
    s.look_at((0.0, 2.2, 7.0), (0.0, 0.7, 0.0), (0, 1, 0), fov=50)
    return s


def teapot_in_stadium(subdivisions=6):
    import trimesh
    k = int(subdivisions)
    if not 0 <= k <= 8:
        raise SceneError(f"teapot-in-stadium: subdivisions must be in 0..8, got {subdivisions!r}")
    s = Scene("teapot-in-stadium", width=256, height=192, spp=16, source="teapot-in-stadium")
    s.add_rectangle(_tf(T.scale((100, 100, 1)), _rot((1, 0, 0), -90)), mp.diffuse(0.5), name="ground")
    ico = trimesh.creation.icosphere(subdivisions=k, radius=0.5)
    v = np.asarray(ico.vertices, dtype=np.float64)
    s.add_mesh(v, np.asarray(ico.faces), normals=v / np.linalg.norm(v, axis=1, keepdims=True),
               material=mp.plastic((0.7, 0.3, 0.2)), to_world=T.translate((0.0, 0.5, 0.0)), name="teapot")
    for i in range(12):          # the stands: 12 blocks on a ring of radius 80
        phi = 2 * math.pi * i / 12
        m = _tf(T.scale((8.0, 4.0, 1.5)), _rot((0, 1, 0), -math.degrees(phi)),
                T.translate((80 * math.sin(phi), 4.0, 80 * math.cos(phi))))
        s.add_cube(m, mp.diffuse((0.4, 0.4, 0.45)), name=f"stand {i}")
    s.add_directional_light((-0.4, -1.0, -0.3), 3.0, name="sun")
    s.set_environment((0.25, 0.3, 0.4))
    s.look_at((0.0, 1.0, 3.0), (0.0, 0.5, 0.0), (0, 1, 0), fov=40)
    return s


BUILTINS = {
    "cornell": (cornell, "the Cornell box of shared/scenes/cbox.xml (area light, two boxes)", ()),
    "caustic": (caustic, "shared/scenes/caustic.xml: glass sphere on a floor, small area light (caustic)", ()),
    "caustic-mirror": (caustic_mirror, "the caustic scene seen in a ceiling mirror: the floor's caustic "
                       "seen by reflection only (SDS paths; Lecture §18)", ()),
    "veach-mis": (veach_mis, "shared/scenes/veach_mis.xml: Veach's MIS scene, 4 GGX plates x 4 sphere lights", ()),
    "furnace": (furnace, "camera inside a closed diffuse emitting sphere: L = Le/(1-albedo) = 1 everywhere",
                ("albedo", "emission")),
    "furnace-env": (furnace_env, "diffuse sphere in a constant environment: sphere L = albedo*L_env = 0.5, "
                    "background 1", ("albedo", "radiance")),
    "cornell-point": (cornell_point, "the Cornell box lit by a point light of the area light's power", ()),
    "cornell-glass": (cornell_glass, "empty Cornell box with a glass sphere (caustic on the floor)", ()),
    "cornell-mirror": (cornell_mirror, "Cornell box with a mirror sphere and the short box", ()),
    "cornell-glossy": (cornell_glossy, "Cornell box with a GGX sphere (alpha 0.15) and the short box: glossy "
                       "reflections of diffuse walls (the irradiance cache's glossy test)", ()),
    "cornell-spheres": (cornell_spheres, "Cornell box with a mirror and a glass sphere (Jensen's photon-map box)", ()),
    "gap": (gap, "a room lit only through a narrow slit in the wall to a lit room (door ajar; Lecture §13)", ("slit",)),
    "spheres": (spheres, "Whitted's scene: glass, mirror, Phong, diffuse spheres on a checkered floor, point light",
                ()),
    "teapot-in-stadium": (teapot_in_stadium, "a dense icosphere mesh on a huge ground ringed by far stands "
                          "(uniform grid's worst case)", ("subdivisions",)),
}


def builtin_names(describe=False):
    """Names of the built-in scenes; with ``describe=True`` a list of ``(name, one-line description)``."""
    if describe:
        return [(k, v[1]) for k, v in BUILTINS.items()]
    return list(BUILTINS)


def describe_builtin(name):
    """One-line description of a built-in scene, with its extra overrides."""
    if name not in BUILTINS:
        raise SceneError(f"unknown built-in scene {name!r} (built-ins: {', '.join(BUILTINS)})")
    _, desc, extra = BUILTINS[name]
    return desc + (f" [overrides: {', '.join(extra)}]" if extra else "")


def _apply_settings(scene, overrides):
    for k in _SETTINGS:
        if k in overrides:
            scene.settings[k] = overrides[k]


def build_builtin(name, **overrides):
    """The unfrozen :class:`~raylab.scene.builder.Scene` of a built-in (see :func:`load_builtin`)."""
    if name not in BUILTINS:
        raise SceneError(f"unknown built-in scene {name!r} (built-ins: {', '.join(BUILTINS)})")
    factory, _, extra = BUILTINS[name]
    bad = [k for k in overrides if k not in _SETTINGS and k not in extra]
    if bad:
        raise SceneError(f"built-in scene {name!r}: unknown override(s) {', '.join(map(repr, bad))} "
                         f"(accepted: {', '.join(_SETTINGS + tuple(extra))})")
    scene = factory(**{k: overrides[k] for k in extra if k in overrides})
    _apply_settings(scene, overrides)
    return scene


def load_builtin(name, **overrides):
    """Freeze the built-in scene ``name`` (overrides: film size, spp, depths, scene extras)."""
    return build_builtin(name, **overrides).freeze()


def _mesh_scene(path, **overrides):
    """A mesh file on its own: diffuse 0.5 in a white environment, Mitsuba's default camera."""
    bad = [k for k in overrides if k not in _SETTINGS]
    if bad:
        raise SceneError(f"unknown override(s) {', '.join(map(repr, bad))} for a mesh file "
                         f"(accepted: {', '.join(_SETTINGS)})", path)
    s = Scene(os.path.splitext(os.path.basename(path))[0], source=str(path))
    s.add_mesh_file(path)
    s.set_environment(1.0)
    _apply_settings(s, overrides)
    box = _scene_box(s)
    s.set_camera(_default_cam(box, s.settings["width"], s.settings["height"]))
    return s.freeze()


def _scene_box(s):
    p = np.concatenate([t.p.reshape(-1, 3) for t in s._tris])
    return p.min(axis=0), p.max(axis=0)


def _default_cam(box, w, h):
    from raylab.scene.builder import default_camera
    return default_camera(box[0], box[1], w, h)


def load(name_or_path, **overrides):
    """A :class:`~raylab.scene.builder.FrozenScene` from a built-in name or a file.

    ``name_or_path`` is a built-in (:func:`builtin_names`), a Mitsuba XML file (overrides are
    its ``$name`` parameters) or a mesh file (``.obj``, ``.ply``, ``.stl``, ``.gltf``, ``.glb``:
    rendered diffuse in a white environment from Mitsuba's default viewpoint).
    """
    key = str(name_or_path)
    if key in BUILTINS:
        return load_builtin(key, **overrides)
    from raylab.scene.mitsuba import load_mitsuba
    ext = os.path.splitext(key)[1].lower()
    if os.path.exists(key):
        if ext in MESH_EXTENSIONS:
            return _mesh_scene(key, **overrides)
        return load_mitsuba(key, **overrides)
    if ext or os.sep in key or "/" in key:
        raise SceneError("scene file not found", key)
    raise SceneError(f"unknown scene {key!r}: not a built-in ({', '.join(BUILTINS)}) and no such file")
