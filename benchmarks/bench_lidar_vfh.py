"""Lidar and VFH+ timing in a scene like the thesis park (SPEC §5, fig. 5.7-5.8).

Prints, measured side by side in one run:
* the pure ray cast (360 beams, 10 m) against the park's primitives, and the same cast done
  beam by beam (a naive loop, for the speed-up ratio);
* one ``Lidar2d`` periodic update in a Drake diagram (poses from the QueryObject + noise);
* one pure VFH+ step on that scan, and one ``VfhPlanner`` periodic update.
Targets: <= 1 ms per lidar scan and <= 1 ms per VFH step.
"""

import math
import time

import numpy as np
from pydrake.geometry import Box, Capsule, Cylinder, GeometryInstance, IllustrationProperties
from pydrake.geometry import Sphere as DrakeSphere
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction
from pydrake.multibody.tree import SpatialInertia, UnitInertia
from pydrake.systems.framework import DiagramBuilder

from follower.planning.vfh import VfhParams, scan_to_points, vfh_step
from follower.planning.vfh_system import VfhPlanner
from follower.sensors.lidar import LidarParams, Primitive, RayCaster, beam_angles, cast_scan
from follower.sensors.lidar_system import Lidar2d
from follower.world.robot_model import model_geometry

LIDAR_MOUNT = model_geometry().lidar_xyz_B_m  # the robot model's mount (yaw 0)

# name, Drake shape, (x, y, z, yaw) in the world: the thesis park's furniture.
PARK = [
    ("flowerbed", Box(2.0, 0.8, 0.4), (3.0, 2.5, 0.2, 0.3)),
    ("table_top", Box(1.2, 0.8, 0.05), (5.0, -1.5, 0.75, 0.0)),
    ("table_leg_1", Cylinder(0.03, 0.75), (5.55, -1.15, 0.375, 0.0)),
    ("table_leg_2", Cylinder(0.03, 0.75), (4.45, -1.15, 0.375, 0.0)),
    ("table_leg_3", Cylinder(0.03, 0.75), (5.55, -1.85, 0.375, 0.0)),
    ("table_leg_4", Cylinder(0.03, 0.75), (4.45, -1.85, 0.375, 0.0)),
    ("tree_trunk", Cylinder(0.2, 3.0), (2.0, -0.8, 1.5, 0.0)),
    ("armchair_seat", Box(0.8, 0.8, 0.45), (-2.0, 2.0, 0.225, 0.8)),
    ("armchair_back", Box(0.15, 0.8, 0.9), (-2.35, 2.35, 0.45, 0.8)),
    ("pillar", Box(0.5, 0.5, 3.0), (-1.5, -3.0, 1.5, 0.0)),
]
PEOPLE = [(1.2, 0.1), (2.6, 0.3), (-3.0, 0.5)]  # (x, y) of the target and two passers-by


def pose_matrix(x, y, z, yaw):
    return RigidTransform(RollPitchYaw(0, 0, yaw), [x, y, z]).GetAsMatrix4()


def pure_primitives():
    prims, poses = [], []
    for name, shape, (x, y, z, yaw) in PARK:
        if isinstance(shape, Box):
            prims.append(Primitive("box", tuple(shape.size()), name))
        else:
            prims.append(Primitive("cylinder", (shape.radius(), shape.length()), name))
        poses.append(pose_matrix(x, y, z, yaw))
    for i, (x, y) in enumerate(PEOPLE):
        prims.append(Primitive("capsule", (0.2, 1.4), f"person_{i}"))
        poses.append(pose_matrix(x, y, 0.9, 0.0))
    return prims, np.stack(poses)


def best_ms(fn, repeats=300, rounds=5):
    """Best of ``rounds`` of the mean time per call over ``repeats`` calls [ms]."""
    fn()
    best = math.inf
    for _ in range(rounds):
        start = time.perf_counter()
        for _ in range(repeats):
            fn()
        best = min(best, (time.perf_counter() - start) / repeats * 1e3)
    return best


def fresh_update(system, root_context):
    """One periodic discrete update, recomputed: a time change invalidates the cached one."""
    root_context.SetTime(root_context.get_time() + 1e-9)
    return system.EvalUniquePeriodicDiscreteUpdate(system.GetMyContextFromRoot(root_context))


def build_diagram(lidar_params, vfh_params):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.01)
    friction = CoulombFriction(0.5, 0.5)
    for name, shape, (x, y, z, yaw) in PARK:
        plant.RegisterCollisionGeometry(plant.world_body(),
                                        RigidTransform(RollPitchYaw(0, 0, yaw), [x, y, z]),
                                        shape, name, friction)
    foliage = GeometryInstance(RigidTransform([2.0, -0.8, 3.2]), DrakeSphere(1.5), "foliage")
    foliage.set_illustration_properties(IllustrationProperties())
    plant.RegisterVisualGeometry(plant.world_body(), foliage)
    people = []
    for i in range(len(PEOPLE)):
        instance = plant.AddModelInstance(f"person_{i}")
        body = plant.AddRigidBody("body", instance,
                                  SpatialInertia(70.0, np.zeros(3), UnitInertia.SolidSphere(0.3)))
        plant.RegisterCollisionGeometry(body, RigidTransform(), Capsule(0.2, 1.4), "capsule",
                                        friction)
        people.append(body)
    robot = plant.AddModelInstance("robot")
    chassis = plant.AddRigidBody("chassis", robot,
                                 SpatialInertia(20.0, np.zeros(3), UnitInertia.SolidBox(1, 1, 1)))
    plant.RegisterCollisionGeometry(chassis, RigidTransform([0, 0, 0.3]), Box(0.5, 0.4, 0.3),
                                    "chassis", friction)
    plant.Finalize()
    lidar = builder.AddSystem(Lidar2d(plant, scene_graph, chassis,
                                      RigidTransform(list(LIDAR_MOUNT)), lidar_params))
    builder.Connect(scene_graph.get_query_output_port(), lidar.GetInputPort("query_object"))
    planner = builder.AddSystem(VfhPlanner(vfh_params, lidar_params,
                                           RigidTransform(list(LIDAR_MOUNT))))
    builder.Connect(lidar.GetOutputPort("scan"), planner.GetInputPort("scan"))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetFreeBodyPose(plant_context, chassis, RigidTransform())
    for body, (x, y) in zip(people, PEOPLE, strict=True):
        plant.SetFreeBodyPose(plant_context, body, RigidTransform([x, y, 0.9]))
    return diagram, context, lidar, planner


def main():
    lidar_params = LidarParams(num_beams=360, fov_deg=360.0, max_range_m=10.0)
    vfh_params = VfhParams()
    prims, poses = pure_primitives()
    caster = RayCaster(prims)
    X_WL = pose_matrix(*LIDAR_MOUNT, 0.0)
    angles = beam_angles(lidar_params)
    ranges, hit = cast_scan(caster, X_WL, poses, lidar_params, angles)
    print(f"scene: {len(prims)} primitives, {np.count_nonzero(hit >= 0)} of "
          f"{lidar_params.num_beams} beams hit")

    pure_ms = best_ms(lambda: cast_scan(caster, X_WL, poses, lidar_params, angles))

    def beam_by_beam():
        directions = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], 1)
        for d in directions:
            caster.cast(X_WL[:3, 3], d[None, :], poses, lidar_params.max_range_m)

    naive_ms = best_ms(beam_by_beam, repeats=3, rounds=3)

    diagram, context, lidar, planner = build_diagram(lidar_params, vfh_params)
    lidar_context = lidar.GetMyContextFromRoot(context)
    system_ms = best_ms(lambda: fresh_update(lidar, context))
    values = lidar.EvalUniquePeriodicDiscreteUpdate(lidar_context)
    lidar_context.SetDiscreteState(values)
    system_scan = lidar.GetOutputPort("scan").Eval(lidar_context)

    points = scan_to_points(ranges, angles, lidar_params.max_range_m, LIDAR_MOUNT)
    target_B = np.array([PEOPLE[0][0], PEOPLE[0][1]])
    result = vfh_step(points, target_B, vfh_params)
    vfh_ms = best_ms(lambda: vfh_step(scan_to_points(ranges, angles, lidar_params.max_range_m,
                                                     LIDAR_MOUNT), target_B, vfh_params))
    planner_context = planner.GetMyContextFromRoot(context)
    planner.GetInputPort("target_estimate").FixValue(planner_context,
                                                     np.r_[target_B, 0.0, 0.0])
    planner.GetInputPort("pose_estimate").FixValue(planner_context, np.zeros(3))
    planner_ms = best_ms(lambda: fresh_update(planner, context))

    print(f"noise-free vs Lidar2d scan, max |diff| on hits: "
          f"{np.max(np.abs(system_scan - ranges)[hit >= 0]):.4f} m (noise std "
          f"{lidar_params.range_noise_std_m} m)")
    print(f"VFH: direction {math.degrees(result.direction_rad):+.1f} deg, free way "
          f"{result.free_way}, speed factor {result.speed_factor:.2f}, "
          f"{len(result.candidates)} candidates")
    print()
    print(f"{'what':46s} {'ms':>8s} {'/ 1 ms target':>14s}")
    rows = [
        ("lidar: pure cast, 360 beams, 10 m", pure_ms),
        ("lidar: Lidar2d update (poses + cast + noise)", system_ms),
        ("lidar: naive beam-by-beam cast (reference)", naive_ms),
        ("vfh: pure step (points + grid + choice)", vfh_ms),
        ("vfh: VfhPlanner update", planner_ms),
    ]
    for name, ms in rows:
        print(f"{name:46s} {ms:8.3f} {ms / 1.0:14.2f}")
    print()
    print(f"vectorized cast speed-up over beam by beam: {naive_ms / pure_ms:.0f}x")
    print(f"lidar + vfh per 10 Hz cycle: {system_ms + planner_ms:.3f} ms "
          f"({(system_ms + planner_ms) / 10.0:.1%} of a 10 ms camera frame)")
    ok = system_ms <= 1.0 and planner_ms <= 1.0
    print("targets met" if ok else "TARGET MISSED (<= 1 ms each)")


if __name__ == "__main__":
    main()
