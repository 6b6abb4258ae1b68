"""Per-material lobe flags (``SceneArrays.mat_lobes``, ``raylab.scene.arrays.material_lobes``) and
the queries that read them: ``mat_is_delta``, ``mat_has_nondelta``, ``uniform_sampling_applies``,
``scene_features``."""
import numpy as np
import pytest

from raylab.integrators._pathcommon import uniform_sampling_applies
from raylab.integrators.common import scene_features
from raylab.materials import params as P
from raylab.materials.bsdf import mat_has_nondelta, mat_is_delta
from raylab.scene.arrays import (LOBE_DELTA, LOBE_DELTA_REFLECTION, LOBE_DELTA_TRANSMISSION, LOBE_DIFFUSE,
                                 LOBE_GLOSSY, LOBE_NONDELTA, LOBE_TRANSMISSION, MAT_CONDUCTOR, MAT_DIELECTRIC,
                                 MAT_DIFFUSE, MAT_LECTURE, MAT_NPARAM, MAT_PHONG, MAT_PLASTIC, MAT_ROUGHCONDUCTOR,
                                 MAT_THINDIELECTRIC, material_lobes)
from raylab.scene.builder import Scene
from raylab.testing.scenes import material_scene

D, G, R, T = LOBE_DIFFUSE, LOBE_GLOSSY, LOBE_DELTA_REFLECTION, LOBE_DELTA_TRANSMISSION

CASES = [
    ("diffuse", P.diffuse(0.5), D),
    ("black diffuse", P.diffuse(0.0), D),
    ("phong", P.phong(0.5, 0.2, 30.0), D | G),
    ("phong without kd", P.phong(0.0, 0.3, 10.0), G),
    ("phong without ks", P.phong(0.5, 0.0, 10.0), D | G),
    ("conductor", P.conductor(0.9), R),
    ("roughconductor", P.roughconductor(0.2), G),
    ("dielectric", P.dielectric(1.5), R | T),
    ("thindielectric", P.thindielectric(1.5), R | T),
    ("plastic", P.plastic(0.5), D | R),
    ("black plastic", P.plastic(0.0), R),
    ("lecture kd", P.lecture(0.5), D),
    ("lecture mirror", P.lecture(0.3, 0.5, 0.0), D | R),
    ("lecture phong", P.lecture(0.3, 0.5, 20.0), D | G),
    ("lecture glass", P.lecture(0.0, 0.2, 0.0, 0.7, 1.5), R | T),
    ("lecture kt only", P.lecture(0.0, 0.0, 20.0, 0.7, 1.5), T),
    ("lecture glossy glass", P.lecture(0.1, 0.2, 20.0, 0.6, 1.5), D | G | T),
    ("lecture black", P.lecture(0.0), 0),
]


def test_flag_constants():
    assert len({D, G, R, T}) == 4 and (D | G | R | T) == 15
    assert LOBE_TRANSMISSION == T and LOBE_NONDELTA == D | G and LOBE_DELTA == R | T


@pytest.mark.parametrize("name,spec,expected", CASES, ids=[c[0] for c in CASES])
def test_material_lobes_per_type(name, spec, expected):
    assert material_lobes([spec.type], spec.params[None, :]).tolist() == [expected]


def test_material_lobes_vectorised_dtype_and_errors():
    specs = [c[1] for c in CASES]
    lobes = material_lobes([s.type for s in specs], np.stack([s.params for s in specs]))
    assert lobes.dtype == np.int32 and lobes.tolist() == [c[2] for c in CASES]
    assert material_scene(specs).mat_lobes.tolist() == lobes.tolist()
    with pytest.raises(ValueError, match="unknown material type 99"):
        material_lobes([99], np.zeros((1, MAT_NPARAM)))


def _legacy_is_delta(spec):
    """mat_is_delta before mat_lobes: read straight from the parameter columns."""
    t, p = spec.type, spec.params
    if t in (MAT_CONDUCTOR, MAT_DIELECTRIC, MAT_THINDIELECTRIC):
        return True
    if t == MAT_PLASTIC:
        return max(p[0:3]) <= 0.0
    if t == MAT_LECTURE:
        return max(p[0:3]) <= 0.0 and (p[6] <= 0.0 or max(p[3:6]) <= 0.0)
    return False


def _legacy_uniform(spec):
    t, p = spec.type, spec.params
    if t in (MAT_DIFFUSE, MAT_PHONG, MAT_ROUGHCONDUCTOR):
        return True
    if t == MAT_LECTURE:
        return not (p[6] <= 0.0 and max(p[3:6]) > 0.0) and not max(p[7:10]) > 0.0
    return False


def test_kernel_queries_match_the_parameter_logic():
    specs = [c[1] for c in CASES]
    sc = material_scene(specs)
    for m, (name, spec, _) in enumerate(CASES):
        assert mat_is_delta(sc, m) == _legacy_is_delta(spec), name
        assert mat_has_nondelta(sc, m) == (not _legacy_is_delta(spec)), name
        assert uniform_sampling_applies(sc, m) == _legacy_uniform(spec), name


@pytest.mark.parametrize("specs,delta,transmission,glossy", [
    ([P.diffuse(0.5)], False, False, False),
    ([P.diffuse(0.5), P.phong()], False, False, True),
    ([P.diffuse(0.5), P.plastic()], True, False, False),
    ([P.dielectric()], True, True, False),
    ([P.lecture(0.3, 0.5, 20.0)], False, False, True),
    ([P.lecture(0.3, 0.0, 0.0, 0.5)], True, True, False),
])
def test_scene_features_from_lobes(specs, delta, transmission, glossy):
    s = Scene("lobes")
    s.add_point_light((0.0, 5.0, 0.0), 1.0)
    s.look_at((0.0, 0.0, -5.0), (0.0, 0.0, 5.0))
    for i, spec in enumerate(specs):
        s.add_sphere((3.0 * i, 0.0, 5.0), 1.0, spec)
    f = scene_features(s.freeze(check_camera=False))
    assert (f["has_delta_bsdfs"], f["has_transmission"], f["has_glossy"]) == (delta, transmission, glossy)
