"""SafetyLayer on a tiny Drake context: the pure law on its inputs, with the candidates'
velocities from ``people_motion`` turned into B's axes (who is given way to, yielded to)."""

import math

import numpy as np
import pytest

from follower.control.safety import BRAKING_CAP, GIVING_WAY, YIELDING, SafetyParams, safe_command
from follower.control.safety_system import SafetyLayer
from follower.conventions import rotation_2d
from follower.perception import people_motion
from follower.perception.lidar_people import CANDIDATE_FIELDS, pack_rows
from follower.sensors.lidar import LidarParams

FOOT = 0.31
LIDAR = LidarParams(num_beams=36, rate_hz=10.0)


def people(*surface_points):
    """The detector's port vector of people 0.4 m wide at these surface points in B."""
    return pack_rows([[x, y, 0.4] for x, y in surface_points], CANDIDATE_FIELDS)


def fixed_layer(command, people_vector, motion_rows, *, params=None, scan=None,
                pose=(0.0, 0.0, 0.0), twist=None):
    """A SafetyLayer and its context with every input fixed (the scan taken at t = 0)."""
    dut = SafetyLayer(params or SafetyParams(), LIDAR, (0.0, 0.0, 0.0), FOOT)
    context = dut.CreateDefaultContext()
    if twist is not None:
        dut.GetInputPort("twist_estimate").FixValue(context, list(twist))
    dut.GetInputPort("velocity_command").FixValue(context, list(command))
    dut.GetInputPort("scan").FixValue(
        context, np.full(LIDAR.num_beams, LIDAR.max_range_m) if scan is None else scan)
    dut.GetInputPort("scan_time").FixValue(context, [0.0])
    dut.GetInputPort("pose_estimate").FixValue(context, list(pose))
    dut.GetInputPort("people").FixValue(context, people_vector)
    dut.GetInputPort("people_motion").FixValue(context, people_motion.pack(motion_rows))
    return dut, context


def evaluate(command, points_B, velocities_W, pose=(0.0, 0.0, 0.0), twist=None):
    R = rotation_2d(pose[2])
    rows = [[*(np.asarray(pose[:2]) + R @ p), *v]
            for p, v in zip(points_B, velocities_W, strict=True)]
    dut, context = fixed_layer(command, people(*points_B), rows, pose=pose, twist=twist)
    v, omega = dut.GetOutputPort("velocity_command").Eval(context)
    return float(v), float(omega), int(dut.GetOutputPort("safety_action").Eval(context)[0])


def test_the_output_is_the_pure_law_on_the_inputs():
    out = evaluate((1.0, 0.2), [(0.9, 0.05)], [(0.0, 0.0)])
    expected = safe_command(1.0, 0.2, people_B=[[0.9, 0.05]], returns_B=np.zeros((0, 2)),
                            footprint_radius_m=FOOT, params=SafetyParams(),
                            velocities_B=[[0.0, 0.0]])
    assert out == pytest.approx(expected) and out[2] == BRAKING_CAP


def test_a_person_walking_at_the_robot_is_given_way_to_one_standing_is_not():
    v, omega, rule = evaluate((0.0, 0.3), [(0.52, 0.0)], [(-0.7, 0.0)])
    assert rule == GIVING_WAY and v < 0.0 and omega == 0.3
    v, omega, rule = evaluate((0.4, 0.3), [(0.52, 0.0)], [(0.0, 0.0)])
    assert rule == BRAKING_CAP and 0.0 <= v < 0.1 and omega == 0.3


def test_velocities_are_turned_into_b():
    # Heading 90 deg in W: a person 0.52 m ahead walking at the robot moves along -y in W.
    h = math.pi / 2
    v, _, rule = evaluate((0.0, 0.0), [(0.52, 0.0)], [(0.0, -0.7)], pose=(1.0, 2.0, h))
    assert rule == GIVING_WAY and v < 0.0
    # The same velocity seen by a robot facing +x is someone crossing, not approaching.
    assert evaluate((0.0, 0.0), [(0.52, 0.0)], [(0.0, -0.7)])[2] != GIVING_WAY


def test_someone_crossing_ahead_is_yielded_to():
    v, omega, rule = evaluate((0.9, 0.0), [(1.4, 1.4)], [(0.0, -1.2)])
    assert rule == YIELDING and 0.0 <= v < 0.9
    # Mismatched inputs (counts differ): velocities unknown, no yielding.
    dut, context = fixed_layer((0.9, 0.0), people((1.4, 1.4)), np.zeros((0, 4)))
    assert dut.GetOutputPort("safety_action").Eval(context)[0] != YIELDING


def test_yielding_starts_from_the_odometry_speed():
    """A crosser 2 m ahead: at 0.4 m/s now, the robot cannot be at the command's 1.9 m/s in
    front of them in time, so it yields to a lower speed than if it were at 1.9 already."""
    crosser, velocity = [(2.0, 1.0)], [(0.0, -0.9)]
    fast = evaluate((1.9, 0.0), crosser, velocity)
    slow = evaluate((1.9, 0.0), crosser, velocity, twist=(0.4, 0.0))
    assert fast == evaluate((1.9, 0.0), crosser, velocity, twist=(1.9, 0.0))
    expected = safe_command(1.9, 0.0, people_B=[[2.0, 1.0]], returns_B=np.zeros((0, 2)),
                            footprint_radius_m=FOOT, params=SafetyParams(),
                            velocities_B=[[0.0, -0.9]], current_speed_mps=0.4)
    assert slow == pytest.approx(expected) and slow[2] == YIELDING
    assert slow[0] != fast[0]


@pytest.mark.parametrize("time_s, scan_time_s", [
    (0.05, 0.0), (0.15, 0.1),
    # At a scan's own time, before the lidar's update: the scan before, a full period old.
    (0.2, 0.1)])
def test_people_are_placed_where_they_are_now_not_where_the_scan_saw_them(time_s, scan_time_s):
    """``age`` after the scan (its stamp, not the clock) the robot has moved 1.5 age on
    (odometry) and a walker 1.0 age (her velocity): the law sees her in the current B,
    0.5 age nearer than the scan did."""
    age = time_s - scan_time_s
    dut = SafetyLayer(SafetyParams(), LIDAR, (0.0, 0.0, 0.0), FOOT)
    context = dut.CreateDefaultContext()
    context.SetTime(time_s)
    dut.GetInputPort("velocity_command").FixValue(context, [1.5, 0.0])
    dut.GetInputPort("scan").FixValue(context, np.full(LIDAR.num_beams, LIDAR.max_range_m))
    dut.GetInputPort("scan_time").FixValue(context, [scan_time_s])
    dut.GetInputPort("pose_estimate").FixValue(context, [1.5 * age, 0.0, 0.0])
    dut.GetInputPort("people").FixValue(context, people((1.2, 0.05)))  # B at the scan
    dut.GetInputPort("people_motion").FixValue(context,
                                               people_motion.pack([[1.2, 0.05, 1.0, 0.0]]))
    v, _ = dut.GetOutputPort("velocity_command").Eval(context)
    expected = safe_command(1.5, 0.0, people_B=[[1.2 - 0.5 * age, 0.05]],
                            returns_B=np.zeros((0, 2)), footprint_radius_m=FOOT,
                            params=SafetyParams(), velocities_B=[[1.0, 0.0]])
    stale = safe_command(1.5, 0.0, people_B=[[1.2, 0.05]], returns_B=np.zeros((0, 2)),
                         footprint_radius_m=FOOT, params=SafetyParams(),
                         velocities_B=[[1.0, 0.0]])
    assert v == pytest.approx(expected[0]) and expected[1:] == (0.0, BRAKING_CAP)
    assert expected[0] < stale[0]


def test_both_outputs_come_from_one_evaluation_until_an_input_changes(monkeypatch):
    import follower.control.safety_system as safety_system

    calls = []

    def counting(*args, **kwargs):
        calls.append(1)
        return safe_command(*args, **kwargs)

    monkeypatch.setattr(safety_system, "safe_command", counting)
    dut, context = fixed_layer((1.0, 0.2), people((0.9, 0.05)), [[0.9, 0.05, 0, 0]])
    first = dut.GetOutputPort("velocity_command").Eval(context).copy()
    assert dut.GetOutputPort("safety_action").Eval(context)[0] == BRAKING_CAP
    assert len(calls) == 1
    dut.GetInputPort("velocity_command").FixValue(context, [0.05, 0.2])
    second = dut.GetOutputPort("velocity_command").Eval(context)
    assert len(calls) == 2 and second[0] == pytest.approx(0.05) and first[0] > 0.05
    context.SetTime(0.05)  # the scan's age changes the placement: evaluated anew
    dut.GetOutputPort("safety_action").Eval(context)
    assert len(calls) == 3


@pytest.mark.parametrize("returns_now", [True, False])
def test_static_returns_are_placed_where_they_are_now(returns_now):
    """A wall 0.9 m ahead in a scan 0.1 s old, the robot at 1 m/s since: rule 5 brakes for
    it at 0.8 m (or at 0.9 m as the scan saw it, with ``returns_now`` False)."""
    from follower.control.safety import OBSTACLE
    from follower.perception.lidar_people import scan_points_B
    from follower.sensors.lidar import beam_angles

    params = SafetyParams(returns_now=returns_now)
    angles = beam_angles(LIDAR)
    scan = np.full(LIDAR.num_beams, LIDAR.max_range_m)
    scan[int(np.argmin(np.abs(angles)))] = 0.9
    dut, context = fixed_layer((1.0, 0.0), people(), np.zeros((0, 4)), params=params,
                               scan=scan, twist=(1.0, 0.0))
    context.SetTime(0.1)
    v = float(dut.GetOutputPort("velocity_command").Eval(context)[0])
    points, hit = scan_points_B(scan, angles, LIDAR.max_range_m, (0.0, 0.0, 0.0))
    wall_x = 0.8 if returns_now else 0.9
    np.testing.assert_allclose(points[hit][:, 0], 0.9)
    expected = safe_command(1.0, 0.0, people_B=np.zeros((0, 2)), returns_B=[[wall_x, 0.0]],
                            footprint_radius_m=FOOT, params=params,
                            velocities_B=np.zeros((0, 2)), current_speed_mps=1.0)
    assert expected[2] == OBSTACLE and v == pytest.approx(expected[0], abs=1e-9)
