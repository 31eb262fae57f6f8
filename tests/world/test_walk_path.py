"""walk_path: knots of a walked polyline, checked against closed forms of the walk."""

import math

import numpy as np
import pytest

from follower.scene_spec import PathSpec
from follower.world.walk_path import (
    KNOT_PERIOD_S,
    first_heading,
    path_duration,
    path_knots,
    position_at,
    sample_velocities,
    segment_headings,
    timed_knots,
    walk_knots,
)


def test_straight_walk_is_constant_speed_along_the_line():
    w0, w1 = np.array([1.0, -2.0]), np.array([4.0, 2.0])  # 5 m long, heading atan2(4, 3)
    speed, start = 1.25, 0.7
    t, q = walk_knots([w0, w1], speed_mps=speed, start_time_s=start)
    assert np.all(np.diff(t) > 0)
    assert t[0] == 0.0
    np.testing.assert_allclose(t[-1], start + 5.0 / speed)
    heading = math.atan2(4.0, 3.0)
    rng = np.random.default_rng(1)
    times = np.sort(rng.uniform(start, start + 5.0 / speed, 50))
    expected_xy = w0[:, None] + (w1 - w0)[:, None] / 5.0 * speed * (times - start)
    got = position_at(t, q, times)
    np.testing.assert_allclose(got[:2], expected_xy, atol=1e-12)
    np.testing.assert_allclose(got[2], heading, atol=1e-12)


def test_stands_at_the_first_waypoint_until_start_time_and_holds_the_last():
    t, q = walk_knots([[2.0, 3.0], [2.0, 6.0]], speed_mps=0.5, start_time_s=1.5)
    before = position_at(t, q, np.linspace(0.0, 1.5, 7))
    np.testing.assert_allclose(before[:2].T, np.tile([2.0, 3.0], (7, 1)))
    np.testing.assert_allclose(before[2], math.pi / 2)
    after = position_at(t, q, [7.5, 100.0])  # the walk ends at 1.5 + 3 / 0.5 = 7.5 s
    np.testing.assert_allclose(after[:2].T, [[2.0, 6.0], [2.0, 6.0]])


def test_right_angle_corner_turns_the_body_over_turn_time_and_cuts_the_corner():
    speed, turn = 1.0, 0.6
    waypoints = [[0.0, 0.0], [3.0, 0.0], [3.0, -2.0]]  # sharp right turn at (3, 0)
    t, q = walk_knots(waypoints, speed_mps=speed, turn_time_s=turn)
    t_corner = 3.0 / speed
    # Outside the turn window: on the segments at the walking speed, facing along them.
    p = position_at(t, q, [1.0, t_corner - turn / 2, t_corner + turn / 2, 4.5])
    np.testing.assert_allclose(p[:, 0], [1.0, 0.0, 0.0])
    np.testing.assert_allclose(p[:, 1], [3.0 - 0.3, 0.0, 0.0])
    np.testing.assert_allclose(p[:, 2], [3.0, -0.3, -math.pi / 2], atol=1e-12)
    np.testing.assert_allclose(p[:, 3], [3.0, -1.5, -math.pi / 2], atol=1e-12)
    # At the corner time: half turned, at the middle of the chord (0.3 m before / after).
    mid = position_at(t, q, t_corner)
    np.testing.assert_allclose(mid, [3.0 - 0.15, -0.15, -math.pi / 4], atol=1e-12)
    # Heading is continuous and monotone through the right turn.
    yaw = position_at(t, q, np.linspace(0, t[-1], 400))[2]
    assert np.all(np.diff(yaw) <= 1e-12)
    assert np.max(np.abs(np.diff(yaw))) < 0.05


def test_path_never_strays_from_the_polyline_more_than_the_corner_cut():
    rng = np.random.default_rng(7)
    waypoints = np.cumsum(rng.uniform(-3, 3, size=(6, 2)), axis=0)
    speed, turn = 0.9, 0.6
    t, q = walk_knots(waypoints, speed_mps=speed, turn_time_s=turn)
    xy = position_at(t, q, np.linspace(0, t[-1], 2000))[:2].T
    a, b = waypoints[:-1], waypoints[1:]

    def distance_to_polyline(p):
        ab = b - a
        s = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.einsum("ij,ij->i", ab, ab), 0, 1)
        return np.min(np.linalg.norm(a + s[:, None] * ab - p, axis=1))

    worst = max(distance_to_polyline(p) for p in xy)
    # The chord of a corner starts speed * turn / 2 before it: it is at most that far away.
    assert worst <= speed * turn / 2 + 1e-9


def test_zero_turn_time_passes_exactly_through_the_corners():
    waypoints = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]]
    t, q = walk_knots(waypoints, speed_mps=2.0, turn_time_s=0.0)
    np.testing.assert_allclose(position_at(t, q, [1.0, 2.0])[:2].T, [[2.0, 0.0], [2.0, 2.0]])


def test_headings_unwrap_across_the_back_direction():
    # Walking west-north-west then west-south-west: a 20 deg left turn across +-pi.
    c, s = math.cos(math.radians(10)), math.sin(math.radians(10))
    waypoints = [[0.0, 0.0], [-c, s], [-2.0 * c, 0.0]]  # headings 170 deg, then -170 deg
    headings = segment_headings(np.asarray(waypoints))
    np.testing.assert_allclose(np.diff(headings), math.radians(20), atol=1e-9)
    t, q = walk_knots(waypoints, speed_mps=1.0)
    yaw = position_at(t, q, np.linspace(0, t[-1], 200))[2]
    assert np.ptp(yaw) == pytest.approx(math.radians(20), abs=1e-9)


def test_turn_window_is_limited_by_short_segments():
    # A 0.2 m segment at 1 m/s lasts 0.2 s: each turn may take at most half of it.
    waypoints = [[0.0, 0.0], [2.0, 0.0], [2.0, 0.2], [4.0, 0.2]]
    t, q = walk_knots(waypoints, speed_mps=1.0, turn_time_s=2.0)
    assert np.all(np.diff(t) > 0)
    # On the short segment's middle the body faces along it (+y).
    np.testing.assert_allclose(position_at(t, q, 2.1), [2.0, 0.1, math.pi / 2], atol=1e-12)


def test_repeated_points_are_dropped():
    t1, q1 = walk_knots([[0, 0], [1, 0], [1, 0], [1, 1]], speed_mps=1.0)
    t2, q2 = walk_knots([[0, 0], [1, 0], [1, 1]], speed_mps=1.0)
    np.testing.assert_allclose(t1, t2)
    np.testing.assert_allclose(q1, q2)


def test_path_duration_matches_last_knot():
    waypoints = [[0.0, 0.0], [3.0, 4.0], [3.0, 10.0]]
    t, _ = walk_knots(waypoints, speed_mps=0.8, start_time_s=2.0)
    np.testing.assert_allclose(path_duration(waypoints, 0.8, 2.0), 2.0 + 11.0 / 0.8)
    np.testing.assert_allclose(t[-1], path_duration(waypoints, 0.8, 2.0))


@pytest.mark.parametrize("waypoints", [[[1.0, 0.0]], [[1.0, 0.0], [1.0, 0.0]]])
def test_a_path_needs_two_distinct_points(waypoints):
    with pytest.raises(ValueError, match="waypoints_m"):
        walk_knots(waypoints, speed_mps=1.0)


@pytest.mark.parametrize("speed", [0.0, -1.0, math.nan])
def test_speed_must_be_positive(speed):
    with pytest.raises(ValueError, match="speed_mps"):
        walk_knots([[0, 0], [1, 0]], speed_mps=speed)


# Timed samples (samples_txy): a C1 cubic through every sample, stops, heading.


def stop_and_turn_samples():
    """East at 1.2 m/s, a 5 s stop at (6, 0), then north: samples every 0.4 s from 0.8 s.

    The walker speeds up and slows down over one sample period at each end of a leg.
    """
    east = [0.0, 0.24, 0.72, 1.2, 1.68, 2.16, 2.64, 3.12, 3.6, 4.08, 4.56, 5.04, 5.52, 5.76, 6.0]
    rows = [[0.8 + 0.4 * k, x, 0.0] for k, x in enumerate(east)]
    t_stop = rows[-1][0]
    rows += [[t_stop + 0.4 * k, 6.0, 0.0] for k in range(1, 13)]  # 4.8 s more at (6, 0)
    t_go = rows[-1][0]
    rows += [[t_go + 0.4 * k, 6.0, y] for k, y in enumerate(east[1:], 1)]
    return np.round(np.asarray(rows), 9), t_stop, t_go


def test_timed_knots_pass_through_every_sample_at_its_time_less_the_lead():
    samples, _, _ = stop_and_turn_samples()
    for lead in (0.0, 0.01):
        t, q = timed_knots(samples, max_turn_rate_radps=math.pi, lead_s=lead)
        assert t[0] == 0.0 and np.all(np.diff(t) > 0)
        np.testing.assert_allclose(position_at(t, q, samples[:, 0] - lead)[:2].T,
                                   samples[:, 1:], atol=1e-12)
        assert np.max(np.diff(t)) <= KNOT_PERIOD_S + 1e-9 or t[1] == samples[0, 0] - lead


def test_timed_walk_is_c1_where_a_first_order_hold_on_the_samples_would_jump():
    # A sharp 90 deg corner walked at 1 m/s, sampled at 2.5 Hz: the raw polyline's velocity
    # jumps by 1.41 m/s at the corner sample (2 s). The knots' velocity changes from knot to
    # knot by (acceleration x knot spacing): halving the spacing halves the largest change,
    # so the velocity is continuous (a jump would stay).
    rows = [[0.4 * k, min(0.4 * k, 2.0), max(0.0, 0.4 * k - 2.0)] for k in range(11)]
    raw = np.diff(np.asarray(rows)[:, 1:], axis=0).T / 0.4
    assert np.max(np.linalg.norm(np.diff(raw, axis=1), axis=0)) == pytest.approx(math.sqrt(2))
    largest = []
    for period in (0.02, 0.01):
        t, q = timed_knots(rows, max_turn_rate_radps=math.pi, knot_period_s=period)
        slopes = np.diff(q[:2], axis=1) / np.diff(t)  # the first-order hold's velocity [m/s]
        jumps = np.linalg.norm(np.diff(slopes, axis=1), axis=0)
        largest.append(np.max(jumps))
    assert largest[0] < 0.15 * math.sqrt(2)
    assert largest[1] / largest[0] == pytest.approx(0.5, abs=0.05)


def test_sample_velocities_are_exact_on_uniform_acceleration_and_zero_at_ends_and_stops():
    t = np.array([0.0, 0.3, 0.5, 1.1, 1.4, 2.0])  # uneven spacing
    xy = np.column_stack([0.75 * t**2, -0.5 * t**2 + t])  # constant acceleration
    v = sample_velocities(t, xy)
    np.testing.assert_allclose(v[1:-1], np.column_stack([1.5 * t, -t + 1.0])[1:-1],
                               atol=1e-12)
    np.testing.assert_allclose(v[[0, -1]], 0.0)
    t2 = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    xy2 = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    np.testing.assert_allclose(sample_velocities(t2, xy2)[1:3], 0.0)  # both ends of the stop


def test_timed_walk_stands_still_between_equal_samples_and_keeps_its_heading():
    samples, t_stop, t_go = stop_and_turn_samples()
    t, q = timed_knots(samples, max_turn_rate_radps=math.pi)
    during = position_at(t, q, np.linspace(t_stop, t_go, 200))
    np.testing.assert_allclose(during[:2].T, np.tile([6.0, 0.0], (200, 1)), atol=1e-12)
    np.testing.assert_allclose(during[2], 0.0, atol=0.0)  # still facing east, where it came from
    # Before its first sample it stands there, facing its first direction of travel (east);
    # after its last it stands at the last, facing north.
    before = position_at(t, q, [0.0, 0.4, 0.8])
    np.testing.assert_allclose(before.T, np.tile([0.0, 0.0, 0.0], (3, 1)), atol=1e-12)
    np.testing.assert_allclose(position_at(t, q, 100.0), [6.0, 6.0, math.pi / 2], atol=1e-12)


def test_timed_walk_faces_its_motion_and_turns_no_faster_than_the_limit():
    samples, t_stop, t_go = stop_and_turn_samples()
    rate = math.radians(120.0)
    t, q = timed_knots(samples, max_turn_rate_radps=rate)
    assert np.max(np.abs(np.diff(q[2]) / np.diff(t))) <= rate * (1 + 1e-9)
    # Walking east and then north at speed (well after the turn): facing along the motion.
    np.testing.assert_allclose(position_at(t, q, np.linspace(1.6, 4.4, 20))[2], 0.0, atol=1e-12)
    later = position_at(t, q, np.linspace(t_go + 1.6, samples[-1, 0] - 0.8, 20))[2]
    np.testing.assert_allclose(later, math.pi / 2, atol=1e-12)
    # The turn on setting off: it starts once the body moves faster than 0.2 m/s and takes
    # 90 deg / rate; the body yaw is continuous through it.
    yaw = position_at(t, q, np.arange(t_go, t_go + 2.0, 0.01))[2]
    turning = np.flatnonzero((yaw > 1e-9) & (yaw < math.pi / 2 - 1e-9))
    assert (turning[-1] - turning[0] + 2) * 0.01 == pytest.approx(math.pi / 2 / rate, abs=0.03)


def test_timed_walk_led_past_time_zero_starts_part_way():
    rows = [[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [2.0, 2.0, 0.0]]
    t, q = timed_knots(rows, max_turn_rate_radps=1.0, lead_s=0.05)
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    np.testing.assert_allclose(position_at(t, q, [0.95, 1.95])[:2].T, [[1.0, 0.0], [2.0, 0.0]],
                               atol=1e-12)


def test_a_timed_path_that_never_moves_faces_zero_and_stands():
    t, q = timed_knots([[0.5, 2.0, 3.0], [1.5, 2.0, 3.0]], max_turn_rate_radps=1.0)
    np.testing.assert_allclose(q.T, np.tile([2.0, 3.0, 0.0], (q.shape[1], 1)))
    assert first_heading([0.0, 1.0], [[0.0, 0.0], [-0.5, 0.5]]) == pytest.approx(0.75 * math.pi)


@pytest.mark.parametrize("rows, rate", [
    ([[0.0, 0.0, 0.0]], 1.0),                                   # one sample
    ([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0]], 1.0),                  # times not increasing
    ([[-1.0, 0.0, 0.0], [1.0, 1.0, 0.0]], 1.0),                 # before time zero
    ([[0.0, 0.0], [1.0, 1.0]], 1.0),                            # not [t, x, y]
    ([[0.0, 0.0, 0.0], [1.0, math.nan, 0.0]], 1.0),             # not finite
    ([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0]], 0.0),                  # no turning
])
def test_bad_timed_samples_raise(rows, rate):
    with pytest.raises(ValueError):
        timed_knots(rows, max_turn_rate_radps=rate)


def test_path_knots_of_a_waypoint_path_are_walk_knots_whatever_the_lead():
    path = PathSpec(waypoints_m=[[0.0, 0.0], [3.0, 0.0], [3.0, -2.0]], speed_mps=1.1,
                    start_time_s=0.4, turn_time_s=0.5)
    t1, q1 = path_knots(path, lead_s=0.01)
    t2, q2 = walk_knots(path.waypoints_m, speed_mps=1.1, start_time_s=0.4, turn_time_s=0.5,
                        stop_decel_mps2=path.stop_decel_mps2)
    assert path.stop_decel_mps2 > 0.0  # the default: a human stop
    np.testing.assert_array_equal(t1, t2)
    np.testing.assert_array_equal(q1, q2)
    timed = PathSpec(samples_txy=[[0.0, 0.0, 0.0], [1.0, 1.0, 0.0]], max_turn_rate_degps=90.0)
    t3, q3 = path_knots(timed, lead_s=0.01)
    t4, q4 = timed_knots(timed.samples_txy, max_turn_rate_radps=math.pi / 2, lead_s=0.01)
    np.testing.assert_array_equal(t3, t4)
    np.testing.assert_array_equal(q3, q4)


def test_a_walker_slows_to_a_stop_at_the_last_waypoint():
    """Uniform deceleration: full speed until v^2 / (2a) before the end, at rest there
    v / (2a) later than a dead stop, the speed falling linearly at a."""
    from follower.world.walk_path import position_at

    v, a = 0.8, 1.0
    t, q = walk_knots([[0.0, 0.0], [4.0, 0.0]], speed_mps=v, start_time_s=1.0,
                      stop_decel_mps2=a)
    np.testing.assert_allclose(t[-1], 1.0 + 4.0 / v + v / (2 * a))
    np.testing.assert_allclose(t[-1], path_duration([[0, 0], [4, 0]], v, 1.0, a))
    np.testing.assert_allclose(q[:2, -1], [4.0, 0.0], atol=1e-12)
    times = np.linspace(1.0 + 0.1, t[-1] - 0.1, 400)
    x = position_at(t, q, times)[0]
    speed = np.gradient(x, times)
    t_brake = t[-1] - v / a
    walking, braking = times < t_brake - 0.05, times > t_brake + 0.05
    np.testing.assert_allclose(speed[walking], v, atol=1e-6)
    np.testing.assert_allclose(speed[braking], a * (t[-1] - times[braking]), atol=0.02)
    np.testing.assert_allclose(position_at(t, q, t_brake)[0], 4.0 - v**2 / (2 * a),
                               atol=1e-9)
    assert np.all(np.diff(x) >= -1e-12)  # never walks back


def test_a_stop_with_no_room_is_harder_and_stays_on_the_path():
    # 0.3 m after a corner at 1.2 m/s: a 1 m/s^2 stop needs 0.72 m, so it brakes harder.
    t, q = walk_knots([[0.0, 0.0], [3.0, 0.0], [3.0, 0.3]], speed_mps=1.2, turn_time_s=0.2,
                      stop_decel_mps2=1.0)
    assert np.all(np.diff(t) > 0)
    np.testing.assert_allclose(q[:2, -1], [3.0, 0.3], atol=1e-12)
    assert np.all(q[0, t > 3.0 / 1.2] >= 3.0 - 1e-9)  # no corner cut
    dead_t, _ = walk_knots([[0.0, 0.0], [3.0, 0.0], [3.0, 0.3]], speed_mps=1.2,
                           turn_time_s=0.2)
    assert dead_t[-1] < t[-1] < dead_t[-1] + 1.2 / 2.0
