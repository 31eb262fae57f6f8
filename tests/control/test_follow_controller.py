"""The follow law (pure): references, bearing sign, blocked way, feed-forward, search, NaNs."""

import dataclasses
import itertools
import math

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed

from follower.control.follow_controller import FollowMemory, FollowParams, follow_step
from follower.control.pid import PidGains
from follower.conventions import TrackStatus

WAITING, TRACKING = TrackStatus.WAITING, TrackStatus.TRACKING
COASTING, LOST = TrackStatus.COASTING, TrackStatus.LOST

P = FollowParams()
KP_D, E0_D = P.distance_pid.kp, P.distance_pid.dead_band
KP_B, E0_B = P.bearing_pid.kp, P.bearing_pid.dead_band


def step(*, d=1.0, phi=0.0, status=TRACKING, steering=0.0, free_way=True, speed_factor=1.0,
         memory=None, params=P, forward=0.0, range_m=None, speed=None, company=False):
    return follow_step(distance_m=d, bearing_rad=phi, status=status, steering_rad=steering,
                       free_way=free_way, speed_factor=speed_factor,
                       memory=memory if memory is not None else FollowMemory(), params=params,
                       target_forward_speed_mps=forward, range_m=range_m,
                       target_speed_mps=speed, in_company=company)


def test_default_parameters_are_the_thesis_references():
    assert P.reference_distance_m == 1.0 and P.reference_bearing_rad == 0.0
    assert P.distance_pid.output_limit == 2.5  # top forward speed (standard conditions)
    P.validate()


def test_at_the_reference_with_a_still_target_it_stands_still():
    memory = FollowMemory()
    for _ in range(10):
        v, omega, memory = step(d=1.0, phi=0.0, memory=memory)
        assert (v, omega) == (0.0, 0.0)
    assert memory.active and memory.distance_integral == 0.0 and memory.bearing_integral == 0.0


def test_inside_the_dead_bands_it_stands_still():
    v, omega, _ = step(d=1.0 + 0.9 * E0_D, phi=-0.9 * E0_B)
    assert (v, omega) == (0.0, 0.0)


@pytest.mark.parametrize("phi", [0.05, 0.3, 1.0])
def test_bearing_sign_target_to_the_left_turns_left(phi):
    _, omega_left, _ = step(phi=phi)
    _, omega_right, _ = step(phi=-phi)
    assert omega_left > 0 > omega_right
    # First step: no derivative kick, no integral yet -> omega = Kp (phi - e0), clipped.
    expected = min(P.bearing_pid.output_limit, KP_B * (phi - E0_B))
    np.testing.assert_allclose([omega_left, omega_right], [expected, -expected])


@pytest.mark.parametrize("d", [1.2, 2.0, 5.0])
def test_too_far_drives_forward_by_the_closed_form(d):
    v, omega, _ = step(d=d)
    assert v > 0 and omega == 0.0
    np.testing.assert_allclose(v, min(P.distance_pid.output_limit, KP_D * (d - 1.0 - E0_D)))


def test_too_close_stops_or_backs_off_at_most_max_reverse():
    v, _, _ = step(d=0.5)
    assert v == -P.max_reverse_mps  # backs off to the reference, at most this fast
    assert step(d=0.5, params=FollowParams(max_reverse_mps=0.0))[0] == 0.0  # or stands
    params = FollowParams(max_reverse_mps=0.3)
    v, _, _ = step(d=0.8, params=params)
    np.testing.assert_allclose(v, KP_D * (0.8 - 1.0 + E0_D))
    v, _, _ = step(d=0.1, params=params)
    assert v == -0.3


def test_second_step_adds_integral_and_derivative():
    g = P.distance_pid
    _, _, memory = step(d=2.0, params=NO_CAP)
    v, _, memory2 = step(d=2.5, memory=memory, params=NO_CAP)
    E1, E2 = 1.0 - E0_D, 1.5 - E0_D
    expected = g.kp * E2 + g.ki * E1 * P.period_s + g.kd * (E2 - E1) / P.period_s
    np.testing.assert_allclose(v, expected)
    np.testing.assert_allclose(memory2.distance_integral, (E1 + E2) * P.period_s)
    np.testing.assert_allclose(memory2.distance_E, E2)


def test_turning_far_off_the_heading_slows_the_robot():
    v0, _, _ = step(d=2.0, phi=0.0)
    v1, _, _ = step(d=2.0, phi=1.0)
    v2, _, _ = step(d=2.0, phi=2.0)
    np.testing.assert_allclose(v1, v0 * math.cos(1.0))
    assert v2 == 0.0  # target behind the robot's side: turn first


def test_coasting_follows_the_prediction_like_tracking_without_racing():
    # Steering and slow approaches are the same as tracking.
    for d, phi in [(1.3, 0.3), (0.7, -0.2)]:
        tracking = step(d=d, phi=phi, status=TRACKING)
        coasting = step(d=d, phi=phi, status=COASTING)
        assert tracking[:2] == coasting[:2]
    # Far behind an unseen target, tracking would race to catch up; coasting keeps pace:
    # at most the target's own speed (or the search speed).
    v_track, omega_track, _ = step(d=2.0, phi=0.3, status=TRACKING, forward=0.8)
    v_coast, omega_coast, _ = step(d=2.0, phi=0.3, status=COASTING, forward=0.8)
    assert v_track > 0.8 and omega_coast == omega_track
    np.testing.assert_allclose(v_coast, 0.8)
    v_slow, _, _ = step(d=2.0, phi=0.0, status=COASTING, forward=0.1)
    np.testing.assert_allclose(v_slow, P.search_speed_mps)
    # Round a corner the prediction walks across the heading (forward 0.1 of its 0.9 m/s):
    # the robot keeps the prediction's pace, not the crawl of its forward share.
    v_corner, _, _ = step(d=2.0, phi=0.0, status=COASTING, forward=0.1, speed=0.9)
    np.testing.assert_allclose(v_corner, 0.9)


def test_blocked_way_steers_by_the_planner_and_uses_the_straight_line_range():
    # Target dead ahead behind an obstacle; the planner says go 0.4 rad left. The forward
    # distance d is ~0 while going round, the straight-line range is 2 m.
    v, omega, _ = step(d=0.05, phi=0.0, free_way=False, steering=0.2, range_m=2.0)
    assert KP_B * (0.2 - E0_B) < P.bearing_pid.output_limit  # not clipped
    np.testing.assert_allclose(omega, KP_B * (0.2 - E0_B))
    np.testing.assert_allclose(v, KP_D * (2.0 - 1.0 - E0_D) * math.cos(0.2))
    # Steering to the right while the target is to the left: the planner wins.
    _, omega, _ = step(d=2.0, phi=0.3, free_way=False, steering=-0.5, range_m=2.0)
    assert omega < 0
    # A free way ignores the steering direction; the thesis's law (forward_distance) also
    # the range, the default takes the distance error from the range.
    thesis = FollowParams(forward_distance=True)
    v, omega, _ = step(d=2.0, phi=0.3, free_way=True, steering=-0.5, range_m=9.0,
                       params=thesis)
    np.testing.assert_allclose(omega, KP_B * (0.3 - E0_B))
    np.testing.assert_allclose(v, KP_D * (2.0 - 1.0 - E0_D) * math.cos(0.3))
    v, omega, _ = step(d=2.0, phi=0.3, free_way=True, steering=-0.5, range_m=2.2)
    np.testing.assert_allclose(omega, KP_B * (0.3 - E0_B))
    np.testing.assert_allclose(v, KP_D * (2.2 - 1.0 - E0_D) * math.cos(0.3))


def test_blocked_way_without_a_range_uses_d_and_without_steering_uses_phi():
    v, omega, _ = step(d=2.0, phi=0.2, free_way=False, steering=0.4, range_m=None)
    np.testing.assert_allclose(v, KP_D * (1.0 - E0_D) * math.cos(0.4))
    v, omega, _ = step(d=2.0, phi=0.2, free_way=False, steering=math.nan, range_m=3.0)
    np.testing.assert_allclose(omega, KP_B * (0.2 - E0_B))


@pytest.mark.parametrize("factor, scale", [(0.5, 0.5), (0.0, 0.0), (1.0, 1.0), (1.7, 1.0),
                                           (-0.5, 0.0), (math.nan, 0.0)])
def test_speed_factor_scales_v_within_0_1(factor, scale):
    v_full, omega_full, _ = step(d=2.0, phi=0.1)
    v, omega, _ = step(d=2.0, phi=0.1, speed_factor=factor)
    np.testing.assert_allclose(v, scale * v_full)
    assert omega == omega_full  # turning is not slowed


NO_CAP = FollowParams(braking_decel_mps2=0.0)


def test_feed_forward_adds_the_targets_forward_speed():
    v, _, _ = step(d=1.0, forward=0.45, params=NO_CAP)
    np.testing.assert_allclose(v, 0.45)
    v, _, _ = step(d=1.5, forward=0.6, params=NO_CAP)
    np.testing.assert_allclose(v, KP_D * (0.5 - E0_D) + 0.6)
    # A target coming towards the robot counts as still (no feed-forward backwards).
    assert step(d=1.0, forward=-0.8)[0] == 0.0
    # Switched off: no feed-forward.
    assert step(d=1.0, forward=0.45, params=FollowParams(velocity_feedforward=False,
                                                         braking_decel_mps2=0.0))[0] == 0.0
    # Never beyond the top speed.
    assert step(d=5.0, forward=2.0)[0] == P.distance_pid.output_limit


@pytest.mark.parametrize("along, free_way, expected", [
    ("heading", True, 0.1), ("heading", False, 0.1),
    ("line_of_sight", True, 0.7), ("line_of_sight", False, 0.7),
    ("detour", True, 0.1), ("detour", False, 0.7),
])
def test_feed_forward_along_chooses_the_targets_speed(along, free_way, expected):
    # She walks across the robot's heading (0.1 m/s along it) but away along the line of
    # sight (0.7 m/s): the feed-forward is the speed that ``feedforward_along`` names.
    params = FollowParams(braking_decel_mps2=0.0, feedforward_along=along)
    v, _, _ = follow_step(distance_m=1.0, bearing_rad=0.0, status=TRACKING, steering_rad=0.0,
                          free_way=free_way, speed_factor=1.0, memory=FollowMemory(),
                          params=params, target_forward_speed_mps=0.1,
                          target_receding_speed_mps=0.7, range_m=1.0)
    np.testing.assert_allclose(v, expected)


def test_feed_forward_along_the_line_of_sight_also_sets_the_braking_room():
    # The braking cap's room for her stop, v_t T / 2, uses the same speed as the
    # feed-forward: 1.2 m/s along the line of sight (0 along the heading) gives the cap of
    # 1.2 m/s along the heading with ``feedforward_along`` "heading".
    params = FollowParams(feedforward_along="line_of_sight")
    a, tau, T = params.braking_decel_mps2, params.reaction_time_s, params.target_stop_time_s
    room = 0.1 + params.braking_margin_m + 1.2 * T / 2.0
    cap = math.sqrt((a * tau) ** 2 + 2.0 * a * room) - a * tau
    common = dict(distance_m=1.1, bearing_rad=0.0, status=TRACKING, steering_rad=0.0,
                  free_way=True, speed_factor=1.0, range_m=1.1)
    v, _, _ = follow_step(**common, memory=FollowMemory(), params=params,
                          target_forward_speed_mps=0.0, target_receding_speed_mps=1.2)
    assert 1.0 < cap < 1.2 + KP_D * (0.1 - E0_D)  # the cap binds
    np.testing.assert_allclose(v, cap)
    heading = FollowParams(feedforward_along="heading")
    v_heading, _, _ = follow_step(**common, memory=FollowMemory(), params=heading,
                                  target_forward_speed_mps=1.2, target_receding_speed_mps=0.0)
    np.testing.assert_allclose(v_heading, cap)
    v_heading, _, _ = follow_step(**common, memory=FollowMemory(), params=heading,
                                  target_forward_speed_mps=0.0, target_receding_speed_mps=1.2)
    np.testing.assert_allclose(v_heading, KP_D * (0.1 - E0_D))  # no feed-forward


def test_an_unknown_feedforward_along_is_refused():
    with pytest.raises(ValueError, match="feedforward_along"):
        FollowParams(feedforward_along="sideways").validate()


def test_feed_forward_is_scaled_by_the_speed_factor_and_heading_term():
    v, _, _ = step(d=1.0, phi=0.5, forward=0.6, speed_factor=0.5, params=NO_CAP)
    np.testing.assert_allclose(v, 0.6 * 0.5 * math.cos(0.5))


def test_waiting_stands_still_whatever_it_is_told():
    for d, phi, forward in [(5.0, 0.5, 1.0), (0.2, -1.0, 0.0)]:
        v, omega, memory = step(d=d, phi=phi, status=WAITING, forward=forward)
        assert (v, omega) == (0.0, 0.0)
        assert not memory.active


def test_lost_far_away_drives_towards_it_at_most_search_speed():
    v, omega, memory = step(d=5.0, phi=0.2, status=LOST, forward=2.0)
    # PID demand 3.97 m/s, slowed by cos(phi), no feed-forward: capped at the search speed
    # (a cap on the speed actually commanded).
    np.testing.assert_allclose(v, P.search_speed_mps)
    np.testing.assert_allclose(omega, KP_B * (0.2 - E0_B))
    # Searching does not move the side to search on: that is where it was last *seen*.
    assert memory.active and memory.last_bearing_rad == FollowMemory().last_bearing_rad
    # It goes to within search_arrive_m of the last estimate; below the search speed the
    # PID demand is kept as is.
    v, _, memory = step(d=P.search_arrive_m + 0.4, status=LOST)
    np.testing.assert_allclose(v, KP_D * (0.4 - E0_D))
    assert v < P.search_speed_mps and not memory.search_turning


@pytest.mark.parametrize("last_bearing, sign", [(0.4, 1.0), (-0.3, -1.0), (0.0, 1.0)])
def test_lost_near_turns_on_the_spot_towards_the_side_last_seen(last_bearing, sign):
    memory = FollowMemory(last_bearing_rad=last_bearing, active=True, distance_integral=0.3)
    v, omega, new = step(d=0.8 * P.search_arrive_m, phi=-0.1, status=LOST, memory=memory)
    assert v == 0.0
    assert omega == sign * P.search_omega_radps
    assert new.last_bearing_rad == last_bearing and not new.active and new.search_turning
    assert new.distance_integral == 0.0  # the PIDs start afresh at re-acquisition


def test_lost_search_remembers_the_side_of_the_last_estimate():
    memory = FollowMemory()
    _, _, memory = step(d=2.0, phi=-0.6, status=TRACKING, memory=memory)
    _, _, memory = step(d=1.5, phi=-0.5, status=LOST, memory=memory)  # going there
    assert not memory.search_turning
    for d in (0.4, 0.9, 2.0):  # arrived: turns right, where it was last seen, every step,
        v, omega, memory = step(d=d, phi=0.0, status=LOST, memory=memory)  # latched
        assert v == 0.0 and omega == -P.search_omega_radps and memory.search_turning
    # Found again: the latch is released.
    _, _, memory = step(d=1.2, phi=0.1, status=TRACKING, memory=memory)
    assert not memory.search_turning


def test_lost_with_every_direction_blocked_turns_at_once():
    v, omega, memory = step(d=3.0, phi=0.3, status=LOST, speed_factor=0.0, free_way=False,
                            memory=FollowMemory(last_bearing_rad=0.2))
    assert v == 0.0 and omega == P.search_omega_radps and memory.search_turning


def test_lost_with_no_estimate_turns_on_the_spot():
    memory = FollowMemory(last_bearing_rad=-0.2)
    v, omega, _ = step(d=math.nan, phi=math.nan, status=LOST, memory=memory)
    assert v == 0.0 and omega == -P.search_omega_radps


def test_first_step_after_waiting_has_no_derivative_kick():
    params = FollowParams(distance_pid=PidGains(kp=0.0, kd=1.0, output_limit=2.5),
                          bearing_pid=PidGains(kp=0.0, kd=1.0, output_limit=1.2))
    v, omega, memory = step(d=3.0, phi=0.5, params=params)
    assert (v, omega) == (0.0, 0.0)
    v, omega, _ = step(d=3.1, phi=0.51, params=params, memory=memory)
    np.testing.assert_allclose([v, omega], [0.1 / P.period_s * math.cos(0.51), 0.01 / P.period_s])


VALUES = [0.0, 1.5, -0.7, math.nan, math.inf, -math.inf]


def test_non_finite_inputs_never_give_non_finite_outputs():
    rng = np.random.default_rng(11)
    memory_finite = FollowMemory(distance_integral=0.2, distance_E=0.1, bearing_integral=-0.1,
                                 bearing_E=0.05, last_bearing_rad=0.3, active=True)
    cases = list(itertools.product(list(TrackStatus), VALUES, VALUES))
    for status, d, phi in cases:
        others = rng.choice(VALUES, size=4)
        for free_way in (True, False):
            v, omega, memory = step(d=d, phi=phi, status=status, free_way=free_way,
                                    steering=float(others[0]), speed_factor=float(others[1]),
                                    forward=float(others[2]), range_m=float(others[3]),
                                    memory=memory_finite)
            where = (status, d, phi, free_way, others)
            assert math.isfinite(v) and math.isfinite(omega), where
            assert all(math.isfinite(x) for x in (
                memory.distance_integral, memory.distance_E, memory.bearing_integral,
                memory.bearing_E, memory.last_bearing_rad)), where
            assert -P.max_reverse_mps <= v <= P.distance_pid.output_limit, where
            assert abs(omega) <= P.bearing_pid.output_limit, where


def test_outputs_stay_within_the_limits_for_random_inputs():
    rng = np.random.default_rng(5)
    params = FollowParams(max_reverse_mps=0.4)
    memory = FollowMemory()
    for _ in range(500):
        v, omega, memory = step(
            d=float(rng.uniform(-1, 8)), phi=float(rng.uniform(-math.pi, math.pi)),
            status=int(rng.integers(0, len(TrackStatus))),
            steering=float(rng.uniform(-math.pi, math.pi)),
            free_way=bool(rng.integers(0, 2)), speed_factor=float(rng.uniform(-0.5, 1.5)),
            forward=float(rng.uniform(-3, 3)), range_m=float(rng.uniform(0, 8)),
            memory=memory, params=params)
        assert -0.4 <= v <= params.distance_pid.output_limit
        assert abs(omega) <= params.bearing_pid.output_limit


@pytest.mark.parametrize("kwargs, field", [
    ({"reference_distance_m": 0.0}, "FollowParams.reference_distance_m"),
    ({"period_s": -0.05}, "FollowParams.period_s"),
    ({"period_s": math.nan}, "FollowParams.period_s"),
    ({"max_reverse_mps": -0.1}, "FollowParams.max_reverse_mps"),
    ({"search_omega_radps": -1.0}, "FollowParams.search_omega_radps"),
    ({"search_speed_mps": math.inf}, "FollowParams.search_speed_mps"),
    ({"distance_pid": PidGains(kp=-1.0)}, "FollowParams.distance_pid.kp"),
    ({"bearing_pid": PidGains(output_limit=0.0)}, "FollowParams.bearing_pid.output_limit"),
    ({"bearing_pid": PidGains(anti_windup_ka=2.0)}, "FollowParams.bearing_pid.anti_windup_ka"),
])
def test_params_validation_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        FollowParams(**kwargs).validate()


def test_params_load_from_yaml_typed():
    params = yaml_load_typed(schema=FollowParams, data="""
reference_distance_m: 1.5
distance_pid: {kp: 0.8, ki: 0.1, output_limit: 2.0}
velocity_feedforward: false
""")
    assert params.reference_distance_m == 1.5 and params.velocity_feedforward is False
    assert params.distance_pid.kp == 0.8 and params.distance_pid.output_limit == 2.0
    assert params.bearing_pid == FollowParams().bearing_pid
    params.validate()
    v, _, _ = step(d=1.5, forward=0.5, params=params)
    assert v == 0.0  # at the new reference, no feed-forward


# ---------------------------------------------------------------------------------------
# Integral windup against the limits applied after the PID


def follow_a_point_target(memory, *, target_m, robot_m, steps, target_speed_mps=0.0,
                          speed_factor=1.0, params=P):
    """Kinematic loop on a line: the robot moves at the commanded v (the target ahead)."""
    for _ in range(steps):
        target_m += target_speed_mps * P.period_s
        d = target_m - robot_m
        v, _, memory = step(d=d, forward=target_speed_mps, speed_factor=speed_factor,
                            params=params,
                            memory=memory, range_m=d)
        robot_m += v * P.period_s
    return memory, target_m, robot_m


def test_being_held_back_by_the_planner_does_not_wind_up_the_distance_integral():
    memory, target, robot = follow_a_point_target(
        FollowMemory(), target_m=3.0, robot_m=0.0, steps=round(10.0 / P.period_s),
        speed_factor=0.0)
    assert robot == 0.0  # held back
    closest = math.inf
    for _ in range(round(10.0 / P.period_s)):
        memory, target, robot = follow_a_point_target(memory, target_m=target, robot_m=robot,
                                                      steps=1)
        closest = min(closest, target - robot)
    assert closest > P.reference_distance_m - 0.2


def test_standing_too_close_does_not_wind_up_the_distance_integral():
    # The plain braking curve with a 0.2 m margin (it sets the distance the robot settles at
    # behind a 0.8 m/s walker: the reference).
    params = FollowParams(target_stop_time_s=0.0, braking_margin_m=0.2, braking_decel_mps2=1.2,
                          reaction_time_s=0.0, max_reverse_mps=0.0)

    def lag_after_walking_off(stand_s):
        memory, target, robot = follow_a_point_target(
            FollowMemory(), target_m=0.8, robot_m=0.0, steps=round(stand_s / P.period_s),
            params=params)
        assert robot == 0.0  # too close: it stands (no reverse)
        _, target, robot = follow_a_point_target(
            memory, target_m=target, robot_m=robot, steps=round(10.0 / P.period_s),
            target_speed_mps=0.8, params=params)
        return target - robot

    fresh = lag_after_walking_off(0.0)
    assert abs(fresh - P.reference_distance_m) <= E0_D + 1e-3
    np.testing.assert_allclose(lag_after_walking_off(60.0), fresh, atol=0.05)


def braking_cap(room, params=P):
    """sqrt((a tau)^2 + 2 a room) - a tau, the closed form of the cap."""
    a, tau = params.braking_decel_mps2, params.reaction_time_s
    return math.sqrt((a * tau) ** 2 + 2 * a * room) - a * tau


def stop_gap(d, u, v_t, decel_t, params=P, dt=1e-4):
    """The gap left when the target, ``d`` ahead at ``v_t``, brakes at ``decel_t`` and the
    robot at ``u`` brakes at ``a`` ``tau`` later (both integrated until they stand)."""
    x_r, x_t, vr, vt = 0.0, d, u, v_t
    for k in range(int(5.0 / dt)):
        vt = max(0.0, vt - decel_t * dt)
        if k * dt >= params.reaction_time_s:
            vr = max(0.0, vr - params.braking_decel_mps2 * dt)
        x_t, x_r = x_t + vt * dt, x_r + vr * dt
    return x_t - x_r


def test_the_braking_cap_does_not_wind_up_the_distance_integral():
    # A target walking faster than the braking curve allows at the reference: the cap binds
    # for a long time with a positive error; the integral must not grow meanwhile.
    memory = FollowMemory()
    stop_dead = FollowParams(target_stop_time_s=0.0)  # the cap ignores the target's speed
    for _ in range(600):  # 60 s
        v, _, memory = step(d=1.1, phi=0.0, forward=1.2, memory=memory, params=stop_dead)
    np.testing.assert_allclose(v, braking_cap(0.1 + P.braking_margin_m))
    assert memory.distance_integral == 0.0
    # Without the cap the same walk integrates.
    free = FollowParams(braking_decel_mps2=0.0)
    memory = FollowMemory()
    for _ in range(10):
        _, _, memory = step(d=1.1, phi=0.0, forward=1.2, memory=memory, params=free)
    assert memory.distance_integral > 0.0


def test_the_braking_cap_stops_the_robot_margin_inside_the_reference():
    """v <= sqrt((a tau)^2 + 2 a R) - a tau with R = e_d + margin + v_t T / 2: at that
    speed, seeing the stop tau late and braking at a, the robot covers exactly R more than
    the target stopping in T. Checked by stepping both through the stop."""
    for d, v_t in [(1.1, 2.0), (1.05, 1.2), (1.2, 0.8)]:
        room = d - 1.0 + P.braking_margin_m + v_t * P.target_stop_time_s / 2
        v, _, _ = step(d=d, phi=0.0, forward=v_t)
        np.testing.assert_allclose(v, min(braking_cap(room), v_t + KP_D * (d - 1.0 - E0_D)))
        # At the cap's speed (the fastest the robot may go), behind her stop in T:
        np.testing.assert_allclose(stop_gap(d, braking_cap(room), v_t, v_t / P.target_stop_time_s),
                                   1.0 - P.braking_margin_m, atol=2e-3)
    # A target that stopped: the plain braking curve, nothing forward once inside the margin.
    assert step(d=0.9, phi=0.0, forward=0.0, params=FollowParams(max_reverse_mps=0.0))[0] \
        == pytest.approx(0.0, abs=1e-12)
    stop_dead = FollowParams(target_stop_time_s=0.0)
    np.testing.assert_allclose(step(d=1.3, phi=0.0, forward=1.0, params=stop_dead)[0],
                               braking_cap(0.3 + P.braking_margin_m))


@pytest.mark.parametrize("b", [0.0, 3.0, 2.0])
def test_in_company_the_cap_assumes_she_stops_at_company_stop_decel(b):
    """In company the target's room is ``v_t^2 / (2 b)`` (0: none, she may stop dead): the
    cap's speed then stops the robot exactly ``margin`` inside the reference behind a
    target that brakes at ``b``; alone, her room over ``target_stop_time_s`` is larger."""
    params = FollowParams(company_stop_decel_mps2=b)
    for d, v_t in [(1.1, 1.3), (1.3, 0.9), (1.6, 0.6)]:
        room = d - 1.0 + P.braking_margin_m + (v_t * v_t / (2 * b) if b else 0.0)
        v, _, _ = step(d=d, forward=v_t, params=params, company=True)
        np.testing.assert_allclose(v, min(braking_cap(room), v_t + KP_D * (d - 1.0 - E0_D)))
        if b:
            np.testing.assert_allclose(stop_gap(d, braking_cap(room), v_t, b),
                                       1.0 - P.braking_margin_m, atol=2e-3)
        assert v <= step(d=d, forward=v_t, params=params)[0]  # alone: more room
        # Not tracking (coasting): no room for her stop, in company or not.
        coast = step(d=d, forward=v_t, params=params, company=True, status=COASTING)[0]
        assert coast <= braking_cap(d - 1.0 + P.braking_margin_m) + 1e-12


KEEPS = FollowParams(stop_keeps_decel=True)
FRESH_T = FollowParams(stop_keeps_decel=False)  # sessions 5-12: a fresh T from any speed


def test_behind_a_steady_walker_a_stop_that_keeps_its_deceleration_changes_nothing():
    """At a steady pace (her speed is her pace) the cap is the same with and without
    ``stop_keeps_decel``, step after step."""
    for d, v_t in [(1.1, 1.2), (1.3, 0.9), (1.05, 0.5)]:
        m_off = m_on = FollowMemory()
        for _ in range(20):
            v_off, _, m_off = step(d=d, forward=v_t, speed=v_t, memory=m_off, params=FRESH_T)
            v_on, _, m_on = step(d=d, forward=v_t, speed=v_t, memory=m_on, params=KEEPS)
            assert v_on == v_off
        assert m_on.target_pace_mps == v_t


@pytest.mark.parametrize("slowed_to", [1.0, 0.85, 0.75])
def test_half_way_through_a_stop_she_has_only_the_rest_of_it(slowed_to):
    """Walking at her pace p, then slowing fast to s: her room is what is left of a stop
    at p / T from s, ``s^2 T / (2 p)`` (``p`` decayed by one period). At the cap's speed the
    robot then stops exactly ``margin`` inside the reference behind her if she keeps
    braking at ``p / T``; the old rule (a fresh ``T`` from ``s``) gives her more room than
    that and leaves the robot closer. (At a reaction time of 0.27 s, where the cap binds
    at d = 1.25 m for each of these speeds.)"""
    keeps = dataclasses.replace(KEEPS, reaction_time_s=0.27)
    fresh = dataclasses.replace(FRESH_T, reaction_time_s=0.27)
    pace, d, T = 1.2, 1.25, keeps.target_stop_time_s
    memory = FollowMemory()
    for _ in range(10):
        _, _, memory = step(d=d, forward=pace, speed=pace, memory=memory, params=keeps)
    v_on, _, after = step(d=d, forward=slowed_to, speed=slowed_to, memory=memory,
                          params=keeps)
    p = pace - keeps.pace_decay_mps2 * keeps.period_s
    assert after.target_pace_mps == pytest.approx(p)
    room = d - 1.0 + keeps.braking_margin_m + slowed_to * T / 2 * (slowed_to / p)
    pid = slowed_to + KP_D * (d - 1.0 - E0_D)
    np.testing.assert_allclose(v_on, min(braking_cap(room, keeps), pid))
    assert braking_cap(room, keeps) < pid  # the cap binds
    np.testing.assert_allclose(stop_gap(d, v_on, slowed_to, p / T, keeps),
                               1.0 - keeps.braking_margin_m, atol=2e-3)
    v_off, _, _ = step(d=d, forward=slowed_to, speed=slowed_to, memory=memory,
                       params=fresh)
    assert v_off > v_on
    assert stop_gap(d, v_off, slowed_to, p / T, keeps) < 1.0 - keeps.braking_margin_m - 0.01


def test_her_pace_follows_her_speed_up_at_once_down_at_the_decay_and_resets_unseen():
    memory = FollowMemory()
    for speed in (0.5, 1.3):
        _, _, memory = step(forward=speed, speed=speed, memory=memory, params=KEEPS)
        assert memory.target_pace_mps == speed
    for k in range(1, 4):  # she stops dead: the pace comes down at the decay
        _, _, memory = step(forward=0.0, speed=0.0, memory=memory, params=KEEPS)
        assert memory.target_pace_mps == pytest.approx(1.3 - k * KEEPS.pace_decay_mps2
                                                       * KEEPS.period_s)
    _, _, memory = step(forward=0.0, speed=0.0, memory=memory, params=KEEPS, status=COASTING)
    assert memory.target_pace_mps == 0.0
    with pytest.raises(ValueError, match="pace_decay_mps2"):
        FollowParams(pace_decay_mps2=-0.5).validate()


def test_with_coast_room_a_coast_walks_off_her_stops_room_then_she_may_stand():
    """``coast_room``: c seconds into a coast her room is ``v_t (T / 2 - c)`` (alone), so
    the cap falls from the tracked one to the dead-stop one over ``T / 2``, and stays
    there; without it, none from the first coasting step. Her pace is kept through it."""
    coast = FollowParams(coast_room=True, coast_catch_up_mps=5.0)
    d, v_t = 1.4, 1.0
    _, _, memory = step(d=d, forward=v_t, speed=v_t, params=coast)
    assert memory.coast_s == 0.0
    dead = braking_cap(d - 1.0 + P.braking_margin_m)
    for k in range(1, 8):
        v, _, memory = step(d=d, forward=v_t, speed=v_t, params=coast, memory=memory,
                            status=COASTING)
        c = k * P.period_s
        assert memory.coast_s == pytest.approx(c) and memory.target_pace_mps == v_t
        her = max(0.0, v_t * (P.target_stop_time_s / 2.0 - c))
        assert v == pytest.approx(braking_cap(d - 1.0 + P.braking_margin_m + her))
        assert v >= dead - 1e-12
    assert v == pytest.approx(dead)  # 0.7 s > T / 2: she may have stopped at the prediction
    plain = FollowParams(coast_catch_up_mps=5.0)
    v, _, memory = step(d=d, forward=v_t, speed=v_t, params=plain, status=COASTING)
    assert v == pytest.approx(dead) and memory.coast_s == pytest.approx(P.period_s)
    # Seen again: the count restarts.
    _, _, memory = step(d=d, forward=v_t, speed=v_t, params=coast, memory=memory)
    assert memory.coast_s == 0.0


def test_bearing_feed_forward_adds_the_line_of_sight_rate_only_while_the_way_is_free():
    memory = FollowMemory()
    _, omega, _ = follow_step(distance_m=1.0, bearing_rad=0.0, status=TRACKING,
                              steering_rad=0.0, free_way=True, speed_factor=1.0, memory=memory,
                              params=P, line_of_sight_rate_radps=0.4)
    assert omega == pytest.approx(0.4)
    _, omega, _ = follow_step(distance_m=1.0, bearing_rad=0.0, status=TRACKING,
                              steering_rad=0.0, free_way=True, speed_factor=1.0, memory=memory,
                              params=P, line_of_sight_rate_radps=9.0)
    assert omega == P.bearing_pid.output_limit  # clipped to the PID's limit
    # Steering round an obstacle: the planner's direction alone.
    _, omega, _ = follow_step(distance_m=2.0, bearing_rad=0.0, status=TRACKING,
                              steering_rad=0.3, free_way=False, speed_factor=1.0,
                              memory=memory, params=P, line_of_sight_rate_radps=0.4)
    assert omega == pytest.approx(KP_B * (0.3 - E0_B))
    # Searching for a lost target (going to where it was last seen): no feed-forward.
    _, omega, _ = follow_step(distance_m=3.0, bearing_rad=0.0, status=LOST,
                              steering_rad=0.0, free_way=True, speed_factor=1.0,
                              memory=memory, params=P, line_of_sight_rate_radps=0.4)
    assert omega == 0.0


def circle_follow(params, radius_m=3.0, speed_mps=0.9, duration_s=40.0, dt=0.1):
    """A perfect estimate of a target walking a circle (CCW), a unicycle robot starting 1 m
    behind it; returns the bearings of the last half."""
    w = speed_mps / radius_m
    gap = 1.0 / radius_m  # 1 m of arc behind
    pose = np.array([radius_m * math.cos(-gap), radius_m * math.sin(-gap), math.pi / 2 - gap])
    memory, bearings = FollowMemory(), []
    for k in range(int(duration_s / dt)):
        a = w * k * dt
        target = radius_m * np.array([math.cos(a), math.sin(a)])
        velocity = speed_mps * np.array([-math.sin(a), math.cos(a)])
        rel = target - pose[:2]
        phi = math.atan2(rel[1], rel[0]) - pose[2]
        phi = math.atan2(math.sin(phi), math.cos(phi))
        d = math.hypot(*rel) * math.cos(phi)
        rate = (rel[0] * velocity[1] - rel[1] * velocity[0]) / (rel @ rel)
        forward = velocity @ [math.cos(pose[2]), math.sin(pose[2])]
        v, omega, memory = follow_step(
            distance_m=d, bearing_rad=phi, status=TRACKING, steering_rad=0.0, free_way=True,
            speed_factor=1.0, memory=memory, params=params, target_forward_speed_mps=forward,
            line_of_sight_rate_radps=rate, range_m=math.hypot(*rel))
        pose = pose + dt * np.array([v * math.cos(pose[2]), v * math.sin(pose[2]), omega])
        if k * dt > duration_s / 2:
            bearings.append(phi)
    return np.array(bearings)


def test_on_a_circle_the_bearing_feed_forward_removes_the_lag_to_the_side_of_the_turn():
    # Without it, P control holds the turn rate v / R with a steady bearing error of
    # about v / (R Kp) (0.9 / (3 * 2) = 0.15 rad at Kp 2, less the dead band), to the left
    # (CCW).
    slow = PidGains(kp=2.0, kd=0.05, dead_band=0.005, output_limit=2.0)
    lagging = circle_follow(FollowParams(bearing_feedforward=False, bearing_pid=slow))
    assert 0.1 < np.mean(lagging) < 0.2
    fed = circle_follow(FollowParams(bearing_pid=slow))
    assert abs(np.mean(fed)) < 0.2 * np.mean(lagging)
    # At the default gain (6), P alone lags a third as much, v / (R Kp); the default
    # integral (the target's, while she is seen on a free way) takes most of the rest.
    assert (P.bearing_pid.kp, P.bearing_pid.ki) == (6.0, 0.5)
    p_only = PidGains(kp=6.0, kd=0.05, dead_band=0.005, output_limit=2.0)
    stiff = circle_follow(FollowParams(bearing_feedforward=False, bearing_pid=p_only))
    assert np.mean(stiff) == pytest.approx(0.9 / (3.0 * 6.0), abs=0.015)
    integrated = circle_follow(FollowParams(bearing_feedforward=False))
    assert abs(np.mean(integrated)) < 0.5 * np.mean(stiff)
    assert abs(np.mean(circle_follow(FollowParams()))) < 0.2 * np.mean(stiff)


def test_the_bearing_integral_is_the_targets_only():
    """With Ki > 0 the bearing integral integrates while the way to her is free and she is
    seen; steering round an obstacle (or coasting) it holds and does not act, so the detour's
    steering is not carried into the follow after it."""
    params = FollowParams(bearing_pid=PidGains(kp=2.0, ki=1.0, output_limit=1.2))
    memory = FollowMemory()
    for _ in range(5):
        _, _, memory = step(phi=0.1, memory=memory, params=params)
    held = memory.bearing_integral
    assert held == pytest.approx(5 * 0.1 * params.period_s)
    for kwargs in ({"free_way": False, "steering": 0.5}, {"status": COASTING}):
        m = memory
        for _ in range(5):
            _, omega, m = step(phi=0.1, memory=m, params=params, **kwargs)
        assert m.bearing_integral == held
    _, omega_detour, _ = step(phi=0.1, free_way=False, steering=0.1, memory=memory,
                              params=params)
    _, omega_free, _ = step(phi=0.1, memory=memory, params=params)
    assert omega_free == pytest.approx(omega_detour + params.bearing_pid.ki * held)


def test_the_range_instead_of_the_forward_distance_at_a_large_bearing():
    """She came out from behind the table the robot went round: 2.5 m away, 70 deg to the
    right, the forward distance is 0.86 m. The thesis's law (d = r cos phi) nearly stops to
    turn; with ``forward_distance`` False the range says she is far and it drives on
    (slowed by the heading factor cos e_phi)."""
    r, phi = 2.5, math.radians(-70.0)
    kwargs = dict(d=r * math.cos(phi), phi=phi, range_m=r, forward=0.3)
    assert not P.forward_distance  # the default
    v_thesis, _, _ = step(**kwargs, params=FollowParams(forward_distance=True))
    v_range, _, _ = step(**kwargs)
    assert v_thesis < 0.1 and v_range > 0.5
    # Straight ahead the two are the same law.
    same = dict(d=1.5, phi=0.0, range_m=1.5, forward=0.8)
    assert step(**same)[0] == step(**same, params=FollowParams(forward_distance=True))[0]
