"""The follow diagram: the world of a scene, the robot's stages, the loggers.

``build(scene, ...)`` wires, when the robot follows (:meth:`Scene.follows`)::

    RgbdSensor -> MarkerDetector -> TargetTracker ---------------------+
    plant.robot_state -> wheel angle selector -> Odometry -> pose_estimate (to all three)
    scene_graph.query_object -> Lidar2d -> VfhPlanner <- target_estimate
    TargetTracker + VfhPlanner -> FollowController -> DiffDriveCommand -> plant.robot_desired_state

and otherwise (a scripted ``robot.drive``)::

    TrajectorySource (scripted v, omega) -> DiffDriveCommand -> plant.robot_desired_state

and in both: ground truth in W (PlanarPoseOfBodies), ClearanceMonitor, the loggers, and
optionally a MeshcatVisualizer. ``run(args)`` is ``follower run SCENE``: simulate, record,
export the HTML replay.
"""

import dataclasses
import json
import logging
import math
import platform
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    Demultiplexer,
    LogVectorOutput,
    MatrixGain,
    Multiplexer,
    TrajectorySource,
)
from pydrake.trajectories import PiecewisePolynomial

from follower.control.diff_drive import DiffDriveParams
from follower.control.diff_drive_system import DiffDriveCommand
from follower.control.follow_controller_system import FollowController
from follower.control.scripted_drive import drive_knots
from follower.errors import UserError
from follower.estimation.odometry import OdometryParams
from follower.estimation.odometry_system import Odometry
from follower.estimation.tracker_system import TargetTracker
from follower.evaluation.clearance import ClearanceMonitor
from follower.evaluation.ground_truth import PlanarPoseOfBodies
from follower.evaluation.metrics import compute_metrics
from follower.perception.marker_detector_system import MarkerDetector
from follower.planning.vfh_system import VfhPlanner
from follower.recording import Recording, write_text_atomic
from follower.scene import Scene, load_scene, scene_to_yaml
from follower.sensors.camera import add_rgbd_camera
from follower.sensors.lidar_system import Lidar2d
from follower.world.world import ROBOT, RobotHandles, World, add_world


class _QuietDeformableWarning(logging.Filter):
    """Drops Drake's warning that half-spaces do not take part in deformable contact."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "deformable contact" not in record.getMessage()


logging.getLogger("drake").addFilter(_QuietDeformableWarning())

POSE_FIELDS = ("x_m", "y_m", "heading_rad")


@dataclass
class FollowDiagram:
    """What :func:`build` returns: the diagram and the handles a runner needs."""

    diagram: object
    world: World
    loggers: dict[str, tuple[object, tuple[str, ...]]] = field(default_factory=dict)
    visualizer: object | None = None


def diff_drive_params(scene: Scene) -> DiffDriveParams:
    r = scene.robot
    return DiffDriveParams(
        wheel_radius_m=ROBOT.wheel_radius_m, half_track_m=ROBOT.half_track_m,
        max_speed_mps=r.max_speed_mps, max_omega_radps=r.max_omega_radps,
        max_accel_mps2=r.max_accel_mps2, max_angular_accel_radps2=r.max_angular_accel_radps2,
        max_lateral_accel_mps2=r.max_lateral_accel_mps2, period_s=scene.time_step_s)


def _add_drive(builder, world: World, handles: RobotHandles, params: DiffDriveParams):
    """Scripted (v, omega) -> DiffDriveCommand -> the instance's desired_state."""
    t, u = drive_knots(handles.drive)
    script = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(t, u)))
    script.set_name(f"{handles.name}_script")
    command = builder.AddSystem(DiffDriveCommand(params))
    command.set_name(f"{handles.name}_drive")
    builder.Connect(script.get_output_port(), command.GetInputPort("velocity_command"))
    builder.Connect(command.GetOutputPort("desired_state"),
                    world.plant.get_desired_state_input_port(handles.instance))
    return command


def _wheel_angle_selector(builder, world: World, handles: RobotHandles):
    """MatrixGain picking [q_L, q_R] out of the instance's [q; v] state."""
    plant = world.plant
    n = plant.num_positions(handles.instance) + plant.num_velocities(handles.instance)
    D = np.zeros((2, n))
    for row, index in enumerate(handles.wheel_position_indices):
        D[row, index] = 1.0
    selector = builder.AddSystem(MatrixGain(D))
    selector.set_name(f"{handles.name}_encoders")
    builder.Connect(plant.get_state_output_port(handles.instance), selector.get_input_port())
    return selector


def _add_follow_stages(builder, world: World, odometry, drive_params: DiffDriveParams, log):
    """camera -> detector -> tracker; lidar -> VFH+; both -> FollowController -> drive."""
    scene, plant, scene_graph = world.scene, world.plant, world.scene_graph
    settings = scene.follow
    instance = world.robot.instance
    chassis = plant.GetBodyByName("chassis", instance)

    camera_frame = plant.GetFrameByName("camera_optical", instance)
    X_BC = camera_frame.GetFixedPoseInBodyFrame()
    camera = add_rgbd_camera(builder, scene_graph, plant.GetBodyFrameIdOrThrow(chassis.index()),
                             X_BC, settings.camera, name="camera")
    marker = scene.target_marker().marker
    detector_params = dataclasses.replace(
        settings.detector, marker=marker, camera=settings.camera,
        # A picture (template) marker can only be found by correlation.
        detector="correlation" if marker.template_image else settings.detector.detector)
    detector = builder.AddNamedSystem("marker_detector", MarkerDetector(detector_params))
    builder.Connect(camera.color_image_output_port(), detector.GetInputPort("color_image"))

    # One frame per period flows detector -> tracker -> planner -> controller, each a plant
    # step after the one before (simultaneous updates would read the previous period's values).
    step = scene.time_step_s
    frame_period = 1.0 / detector_params.rate_hz
    tracker_params = dataclasses.replace(
        settings.tracker, period_s=frame_period, offset_s=detector_params.offset_s + step,
        camera_offset_m=[float(X_BC.translation()[0]), float(X_BC.translation()[1])],
        reference_distance_m=settings.controller.reference_distance_m)
    tracker = builder.AddNamedSystem("target_tracker", TargetTracker(tracker_params))
    builder.Connect(detector.GetOutputPort("measurement"), tracker.GetInputPort("measurement"))
    builder.Connect(odometry.GetOutputPort("pose_estimate"),
                    tracker.GetInputPort("pose_estimate"))

    lidar_params = dataclasses.replace(settings.lidar, seed=int(scene.seed))
    X_BL = plant.GetFrameByName("lidar_mount", instance).GetFixedPoseInBodyFrame()
    lidar = builder.AddNamedSystem("lidar", Lidar2d(plant, scene_graph, chassis, X_BL,
                                                    lidar_params))
    builder.Connect(scene_graph.get_query_output_port(), lidar.GetInputPort("query_object"))
    # The planner runs after the scan (offset 0) and after the tracker, so it steers round
    # the fresh scan towards the fresh estimate; the controller runs after both.
    lidar_period = 1.0 / lidar_params.rate_hz
    planner_offset = tracker_params.offset_s + step
    if planner_offset >= lidar_period:  # a fast lidar: right after each scan instead
        planner_offset = min(step, 0.5 * lidar_period)
    planner = builder.AddNamedSystem("vfh_planner", VfhPlanner(
        settings.vfh, lidar_params, X_BL, offset_sec=planner_offset))
    builder.Connect(lidar.GetOutputPort("scan"), planner.GetInputPort("scan"))
    builder.Connect(tracker.GetOutputPort("target_estimate"),
                    planner.GetInputPort("target_estimate"))
    builder.Connect(odometry.GetOutputPort("pose_estimate"),
                    planner.GetInputPort("pose_estimate"))

    controller_params = dataclasses.replace(
        settings.controller, period_s=frame_period, offset_s=tracker_params.offset_s + 2 * step)
    controller = builder.AddNamedSystem("follow_controller", FollowController(controller_params))
    for name in ("target_range_bearing", "track_status"):
        builder.Connect(tracker.GetOutputPort(name), controller.GetInputPort(name))
    for name in ("steering_direction", "free_way", "speed_factor"):
        builder.Connect(planner.GetOutputPort(name), controller.GetInputPort(name))
    builder.Connect(tracker.GetOutputPort("target_estimate"),
                    controller.GetInputPort("target_estimate"))
    builder.Connect(odometry.GetOutputPort("pose_estimate"),
                    controller.GetInputPort("pose_estimate"))
    command = builder.AddNamedSystem("robot_drive", DiffDriveCommand(drive_params))
    builder.Connect(controller.GetOutputPort("velocity_command"),
                    command.GetInputPort("velocity_command"))
    builder.Connect(command.GetOutputPort("desired_state"),
                    plant.get_desired_state_input_port(instance))

    log(detector.GetOutputPort("measurement"), "detector.measurement",
        ("valid", "range_m", "bearing_rad", "stamp_s"))
    log(tracker.GetOutputPort("target_estimate"), "tracker.estimate",
        ("x_m", "y_m", "vx_mps", "vy_mps"))
    log(tracker.GetOutputPort("track_status"), "tracker.status", ("status",))
    log(tracker.GetOutputPort("target_range_bearing"), "tracker.range_bearing",
        ("distance_m", "bearing_rad"))
    steering = builder.AddNamedSystem("planner_mux", Multiplexer([1, 1, 1]))
    for k, name in enumerate(("steering_direction", "free_way", "speed_factor")):
        builder.Connect(planner.GetOutputPort(name), steering.get_input_port(k))
    log(steering.get_output_port(), "planner.steering",
        ("direction_rad", "free_way", "speed_factor"))
    log(controller.GetOutputPort("velocity_command"), "controller.command",
        ("v_mps", "omega_radps"))
    log(lidar.GetOutputPort("scan"), "lidar.scan",
        tuple(f"range_{k:03d}_m" for k in range(lidar_params.num_beams)),
        period_s=1.0 / lidar_params.rate_hz)
    return command


def build(scene: Scene, *, asset_dir: Path, meshcat: Meshcat | None = None,
          log_period_s: float = 0.05, visual_period_s: float = 1.0 / 30.0) -> FollowDiagram:
    """Builds the diagram of ``scene``.

    Args:
        scene: a loaded scene.
        asset_dir: folder for generated textures and meshes.
        meshcat: if given, a MeshcatVisualizer publishes to it (live view / HTML replay).
        log_period_s: sampling period of every logged channel [s].
        visual_period_s: Meshcat publish period [s].
    """
    builder = DiagramBuilder()
    world = add_world(builder, scene, asset_dir)
    plant = world.plant
    out = FollowDiagram(diagram=None, world=world)

    def log(port, name, fields, period_s=log_period_s):
        logger = LogVectorOutput(port, builder, period_s)
        logger.set_name(f"log_{name}")
        out.loggers[name] = (logger, tuple(fields))

    params = diff_drive_params(scene)
    encoders = _wheel_angle_selector(builder, world, world.robot)
    odometry = builder.AddSystem(Odometry(OdometryParams(
        wheel_radius_m=ROBOT.wheel_radius_m, half_track_m=ROBOT.half_track_m,
        period_s=scene.time_step_s)))
    odometry.set_name("odometry")
    builder.Connect(encoders.get_output_port(), odometry.GetInputPort("wheel_angles"))
    if scene.follows():
        command = _add_follow_stages(builder, world, odometry, params, log)
    else:
        command = _add_drive(builder, world, world.robot, params)
    if world.leader is not None:
        _add_drive(builder, world, world.leader, params)

    # Ground truth, in W.
    tracked = [("robot", plant.GetBodyByName("chassis", world.robot.instance))]
    if world.leader is not None:
        tracked.append(("leader", plant.GetBodyByName("chassis", world.leader.instance)))
    tracked += [(f"person.{p.spec.name}", plant.GetBodyByName(f"{p.spec.name}_body", p.instance))
                for p in world.people]
    points = [None] * len(tracked)
    if world.target_body is not None:
        tracked.append(("target.marker", world.target_body))
        points.append(world.p_target_marker)
    truth = builder.AddSystem(PlanarPoseOfBodies([b for _, b in tracked], world.X_SW, points))
    truth.set_name("ground_truth")
    builder.Connect(plant.get_body_poses_output_port(), truth.GetInputPort("body_poses"))
    split = builder.AddSystem(Demultiplexer([3] * len(tracked)))
    split.set_name("ground_truth_split")
    builder.Connect(truth.GetOutputPort("poses"), split.get_input_port())
    for k, (name, _) in enumerate(tracked):
        log(split.get_output_port(k), f"{name}.pose_true", POSE_FIELDS)

    log(odometry.GetOutputPort("pose_estimate"), "robot.pose_odometry", POSE_FIELDS)
    log(encoders.get_output_port(), "robot.wheel_angles", ("left_rad", "right_rad"))
    log(command.GetOutputPort("applied_velocity"), "robot.command", ("v_mps", "omega_radps"))

    # Clearance to everything solid but the ground.
    robot_ids = [gid for index in plant.GetBodyIndices(world.robot.instance)
                 for gid in plant.GetCollisionGeometriesForBody(plant.get_body(index))]
    other_ids = [gid for body in world.obstacle_bodies.values()
                 for gid in plant.GetCollisionGeometriesForBody(body)]
    other_ids += [gid for p in world.people for gid in plant.GetCollisionGeometriesForBody(
        plant.GetBodyByName(f"{p.spec.name}_body", p.instance))]
    if world.leader is not None:
        other_ids += [gid for index in plant.GetBodyIndices(world.leader.instance)
                      for gid in plant.GetCollisionGeometriesForBody(plant.get_body(index))]
    clearance = builder.AddSystem(ClearanceMonitor(robot_ids, other_ids))
    clearance.set_name("clearance")
    builder.Connect(world.scene_graph.get_query_output_port(),
                    clearance.GetInputPort("query_object"))
    log(clearance.GetOutputPort("clearance"), "robot.clearance",
        ("min_distance_m", "in_contact"))

    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams

        out.visualizer = MeshcatVisualizer.AddToBuilder(
            builder, world.scene_graph, meshcat,
            MeshcatVisualizerParams(publish_period=visual_period_s))
    out.diagram = builder.Build()
    out.diagram.set_name(f"follow_{scene.name}")
    return out


def frame_meshcat(meshcat: Meshcat, scene: Scene) -> None:
    """Hides the grid (it z-fights the floor) and looks at the scene from above-behind."""
    points = [scene.robot.start_xy_m] + [w for p in scene.people() for w in p.path.waypoints_m]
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


def collect_recording(follow: FollowDiagram, root_context) -> Recording:
    """Reads every logger's data so far into a :class:`Recording`."""
    recording = Recording()
    for name, (logger, fields) in follow.loggers.items():
        log = logger.FindLog(root_context)
        recording.add(name, log.sample_times(), log.data().T, fields)
    return recording


class _Progress:
    """A one-line progress bar on a terminal (silent when stderr is not a TTY)."""

    def __init__(self, total_s: float, enabled: bool):
        self._total = total_s
        self._enabled = enabled and sys.stderr.isatty()
        self._start = time.perf_counter()

    def update(self, sim_s: float) -> None:
        if not self._enabled:
            return
        frac = min(1.0, sim_s / self._total) if self._total > 0 else 1.0
        wall = time.perf_counter() - self._start
        bar = "#" * int(30 * frac)
        rtf = sim_s / wall if wall > 0 else 0.0
        sys.stderr.write(f"\r[{bar:<30}] {sim_s:6.1f}/{self._total:.1f} s sim"
                         f"  {rtf:5.1f}x real time")
        sys.stderr.flush()

    def close(self) -> None:
        if self._enabled:
            sys.stderr.write("\n")


@dataclass
class RunResult:
    """Outcome of :func:`simulate`."""

    recording: Recording
    metrics: dict
    completed: bool
    sim_time_s: float
    wall_time_s: float


def simulate(scene: Scene, *, duration_s: float, asset_dir: Path,
             meshcat: Meshcat | None = None, record_html: bool = False,
             progress: bool = False, chunk_s: float = 0.5,
             on_interrupt=None) -> tuple[RunResult, FollowDiagram]:
    """Runs ``scene`` for ``duration_s``; Ctrl-C or an error keeps what ran so far.

    Returns the result (``completed`` False if interrupted) and the built diagram (for the
    HTML export). An exception other than KeyboardInterrupt is re-raised after the partial
    result is handed to ``on_interrupt(result, follow)`` (if given).
    """
    follow = build(scene, asset_dir=asset_dir, meshcat=meshcat)
    simulator = Simulator(follow.diagram)
    simulator.set_target_realtime_rate(0.0)
    context = simulator.get_mutable_context()
    if follow.visualizer is not None and record_html:
        follow.visualizer.StartRecording(False)
    bar = _Progress(duration_s, progress and duration_s > 3.0)
    start = time.perf_counter()
    completed = False
    error: BaseException | None = None
    simulator.Initialize()
    if meshcat is not None:
        frame_meshcat(meshcat, scene)  # after Initialize: the visualizer resets the view
    try:
        t = 0.0
        while t < duration_s - 1e-9:
            t = min(duration_s, t + chunk_s)
            simulator.AdvanceTo(t)
            bar.update(context.get_time())
        completed = True
    except KeyboardInterrupt as interrupt:
        error = interrupt
    except Exception as exception:  # keep the partial recording, then re-raise
        error = exception
    finally:
        bar.close()
    wall = time.perf_counter() - start
    sim_time = context.get_time()
    recording = collect_recording(follow, context)
    tracker = follow.diagram.GetSubsystemByName("target_tracker") \
        if follow.diagram.HasSubsystemNamed("target_tracker") else None
    metrics = compute_metrics(
        recording, sim_time_s=sim_time, wall_time_s=wall,
        reference_distance_m=scene.follow.controller.reference_distance_m,
        tracker_period_s=tracker.params.period_s if tracker else None,
        tracker_offset_s=tracker.params.offset_s if tracker else 0.0)
    if follow.visualizer is not None and record_html:
        follow.visualizer.StopRecording()
        follow.visualizer.PublishRecording()
    result = RunResult(recording=recording, metrics=metrics, completed=completed,
                       sim_time_s=sim_time, wall_time_s=wall)
    if error is not None:
        if on_interrupt is not None:
            on_interrupt(result, follow)
        raise error
    return result, follow


def versions() -> dict:
    from importlib.metadata import PackageNotFoundError, version

    import cv2

    def dist(name: str) -> str:
        try:
            return version(name)
        except PackageNotFoundError:
            return "unknown"

    return {"python": platform.python_version(), "drake": dist("drake"),
            "numpy": np.__version__, "opencv": cv2.__version__, "follower": dist("follower")}


def write_outputs(result: RunResult, scene: Scene, scene_path: Path, seed: int,
                  record_dir: Path | None, html_path: Path | None, meshcat) -> None:
    """Writes recording.npz, metrics.json, meta.json, scene.yaml and the HTML replay."""
    if record_dir is not None:
        record_dir.mkdir(parents=True, exist_ok=True)
        result.recording.save(record_dir / "recording.npz")
        write_text_atomic(record_dir / "metrics.json",
                          json.dumps(result.metrics, indent=2, sort_keys=True) + "\n")
        r = scene.robot
        meta = {
            "scene": str(scene_path), "scene_name": scene.name, "seed": seed,
            "completed": result.completed, "sim_time_s": result.sim_time_s,
            "wall_time_s": result.wall_time_s, "versions": versions(),
            "world_frame_in_scene": {"x_m": r.start_xy_m[0], "y_m": r.start_xy_m[1],
                                     "yaw_rad": math.radians(r.start_yaw_deg)},
            "channels": {name: list(ch.fields) for name, ch in result.recording.items()},
        }
        write_text_atomic(record_dir / "meta.json", json.dumps(meta, indent=2) + "\n")
        write_text_atomic(record_dir / "scene.yaml", scene_to_yaml(scene))
    if html_path is not None and meshcat is not None:
        write_text_atomic(html_path, meshcat.StaticHtml())


def make_meshcat() -> Meshcat:
    """Drake's Meshcat bound to localhost on a free port (never all interfaces)."""
    params = MeshcatParams()
    params.host = "localhost"
    params.port = 0
    params.show_stats_plot = False
    return Meshcat(params)


# ---------------------------------------------------------------------------------------
# `follower run`


def add_arguments(parser) -> None:
    parser.add_argument("scene", type=Path, help="scene YAML file")
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated time [s] (default: the scene's duration_s)")
    parser.add_argument("--seed", type=int, default=None,
                        help="seed of every random draw (default: the scene's seed)")
    parser.add_argument("--record", type=Path, default=None, metavar="DIR",
                        help="write recording.npz, metrics.json, meta.json, scene.yaml here")
    parser.add_argument("--html", type=Path, default=None, metavar="FILE",
                        help="write a self-contained Meshcat replay (HTML)")
    parser.add_argument("--meshcat", action="store_true",
                        help="live Meshcat view on localhost (prints the URL)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args) -> int:
    scene = load_scene(args.scene)  # UserError on a bad scene: nothing written yet
    duration = scene.duration_s if args.duration is None else args.duration
    if not (math.isfinite(duration) and duration > 0):
        raise UserError(f"--duration: must be a positive number of seconds, got {duration}")
    if args.seed is not None:
        if args.seed < 0:
            raise UserError(f"--seed: must be >= 0, got {args.seed}")
        scene.seed = args.seed
    if args.html is not None and args.html.suffix.lower() not in (".html", ".htm"):
        raise UserError(f"--html: expected a .html file name, got {args.html}")
    meshcat = make_meshcat() if (args.meshcat or args.html) else None
    if args.meshcat:
        print(f"Meshcat: {meshcat.web_url()}", flush=True)
    record_dir = args.record
    # Generated textures live in a temporary folder: nothing is written next to the
    # recording until the run has produced something (the HTML replay embeds them).
    asset_dir = Path(tempfile.mkdtemp(prefix="follower-assets-"))

    def save(result, _follow):
        write_outputs(result, scene, args.scene, scene.seed, record_dir, args.html, meshcat)

    try:
        result, _ = simulate(scene, duration_s=duration, asset_dir=asset_dir, meshcat=meshcat,
                             record_html=args.html is not None, progress=not args.quiet,
                             on_interrupt=save)
        save(result, None)
    except KeyboardInterrupt:
        print("interrupted: kept the recording of what ran so far", file=sys.stderr)
        return 130
    finally:
        shutil.rmtree(asset_dir, ignore_errors=True)
    m = result.metrics
    print(f"{scene.name}: {result.sim_time_s:.1f} s simulated in {result.wall_time_s:.1f} s "
          f"({m['real_time_factor']:.1f}x real time)")
    for key in ("mean_distance_m", "rmse_distance_m", "mean_bearing_rad",
                "mean_abs_bearing_rad", "mean_estimate_error_m", "target_visible_fraction",
                "losses", "max_loss_s", "reacquired", "odometry_error_m", "min_clearance_m",
                "collisions"):
        if m.get(key) is not None:
            print(f"  {key}: {m[key]:.4g}" if isinstance(m[key], float) else f"  {key}: {m[key]}")
    if record_dir is not None:
        print(f"  recording: {record_dir / 'recording.npz'}")
    if args.html is not None:
        print(f"  replay: {args.html}")
    if args.meshcat:
        input_wait = sys.stdin.isatty()
        if input_wait:
            input("Meshcat is still serving; press Enter to quit. ")
    return 0


__all__ = ["build", "simulate", "FollowDiagram", "RunResult", "add_arguments", "run"]
