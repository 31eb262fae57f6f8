"""walk_path: knots of a walked polyline, checked against closed forms of the walk."""

import math

import numpy as np
import pytest

from follower.world.walk_path import path_duration, position_at, segment_headings, walk_knots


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
