"""The hard scenes (issue 12): each one has the property its name promises, read from its data.

(``tests/test_scene.py`` loads every scene in ``scenes/`` and checks its names are unique.)
Positions along a waypoint path follow :mod:`follower.world.walk_path`: the person stands
at the first waypoint until ``start_time_s`` and then walks the polyline at ``speed_mps``.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from follower.scene import load_scene
from follower.world.walk_path import STANDING_TOLERANCE_M

SCENES = Path(__file__).resolve().parent.parent / "scenes"
ROBOT_WIDTH_M = 0.62  # the robot model's footprint diameter (2 x 0.309 m), rounded up


def scene(name):
    return load_scene(SCENES / f"{name}.yaml")


def position_on_waypoints(path, t: float) -> np.ndarray:
    """Where a person on ``path.waypoints_m`` is at time ``t`` [s]."""
    w = np.asarray(path.waypoints_m, dtype=float)
    lengths = np.linalg.norm(np.diff(w, axis=0), axis=1)
    s = min(max(0.0, (t - path.start_time_s) * path.speed_mps), lengths.sum())
    k = min(int(np.searchsorted(np.cumsum(lengths), s, side="right")), len(lengths) - 1)
    along = s - (np.cumsum(lengths)[k] - lengths[k])
    return w[k] + (w[k + 1] - w[k]) * along / lengths[k]


def segment_crossing(p0, p1, q0, q1):
    """(u, v) with p0 + u (p1 - p0) = q0 + v (q1 - q0), or None if the segments miss."""
    p0, p1, q0, q1 = (np.asarray(x, dtype=float) for x in (p0, p1, q0, q1))
    a = np.column_stack([p1 - p0, q0 - q1])
    if abs(np.linalg.det(a)) < 1e-12:
        return None
    u, v = np.linalg.solve(a, q0 - p0)
    return (u, v) if 0.0 <= u <= 1.0 and 0.0 <= v <= 1.0 else None


def test_person_stops_stands_still_for_5_s_between_walks():
    s = scene("person_stops")
    txy = np.asarray(s.target.path.samples_txy, dtype=float)
    step = np.linalg.norm(np.diff(txy[:, 1:], axis=0), axis=1)
    standing = np.flatnonzero(step <= STANDING_TOLERANCE_M)
    assert len(standing) == 1  # one stop: two equal samples
    k = standing[0]
    np.testing.assert_allclose(txy[k + 1, 0] - txy[k, 0], 5.0)  # it lasts 5 s
    # She walks before and after: at least 5 m each, at walking pace (1.0-1.3 m/s cruising).
    before, after = step[:k].sum(), step[k + 1:].sum()
    assert before >= 5.0 and after >= 5.0
    speeds = step / np.diff(txy[:, 0])
    assert 1.0 <= np.max(speeds[:k]) <= 1.3 and 1.0 <= np.max(speeds[k + 1:]) <= 1.3
    # It is a dead stop: from cruising to standing within 1 s.
    cruising = np.flatnonzero(speeds[:k] >= 1.0)[-1]
    assert txy[k, 0] - txy[cruising + 1, 0] <= 1.0
    # The scene lasts long enough to see her walk on.
    assert s.duration_s >= txy[-1, 0] + 2.0


def test_u_turn_comes_back_past_the_robot_within_1_m_of_its_start_line():
    s = scene("u_turn")
    w = np.asarray(s.target.path.waypoints_m, dtype=float)
    start = np.asarray(s.robot.start_xy_m, dtype=float)
    yaw = math.radians(s.robot.start_yaw_deg)
    ahead = np.array([math.cos(yaw), math.sin(yaw)])
    left = np.array([-math.sin(yaw), math.cos(yaw)])
    forward = (w - start) @ ahead  # along the robot's start heading
    lateral = (w - start) @ left  # off its start line
    # Out ahead of the robot (>= 5 m), then back the other way: the heading turns >= 150 deg.
    assert forward.max() >= 5.0
    first, last = w[1] - w[0], w[-1] - w[-2]
    turned = math.degrees(math.acos(first @ last / np.linalg.norm(first) / np.linalg.norm(last)))
    assert turned >= 150.0
    # The way back runs within 1 m of the start line and ends behind the robot's start.
    assert np.all(np.abs(lateral[np.argmax(forward):]) <= 1.0)
    assert forward[-1] < 0.0
    # She is back at the robot's start within the scene's time.
    lengths = np.linalg.norm(np.diff(w, axis=0), axis=1)
    passes_start_s = s.target.path.start_time_s + (
        lengths.sum() + forward[-1]) / s.target.path.speed_mps  # forward[-1] < 0: before end
    assert passes_start_s <= s.duration_s - 3.0


def test_crowd_six_passers_by_cross_between_the_robot_and_the_target():
    s = scene("crowd")
    assert len(s.passers_by) == 6
    target_path = s.target.path
    tw = np.asarray(target_path.waypoints_m, dtype=float)
    assert len(tw) == 2  # a straight walk: the target's line is one segment
    d_ref = s.follow.controller.reference_distance_m
    heading = (tw[1] - tw[0]) / np.linalg.norm(tw[1] - tw[0])
    for person in s.passers_by:
        pw = np.asarray(person.path.waypoints_m, dtype=float)
        crossing = next((c for a, b in zip(pw[:-1], pw[1:], strict=True)
                         if (c := segment_crossing(a, b, tw[0], tw[1])) is not None), None)
        assert crossing is not None, f"{person.name} does not cross the target's path"
        point = tw[0] + crossing[1] * (tw[1] - tw[0])
        # When it crosses, the crossing point lies between the target and a robot 1 m
        # behind her (at the reference distance), and it misses her body (radii 0.2 m).
        t_cross = person.path.start_time_s + np.linalg.norm(point - pw[0]) / \
            person.path.speed_mps
        assert s.target.path.start_time_s < t_cross < s.duration_s - 5.0
        behind = (position_on_waypoints(target_path, t_cross) - point) @ heading
        assert 0.45 <= behind < d_ref, (person.name, behind)
        # Walking pace, and they come from both sides.
        assert 0.8 <= person.path.speed_mps <= 1.6
    along = tw[1] - tw[0]
    sides = {np.sign(along[0] * (p.path.waypoints_m[0][1] - tw[0][1])
                     - along[1] * (p.path.waypoints_m[0][0] - tw[0][0])) for p in s.passers_by}
    assert sides == {-1.0, 1.0}
    # Exactly one wears a marker: the target's dictionary, another id.
    worn = [p.marker.marker for p in s.passers_by if p.marker is not None]
    mine = s.target.marker.marker
    assert len(worn) == 1
    assert worn[0].aruco_dictionary == mine.aruco_dictionary
    assert worn[0].aruco_id != mine.aruco_id


def test_doorway_has_a_1_m_door_in_a_solid_wall_the_person_walks_through():
    s = scene("doorway")
    walls = [o for o in s.obstacles if o.shape == "box" and o.name.startswith("wall")]
    assert len(walls) == 2 and all(o.solid for o in walls)
    assert all(o.yaw_deg == 0.0 for o in walls)  # both along the scene's y axis
    xs = {o.xy_m[0] for o in walls}
    assert len(xs) == 1  # in one line
    (wall_x,) = xs
    thickness = {o.size_m[0] for o in walls}
    assert len(thickness) == 1
    spans = sorted((o.xy_m[1] - o.size_m[1] / 2, o.xy_m[1] + o.size_m[1] / 2) for o in walls)
    door = (spans[0][1], spans[1][0])
    np.testing.assert_allclose(door[1] - door[0], 1.0)  # the door is 1.0 m wide
    assert door[1] - door[0] > ROBOT_WIDTH_M + 0.3  # room for the robot, 0.19 m a side
    assert min(o.size_m[2] for o in walls) >= 1.5  # the camera (at 1 m) cannot see over it
    assert spans[1][1] - spans[0][0] >= 10.0  # no easy way round
    # The person walks through the door (her body inside it) and ends beyond the wall.
    w = np.asarray(s.target.path.waypoints_m, dtype=float)
    robot_x = s.robot.start_xy_m[0]
    assert np.sign(w[-1, 0] - wall_x) != np.sign(robot_x - wall_x)
    through = [(a, b) for a, b in zip(w[:-1], w[1:], strict=True)
               if (a[0] - wall_x) * (b[0] - wall_x) < 0]
    assert len(through) == 1
    a, b = through[0]
    y = a[1] + (wall_x - a[0]) / (b[0] - a[0]) * (b[1] - a[1])
    person_radius = s.target.radius_m
    assert door[0] + person_radius <= y <= door[1] - person_radius


@pytest.mark.parametrize("name", ["person_stops", "u_turn", "crowd", "doorway"])
def test_the_hard_scenes_follow_a_marker_with_the_standard_setup(name):
    s = scene(name)
    assert s.follows() and s.description
    assert s.target.marker.marker.aruco_dictionary == "DICT_4X4_50"
    assert s.target.marker.placement == "back"
    assert s.robot.start_xy_m == [0.0, 0.0] and s.robot.start_yaw_deg == 0.0
    # The target starts where the camera sees it: ahead, within the 60 deg view.
    first = (np.asarray(s.target.path.samples_txy[0][1:]) if s.target.path.samples_txy
             else np.asarray(s.target.path.waypoints_m[0]))
    assert 0.9 <= first[0] <= 1.6 and abs(math.atan2(first[1], first[0])) < math.radians(25)
