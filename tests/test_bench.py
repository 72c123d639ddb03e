"""The benchmark command runs and writes its JSON and picture (the benchmarks themselves are not tests)."""

import json

import numpy as np

from cartilage_contact import bench


def test_bench_quick_writes_json_and_png(tmp_path):
    assert bench.main(["hertz", "cylinder"], str(tmp_path), quick=True) == 0
    hertz = json.loads((tmp_path / "hertz.json").read_text())["results"]["paper elements, mesh"]
    assert len(hertz) == 2 and all(np.isfinite(r["error"]) and r["wall_s"] > 0 for r in hertz)
    cyl = json.loads((tmp_path / "cylinder.json").read_text())["results"]
    assert cyl["steps"] == 63 and cyl["phases_s"]["linear_solve"] > 0
    for name in ("hertz", "cylinder"):
        assert (tmp_path / f"{name}.png").stat().st_size > 10000
