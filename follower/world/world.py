"""The simulated world of a scene: a MultibodyPlant with the robot, people, leader, obstacles.

:func:`add_world` adds everything to a ``DiagramBuilder`` and returns a :class:`World` with
the handles the diagrams wire (model instances, body and frame names, trajectory sources).

* Ground: a friction-1 ``HalfSpace`` for contact plus a thin box so Meshcat draws a floor.
* Robot (``follower/models/follower_robot.sdf``): a floating chassis on two actuated wheels;
  each wheel's speed is tracked by the plant's built-in joint PD actuator (p = 0, d =
  ``robot.wheel_damping_Nms``) through the instance's ``desired_state`` input.
* People: torso + head on a prismatic-x -> prismatic-y -> revolute-yaw chain with massless
  intermediate bodies, PD actuated, fed by a ``TrajectorySource`` of the walk
  (:mod:`follower.world.walk_path`) whose output is exactly ``[q; qdot]``. Their proximity
  geometry (seen by the lidar, touched by the robot) is filtered against the obstacles, so
  they walk through tables and trees as in the thesis.
* Obstacles: primitives welded to the world. ``solid: false`` (foliage) gets illustration
  and perception roles only: the camera sees it, the lidar and contact do not.

Poses: the plant's world is the scene frame ``S``; the robot starts at ``X_SW`` (the world
frame ``W`` of :mod:`follower.conventions`).
"""

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.geometry import (
    Box,
    CollisionFilterDeclaration,
    Cylinder,
    GeometryInstance,
    GeometrySet,
    HalfSpace,
    MakePhongIllustrationProperties,
    PerceptionProperties,
    ProximityProperties,
    Rgba,
    Sphere,
)
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import (
    ModelInstanceIndex,
    PdControllerGains,
    PrismaticJoint,
    RevoluteJoint,
    SpatialInertia,
    UnitInertia,
)
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from follower.control.diff_drive import DiffDriveParams
from follower.control.diff_drive_system import DiffDriveCommand
from follower.scene_spec import MarkerPlacement, ObstacleSpec, PersonSpec, Scene
from follower.world.marker import add_marker_visual
from follower.world.robot_model import (
    CHASSIS,
    ROBOT_SDF,
    WHEEL_JOINTS,
    RobotGeometry,
    read_robot_geometry,
)
from follower.world.walk_path import path_knots


def xy_yaw_to_transform(x: float, y: float, yaw: float, z: float = 0.0) -> RigidTransform:
    """Planar pose [m, m, rad] -> RigidTransform (rotation about +z)."""
    return RigidTransform(RotationMatrix.MakeZRotation(yaw), [x, y, z])


@dataclass
class RobotHandles:
    """A robot model instance in the plant and what is needed to drive and read it."""

    name: str
    instance: ModelInstanceIndex
    X_S0: RigidTransform  # start pose in the scene frame
    wheel_position_indices: tuple[int, int] = (-1, -1)  # (left, right) in the instance's [q; v]
    command: DiffDriveCommand | None = None  # its drive: velocity_command -> desired_state


@dataclass
class PersonHandles:
    """A walker in the plant and its trajectory source."""

    spec: PersonSpec
    instance: ModelInstanceIndex
    trajectory: PiecewisePolynomial  # q(t) = [x, y, yaw] in S
    source: TrajectorySource


@dataclass
class World:
    """What :func:`add_world` built."""

    scene: Scene
    plant: object
    scene_graph: object
    robot: RobotHandles
    leader: RobotHandles | None
    geometry: RobotGeometry  # of the robot model (the leader is the same model)
    people: list[PersonHandles] = field(default_factory=list)
    obstacle_bodies: dict[str, object] = field(default_factory=dict)
    X_SW: RigidTransform = field(default_factory=RigidTransform)
    target_body: object | None = None  # the body wearing the target marker
    p_target_marker: np.ndarray | None = None  # the marker centre in that body [m]

    @property
    def target_person(self) -> PersonHandles | None:
        if self.scene.target is None:
            return None
        return self.people[0]


def _rgba(values) -> Rgba:
    return Rgba(*[float(v) for v in values])


def _shape(ob: ObstacleSpec):
    if ob.shape == "box":
        return Box(*ob.size_m)
    if ob.shape == "cylinder":
        return Cylinder(ob.size_m[0], ob.size_m[1])
    return Sphere(ob.size_m[0])


def _friction_props(mu: float) -> ProximityProperties:
    props = ProximityProperties()
    props.AddProperty("material", "coulomb_friction", CoulombFriction(mu, mu))
    return props


def _register_visual(plant, body, X_BG, shape, name: str, rgba) -> None:
    """Visual geometry seen by Meshcat (illustration) and the camera (perception)."""
    instance = GeometryInstance(X_BG, shape, name)
    illustration = MakePhongIllustrationProperties(np.asarray(rgba, dtype=float))
    instance.set_illustration_properties(illustration)
    perception = PerceptionProperties()
    perception.AddProperty("phong", "diffuse", _rgba(rgba))
    perception.AddProperty("label", "id", _label_for(plant, body))
    instance.set_perception_properties(perception)
    plant.RegisterVisualGeometry(body, instance)


def _label_for(plant, body):
    from pydrake.geometry import RenderLabel

    return RenderLabel(int(body.index()) + 1)


def add_ground(plant) -> None:
    """Friction-1 half-space for contact, and a thin grey box so Meshcat draws the floor."""
    world = plant.world_body()
    plant.RegisterCollisionGeometry(
        world, RigidTransform(), HalfSpace(), "ground_collision", _friction_props(1.0)
    )
    _register_visual(
        plant, world, RigidTransform([0, 0, -0.006]), Box(60.0, 60.0, 0.01), "ground",
        [0.72, 0.78, 0.66, 1.0],
    )


def add_robot(plant, name: str, X_S0: RigidTransform, *,
              wheel_damping_Nms: float) -> RobotHandles:
    """Adds the robot model as instance ``name`` with PD (velocity) wheel actuators."""
    parser = Parser(plant, name)
    (instance,) = parser.AddModels(str(ROBOT_SDF))
    plant.RenameModelInstance(instance, name)
    for joint_name in WHEEL_JOINTS:
        # The SDF's <effort> limit makes the parser add the actuator (named after the joint).
        actuator = plant.GetJointActuatorByName(joint_name, instance)
        actuator.set_controller_gains(PdControllerGains(p=0.0, d=wheel_damping_Nms))
    chassis = plant.GetBodyByName(CHASSIS, instance)
    plant.SetDefaultFloatingBaseBodyPose(chassis, X_S0)
    return RobotHandles(name=name, instance=instance, X_S0=X_S0)


def add_person(plant, person: PersonSpec, asset_dir: Path, *, is_target: bool) -> tuple:
    """Adds a walker: x/y/yaw joint chain, torso and head, optional marker. Returns handles."""
    instance = plant.AddModelInstance(person.name)
    massless = SpatialInertia.Zero()
    slider_x = plant.AddRigidBody(f"{person.name}_slider_x", instance, massless)
    slider_y = plant.AddRigidBody(f"{person.name}_slider_y", instance, massless)
    mass = 70.0  # [kg]
    r, h = person.radius_m, person.height_m
    inertia = SpatialInertia.MakeFromCentralInertia(
        mass, [0, 0, 0.5 * h],
        UnitInertia.SolidCylinder(r, h, [0, 0, 1]) * mass)
    torso = plant.AddRigidBody(f"{person.name}_body", instance, inertia)
    joints = [
        plant.AddJoint(PrismaticJoint(f"{person.name}_x", plant.world_frame(),
                                      slider_x.body_frame(), [1, 0, 0])),
        plant.AddJoint(PrismaticJoint(f"{person.name}_y", slider_x.body_frame(),
                                      slider_y.body_frame(), [0, 1, 0])),
        plant.AddJoint(RevoluteJoint(f"{person.name}_yaw", slider_y.body_frame(),
                                     torso.body_frame(), [0, 0, 1])),
    ]
    # Gains: translation ~12 rad/s, damping ratio ~0.6 on 70 kg; yaw scaled to its inertia.
    gains = [PdControllerGains(p=1e4, d=1e3), PdControllerGains(p=1e4, d=1e3),
             PdControllerGains(p=400.0, d=60.0)]
    for joint, gain in zip(joints, gains, strict=True):
        actuator = plant.AddJointActuator(f"{joint.name()}_motor", joint)
        actuator.set_controller_gains(gain)

    head_r = 0.11
    torso_len = h - 2 * head_r - 0.02
    shirt = person.shirt_rgba
    _register_visual(plant, torso, RigidTransform([0, 0, torso_len / 2]),
                     Cylinder(r, torso_len), f"{person.name}_torso", shirt)
    _register_visual(plant, torso, RigidTransform([0, 0, h - head_r]), Sphere(head_r),
                     f"{person.name}_head", [0.93, 0.78, 0.62, 1.0])
    # A nose so the walking direction is visible in Meshcat.
    _register_visual(plant, torso, RigidTransform([head_r, 0, h - head_r]), Sphere(0.03),
                     f"{person.name}_nose", [0.8, 0.5, 0.4, 1.0])
    plant.RegisterCollisionGeometry(torso, RigidTransform([0, 0, torso_len / 2]),
                                    Cylinder(r, torso_len), f"{person.name}_collision",
                                    _friction_props(0.5))
    if person.marker is not None:
        add_marker_on_person(plant, torso, person, person.marker, asset_dir)
    # Timed samples lead by one plant step: the PD-tracked body lags its desired state by
    # one step, so it is at each sample at the sample's time (waypoint walks keep theirs).
    t, q = path_knots(person.path, lead_s=plant.time_step())
    trajectory = PiecewisePolynomial.FirstOrderHold(t, q)
    joints[0].set_default_translation(q[0, 0])
    joints[1].set_default_translation(q[1, 0])
    joints[2].set_default_angle(q[2, 0])
    return instance, torso, trajectory


def marker_pose_on_body(placement: str, x_surface_m: float, height_m: float) -> RigidTransform:
    """X_PM of a marker on a body P whose +x is the walking direction.

    ``back``: the face looks backwards (z_M = -x_P) at ``x = -x_surface_m``; ``chest``: forwards
    (z_M = +x_P) at ``x = +x_surface_m``. In both the image top is up (y_M = +z_P).
    """
    if placement == "back":
        R = RotationMatrix(np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]))
        return RigidTransform(R, [-x_surface_m, 0.0, height_m])
    R = RotationMatrix(np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]))
    return RigidTransform(R, [x_surface_m, 0.0, height_m])


MARKER_STANDOFF_M = 0.005  # the marker quad floats this far off the torso surface [m]


def turned_in_place(X_PM: RigidTransform, yaw_deg: float) -> RigidTransform:
    """X_PM turned by ``yaw_deg`` about the vertical through the marker's centre."""
    if yaw_deg == 0.0:
        return X_PM
    return RigidTransform(RotationMatrix.MakeZRotation(math.radians(yaw_deg)) @ X_PM.rotation(),
                          X_PM.translation())


def add_marker_on_person(plant, body, person: PersonSpec, placement: MarkerPlacement,
                         asset_dir: Path):
    X_PM = turned_in_place(marker_pose_on_body(
        placement.placement, person.radius_m + MARKER_STANDOFF_M, placement.height_m),
        placement.yaw_deg)
    return add_marker_visual(plant, body, X_PM, placement.marker, asset_dir,
                             f"{person.name}_marker")


def add_obstacle(plant, ob: ObstacleSpec) -> object:
    """Welds a primitive to the world; foliage (``solid: false``) gets no proximity role."""
    X_SO = RigidTransform(RollPitchYaw(0, 0, math.radians(ob.yaw_deg)),
                          [ob.xy_m[0], ob.xy_m[1], ob.centre_z_m()])
    instance = plant.AddModelInstance(f"obstacle_{ob.name}")
    body = plant.AddRigidBody(ob.name, instance, SpatialInertia.SolidSphereWithMass(1.0, 0.1))
    plant.WeldFrames(plant.world_frame(), body.body_frame(), X_SO)
    shape = _shape(ob)
    _register_visual(plant, body, RigidTransform(), shape, f"{ob.name}_visual", ob.rgba)
    if ob.solid:
        plant.RegisterCollisionGeometry(body, RigidTransform(), shape, f"{ob.name}_collision",
                                        _friction_props(0.5))
    return body


def add_world(builder, scene: Scene, asset_dir: Path):
    """Adds plant + scene graph + trajectory sources for ``scene`` to ``builder``.

    Args:
        builder: a ``DiagramBuilder``.
        scene: the loaded scene.
        asset_dir: folder for generated assets (marker textures and meshes).

    Returns:
        :class:`World`: the plant is finalized, people's sources are connected, and each
        robot's ``desired_state`` is driven by its own
        :class:`~follower.control.diff_drive_system.DiffDriveCommand`
        (``RobotHandles.command``), whose ``velocity_command`` input the caller connects; left
        unconnected, that robot stands still. (Drake 1.51 aborts the process, a DRAKE_DEMAND
        in its SAP solver, when some PD-controlled actuators have a desired state and others
        do not: every robot's is always connected here.)
    """
    asset_dir = Path(asset_dir)
    asset_dir.mkdir(parents=True, exist_ok=True)
    config = MultibodyPlantConfig(time_step=scene.time_step_s,
                                  discrete_contact_approximation="lagged")
    plant, scene_graph = AddMultibodyPlant(config, builder)
    plant.set_name("plant")
    add_ground(plant)

    r = scene.robot
    X_SW = xy_yaw_to_transform(r.start_xy_m[0], r.start_xy_m[1], math.radians(r.start_yaw_deg))
    robot = add_robot(plant, "robot", X_SW, wheel_damping_Nms=r.wheel_damping_Nms)
    leader = None
    target_body, p_target_marker = None, None
    if scene.leader is not None:
        ld = scene.leader
        X_S0 = xy_yaw_to_transform(ld.start_xy_m[0], ld.start_xy_m[1],
                                   math.radians(ld.start_yaw_deg))
        leader = add_robot(plant, ld.name, X_S0, wheel_damping_Nms=r.wheel_damping_Nms)
        chassis = plant.GetBodyByName(CHASSIS, leader.instance)
        # Marker board on the back of the mast, facing backwards (towards the follower).
        X_BM = marker_pose_on_body("back", 0.0, ld.marker.height_m)
        X_BM = turned_in_place(RigidTransform(X_BM.rotation(),
                                              [0.10 - 0.025, 0.0, ld.marker.height_m]),
                               ld.marker.yaw_deg)
        add_marker_visual(plant, chassis, X_BM, ld.marker.marker, asset_dir,
                          f"{ld.name}_marker")
        target_body, p_target_marker = chassis, X_BM.translation()

    obstacle_bodies = {ob.name: add_obstacle(plant, ob) for ob in scene.obstacles}
    people_parts = [
        (p, *add_person(plant, p, asset_dir, is_target=(i == 0 and scene.target is not None)))
        for i, p in enumerate(scene.people())
    ]
    plant.Finalize()

    # People walk through obstacles: filter person <-> obstacle contact.
    obstacle_ids = [gid for body in obstacle_bodies.values()
                    for gid in plant.GetCollisionGeometriesForBody(body)]
    person_ids = [gid for _, _, torso, _ in people_parts
                  for gid in plant.GetCollisionGeometriesForBody(torso)]
    manager = scene_graph.collision_filter_manager()
    if person_ids and obstacle_ids:
        manager.Apply(CollisionFilterDeclaration().ExcludeBetween(GeometrySet(person_ids),
                                                                  GeometrySet(obstacle_ids)))
    if len(person_ids) > 1:  # and through each other (the thesis's target walked through)
        manager.Apply(CollisionFilterDeclaration().ExcludeWithin(GeometrySet(person_ids)))

    people = []
    for spec, instance, _torso, trajectory in people_parts:
        source = builder.AddSystem(TrajectorySource(trajectory, output_derivative_order=1))
        source.set_name(f"{spec.name}_walk")
        builder.Connect(source.get_output_port(), plant.get_desired_state_input_port(instance))
        people.append(PersonHandles(spec=spec, instance=instance, trajectory=trajectory,
                                    source=source))

    geometry = read_robot_geometry(plant, scene_graph, robot.instance)
    drive_params = diff_drive_params(scene, geometry)
    for handles in [robot] + ([leader] if leader else []):
        handles.wheel_position_indices = tuple(
            instance_position_index(plant, handles.instance, j) for j in WHEEL_JOINTS)
        handles.command = builder.AddNamedSystem(f"{handles.name}_drive",
                                                 DiffDriveCommand(drive_params))
        builder.Connect(handles.command.GetOutputPort("desired_state"),
                        plant.get_desired_state_input_port(handles.instance))
    if leader is None and scene.target is not None and scene.target.marker is not None:
        target = scene.target
        target_body = people_parts[0][2]
        p_target_marker = marker_pose_on_body(
            target.marker.placement, target.radius_m + MARKER_STANDOFF_M,
            target.marker.height_m).translation()
    return World(scene=scene, plant=plant, scene_graph=scene_graph, robot=robot, leader=leader,
                 geometry=geometry, people=people, obstacle_bodies=obstacle_bodies, X_SW=X_SW,
                 target_body=target_body, p_target_marker=p_target_marker)


def diff_drive_params(scene: Scene, geometry: RobotGeometry) -> DiffDriveParams:
    """The drive of every robot: the scene's limits, the model's geometry times the scene's
    calibration (``follow.drive``), updated every plant step."""
    r, calibration = scene.robot, scene.follow.drive
    return DiffDriveParams(
        wheel_radius_m=geometry.wheel_radius_m * calibration.wheel_radius_scale,
        half_track_m=geometry.half_track_m * calibration.half_track_scale,
        max_speed_mps=r.max_speed_mps, max_omega_radps=r.max_omega_radps,
        max_accel_mps2=r.max_accel_mps2, max_decel_mps2=r.max_decel_mps2,
        max_angular_accel_radps2=r.max_angular_accel_radps2,
        max_lateral_accel_mps2=r.max_lateral_accel_mps2, period_s=scene.time_step_s)


def instance_position_index(plant, instance, joint_name: str) -> int:
    """Index of a 1-dof joint's position within its model instance's position vector."""
    q = np.arange(plant.num_positions(), dtype=float)
    q_instance = plant.GetPositionsFromArray(instance, q)
    start = plant.GetJointByName(joint_name, instance).position_start()
    return int(np.flatnonzero(q_instance == start)[0])
