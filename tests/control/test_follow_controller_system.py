"""FollowController LeafSystem: ports, rate, state, no feedthrough, one update vs the pure law."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from follower.control.follow_controller import FollowMemory, FollowParams, follow_step
from follower.control.follow_controller_system import (
    FollowController,
    in_company,
    receding_speed,
)
from follower.conventions import TrackStatus
from follower.perception.people_motion import PEOPLE_MOTION_SIZE, pack

WAITING, TRACKING = TrackStatus.WAITING, TrackStatus.TRACKING
COASTING, LOST = TrackStatus.COASTING, TrackStatus.LOST

INPUTS = {"target_distance_bearing": 2, "track_status": 1, "steering_direction": 1,
          "free_way": 1, "speed_factor": 1, "target_estimate": 4, "pose_estimate": 3,
          "people_motion": PEOPLE_MOTION_SIZE}
OUTPUTS = {"velocity_command": 2}


def make(params=None, *, distance_bearing=(1.0, 0.0), status=TRACKING, steering=0.0,
         free_way=1.0, speed_factor=1.0, target=(1.0, 0.0, 0.0, 0.0), pose=(0.0, 0.0, 0.0)):
    dut = FollowController(params)
    context = dut.CreateDefaultContext()
    fix(dut, context, distance_bearing=distance_bearing, status=status, steering=steering,
        free_way=free_way, speed_factor=speed_factor, target=target, pose=pose)
    return dut, context


def fix(dut, context, *, distance_bearing, status, steering, free_way, speed_factor, target, pose):
    values = {"target_distance_bearing": distance_bearing, "track_status": [status],
              "steering_direction": [steering], "free_way": [free_way],
              "speed_factor": [speed_factor], "target_estimate": target,
              "pose_estimate": pose}
    for name, value in values.items():
        dut.GetInputPort(name).FixValue(context, np.asarray(value, dtype=float))


def update(dut, context):
    """One discrete update: (command, memory) after it."""
    values = dut.EvalUniquePeriodicDiscreteUpdate(context)
    return values.get_vector(0).CopyToVector(), values.get_vector(1).CopyToVector()


def memory_vector(m: FollowMemory) -> np.ndarray:
    return np.array([m.distance_integral, m.distance_E, m.bearing_integral, m.bearing_E,
                     m.last_bearing_rad, float(m.active), float(m.search_turning),
                     m.target_pace_mps, m.coast_s])


def test_ports_have_the_documented_names_and_sizes():
    dut = FollowController()
    assert {dut.get_input_port(i).get_name(): dut.get_input_port(i).size()
            for i in range(dut.num_input_ports())} == INPUTS
    assert {dut.get_output_port(i).get_name(): dut.get_output_port(i).size()
            for i in range(dut.num_output_ports())} == OUTPUTS


def test_periodic_update_at_the_control_period():
    dut = FollowController(FollowParams(period_s=0.04))
    attribute = dut.GetUniquePeriodicDiscreteUpdateAttribute()
    assert attribute.period_sec() == 0.04 and attribute.offset_sec() == 0.0


def test_no_direct_feedthrough():
    dut = FollowController()
    assert not dut.HasAnyDirectFeedthrough()
    for i in range(dut.num_input_ports()):
        assert not dut.HasDirectFeedthrough(i, 0)


def test_output_is_the_state_and_ignores_the_inputs_until_the_update():
    dut, context = make(distance_bearing=(3.0, 0.4))
    np.testing.assert_allclose(dut.GetOutputPort("velocity_command").Eval(context), [0, 0])
    context.SetDiscreteState(0, [0.3, -0.2])
    np.testing.assert_allclose(dut.GetOutputPort("velocity_command").Eval(context), [0.3, -0.2])
    # Inputs that would make the law fail are never read by the output.
    fix(dut, context, distance_bearing=(math.nan, math.nan), status=TRACKING, steering=math.nan,
        free_way=math.nan, speed_factor=math.nan, target=[math.nan] * 4, pose=[math.nan] * 3)
    np.testing.assert_allclose(dut.GetOutputPort("velocity_command").Eval(context), [0.3, -0.2])


def test_default_state_is_zero_and_inactive():
    dut = FollowController()
    context = dut.CreateDefaultContext()
    assert context.num_discrete_state_groups() == 2
    np.testing.assert_allclose(context.get_discrete_state(0).CopyToVector(), [0, 0])
    np.testing.assert_allclose(context.get_discrete_state(1).CopyToVector(), np.zeros(9))


CASES = {
    "far_left_walking": dict(distance_bearing=(2.0, 0.3), target=(3.0, 1.5, 0.5, 0.2),
                             pose=(1.0, 0.9, 0.1)),
    "blocked": dict(distance_bearing=(0.2, 0.0), free_way=0.0, steering=-0.5, speed_factor=0.6,
                    target=(2.0, 0.5, 0.0, 0.3), pose=(0.0, 0.0, 0.25)),
    "coasting_close": dict(distance_bearing=(0.8, -0.1), status=COASTING,
                           target=(0.8, -0.1, -0.4, 0.0), pose=(0.0, 0.0, 0.0)),
    "lost_far": dict(distance_bearing=(4.0, -0.2), status=LOST, target=(3.0, -2.0, 0.0, 0.0),
                     pose=(-0.5, -1.0, -0.6)),
    "lost_near": dict(distance_bearing=(0.5, 0.0), status=LOST),
    "waiting": dict(distance_bearing=(1.0, 0.0), status=WAITING),
}


THESIS_WIRING = FollowParams(fresh_geometry=False)  # d, phi from target_distance_bearing


@pytest.mark.parametrize("case", sorted(CASES))
def test_one_update_matches_the_pure_law(case):
    inputs = CASES[case]
    memory = FollowMemory(distance_integral=0.12, distance_E=0.4, bearing_integral=-0.03,
                          bearing_E=0.25, last_bearing_rad=-0.35, active=True)
    dut, context = make(THESIS_WIRING, **inputs)
    context.SetDiscreteState(0, [0.7, 0.1])
    context.SetDiscreteState(1, memory_vector(memory))
    command, new_memory = update(dut, context)

    x, y, vx, vy = inputs.get("target", (1.0, 0.0, 0.0, 0.0))
    xr, yr, h = inputs.get("pose", (0.0, 0.0, 0.0))
    d, phi = inputs["distance_bearing"]
    v, omega, expected = follow_step(
        distance_m=d, bearing_rad=phi, status=inputs.get("status", TRACKING),
        steering_rad=inputs.get("steering", 0.0), free_way=inputs.get("free_way", 1.0) > 0.5,
        speed_factor=inputs.get("speed_factor", 1.0), memory=memory, params=dut.params,
        target_forward_speed_mps=vx * math.cos(h) + vy * math.sin(h),
        target_speed_mps=math.hypot(vx, vy),
        target_receding_speed_mps=((x - xr) * vx + (y - yr) * vy) / math.hypot(x - xr, y - yr),
        line_of_sight_rate_radps=((x - xr) * vy - (y - yr) * vx) / ((x - xr) ** 2 + (y - yr) ** 2),
        range_m=math.hypot(x - xr, y - yr))
    np.testing.assert_allclose(command, [v, omega], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(new_memory, memory_vector(expected), rtol=1e-12, atol=1e-15)


def test_feed_forward_is_the_targets_velocity_along_the_heading():
    # At the reference, straight ahead; the target moves at 0.8 m/s at 60 deg from the
    # robot's heading: forward speed 0.4 m/s.
    h = 0.3
    velocity = 0.8 * np.array([math.cos(h + math.pi / 3), math.sin(h + math.pi / 3)])
    no_cap = FollowParams(braking_decel_mps2=0.0, feedforward_along="heading")  # no cap here
    dut, context = make(no_cap, distance_bearing=(1.0, 0.0),
                        target=(math.cos(h), math.sin(h), *velocity), pose=(0.0, 0.0, h))
    command, _ = update(dut, context)
    # The bearing feed-forward: the line of sight (1 m long) turns at the velocity's
    # component across it over the range, 0.8 sin(60 deg) / 1 m.
    np.testing.assert_allclose(command, [0.4, 0.8 * math.sin(math.pi / 3)], atol=1e-12)
    dut, context = make(FollowParams(bearing_feedforward=False, braking_decel_mps2=0.0,
                                     feedforward_along="heading"),
                        distance_bearing=(1.0, 0.0),
                        target=(math.cos(h), math.sin(h), *velocity), pose=(0.0, 0.0, h))
    command, _ = update(dut, context)
    np.testing.assert_allclose(command, [0.4, 0.0], atol=1e-12)


def test_feed_forward_along_the_line_of_sight_is_the_targets_receding_speed():
    # She is 2 m away at 90 deg to the robot's left and walks away from it, along W's +y,
    # at 0.8 m/s: her speed along the heading is 0, along the line of sight 0.8 m/s. The
    # planner steers round an obstacle (0.2 rad left, so the heading factor is cos 0.2).
    p = FollowParams(feedforward_along="detour", braking_decel_mps2=0.0)
    dut, context = make(p, distance_bearing=(0.0, math.pi / 2), free_way=0.0, steering=0.2,
                        target=(0.0, 2.0, 0.0, 0.8), pose=(0.0, 0.0, 0.0))
    command, _ = update(dut, context)
    pid = p.distance_pid.kp * (2.0 - 1.0 - p.distance_pid.dead_band)
    np.testing.assert_allclose(command[0], (pid + 0.8) * math.cos(0.2), rtol=1e-12)
    heading = FollowParams(feedforward_along="heading", braking_decel_mps2=0.0)
    dut, context = make(heading, distance_bearing=(0.0, 1.57),
                        free_way=0.0, steering=0.2, target=(0.0, 2.0, 0.0, 0.8),
                        pose=(0.0, 0.0, 0.0))
    command_heading, _ = update(dut, context)
    np.testing.assert_allclose(command_heading[0], pid * math.cos(0.2), rtol=1e-12)


def test_receding_speed_is_the_velocity_along_the_line_of_sight():
    # 3-4-5 triangle from the base at (1, 1): u = (0.6, 0.8).
    np.testing.assert_allclose(receding_speed((4.0, 5.0), (1.0, 0.5), (1.0, 1.0, 2.0)),
                               0.6 * 1.0 + 0.8 * 0.5)
    assert receding_speed((4.0, 5.0), (-0.8, 0.6), (1.0, 1.0, 0.0)) == pytest.approx(0.0)
    assert math.isnan(receding_speed((1.0, 1.0), (1.0, 0.0), (1.0, 1.0, 0.0)))  # on the base
    assert math.isnan(receding_speed((math.nan, 1.0), (1.0, 0.0), (0.0, 0.0, 0.0)))


def test_blocked_way_uses_the_range_from_the_estimates():
    # The planner blocks the way; the tracker's forward distance is 0 but the estimate is
    # 2.5 m away: v comes from 2.5 m, not 0.
    p = FollowParams(velocity_feedforward=False)
    dut, context = make(p, distance_bearing=(0.0, 0.0), free_way=0.0, steering=0.3,
                        target=(1.5, 2.0, 0.0, 0.0), pose=(0.0, 0.0, 0.0))
    command, _ = update(dut, context)
    expected_v = p.distance_pid.kp * (2.5 - 1.0 - p.distance_pid.dead_band) * math.cos(0.3)
    expected_w = p.bearing_pid.kp * (0.3 - p.bearing_pid.dead_band)
    np.testing.assert_allclose(command, [expected_v, expected_w])


def test_fresh_geometry_takes_d_and_phi_from_the_estimate_and_the_current_pose():
    # The tracker's range/bearing input says (1, 0) (the reference: no motion); the estimate
    # and the current pose say the target is 2 m away, 0.3 rad to the left.
    p = FollowParams(velocity_feedforward=False, braking_decel_mps2=0.0, lead_time_s=0.0)
    pose = (1.0, -1.0, 0.4)
    target = (pose[0] + 2.0 * math.cos(0.7), pose[1] + 2.0 * math.sin(0.7), 0.0, 0.0)
    dut, context = make(p, distance_bearing=(1.0, 0.0), target=target, pose=pose)
    command, _ = update(dut, context)
    d, phi = 2.0 * math.cos(0.3), 0.3
    v, omega, _ = follow_step(distance_m=d, bearing_rad=phi, status=TRACKING,
                              steering_rad=0.0, free_way=True, speed_factor=1.0,
                              memory=FollowMemory(), params=p, range_m=2.0)
    np.testing.assert_allclose(command, [v, omega], rtol=1e-12)
    assert command[0] > 0.5 and command[1] > 0.3  # it moves: the stale (1, 0) was ignored
    # With a lead time the estimate is extrapolated along its velocity first.
    p_lead = FollowParams(velocity_feedforward=False, braking_decel_mps2=0.0, lead_time_s=0.5)
    moving = (pose[0] + 1.5, pose[1], 1.0, 0.0)  # 1.5 m ahead along W's x, moving +x
    dut, context = make(p_lead, distance_bearing=(1.0, 0.0), target=moving, pose=pose)
    lead_command, _ = update(dut, context)
    d_lead = 2.0 * math.cos(0.4)  # extrapolated 0.5 m: 2.0 m along W's x, heading 0.4
    v_lead, _, _ = follow_step(distance_m=d_lead, bearing_rad=-0.4, status=TRACKING,
                               steering_rad=0.0, free_way=True, speed_factor=1.0,
                               memory=FollowMemory(), params=p_lead, range_m=2.0)
    np.testing.assert_allclose(lead_command[0], v_lead, rtol=1e-12)


def test_repeated_updates_match_iterating_the_pure_law():
    dut, context = make(THESIS_WIRING, distance_bearing=(2.0, 0.2), target=(2.0, 0.4, 0.3, 0.0))
    simulator = Simulator(dut, context)
    memory = FollowMemory()
    p = dut.params
    n = 6
    simulator.AdvanceTo((n - 0.5) * p.period_s)  # updates at t = 0, dt, ..., (n-1) dt
    for _ in range(n):
        v, omega, memory = follow_step(distance_m=2.0, bearing_rad=0.2, status=TRACKING,
                                       steering_rad=0.0, free_way=True, speed_factor=1.0,
                                       memory=memory, params=p, target_forward_speed_mps=0.3,
                                       target_receding_speed_mps=2.0 * 0.3 / math.hypot(2.0, 0.4),
                                       line_of_sight_rate_radps=-0.4 * 0.3 / (2.0**2 + 0.4**2),
                                       range_m=math.hypot(2.0, 0.4))
    np.testing.assert_allclose(dut.GetOutputPort("velocity_command").Eval(context), [v, omega])
    np.testing.assert_allclose(context.get_discrete_state(1).CopyToVector(),
                               memory_vector(memory), rtol=1e-12)
    assert memory.distance_integral > 0  # the integral did accumulate across updates


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")
@pytest.mark.parametrize("status", list(TrackStatus))
def test_non_finite_inputs_give_a_finite_command_and_state(status):
    nan, inf = math.nan, math.inf
    dut, context = make(distance_bearing=(nan, inf), status=status, steering=nan, free_way=nan,
                        speed_factor=inf, target=(nan, 1.0, inf, nan), pose=(nan, 0.0, -inf))
    command, memory = update(dut, context)
    assert np.all(np.isfinite(command)) and np.all(np.isfinite(memory))
    dut, context = make(distance_bearing=(2.0, 0.1), status=status, steering=nan, free_way=0.0,
                        speed_factor=nan, target=(nan, nan, nan, nan), pose=(0.0, 0.0, nan))
    command, memory = update(dut, context)
    assert np.all(np.isfinite(command)) and np.all(np.isfinite(memory))


def test_non_finite_status_is_treated_as_not_tracking():
    dut, context = make(distance_bearing=(2.0, 0.1), status=math.nan)
    command, memory = update(dut, context)
    np.testing.assert_allclose(command, [0.0, 0.0])


def test_in_company_is_someone_but_the_target_near_the_robot():
    robot, target = (0.0, 0.0), (1.0, 0.0)
    assert not in_company(np.zeros((0, 2)), target, robot, 2.0)
    assert not in_company([[0.9, 0.1]], target, robot, 2.0)  # her own body on the lidar
    assert in_company([[0.9, 0.1], [0.5, 1.5]], target, robot, 2.0)
    assert not in_company([[0.9, 0.1], [0.5, 2.5]], target, robot, 2.0)  # too far
    assert not in_company([[0.5, 1.5]], target, robot, 0.0)  # switched off


def test_in_company_counts_only_those_who_walk():
    """With velocities and ``min_speed_mps``: a pillar or someone standing is no company,
    someone walking is, and so is a candidate whose velocity is not known yet."""
    robot, target, near = (0.0, 0.0), (1.0, 0.0), [[0.5, 1.5]]

    def company(velocity, min_speed=0.25):
        return in_company(near, target, robot, 2.0, velocities_W=[velocity],
                          min_speed_mps=min_speed)

    assert not company([0.0, 0.05]) and not company([0.2, 0.1])
    assert company([0.0, -0.3]) and company([1.2, 0.0])
    assert company([np.nan, np.nan])
    assert company([0.0, 0.0], min_speed=0.0)  # 0: every candidate
    # Only those measured walking, with unknown_counts False.
    assert not in_company(near, target, robot, 2.0, velocities_W=[[np.nan, np.nan]],
                          min_speed_mps=0.25, unknown_counts=False)
    assert in_company(near, target, robot, 2.0, velocities_W=[[1.2, 0.0]],
                      min_speed_mps=0.25, unknown_counts=False)


def test_in_company_the_cap_assumes_she_stops_hard():
    """Walking at 1 m/s 1.05 m ahead: alone the cap leaves room for her own stop over
    ``target_stop_time_s``; with a passer-by walking 1.5 m away only for the hardest stop
    people make, and the robot goes slower; with someone (or a pillar) standing there it
    is alone."""
    assert FollowParams().company_min_speed_mps == 0.4
    assert FollowParams().company_unknown_velocity

    def command(people):
        dut, context = make(distance_bearing=(1.05, 0.0), target=(1.05, 0.0, 1.0, 0.0),
                            pose=(0.0, 0.0, 0.0))
        if people is not None:
            rows = np.array(people, dtype=float).reshape(-1, 4)
            dut.GetInputPort("people_motion").FixValue(context, pack(rows))
        return update(dut, context)[0][0]

    alone, unconnected = command([[1.0, 0.05, 1.0, 0.0]]), command(None)
    assert alone == unconnected
    in_company_v = command([[1.0, 0.05, 1.0, 0.0], [0.3, -1.5, 0.0, 1.2]])
    assert in_company_v < alone - 0.2
    assert command([[1.0, 0.05, 1.0, 0.0], [0.3, -1.5, 0.0, 0.1]]) == alone  # standing
    # A thing's surface point sliding at 0.3 m/s: no company by default; a candidate of
    # unknown velocity (someone just come into view) is.
    assert command([[1.0, 0.05, 1.0, 0.0], [0.3, -1.5, 0.0, 0.3]]) == alone
    assert command([[1.0, 0.05, 1.0, 0.0], [0.3, -1.5, np.nan, np.nan]]) < alone - 0.2
