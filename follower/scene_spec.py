"""Scenes as typed data: the world a run simulates (the schema of a scene YAML file).

Plain dataclasses, no Drake systems: :mod:`follower.scene` loads and validates a file into a
:class:`Scene`; the diagrams build from one.

Positions in a scene are in the scene frame ``S`` (the map the scene author drew); the robot
starts at ``robot.start_xy_m`` / ``robot.start_yaw_deg`` in ``S``, which defines the world
frame ``W`` of :mod:`follower.conventions`.
"""

import math
from dataclasses import dataclass, field

from follower.control.follow_controller import FollowParams
from follower.control.safety import SafetyParams
from follower.estimation.odometry import INTEGRATION_METHODS
from follower.estimation.tracker_params import TrackerParams
from follower.markers import MarkerSpec
from follower.perception.lidar_people import LidarPeopleParams
from follower.perception.marker_detection import MarkerDetectorParams
from follower.planning.vfh import VfhParams
from follower.scene_conditions import FaultsSpec, VariationSpec  # noqa: F401 (re-exported)
from follower.sensors.camera import CameraParams
from follower.sensors.lidar import LidarParams

RGBA = list[float]


@dataclass(kw_only=True)
class DriveSegment:
    """One piece of a scripted (v, omega) profile: held for ``duration_s``."""

    duration_s: float = 1.0
    v_mps: float = 0.0
    omega_radps: float = 0.0


@dataclass(kw_only=True)
class RobotSpec:
    """The following robot: start pose, limits, and (until the follow stages exist) a script.

    Attributes:
        start_xy_m: start position in the scene frame [m].
        start_yaw_deg: start heading in the scene frame [deg], counter-clockwise.
        drive: scripted (v, omega) profile; after its end the robot stops.
        max_speed_mps: top forward speed (thesis: 2.5 m/s).
        max_omega_radps: top angular speed.
        max_accel_mps2: forward acceleration limit (step commands make the wheels slip).
        max_decel_mps2: braking limit, while the speed shrinks towards 0 (the default
            robot's mast tips it forward when it brakes much harder: 6 deg of pitch at
            2.0 m/s^2, 26 deg at 2.5; tests/world/test_world.py).
        max_angular_accel_radps2: angular acceleration limit.
        max_lateral_accel_mps2: limit on |v omega| (the tyres' grip; beyond it, it spins out).
        wheel_damping_Nms: PD actuator velocity gain of the wheel joints [N m s / rad].
    """

    start_xy_m: list[float] = field(default_factory=lambda: [0.0, 0.0])
    start_yaw_deg: float = 0.0
    drive: list[DriveSegment] = field(default_factory=list)
    max_speed_mps: float = 2.5
    max_omega_radps: float = 3.0
    max_accel_mps2: float = 1.5
    max_decel_mps2: float = 1.5
    max_angular_accel_radps2: float = 6.0
    max_lateral_accel_mps2: float = 3.0
    wheel_damping_Nms: float = 50.0


@dataclass(kw_only=True)
class MarkerPlacement:
    """A marker worn by a person (or carried by the leader robot).

    Attributes:
        marker: what is printed (ArUco id from a dictionary, or a template image).
        placement: ``"back"`` (faces away from the walking direction: towards a follower) or
            ``"chest"``.
        height_m: height of the marker centre above the ground [m].
        yaw_deg: the marker turned about the wearer's vertical axis, counter-clockwise seen
            from above [deg] (a badly pinned marker; sweeps vary it).
    """

    marker: MarkerSpec = field(default_factory=MarkerSpec)
    placement: str = "back"
    height_m: float = 1.0
    yaw_deg: float = 0.0


@dataclass(kw_only=True)
class PathSpec:
    """A walked path: waypoints walked at a constant speed, or timed samples.

    A path has either ``waypoints_m`` (straight segments at ``speed_mps``, with
    ``start_time_s`` and ``turn_time_s``) or ``samples_txy`` (with ``max_turn_rate_degps``),
    never both; the other kind's fields keep their defaults.

    Attributes:
        waypoints_m: [[x, y], ...] in the scene frame, at least two [m].
        speed_mps: walking speed along the path.
        start_time_s: the person stands at the first waypoint until then.
        turn_time_s: time spent turning the body at each corner (centred on the corner).
        stop_decel_mps2: the walker slows to a stop at the last waypoint at this rate [m/s^2]
            (1: a stop from 1 m/s takes about a second, two steps; 0: stops dead).
        samples_txy: [[t, x, y], ...] timed samples, e.g. a recorded pedestrian track [s, m, m]:
            at least two, times >= 0 and strictly increasing, at most
            ``HUMAN_MAX_SPEED_MPS`` between consecutive samples. The body passes through
            every sample at its time on a C1 cubic, stands still between equal samples, and
            stands at the first sample before its time and at the last after
            (:func:`follower.world.walk_path.timed_knots`).
        max_turn_rate_degps: top yaw rate of a body on ``samples_txy`` [deg/s]: it turns
            towards its direction of motion no faster, and keeps its heading while slower
            than 0.2 m/s (standing).
    """

    HUMAN_MAX_SPEED_MPS = 3.0  # a class constant, not a field: the fastest a sample may move

    waypoints_m: list[list[float]] = field(default_factory=list)
    speed_mps: float = 1.0
    start_time_s: float = 0.0
    turn_time_s: float = 0.6
    stop_decel_mps2: float = 1.0
    samples_txy: list[list[float]] = field(default_factory=list)
    max_turn_rate_degps: float = 180.0


@dataclass(kw_only=True)
class PersonSpec:
    """A walking person: torso + head, seen by camera and lidar, walks through obstacles.

    Attributes:
        name: unique name (model instance name; recording channel ``person.<name>.pose``).
        path: where and how fast the person walks.
        marker: a worn marker, or none (``marker: null`` / omitted).
        shirt_rgba: torso colour.
        height_m: standing height.
        radius_m: torso radius (also the proximity shape seen by the lidar).
    """

    name: str = "person"
    path: PathSpec = field(default_factory=PathSpec)
    marker: MarkerPlacement | None = None
    shirt_rgba: RGBA = field(default_factory=lambda: [0.2, 0.35, 0.8, 1.0])
    height_m: float = 1.75
    radius_m: float = 0.2


@dataclass(kw_only=True)
class LeaderSpec:
    """The thesis's leader robot (fig. 5.1): the robot model carrying a marker on its mast.

    Attributes:
        name: model instance name.
        start_xy_m, start_yaw_deg: start pose in the scene frame.
        drive: its scripted (v, omega) profile (the thesis drove it from the keyboard).
        marker: the marker on the back of its mast (``placement`` is ignored).
    """

    name: str = "leader"
    start_xy_m: list[float] = field(default_factory=lambda: [1.0, 0.0])
    start_yaw_deg: float = 0.0
    drive: list[DriveSegment] = field(default_factory=list)
    marker: MarkerPlacement = field(default_factory=MarkerPlacement)


@dataclass(kw_only=True)
class ObstacleSpec:
    """A static primitive welded to the ground.

    Attributes:
        name: unique name.
        shape: ``"box"``, ``"cylinder"`` or ``"sphere"``.
        size_m: box [lx, ly, lz]; cylinder [radius, length]; sphere [radius].
        xy_m: position of the centre in the scene frame [m].
        z_m: height of the centre; omitted (NaN) = resting on the ground.
        yaw_deg: rotation about the vertical.
        rgba: colour.
        solid: True = collides and is seen by the lidar; False = foliage: seen by the camera
            (hides the marker) but not solid for the lidar or for contact.
    """

    name: str = "obstacle"
    shape: str = "box"
    size_m: list[float] = field(default_factory=lambda: [0.5, 0.5, 0.5])
    xy_m: list[float] = field(default_factory=lambda: [0.0, 0.0])
    z_m: float = math.nan
    yaw_deg: float = 0.0
    rgba: RGBA = field(default_factory=lambda: [0.6, 0.6, 0.6, 1.0])
    solid: bool = True

    def centre_z_m(self) -> float:
        """Height of the centre: ``z_m``, or half the height (resting on the ground)."""
        if not math.isnan(self.z_m):
            return self.z_m
        if self.shape == "box":
            return self.size_m[2] / 2.0
        if self.shape == "cylinder":
            return self.size_m[1] / 2.0
        return self.size_m[0]


@dataclass(kw_only=True)
class OdometrySettings:
    """How the odometry integrates the wheel encoders (SPEC §5.3), and its calibration.

    The odometry's wheel radius and half track are the robot model's times these scales, so
    a calibration study sets, say, ``wheel_radius_scale: 1.01`` (the odometry believes the
    wheels 1 % larger than they are).

    Attributes:
        integration: ``"euler"`` (thesis eq. 5.1), ``"midpoint"`` or ``"arc"`` (exact for
            constant curvature over a step).
        wheel_radius_scale: believed wheel radius / true wheel radius.
        half_track_scale: believed half track / true half track.
    """

    integration: str = "arc"
    wheel_radius_scale: float = 1.0
    half_track_scale: float = 1.0

    def validate(self) -> None:
        if self.integration not in INTEGRATION_METHODS:
            raise ValueError(f"integration must be one of {', '.join(INTEGRATION_METHODS)}, "
                             f"got {self.integration!r}")
        _check_scales(self)


@dataclass(kw_only=True)
class DriveSettings:
    """Calibration of the drive that turns (v, omega) into wheel speeds (every robot's).

    The drive's wheel radius and half track are the robot model's times these scales (1 =
    perfectly calibrated); its limits are the robot's (``robot.max_*``).

    Attributes:
        wheel_radius_scale: believed wheel radius / true wheel radius.
        half_track_scale: believed half track / true half track.
    """

    wheel_radius_scale: float = 1.0
    half_track_scale: float = 1.0

    def validate(self) -> None:
        _check_scales(self)


def _check_scales(settings) -> None:
    for name in ("wheel_radius_scale", "half_track_scale"):
        value = getattr(settings, name)
        if not (math.isfinite(value) and 0.5 <= value <= 2.0):
            raise ValueError(f"{name} must be in [0.5, 2], got {value}")


@dataclass(kw_only=True)
class FollowSettings:
    """Parameters of the robot's stages (the follow stages when ``robot.drive`` is empty).

    Some parameters of the stages are derived when the diagram is built, so one value
    cannot disagree with another; a scene that sets one of them is rejected
    (:data:`DERIVED_FIELDS` says where each comes from).

    Attributes:
        camera: the robot's camera (standard: 512 x 512, 60 deg).
        detector: the marker detector (ArUco or correlation; rate, measurement formulas).
        tracker: the target tracker (Kalman filter and track management).
        lidar: the 2D laser rangefinder.
        lidar_people: the person detector on the lidar's scan.
        vfh: the VFH+ obstacle-avoidance planner.
        controller: the two PIDs, feed-forward, braking and the search behaviour.
        safety: the safety layer after the follow law (people on the lidar).
        odometry: the wheel odometry's integration and calibration.
        drive: the drive's calibration.
    """

    camera: CameraParams = field(default_factory=CameraParams)
    detector: MarkerDetectorParams = field(default_factory=MarkerDetectorParams)
    tracker: TrackerParams = field(default_factory=TrackerParams)
    lidar: LidarParams = field(default_factory=LidarParams)
    lidar_people: LidarPeopleParams = field(default_factory=LidarPeopleParams)
    vfh: VfhParams = field(default_factory=VfhParams)
    controller: FollowParams = field(default_factory=FollowParams)
    safety: SafetyParams = field(default_factory=SafetyParams)
    odometry: OdometrySettings = field(default_factory=OdometrySettings)
    drive: DriveSettings = field(default_factory=DriveSettings)


DERIVED_FIELDS = {
    "follow.detector.marker": "the target's marker (target.marker or leader.marker)",
    "follow.detector.camera": "follow.camera",
    "follow.detector.aruco.dictionary": "the target marker's aruco_dictionary",
    "follow.detector.aruco.target_ids": "the target marker's aruco_id",
    "follow.camera.rate_hz": "follow.detector.rate_hz (each detection renders one frame)",
    "follow.tracker.period_s": "the frame period, 1 / follow.detector.rate_hz",
    "follow.tracker.offset_s": "one plant step after follow.detector.offset_s",
    "follow.tracker.camera_offset_m": "the robot model's camera_optical frame",
    "follow.tracker.reference_distance_m": "follow.controller.reference_distance_m",
    "follow.controller.period_s": "the frame period, 1 / follow.detector.rate_hz",
    "follow.controller.offset_s": "three plant steps after follow.detector.offset_s",
    "follow.lidar.seed": "the scene's seed",
    "follow.vfh.robot_radius_m": "the robot model's footprint (its collision shapes)",
}
"""Stage parameters a scene may not set: dotted path -> what the diagram derives it from.
A picture (``template_image``) marker is always found by correlation."""


@dataclass(kw_only=True)
class Scene:
    """A world to simulate.

    Attributes:
        name: short name (defaults to the file stem).
        description: one paragraph for people.
        seed: default seed of every random draw (``follower run --seed`` overrides it).
        duration_s: default simulated time.
        time_step_s: plant discrete time step (standard: 0.01 s).
        robot: the following robot.
        follow: parameters of the follow stages (camera, detector, tracker, lidar, VFH+,
            controller), used when ``robot.drive`` is empty and there is a target marker
            (:meth:`follows`).
        target: the followed person (wears the target marker), or none.
        leader: the leader robot (the target in the robot-follows-robot experiment), or none.
        passers_by: other people (obstacles for the robot; may wear other markers).
        obstacles: static primitives.
        variation: how sweeps vary the scene (``null``: they run it as it is).
        faults: injected sensor faults.
    """

    name: str = ""
    description: str = ""
    seed: int = 0
    duration_s: float = 30.0
    time_step_s: float = 0.01
    robot: RobotSpec = field(default_factory=RobotSpec)
    follow: FollowSettings = field(default_factory=FollowSettings)
    target: PersonSpec | None = None
    leader: LeaderSpec | None = None
    passers_by: list[PersonSpec] = field(default_factory=list)
    obstacles: list[ObstacleSpec] = field(default_factory=list)
    variation: VariationSpec | None = field(default_factory=VariationSpec)
    faults: FaultsSpec = field(default_factory=FaultsSpec)

    def people(self) -> list[PersonSpec]:
        """The target (if any) then the passers-by."""
        return ([self.target] if self.target is not None else []) + list(self.passers_by)

    def follows(self) -> bool:
        """True if the robot runs the follow stages: no scripted drive and a marker to follow.

        Otherwise it drives ``robot.drive`` (an empty script: it stands still).
        """
        return not self.robot.drive and self.target_marker() is not None

    def target_marker(self) -> MarkerPlacement | None:
        """The marker the robot follows: the leader's, else the target person's."""
        if self.leader is not None:
            return self.leader.marker
        if self.target is not None:
            return self.target.marker
        return None
