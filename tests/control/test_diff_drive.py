"""Differential-drive kinematics and command limiting (pure module)."""

import math

import numpy as np
import pytest

from follower.control.diff_drive import (
    DiffDriveParams,
    body_velocity,
    limit_command,
    wheel_speeds,
)

R_K, R_R = 0.10, 0.20  # the robot model's wheel radius and half track [m]


def test_wheel_speeds_closed_forms():
    # Straight: both wheels at v / r_k.
    np.testing.assert_allclose(wheel_speeds(1.0, 0.0, R_K, R_R), (10.0, 10.0))
    # Turn in place, counter-clockwise: left wheel backwards, right forwards, |w| = omega r_r / r_k.
    np.testing.assert_allclose(wheel_speeds(0.0, 1.0, R_K, R_R), (-2.0, 2.0))
    # Pivot about the left wheel (turn radius r_r): the left wheel stands still.
    np.testing.assert_allclose(wheel_speeds(0.5, 0.5 / R_R, R_K, R_R), (0.0, 10.0))


def test_round_trip_body_to_wheels_to_body():
    rng = np.random.default_rng(3)
    for v, omega, r_k, r_r in rng.uniform([-3, -4, 0.03, 0.1], [3, 4, 0.3, 0.5], size=(100, 4)):
        left, right = wheel_speeds(v, omega, r_k, r_r)
        np.testing.assert_allclose(body_velocity(left, right, r_k, r_r), (v, omega),
                                   atol=1e-12)
        # And the wheel rim speeds are those of the wheel contact points of a rigid body.
        np.testing.assert_allclose((left * r_k, right * r_k), (v - omega * r_r, v + omega * r_r),
                                   atol=1e-12)


def test_saturation_applies_before_the_rate_limit():
    p = DiffDriveParams(max_lateral_accel_mps2=100.0)  # the |v omega| limit is tested apart
    at_top = np.array([p.max_speed_mps, -p.max_omega_radps])
    np.testing.assert_allclose(limit_command([10.0, -10.0], at_top, p), at_top)
    np.testing.assert_allclose(limit_command([-10.0, 10.0], -at_top, p), -at_top)


def test_rate_limit_steps_and_converges_to_the_saturated_command():
    p = DiffDriveParams(max_accel_mps2=2.0, max_angular_accel_radps2=5.0, period_s=0.01)
    u = np.zeros(2)
    history = [u]
    for _ in range(400):
        u = limit_command([4.0, -1.0], u, p)
        history.append(u)
    history = np.array(history)
    steps = np.diff(history, axis=0)
    assert np.all(np.abs(steps[:, 0]) <= p.max_accel_mps2 * p.period_s + 1e-12)
    assert np.all(np.abs(steps[:, 1]) <= p.max_angular_accel_radps2 * p.period_s + 1e-12)
    # v ramps at exactly a_max until it reaches the 2.5 m/s cap: ceil(2.5 / 0.02) steps.
    np.testing.assert_allclose(history[10, 0], 10 * 0.02)
    first_at_top = int(np.argmax(history[:, 0] >= p.max_speed_mps - 1e-12))
    assert first_at_top == math.ceil(p.max_speed_mps / 0.02)
    np.testing.assert_allclose(history[-1], [p.max_speed_mps, -1.0])
    # omega reaches -1 after 1 / 0.05 = 20 steps and stays.
    np.testing.assert_allclose(history[20:, 1], -1.0)


def test_small_change_is_applied_in_one_step():
    p = DiffDriveParams()
    np.testing.assert_allclose(limit_command([0.505, 0.99], [0.5, 1.0], p), [0.505, 0.99])


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_command_means_stop(bad):
    p = DiffDriveParams()
    previous = np.array([1.0, -0.5])
    u = limit_command([bad, bad], previous, p)
    assert np.all(np.isfinite(u))
    # Decelerating towards (0, 0) at the limits, never accelerating.
    np.testing.assert_allclose(u, [1.0 - p.max_accel_mps2 * p.period_s,
                                   -0.5 + p.max_angular_accel_radps2 * p.period_s])
    for _ in range(200):
        u = limit_command([bad, 0.3], u, p)
    np.testing.assert_allclose(u, [0.0, 0.3])


def test_limit_command_does_not_modify_its_arguments():
    p = DiffDriveParams()
    command, previous = np.array([5.0, math.nan]), np.array([0.0, 0.0])
    limit_command(command, previous, p)
    np.testing.assert_array_equal(previous, [0.0, 0.0])
    assert command[0] == 5.0 and math.isnan(command[1])


@pytest.mark.parametrize("name", ["wheel_radius_m", "half_track_m", "max_speed_mps",
                                  "max_omega_radps", "max_accel_mps2",
                                  "max_angular_accel_radps2", "period_s"])
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan])
def test_bad_parameters_name_the_field(name, value):
    with pytest.raises(ValueError, match=name):
        DiffDriveParams(**{name: value}).validate()


def test_defaults_are_the_thesis_top_speed_and_load_from_yaml():
    from pydrake.common.yaml import yaml_load_typed

    assert DiffDriveParams().max_speed_mps == 2.5
    p = yaml_load_typed(schema=DiffDriveParams, data="max_speed_mps: 1.2\nperiod_s: 0.02\n")
    assert p == DiffDriveParams(max_speed_mps=1.2, period_s=0.02)


def test_lateral_acceleration_limits_omega_at_speed():
    p = DiffDriveParams(max_lateral_accel_mps2=3.0)
    u = np.zeros(2)
    for _ in range(1000):
        u = limit_command([2.5, 3.0], u, p)
    np.testing.assert_allclose(u, [2.5, 3.0 / 2.5], rtol=1e-12)
    assert abs(u[0] * u[1]) <= p.max_lateral_accel_mps2 + 1e-12
    # Turning on the spot is not limited by it.
    u = np.zeros(2)
    for _ in range(1000):
        u = limit_command([0.0, 3.0], u, p)
    np.testing.assert_allclose(u, [0.0, 3.0])


def test_braking_limit_applies_while_the_speed_shrinks():
    p = DiffDriveParams(max_accel_mps2=1.5, max_decel_mps2=3.0, period_s=0.01)
    assert p.braking_mps2 == 3.0 and DiffDriveParams().braking_mps2 == 1.5
    # Speeding up: a_max; slowing (either sign): b_max.
    np.testing.assert_allclose(limit_command([2.0, 0.0], [1.0, 0.0], p)[0], 1.015)
    np.testing.assert_allclose(limit_command([0.0, 0.0], [1.0, 0.0], p)[0], 0.97)
    np.testing.assert_allclose(limit_command([0.0, 0.0], [-1.0, 0.0], p)[0], -0.97)
    np.testing.assert_allclose(limit_command([-2.0, 0.0], [-1.0, 0.0], p)[0], -1.015)
    # A stop from 1.2 m/s takes 1.2 / 3 = 0.4 s (40 steps) and travels v^2 / (2 b) = 0.24 m.
    u, travelled, steps = np.array([1.2, 0.0]), 0.0, 0
    while u[0] > 0.0 and steps < 100:
        u = limit_command([0.0, 0.0], u, p)
        travelled += u[0] * p.period_s
        steps += 1
    assert steps == 40
    np.testing.assert_allclose(travelled, 1.2**2 / 6.0, atol=0.01)


def test_reversing_brakes_to_zero_then_speeds_up_in_the_same_step():
    p = DiffDriveParams(max_accel_mps2=1.0, max_decel_mps2=4.0, period_s=0.01)
    # 0.01 m/s at 4 m/s^2 takes a quarter of the step; the rest speeds up at 1 m/s^2.
    np.testing.assert_allclose(limit_command([-1.0, 0.0], [0.01, 0.0], p)[0],
                               -0.75 * 0.01, rtol=1e-12)
    np.testing.assert_allclose(limit_command([1.0, 0.0], [-0.01, 0.0], p)[0],
                               0.75 * 0.01, rtol=1e-12)
    # A small reversal is reached within the step.
    np.testing.assert_allclose(limit_command([-0.001, 0.0], [0.01, 0.0], p)[0], -0.001)


def test_one_limit_for_both_is_the_plain_slew():
    p = DiffDriveParams(max_accel_mps2=1.5, max_decel_mps2=1.5, period_s=0.01)
    rng = np.random.default_rng(3)
    for _ in range(200):
        previous, command = rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2)
        step = np.array([1.5, p.max_angular_accel_radps2]) * 0.01
        expected = previous + np.clip(np.clip(command, [-2.5, -3.0], [2.5, 3.0]) - previous,
                                      -step, step)
        if abs(command[0]) > 1e-9:
            expected[1] = limit_command(command, previous, p)[1]  # lateral limit aside
        np.testing.assert_array_equal(limit_command(command, previous, p)[0], expected[0])


@pytest.mark.parametrize("value", [0.0, -1.0, math.nan])
def test_bad_braking_limit_names_the_field(value):
    with pytest.raises(ValueError, match="max_decel_mps2"):
        DiffDriveParams(max_decel_mps2=value).validate()
