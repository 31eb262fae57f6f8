"""The robot's-eye frame: BGR, the quad on the detected corners, the status banner."""

import numpy as np

from follower.conventions import TrackStatus
from follower.perception.marker_detection import (
    FRAME_CORNERS,
    FRAME_MARKER_ID,
    FRAME_MEASUREMENT,
    FRAME_RESULT_SIZE,
    FRAME_SCORE,
)
from follower.visualization.frame_annotation import (
    QUAD_BGR,
    annotate_frame,
    detection_label,
    status_bgr,
)

CORNERS = np.array([[200.0, 220.0], [300.0, 220.0], [300.0, 320.0], [200.0, 320.0]])


def frame_result(valid=True, marker_id=3.0, score=1.0):
    result = np.zeros(FRAME_RESULT_SIZE)
    result[FRAME_MEASUREMENT] = [1.0 if valid else 0.0, 1.25, 0.1, 2.0]
    result[FRAME_CORNERS] = CORNERS.ravel() if valid else 0.0
    result[FRAME_MARKER_ID], result[FRAME_SCORE] = marker_id, score
    return result


def test_the_quad_is_drawn_on_the_detected_corners_and_the_frame_is_bgr():
    rgba = np.zeros((480, 640, 4), np.uint8)
    rgba[:, :, 0] = 200  # a red frame: blue in BGR's last channel
    out = annotate_frame(rgba, frame_result(), time_s=2.0, status=TrackStatus.TRACKING)
    assert out.shape == (480, 640, 3) and out.dtype == np.uint8
    np.testing.assert_array_equal(out[470, 5], [0, 0, 200])
    # The four edges' midpoints are quad-coloured; the quad's inside is untouched.
    for a, b in zip(CORNERS, np.roll(CORNERS, -1, axis=0), strict=True):
        x, y = np.round(0.5 * (a + b)).astype(int)
        np.testing.assert_array_equal(out[y, x], QUAD_BGR)
    np.testing.assert_array_equal(out[270, 250], [0, 0, 200])
    # The banner is in the status colour somewhere along its text.
    banner = out[:30].reshape(-1, 3)
    assert np.any(np.all(banner == status_bgr(TrackStatus.TRACKING), axis=1))


def test_no_detection_draws_no_quad():
    rgba = np.full((200, 200, 4), 90, np.uint8)
    out = annotate_frame(rgba, frame_result(valid=False), time_s=0.0, status=TrackStatus.LOST)
    assert not np.any(np.all(out == QUAD_BGR, axis=2))
    assert np.any(np.all(out[:30] == status_bgr(TrackStatus.LOST), axis=2))


def test_label_names_the_id_or_the_score():
    assert detection_label(frame_result(marker_id=0.0)).startswith("id 0  1.25 m  +5.7 deg")
    assert detection_label(frame_result(marker_id=-1.0, score=0.876)).startswith("r 0.88")
