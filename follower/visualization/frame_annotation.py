"""The robot's-eye frame with the detection drawn (pure OpenCV/numpy).

:func:`annotate_frame` turns the camera's RGBA frame and the detector's result for it (the
layout of :mod:`follower.perception.marker_detection`) into the BGR image a video writer
takes: the detected quad (its first corner, the printed marker's top-left, marked), the id
(ArUco) or the correlation score, the range and bearing (positive left) beside it, and a
banner with the time and the track status in the overlays' status colour.
"""

import math

import cv2
import numpy as np

from follower.conventions import MEAS_BEARING, MEAS_RANGE, MEAS_VALID, TrackStatus
from follower.perception.marker_detection import (
    FRAME_CORNERS,
    FRAME_MARKER_ID,
    FRAME_MEASUREMENT,
    FRAME_SCORE,
)
from follower.visualization.overlay_geometry import status_rgba

QUAD_BGR = (0, 220, 0)
TEXT_BGR = (255, 255, 255)


def status_bgr(status: float) -> tuple[int, int, int]:
    """The overlays' status colour (:data:`~follower.visualization.overlay_geometry.
    STATUS_RGBA`) as an OpenCV BGR triple."""
    r, g, b, _ = status_rgba(status)
    return int(255 * b), int(255 * g), int(255 * r)


def status_name(status: float) -> str:
    try:
        return TrackStatus(int(round(float(status)))).name.lower()
    except ValueError:
        return f"status {status:g}"


def _text(image, text: str, origin, scale: float, colour, thickness: int = 1) -> None:
    """Text with a dark outline, readable on any background."""
    x, y = int(origin[0]), int(origin[1])
    cv2.putText(image, text, (x, y), cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0),
                thickness + 2, cv2.LINE_AA)
    cv2.putText(image, text, (x, y), cv2.FONT_HERSHEY_SIMPLEX, scale, colour, thickness,
                cv2.LINE_AA)


def detection_label(frame_result) -> str:
    """``id 0`` (ArUco) or ``r 0.93`` (correlation score), then range and bearing."""
    result = np.asarray(frame_result, dtype=float)
    measurement = result[FRAME_MEASUREMENT]
    marker_id = int(round(result[FRAME_MARKER_ID]))
    who = f"id {marker_id}" if marker_id >= 0 else f"r {result[FRAME_SCORE]:.2f}"
    return (f"{who}  {measurement[MEAS_RANGE]:.2f} m  "
            f"{math.degrees(measurement[MEAS_BEARING]):+.1f} deg")


def annotate_frame(rgba, frame_result, *, time_s: float, status: float) -> np.ndarray:
    """The frame as BGR ``(H, W, 3)`` uint8 with the detection and the status drawn.

    Args:
        rgba: the camera frame ``(H, W, 4)`` uint8 (an ``ImageRgba8U``'s data).
        frame_result: the detector's result for it (``detect_frame``'s vector).
        time_s: the frame's time [s].
        status: the track status after this frame (a ``TrackStatus`` value).
    """
    image = cv2.cvtColor(np.asarray(rgba)[:, :, :4], cv2.COLOR_RGBA2BGR)
    h, w = image.shape[:2]
    scale = max(0.35, w / 1000.0)
    result = np.asarray(frame_result, dtype=float)
    banner = f"t {time_s:6.2f} s  track: {status_name(status)}"
    cv2.rectangle(image, (0, 0), (w, int(28 * scale / 0.5)), (0, 0, 0), -1)
    _text(image, banner, (8, int(20 * scale / 0.5)), scale, status_bgr(status))
    if result[FRAME_MEASUREMENT][MEAS_VALID] > 0.5:
        quad = result[FRAME_CORNERS].reshape(4, 2)
        pts = np.round(quad).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(image, [pts], True, QUAD_BGR, 2, cv2.LINE_AA)
        cv2.circle(image, tuple(int(v) for v in np.round(quad[0])), 4, (0, 0, 255), -1,
                   cv2.LINE_AA)
        top = quad[np.argmin(quad[:, 1])]
        anchor = (min(max(4, top[0] - 40), w - 200), max(int(44 * scale / 0.5), top[1] - 10))
        _text(image, detection_label(result), anchor, scale, QUAD_BGR)
    else:
        _text(image, "no detection", (8, h - 12), scale, (0, 200, 255))
    return image
