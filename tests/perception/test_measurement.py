"""Range and bearing (follower/perception/measurement.py)."""

import math

import cv2
import numpy as np
import pytest

from follower.markers import MarkerSpec, marker_core_image
from follower.perception.aruco import ArucoMarkerDetector
from follower.perception.correlation import CorrelationDetector
from follower.perception.measurement import (
    exact_bearing,
    exact_range_bearing,
    marker_object_points,
    range_bearing,
    thesis_range_bearing,
)
from follower.sensors.camera import CameraParams, camera_matrix

K = camera_matrix(CameraParams())


def _project(rvec, tvec, size_m=0.1):
    pts, _ = cv2.projectPoints(marker_object_points(size_m), np.asarray(rvec, float),
                               np.asarray(tvec, float), K, np.zeros(5))
    return pts.reshape(4, 2)


def test_thesis_formulas_closed_form():
    fx, w = K[0, 0], 512
    corners = np.array([[100.0, 200.0], [120.0, 200.0], [120.0, 225.0], [100.0, 225.0]])
    dut = thesis_range_bearing(corners, 0.1, fx, w)
    np.testing.assert_allclose(dut.range_m, fx * 0.1 / 20.0)
    app = 2.0 * math.atan(w / (2.0 * fx)) / w
    np.testing.assert_allclose(dut.bearing_rad, (256.0 - 110.0) * app)
    assert dut.bearing_rad > 0.0  # left of centre = positive


@pytest.mark.parametrize("x, z, yaw_deg", [(0.3, 2.0, 0.0), (-0.5, 3.0, 40.0),
                                           (0.0, 1.0, -60.0)])
def test_exact_recovers_synthetic_pose(x, z, yaw_deg):
    # Marker facing the camera (z_M towards -z_C, y_M up = -y_C), yawed about y_C.
    R_facing = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    R = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]) @ R_facing
    rvec, _ = cv2.Rodrigues(R)
    corners = _project(rvec, [x, -0.1, z])
    dut = exact_range_bearing(corners, 0.1, K)
    np.testing.assert_allclose(dut.range_m, math.hypot(x, z), rtol=1e-6)
    np.testing.assert_allclose(dut.bearing_rad, math.atan2(-x, z), atol=1e-8)
    np.testing.assert_allclose(exact_bearing(corners, K[0, 0], K[0, 2]),
                               math.atan2(-x, z), atol=1e-8)


def test_degenerate_quads_rejected():
    line = np.array([[10.0, 10.0], [20.0, 10.0], [30.0, 10.0], [40.0, 10.0]])
    bowtie = np.array([[0.0, 0.0], [10.0, 10.0], [10.0, 0.0], [0.0, 10.0]])
    nan = np.full((4, 2), np.nan)
    for quad in (line, bowtie, nan):
        assert range_bearing(quad, 0.1, K, 512, "exact") is None
        assert range_bearing(quad, 0.1, K, 512, "thesis") is None
    with pytest.raises(ValueError, match="method"):
        range_bearing(line, 0.1, K, 512, "magic")


def test_rendered_frames_within_targets(bench):
    from diagrams.detector_bench import marker_pose_in_world

    detectors = [ArucoMarkerDetector(),
                 CorrelationDetector(marker_core_image(MarkerSpec()))]
    rng = np.random.default_rng(7)
    checked = 0
    for distance in (0.7, 1.0, 1.5, 2.0, 2.5, 3.0):
        lateral = rng.uniform(-0.25, 0.25) * distance
        yaw = np.radians(rng.uniform(-30.0, 30.0))
        bench.set_marker_pose(marker_pose_in_world(distance, yaw, lateral))
        rgba = bench.render_rgba()
        true_range = math.hypot(distance, lateral)
        true_bearing = math.atan2(lateral, distance)
        for detector in detectors:
            found = detector.detect(rgba).detections
            assert found, (distance, type(detector).__name__)
            m = range_bearing(found[0].corners, 0.1, K, 512, "exact")
            assert abs(m.range_m - true_range) / true_range < 0.03, (distance, m)
            assert abs(math.degrees(m.bearing_rad - true_bearing)) < 0.5
            checked += 1
    assert checked == 12


@pytest.mark.parametrize("method", ["exact", "thesis"])
@pytest.mark.parametrize("distance_m", [0.8, 2.5, 6.0])
def test_marker_on_optical_axis_reads_bearing_zero(method, distance_m):
    # Facing the camera on the optical axis, above it (y_C < 0): image centre column cx.
    R_facing = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
    rvec, _ = cv2.Rodrigues(R_facing)
    corners = _project(rvec, [0.0, -0.1, distance_m])
    np.testing.assert_allclose(corners[:, 0].mean(), K[0, 2], atol=1e-9)
    dut = range_bearing(corners, 0.1, K, 512, method)
    np.testing.assert_allclose(dut.bearing_rad, 0.0, atol=1e-9)
    assert K[0, 2] != 256.0  # the principal point is not w / 2 (pixel centres at integers)
