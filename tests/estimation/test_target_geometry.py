"""Measurement <-> world geometry and the controller's (d, phi), with the bearing sign."""

import math

import numpy as np
import pytest

from follower.conventions import rotation_2d, wrap_angle
from follower.estimation.target_geometry import (
    camera_position_in_world,
    interpolate_pose,
    measurement_to_world,
    point_ahead,
    target_distance_bearing,
    world_to_measurement,
)

CAMERA_OFFSET = [0.12, 0.0]


def test_measurement_to_world_closed_form():
    # Robot at (1, 2) facing +y; camera 0.12 m ahead -> (1, 2.12); bearing +0.5 rad turns left
    # (towards -x in W).
    pose = [1.0, 2.0, math.pi / 2]
    np.testing.assert_allclose(camera_position_in_world(pose, CAMERA_OFFSET), [1.0, 2.12])
    xy = measurement_to_world(2.0, 0.5, pose, CAMERA_OFFSET)
    theta = math.pi / 2 + 0.5
    np.testing.assert_allclose(
        xy, [1.0 + 2.0 * math.cos(theta), 2.12 + 2.0 * math.sin(theta)], atol=1e-15
    )
    assert xy[0] < 1.0  # left of a robot facing +y is -x


def test_lateral_camera_offset_rotates_with_the_robot():
    pose = [0.0, 0.0, math.pi]
    np.testing.assert_allclose(camera_position_in_world(pose, [0.1, 0.05]), [-0.1, -0.05],
                               atol=1e-15)


def test_round_trip_on_random_poses():
    rng = np.random.default_rng(3)
    for _ in range(200):
        pose = [rng.uniform(-10, 10), rng.uniform(-10, 10), rng.uniform(-math.pi, math.pi)]
        offset = rng.uniform(-0.3, 0.3, 2)
        r, b = rng.uniform(0.2, 8.0), rng.uniform(-math.pi + 1e-6, math.pi)
        xy = measurement_to_world(r, b, pose, offset)
        r2, b2 = world_to_measurement(xy, pose, offset)
        np.testing.assert_allclose(r2, r, rtol=1e-12)
        np.testing.assert_allclose(wrap_angle(b2 - b), 0.0, atol=1e-11)


def test_distance_bearing_is_forward_distance_and_ccw_angle_in_B():
    rng = np.random.default_rng(4)
    for _ in range(200):
        pose = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-math.pi, math.pi)])
        target = rng.uniform(-8, 8, 2)
        d, phi = target_distance_bearing(target, pose)
        p_B = rotation_2d(pose[2]).T @ (target - pose[:2])  # target in B
        np.testing.assert_allclose(d, p_B[0], rtol=1e-12, atol=1e-12)  # eq. 3.21 = x_B
        np.testing.assert_allclose(phi, math.atan2(p_B[1], p_B[0]), atol=1e-12)


def test_distance_bearing_wraps_across_pi():
    # Robot facing almost -x (h = pi - 0.1), target straight behind-left in W at angle -pi + 0.1:
    # relative angle is +0.2 rad (left), not -2 pi + 0.2.
    pose = [0.0, 0.0, math.pi - 0.1]
    target = [2.0 * math.cos(-math.pi + 0.1), 2.0 * math.sin(-math.pi + 0.1)]
    d, phi = target_distance_bearing(target, pose)
    np.testing.assert_allclose(phi, 0.2, atol=1e-12)
    np.testing.assert_allclose(d, 2.0 * math.cos(0.2), rtol=1e-12)


def test_point_ahead_gives_reference_distance_and_zero_bearing():
    pose = [3.0, -1.0, 2.5]
    d, phi = target_distance_bearing(point_ahead(pose, 1.0), pose)
    np.testing.assert_allclose([d, phi], [1.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("heading", [0.0, 1.0, -2.0, math.pi])
def test_marker_left_of_camera_axis_has_positive_bearing_everywhere(heading):
    """One sign convention end to end: pixel column -> detector bearing -> tracker -> controller.

    A point left of the robot (y_B > 0) projects left of the principal point (u < c_x) in the
    optical frame C (+x_C = image right = -y_B, +z_C = forward = +x_B); the detector's formula
    of follower.conventions gives phi = atan2(c_x - u, f) > 0; the measurement mapped into W
    and back to the controller's bearing keeps the sign.
    """
    f_px, c_x = 443.4, 255.5
    pose = np.array([1.0, -2.0, heading])
    p_B = np.array([2.0, 0.4])  # 0.4 m to the left, 2 m ahead of the base
    cam_B = np.array(CAMERA_OFFSET)
    x_C, z_C = -(p_B[1] - cam_B[1]), p_B[0] - cam_B[0]
    u = c_x + f_px * x_C / z_C
    assert u < c_x
    phi_detector = math.atan2(c_x - u, f_px)
    assert phi_detector > 0
    range_m = math.hypot(*(p_B - cam_B))

    target_W = measurement_to_world(range_m, phi_detector, pose, CAMERA_OFFSET)
    np.testing.assert_allclose(target_W, pose[:2] + rotation_2d(heading) @ p_B, atol=1e-12)
    assert world_to_measurement(target_W, pose, CAMERA_OFFSET)[1] > 0
    _, phi_controller = target_distance_bearing(target_W, pose)
    np.testing.assert_allclose(phi_controller, math.atan2(0.4, 2.0), atol=1e-12)
    assert phi_controller > 0


def test_interpolate_pose_midpoint_and_heading_wrap():
    a, b = [0.0, 0.0, math.pi - 0.1], [1.0, 2.0, -math.pi + 0.1]
    mid = interpolate_pose(0.5, 0.0, a, 1.0, b)
    np.testing.assert_allclose(mid[:2], [0.5, 1.0])
    np.testing.assert_allclose(abs(mid[2]), math.pi, atol=1e-12)  # through pi, not through 0
    np.testing.assert_allclose(interpolate_pose(-1.0, 0.0, a, 1.0, b), a)  # clamped
    np.testing.assert_allclose(interpolate_pose(0.3, -math.inf, a, 1.0, b), b)  # no history


@pytest.mark.parametrize("method", ["exact", "thesis"])
def test_detector_measurement_of_a_left_marker_reaches_the_controller_positive(method):
    """End to end with the detector's own range/bearing code (follower.perception)."""
    from follower.perception.measurement import range_bearing

    f_px, c_x, c_y, side = 443.4, 255.5, 255.5, 0.10
    K = np.array([[f_px, 0.0, c_x], [0.0, f_px, c_y], [0.0, 0.0, 1.0]])
    # Marker centre 2.0 m ahead of the camera, 0.3 m to its left, 0.1 m above, facing it.
    t_C = np.array([-0.3, -0.1, 2.0])
    h = side / 2
    corners_C = t_C + np.array([[-h, -h, 0.0], [h, -h, 0.0], [h, h, 0.0], [-h, h, 0.0]])
    corners_px = f_px * corners_C[:, :2] / corners_C[:, 2:] + np.array([c_x, c_y])
    m = range_bearing(corners_px, side, K, 512, method=method)
    assert m is not None and m.bearing_rad > 0
    pose = np.array([0.5, 0.5, 0.3])
    target_W = measurement_to_world(m.range_m, m.bearing_rad, pose, CAMERA_OFFSET)
    d, phi = target_distance_bearing(target_W, pose)
    assert phi > 0
    # The true target in B: camera offset + (z_C, -x_C).
    p_B = np.array([CAMERA_OFFSET[0] + 2.0, 0.3])
    # The thesis formulas are approximations (linear APP bearing, range along the axis).
    tol_phi, tol_d = (1e-6, 1e-6) if method == "exact" else (0.02, 0.05)
    np.testing.assert_allclose(phi, math.atan2(p_B[1], p_B[0]), atol=tol_phi)
    np.testing.assert_allclose(d, p_B[0], atol=tol_d)
