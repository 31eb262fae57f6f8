"""The robot's software stacks: what plugs into the station's ``robot.*`` ports.

:func:`build_follower_stack` is the follower (SPEC §3-§5)::

    color_image -> MarkerDetector -> measurement -> TargetTracker -> target_estimate ----+
    scan -> LidarPeopleDetector -> people (person candidates, B) -> PeopleMotion (<- scan_time)
         -> people_motion (in W, with velocities) -> TargetTracker, VfhPlanner, SafetyLayer
    wheel_angles -> Odometry -> pose_estimate (to the tracker, the planner, the controller,
                                               PeopleMotion, the safety layer),
                                twist_estimate (to the safety layer)
    scan -> VfhPlanner (<- target_estimate, track_status, people_motion) -> steering_direction,
            free_way, speed_factor
    TargetTracker + VfhPlanner -> FollowController -> SafetyLayer (<- people, scan, scan_time)
                                                   -> velocity_command

:func:`build_scripted_stack` drives a scripted (v, omega) profile (``robot.drive`` scenes and
the leader robot), with odometry when it is the robot's. Both are named Diagrams.

Ports of the follower stack (layouts of :mod:`follower.conventions`): inputs
``color_image`` (``ImageRgba8U``), ``scan`` (ranges [m]), ``scan_time`` ([s], the scan's
stamp), ``wheel_angles`` ([rad, rad]);
outputs ``velocity_command`` ([m/s, rad/s], after the safety layer), ``follow_command``
(the follow law's, before it), ``safety_action`` ([rule]), ``pose_estimate`` ([m, m, rad] in W),
``measurement`` ([valid, m, rad, s]), the detection's ``corners`` ([px] x 8),
``marker_id`` and ``score``, ``target_estimate`` ([m, m, m/s, m/s] in W),
``target_covariance`` (4x4 row-major), ``track_status`` ([status]), ``update_source``
([source]: 0 none, 1 marker, 2 lidar), ``people`` (the lidar's person candidates in B),
``target_distance_bearing`` ([m, rad]) and ``steering`` ([direction_rad, free_way,
speed_factor]).

Timing: one frame per period flows detector -> tracker -> planner -> controller, each a plant
step after the one before (simultaneous periodic updates would read the previous period's
values), so a frame reaches the wheels 0.03 s after it was taken.
"""

import dataclasses
from dataclasses import dataclass

from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Multiplexer, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from follower.control.follow_controller import FollowParams
from follower.control.follow_controller_system import FollowController
from follower.control.safety_system import SafetyLayer
from follower.control.scripted_drive import drive_knots
from follower.estimation.odometry import OdometryParams
from follower.estimation.odometry_system import Odometry
from follower.estimation.tracker_params import TrackerParams
from follower.estimation.tracker_system import TargetTracker
from follower.perception.lidar_people_system import LidarPeopleDetector
from follower.perception.marker_detection import MarkerDetectorParams
from follower.perception.marker_detector_system import MarkerDetector
from follower.perception.people_motion_system import PeopleMotion
from follower.planning.vfh import VfhParams
from follower.planning.vfh_system import VfhPlanner
from follower.scene_spec import Scene
from follower.sensors.lidar import LidarParams
from follower.world.robot_model import RobotGeometry

PLANNER_OUTPUTS = ("steering_direction", "free_way", "speed_factor")
"""The planner outputs the controller reads, muxed in this order into ``steering``."""


@dataclass(frozen=True)
class StackParams:
    """Every stage's parameters as the stack runs them: the scene's, with the derived fields
    (:data:`follower.scene_spec.DERIVED_FIELDS`) filled in."""

    odometry: OdometryParams
    detector: MarkerDetectorParams
    tracker: TrackerParams
    vfh: VfhParams
    planner_offset_s: float
    controller: FollowParams


def odometry_params(scene: Scene, geometry: RobotGeometry) -> OdometryParams:
    """The odometry: the model's wheels times the scene's calibration, every plant step."""
    settings = scene.follow.odometry
    return OdometryParams(wheel_radius_m=geometry.wheel_radius_m * settings.wheel_radius_scale,
                          half_track_m=geometry.half_track_m * settings.half_track_scale,
                          period_s=scene.time_step_s, integration=settings.integration)


def stack_params(scene: Scene, geometry: RobotGeometry, lidar: LidarParams) -> StackParams:
    """Derives the stages' timing, camera offset, marker and reference from one source each."""
    settings = scene.follow
    marker = scene.target_marker().marker
    detector = dataclasses.replace(
        settings.detector, marker=marker, camera=settings.camera,
        # A picture (template) marker can only be found by correlation.
        detector="correlation" if marker.template_image else settings.detector.detector)
    step = scene.time_step_s
    frame_period = 1.0 / detector.rate_hz
    tracker = dataclasses.replace(
        settings.tracker, period_s=frame_period, offset_s=detector.offset_s + step,
        camera_offset_m=geometry.camera_xy_B_m,
        reference_distance_m=settings.controller.reference_distance_m)
    # The planner runs after the scan (offset 0) and after the tracker, so it steers round
    # the fresh scan towards the fresh estimate; the controller runs after both.
    lidar_period = 1.0 / lidar.rate_hz
    planner_offset = tracker.offset_s + step
    if planner_offset >= lidar_period:  # a fast lidar: right after each scan instead
        planner_offset = min(step, 0.5 * lidar_period)
    controller = dataclasses.replace(settings.controller, period_s=frame_period,
                                     offset_s=tracker.offset_s + 2 * step)
    # VFH+ enlarges obstacles by the robot's footprint, measured on its model.
    vfh = dataclasses.replace(settings.vfh, robot_radius_m=geometry.footprint_radius_m)
    return StackParams(odometry=odometry_params(scene, geometry), detector=detector,
                       tracker=tracker, vfh=vfh, planner_offset_s=planner_offset,
                       controller=controller)


@dataclass
class Stack:
    """What the stack builders return: the named Diagram and the parameters it runs."""

    diagram: object
    params: StackParams | None = None


def lidar_mount(geometry: RobotGeometry) -> RigidTransform:
    """X_BL, the lidar mount in B."""
    return RigidTransform(RollPitchYaw(0.0, 0.0, geometry.lidar_yaw_B_rad),
                          list(geometry.lidar_xyz_B_m))


def build_follower_stack(scene: Scene, geometry: RobotGeometry, lidar: LidarParams) -> Stack:
    """The follower: detector -> tracker -> planner -> controller, with odometry.

    Args:
        scene: the scene (its ``follow`` settings and target marker).
        geometry: the robot's geometry (camera offset, lidar mount, wheels).
        lidar: the station's lidar parameters (beams, rate).
    """
    params = stack_params(scene, geometry, lidar)
    builder = DiagramBuilder()
    odometry = builder.AddNamedSystem("odometry", Odometry(params.odometry))
    builder.ExportInput(odometry.GetInputPort("wheel_angles"), "wheel_angles")
    pose = odometry.GetOutputPort("pose_estimate")

    detector = builder.AddNamedSystem("marker_detector", MarkerDetector(params.detector))
    builder.ExportInput(detector.GetInputPort("color_image"), "color_image")

    tracker = builder.AddNamedSystem("target_tracker", TargetTracker(params.tracker))
    builder.Connect(detector.GetOutputPort("measurement"), tracker.GetInputPort("measurement"))
    builder.Connect(pose, tracker.GetInputPort("pose_estimate"))

    planner = builder.AddNamedSystem("vfh_planner", VfhPlanner(
        params.vfh, lidar, lidar_mount(geometry), offset_sec=params.planner_offset_s))
    builder.ExportInput(planner.GetInputPort("scan"), "scan")
    people_mount = (geometry.lidar_xyz_B_m[0], geometry.lidar_xyz_B_m[1],
                    geometry.lidar_yaw_B_rad)
    people = builder.AddNamedSystem("lidar_people", LidarPeopleDetector(
        scene.follow.lidar_people, lidar, people_mount))
    builder.ConnectInput("scan", people.GetInputPort("scan"))
    motion = builder.AddNamedSystem("people_motion", PeopleMotion(
        lidar, scene.follow.lidar_people.motion_window_s, offset_s=params.planner_offset_s,
        carry=scene.follow.lidar_people.motion_carry,
        pairing=scene.follow.lidar_people.motion_pairing,
        point=scene.follow.lidar_people.motion_point, sensor_xy_m=people_mount[:2]))
    builder.Connect(people.GetOutputPort("people"), motion.GetInputPort("people"))
    builder.ExportInput(motion.GetInputPort("scan_time"), "scan_time")
    builder.Connect(pose, motion.GetInputPort("pose_estimate"))
    builder.Connect(motion.GetOutputPort("people_motion"), tracker.GetInputPort("people_motion"))
    builder.Connect(motion.GetOutputPort("people_motion"), planner.GetInputPort("people_motion"))
    builder.Connect(tracker.GetOutputPort("target_estimate"),
                    planner.GetInputPort("target_estimate"))
    builder.Connect(tracker.GetOutputPort("track_status"), planner.GetInputPort("track_status"))
    builder.Connect(pose, planner.GetInputPort("pose_estimate"))

    controller = builder.AddNamedSystem("follow_controller", FollowController(params.controller))
    for name in ("target_distance_bearing", "track_status"):
        builder.Connect(tracker.GetOutputPort(name), controller.GetInputPort(name))
    for name in PLANNER_OUTPUTS:
        builder.Connect(planner.GetOutputPort(name), controller.GetInputPort(name))
    builder.Connect(tracker.GetOutputPort("target_estimate"),
                    controller.GetInputPort("target_estimate"))
    builder.Connect(pose, controller.GetInputPort("pose_estimate"))

    steering = builder.AddNamedSystem("planner_mux", Multiplexer([1, 1, 1]))
    for k, name in enumerate(PLANNER_OUTPUTS):
        builder.Connect(planner.GetOutputPort(name), steering.get_input_port(k))

    safety = builder.AddNamedSystem("safety_layer", SafetyLayer(
        scene.follow.safety, lidar, people_mount, geometry.footprint_radius_m))
    builder.Connect(controller.GetOutputPort("velocity_command"),
                    safety.GetInputPort("velocity_command"))
    builder.Connect(people.GetOutputPort("people"), safety.GetInputPort("people"))
    builder.Connect(motion.GetOutputPort("people_motion"), safety.GetInputPort("people_motion"))
    builder.Connect(motion.GetOutputPort("people_motion"),
                    controller.GetInputPort("people_motion"))
    builder.Connect(pose, safety.GetInputPort("pose_estimate"))
    builder.Connect(odometry.GetOutputPort("twist_estimate"),
                    safety.GetInputPort("twist_estimate"))
    builder.ConnectInput("scan", safety.GetInputPort("scan"))
    builder.ConnectInput("scan_time", safety.GetInputPort("scan_time"))
    builder.ExportOutput(safety.GetOutputPort("velocity_command"), "velocity_command")
    builder.ExportOutput(controller.GetOutputPort("velocity_command"), "follow_command")
    builder.ExportOutput(safety.GetOutputPort("safety_action"), "safety_action")
    builder.ExportOutput(pose, "pose_estimate")
    for name in ("measurement", "corners", "marker_id", "score"):
        builder.ExportOutput(detector.GetOutputPort(name), name)
    for name in ("target_estimate", "target_covariance", "track_status", "update_source"):
        builder.ExportOutput(tracker.GetOutputPort(name), name)
    builder.ExportOutput(people.GetOutputPort("people"), "people")
    builder.ExportOutput(tracker.GetOutputPort("target_distance_bearing"),
                         "target_distance_bearing")
    builder.ExportOutput(steering.get_output_port(), "steering")
    diagram = builder.Build()
    diagram.set_name("follower")
    return Stack(diagram=diagram, params=params)


def build_scripted_stack(segments, *, name: str,
                         odometry: OdometryParams | None = None) -> Stack:
    """A scripted (v, omega) profile (:mod:`follower.control.scripted_drive`), then stop.

    Outputs ``velocity_command``; with ``odometry`` also the input ``wheel_angles`` and the
    output ``pose_estimate`` (the robot's odometry on a scripted drive).
    """
    builder = DiagramBuilder()
    t, u = drive_knots(segments)
    script = builder.AddNamedSystem(f"{name}_script",
                                    TrajectorySource(PiecewisePolynomial.ZeroOrderHold(t, u)))
    builder.ExportOutput(script.get_output_port(), "velocity_command")
    if odometry is not None:
        odo = builder.AddNamedSystem("odometry", Odometry(odometry))
        builder.ExportInput(odo.GetInputPort("wheel_angles"), "wheel_angles")
        builder.ExportOutput(odo.GetOutputPort("pose_estimate"), "pose_estimate")
    diagram = builder.Build()
    diagram.set_name(name)
    return Stack(diagram=diagram)
