"""People crossing the robot's way: who they are (pure), and that VFH+ keeps its line past
them instead of steering round (pure step and the planner's port)."""

import math

import numpy as np
import pytest

from follower.perception.people_motion import pack
from follower.planning.crossing import crossing_people
from follower.planning.vfh import VfhParams, vfh_step
from follower.planning.vfh_system import VfhPlanner
from follower.sensors.lidar import LidarParams, beam_angles

ROBOT = np.array([1.0, 2.0])  # in W
PERSON = np.array([3.0, 2.0])  # 2 m straight ahead of it


@pytest.mark.parametrize("velocity, crossing", [
    ((0.0, 1.2), True),     # straight across the line of sight
    ((0.6, -0.9), True),    # slanting, mostly across
    ((1.2, 0.8), True),     # slanting away: out of the way soon
    ((-1.2, 0.0), False),   # walking at the robot: the safety layer gives way
    ((-1.0, 0.5), False),   # slanting at the robot
    ((1.0, 0.1), False),    # walking ahead along the robot's way: overtake round them
    ((0.0, 0.3), False),    # too slow to be gone soon: a person standing, shuffling
    ((0.0, 0.0), False),
    ((math.nan, math.nan), False),  # unknown velocity: stays on the map
])
def test_crossing_is_moving_across_the_line_of_sight(velocity, crossing):
    rows = np.array([[*PERSON, *velocity]])
    found = crossing_people(rows, ROBOT, speed_mps=0.4)
    assert len(found) == int(crossing)
    if crossing:
        np.testing.assert_array_equal(found[0], PERSON)


def test_no_candidates_or_a_disabled_speed_find_no_one():
    assert crossing_people(np.zeros((0, 4)), ROBOT, 0.4).shape == (0, 2)
    assert len(crossing_people([[*PERSON, 0.0, 1.2]], ROBOT, math.inf)) == 0
    assert len(crossing_people([[*ROBOT, 0.0, 1.2]], ROBOT, 0.4)) == 0  # no line of sight


def body_points(centre_B, radius=0.2, n=40):
    """The returns of a round body facing the robot at the origin (its near half)."""
    centre_B = np.asarray(centre_B, dtype=float)
    facing = math.atan2(-centre_B[1], -centre_B[0])
    a = facing + np.linspace(-math.pi / 2, math.pi / 2, n)
    return centre_B + radius * np.c_[np.cos(a), np.sin(a)]


def test_a_crossing_person_is_left_off_the_map_and_the_way_stays_free():
    params = VfhParams()
    person_B, target_B = np.array([1.5, 0.05]), np.array([3.5, 0.0])
    points = body_points(person_B)
    round_them = vfh_step(points, target_B, params)
    assert not round_them.free_way and abs(round_them.direction_rad) > 0.2
    past_them = vfh_step(points, target_B, params, crossing_B=[person_B])
    assert past_them.free_way and past_them.direction_rad == pytest.approx(0.0, abs=1e-9)
    assert len(past_them.removed_points_B) == len(points) and len(past_them.points_B) == 0
    # Radius 0 plans round them again.
    off = VfhParams(crossing_exclusion_radius_m=0.0)
    assert not vfh_step(points, target_B, off, crossing_B=[person_B]).free_way


def planner_free_way(velocity_B, connect=True, heading=0.7):
    """The planner at (1, 2) facing ``heading``, the target 3.5 m ahead, a person 1.5 m ahead
    (``velocity_B`` in the robot's frame)."""
    from follower.conventions import rotation_2d

    R = rotation_2d(heading)
    lidar = LidarParams()
    dut = VfhPlanner(VfhParams(), lidar)
    context = dut.CreateDefaultContext()
    angles = beam_angles(lidar)
    centre, radius = np.array([1.5, 0.05]), 0.2
    u = np.c_[np.cos(angles), np.sin(angles)]
    along = u @ centre
    miss = np.abs(u[:, 0] * centre[1] - u[:, 1] * centre[0])
    hit = (miss <= radius) & (along > 0)
    ranges = np.full(len(angles), lidar.max_range_m)
    ranges[hit] = along[hit] - np.sqrt(radius**2 - miss[hit] ** 2)
    dut.GetInputPort("scan").FixValue(context, ranges)
    dut.GetInputPort("target_estimate").FixValue(context, [*(ROBOT + R @ [3.5, 0.0]), 0.0, 0.0])
    dut.GetInputPort("pose_estimate").FixValue(context, [*ROBOT, heading])
    if connect:
        dut.GetInputPort("people_motion").FixValue(
            context, pack(np.array([[*(ROBOT + R @ centre), *(R @ velocity_B)]])))
    context.SetDiscreteState(dut.EvalUniquePeriodicDiscreteUpdate(context))
    return dut.GetOutputPort("free_way").Eval(context)[0]


def test_the_planner_keeps_its_line_past_a_crosser_not_past_someone_standing():
    assert planner_free_way([0.0, 1.3]) == 1.0
    assert planner_free_way([0.0, 0.0]) == 0.0
    assert planner_free_way([0.0, 1.3], connect=False) == 0.0
