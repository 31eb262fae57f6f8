"""DiffDriveCommand: one update on a tiny context, then the real robot in the plant."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from diagrams.follow import build
from follower.control.diff_drive import DiffDriveParams, wheel_speeds
from follower.control.diff_drive_system import DiffDriveCommand
from follower.scene import load_scene_text

R_K, R_R = 0.10, 0.20


def test_ports_rate_and_no_feedthrough():
    dut = DiffDriveCommand(DiffDriveParams(period_s=0.02))
    assert dut.get_input_port(0).get_name() == "velocity_command"
    assert dut.GetInputPort("velocity_command").size() == 2
    assert dut.GetOutputPort("desired_state").size() == 4
    assert dut.GetOutputPort("applied_velocity").size() == 2
    attribute = dut.GetUniquePeriodicDiscreteUpdateAttribute()
    assert attribute.period_sec() == 0.02 and attribute.offset_sec() == 0.0
    assert not dut.HasAnyDirectFeedthrough()


def test_one_update_step_matches_the_closed_form():
    p = DiffDriveParams(max_accel_mps2=2.0, max_angular_accel_radps2=4.0, period_s=0.01)
    dut = DiffDriveCommand(p)
    context = dut.CreateDefaultContext()
    v0, w0, q_l, q_r = 0.5, -0.2, 1.0, -3.0
    context.SetDiscreteState(0, [v0, w0, q_l, q_r])
    dut.GetInputPort("velocity_command").FixValue(context, [2.0, 0.001])
    # Outputs show the current state: the previous command and its wheel set points.
    np.testing.assert_allclose(dut.GetOutputPort("applied_velocity").Eval(context), [v0, w0])
    np.testing.assert_allclose(
        dut.GetOutputPort("desired_state").Eval(context),
        [q_l, q_r, (v0 - w0 * R_R) / R_K, (v0 + w0 * R_R) / R_K])
    # One step: v rises by a_max dt = 0.02, omega by at most 0.04 (it needs 0.201).
    v1, w1 = v0 + 0.02, w0 + 0.04
    wl, wr = (v1 - w1 * R_R) / R_K, (v1 + w1 * R_R) / R_K
    updated = dut.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0).get_value()
    np.testing.assert_allclose(updated, [v1, w1, q_l + wl * 0.01, q_r + wr * 0.01])


@pytest.mark.parametrize("command", [[math.nan, 1.0], [0.3, math.inf]])
def test_non_finite_input_is_treated_as_stop(command):
    dut = DiffDriveCommand()
    context = dut.CreateDefaultContext()
    context.SetDiscreteState(0, [0.005, 0.01, 0.0, 0.0])
    dut.GetInputPort("velocity_command").FixValue(context, command)
    updated = dut.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0).get_value()
    assert np.all(np.isfinite(updated))
    finite = [0.0 if not math.isfinite(c) else c for c in command]
    expected_v = 0.005 + np.clip(finite[0] - 0.005, -0.015, 0.015)
    expected_w = 0.01 + np.clip(finite[1] - 0.01, -0.06, 0.06)
    np.testing.assert_allclose(updated[:2], [expected_v, expected_w])


def test_an_unconnected_command_brakes_to_a_stop():
    dut = DiffDriveCommand()
    context = dut.CreateDefaultContext()
    context.SetDiscreteState(0, [0.005, -0.01, 1.0, 2.0])
    updated = dut.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0).get_value()
    np.testing.assert_allclose(updated[:2], [0.0, 0.0])  # within one rate-limited step
    np.testing.assert_allclose(updated[2:], [1.0, 2.0])


def test_bad_parameters_raise_at_construction():
    with pytest.raises(ValueError, match="max_accel_mps2"):
        DiffDriveCommand(DiffDriveParams(max_accel_mps2=-1.0))


# ---------------------------------------------------------------------------------------
# In the full plant: the robot model on its wheels, PD wheel actuators, lagged contact.

SAMPLE_S = 0.02
SAMPLE_OFFSET_S = 0.005  # between the 10 ms updates: a sample never races an event time


def drive_robot(segments, duration_s, tmp_path, **robot_fields):
    """Runs the follow diagram on open ground; samples true body velocity every 20 ms
    (5 ms after the update events, so each interval holds exactly two updates).

    Returns (t, applied [N, 2], v_true [N], omega_true [N], wheel speeds [N, 2]).
    """
    lines = [f"    - {{duration_s: {d}, v_mps: {v}, omega_radps: {w}}}" for d, v, w in segments]
    extra = "".join(f"  {k}: {v}\n" for k, v in robot_fields.items())
    scene = load_scene_text("robot:\n" + extra + "  drive:\n" + "\n".join(lines) + "\n",
                            filename="drive.yaml")
    follow = build(scene, asset_dir=tmp_path)
    simulator = Simulator(follow.diagram)
    root = simulator.get_mutable_context()
    plant = follow.world.plant
    plant_context = plant.GetMyContextFromRoot(root)
    instance = follow.world.robot.instance
    chassis = plant.GetBodyByName("chassis", instance)
    joints = [plant.GetJointByName(n, instance) for n in ("left_wheel_joint", "right_wheel_joint")]
    command = follow.world.robot.command
    command_context = command.GetMyContextFromRoot(root)
    rows = []
    for t in np.arange(SAMPLE_OFFSET_S, duration_s, SAMPLE_S):
        simulator.AdvanceTo(t)
        X = plant.EvalBodyPoseInWorld(plant_context, chassis)
        V = plant.EvalBodySpatialVelocityInWorld(plant_context, chassis)
        forward = X.rotation().matrix()[:, 0]
        applied = command.GetOutputPort("applied_velocity").Eval(command_context)
        rows.append([root.get_time(), *applied, forward @ V.translational(), V.rotational()[2],
                     *(j.get_angular_rate(plant_context) for j in joints)])
    rows = np.array(rows)
    return rows[:, 0], rows[:, 1:3], rows[:, 3], rows[:, 4], rows[:, 5:7]


def test_robot_reaches_the_commanded_velocity(tmp_path):
    t, applied, v, omega, wheels = drive_robot([(3.0, 0.8, 0.5)], 3.0, tmp_path)
    steady = t > 1.5  # the ramp takes 0.8 / 1.5 = 0.53 s
    np.testing.assert_allclose(applied[steady], np.tile([0.8, 0.5], (steady.sum(), 1)))
    # Wheel speeds track their set points through the PD actuators ...
    np.testing.assert_allclose(wheels[steady], np.tile(wheel_speeds(0.8, 0.5, R_K, R_R),
                                                       (steady.sum(), 1)), rtol=2e-3)
    # ... and the body moves at the commanded (v, omega): measured within 0.3 %.
    np.testing.assert_allclose(v[steady], 0.8, rtol=3e-3)
    np.testing.assert_allclose(omega[steady], 0.5, rtol=3e-3)


def test_turn_in_place_reaches_the_commanded_rate(tmp_path):
    t, _, v, omega, _ = drive_robot([(2.0, 0.0, 2.0)], 2.0, tmp_path)
    steady = t > 1.0
    np.testing.assert_allclose(omega[steady], 2.0, rtol=3e-3)
    np.testing.assert_allclose(v[steady], 0.0, atol=5e-3)


def test_speed_angular_speed_and_acceleration_limits_hold_in_the_plant(tmp_path):
    # Ask far beyond every limit: 5 m/s, then a hard reverse; then spin at 9 rad/s in place.
    limits = dict(max_speed_mps=2.5, max_omega_radps=2.0, max_accel_mps2=1.5,
                  max_angular_accel_radps2=4.0)
    t, applied, v, omega, _ = drive_robot([(2.5, 5.0, 0.0), (1.5, -5.0, 0.0), (2.5, 0.0, 9.0)],
                                          6.5, tmp_path, **limits)
    assert np.max(np.abs(applied[:, 0])) <= 2.5 + 1e-12
    assert np.max(np.abs(applied[:, 1])) <= 2.0 + 1e-12
    dt = np.diff(t)
    np.testing.assert_allclose(dt, SAMPLE_S)
    assert np.max(np.abs(np.diff(applied[:, 0]))) <= 1.5 * SAMPLE_S + 1e-12
    assert np.max(np.abs(np.diff(applied[:, 1]))) <= 4.0 * SAMPLE_S + 1e-12
    # The top speed is reached (the ramp to 2.5 m/s takes 1.67 s), and the body follows.
    assert np.max(applied[:, 0]) == pytest.approx(2.5)
    assert np.max(np.abs(v)) <= 2.5 * 1.003
    assert np.max(v) >= 2.5 * 0.99
    assert np.max(np.abs(omega)) <= 2.0 * 1.003
    assert np.max(omega) >= 2.0 * 0.99
    # The true body acceleration respects the limit too (finite differences, 3 % margin).
    assert np.max(np.abs(np.diff(v) / dt)) <= 1.5 * 1.03
    assert np.max(np.abs(np.diff(omega) / dt)) <= 4.0 * 1.03


def test_robot_stops_when_the_script_ends(tmp_path):
    t, applied, v, _, _ = drive_robot([(1.0, 0.6, 0.0)], 2.5, tmp_path)
    after = t > 2.0  # script ends at 1 s; the ramp down takes 0.4 s
    np.testing.assert_allclose(applied[after], 0.0, atol=1e-12)
    np.testing.assert_allclose(v[after], 0.0, atol=1e-3)


def test_robot_does_not_spin_out_at_the_default_limits(tmp_path):
    # Full speed and full turn rate asked together: whatever the limiter lets through, the
    # body must follow it (grip kept), and never turn faster than max_omega_radps.
    t, applied, v, omega, _ = drive_robot([(4.0, 2.5, 3.0)], 4.0, tmp_path)
    steady = t > 3.0
    np.testing.assert_allclose(v[steady], applied[steady, 0], rtol=0.02)
    np.testing.assert_allclose(omega[steady], applied[steady, 1], rtol=0.02)
    assert np.max(np.abs(omega)) <= 3.0 * 1.01
