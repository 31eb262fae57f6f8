"""The overlays' geometry: the 2-sigma ellipse, trail segments, the field of view, frames."""

import math

import numpy as np
import pytest

from follower.analysis.run_data import scene_to_world
from follower.conventions import TrackStatus
from follower.sensors.camera import CameraParams, intrinsics
from follower.visualization.overlay_geometry import (
    STATUS_RGBA,
    TrailBuffer,
    arrow_segments,
    covariance_ellipse,
    ellipse_points,
    estimate_segments,
    frustum,
    point_to_scene,
    pose_to_scene,
    status_rgba,
)


def test_ellipse_of_a_diagonal_covariance():
    a, b, angle = covariance_ellipse(np.diag([4.0, 1.0]), n_sigma=2.0)
    assert (a, b) == pytest.approx((4.0, 2.0))
    assert math.cos(angle) ** 2 == pytest.approx(1.0)


@pytest.mark.parametrize("theta", [0.3, -1.1, 2.0])
def test_ellipse_points_lie_on_the_n_sigma_contour(theta):
    R = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    C = R @ np.diag([0.09, 0.01]) @ R.T
    a, b, angle = covariance_ellipse(C, n_sigma=2.0)
    np.testing.assert_allclose([a, b], [0.6, 0.2])
    assert math.sin(2 * (angle - theta)) == pytest.approx(0.0, abs=1e-9)  # axis up to sign
    centre = np.array([3.0, -1.0])
    p = ellipse_points(centre, a, b, angle, num=40) - centre
    np.testing.assert_allclose(np.einsum("ij,jk,ik->i", p, np.linalg.inv(C), p), 4.0)
    np.testing.assert_allclose(p[0], p[-1])  # closed


def test_a_degenerate_covariance_draws_a_point_not_nan():
    assert covariance_ellipse(np.full((2, 2), np.nan)) == (0.0, 0.0, 0.0)
    a, b, _ = covariance_ellipse([[1.0, 0.0], [0.0, -1e-12]])
    assert a == pytest.approx(2.0) and b == 0.0
    start, end = estimate_segments([1.0, 2.0], np.eye(2) * 0.01, cross_m=0.1, num=16)
    assert start.shape == end.shape == (18, 2)
    np.testing.assert_allclose(0.5 * (start[-2:] + end[-2:]), [[1.0, 2.0], [1.0, 2.0]])


def test_scene_frame_is_the_inverse_of_the_analysis_transform():
    X_SW = (2.0, -1.0, 0.7)
    meta = {"world_frame_in_scene": {"x_m": 2.0, "y_m": -1.0, "yaw_rad": 0.7}}
    p_W = np.array([[0.5, 3.0], [-2.0, 1.0]])
    np.testing.assert_allclose(scene_to_world(meta, point_to_scene(X_SW, p_W)), p_W)
    np.testing.assert_allclose(pose_to_scene(X_SW, [0.0, 0.0, 0.1]), [2.0, -1.0, 0.8])


def test_trail_segments_are_contiguous_and_keep_every_spaced_point():
    trail = TrailBuffer(min_spacing_m=0.1, segment_s=0.5)
    segments = []
    t = np.arange(0.0, 3.01, 0.05)
    for time_s in t:
        x = 0.0 if time_s < 1.0 else time_s - 1.0  # stands 1 s, then walks 1 m/s
        segment = trail.add(time_s, [x, 0.5 * x])
        if segment is not None:
            segments.append(segment)
    assert len(segments) >= 3
    for first, second in zip(segments[:-1], segments[1:], strict=True):
        np.testing.assert_array_equal(first[-1], second[0])  # no gaps
    joined = np.vstack([segments[0]] + [s[1:] for s in segments[1:]])
    steps = np.linalg.norm(np.diff(joined, axis=0), axis=1)
    assert np.all(steps >= 0.1 - 1e-9)  # standing still adds nothing
    np.testing.assert_allclose(joined[:, 1], 0.5 * joined[:, 0])


def test_frustum_corners_are_the_image_corners():
    camera = CameraParams(width_px=640, height_px=480, horizontal_fov_deg=70.0)
    vertices, faces = frustum(math.radians(70.0), 480 / 640, 2.0)
    fx, fy, cx, cy = intrinsics(camera)
    u = fx * vertices[1:, 0] / vertices[1:, 2] + cx
    v = fy * vertices[1:, 1] / vertices[1:, 2] + cy
    # top-left, top-right, bottom-right, bottom-left: the image's outer edges
    np.testing.assert_allclose(u, [-0.5, 639.5, 639.5, -0.5], atol=1e-9)
    np.testing.assert_allclose(v, [-0.5, -0.5, 479.5, 479.5], atol=1e-9)
    assert faces.shape == (4, 3) and set(faces[:, 0]) == {0}


def test_arrow_points_along_the_direction_positive_left():
    start, end = arrow_segments(math.pi / 2, 0.8)
    np.testing.assert_allclose(end[0], [0.0, 0.8], atol=1e-12)
    np.testing.assert_allclose(start[1:], [[0.0, 0.8]] * 2, atol=1e-12)
    assert np.all(end[1:, 1] < 0.8)


def test_status_colours():
    assert status_rgba(float(TrackStatus.LOST)) == STATUS_RGBA[TrackStatus.LOST]
    assert status_rgba(1.0) == STATUS_RGBA[TrackStatus.TRACKING]
    assert status_rgba(7.0) == STATUS_RGBA[TrackStatus.WAITING]
    assert len(set(STATUS_RGBA.values())) == 4
