"""The Cornell box scaled by 1e-5 … 1e3 and moved up to 1e7 from the origin renders like the unit one.

Failures this guards (issue 13): shadow rays towards an area light hit the light's own
triangles far from the origin when their end is only shortened relative to their length (16 %
too dark with pt-nee / pt-mis; fixed by ``raylab.lights.sample.shadow_ray_tmax``); photons
stored in float32 world coordinates collapse onto a few float32 points there (22 % too dark with
pm / sppm; fixed by storing them relative to the scene's centre); light sub-paths whose Russian
roulette depended on the light's power, so on the scene's scale (lt 1.4 % and bdpt 0.5 % low
at scale 1e-3; fixed by rouletting on the throughput since the emission,
``raylab.integrators.subpath.random_walk``); BDPT's densities taken from its rays' directions,
which leave offset origins, instead of from the vertex positions (bdpt and pt-lt 3 % dark at
1e-5 × 1e7: the MIS weights did not sum to one). The grid is
``raylab.bench.precision``; ``benchmarks/bench_precision.py`` prints all of it.
"""
import math

import numpy as np
import pytest

from raylab.bench.precision import OFFSETS, SCALES, precision_grid, scaled_cbox
from raylab.bench.suite import radiance_integrators
from tests.conftest import SHARED

SCENES = SHARED / "scenes"


# the grid's extreme row and column (the whole grid is benchmarks/bench_precision.py): the smallest
# scale at every offset, every scale at the largest offset
EDGE_CELLS = sorted({(1e-5, o) for o in OFFSETS} | {(s, 1e7) for s in SCALES})



@pytest.mark.parametrize("integrator", radiance_integrators())
def test_precision_grid_edges_render_like_the_unit_box(tmp_path, integrator):
    """Every method, on the scale × offset grid's edges, like the unit box at the same seed.

    Scale alone (offset 0) changes nothing but rounding: within 0.1 % (measured ≤ 0.01 %). Far from the origin the renders share
    their random numbers but rounding flips decisions, so the bound is the noise: within 5
    standard errors of the ratio (``ratio_se``, which treats the two renders as independent: an
    upper bound, so a correct method fails with probability < 6e-7 per cell), about 12 % at 64
    spp — the failures this guards were 16–22 %. Measured far away: within 0.9 % for every method
    but pt-uniform (+2.8 %); bdpt and pt-lt were 3 % dark at 1e-5 × 1e7 in every seed tried
    until their densities followed the vertex positions (now +0.7 % / +0.5 %,
    ``test_subpath_densities_follow_the_vertex_positions``)."""
    if not (SCENES / "cbox.xml").exists():
        pytest.skip("the shared scenes are absent")
    grid = precision_grid([integrator], size=32, spp=64, seed=1, src=SCENES / "cbox.xml", cells=EDGE_CELLS)
    bad = {k: (round(r, 5), round(se, 5)) for k, (r, se) in grid[integrator].items()
           if not abs(r - 1.0) < (1e-3 if k[1] == 0.0 else 5.0 * se)}
    assert not bad, f"{integrator}: image mean / unit box's (ratio, se) out of bounds at {bad}"


def test_light_tracing_is_scale_invariant():
    """lt on the box scaled by 1e-3 within 0.1 % of the unit box (it was 1.4 % dark when the
    roulette followed the light's power)."""
    if not (SCENES / "cbox.xml").exists():
        pytest.skip("the shared scenes are absent")
    r, _ = precision_grid(["lt"], size=32, spp=64, seed=1, src=SCENES / "cbox.xml", cells=[(1e-3, 0.0)])["lt"][(1e-3, 0.0)]
    assert abs(r - 1.0) < 1e-3, r


def test_subpath_densities_follow_the_vertex_positions(tmp_path):
    """On the box at 1e-5 × 1e7, where a ray's offset origin is 2.4 % of the box, every density a
    light sub-path stores is the one recomputed from its vertex positions (to 1e-7), as every
    BDPT strategy computes it; with the rays' own directions they differed by up to tens of
    per cent, and the MIS weights made BDPT 3 % dark there."""
    if not (SCENES / "cbox.xml").exists():
        pytest.skip("the shared scenes are absent")
    from raylab.core.vec import normalize, sub
    from raylab.integrators.subpath import (DELTA, EM, MAT, NF, NG, NI, NS, P, PDF_FWD, PDF_REV, TYPE, V_LIGHT,
                                            V_SURFACE, WO, convert_density, light_subpath)
    from raylab.lights.sample import emission_pdf
    from raylab.materials.bsdf import bsdf_pdf
    from raylab.sampling.sampler import make_sampler
    from raylab.sampling.streams import LIGHT_DIM0
    from raylab.scene import load

    scene = load(scaled_cbox(tmp_path, 1e-5, 1e7, SCENES / "cbox.xml")).arrays
    smp = make_sampler("independent", seed=4)
    g3 = lambda a, i, k: tuple(float(x) for x in a[i, k:k + 3])        # noqa: E731
    checked = 0
    for index in range(200):
        vf, vi = np.zeros((8, NF)), np.zeros((8, NI), dtype=np.int64)
        n = light_subpath(scene, smp, 1, index, LIGHT_DIM0, vf, vi, 8, 3)[0]
        for i in range(1, n):
            q = i - 1
            if vi[i, TYPE] != V_SURFACE or vi[q, DELTA]:
                continue
            w = normalize(sub(g3(vf, i, P), g3(vf, q, P)))
            assert np.allclose(vf[i, WO:WO + 3], [-c for c in w], rtol=0, atol=1e-12)
            if vi[q, TYPE] == V_LIGHT:
                pdf_w = emission_pdf(scene, vi[q, EM], g3(vf, q, P), g3(vf, q, NG), w)[1]
            else:
                args = (g3(vf, q, NG), g3(vf, q, NS))
                pdf_w = bsdf_pdf(scene, vi[q, MAT], g3(vf, q, WO), w, *args)
                rev = convert_density(scene, bsdf_pdf(scene, vi[q, MAT], w, g3(vf, q, WO), *args), g3(vf, q, P),
                                      vf, vi, q - 1)
                assert math.isclose(vf[q - 1, PDF_REV], rev, rel_tol=1e-7), (index, i)
            fwd = convert_density(scene, pdf_w, g3(vf, q, P), vf, vi, i)
            assert math.isclose(vf[i, PDF_FWD], fwd, rel_tol=1e-7), (index, i)
            checked += 1
    assert checked > 200
