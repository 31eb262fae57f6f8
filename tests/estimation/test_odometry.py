"""Wheel odometry (SPEC eq. 5.1), pure module: closed forms of straight, spin and arc."""

import math

import numpy as np
import pytest

from follower.conventions import wrap_angle
from follower.estimation.odometry import (
    INTEGRATION_METHODS,
    OdometryParams,
    integrate_odometry,
    odometry_step,
)

R_K, R_R = 0.10, 0.20


def params(method: str) -> OdometryParams:
    return OdometryParams(wheel_radius_m=R_K, half_track_m=R_R, integration=method)


def constant_wheel_angles(d_left: float, d_right: float, steps: int) -> np.ndarray:
    k = np.arange(steps + 1)[:, None]
    return k * np.array([[d_left, d_right]])


def circle_pose(start, distance: float, turned: float) -> np.ndarray:
    """Closed form after rolling ``distance`` with constant curvature, turning ``turned``."""
    x0, y0, h0 = start
    if abs(turned) < 1e-15:
        return np.array([x0 + distance * math.cos(h0), y0 + distance * math.sin(h0), h0])
    radius = distance / turned
    return np.array([x0 + radius * (math.sin(h0 + turned) - math.sin(h0)),
                     y0 - radius * (math.cos(h0 + turned) - math.cos(h0)),
                     wrap_angle(h0 + turned)])


@pytest.mark.parametrize("method", INTEGRATION_METHODS)
def test_straight_line(method):
    poses = integrate_odometry(constant_wheel_angles(0.3, 0.3, 50), params(method))
    np.testing.assert_allclose(poses[-1], [50 * 0.3 * R_K, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(poses[:, 0], np.arange(51) * 0.03, atol=1e-12)


@pytest.mark.parametrize("method", INTEGRATION_METHODS)
def test_turn_in_place(method):
    # dR = -dL = 0.1 rad per step: dh = 2 * 0.1 * r_k / (2 r_r) = 0.05 rad per step.
    poses = integrate_odometry(constant_wheel_angles(-0.1, 0.1, 40), params(method))
    np.testing.assert_allclose(poses[:, :2], 0.0, atol=1e-15)
    np.testing.assert_allclose(poses[-1, 2], 40 * 0.05)
    # Heading stays wrapped to (-pi, pi] through a full turn.
    poses = integrate_odometry(constant_wheel_angles(-0.1, 0.1, 200), params(method))
    assert np.all(poses[:, 2] > -math.pi) and np.all(poses[:, 2] <= math.pi)
    np.testing.assert_allclose(poses[-1, 2], wrap_angle(200 * 0.05), atol=1e-12)


@pytest.mark.parametrize("steps", [3, 10, 100])
def test_arc_integration_is_exact_for_constant_curvature(steps):
    d_left, d_right = 20.0 / steps, 30.0 / steps  # coarse or fine: exact either way
    start = (0.4, -1.2, 2.5)
    poses = integrate_odometry(constant_wheel_angles(d_left, d_right, steps), params("arc"),
                               start_pose=start)
    distance = steps * (d_left + d_right) * R_K / 2
    turned = steps * (d_right - d_left) * R_K / (2 * R_R)
    np.testing.assert_allclose(poses[-1], circle_pose(start, distance, turned), atol=1e-12)


def first_order_errors(method: str) -> list[float]:
    errors = []
    for steps in (20, 40, 80, 160):
        d = (6.0 / steps, 9.0 / steps)  # 0.75 rad of heading over 0.75 m
        pose = integrate_odometry(constant_wheel_angles(*d, steps), params(method))[-1]
        exact = circle_pose((0, 0, 0), steps * sum(d) * R_K / 2,
                            steps * (d[1] - d[0]) * R_K / (2 * R_R))
        errors.append(float(np.linalg.norm(pose[:2] - exact[:2])))
    return errors


def test_euler_converges_at_first_order():
    errors = first_order_errors("euler")
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    np.testing.assert_allclose(ratios, 2.0, rtol=0.05)
    assert errors[-1] < 5e-3


def test_midpoint_converges_at_second_order():
    errors = first_order_errors("midpoint")
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    np.testing.assert_allclose(ratios, 4.0, rtol=0.05)


def test_euler_step_is_the_thesis_equation():
    # x += (dR + dL) r_k / 2 cos h; y += ... sin h; h += (dR - dL) r_k / (2 r_r)   (5.1)
    pose = (1.0, 2.0, 0.7)
    dl, dr = 0.25, 0.4
    got = odometry_step(pose, dl, dr, params("euler"))
    ds = (dr + dl) * R_K / 2
    np.testing.assert_allclose(got, [1.0 + ds * math.cos(0.7), 2.0 + ds * math.sin(0.7),
                                     0.7 + (dr - dl) * R_K / (2 * R_R)])


def test_start_pose_sets_the_direction_of_travel():
    poses = integrate_odometry(constant_wheel_angles(1.0, 1.0, 5), params("arc"),
                               start_pose=(1.0, 2.0, math.pi / 2))
    np.testing.assert_allclose(poses[-1], [1.0, 2.0 + 5 * R_K, math.pi / 2], atol=1e-12)


def test_wrong_radius_scales_the_distance():
    # Calibration error study: an odometry radius 1 % too large reads 1 % too far.
    wrong = OdometryParams(wheel_radius_m=1.01 * R_K, half_track_m=R_R)
    poses = integrate_odometry(constant_wheel_angles(0.5, 0.5, 10), wrong)
    np.testing.assert_allclose(poses[-1, 0], 1.01 * 10 * 0.5 * R_K)


@pytest.mark.parametrize("name", ["wheel_radius_m", "half_track_m", "period_s"])
@pytest.mark.parametrize("value", [0.0, -0.1, math.nan])
def test_bad_parameters_name_the_field(name, value):
    with pytest.raises(ValueError, match=name):
        OdometryParams(**{name: value}).validate()


def test_unknown_integration_method_is_named():
    with pytest.raises(ValueError, match="integration"):
        OdometryParams(integration="rk4").validate()


def test_params_load_from_yaml():
    from pydrake.common.yaml import yaml_load_typed

    p = yaml_load_typed(schema=OdometryParams, data="integration: euler\nperiod_s: 0.02\n")
    assert p == OdometryParams(integration="euler", period_s=0.02)
