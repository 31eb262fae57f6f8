"""VfhPlanner ports, rate, frames and state on a tiny context."""

import math

import numpy as np
import pytest
from pydrake.geometry import Box
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction
from pydrake.multibody.tree import SpatialInertia, UnitInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from follower.conventions import TrackStatus, rotation_2d
from follower.planning.vfh import VfhParams, scan_to_points, vfh_step
from follower.planning.vfh_system import VfhPlanner
from follower.sensors.lidar import LidarParams, Primitive, RayCaster, beam_angles, cast_scan
from follower.sensors.lidar_system import Lidar2d


def thesis_vfh() -> VfhParams:
    """The thesis's 15 deg sectors (s_max 6) and its slowing in narrow valleys (as in
    test_vfh.py): the numbers below are worked out for them."""
    return VfhParams(sector_deg=15.0, s_max_sectors=6, min_speed_factor=0.3)


LIDAR = LidarParams(range_noise_std_m=0.0)
MOUNT = (0.15, 0.0, 0.0)


def world_pose(x, y, z, yaw):
    X = np.eye(4)
    X[:2, :2] = rotation_2d(yaw)
    X[:3, 3] = (x, y, z)
    return X


def wall_gap_scan(robot_pose, wall_x_B=1.5, gap=(-0.1, 1.1)):
    """Scan of a gapped wall ahead of a robot at ``robot_pose`` [x, y, h] in W."""
    x, y, h = robot_pose
    prims = [Primitive("box", (0.1, 6.0, 2.0)), Primitive("box", (0.1, 6.0, 2.0))]
    poses = []
    for y_B in (gap[0] - 3.0, gap[1] + 3.0):
        p = np.array([x, y]) + rotation_2d(h) @ np.array([wall_x_B, y_B])
        poses.append(world_pose(p[0], p[1], 0.5, h))
    X_WL = world_pose(*(np.array([x, y]) + rotation_2d(h) @ np.array(MOUNT[:2])), 0.3, h)
    ranges, _ = cast_scan(RayCaster(prims), X_WL, np.stack(poses), LIDAR)
    return ranges


def make(params=None, **kwargs):
    dut = VfhPlanner(params or thesis_vfh(), LIDAR, X_BL=RigidTransform(list(MOUNT)), **kwargs)
    return dut, dut.CreateDefaultContext()


def fix(dut, context, scan, target_W, pose_W):
    dut.GetInputPort("scan").FixValue(context, scan)
    dut.GetInputPort("target_estimate").FixValue(context, np.r_[target_W, 0.0, 0.0])
    dut.GetInputPort("pose_estimate").FixValue(context, pose_W)


def step(dut, context):
    values = dut.EvalUniquePeriodicDiscreteUpdate(context)
    context.SetDiscreteState(values)
    names = ["steering_direction", "free_way", "speed_factor"]
    return [dut.GetOutputPort(name).Eval(context)[0] for name in names]


def test_ports_rate_and_initial_outputs():
    dut, context = make()
    assert [dut.get_input_port(i).get_name() for i in range(dut.num_input_ports())] == [
        "scan", "target_estimate", "pose_estimate", "people_motion", "track_status"]
    assert dut.GetInputPort("scan").size() == 360
    for name in ("steering_direction", "free_way", "speed_factor"):
        assert dut.GetOutputPort(name).size() == 1
    assert dut.GetOutputPort("binary_histogram").size() == 24
    attribute = dut.GetUniquePeriodicDiscreteUpdateAttribute()
    np.testing.assert_allclose(attribute.period_sec(), 1.0 / LIDAR.rate_hz)
    np.testing.assert_allclose(attribute.offset_sec(), 0.01)
    for i in range(dut.num_output_ports()):
        for j in range(dut.num_input_ports()):
            assert not dut.HasDirectFeedthrough(j, i)
    np.testing.assert_array_equal(dut.GetOutputPort("free_way").Eval(context), [1.0])
    np.testing.assert_array_equal(dut.GetOutputPort("speed_factor").Eval(context), [1.0])


def test_free_space_steers_at_the_target_in_the_robot_frame():
    dut, context = make()
    pose_W = np.array([1.0, 2.0, 0.7])
    target_B = np.array([2.0, -1.0])
    target_W = pose_W[:2] + rotation_2d(pose_W[2]) @ target_B
    fix(dut, context, np.full(360, LIDAR.max_range_m), target_W, pose_W)
    steering, free_way, speed = step(dut, context)
    np.testing.assert_allclose(steering, math.atan2(-1.0, 2.0), atol=1e-12)
    assert free_way == 1.0 and speed == 1.0


def test_gap_matches_the_pure_planner_and_any_robot_pose():
    # The same scene in the robot frame, seen from two different world poses, gives the same
    # steering; both equal the pure function's result on the mount-shifted returns.
    outputs = []
    for pose_W in (np.array([0.0, 0.0, 0.0]), np.array([-3.0, 4.0, 2.5])):
        dut, context = make()
        target_W = pose_W[:2] + rotation_2d(pose_W[2]) @ np.array([4.0, 0.0])
        scan = wall_gap_scan(pose_W)
        fix(dut, context, scan, target_W, pose_W)
        outputs.append(step(dut, context))
        points = scan_to_points(scan, beam_angles(LIDAR), LIDAR.max_range_m, MOUNT)
        expected = vfh_step(points, np.array([4.0, 0.0]), thesis_vfh())
        np.testing.assert_allclose(outputs[-1][0], expected.direction_rad, atol=1e-9)
        np.testing.assert_allclose(dut.GetOutputPort("binary_histogram").Eval(context),
                                   expected.binary_histogram)
    np.testing.assert_allclose(outputs[0], outputs[1], atol=1e-9)
    steering, free_way, speed = outputs[0]
    assert free_way == 0.0
    assert -0.1 + 0.3 <= 1.5 * math.tan(steering) <= 1.1 - 0.3
    assert speed < 1.0


def test_hysteresis_and_previous_choice_live_in_the_state():
    params = thesis_vfh()
    dut, context = make(params)
    pose_W = np.array([0.0, 0.0, 0.0])
    # A small arc of returns ahead whose histogram value sits between tau_low and tau_high
    # in sector 0 (searched over its distance).
    scan = np.full(360, LIDAR.max_range_m)
    for distance in np.arange(1.0, 3.0, 0.01):
        trial = scan.copy()
        trial[[-2, -1, 0, 1, 2]] = distance
        points = scan_to_points(trial, beam_angles(LIDAR), LIDAR.max_range_m, MOUNT)
        h0 = vfh_step(points, np.array([5.0, 0.0]), params).primary_histogram[0]
        if params.tau_low < h0 < params.tau_high:
            scan = trial
            break
    else:
        pytest.fail("no in-between distance found")
    fix(dut, context, scan, np.array([5.0, 0.0]), pose_W)
    binary = dut.GetOutputPort("binary_histogram")
    step(dut, context)
    assert binary.Eval(context)[0] == 0.0  # previous was free -> stays free
    blocked = np.zeros(24)
    blocked[0] = 1.0
    context.SetDiscreteState(4, blocked)
    steering, _, _ = step(dut, context)
    assert binary.Eval(context)[0] == 1.0  # previous was blocked -> stays blocked
    assert steering != 0.0
    # The previous choice is kept in W: [1, direction + heading].
    previous = context.get_discrete_state(5).get_value()
    np.testing.assert_allclose(previous, [1.0, steering + pose_W[2]])


def test_non_finite_inputs_hold_the_state():
    dut, context = make()
    fix(dut, context, np.full(360, 10.0), np.array([np.nan, 0.0]), np.zeros(3))
    before = context.get_discrete_state().get_vector(0).get_value().copy()
    step(dut, context)
    np.testing.assert_array_equal(context.get_discrete_state().get_vector(0).get_value(),
                                  before)


def test_bad_arguments():
    with pytest.raises(ValueError, match="offset_sec"):
        VfhPlanner(thesis_vfh(), LIDAR, offset_sec=0.5)
    params = thesis_vfh()
    params.tau_high = 1.0
    with pytest.raises(ValueError, match="tau_high"):
        VfhPlanner(params, LIDAR)


def test_previous_choice_is_the_target_bearing_on_a_free_way():
    dut, context = make()
    pose_W = np.array([0.5, -0.5, 0.3])
    target_B = np.array([2.0, 0.5])
    target_W = pose_W[:2] + rotation_2d(pose_W[2]) @ target_B
    fix(dut, context, np.full(360, LIDAR.max_range_m), target_W, pose_W)
    _, free_way, _ = step(dut, context)
    assert free_way == 1.0
    previous = context.get_discrete_state(5).get_value()
    np.testing.assert_allclose(previous, [1.0, math.atan2(0.5, 2.0) + pose_W[2]])


def test_wired_after_a_lidar_in_a_simulation_uses_the_fresh_scan():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.01)
    friction = CoulombFriction(0.5, 0.5)
    for y in (-3.1, 4.1):
        plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform([1.5, y, 0.5]),
                                        Box(0.1, 6.0, 2.0), f"wall_{y}", friction)
    robot = plant.AddModelInstance("robot")
    chassis = plant.AddRigidBody("chassis", robot,
                                 SpatialInertia(5.0, np.zeros(3), UnitInertia.SolidBox(1, 1, 1)))
    plant.set_gravity_enabled(robot, False)
    plant.Finalize()
    X_BL = RigidTransform([MOUNT[0], MOUNT[1], 0.3])
    lidar = builder.AddSystem(Lidar2d(plant, scene_graph, chassis, X_BL, LIDAR))
    dut = builder.AddSystem(VfhPlanner(thesis_vfh(), LIDAR, X_BL))
    builder.Connect(scene_graph.get_query_output_port(), lidar.GetInputPort("query_object"))
    builder.Connect(lidar.GetOutputPort("scan"), dut.GetInputPort("scan"))
    target = builder.AddSystem(ConstantVectorSource([4.0, 0.0, 0.0, 0.0]))
    pose = builder.AddSystem(ConstantVectorSource([0.0, 0.0, 0.0]))
    builder.Connect(target.get_output_port(), dut.GetInputPort("target_estimate"))
    builder.Connect(pose.get_output_port(), dut.GetInputPort("pose_estimate"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.05)  # lidar scanned at 0, the planner updated at 0.01
    context = simulator.get_context()
    scan = lidar.GetOutputPort("scan").Eval(lidar.GetMyContextFromRoot(context))
    assert np.any(scan < LIDAR.max_range_m)
    expected = vfh_step(scan_to_points(scan, beam_angles(LIDAR), LIDAR.max_range_m, MOUNT),
                        np.array([4.0, 0.0]), thesis_vfh())
    dut_context = dut.GetMyContextFromRoot(context)
    np.testing.assert_allclose(dut.GetOutputPort("steering_direction").Eval(dut_context),
                               [expected.direction_rad])
    assert dut.GetOutputPort("free_way").Eval(dut_context)[0] == 0.0
    assert -0.1 + 0.3 <= 1.5 * math.tan(expected.direction_rad) <= 1.1 - 0.3


@pytest.mark.parametrize("status, cleared", [
    (TrackStatus.TRACKING, True), (TrackStatus.COASTING, True),
    (TrackStatus.LOST, False), (TrackStatus.WAITING, False)])
def test_only_a_live_track_clears_the_returns_round_its_estimate(status, cleared):
    """The estimate (the marker on her back) stands 0.2 m in front of a wall 1.5 m ahead,
    she against it (her body's returns would be there): while she is tracked the returns
    within target_exclusion_radius_m of it are hers, and the way to her is free; a lost
    estimate (where she was) or the WAITING placeholder clears nothing, and the wall is in
    the way (the blind-wall fault test: the search drove into the wall by her last
    estimate)."""
    dut, context = make(VfhParams())
    pose_W = np.array([0.0, 0.0, 0.0])
    fix(dut, context, wall_gap_scan(pose_W, gap=(2.0, 3.0)), [1.25, -0.5], pose_W)
    dut.GetInputPort("track_status").FixValue(context, [float(status)])
    assert step(dut, context)[1] == (1.0 if cleared else 0.0)
    # Unconnected: as if live (the returns are always cleared).
    dut, context = make(VfhParams())
    fix(dut, context, wall_gap_scan(pose_W, gap=(2.0, 3.0)), [1.25, -0.5], pose_W)
    assert step(dut, context)[1] == 1.0
