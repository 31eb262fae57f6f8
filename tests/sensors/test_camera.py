"""Camera parameters, intrinsics and a rendered frame (follower/sensors/camera.py)."""

import math

import cv2
import numpy as np
import pytest

from follower.sensors.camera import CameraParams, intrinsics


def test_intrinsics_closed_form():
    fx, fy, cx, cy = intrinsics(CameraParams(width_px=512, height_px=384,
                                             horizontal_fov_deg=60.0))
    np.testing.assert_allclose(fx, 256.0 / math.tan(math.radians(30.0)))
    np.testing.assert_allclose([fy, cx, cy], [fx, 255.5, 191.5])
    # Thesis eq. 3.6 inverted: 2 atan(w / 2f) is the field of view.
    np.testing.assert_allclose(2.0 * math.degrees(math.atan(256.0 / fx)), 60.0)


@pytest.mark.parametrize("field, value", [("width_px", 3), ("horizontal_fov_deg", 0.0),
                                          ("rate_hz", 0.0), ("near_clip_m", 100.0),
                                          ("ambient", 2.0)])
def test_bad_params_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        intrinsics(CameraParams(**{field: value}))


def test_rendered_marker_lands_where_the_pinhole_model_says():
    from diagrams.detector_bench import build, marker_pose_in_world

    bench = build()
    bench.set_marker_pose(marker_pose_in_world(1.5, 0.0, 0.2))
    rgba = bench.render_rgba()
    assert rgba.shape == (512, 512, 4)
    gray = cv2.cvtColor(rgba, cv2.COLOR_RGBA2GRAY)
    # Lit: the floor is not black and the marker's white quiet zone is bright.
    assert gray[500, 256] > 40
    fx, _, cx, cy = intrinsics(CameraParams())
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(
        cv2.aruco.DICT_4X4_50))
    corners, ids, _ = detector.detectMarkers(gray)
    assert ids is not None and ids.ravel().tolist() == [0]
    centre = corners[0].reshape(4, 2).mean(axis=0)
    # Marker 0.2 m to the left (image left), 0.1 m above the optical axis.
    np.testing.assert_allclose(centre, [cx - fx * 0.2 / 1.5, cy - fx * 0.1 / 1.5], atol=0.8)
    side = np.linalg.norm(corners[0][0, 1] - corners[0][0, 0])
    np.testing.assert_allclose(side, fx * 0.1 / 1.5, rtol=0.04)
