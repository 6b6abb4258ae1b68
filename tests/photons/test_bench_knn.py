"""``raylab bench-knn`` end to end on a small photon set."""
import json

from raylab.cli import main


def test_bench_knn_passes_its_options_through(capsys, tmp_path):
    out = tmp_path / "knn.json"
    assert main(["bench-knn", "--points", "3000", "--queries", "300", "--k", "20", "--reps", "1",
                 "--json", str(out)]) == 0
    r = json.loads(out.read_text())
    assert r["points"] == 3000 and r["k"] == 20 and r["knn_qps"] > 0 and r["ckdtree_qps"] > 0
    assert {name: x["bytes"] for name, x in r["layouts"].items()} == {"float32": 40, "jensen20": 20, "normal24": 24}
    assert "cKDTree" in capsys.readouterr().out
