"""The follow diagram: a scene's station, the robot's stack, the leader's script, loggers.

:func:`build` composes, for a scene that follows (:meth:`Scene.follows`)::

    station.robot.{color_image, scan, wheel_angles} -> follower stack
    follower stack.velocity_command -> station.robot.velocity_command

and for a scripted ``robot.drive`` the scripted stack (with odometry) in its place. A
leader robot is driven by its own scripted stack, or by a given driver (``leader_stack``:
the keyboard's in ``follower teleop``). The station (``diagrams/station.py``) and
the stacks (``diagrams/follower_stack.py``) are Diagrams of their own, so ``follower
diagram`` shows them as boxes that expand. Every channel of the recording is a logger on
an exported port, sampled every ``log_period_s``. :mod:`follower.runner` runs the result.
"""

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.systems.framework import DiagramBuilder

from diagrams.follower_stack import (
    Stack,
    build_follower_stack,
    build_scripted_stack,
    odometry_params,
)
from diagrams.station import Station, build_station
from follower.runner import MetricSettings, RunResult, Simulation, simulate
from follower.scene_spec import Scene

POSE_FIELDS = ("x_m", "y_m", "heading_rad")


@dataclass
class FollowDiagram(Simulation):
    """:class:`~follower.runner.Simulation` plus the station and stack it was built from."""

    station: Station | None = None
    stack: Stack | None = None

    @property
    def world(self):
        return self.station.world


def _log_follower(sim: Simulation, builder, stack, log_period_s: float) -> None:
    def log(port_name, name, fields, period_s=log_period_s):
        sim.log(builder, stack.GetOutputPort(port_name), name, fields, period_s)

    log("measurement", "detector.measurement", ("valid", "range_m", "bearing_rad", "stamp_s"))
    log("target_estimate", "tracker.estimate", ("x_m", "y_m", "vx_mps", "vy_mps"))
    log("track_status", "tracker.status", ("status",))
    log("update_source", "tracker.update_source", ("source",))
    log("target_distance_bearing", "tracker.distance_bearing", ("distance_m", "bearing_rad"))
    log("steering", "planner.steering", ("direction_rad", "free_way", "speed_factor"))
    log("follow_command", "controller.command", ("v_mps", "omega_radps"))
    log("safety_action", "safety.action", ("rule",))


def build(scene: Scene, *, asset_dir: Path, meshcat=None, log_period_s: float = 0.05,
          visual_period_s: float = 1.0 / 30.0, leader_stack: Stack | None = None,
          video_path: Path | None = None) -> FollowDiagram:
    """Builds the diagram of ``scene``.

    Args:
        scene: a loaded scene.
        asset_dir: folder for generated textures and meshes.
        meshcat: if given, a MeshcatVisualizer publishes to it (live view / HTML replay).
        log_period_s: sampling period of every logged channel [s].
        visual_period_s: Meshcat publish period [s].
        leader_stack: the leader robot's driver (default: its scripted stack from the scene),
            e.g. the keyboard's (``diagrams/teleop.py``). Its ``velocity_command`` drives
            ``<leader>.velocity_command`` and is recorded as ``<leader>.command``; each of
            its inputs is fed from the robot stack's output of the same name, else the
            station's, else left unconnected.
        video_path: if given (and the robot follows), a RobotEyeVideo writes what the
            detector saw there (``follower run --video``); ``close()`` it after the run.
    """
    if leader_stack is not None and scene.leader is None:
        raise ValueError(f"scene {scene.name}: a leader_stack needs a scene with a leader")
    builder = DiagramBuilder()
    station = build_station(scene, asset_dir=asset_dir)
    station_sys = builder.AddSystem(station.diagram)
    out = FollowDiagram(station=station)
    geometry = station.geometry

    if scene.follows():
        stack = build_follower_stack(scene, geometry, station.lidar)
        stack_sys = builder.AddSystem(stack.diagram)
        for name in ("color_image", "scan", "scan_time", "wheel_angles"):
            builder.Connect(station_sys.GetOutputPort(f"robot.{name}"),
                            stack_sys.GetInputPort(name))
        _log_follower(out, builder, stack_sys, log_period_s)
        out.log(builder, station_sys.GetOutputPort("robot.scan"), "lidar.scan",
                tuple(f"range_{k:03d}_m" for k in range(station.lidar.num_beams)),
                period_s=1.0 / station.lidar.rate_hz)
        p = stack.params
        out.metrics = MetricSettings(
            reference_distance_m=p.controller.reference_distance_m,
            tracker_period_s=p.tracker.period_s, tracker_offset_s=p.tracker.offset_s)
        out.meta["derived"] = {
            "detector": p.detector.detector, "frame_period_s": p.tracker.period_s,
            "detector_offset_s": p.detector.offset_s, "tracker_offset_s": p.tracker.offset_s,
            "planner_offset_s": p.planner_offset_s, "controller_offset_s": p.controller.offset_s,
            "lidar_seed": station.lidar.seed}
    else:
        stack = build_scripted_stack(scene.robot.drive, name="robot_script_stack",
                                     odometry=odometry_params(scene, geometry))
        stack_sys = builder.AddSystem(stack.diagram)
        builder.Connect(station_sys.GetOutputPort("robot.wheel_angles"),
                        stack_sys.GetInputPort("wheel_angles"))
    out.stack = stack
    builder.Connect(stack_sys.GetOutputPort("velocity_command"),
                    station_sys.GetInputPort("robot.velocity_command"))
    if scene.leader is not None:
        name = scene.leader.name
        scripted = leader_stack is None
        if scripted:
            leader_stack = build_scripted_stack(scene.leader.drive, name=f"{name}_script_stack")
        leader = builder.AddSystem(leader_stack.diagram)
        for k in range(leader.num_input_ports()):
            port = leader.get_input_port(k)
            source = next((s for s in (stack_sys, station_sys)
                           if s.HasOutputPort(port.get_name())), None)
            if source is not None:
                builder.Connect(source.GetOutputPort(port.get_name()), port)
        builder.Connect(leader.GetOutputPort("velocity_command"),
                        station_sys.GetInputPort(f"{name}.velocity_command"))
        if not scripted:  # a scripted leader's commands are the scene's; a driver's are not
            out.log(builder, leader.GetOutputPort("velocity_command"), f"{name}.command",
                    ("v_mps", "omega_radps"), log_period_s)

    for name in station.truth_bodies:
        out.log(builder, station_sys.GetOutputPort(f"{name}.pose_true"), f"{name}.pose_true",
                POSE_FIELDS, log_period_s)
    out.log(builder, stack_sys.GetOutputPort("pose_estimate"), "robot.pose_odometry",
            POSE_FIELDS, log_period_s)
    out.log(builder, station_sys.GetOutputPort("robot.wheel_angles"), "robot.wheel_angles",
            ("left_rad", "right_rad"), log_period_s)
    out.log(builder, station_sys.GetOutputPort("robot.applied_velocity"), "robot.command",
            ("v_mps", "omega_radps"), log_period_s)
    out.log(builder, station_sys.GetOutputPort("robot.clearance"), "robot.clearance",
            ("min_distance_m", "in_contact"), log_period_s)

    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams

        out.visualizer = MeshcatVisualizer.AddToBuilder(
            builder, station_sys.GetOutputPort("query_object"), meshcat,
            MeshcatVisualizerParams(publish_period=visual_period_s))
        if scene.follows():  # what the robot thinks, under /follower/ (live and in the replay)
            from follower.visualization.overlays import MeshcatOverlays, overlay_settings

            overlays = builder.AddNamedSystem("meshcat_overlays", MeshcatOverlays(
                meshcat, overlay_settings(scene, geometry, station.lidar, stack.params,
                                          visual_period_s)))
            for k in range(overlays.num_input_ports()):
                port = overlays.get_input_port(k)
                source = stack_sys if stack_sys.HasOutputPort(port.get_name()) else station_sys
                builder.Connect(source.GetOutputPort(port.get_name()), port)
    if video_path is not None and scene.follows():  # the robot's eye: what the detector saw
        from follower.visualization.robot_eye_video import RobotEyeVideo

        video = builder.AddNamedSystem("robot_eye_video", RobotEyeVideo(
            video_path, stack.params.detector, write_delay_s=1.5 * scene.time_step_s))
        for k in range(video.num_input_ports()):
            port = video.get_input_port(k)
            source = stack_sys if stack_sys.HasOutputPort(port.get_name()) else station_sys
            builder.Connect(source.GetOutputPort(port.get_name()), port)
    out.metrics.other_people = tuple(p.name for p in scene.passers_by)
    out.metrics.footprint_radius_m = geometry.footprint_radius_m
    r = scene.robot
    out.meta.update({
        "scene_name": scene.name, "seed": scene.seed, "log_period_s": log_period_s,
        "world_frame_in_scene": {"x_m": r.start_xy_m[0], "y_m": r.start_xy_m[1],
                                 "yaw_rad": math.radians(r.start_yaw_deg)},
        "robot": geometry.to_dict(),
        "lidar": {"num_beams": station.lidar.num_beams, "rate_hz": station.lidar.rate_hz,
                  "max_range_m": station.lidar.max_range_m},
    })
    out.diagram = builder.Build()
    out.diagram.set_name(f"follow_{scene.name}")
    return out


def frame_meshcat(meshcat, scene: Scene) -> None:
    """Hides the grid (it z-fights the floor) and looks at the scene from above-behind."""
    points = [scene.robot.start_xy_m] + [w for p in scene.people() for w in p.path.waypoints_m]
    points += [row[1:3] for p in scene.people() for row in p.path.samples_txy]  # timed paths
    points += [ob.xy_m for ob in scene.obstacles]
    if scene.leader is not None:
        points.append(scene.leader.start_xy_m)
    xy = np.asarray(points, dtype=float)
    centre = 0.5 * (xy.min(axis=0) + xy.max(axis=0))
    extent = max(4.0, float(np.max(xy.max(axis=0) - xy.min(axis=0))))
    yaw = math.radians(scene.robot.start_yaw_deg)
    behind = np.array([-math.cos(yaw), -math.sin(yaw)]) * 0.6 * extent
    meshcat.SetProperty("/Grid", "visible", False)
    meshcat.SetCameraPose(camera_in_world=[*(centre + behind), 0.8 * extent],
                          target_in_world=[*centre, 0.0])


def run_scene(scene: Scene, *, duration_s: float, asset_dir: Path, meshcat=None,
              **simulate_args) -> tuple[RunResult, FollowDiagram]:
    """:func:`build` then :func:`follower.runner.simulate` (for tests, notebooks, sweeps).

    ``simulate_args`` go to :func:`~follower.runner.simulate` (``record_html``,
    ``progress``, ``on_interrupt`` ...). Returns the result and the built diagram.
    """
    follow = build(scene, asset_dir=asset_dir, meshcat=meshcat)
    if meshcat is not None:
        simulate_args.setdefault("on_initialized", lambda: frame_meshcat(meshcat, scene))
    return simulate(follow, duration_s=duration_s, **simulate_args), follow


__all__ = ["build", "run_scene", "frame_meshcat", "FollowDiagram", "POSE_FIELDS"]
