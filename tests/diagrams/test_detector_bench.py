"""The detector bench on a tiny sweep (diagrams/detector_bench.py)."""

import json

import numpy as np

from diagrams.detector_bench import BenchParams, max_limit, run_bench, stable_limit


def test_limits_closed_form():
    values = [1.0, 2.0, 3.0, 4.0, 5.0]
    rates = [1.0, 1.0, 0.9, 1.0, 0.2]
    assert stable_limit(values, rates, 0.95) == 2.0
    assert max_limit(values, rates) == 5.0
    assert np.isnan(max_limit(values, [0.0] * 5))


def test_tiny_bench_writes_table(tmp_path):
    params = BenchParams(distances_m=[1.0, 2.0, 12.0], yaws_deg=[0.0, 30.0, 89.0],
                         frames_per_pose=2, seed=3)
    results = run_bench(params, tmp_path)
    saved = json.loads((tmp_path / "results.json").read_text())
    for name in ("aruco", "correlation"):
        r = saved["detectors"][name]
        # Near and frontal is always seen; 12 m (2.4 px) and 89 deg never.
        assert r["distance_rates"] == [1.0, 1.0, 0.0]
        assert r["yaw_rates"][0] == 1.0 and r["yaw_rates"][2] == 0.0
        assert r["stable_distance_m"] == 2.0 and r["max_distance_m"] == 2.0
        assert 0.0 < r["ms_per_frame"] < 50.0
    assert results["render_ms_per_frame"] > 0.0
    table = (tmp_path / "table.md").read_text()
    assert "| stable distance [m] | 3.50 |" in table and "| 5.40 |" in table
    assert (tmp_path / "detection_rate.png").stat().st_size > 1000
