"""The detector bench on a tiny sweep (diagrams/detector_bench.py)."""

import json

import numpy as np

from diagrams.detector_bench import (
    BenchParams,
    build,
    marker_pose_in_world,
    matches_truth,
    max_limit,
    project_corners,
    run_bench,
    score_frame,
    stable_limit,
    sweep,
)
from follower.markers import MarkerSpec
from follower.perception.detection import Detection, DetectionResult
from follower.sensors.camera import CameraParams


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
    for name in ("aruco", "correlation"):
        r = saved["detectors"][name]
        assert r["frames"] == 12 and 0 <= r["false_detection_frames"] <= r["false_detections"]
        assert (f"{r['false_detection_frames']} / 12" in table)
    assert (tmp_path / "detection_rate.png").stat().st_size > 1000


def test_true_corners_closed_form():
    # Facing the camera straight ahead at d: centred on the principal point's column,
    # 0.1 m above the optical axis, side f 0.1 / d.
    fx = 256.0 / np.tan(np.radians(30.0))
    for d in (1.0, 4.0):
        corners = project_corners(marker_pose_in_world(d), CameraParams(), 0.1)
        side = fx * 0.1 / d
        y_top = 255.5 - fx * 0.15 / d
        np.testing.assert_allclose(corners, [[255.5 - side / 2, y_top],
                                             [255.5 + side / 2, y_top],
                                             [255.5 + side / 2, y_top + side],
                                             [255.5 - side / 2, y_top + side]], atol=1e-9)


def test_matches_truth_centre_and_size():
    params = BenchParams()
    true = np.array([[100.0, 100.0], [108.0, 100.0], [108.0, 108.0], [100.0, 108.0]])
    assert matches_truth(true, true, params)
    assert matches_truth(true + [2.9, 0.0], true, params)      # within 3 px (side 8: 2 px)
    assert not matches_truth(true + [3.1, 0.0], true, params)
    big = 4.0 * (true - 100.0) + 100.0                           # side 32: 8 px tolerance
    assert matches_truth(big + [7.9, 0.0], big, params)
    assert not matches_truth(big + [8.1, 0.0], big, params)
    centre = true.mean(axis=0)
    quiet_zone = 1.4 * (true - centre) + centre                   # the outline 0.14 / 0.10
    assert not matches_truth(quiet_zone, true, params)
    assert matches_truth(1.2 * (true - centre) + centre, true, params)
    assert not matches_truth(np.full((4, 2), np.nan), true, params)


class _Fixed:
    """A fake detector that always reports the same quad."""

    def __init__(self, corners, marker_id=-1):
        self.corners = np.asarray(corners, float)
        self.marker_id = marker_id

    def detect(self, frame):
        return DetectionResult(detections=[Detection(self.corners.copy(), self.marker_id)],
                               time_s=1e-3)


def test_sweep_counts_false_detections(tmp_path):
    params = BenchParams(distances_m=[2.0], yaws_deg=[0.0], yaw_sweep_distance_m=2.0,
                         frames_per_pose=2, seed=1)
    wrong = [[10.0, 10.0], [30.0, 10.0], [30.0, 30.0], [10.0, 30.0]]  # a corner, not the marker
    right = project_corners(marker_pose_in_world(2.0), CameraParams(), 0.1)
    detectors = {"correlation": _Fixed(wrong), "aruco": _Fixed(right, marker_id=0)}
    bench = build(mesh_dir=tmp_path)
    dut = sweep(bench, params, MarkerSpec(), CameraParams(), detectors)["detectors"]
    assert dut["correlation"]["distance_rates"] == [0.0]
    assert dut["correlation"]["false_detections"] == 4          # 2 poses x 2 frames
    assert dut["correlation"]["false_detection_frames"] == 4
    assert dut["aruco"]["distance_rates"] == [1.0]              # jitter 1 cm: still matches
    assert dut["aruco"]["false_detections"] == 0
    # ArUco: another id anywhere is not a reported target; the target id elsewhere is false.
    other = DetectionResult(detections=[Detection(np.asarray(wrong), 5)])
    assert score_frame(other, "aruco", MarkerSpec(), right, params) == (False, 0)
    target = DetectionResult(detections=[Detection(np.asarray(wrong), 0),
                                         Detection(right.copy(), 0)])
    assert score_frame(target, "aruco", MarkerSpec(), right, params) == (True, 1)


def test_detectors_take_turns_running_first(tmp_path):
    """The first detector after a render runs slower: the order rotates every frame."""
    calls = []

    class _Logged(_Fixed):
        def __init__(self, name):
            super().__init__(np.zeros((4, 2)))
            self.name = name

        def detect(self, frame):
            calls.append(self.name)
            return super().detect(frame)

    params = BenchParams(distances_m=[2.0], yaws_deg=[0.0], frames_per_pose=2, seed=1)
    sweep(build(mesh_dir=tmp_path), params, MarkerSpec(), CameraParams(),
          {"correlation": _Logged("c"), "aruco": _Logged("a")})
    assert calls == ["c", "a", "a", "c", "c", "a", "a", "c"]
