"""The target marker in one frame (follower/perception/marker_detection.py, pure)."""

import math

import cv2
import numpy as np
import pytest

from follower.conventions import MEAS_BEARING, MEAS_RANGE, MEAS_STAMP, MEAS_VALID
from follower.markers import MarkerSpec
from follower.perception.detection import Detection, DetectionResult
from follower.perception.marker_detection import (
    FRAME_CORNERS,
    FRAME_DETECT_TIME,
    FRAME_MARKER_ID,
    FRAME_RESULT_SIZE,
    FRAME_SCORE,
    MarkerDetectorParams,
    detect_frame,
    no_detection,
    select_target,
)
from follower.sensors.camera import CameraParams, camera_matrix

K = camera_matrix(CameraParams())
FX = K[0, 0]


def _square(centre_x_px: float, side_px: float) -> np.ndarray:
    """A fronto-parallel square (TL, TR, BR, BL) centred on the image row of the axis."""
    cx, cy, h = centre_x_px, K[1, 2], side_px / 2.0
    return np.array([[cx - h, cy - h], [cx + h, cy - h], [cx + h, cy + h], [cx - h, cy + h]])


class _Fixed:
    """A detector that returns the same detections whatever the image."""

    def __init__(self, *detections, time_s=0.004):
        self.result = DetectionResult(list(detections), time_s=time_s)

    def detect(self, image):
        return self.result


def test_frame_result_layout():
    assert FRAME_RESULT_SIZE == 15
    assert (FRAME_CORNERS.start, FRAME_CORNERS.stop) == (4, 12)
    assert (FRAME_MARKER_ID, FRAME_SCORE, FRAME_DETECT_TIME) == (12, 13, 14)
    empty = no_detection(2.5)
    assert empty[MEAS_STAMP] == 2.5 and empty[FRAME_MARKER_ID] == -1.0
    assert np.count_nonzero(empty) == 2


def test_select_target_keeps_the_id_then_the_best_score():
    params = MarkerDetectorParams(marker=MarkerSpec(aruco_id=4))
    other = Detection(_square(200, 40), marker_id=7, score=1.0)
    weak = Detection(_square(300, 40), marker_id=4, score=0.5)
    strong = Detection(_square(100, 40), marker_id=4, score=0.9)
    assert select_target(DetectionResult([other, weak, strong]), params) is strong
    assert select_target(DetectionResult([other]), params) is None
    correlation = MarkerDetectorParams(detector="correlation")
    assert select_target(DetectionResult([weak, other]), correlation) is other


def test_detect_frame_measures_the_target():
    params = MarkerDetectorParams(marker=MarkerSpec(aruco_id=0, size_m=0.10))
    side_px = FX * 0.10 / 2.0  # 2 m away
    u = K[0, 2] - 40.0  # left of the axis: positive bearing
    detector = _Fixed(Detection(_square(u, side_px), marker_id=0, score=1.0), time_s=0.004)
    dut = detect_frame(np.zeros((512, 512, 4), np.uint8), 1.5, detector=detector,
                       params=params, camera_matrix=K)
    assert dut.shape == (FRAME_RESULT_SIZE,)
    assert dut[MEAS_VALID] == 1.0 and dut[MEAS_STAMP] == 1.5
    bearing = math.atan2(40.0, FX)
    np.testing.assert_allclose(dut[MEAS_BEARING], bearing, atol=1e-3)
    np.testing.assert_allclose(dut[MEAS_RANGE], 2.0 / math.cos(bearing), rtol=1e-3)
    np.testing.assert_allclose(dut[FRAME_CORNERS], _square(u, side_px).ravel())
    assert (dut[FRAME_MARKER_ID], dut[FRAME_SCORE], dut[FRAME_DETECT_TIME]) == (0.0, 1.0, 0.004)


def test_detect_frame_drops_far_and_non_finite_detections():
    params = MarkerDetectorParams(max_range_m=1.0)
    far = _Fixed(Detection(_square(K[0, 2], FX * 0.10 / 2.0), marker_id=0))  # 2 m
    dut = detect_frame(np.zeros((8, 8), np.uint8), 0.3, detector=far, params=params,
                       camera_matrix=K)
    assert dut[MEAS_VALID] == 0.0 and dut[MEAS_RANGE] == 0.0 and dut[MEAS_BEARING] == 0.0
    assert np.all(dut[FRAME_CORNERS] == 0.0) and dut[FRAME_MARKER_ID] == -1.0
    assert dut[FRAME_DETECT_TIME] > 0.0  # the detector did run
    for corners, score in ((np.full((4, 2), np.nan), 1.0), (_square(K[0, 2], 40.0), np.nan)):
        broken = _Fixed(Detection(corners, marker_id=0, score=score))
        dut = detect_frame(np.zeros((8, 8), np.uint8), 0.3, detector=broken,
                           params=MarkerDetectorParams(), camera_matrix=K)
        assert np.all(np.isfinite(dut)) and dut[MEAS_VALID] == 0.0
        np.testing.assert_array_equal(dut[:FRAME_DETECT_TIME], no_detection(0.3)[:-1])


@pytest.mark.parametrize("change, field", [({"detector": "sift"}, "detector"),
                                           ({"measurement": "magic"}, "measurement"),
                                           ({"rate_hz": 0.0}, "rate_hz"),
                                           ({"max_range_m": -1.0}, "max_range_m"),
                                           ({"marker": MarkerSpec(size_m=0.0)}, "size_m")])
def test_validate_names_the_field(change, field):
    with pytest.raises(ValueError, match=field):
        MarkerDetectorParams(**change).validate()


def test_an_aruco_detector_needs_an_aruco_marker(tmp_path):
    picture = tmp_path / "logo.png"
    cv2.imwrite(str(picture), np.zeros((16, 16), np.uint8))
    with pytest.raises(ValueError, match="template_image"):
        MarkerDetectorParams(marker=MarkerSpec(template_image=str(picture))).validate()
    MarkerDetectorParams(detector="correlation",
                         marker=MarkerSpec(template_image=str(picture))).validate()
