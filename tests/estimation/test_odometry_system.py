"""Odometry LeafSystem: one step on a tiny context, then against ground truth in the plant.

The plant tests are the wheel slip measurement of issue 2. Measured on this model (Drake
1.51, lagged point contact, 0.01 s step, 50 ms log samples), odometry (``arc``) vs truth:

* straight, 4 s at 1.0 m/s (3.66 m): final position error 2.1 mm (0.058 % of the distance),
  heading error 0;
* turn in place, 4 s at 1.5 rad/s (5.80 rad): heading error 3.4 mrad (0.059 % of the angle),
  position error 0.03 mm;
* arc, 4 s at (0.8 m/s, 0.6 rad/s) (2.98 m, 2.37 rad): position error 9.4 mm (0.31 %),
  heading error 1.7 mrad (0.072 %).

Straight and in-place errors are the rolling radius, not slip: the wheel spheres sink
0.11 mm into the ground and the contact point sits half-way, so the body moves 0.99943 r per
radian (tests/world/test_world.py measures it). Odometry, which assumes r = 0.10 m, reads
0.057 % long. On the arc (0.48 m/s^2 centripetal) the tyres creep sideways at 4.8 mm/s
(0.6 % of v, outwards) and the yaw rate is 0.073 % below the wheel kinematics: that lateral
slip is the extra arc error.
"""

import math

import numpy as np
import pytest

from diagrams.follow import run_scene
from follower.conventions import wrap_angle
from follower.estimation.odometry import OdometryParams, odometry_step
from follower.estimation.odometry_system import Odometry
from follower.scene import load_scene_text


def test_ports_rate_and_no_feedthrough():
    dut = Odometry(OdometryParams(period_s=0.02))
    assert dut.GetInputPort("wheel_angles").size() == 2
    assert dut.GetOutputPort("pose_estimate").size() == 3
    assert dut.GetOutputPort("twist_estimate").size() == 2
    attribute = dut.GetUniquePeriodicDiscreteUpdateAttribute()
    assert attribute.period_sec() == 0.02 and attribute.offset_sec() == 0.0
    assert not dut.HasAnyDirectFeedthrough()


def updated_pose(dut, context):
    state = dut.EvalUniquePeriodicDiscreteUpdate(context)
    return state.get_vector(0).get_value().copy(), state.get_vector(1).get_value().copy()


def test_first_update_latches_the_encoders_without_moving():
    dut = Odometry()
    context = dut.CreateDefaultContext()
    dut.GetInputPort("wheel_angles").FixValue(context, [12.0, -7.0])  # arbitrary offsets
    pose, memory = updated_pose(dut, context)
    np.testing.assert_allclose(pose, [0.0, 0.0, 0.0])
    np.testing.assert_allclose(memory, [12.0, -7.0, 1.0])


def test_one_update_step_matches_eq_5_1():
    params = OdometryParams(integration="euler")
    dut = Odometry(params)
    context = dut.CreateDefaultContext()
    context.SetDiscreteState(0, [1.0, 2.0, 0.3])
    context.SetDiscreteState(1, [5.0, 6.0, 1.0])
    dut.GetInputPort("wheel_angles").FixValue(context, [5.2, 6.5])
    np.testing.assert_allclose(dut.GetOutputPort("pose_estimate").Eval(context), [1.0, 2.0, 0.3])
    pose, memory = updated_pose(dut, context)
    d_l, d_r = 0.2, 0.5
    ds = (d_r + d_l) * 0.10 / 2
    np.testing.assert_allclose(pose, [1.0 + ds * math.cos(0.3), 2.0 + ds * math.sin(0.3),
                                      0.3 + (d_r - d_l) * 0.10 / (2 * 0.20)])
    np.testing.assert_allclose(memory, [5.2, 6.5, 1.0])
    # Same as the pure step.
    np.testing.assert_allclose(pose, odometry_step([1.0, 2.0, 0.3], d_l, d_r, params))


def test_the_twist_is_the_last_step_over_the_period():
    """v = ds / T along the heading the step started from, omega = dh / T (euler: exact)."""
    params = OdometryParams(integration="euler", period_s=0.02)
    dut = Odometry(params)
    context = dut.CreateDefaultContext()
    context.SetDiscreteState(0, [1.0, 2.0, 0.3])
    context.SetDiscreteState(1, [5.0, 6.0, 1.0])
    dut.GetInputPort("wheel_angles").FixValue(context, [5.2, 6.5])
    np.testing.assert_allclose(dut.GetOutputPort("twist_estimate").Eval(context), [0.0, 0.0])
    state = dut.EvalUniquePeriodicDiscreteUpdate(context)
    d_l, d_r = 0.2, 0.5
    np.testing.assert_allclose(state.get_vector(2).get_value(),
                               [(d_r + d_l) * 0.10 / 2 / 0.02, (d_r - d_l) * 0.10 / 0.40 / 0.02])
    # Backwards reads negative.
    dut.GetInputPort("wheel_angles").FixValue(context, [4.8, 5.8])
    state = dut.EvalUniquePeriodicDiscreteUpdate(context)
    assert state.get_vector(2).get_value()[0] == pytest.approx(-0.2 * 0.10 / 0.02)


def test_non_finite_encoders_keep_the_pose():
    dut = Odometry()
    context = dut.CreateDefaultContext()
    context.SetDiscreteState(0, [1.0, 2.0, 0.3])
    context.SetDiscreteState(1, [5.0, 6.0, 1.0])
    dut.GetInputPort("wheel_angles").FixValue(context, [math.nan, 6.5])
    pose, _ = updated_pose(dut, context)
    np.testing.assert_allclose(pose, [1.0, 2.0, 0.3])


def test_bad_parameters_raise_at_construction():
    with pytest.raises(ValueError, match="integration"):
        Odometry(OdometryParams(integration="rk4"))


# ---------------------------------------------------------------------------------------
# Odometry vs ground truth in the simulated plant (scripted drives).


def run_drive(tmp_path, segments, duration_s, start="[0.0, 0.0]", yaw_deg=0.0, extra=""):
    lines = [f"    - {{duration_s: {d}, v_mps: {v}, omega_radps: {w}}}" for d, v, w in segments]
    scene = load_scene_text(
        f"robot:\n  start_xy_m: {start}\n  start_yaw_deg: {yaw_deg}\n  drive:\n"
        + "\n".join(lines) + "\n" + extra, filename="drive.yaml")
    result, _ = run_scene(scene, duration_s=duration_s, asset_dir=tmp_path)
    odometry = result.recording["robot.pose_odometry"]
    truth = result.recording["robot.pose_true"]
    np.testing.assert_allclose(odometry.t, truth.t)
    position_error = np.linalg.norm(odometry.data[:, :2] - truth.data[:, :2], axis=1)
    heading_error = np.abs(wrap_angle(odometry.data[:, 2] - truth.data[:, 2]))
    travelled = np.sum(np.linalg.norm(np.diff(truth.data[:, :2], axis=0), axis=1))
    turned = np.sum(np.abs(np.diff(np.unwrap(truth.data[:, 2]))))
    return result, position_error, heading_error, travelled, turned


def test_straight_drive(tmp_path):
    result, position_error, heading_error, travelled, _ = run_drive(
        tmp_path, [(4.0, 1.0, 0.0)], 4.0)
    # 4 s at 1 m/s less half the 2/3 s ramp at 1.5 m/s^2.
    assert travelled == pytest.approx(4.0 - 0.5 * (1.0 / 1.5), rel=0.01)
    # Bound: 0.2 % of the distance (measured 0.058 %); no heading drift at all.
    assert position_error[-1] <= 0.002 * travelled
    assert np.max(heading_error) <= 1e-6
    # It is a scale error (rolling radius), not noise: odometry reads long, monotonically.
    assert np.all(np.diff(position_error[position_error > 1e-4]) >= -1e-9)
    assert result.metrics["odometry_error_m"] == pytest.approx(position_error[-1])


def test_turn_in_place(tmp_path):
    _, position_error, heading_error, travelled, turned = run_drive(
        tmp_path, [(4.0, 0.0, 1.5)], 4.0)
    # 4 s at 1.5 rad/s less half the 0.25 s ramp at 6 rad/s^2.
    assert turned == pytest.approx(6.0 - 0.5 * 1.5 * 0.25, rel=0.01)
    assert travelled <= 0.005  # the axle midpoint stays put (measured 1 mm)
    assert heading_error[-1] <= 0.002 * turned  # measured 0.059 %
    assert np.max(position_error) <= 0.002


def test_arc_drive_from_a_rotated_start(tmp_path):
    # The start pose is W: odometry and truth both start at (0, 0, 0) whatever S says.
    _, position_error, heading_error, travelled, turned = run_drive(
        tmp_path, [(4.0, 0.8, 0.6)], 4.0, start="[2.0, -1.0]", yaw_deg=120.0)
    assert travelled == pytest.approx(3.2 - 0.5 * 0.8 * (0.8 / 1.5), rel=0.01)
    assert position_error[0] <= 1e-9 and heading_error[0] <= 1e-9
    # Bounds: 1 % of the distance (measured 0.29 %), 0.5 % of the angle (measured 0.07 %).
    assert position_error[-1] <= 0.01 * travelled
    assert heading_error[-1] <= 0.005 * turned


def test_a_miscalibrated_odometry_drifts_as_its_scale_says(tmp_path):
    """follow.odometry.wheel_radius_scale: 1.01 reads every distance 1 % long; a half track
    believed 2 % short turns every heading change 2 % large (dh ~ 1 / r_r)."""
    _, _, _, travelled, _ = run_drive(tmp_path / "ok", [(4.0, 1.0, 0.0)], 4.0)
    result, *_ = run_drive(tmp_path / "long", [(4.0, 1.0, 0.0)], 4.0,
                           extra="follow:\n  odometry: {wheel_radius_scale: 1.01}\n")
    odometry = result.recording["robot.pose_odometry"]
    truth = result.recording["robot.pose_true"]
    assert odometry["x_m"][-1] / truth["x_m"][-1] == pytest.approx(1.01 * 1.00057, rel=2e-4)
    result, *_ = run_drive(tmp_path / "turn", [(4.0, 0.0, 1.5)], 4.0,
                           extra="follow:\n  odometry: {half_track_scale: 0.98}\n")
    odometry = result.recording["robot.pose_odometry"]
    truth = result.recording["robot.pose_true"]
    ratio = np.unwrap(odometry["heading_rad"])[-1] / np.unwrap(truth["heading_rad"])[-1]
    assert ratio == pytest.approx(1.0 / 0.98 * 1.00059, rel=5e-4)


def test_a_miscalibrated_drive_drives_off_its_command(tmp_path):
    """follow.drive.wheel_radius_scale: 1.05: the drive believes the wheels 5 % larger, so
    it spins them 5 % slower than (v, omega) needs; the odometry (calibrated) sees it."""
    result, *_ = run_drive(tmp_path, [(4.0, 1.0, 0.0)], 4.0,
                           extra="follow:\n  drive: {wheel_radius_scale: 1.05}\n")
    truth = result.recording["robot.pose_true"]
    late = truth.t >= 2.0  # past the ramp
    v_true = np.polyfit(truth.t[late], truth["x_m"][late], 1)[0]
    assert v_true == pytest.approx(1.0 / 1.05 * 0.99943, rel=1e-3)
