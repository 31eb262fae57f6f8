"""Scenes as typed data: the world a run simulates, loaded from YAML.

A scene file holds one :class:`Scene`. It is checked against the dataclass schema node by
node (so an error names the file, the line and the dotted field), loaded with
:func:`pydrake.common.yaml.yaml_load_typed`, then validated for values (sizes, paths, files).
Every problem raises :class:`follower.errors.UserError` with a one-line message such as::

    scenes/bad.yaml:12: passers_by[0].path.waypoints_m: a path needs at least 2 points

Positions in a scene are in the scene frame ``S`` (the map the scene author drew); the robot
starts at ``robot.start_xy_m`` / ``robot.start_yaw_deg`` in ``S``, which defines the world
frame ``W`` of :mod:`follower.conventions`.
"""

import dataclasses
import math
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from follower.control.follow_controller import FollowParams
from follower.errors import UserError
from follower.estimation.target_tracker import TrackerParams
from follower.perception.marker_detector_system import MarkerDetectorParams
from follower.planning.vfh import VfhParams
from follower.sensors.camera import CameraParams
from follower.sensors.lidar import LidarParams
from follower.world.marker import MarkerSpec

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
    """

    marker: MarkerSpec = field(default_factory=MarkerSpec)
    placement: str = "back"
    height_m: float = 1.0


@dataclass(kw_only=True)
class PathSpec:
    """A walked path: straight segments between waypoints at a constant speed.

    Attributes:
        waypoints_m: [[x, y], ...] in the scene frame, at least two [m].
        speed_mps: walking speed along the path.
        start_time_s: the person stands at the first waypoint until then.
        turn_time_s: time spent turning the body at each corner (centred on the corner).
    """

    waypoints_m: list[list[float]] = field(default_factory=list)
    speed_mps: float = 1.0
    start_time_s: float = 0.0
    turn_time_s: float = 0.6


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
class FollowSettings:
    """Parameters of the follow stages (used when ``robot.drive`` is empty).

    Some fields are derived when the diagram is built, so one value cannot disagree with
    another (what is set for them here is replaced):

    * ``detector.marker`` and ``detector.camera``: the scene's target marker and ``camera``;
      ``detector.detector`` is ``"correlation"`` for a picture (``template_image``) marker;
    * the frame rate is ``detector.rate_hz`` (each detection renders one frame;
      ``camera.rate_hz`` is not used); ``tracker.period_s`` and ``controller.period_s`` are
      the frame period; ``tracker.offset_s`` and ``controller.offset_s`` are one and three
      plant steps after ``detector.offset_s`` (the VFH+ planner runs in between);
    * ``tracker.camera_offset_m``: from the robot model's ``camera_optical`` frame;
      ``tracker.reference_distance_m``: ``controller.reference_distance_m``;
    * ``lidar.seed``: the scene's seed.

    Attributes:
        camera: the robot's camera (standard: 512 x 512, 60 deg).
        detector: the marker detector (ArUco or correlation; rate, measurement formulas).
        tracker: the target tracker (Kalman filter and track management).
        lidar: the 2D laser rangefinder.
        vfh: the VFH+ obstacle-avoidance planner.
        controller: the two PIDs, feed-forward, braking and the search behaviour.
    """

    camera: CameraParams = field(default_factory=CameraParams)
    detector: MarkerDetectorParams = field(default_factory=MarkerDetectorParams)
    tracker: TrackerParams = field(default_factory=TrackerParams)
    lidar: LidarParams = field(default_factory=LidarParams)
    vfh: VfhParams = field(default_factory=VfhParams)
    controller: FollowParams = field(default_factory=FollowParams)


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


# ----------------------------------------------------------------------------------------
# Loading with locations.


def load_scene(path: str | Path) -> Scene:
    """Loads, checks and validates a scene file.

    Relative ``template_image`` paths are resolved against the scene file's folder.

    Raises:
        UserError: one line naming the file, the line where known, and the field.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as error:
        raise UserError(f"{path}: cannot read scene file: {error.strerror}") from None
    return load_scene_text(text, filename=str(path), base_dir=path.parent)


def load_scene_text(text: str, *, filename: str = "<scene>", base_dir: Path | None = None) -> Scene:
    """:func:`load_scene` on a string (``filename`` is used in messages)."""
    from pydrake.common.yaml import yaml_load_typed

    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        line = mark.line + 1 if mark is not None else None
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        raise UserError(f"{_where(filename, line)}: YAML syntax error: {problem}") from None
    if root is None:  # an empty file is the default scene
        text = "{}"
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    lines: dict[str, int] = {}
    _check_node(root, Scene, "", filename, lines)
    try:
        scene = yaml_load_typed(schema=Scene, data=text)
    except ValueError as error:  # a dataclass's __post_init__ validation
        raise UserError(f"{filename}: {str(error).splitlines()[0]}") from None
    except Exception as error:  # the schema check above should have caught it
        message = (str(error).strip().splitlines() or [type(error).__name__])[0]
        raise UserError(f"{filename}: {message}") from None
    if not scene.name:
        scene.name = Path(filename).stem
    _validate(scene, filename, lines, base_dir)
    return scene


def _where(filename: str, line: int | None) -> str:
    return f"{filename}:{line}" if line is not None else filename


def _fail(filename: str, lines: dict[str, int], field_path: str, message: str) -> typing.NoReturn:
    line = lines.get(field_path)
    probe = field_path
    while line is None and probe:
        probe = probe.rpartition(".")[0] if "." in probe else ""
        line = lines.get(probe)
    raise UserError(f"{_where(filename, line)}: {field_path}: {message}")


_SCALARS = {float: "a number", int: "an integer", str: "a string", bool: "true or false"}


def _check_node(node, schema, path: str, filename: str, lines: dict[str, int]) -> None:
    """Checks a composed YAML node against a type from the schema; records field lines."""
    lines[path] = node.start_mark.line + 1
    origin = typing.get_origin(schema)
    if origin in (typing.Union, types.UnionType):
        options = [a for a in typing.get_args(schema) if a is not type(None)]
        if isinstance(node, yaml.ScalarNode) and node.tag.endswith(":null"):
            return
        return _check_node(node, options[0], path, filename, lines)
    if dataclasses.is_dataclass(schema):
        if not isinstance(node, yaml.MappingNode):
            _fail(filename, lines, path or "<top>",
                  f"expected a mapping of {schema.__name__} fields")
        fields = {f.name: f for f in dataclasses.fields(schema)}
        hints = typing.get_type_hints(schema)
        for key_node, value_node in node.value:
            key = key_node.value
            if key_node.tag == "tag:yaml.org,2002:merge":  # `<<: *anchor` (scene variants)
                merged = value_node.value if isinstance(value_node, yaml.SequenceNode) \
                    else [value_node]
                for m in merged:
                    _check_node(m, schema, path, filename, lines)
                continue
            child = f"{path}.{key}" if path else key
            lines[child] = key_node.start_mark.line + 1
            if key not in fields:
                known = ", ".join(fields)
                _fail(filename, lines, child,
                      f"unknown field of {schema.__name__} (known: {known})")
            _check_node(value_node, hints[key], child, filename, lines)
        return
    if origin is list:
        (item_type,) = typing.get_args(schema)
        if not isinstance(node, yaml.SequenceNode):
            _fail(filename, lines, path, "expected a list")
        for i, item in enumerate(node.value):
            _check_node(item, item_type, f"{path}[{i}]", filename, lines)
        return
    if schema in _SCALARS:
        if not isinstance(node, yaml.ScalarNode):
            _fail(filename, lines, path, f"expected {_SCALARS[schema]}")
        value = yaml.safe_load(yaml.serialize(node))
        ok = {
            float: isinstance(value, (int, float)) and not isinstance(value, bool),
            int: isinstance(value, int) and not isinstance(value, bool),
            str: isinstance(value, str),
            bool: isinstance(value, bool),
        }[schema]
        if not ok:
            _fail(filename, lines, path, f"expected {_SCALARS[schema]}, got {node.value!r}")
        return
    raise TypeError(f"scene schema type {schema!r} at {path} is not supported")


def _validate(scene: Scene, filename: str, lines: dict[str, int], base_dir: Path | None) -> None:
    def fail(field_path: str, message: str) -> typing.NoReturn:
        _fail(filename, lines, field_path, message)

    def positive(value: float, field_path: str) -> None:
        if not (math.isfinite(value) and value > 0.0):
            fail(field_path, f"must be a positive number, got {value}")

    def xy(value: list[float], field_path: str) -> None:
        if len(value) != 2 or not all(math.isfinite(v) for v in value):
            fail(field_path, f"expected [x, y] (2 finite numbers), got {value}")

    def rgba(value: list[float], field_path: str) -> None:
        if len(value) != 4 or not all(0.0 <= v <= 1.0 for v in value):
            fail(field_path, f"expected [r, g, b, a] with each in [0, 1], got {value}")

    def drive(segments: list[DriveSegment], field_path: str) -> None:
        for i, seg in enumerate(segments):
            positive(seg.duration_s, f"{field_path}[{i}].duration_s")

    def marker(placement: MarkerPlacement, field_path: str) -> None:
        spec = placement.marker
        if placement.placement not in ("back", "chest"):
            fail(f"{field_path}.placement",
                 f"must be 'back' or 'chest', got {placement.placement!r}")
        positive(placement.height_m, f"{field_path}.height_m")
        positive(spec.size_m, f"{field_path}.marker.size_m")
        if spec.template_image:
            image_path = Path(spec.template_image)
            if not image_path.is_absolute() and base_dir is not None:
                image_path = base_dir / image_path
            if not image_path.is_file():
                fail(f"{field_path}.marker.template_image", f"no such image file: {image_path}")
            spec.template_image = str(image_path.resolve())
        try:
            spec.validate()
        except (ValueError, FileNotFoundError) as error:
            fail(f"{field_path}.marker", str(error))

    def person(p: PersonSpec, field_path: str) -> None:
        if len(p.path.waypoints_m) < 2:
            fail(f"{field_path}.path.waypoints_m", "a path needs at least 2 points")
        for i, w in enumerate(p.path.waypoints_m):
            xy(w, f"{field_path}.path.waypoints_m[{i}]")
        if len({tuple(w) for w in p.path.waypoints_m}) < 2:
            fail(f"{field_path}.path.waypoints_m", "a path needs at least 2 distinct points")
        positive(p.path.speed_mps, f"{field_path}.path.speed_mps")
        if p.path.start_time_s < 0 or p.path.turn_time_s < 0:
            fail(f"{field_path}.path", "start_time_s and turn_time_s must be >= 0")
        positive(p.height_m, f"{field_path}.height_m")
        positive(p.radius_m, f"{field_path}.radius_m")
        rgba(p.shirt_rgba, f"{field_path}.shirt_rgba")
        if p.marker is not None:
            marker(p.marker, f"{field_path}.marker")

    positive(scene.duration_s, "duration_s")
    positive(scene.time_step_s, "time_step_s")
    if scene.seed < 0:
        fail("seed", f"must be >= 0, got {scene.seed}")
    r = scene.robot
    xy(r.start_xy_m, "robot.start_xy_m")
    drive(r.drive, "robot.drive")
    for name in ("max_speed_mps", "max_omega_radps", "max_accel_mps2",
                 "max_angular_accel_radps2", "max_lateral_accel_mps2", "wheel_damping_Nms"):
        positive(getattr(r, name), f"robot.{name}")
    names: set[str] = {"robot"}

    def unique(name: str, field_path: str) -> None:
        if not name or not name.replace("_", "").isalnum():
            fail(field_path, f"names must be non-empty letters, digits or '_', got {name!r}")
        if name in names:
            fail(field_path, f"the name {name!r} is used twice")
        names.add(name)

    if scene.target is not None:
        unique(scene.target.name, "target.name")
        person(scene.target, "target")
        if scene.target.marker is None and scene.leader is None:
            fail("target.marker", "the target must wear a marker")
    for i, p in enumerate(scene.passers_by):
        unique(p.name, f"passers_by[{i}].name")
        person(p, f"passers_by[{i}]")
    if scene.leader is not None:
        unique(scene.leader.name, "leader.name")
        xy(scene.leader.start_xy_m, "leader.start_xy_m")
        drive(scene.leader.drive, "leader.drive")
        marker(scene.leader.marker, "leader.marker")
    sizes = {"box": 3, "cylinder": 2, "sphere": 1}
    for i, ob in enumerate(scene.obstacles):
        here = f"obstacles[{i}]"
        unique(ob.name, f"{here}.name")
        if ob.shape not in sizes:
            fail(f"{here}.shape", f"must be one of box, cylinder, sphere, got {ob.shape!r}")
        if len(ob.size_m) != sizes[ob.shape]:
            fail(f"{here}.size_m", f"a {ob.shape} needs {sizes[ob.shape]} sizes, got {ob.size_m}")
        for j, s in enumerate(ob.size_m):
            positive(s, f"{here}.size_m[{j}]")
        xy(ob.xy_m, f"{here}.xy_m")
        rgba(ob.rgba, f"{here}.rgba")
    if scene.follow.detector.rate_hz > 1.0 / scene.time_step_s / 4.0:
        fail("follow.detector.rate_hz", f"must be at most a quarter of the plant rate "
             f"({1.0 / scene.time_step_s / 4.0:g} Hz): detector, tracker, planner and "
             f"controller run one plant step apart, got {scene.follow.detector.rate_hz}")
    for stage in ("camera", "detector", "tracker", "lidar", "vfh", "controller"):
        try:
            getattr(scene.follow, stage).validate()
        except ValueError as error:
            fail(f"follow.{stage}", str(error))


def scene_to_yaml(scene: Scene) -> str:
    """The resolved scene as YAML (what a run actually used)."""
    from pydrake.common.yaml import yaml_dump_typed

    return yaml_dump_typed(scene)
