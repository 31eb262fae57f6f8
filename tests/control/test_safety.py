"""The safety layer: stops before anyone at 0.5 m whatever the command; gives way."""

import dataclasses
import math

import numpy as np
import pytest

from follower.control.safety import (
    NONE,
    OBSTACLE,
    REAR_BLOCKED,
    YIELDING,
    SafetyParams,
    safe_command,
    speed_cap,
    yield_clear,
    yield_speed,
    yield_veer,
)
from follower.control.safety_geometry import (
    arc_contact_m,
    closest_approach,
    closest_gap,
    in_corridor,
    meets,
    nearest_ahead,
    returns_now_B,
    shortfall_s,
    since_scan_B,
    walker_of_returns,
)

P = SafetyParams()
FOOT = 0.31


def closing_run(v_cmd, person_x, dt=0.01, decel=1.5, steps=800):
    """A robot from rest at x = 0 commanded v_cmd (a stubborn follow law), accelerating and
    braking at most ``decel`` (the drive's limit), the command through the safety layer at
    10 Hz (held)."""
    x, v, cmd = 0.0, 0.0, 0.0
    closest = np.inf
    for k in range(steps):
        if k % 10 == 0:
            cmd, _, _ = safe_command(v_cmd, 0.0, people_B=[[person_x - x, 0.0]],
                                     returns_B=[[person_x - x, 0.0]], footprint_radius_m=FOOT,
                                     params=SafetyParams(max_reverse_mps=0.0))
        v = max(cmd, v - decel * dt) if cmd < v else min(cmd, v + decel * dt)
        x += v * dt
        closest = min(closest, person_x - x)
    return closest, v


@pytest.mark.parametrize("v_cmd", [0.5, 1.0, 2.5])
@pytest.mark.parametrize("start_gap", [1.0, 2.0, 4.0])
def test_the_robot_stops_before_any_person_at_05_m_whatever_the_command(v_cmd, start_gap):
    closest, v_end = closing_run(v_cmd, start_gap)
    if start_gap > P.min_person_distance_m:
        assert closest >= P.min_person_distance_m - 0.02
    assert abs(v_end) < 1e-9


def test_the_cap_closed_form():
    assert speed_cap(0.5, P) == 0.0 and speed_cap(0.3, P) == 0.0
    np.testing.assert_allclose(speed_cap(1.5, P), np.sqrt(2 * 1.2 * 1.0) - 1.2 * 0.1)
    # Someone walking away at 1.2 m/s needs 1.2^2 / (2 * 3) = 0.24 m to stop.
    np.testing.assert_allclose(speed_cap(1.5, P, away_mps=1.2),
                               np.sqrt(2 * 1.2 * (1.0 + 0.24)) - 1.2 * 0.1)
    assert speed_cap(1.5, P, away_mps=-1.0) == speed_cap(1.5, P)  # coming nearer: no room
    assert speed_cap(0.5, P, away_mps=1.2) == 0.0  # never into d_min
    assert speed_cap(1.5, SafetyParams(person_decel_mps2=0.0), away_mps=1.2) == speed_cap(1.5, P)


@pytest.mark.parametrize("v_person", [0.8, 1.2, 1.5])
def test_behind_a_walker_who_stops_at_the_assumed_limit_the_robot_keeps_d_min(v_person):
    """A person 1.0 m ahead walks away at v, the robot follows at the cap (drive braking
    1.5 m/s^2, commands at 10 Hz); she stops at person_decel_mps2: the robot still stops at
    least d_min short of her."""
    dt, b = 0.01, P.person_decel_mps2
    x_p, v_p, x, v, cmd = 1.0, v_person, 0.0, v_person, v_person
    closest = np.inf
    for k in range(600):
        stopping = k * dt >= 2.0
        if k % 10 == 0:
            gap = x_p - x
            cmd, _, _ = safe_command(5.0, 0.0, people_B=[[gap, 0.0]], returns_B=[[gap, 0.0]],
                                     footprint_radius_m=FOOT, params=P,
                                     velocities_B=[[v_p, 0.0]])
        v = max(cmd, v - 1.5 * dt) if cmd < v else min(cmd, v + 1.5 * dt)
        x += v * dt
        v_p = max(0.0, v_p - b * dt) if stopping else v_p
        x_p += v_p * dt
        closest = min(closest, x_p - x)
    assert v == 0.0 and v_p == 0.0
    assert closest >= P.min_person_distance_m - 0.01


def test_people_beside_the_path_or_behind_do_not_brake():
    for person in ([1.0, 0.8], [-0.7, 0.0]):
        assert safe_command(1.0, 0.2, people_B=[person], returns_B=[person],
                            footprint_radius_m=FOOT, params=P) == (1.0, 0.2, 0)


def test_giving_way_backs_off_when_the_rear_is_free_and_stands_when_not():
    v, omega, rule = safe_command(0.0, 0.3, people_B=[[0.45, 0.0]], returns_B=[[0.45, 0.0]],
                                  footprint_radius_m=FOOT, params=P, velocities_B=[[-0.5, 0.0]])
    assert rule == 2 and v == pytest.approx(-min(P.max_reverse_mps, 1.5 * 0.15))
    assert omega == 0.3
    wall_behind = [[0.45, 0.0], [-0.6, 0.05]]
    v, omega, rule = safe_command(0.5, 0.3, people_B=[[0.45, 0.0]], returns_B=wall_behind,
                                  footprint_radius_m=FOOT, params=P, velocities_B=[[-0.5, 0.0]])
    assert (v, omega, rule) == (0.0, 0.3, 1)  # outside the turning circle: it may turn


@pytest.mark.parametrize("behind_x, blocked", [(-0.5, True), (-0.78, True), (-0.85, False),
                                                (-2.0, False)])
def test_backing_up_needs_a_free_rear(behind_x, blocked):
    """Rule 4: a reverse command (the follow law backing off to the reference) goes through
    only with no return within the body plus rear_clearance_m (0.31 + 0.5 m) behind."""
    returns = [[1.5, 0.0], [behind_x, 0.1]]
    v, omega, rule = safe_command(-0.15, 0.2, people_B=[], returns_B=returns,
                                  footprint_radius_m=FOOT, params=P)
    assert omega == 0.2
    assert (v, rule) == ((0.0, REAR_BLOCKED) if blocked else (-0.15, 0))
    # Beside the rear corridor does not block; forward commands never check it.
    assert safe_command(-0.15, 0.0, people_B=[], returns_B=[[behind_x, 0.9]],
                        footprint_radius_m=FOOT, params=P) == (-0.15, 0.0, 0)
    assert safe_command(0.4, 0.0, people_B=[], returns_B=returns, footprint_radius_m=FOOT,
                        params=P) == (0.4, 0.0, 0)


def test_someone_standing_close_is_not_given_way_to_and_the_robot_may_turn_away():
    # A person (or a pillar as thin as one) 0.45 m ahead who does not move: stop, keep turning.
    v, omega, rule = safe_command(0.5, 0.3, people_B=[[0.45, 0.0]], returns_B=[[0.45, 0.0]],
                                  footprint_radius_m=FOOT, params=P, velocities_B=[[0.0, 0.0]])
    assert (v, omega, rule) == (0.0, 0.3, 1)
    # Inside the turning circle (footprint + turn clearance) the turn stops too.
    close = FOOT + P.turn_clearance_m - 0.01
    v, omega, rule = safe_command(0.5, 0.3, people_B=[[close, 0.0]], returns_B=[[close, 0.0]],
                                  footprint_radius_m=FOOT, params=P, velocities_B=[[0.0, 0.0]])
    assert (v, omega, rule) == (0.0, 0.0, 1)


def test_nearest_ahead():
    assert nearest_ahead([[0.8, 0.1], [0.6, 0.9], [-0.4, 0.0]], 0.46) == pytest.approx(
        np.hypot(0.8, 0.1))
    assert nearest_ahead(np.zeros((0, 2)), 0.46) == np.inf


def test_unknown_velocities_count_as_standing():
    person = [[0.45, 0.0]]
    assert safe_command(0.5, 0.3, people_B=person, returns_B=person, footprint_radius_m=FOOT,
                        params=P, velocities_B=[[np.nan, np.nan]]) == (0.0, 0.3, 1)


def test_meets_is_the_closest_approach_of_straight_motions():
    # A crossing at 1.2 m/s from 1.3 m to the left, 1.3 m ahead: at 1.2 m/s the robot
    # arrives where he crosses as he does; standing, he passes 1.3 m ahead.
    assert meets([1.3, 1.3], [0.0, -1.2], 1.2, 0.46, 1.5)
    assert not meets([1.3, 1.3], [0.0, -1.2], 0.0, 0.46, 1.5)
    # Beyond the horizon it does not count; at tau = 0 the current gap does.
    assert not meets([3.0, 0.0], [-1.0, 0.0], 0.0, 0.46, 1.5)
    assert meets([3.0, 0.0], [-1.0, 0.0], 0.0, 0.46, 3.0)
    assert meets([0.3, 0.0], [1.0, 0.0], 0.0, 0.46, 1.5)


def test_the_robot_yields_to_someone_crossing_its_path():
    person, velocity = [[1.3, 1.3]], [[0.0, -1.2]]
    v = yield_speed(0.9, person, velocity, FOOT, P)
    assert 0.0 < v < 0.9
    assert not meets(person[0], velocity[0], v, FOOT + P.yield_clearance_m, P.yield_horizon_s)
    v_cmd, omega, rule = safe_command(0.9, 0.1, people_B=person, returns_B=person,
                                      footprint_radius_m=FOOT, params=P, velocities_B=velocity)
    assert (v_cmd, omega, rule) == (v, 0.1, 3)
    # Someone walking away ahead, a standing person beside the path, or velocities unknown:
    # no yielding.
    for people, vel in (([[1.5, 0.0]], [[0.9, 0.0]]), ([[1.0, 0.7]], [[0.0, 0.0]])):
        assert yield_speed(0.9, people, vel, FOOT, P) == 0.9
    assert safe_command(0.9, 0.0, people_B=person, returns_B=person, footprint_radius_m=FOOT,
                        params=P) == (0.9, 0.0, 0)


def test_disabled_passes_through():
    assert safe_command(2.0, 1.0, people_B=[[0.3, 0.0]], returns_B=[[0.3, 0.0]],
                        footprint_radius_m=FOOT, params=SafetyParams(enabled=False)) == \
        (2.0, 1.0, 0)


def test_beside_the_robot_in_the_margin_is_passed_not_driven_into():
    # In the footprint's band: ahead at any angle. In the margin (0.31-0.46 m aside): only
    # within 45 deg of the heading.
    mask = in_corridor([[0.2, -0.25], [0.2, -0.42], [0.6, -0.42], [0.1, 0.5]], 0.46,
                       footprint_radius_m=FOOT)
    assert mask.tolist() == [True, False, True, False]
    # A pillar 0.47 m off the base, beside it on the right: the robot may drive on.
    pillar = [[0.2, -0.42]]
    assert safe_command(0.5, 0.0, people_B=pillar, returns_B=pillar, footprint_radius_m=FOOT,
                        params=P) == (0.5, 0.0, 0)
    ahead = [[0.45, -0.2]]
    assert safe_command(0.5, 0.0, people_B=ahead, returns_B=ahead, footprint_radius_m=FOOT,
                        params=P, velocities_B=[[0.0, 0.0]]) == (0.0, 0.0, 1)


def test_slowing_down_takes_braking_first():
    """A robot at v0 cannot stop where it stands: braking at a to rest it covers v0^2 / 2a.
    A standing body D ahead is met iff D - v0^2 / (2a) < clearance."""
    v0, a, clearance = 1.9, 1.2, 0.45
    stop = v0**2 / (2 * a)
    assert meets([stop + clearance - 0.02, 0.0], [0.0, 0.0], 0.0, clearance, 3.0,
                 from_speed_mps=v0, decel_mps2=a)
    assert not meets([stop + clearance + 0.02, 0.0], [0.0, 0.0], 0.0, clearance, 3.0,
                     from_speed_mps=v0, decel_mps2=a)
    assert not meets([stop + clearance - 0.02, 0.0], [0.0, 0.0], 0.0, clearance, 3.0)


def test_a_fast_robot_yields_early_enough_to_let_a_crosser_pass():
    """Someone crossing 2 m ahead at 0.9 m/s, the robot at 1.9 m/s: the speed rule 3 picks,
    reached by braking at brake_decel_mps2, never brings the two within the clearance
    (a step-by-step simulation of both motions)."""
    person, velocity = np.array([2.0, 1.0]), np.array([0.0, -0.9])
    params = SafetyParams(yield_clearance_m=0.15)  # 0.3 cannot be kept from 1.9 m/s here
    v = yield_speed(1.9, [person], [velocity], FOOT, params)
    assert v < 1.9
    dt, x, speed, worst = 0.001, 0.0, 1.9, np.inf
    for k in range(int(params.yield_horizon_s / dt)):
        speed = max(v, speed - params.brake_decel_mps2 * dt)
        x += speed * dt
        worst = min(worst, float(np.hypot(*(person + velocity * (k + 1) * dt - [x, 0.0]))))
    assert worst >= FOOT + params.yield_clearance_m - 1e-3


def test_someone_walking_into_the_robots_side_is_let_past_behind_by_speeding_up():
    """Crowd variant 4: fay walks diagonally at 1.5 m/s towards the robot's left side from
    just behind it, while the robot (at 1.25 m/s) is told to slow to 1.0. No slower speed
    avoids her (stopping waits for her to walk in); a little faster lets her pass behind.
    Never faster than rule 1 allows for someone ahead."""
    fay, her_velocity = [[-0.5, 0.95]], [[1.23, -0.86]]
    clearance = FOOT + P.yield_clearance_m

    def meets_at(u):
        return meets(fay[0], her_velocity[0], u, clearance, P.yield_horizon_s,
                     from_speed_mps=1.25, decel_mps2=P.brake_decel_mps2)

    assert all(meets_at(u) for u in np.linspace(0.0, 1.0, 11))
    u = yield_speed(1.0, fay, her_velocity, FOOT, P, current_speed_mps=1.25)
    assert 1.0 < u <= 1.0 + P.yield_boost_mps and not meets_at(u)
    # Not allowed faster (no boost, or rule 1's cap): of the speeds it may take, the one
    # whose closest approach is the largest (keeping on beats standing in her way).
    def gap_at(u):
        return closest_gap(fay[0], her_velocity[0], u, P.yield_horizon_s,
                           from_speed_mps=1.25, decel_mps2=P.brake_decel_mps2)

    best = max(gap_at(u) for u in np.linspace(0.0, 1.0, 11))
    for kwargs in ({"params": SafetyParams(yield_boost_mps=0.0)},
                   {"params": P, "max_speed_mps": 1.0}):
        u = yield_speed(1.0, fay, her_velocity, FOOT, current_speed_mps=1.25, **kwargs)
        assert 0.0 <= u <= 1.0 and gap_at(u) == pytest.approx(best)
    assert gap_at(1.0) > gap_at(0.0) + 0.1


def test_backing_off_lets_someone_walking_at_the_robot_pass_in_front():
    """Someone 1.2 m to the left, 0.4 m ahead, walking across at 1.2 m/s, the robot at
    rest told to go 0.5 m/s: going on or standing meets him (he passes 0.4 m from the base),
    faster is not allowed (rule 1's cap); backing off lets him pass in front, when the rear
    is free, and not faster than max_reverse_mps. With the rear blocked: it stands."""
    person, velocity = [[0.4, 1.2]], [[0.0, -1.2]]
    clearance = FOOT + P.yield_clearance_m

    def gap_at(u):
        return closest_gap(person[0], velocity[0], u, P.yield_horizon_s,
                           from_speed_mps=0.0, decel_mps2=P.brake_decel_mps2)

    assert all(gap_at(u) < clearance for u in np.linspace(0.0, 0.5, 11))
    u = yield_speed(0.5, person, velocity, FOOT, P, current_speed_mps=0.0,
                    max_speed_mps=0.5, min_speed_mps=-P.max_reverse_mps)
    assert -P.max_reverse_mps <= u < 0.0 and gap_at(u) >= clearance
    # The fastest such backing speed: one step less is not clear.
    assert gap_at(u + P.max_reverse_mps / (P.yield_speed_steps - 1)) < clearance
    # Without the cap a faster pass ahead of him is no option either (he is too close):
    # the safety layer backs off too, and stands when something is right behind.
    v, _, rule = safe_command(0.5, 0.0, people_B=person, returns_B=person,
                              footprint_radius_m=FOOT, params=P, velocities_B=velocity,
                              current_speed_mps=0.0)
    assert rule == 3 and v < 0.0 and gap_at(v) >= clearance
    wall = person + [[-0.6, 0.0], [-0.6, 0.1], [-0.6, -0.1]]  # returns right behind
    v, _, _ = safe_command(0.5, 0.0, people_B=person, returns_B=wall,
                           footprint_radius_m=FOOT, params=P, velocities_B=velocity,
                           current_speed_mps=0.0)
    assert v == 0.0


# -- rule 5: nothing in the way along the arc ------------------------------------------------

def test_arc_contact_on_a_straight_line_and_on_a_circle():
    band = 0.3
    # Straight: a point 1 m ahead, 0.18 m aside, is touched after 1 - sqrt(0.3^2 - 0.18^2).
    assert arc_contact_m([[1.0, 0.18]], 1.0, 0.0, band, 5.0) == pytest.approx(1.0 - 0.24)
    assert arc_contact_m([[1.0, 0.35]], 1.0, 0.0, band, 5.0) == math.inf  # passed beside
    assert arc_contact_m([[-0.5, 0.0]], 1.0, 0.0, band, 5.0) == math.inf  # behind
    # Turning left on a 1 m circle: the point at the top of the circle, (0, 2), lies half a
    # turn (pi m) along; a point on the path is touched band's chord earlier.
    assert arc_contact_m([[0.0, 2.0]], 1.0, 1.0, band, 5.0) == pytest.approx(math.pi - band)
    # The same point is far off the path turning right (and off a straight one).
    assert arc_contact_m([[0.0, 2.0]], 1.0, -1.0, band, 5.0) == math.inf
    # A quarter turn right, radius 0.5: the point (0.5, -0.5) is 0.785 m along.
    assert arc_contact_m([[0.5, -0.5]], 0.5, -1.0, band, 5.0) == pytest.approx(
        0.25 * math.pi - band, abs=1e-9)
    # Beyond the horizon: not seen.
    assert arc_contact_m([[3.0, 0.0]], 1.0, 0.0, band, 2.0) == math.inf
    # Inside the band now: 0 if ahead, ignored if beside or behind (moving away from it).
    assert arc_contact_m([[0.2, 0.1]], 1.0, 0.0, band, 5.0) == 0.0
    assert arc_contact_m([[-0.05, 0.28]], 1.0, 0.0, band, 5.0) == math.inf


def test_rule_5_stops_a_turning_robot_short_of_a_jamb_the_corridors_miss():
    """Doorway variant 10: turning hard at speed into a door jamb. At 1.2 m/s and 2 rad/s
    right (radius 0.6 m) a jamb 0.58 m ahead and 0.44 m to the right is outside the straight
    corridor (and no person), but on the arc, 0.78 m along it. The command is cut to a
    speed that still stops short of it on its own arc; the turn rate is kept."""
    params = SafetyParams()
    radius, angle = 0.6, 1.3
    jamb = [radius * math.sin(angle), -radius * (1.0 - math.cos(angle))]
    none = np.zeros((0, 2))
    v, omega, rule = safe_command(1.2, -2.0, people_B=none, returns_B=[jamb],
                                  footprint_radius_m=FOOT, params=params)
    assert rule == OBSTACLE and 0.0 < v < 1.2 and omega == -2.0
    s = arc_contact_m_at(jamb, v, omega)
    a, t_r = params.brake_decel_mps2, params.reaction_time_s
    assert v <= math.sqrt(2 * a * max(s - params.obstacle_stop_m, 0.0)) - a * t_r + 1e-9
    # Driving straight the jamb is passed: no cut.
    assert safe_command(1.2, 0.0, people_B=none, returns_B=[jamb], footprint_radius_m=FOOT,
                        params=params) == (1.2, 0.0, NONE)
    # Off: the command passes.
    off = SafetyParams(obstacle_horizon_m=0.0)
    assert safe_command(1.2, -2.0, people_B=none, returns_B=[jamb], footprint_radius_m=FOOT,
                        params=off)[0] == 1.2


def arc_contact_m_at(point, v, omega):
    p = SafetyParams()
    return arc_contact_m([point], v, omega, FOOT + p.obstacle_margin_m,
                         p.obstacle_horizon_m)


def test_rule_3_keeps_the_benchmarks_personal_space():
    """The benchmark counts intrusion within INTRUSION_DISTANCE_M of a person's centre; rule 3
    measures its clearance to the body's surface (the lidar's points). The default keeps
    at least that much, for a body of the default radius."""
    from follower.evaluation.benchmark_metrics import INTRUSION_DISTANCE_M
    from follower.scene_spec import PersonSpec

    assert P.yield_clearance_m + PersonSpec().radius_m >= INTRUSION_DISTANCE_M


def test_closest_approach_says_who_passes_in_front():
    """A walker crossing 2 m ahead from the left at 1 m/s: a robot at 2 m/s is past before
    he comes (he passes behind its base, along < 0); one that stops lets him pass in
    front (along > 0). Closed form: at rest, the approach is the person's own line."""
    person, velocity = [2.0, 1.5], [0.0, -1.0]
    gap, along = closest_approach(person, velocity, 0.0, 3.0)
    assert gap == pytest.approx(2.0) and along == pytest.approx(2.0)
    gap, along = closest_approach(person, velocity, 2.0, 3.0)
    # Relative motion (-2, -1) from (2, 1.5): closest at tau = 1.1, at (-0.2, 0.4).
    assert (gap, along) == pytest.approx((math.hypot(0.2, 0.4), -0.2))
    assert closest_gap(person, velocity, 2.0, 3.0) == gap


def test_passing_in_front_of_a_walker_must_clear_by_the_front_margin():
    """A walker ahead-left crossing the robot's way (crowd variant 33, gus): speeding up to
    pass in front of him clears the personal space by 0.015 m, stopping leaves him 0.566 m
    (under the clearance, 0.6). Without a front margin the robot speeds up; with 0.15 m it
    stops and lets him pass in front: a hair's clearance ahead of a walker rests on the
    robot's acceleration and on his velocity's error."""
    person, velocity = [[1.9, 1.5]], [[-0.1, -0.9]]
    clearance = FOOT + P.yield_clearance_m

    def approach(u):
        return closest_approach(person[0], velocity[0], u, P.yield_horizon_s,
                                from_speed_mps=1.7, decel_mps2=P.brake_decel_mps2)

    fast = yield_speed(1.7, person, velocity, FOOT,
                       dataclasses.replace(P, yield_front_margin_m=0.0),
                       current_speed_mps=1.7, max_speed_mps=2.3)
    assert fast > 1.7 and approach(fast)[1] < 0.0
    assert clearance <= approach(fast)[0] < clearance + 0.15
    assert P.yield_front_margin_m == 0.15
    stop = yield_speed(1.7, person, velocity, FOOT, P, current_speed_mps=1.7,
                       max_speed_mps=2.3)
    assert stop == 0.0 and approach(stop)[1] > 0.0
    assert FOOT < approach(stop)[0] < clearance  # no contact, less room than asked


def test_of_passes_in_front_that_the_margin_ties_the_robot_keeps_the_larger_gap():
    """Crowd variant 41 at 12.41 s (session 13): fay walks the robot's way at 1.4 m/s and
    across its back, 0.38 m from the base; alice is 1.55 m ahead. No speed clears fay; at
    every speed she passes behind the base, and the front margin takes each of those gaps
    down to a touch alike. Speeding up lets her fall back (0.382 m against 0.358 m at the
    command): the tie goes to the larger true gap, not to the first speed tried (the
    command, which let her close in to 0.05 m of the footprint)."""
    people = [[-0.36, 0.13], [1.55, -0.0], [1.75, 2.35]]
    velocities = [[1.27, -0.65], [0.99, -0.06], [-0.02, -0.99]]
    foot = 0.309

    def worst(u):
        return min(closest_approach(p, w, u, P.yield_horizon_s, from_speed_mps=1.40,
                                    decel_mps2=P.brake_decel_mps2)[0]
                   for p, w in zip(people, velocities, strict=True))

    u, clear = yield_clear(1.18, people, velocities, foot, P, current_speed_mps=1.40,
                           max_speed_mps=1.58)
    assert not clear and u > 1.18 + 0.1
    assert worst(u) > worst(1.18) + 0.02
    assert closest_approach(people[0], velocities[0], u, P.yield_horizon_s, 1.40,
                            P.brake_decel_mps2)[1] < 0.0  # she passes behind the base


def test_shortfall_is_depth_times_time_inside_the_clearance_in_closed_form():
    """Both standing, 0.2 m inside: 0.2 m for the whole horizon. Walking straight away
    from the base at s from 0.2 m inside: the triangle (0.2)^2 / (2 s). Never inside: 0."""
    assert shortfall_s([0.4, 0.0], [0.0, 0.0], 0.0, 1.5, 0.6) == pytest.approx(0.3)
    assert shortfall_s([-0.4, 0.0], [-0.5, 0.0], 0.0, 1.5, 0.6) \
        == pytest.approx(0.04 / 1.0, abs=1e-3)
    assert shortfall_s([0.0, 2.0], [0.0, 0.5], 0.3, 1.5, 0.6) == 0.0
    # The robot driving away from someone behind it opens the gap as she does.
    assert shortfall_s([-0.4, 0.0], [0.0, 0.0], 0.5, 1.5, 0.6) \
        == pytest.approx(0.04 / 1.0, abs=1e-3)
    # Braking from 1 m/s to 0 at 2 m/s^2 away from her, against driving on at 1 m/s.
    braking = shortfall_s([-0.4, 0.0], [0.0, 0.0], 0.0, 1.5, 0.6, from_speed_mps=1.0,
                          decel_mps2=2.0)
    assert braking > shortfall_s([-0.4, 0.0], [0.0, 0.0], 1.0, 1.5, 0.6)
    # x(t) = t - t^2 for t < 0.5 (she is left behind up to 0.25 m): 0.2 m inside is
    # left at t = 0.2764 (t - t^2 = 0.2); integral of (0.2 - t + t^2) from 0 to it.
    t1 = (1.0 - math.sqrt(0.2)) / 2.0
    assert braking == pytest.approx(0.2 * t1 - t1**2 / 2 + t1**3 / 3, abs=1e-3)


def test_of_speeds_that_all_leave_the_gap_now_the_robot_takes_the_one_that_opens_it():
    """Crowd variant 41 at 12.55 s (session 14): fay, 0.39 m behind the base, walks across
    its back at (1.34, -0.67) m/s; the robot, at 1.41 m/s, is slowing to the follow law's
    1.06. At every speed up to 1.6 the closest gap is the gap now (she moves across more
    than along), so all tie, with the margin and without it; the tie went to the first
    speed tried, the command, and she stayed inside the clearance for 0.8 s more. Now the
    tie goes to the least time and depth inside it."""
    people = [[-0.385, 0.033], [1.459, 0.021], [1.514, 2.261], [-3.748, -3.456]]
    velocities = [[1.339, -0.667], [1.013, -0.004], [0.044, -0.983], [-0.108, -0.988]]
    foot, now = 0.309, 1.413
    clearance = foot + P.yield_clearance_m
    for u in np.linspace(0.0, 1.6, 17):  # the tie: every speed's closest gap is the gap now
        assert closest_gap(people[0], velocities[0], u, P.yield_horizon_s, now,
                           P.brake_decel_mps2) == pytest.approx(math.hypot(*people[0]))
    u, clear = yield_clear(1.058, people, velocities, foot, P, current_speed_mps=now,
                           max_speed_mps=1.6)
    assert not clear and u > 1.4

    def inside(speed):
        return shortfall_s(people[0], velocities[0], speed, P.yield_horizon_s, clearance,
                           from_speed_mps=now, decel_mps2=P.brake_decel_mps2)

    assert inside(u) < 0.5 * inside(1.058)


def test_rule_5_credits_a_walkers_returns_with_her_stop_when_asked():
    """``obstacle_walker_credit``: her returns count ``u^2 / (2 b_p)`` farther along the
    arc (rule 1's room for someone walking away), a wall's and a standing person's none;
    rule 5 then lets the robot go faster behind her, never behind a wall."""
    from follower.control.safety_rules import walker_credit_m

    foot = 0.309
    band = foot + P.obstacle_margin_m
    her = np.array([[1.2, 0.0], [1.22, 0.1], [1.22, -0.1]])  # her back, 1.2 m ahead
    wall = np.array([[1.2, 0.8]])
    returns = np.vstack([her, wall])
    candidates = np.array([[1.2, 0.0, 0.38]])
    walking = np.array([[1.0, 0.0]])
    k = walker_of_returns(returns, candidates[:, :2], candidates[:, 2], walking)
    np.testing.assert_array_equal(k, [0, 0, 0, -1])
    np.testing.assert_array_equal(walker_of_returns(returns, candidates[:, :2],
                                                    candidates[:, 2], [[np.nan, np.nan]]),
                                  [-1, -1, -1, -1])  # velocity unknown: a wall
    credit = walker_credit_m(k, walking, P)
    np.testing.assert_allclose(credit, [1.0 / (2 * P.person_decel_mps2)] * 3 + [0.0])
    assert walker_credit_m(k, [[-0.5, 0.0]], P).max() == 0.0  # coming
    s0 = arc_contact_m(returns, 1.0, 0.0, band, 2.0)
    assert arc_contact_m(returns, 1.0, 0.0, band, 2.0, credit) \
        == pytest.approx(s0 + credit[0])
    plain = safe_command(1.6, 0.0, people_B=[[1.2, 0.0]], returns_B=returns,
                         footprint_radius_m=foot, params=P, velocities_B=walking)
    credited = safe_command(1.6, 0.0, people_B=[[1.2, 0.0]], returns_B=returns,
                            footprint_radius_m=foot, params=P, velocities_B=walking,
                            returns_credit_m=credit)
    assert plain[2] == OBSTACLE and credited[0] > plain[0] + 0.05
    # Behind the wall alone nothing changes.
    assert safe_command(1.6, 0.0, people_B=np.zeros((0, 2)), returns_B=[[1.2, 0.0]],
                        footprint_radius_m=foot, params=P, returns_credit_m=[0.0])[0] \
        == safe_command(1.6, 0.0, people_B=np.zeros((0, 2)), returns_B=[[1.2, 0.0]],
                        footprint_radius_m=foot, params=P)[0]


def test_since_scan_b_moves_static_points_by_the_robots_drive_since_the_scan():
    np.testing.assert_allclose(since_scan_B([[1.0, 0.0], [0.0, 2.0]], 1.0, 0.0, 0.1),
                               [[0.9, 0.0], [-0.1, 2.0]])
    # Turning on the spot a quarter turn left: what was ahead is now to the right.
    np.testing.assert_allclose(since_scan_B([[1.0, 0.0]], 0.0, math.pi / 2, 1.0),
                               [[0.0, -1.0]], atol=1e-12)
    for age in (0.0, -0.1, math.nan, math.inf):
        np.testing.assert_array_equal(since_scan_B([[1.0, 0.5]], 1.0, 0.3, age), [[1.0, 0.5]])
    np.testing.assert_array_equal(since_scan_B([[1.0, 0.5]], math.nan, 0.3, 0.1), [[1.0, 0.5]])


@pytest.mark.parametrize("v, omega, age", [(1.2, 0.8, 0.1), (-0.3, -1.5, 0.08),
                                           (0.9, 1e-12, 0.1), (1.5, 3.0, 0.1)])
def test_since_scan_b_agrees_with_integrating_the_drive(v, omega, age):
    """A point fixed in the world, seen from the pose reached by integrating the unicycle
    in small steps (an independent reference for the closed-form arc)."""
    x = y = h = 0.0
    n = 20000
    for _ in range(n):
        x += v * math.cos(h) * age / n
        y += v * math.sin(h) * age / n
        h += omega * age / n
    points = np.array([[1.0, 0.2], [-0.5, 0.7], [0.3, -1.1]])
    rel = points - [x, y]
    expected = np.column_stack([rel[:, 0] * math.cos(h) + rel[:, 1] * math.sin(h),
                                -rel[:, 0] * math.sin(h) + rel[:, 1] * math.cos(h)])
    np.testing.assert_allclose(since_scan_B(points, v, omega, age), expected, atol=1e-5)


VEER = dataclasses.replace(P, yield_veer_rad=0.5)


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_crosser_is_passed_behind_by_veering_towards_where_they_come_from(side):
    """1.5 m ahead and 1.25 m to one side, walking across at 1 m/s: straight on, the robot
    must slow to 0.5 m/s; veering half a radian to the side she comes from keeps 0.8 m/s
    (0.70 m/s of headway), and along the veer she clears the veer's margin."""
    person, velocity = [[1.5, side * 1.25]], [[0.0, -side * 1.0]]
    straight, clear = yield_clear(1.0, person, velocity, FOOT, VEER, 1.0)
    assert clear and straight == pytest.approx(0.5)
    u, delta = yield_veer(1.0, straight, person, velocity, FOOT, VEER, 1.0)
    assert delta == pytest.approx(side * 0.5) and u * math.cos(delta) > straight + 0.1
    c, s = math.cos(delta), math.sin(delta)
    turned = np.array([[c, -s], [s, c]])
    gap = closest_gap(np.array(person[0]) @ turned, np.array(velocity[0]) @ turned, u,
                      VEER.yield_horizon_s, 1.0, VEER.brake_decel_mps2)
    assert gap >= FOOT + VEER.yield_clearance_m + VEER.yield_veer_margin_m
    # Off by default, and never with walkers coming from both sides.
    assert yield_veer(1.0, straight, person, velocity, FOOT, P, 1.0) is None
    both = [[1.5, 1.25], [1.6, -1.25]], [[0.0, -1.0], [0.0, 1.0]]
    assert yield_veer(1.0, 0.0, *both, FOOT, VEER, 1.0) is None


def test_the_veer_turns_the_command_unless_someone_is_inside_the_turning_circle():
    person, velocity = [[1.5, 1.25]], [[0.0, -1.0]]
    v, omega, rule = safe_command(1.0, 0.1, people_B=person, returns_B=np.zeros((0, 2)),
                                  footprint_radius_m=FOOT, params=VEER,
                                  velocities_B=velocity, current_speed_mps=1.0)
    assert rule == YIELDING and v == pytest.approx(0.8)
    assert omega == pytest.approx(0.5 / VEER.yield_veer_time_s)
    # Without the veer: slow down straight on, the command's turn rate kept.
    v, omega, rule = safe_command(1.0, 0.1, people_B=person, returns_B=np.zeros((0, 2)),
                                  footprint_radius_m=FOOT, params=P,
                                  velocities_B=velocity, current_speed_mps=1.0)
    assert rule == YIELDING and v == pytest.approx(0.5) and omega == 0.1
    # Someone standing beside the base: turning would sweep the chassis into them.
    v, omega, _ = safe_command(1.0, 0.1, people_B=person + [[0.0, -0.34]],
                               returns_B=np.zeros((0, 2)), footprint_radius_m=FOOT,
                               params=VEER, velocities_B=velocity + [[0.0, 0.0]],
                               current_speed_mps=1.0)
    assert omega == 0.1 and v == pytest.approx(0.5)


def test_a_walkers_returns_are_carried_on_with_the_walker_a_walls_stay():
    """0.1 s after the scan, the robot at 1 m/s: someone 1 m ahead walking away at 1 m/s is
    as far as the scan saw (both moved 0.1 m); a wall, a return 0.35 m beside the walker's
    surface point and the returns of someone of unknown velocity are 0.1 m nearer."""
    returns = [[1.0, 0.0], [1.05, 0.15], [2.0, 1.0], [1.0, 0.55], [3.0, -1.0]]
    people, widths = [[1.0, 0.0], [3.0, -1.0]], [0.4, 0.4]
    velocities = [[1.0, 0.0], [np.nan, np.nan]]
    now = returns_now_B(returns, 1.0, 0.0, 0.1, people, widths, velocities)
    np.testing.assert_allclose(now, [[1.0, 0.0], [1.05, 0.15], [1.9, 1.0], [0.9, 0.55],
                                     [2.9, -1.0]], atol=1e-12)
    # Without candidates (or their velocities): the robot's drive alone.
    np.testing.assert_allclose(returns_now_B(returns, 1.0, 0.0, 0.1),
                               since_scan_B(returns, 1.0, 0.0, 0.1))


def test_with_corridor_at_stop_rule_1_judges_people_where_they_would_stop():
    """``corridor_at_stop``: who is in rule 1's corridor (half-width footprint + 0.15 =
    0.46 m) is judged at ``p + w |w| / (2 b_p)``, 0.24 m on at 1.2 m/s: a crosser 0.3 m
    off the path walking out no longer caps the robot, one 0.6 m off walking in does, with
    the cap of where they are now; someone walking straight away is capped as before."""
    only_1 = dataclasses.replace(P, yield_horizon_s=0.0, obstacle_horizon_m=0.0,
                                 corridor_at_stop=False)
    at_stop = dataclasses.replace(only_1, corridor_at_stop=True)

    def command(params, person, velocity):
        return safe_command(2.0, 0.0, people_B=[person], returns_B=np.zeros((0, 2)),
                            footprint_radius_m=FOOT, params=params, velocities_B=[velocity])

    def cap(person, velocity):  # rule 1's, at their distance and speed away now
        d = math.hypot(*person)
        return speed_cap(d, P, away_mps=float(np.dot(person, velocity)) / d)

    out, into = ([1.0, 0.3], [0.0, 1.2]), ([1.0, 0.6], [0.0, -1.2])
    np.testing.assert_allclose(command(only_1, *out)[0], cap(*out))
    assert command(at_stop, *out) == (2.0, 0.0, NONE)
    assert command(only_1, *into) == (2.0, 0.0, NONE)
    np.testing.assert_allclose(command(at_stop, *into)[0], cap(*into))
    assert cap(*into) < 2.0
    away = ([1.5, 0.0], [1.0, 0.0])
    assert command(at_stop, *away) == command(only_1, *away)
    assert command(at_stop, *away)[0] == pytest.approx(speed_cap(1.5, P, away_mps=1.0))
    # Someone behind the base whose stop point is ahead of it is not braked for (that
    # would walk them into the robot's back).
    behind = ([-0.1, 0.2], [1.5, 0.0])
    assert in_corridor(np.array([[-0.1 + 1.5 * 1.5 / 6.0, 0.2]]), FOOT + P.corridor_margin_m)[0]
    assert command(at_stop, *behind) == (2.0, 0.0, NONE)
    # Without a velocity (unknown) they are judged where they are.
    assert safe_command(2.0, 0.0, people_B=[out[0]], returns_B=np.zeros((0, 2)),
                        footprint_radius_m=FOOT, params=at_stop)[0] < 2.0
