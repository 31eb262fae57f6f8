"""The station: the world of a scene with the robot's sensors and actuation, as one Diagram.

Like Drake's ``MakeHardwareStation``, :func:`build_station` returns a named Diagram whose
ports are exported by name, ``<instance>.<signal>``; a stack (the follower's, a scripted
drive, teleop) plugs into them and never reaches inside::

                      +--------------------------------------------------+
    robot.velocity_command -> robot_drive -> plant (robot, people,        |-> robot.color_image
    <leader>.velocity_command -> <leader>_drive  leader, obstacles)       |-> robot.scan
                      |   + scene graph, walkers' trajectory sources      |-> robot.wheel_angles
                      |   camera (RgbdSensor), lidar (Lidar2d),           |-> robot.applied_velocity
                      |   wheel encoders, ground truth, clearance         |-> <body>.pose_true ...
                      +--------------------------------------------------+-> robot.clearance
                                                                          -> query_object

Ports (layouts of :mod:`follower.conventions`):

* ``robot.velocity_command`` (input): ``[v_mps, omega_radps]`` for the robot's drive; left
  unconnected, the robot stands still. ``<leader>.velocity_command`` likewise for a leader
  robot (named after it, e.g. ``leader.velocity_command``).
* ``robot.color_image``: the mast camera's ``ImageRgba8U`` (rendered when evaluated), with
  ``faults.image_noise_sigma`` of seeded Gaussian noise when that is set.
* ``robot.scan``: the lidar's ranges [m], one per beam (``follow.lidar``).
* ``robot.scan_time``: ``[t_s]``, when that scan was taken (the lidar's stamp).
* ``robot.wheel_angles``: ``[left_rad, right_rad]``, the wheel encoders.

Sensor faults (``faults:``, :mod:`follower.sensors.faults`) sit between a sensor and its
port, each system only when its faults are set (none set: the diagram has none of them):
``camera_faults`` (blackouts, dropped frames: black frames) after the camera and its noise,
``lidar_faults`` (beam dropout, extra range noise) after the lidar, ``encoder_faults``
(noise, slip) after the encoders.
* ``robot.applied_velocity``: ``[v_mps, omega_radps]`` after the drive's limits.
* ``<body>.pose_true``: ground truth ``[x_m, y_m, heading_rad]`` in W, for evaluation only,
  for ``robot``, the leader, ``person.<name>`` and ``target.marker`` (the target marker's
  centre, with the wearer's heading).
* ``robot.clearance``: ``[min_distance_m, in_contact]`` to everything solid but the ground.
* ``query_object``: the scene graph's, for visualizers.
"""

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, MatrixGain

from follower.evaluation.clearance import ClearanceMonitor
from follower.evaluation.ground_truth import PlanarPoseOfBodies
from follower.scene_spec import Scene
from follower.sensors.camera import add_rgbd_camera
from follower.sensors.faults_system import CameraFrameFaults, EncoderFaults, LidarFaults
from follower.sensors.image_noise_system import ImageNoise
from follower.sensors.lidar import LidarParams
from follower.sensors.lidar_system import Lidar2d
from follower.world.robot_model import CAMERA_FRAME, CHASSIS, LIDAR_FRAME, RobotGeometry
from follower.world.world import RobotHandles, World, add_world


@dataclass
class Station:
    """What :func:`build_station` returns.

    Attributes:
        diagram: the station Diagram (named ``station``).
        world: handles into the plant (for tests and visualizers; stacks use the ports).
        geometry: the robot's measured geometry (:mod:`follower.world.robot_model`).
        lidar: the lidar's parameters as built (the seed is the scene's).
        truth_bodies: names ``<body>`` with a ``<body>.pose_true`` output, in order.
    """

    diagram: object
    world: World
    geometry: RobotGeometry
    lidar: LidarParams
    truth_bodies: tuple[str, ...]


def _wheel_encoders(builder, world: World, handles: RobotHandles):
    """MatrixGain picking [q_L, q_R] out of the instance's [q; v] state."""
    plant = world.plant
    n = plant.num_positions(handles.instance) + plant.num_velocities(handles.instance)
    D = np.zeros((2, n))
    for row, index in enumerate(handles.wheel_position_indices):
        D[row, index] = 1.0
    encoders = builder.AddNamedSystem(f"{handles.name}_encoders", MatrixGain(D))
    builder.Connect(plant.get_state_output_port(handles.instance), encoders.get_input_port())
    return encoders


def _add_ground_truth(builder, world: World) -> tuple[str, ...]:
    """PlanarPoseOfBodies of the robots, people and target marker, split one port each."""
    plant = world.plant
    tracked = [("robot", plant.GetBodyByName(CHASSIS, world.robot.instance))]
    if world.leader is not None:
        tracked.append(("leader", plant.GetBodyByName(CHASSIS, world.leader.instance)))
    tracked += [(f"person.{p.spec.name}", plant.GetBodyByName(f"{p.spec.name}_body", p.instance))
                for p in world.people]
    points = [None] * len(tracked)
    if world.target_body is not None:
        tracked.append(("target.marker", world.target_body))
        points.append(world.p_target_marker)
    truth = builder.AddNamedSystem("ground_truth", PlanarPoseOfBodies(
        [b for _, b in tracked], world.X_SW, points))
    builder.Connect(plant.get_body_poses_output_port(), truth.GetInputPort("body_poses"))
    split = builder.AddNamedSystem("ground_truth_split", Demultiplexer([3] * len(tracked)))
    builder.Connect(truth.GetOutputPort("poses"), split.get_input_port())
    for k, (name, _) in enumerate(tracked):
        builder.ExportOutput(split.get_output_port(k), f"{name}.pose_true")
    return tuple(name for name, _ in tracked)


def _add_clearance(builder, world: World):
    """ClearanceMonitor from the robot to obstacles, people and the leader."""
    plant = world.plant

    def geometries(bodies):
        return [g for body in bodies for g in plant.GetCollisionGeometriesForBody(body)]

    def instance_bodies(instance):
        return [plant.get_body(i) for i in plant.GetBodyIndices(instance)]

    others = list(world.obstacle_bodies.values())
    others += [plant.GetBodyByName(f"{p.spec.name}_body", p.instance) for p in world.people]
    if world.leader is not None:
        others += instance_bodies(world.leader.instance)
    clearance = builder.AddNamedSystem("clearance", ClearanceMonitor(
        geometries(instance_bodies(world.robot.instance)), geometries(others)))
    builder.Connect(world.scene_graph.get_query_output_port(),
                    clearance.GetInputPort("query_object"))
    return clearance


def build_station(scene: Scene, *, asset_dir: Path) -> Station:
    """Builds the station Diagram of ``scene``.

    Args:
        scene: a loaded scene.
        asset_dir: folder for generated textures and meshes.
    """
    builder = DiagramBuilder()
    world = add_world(builder, scene, asset_dir)
    plant, scene_graph = world.plant, world.scene_graph
    instance = world.robot.instance
    chassis = plant.GetBodyByName(CHASSIS, instance)

    for handles in [world.robot] + ([world.leader] if world.leader else []):
        builder.ExportInput(handles.command.GetInputPort("velocity_command"),
                            f"{handles.name}.velocity_command")
    builder.ExportOutput(world.robot.command.GetOutputPort("applied_velocity"),
                         "robot.applied_velocity")
    encoders = _wheel_encoders(builder, world, world.robot)
    wheel_angles = encoders.get_output_port()
    faults = scene.faults
    if faults.encoders():
        encoder_faults = builder.AddNamedSystem("encoder_faults", EncoderFaults(
            noise_rad=faults.encoder_noise_rad, slip_fraction=faults.wheel_slip_fraction,
            seed=scene.seed))
        builder.Connect(wheel_angles, encoder_faults.GetInputPort("wheel_angles"))
        wheel_angles = encoder_faults.GetOutputPort("wheel_angles")
    builder.ExportOutput(wheel_angles, "robot.wheel_angles")

    X_BC = plant.GetFrameByName(CAMERA_FRAME, instance).GetFixedPoseInBodyFrame()
    camera = add_rgbd_camera(builder, scene_graph, plant.GetBodyFrameIdOrThrow(chassis.index()),
                             X_BC, scene.follow.camera, name="camera")
    color_image = camera.color_image_output_port()
    if scene.faults.image_noise_sigma > 0.0:
        noise = builder.AddNamedSystem("camera_noise", ImageNoise(
            width_px=scene.follow.camera.width_px, height_px=scene.follow.camera.height_px,
            sigma=scene.faults.image_noise_sigma, seed=scene.seed))
        builder.Connect(color_image, noise.GetInputPort("color_image"))
        color_image = noise.GetOutputPort("color_image")
    if faults.camera():
        frames = builder.AddNamedSystem("camera_faults", CameraFrameFaults(
            width_px=scene.follow.camera.width_px, height_px=scene.follow.camera.height_px,
            blackouts_s=faults.camera_blackouts_s,
            drop_probability=faults.frame_drop_probability, seed=scene.seed))
        builder.Connect(color_image, frames.GetInputPort("color_image"))
        color_image = frames.GetOutputPort("color_image")
    builder.ExportOutput(color_image, "robot.color_image")

    lidar_params = dataclasses.replace(scene.follow.lidar, seed=int(scene.seed))
    X_BL = plant.GetFrameByName(LIDAR_FRAME, instance).GetFixedPoseInBodyFrame()
    lidar = builder.AddNamedSystem("lidar", Lidar2d(plant, scene_graph, chassis, X_BL,
                                                    lidar_params))
    builder.Connect(scene_graph.get_query_output_port(), lidar.GetInputPort("query_object"))
    scan = lidar.GetOutputPort("scan")
    if faults.lidar():
        lidar_faults = builder.AddNamedSystem("lidar_faults", LidarFaults(
            num_beams=lidar_params.num_beams, max_range_m=lidar_params.max_range_m,
            rate_hz=lidar_params.rate_hz,
            dropout_probability=faults.lidar_beam_dropout_probability,
            extra_sigma_m=faults.lidar_extra_noise_sigma_m, seed=scene.seed))
        builder.Connect(scan, lidar_faults.GetInputPort("scan"))
        scan = lidar_faults.GetOutputPort("scan")
    builder.ExportOutput(scan, "robot.scan")
    builder.ExportOutput(lidar.GetOutputPort("scan_time"), "robot.scan_time")

    truth_bodies = _add_ground_truth(builder, world)
    clearance = _add_clearance(builder, world)
    builder.ExportOutput(clearance.GetOutputPort("clearance"), "robot.clearance")
    builder.ExportOutput(scene_graph.get_query_output_port(), "query_object")

    diagram = builder.Build()
    diagram.set_name("station")
    return Station(diagram=diagram, world=world, geometry=world.geometry, lidar=lidar_params,
                   truth_bodies=truth_bodies)
