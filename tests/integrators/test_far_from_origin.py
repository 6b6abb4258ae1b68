"""The Cornell box scaled by 1e-5 … 1e3 and moved up to 1e7 from the origin renders like the unit one.

Failures this guards (issue 13): shadow rays towards an area light hit the light's own
triangles far from the origin when their end is only shortened relative to their length (16 %
too dark with pt-nee / pt-mis; fixed by ``raylab.lights.sample.shadow_ray_tmax``); photons
stored in float32 world coordinates collapse onto a few float32 points there (22 % too dark with
pm / sppm; fixed by storing them relative to the scene's centre); light sub-paths whose Russian
roulette depended on the light's power, so on the scene's scale (lt 1.4 % and bdpt 0.5 % low
at scale 1e-3; fixed by rouletting on the throughput since the emission,
``raylab.integrators.subpath.random_walk``). The grid is
``raylab.bench.precision``; ``benchmarks/bench_precision.py`` prints all of it.
"""
import pytest

from raylab.bench.precision import OFFSETS, SCALES, precision_grid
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
    but pt-uniform (+2.8 %) and bdpt / pt-lt (−3.3 % / −3.9 % at 1e-5 × 1e7, −3 % in every seed
    tried: a bias of BDPT's MIS weights there, README)."""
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
