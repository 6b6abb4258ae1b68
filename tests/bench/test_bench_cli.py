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
    assert by_spp[4] < by_spp[1]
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
    assert rows[0]["tris"] == 1280 and rows[0]["coherent_1t"] > 0 and rows[0]["random_1t"] > 0
    assert "Mrays/s" in capsys.readouterr().out
