"""Lidar2d on tiny plants: geometry collection, self-exclusion, foliage, poses, noise, rate."""

import math

import numpy as np
import pytest
from pydrake.geometry import (
    Box,
    Capsule,
    Convex,
    Cylinder,
    GeometryInstance,
    HalfSpace,
    IllustrationProperties,
    Sphere,
)
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction
from pydrake.multibody.tree import SpatialInertia, UnitInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from follower.sensors.lidar import LidarParams
from follower.sensors.lidar_system import Lidar2d

MOUNT_HEIGHT = 0.30
FRICTION = CoulombFriction(0.5, 0.5)


def build(params=None, excluded_bodies=None, with_log=False):
    """World: wall box ahead, trunk cylinder left, foliage sphere (no proximity) right,
    a free 'person' capsule, a free robot body with its own collision box around the mount."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.01)
    world = plant.world_body()
    plant.RegisterCollisionGeometry(world, RigidTransform(), HalfSpace(), "ground", FRICTION)
    plant.RegisterCollisionGeometry(world, RigidTransform([0, 0, -0.05]), Box(30, 30, 0.1),
                                    "ground_box", FRICTION)
    plant.RegisterCollisionGeometry(world, RigidTransform([4.0, 0.0, 0.5]), Box(0.2, 6, 1),
                                    "wall", FRICTION)
    plant.RegisterCollisionGeometry(world, RigidTransform([0.0, 3.0, 1.0]), Cylinder(0.25, 2),
                                    "trunk", FRICTION)
    foliage = GeometryInstance(RigidTransform([0.0, -2.0, 0.3]), Sphere(0.5), "foliage")
    foliage.set_illustration_properties(IllustrationProperties())
    plant.RegisterVisualGeometry(world, foliage)

    person_instance = plant.AddModelInstance("person")
    person = plant.AddRigidBody("person", person_instance,
                                SpatialInertia(1.0, np.zeros(3), UnitInertia.SolidSphere(0.2)))
    plant.RegisterCollisionGeometry(person, RigidTransform(), Capsule(0.2, 1.4), "person",
                                    FRICTION)

    robot_instance = plant.AddModelInstance("robot")
    chassis = plant.AddRigidBody("chassis", robot_instance,
                                 SpatialInertia(5.0, np.zeros(3), UnitInertia.SolidBox(1, 1, 1)))
    plant.RegisterCollisionGeometry(chassis, RigidTransform([0, 0, 0.3]), Box(0.6, 0.5, 0.4),
                                    "chassis", FRICTION)
    wheel = plant.AddRigidBody("wheel", robot_instance,
                               SpatialInertia(0.5, np.zeros(3), UnitInertia.SolidSphere(0.1)))
    plant.RegisterCollisionGeometry(wheel, RigidTransform(), Sphere(0.45), "big_wheel",
                                    FRICTION)
    plant.set_gravity_enabled(person_instance, False)
    plant.set_gravity_enabled(robot_instance, False)
    plant.Finalize()
    X_BL = RigidTransform([0.15, 0.0, MOUNT_HEIGHT])
    dut = builder.AddSystem(Lidar2d(plant, scene_graph, chassis, X_BL, params,
                                    excluded_bodies=excluded_bodies))
    builder.Connect(scene_graph.get_query_output_port(), dut.GetInputPort("query_object"))
    logger = LogVectorOutput(dut.GetOutputPort("scan"), builder, 0.05) if with_log else None
    diagram = builder.Build()
    return dict(diagram=diagram, plant=plant, dut=dut, chassis=chassis, person=person,
                wheel=wheel, logger=logger, scene_graph=scene_graph)


def place(world, context, robot_xy_yaw=(0.0, 0.0, 0.0), person_xy=(20.0, 20.0)):
    plant = world["plant"]
    plant_context = plant.GetMyMutableContextFromRoot(context)
    x, y, yaw = robot_xy_yaw
    X_WB = RigidTransform(RollPitchYaw(0, 0, yaw), [x, y, 0.0])
    plant.SetFreeBodyPose(plant_context, world["chassis"], X_WB)
    plant.SetFreeBodyPose(plant_context, world["wheel"], X_WB)
    plant.SetFreeBodyPose(plant_context, world["person"],
                          RigidTransform([person_xy[0], person_xy[1], 0.9]))


def scan_now(world, context):
    dut = world["dut"]
    dut_context = dut.GetMyContextFromRoot(context)
    values = dut.EvalUniquePeriodicDiscreteUpdate(dut_context)
    n = dut.params.num_beams
    return values.get_vector(0).CopyToVector()[:n], values.get_vector(1).CopyToVector()[:n]


def geometry_value(world, name):
    inspector = world["scene_graph"].model_inspector()
    for g in world["dut"].geometry_ids():
        if inspector.GetName(g).endswith(name):
            return float(g.get_value())
    raise KeyError(name)


NOISELESS = LidarParams(num_beams=360, range_noise_std_m=0.0)


def test_collects_proximity_primitives_only_and_excludes_robot():
    world = build(NOISELESS)
    inspector = world["scene_graph"].model_inspector()
    names = sorted(inspector.GetName(g).split("::")[-1] for g in world["dut"].geometry_ids())
    # Ground half-space skipped, foliage (illustration only) not seen, robot's own excluded.
    assert names == ["ground_box", "person", "trunk", "wall"]
    kinds = sorted(p.kind for p in world["dut"].primitives())
    assert kinds == ["box", "box", "capsule", "cylinder"]


def test_ranges_match_closed_form_and_follow_the_robot_pose():
    world = build(NOISELESS)
    context = world["diagram"].CreateDefaultContext()
    place(world, context)
    ranges, hits = scan_now(world, context)
    mount_x = 0.15
    wall, trunk = geometry_value(world, "wall"), geometry_value(world, "trunk")
    # Beam 0 (forward): wall face at x = 3.9; beam 90 (left): trunk at y = 3 - 0.25 from
    # the mount at (0.15, 0); beam 270 (right): foliage is not solid -> nothing.
    np.testing.assert_allclose(ranges[0], 3.9 - mount_x, rtol=1e-12)
    assert hits[0] == wall
    np.testing.assert_allclose(ranges[90], 3.0 - math.sqrt(0.25**2 - mount_x**2), rtol=1e-9)
    assert hits[90] == trunk
    assert hits[270] == -1 and ranges[270] == NOISELESS.max_range_m
    # Every beam towards the wall's face: range = (3.9 - 0.15) / cos(a).
    a = world["dut"].scan_angles()
    toward = np.abs(np.arctan2(np.sin(a), np.cos(a))) < math.atan2(2.9, 3.75)
    np.testing.assert_allclose(ranges[toward], 3.75 / np.cos(a[toward]), rtol=1e-9)

    # Turn the robot left by 90 deg and move it: now the wall is to its right (beam 270).
    place(world, context, robot_xy_yaw=(1.0, 0.5, math.pi / 2))
    ranges, hits = scan_now(world, context)
    mount = np.array([1.0, 0.5 + mount_x])
    np.testing.assert_allclose(ranges[270], 3.9 - mount[0], rtol=1e-9)
    assert hits[270] == wall


def test_person_seen_and_moves_with_its_body():
    world = build(NOISELESS)
    context = world["diagram"].CreateDefaultContext()
    place(world, context, person_xy=(2.0, 0.0))
    ranges, hits = scan_now(world, context)
    np.testing.assert_allclose(ranges[0], 2.0 - 0.2 - 0.15, rtol=1e-12)
    assert hits[0] == geometry_value(world, "person")
    place(world, context, person_xy=(-1.5, 0.0))
    ranges, hits = scan_now(world, context)
    np.testing.assert_allclose(ranges[180], 1.5 - 0.2 + 0.15, rtol=1e-12)
    assert hits[0] == geometry_value(world, "wall")


def test_without_self_exclusion_the_robot_blinds_itself():
    world = build(NOISELESS, excluded_bodies=[])
    context = world["diagram"].CreateDefaultContext()
    place(world, context)
    ranges, _ = scan_now(world, context)
    # The mount is inside the chassis box and the big wheel sphere: every range is zero.
    np.testing.assert_allclose(ranges, 0.0)


def test_periodic_scans_are_seeded_noisy_and_reproducible():
    params = LidarParams(num_beams=90, rate_hz=20.0, range_noise_std_m=0.02, seed=7)
    runs = []
    for _ in range(2):
        world = build(params, with_log=True)
        diagram = world["diagram"]
        simulator = Simulator(diagram)
        place(world, simulator.get_mutable_context())
        simulator.AdvanceTo(0.3)
        dut_context = world["dut"].GetMyContextFromRoot(simulator.get_context())
        count = dut_context.get_discrete_state(2).GetAtIndex(0)
        # Events at 0, 0.05, ..., 0.25 (the one at 0.3 is due in the next step) -> 6 scans.
        assert count == 6
        # The stamp is the scan's own time, not the clock's: at 0.3 it is still 0.25.
        assert world["dut"].GetOutputPort("scan_time").Eval(dut_context)[0] == \
            pytest.approx(0.25, abs=1e-12)
        runs.append(world["dut"].GetOutputPort("scan").Eval(dut_context))
        exact, hits = scan_now(world, simulator.get_mutable_context())
    np.testing.assert_array_equal(runs[0], runs[1])
    seen = hits >= 0
    residual = runs[0][seen] - exact[seen]
    assert np.all(residual != 0.0)
    assert np.max(np.abs(residual)) < 6 * 0.02
    np.testing.assert_array_equal(runs[0][~seen], params.max_range_m)
    # A different seed gives a different scan.
    world = build(LidarParams(num_beams=90, rate_hz=20.0, range_noise_std_m=0.02, seed=8))
    simulator = Simulator(world["diagram"])
    place(world, simulator.get_mutable_context())
    simulator.AdvanceTo(0.3)
    other = world["dut"].GetOutputPort("scan").Eval(
        world["dut"].GetMyContextFromRoot(simulator.get_context()))
    assert np.any(other[seen] != runs[0][seen])


def test_ports_and_initial_state():
    world = build(LidarParams(num_beams=12))
    dut = world["dut"]
    context = dut.CreateDefaultContext()
    assert dut.num_input_ports() == 1 and dut.num_output_ports() == 3
    assert dut.GetOutputPort("scan_time").Eval(context)[0] == -np.inf  # no scan yet
    np.testing.assert_array_equal(dut.GetOutputPort("scan").Eval(context), np.full(12, 10.0))
    np.testing.assert_array_equal(dut.GetOutputPort("hit_geometry").Eval(context),
                                  np.full(12, -1.0))
    assert not dut.HasDirectFeedthrough(0, 0)
    period = dut.GetUniquePeriodicDiscreteUpdateAttribute()
    np.testing.assert_allclose(period.period_sec(), 0.1)
    np.testing.assert_allclose(period.offset_sec(), 0.0)


def test_bad_params_rejected():
    with pytest.raises(ValueError, match="num_beams"):
        params = LidarParams()
        params.num_beams = -3
        build(params)


def test_convex_mesh_is_seen_as_its_bounding_box(tmp_path):
    obj = tmp_path / "cube.obj"
    vertices = [(x, y, z) for x in (-0.3, 0.3) for y in (-0.2, 0.2) for z in (0.0, 1.0)]
    faces = [(1, 3, 4, 2), (5, 6, 8, 7), (1, 2, 6, 5), (3, 7, 8, 4), (1, 5, 7, 3), (2, 4, 8, 6)]
    obj.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in vertices)
                   + "".join("f " + " ".join(map(str, f)) + "\n" for f in faces))
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.01)
    plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform([2.0, 0.0, 0.0]),
                                    Convex(str(obj)), "crate", FRICTION)
    robot = plant.AddModelInstance("robot")
    chassis = plant.AddRigidBody("chassis", robot,
                                 SpatialInertia(5.0, np.zeros(3), UnitInertia.SolidBox(1, 1, 1)))
    plant.Finalize()
    dut = builder.AddSystem(Lidar2d(plant, scene_graph, chassis, RigidTransform([0, 0, 0.3]),
                                    LidarParams(num_beams=4, range_noise_std_m=0.0)))
    builder.Connect(scene_graph.get_query_output_port(), dut.GetInputPort("query_object"))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    values = dut.EvalUniquePeriodicDiscreteUpdate(dut.GetMyContextFromRoot(context))
    np.testing.assert_allclose(values.get_vector(0).CopyToVector()[0], 2.0 - 0.3, rtol=1e-9)
    assert [p.kind for p in dut.primitives()] == ["box"]


def test_lidar_fixed_to_the_world_sees_the_world():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.01)
    plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform([0.0, 2.0, 0.3]),
                                    Sphere(0.5), "ball", FRICTION)
    plant.Finalize()
    dut = builder.AddSystem(Lidar2d(plant, scene_graph, plant.world_body(),
                                    RigidTransform([0.0, 0.0, 0.3]),
                                    LidarParams(num_beams=4, range_noise_std_m=0.0)))
    builder.Connect(scene_graph.get_query_output_port(), dut.GetInputPort("query_object"))
    context = builder.Build().CreateDefaultContext()
    values = dut.EvalUniquePeriodicDiscreteUpdate(dut.GetMyContextFromRoot(context))
    np.testing.assert_allclose(values.get_vector(0).CopyToVector(), [10.0, 1.5, 10.0, 10.0])
