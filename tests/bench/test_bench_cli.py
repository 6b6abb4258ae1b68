"""``raylab bench`` end to end on its smoke suite: every output file is written and sane."""
import json

import pytest

from raylab.cli import main


@pytest.mark.slow
def test_bench_smoke_suite_writes_table_and_plots(tmp_path, capsys, shared_dir):
    assert main(["bench", "--suite", "smoke", "--out", str(tmp_path), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "| cornell | pt-mis | spp=4 |" in out
    data = json.loads((tmp_path / "bench.json").read_text())
    points = data["points"]
    assert {p["budget"] for p in points} == {1, 4}
    assert all(p["relmse"] > 0 and p["time"] > 0 and p["samples"] > 0 for p in points)
    assert all(p["rays"] >= p["samples"] for p in points)     # at least the camera ray per sample
    by_spp = {p["budget"]: p["relmse"] for p in points}
    # an unbiased estimator's relMSE falls as 1/spp (plus the reference's own small floor): 4×
    # the samples give about a quarter of the error, not merely less
    assert 0.15 < by_spp[4] / by_spp[1] < 0.4, by_spp
    assert all(p["rays"] <= 2 * 64 * p["samples"] for p in points)     # bounded by max-depth paths
    for name in ("bench.csv", "bench_efficiency.md", "bench_cornell_error_vs_time.png", "bench_cornell_grid.png"):
        assert (tmp_path / name).stat().st_size > 0


def test_bench_rejects_missing_reference_file(tmp_path, capsys):
    rc = main(["bench", "--scene", "cornell", "--spp", "1", "--reference", str(tmp_path / "nope.exr"),
               "--out", str(tmp_path), "--quiet"])
    assert rc == 1
    assert "nope.exr" in capsys.readouterr().err


def test_bench_accel_passes_its_options_through(capsys, tmp_path):
    out = tmp_path / "rows.json"
    assert main(["bench-accel", "--sizes", "1280", "--threads", "1", "--width", "32", "--rays", "4096",
                 "--reps", "1", "--no-embree", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())
    r = rows[0]
    assert r["tris"] == 1280 and r["coherent_1t"] > 0 and r["random_1t"] > 0
    # the rays hit the icosphere as geometry says: coherent camera rays over a 32-pixel film
    # framing the sphere hit it with probability between its disc's share and 1
    assert 0.3 < r["coherent_hit"] <= 1.0, r
    # the build rate is the triangle count over the measured build time (the table's units)
    assert r["build_mtris_s"] == pytest.approx(r["tris"] / r["build_s"] / 1e6, rel=1e-6), r
    # throughputs are finite rates, not absurd (> 1e4 Mrays/s would mean no ray was traced)
    assert r["coherent_1t"] < 1e4 and r["random_1t"] < 1e4, r
    assert "Mrays/s" in capsys.readouterr().out
