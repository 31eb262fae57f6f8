"""The simulated world: walkers, obstacles and foliage, wheel contact, the leader robot.

Measured (Drake 1.51, 0.01 s step): a walker at 1.2 m/s lags its trajectory by exactly one
plant step (12 mm) on straights, and by up to 5 cm for ~0.2 s after it starts, turns a sharp
corner, or stops (the PD joints see a velocity step). A robot driven at constant wheel speed
moves at 0.99943 r omega (the wheel sphere sinks 0.11 mm; lagged contact puts the point
half-way): a 0.057 % rolling-radius error, no slip, no sideways drift.
"""

import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from pydrake.geometry import Role
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from diagrams.follow import run_scene
from follower.conventions import wrap_angle
from follower.evaluation.ground_truth import planar_pose
from follower.scene import (
    DriveSegment,
    LeaderSpec,
    MarkerPlacement,
    ObstacleSpec,
    PathSpec,
    PersonSpec,
    RobotSpec,
    Scene,
)
from follower.world.world import add_world, marker_pose_on_body

TIME_STEP_S = 0.01
TABLE = ObstacleSpec(name="table", shape="box", size_m=[1.2, 0.8, 0.75], xy_m=[3.0, 0.0])
FOLIAGE = ObstacleSpec(name="leaves", shape="sphere", size_m=[0.6], xy_m=[0.0, 4.0], z_m=1.2,
                       solid=False)


def walker_scene() -> Scene:
    """Alice walks straight through the table, turns sharp right, stops; Bob crosses it."""
    alice = PersonSpec(name="alice", marker=MarkerPlacement(),
                       path=PathSpec(waypoints_m=[[0.0, 0.0], [6.0, 0.0], [6.0, -3.0]],
                                     speed_mps=1.2, start_time_s=0.5,
                                     stop_decel_mps2=0.0))  # a dead stop: the PD's worst
    bob = PersonSpec(name="bob", path=PathSpec(waypoints_m=[[3.0, 2.0], [3.0, -2.0]],
                                               speed_mps=1.0))
    return Scene(robot=RobotSpec(start_xy_m=[-3.0, 3.0]), target=alice, passers_by=[bob],
                 obstacles=[TABLE, FOLIAGE])


def build_world(scene, tmp_path):
    builder = DiagramBuilder()
    world = add_world(builder, scene, tmp_path)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    plant_context = world.plant.GetMyContextFromRoot(simulator.get_mutable_context())
    return world, simulator, plant_context


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    """Walks the scene for 9 s; samples each person's true and desired pose every 20 ms."""
    world, simulator, plant_context = build_world(walker_scene(), tmp_path_factory.mktemp("w"))
    plant = world.plant
    torsos = {p.spec.name: plant.GetBodyByName(f"{p.spec.name}_body", p.instance)
              for p in world.people}
    samples = {name: [] for name in torsos}
    for t in np.arange(0.02, 9.0, 0.02):
        simulator.AdvanceTo(t)
        for p in world.people:
            true = planar_pose(plant.EvalBodyPoseInWorld(plant_context, torsos[p.spec.name]))
            samples[p.spec.name].append(
                (t, *true, *p.trajectory.value(t).ravel(),
                 *p.trajectory.value(t - TIME_STEP_S).ravel()))
    return world, {name: np.array(rows) for name, rows in samples.items()}


def test_walker_tracks_its_path_through_the_table(walk):
    _, samples = walk
    s = samples["alice"]
    t, true, desired, desired_prev = s[:, 0], s[:, 1:4], s[:, 4:7], s[:, 7:10]
    error = np.linalg.norm(true[:, :2] - desired[:, :2], axis=1)
    # Start at 0.5 s, corner at 5.5 s, stop at 8.0 s: PD transients of up to 5 cm.
    assert np.max(error) <= 0.06
    steady = ((t > 1.2) & (t < 5.1)) | ((t > 6.5) & (t < 7.9)) | (t > 8.7)
    # In steady walking the only error is one plant step of lag: speed * time step ...
    assert np.max(error[steady]) <= 1.2 * TIME_STEP_S + 1e-3
    # ... the pose is the desired one of the step before (or, when the sample lands just
    # after an update event, of this step).
    lag_error = np.minimum(error, np.linalg.norm(true[:, :2] - desired_prev[:, :2], axis=1))
    assert np.max(lag_error[steady]) <= 1e-3
    yaw_error = np.abs(wrap_angle(true[:, 2] - desired[:, 2]))
    assert np.max(yaw_error) <= 0.08
    assert np.max(yaw_error[steady]) <= 1e-3
    # Through the table: x crosses the table's footprint [2.4, 3.6] at walking speed.
    inside = (true[:, 0] > 2.4) & (true[:, 0] < 3.6)
    assert inside.sum() * 0.02 == pytest.approx(1.2 / 1.2, abs=0.05)
    np.testing.assert_allclose(true[inside, 1], 0.0, atol=1e-6)
    # And ends where the path ends.
    np.testing.assert_allclose(true[-1, :2], [6.0, -3.0], atol=1e-3)


def test_people_are_not_stopped_by_obstacles(walk):
    world, samples = walk
    bob = samples["bob"]  # crosses the table's full width: 4 m at 1 m/s
    np.testing.assert_allclose(bob[-1, 1:3], [3.0, -2.0], atol=1e-3)
    crossing = np.flatnonzero((bob[:, 2] > -0.4) & (bob[:, 2] < 0.4))
    first, last = crossing[0], crossing[-1]
    speed = (bob[first, 2] - bob[last, 2]) / (bob[last, 0] - bob[first, 0])
    np.testing.assert_allclose(speed, 1.0, rtol=0.03)  # +-1 step of sampling jitter
    np.testing.assert_allclose(bob[crossing, 1], 3.0, atol=1e-6)
    # Because their proximity geometry is filtered against the obstacles' ...
    plant, inspector = world.plant, world.scene_graph.model_inspector()
    table_ids = plant.GetCollisionGeometriesForBody(world.obstacle_bodies["table"])
    robot_ids = plant.GetCollisionGeometriesForBody(
        plant.GetBodyByName("chassis", world.robot.instance))
    assert table_ids and robot_ids
    for p in world.people:
        person_ids = plant.GetCollisionGeometriesForBody(
            plant.GetBodyByName(f"{p.spec.name}_body", p.instance))
        assert person_ids  # they have proximity geometry (the lidar sees them) ...
        for a in person_ids:
            assert all(inspector.CollisionFiltered(a, b) for b in table_ids)
            # ... but the robot can still touch them.
            assert not any(inspector.CollisionFiltered(a, b) for b in robot_ids)
    # ... and only theirs: the robot still collides with the table.
    assert not any(inspector.CollisionFiltered(a, b) for a in robot_ids for b in table_ids)


def test_foliage_has_no_proximity_role_but_is_seen(walk):
    world, _ = walk
    plant, inspector = world.plant, world.scene_graph.model_inspector()
    leaves = world.obstacle_bodies["leaves"]
    assert plant.GetCollisionGeometriesForBody(leaves) == []
    frame = plant.GetBodyFrameIdOrThrow(leaves.index())
    for role in (Role.kPerception, Role.kIllustration):
        assert inspector.NumGeometriesForFrameWithRole(frame, role) == 1
    assert inspector.NumGeometriesForFrameWithRole(frame, Role.kProximity) == 0
    table_frame = plant.GetBodyFrameIdOrThrow(world.obstacle_bodies["table"].index())
    assert inspector.NumGeometriesForFrameWithRole(table_frame, Role.kProximity) == 1


def test_marker_only_on_the_people_who_wear_one(walk):
    world, _ = walk
    inspector = world.scene_graph.model_inspector()
    names = [inspector.GetName(g) for g in inspector.GetAllGeometryIds(Role.kPerception)]
    assert sum("alice_marker" in n for n in names) == 1
    assert not any("bob_marker" in n for n in names)


@pytest.mark.parametrize("placement, facing", [("back", -1.0), ("chest", 1.0)])
def test_marker_faces_backwards_or_forwards(placement, facing):
    X_PM = marker_pose_on_body(placement, 0.205, 1.1)
    R = X_PM.rotation().matrix()
    np.testing.assert_allclose(R[:, 2], [facing, 0.0, 0.0])  # z_M out of the face
    np.testing.assert_allclose(R[:, 1], [0.0, 0.0, 1.0])  # image top up
    np.testing.assert_allclose(np.linalg.det(R), 1.0)
    np.testing.assert_allclose(X_PM.translation(), [facing * 0.205, 0.0, 1.1])


def test_driving_straight_at_constant_wheel_speed_gives_v_equals_r_omega(tmp_path):
    world, simulator, plant_context = build_world(Scene(), tmp_path)
    plant = world.plant
    r_k = world.geometry.wheel_radius_m
    omega = 12.0  # [rad/s] -> 1.2 m/s
    command = world.robot.command
    command.GetInputPort("velocity_command").FixValue(
        command.GetMyContextFromRoot(simulator.get_context()), [omega * r_k, 0.0])
    chassis = plant.GetBodyByName("chassis", world.robot.instance)
    joints = [plant.GetJointByName(n, world.robot.instance)
              for n in ("left_wheel_joint", "right_wheel_joint")]
    simulator.AdvanceTo(2.0)  # spin-up transient over
    x0 = plant.EvalBodyPoseInWorld(plant_context, chassis).translation().copy()
    q0 = np.array([j.get_angle(plant_context) for j in joints])
    simulator.AdvanceTo(4.0)
    X = plant.EvalBodyPoseInWorld(plant_context, chassis)
    V = plant.EvalBodySpatialVelocityInWorld(plant_context, chassis)
    rates = np.array([j.get_angular_rate(plant_context) for j in joints])
    np.testing.assert_allclose(rates, omega, rtol=1e-6)  # the PD actuators hold the speed
    rolled = r_k * (np.array([j.get_angle(plant_context) for j in joints]) - q0)
    travelled = X.translation() - x0
    # v = r omega within 0.1 % (measured 0.057 %: the effective rolling radius) ...
    np.testing.assert_allclose(V.translational()[0], r_k * omega, rtol=1e-3)
    np.testing.assert_allclose(travelled[0], rolled, rtol=1e-3)
    assert travelled[0] < rolled[0]  # sinking shortens the radius; never the other way
    # ... straight ahead, level, no sideways drift.
    assert abs(travelled[1]) <= 1e-6 and abs(V.translational()[1]) <= 1e-6
    assert abs(X.translation()[2]) <= 5e-4
    np.testing.assert_allclose(X.rotation().matrix(), np.eye(3), atol=1e-3)  # pitch 0.3 mrad


def brake_from(speed_mps, decel_mps2, tmp_path):
    """Drives straight at ``speed_mps``, then commands a stop braking at ``decel_mps2``.
    Returns (distance travelled, distance the wheels rolled, largest |pitch| [rad])."""
    from pydrake.math import RollPitchYaw

    world, simulator, plant_context = build_world(
        Scene(robot=RobotSpec(max_decel_mps2=decel_mps2)), tmp_path)
    plant, command = world.plant, world.robot.command
    port = command.GetInputPort("velocity_command")
    command_context = command.GetMyContextFromRoot(simulator.get_context())
    chassis = plant.GetBodyByName("chassis", world.robot.instance)
    joints = [plant.GetJointByName(n, world.robot.instance)
              for n in ("left_wheel_joint", "right_wheel_joint")]
    port.FixValue(command_context, [speed_mps, 0.0])
    simulator.AdvanceTo(3.0)
    x0 = plant.EvalBodyPoseInWorld(plant_context, chassis).translation().copy()
    q0 = np.array([j.get_angle(plant_context) for j in joints])
    port.FixValue(command_context, [0.0, 0.0])
    pitch = 0.0
    for t in np.arange(3.005, 5.0, 0.005):
        simulator.AdvanceTo(t)
        X = plant.EvalBodyPoseInWorld(plant_context, chassis)
        pitch = max(pitch, abs(RollPitchYaw(X.rotation()).pitch_angle()))
    travelled = X.translation()[0] - x0[0]
    rolled = world.geometry.wheel_radius_m * np.mean(
        [j.get_angle(plant_context) for j in joints] - q0)
    return travelled, rolled, pitch


@pytest.mark.parametrize("speed", [1.2, 2.0])
def test_braking_at_the_robots_limit_stops_in_v2_over_2b_level_and_without_skidding(
        tmp_path, speed):
    """At the default 1.5 m/s^2 a stop covers v^2 / (2 b) (plus the wheel PD loop's lag), the
    tyres hold it (the chassis travels what the wheels roll) and the chassis stays level."""
    travelled, rolled, pitch = brake_from(speed, 1.5, tmp_path)
    ideal = speed**2 / 3.0
    assert ideal - 0.01 < travelled < ideal + 0.03, (travelled, ideal)
    np.testing.assert_allclose(travelled, rolled, rtol=0.005)
    assert pitch < math.radians(0.5)


def test_braking_much_harder_tips_the_robot_forward(tmp_path):
    """Why the braking limit is 1.5 m/s^2: at 2.5 the mast's weight pitches the chassis
    forward (measured 26 deg from 1.2 m/s; 6 deg at 2.0 m/s^2)."""
    _, _, pitch = brake_from(1.2, 2.5, tmp_path)
    assert pitch > math.radians(10.0)


def test_leader_robot_is_built_and_drives_its_script(tmp_path):
    scene = Scene(
        robot=RobotSpec(start_xy_m=[0.0, 0.0], drive=[DriveSegment(duration_s=3.0)]),  # parked
        leader=LeaderSpec(name="leader", start_xy_m=[1.2, 0.5], start_yaw_deg=30.0,
                          drive=[DriveSegment(duration_s=3.0, v_mps=0.7)],
                          marker=MarkerPlacement(height_m=1.0)))
    result, follow = run_scene(scene, duration_s=3.0, asset_dir=tmp_path)
    world = follow.world
    plant, inspector = world.plant, world.scene_graph.model_inspector()
    assert world.leader is not None
    assert plant.GetModelInstanceName(world.leader.instance) == "leader"
    assert plant.num_actuators(world.leader.instance) == 2
    names = [inspector.GetName(g) for g in inspector.GetAllGeometryIds(Role.kPerception)]
    assert sum("leader_marker" in n for n in names) == 1
    # Ground truth in W (the follower's start = S here): starts at its pose, then drives
    # along its heading: 0.7 m/s for 3 s less half the 0.47 s ramp, at 0.99943 r.
    leader = result.recording["leader.pose_true"]
    np.testing.assert_allclose(leader.data[0], [1.2, 0.5, math.radians(30)], atol=1e-4)
    distance = (0.7 * 3.0 - 0.5 * 0.7 * (0.7 / 1.5)) * 0.99943
    expected = [1.2 + distance * math.cos(math.radians(30)),
                0.5 + distance * math.sin(math.radians(30)), math.radians(30)]
    np.testing.assert_allclose(leader.data[-1], expected, atol=0.01)
    # The follower, scripted to stand, stood still.
    np.testing.assert_allclose(result.recording["robot.pose_true"].data[-1], 0.0, atol=1e-4)


def test_world_frame_is_the_robot_start_pose(tmp_path):
    # Robot starts at (2, 1) facing +y of the scene; a person stands at (2, 3) in S,
    # that is 2 m straight ahead in W.
    scene = Scene(robot=RobotSpec(start_xy_m=[2.0, 1.0], start_yaw_deg=90.0,
                                  drive=[DriveSegment(duration_s=2.0, v_mps=0.5)]),
                  passers_by=[PersonSpec(name="p", path=PathSpec(
                      waypoints_m=[[2.0, 3.0], [2.0, 4.0]], start_time_s=100.0))])
    result, _ = run_scene(scene, duration_s=2.0, asset_dir=tmp_path)
    robot = result.recording["robot.pose_true"]
    np.testing.assert_allclose(robot.data[0], [0.0, 0.0, 0.0], atol=1e-9)
    assert robot.data[-1, 0] > 0.6
    np.testing.assert_allclose(robot.data[-1, 1:], 0.0, atol=1e-6)
    person = result.recording["person.p.pose_true"]
    np.testing.assert_allclose(person.data[0], [2.0, 0.0, 0.0], atol=1e-9)


def test_undriven_robot_does_not_crash_the_plant():
    """A World whose robots' velocity commands are left unconnected: they stand still (Drake
    1.51 aborted the process when some PD actuators had a desired state and others not)."""
    code = textwrap.dedent("""
        import tempfile
        from pathlib import Path
        from pydrake.systems.analysis import Simulator
        from pydrake.systems.framework import DiagramBuilder
        from follower.scene import PathSpec, PersonSpec, Scene
        from follower.world.world import add_world
        scene = Scene(passers_by=[PersonSpec(name="p", path=PathSpec(
            waypoints_m=[[2.0, 0.0], [4.0, 0.0]]))])
        builder = DiagramBuilder()
        world = add_world(builder, scene, Path(tempfile.mkdtemp()))
        simulator = Simulator(builder.Build())
        simulator.AdvanceTo(1.0)
        plant = world.plant
        context = plant.GetMyContextFromRoot(simulator.get_context())
        chassis = plant.GetBodyByName("chassis", world.robot.instance)
        print(*plant.EvalBodyPoseInWorld(context, chassis).translation()[:2])
    """)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr[-300:]
    x, y = (float(v) for v in done.stdout.split()[-2:])
    assert abs(x) < 1e-4 and abs(y) < 1e-4  # it stood still
