"""Loading scenes: a YAML file checked, loaded and validated into a :class:`Scene`.

A scene file holds one :class:`~follower.scene_spec.Scene` (the schema lives in
:mod:`follower.scene_spec`; its names are re-exported here). It is checked against the
dataclass schema node by node (so an error names the file, the line and the dotted field),
loaded with :func:`pydrake.common.yaml.yaml_load_typed`, then validated for values (sizes,
paths, files). Every problem raises :class:`follower.errors.UserError` with a one-line
message such as::

    scenes/bad.yaml:12: passers_by[0].path.waypoints_m: a path needs at least 2 points

Fields the diagram derives (:data:`~follower.scene_spec.DERIVED_FIELDS`) are rejected, and
:func:`scene_to_yaml` leaves them out, so a written scene loads again.

The work is bounded whatever the input (:mod:`follower.scene_yaml` reads the text: UTF-8 of
at most :data:`MAX_SCENE_BYTES`, composed under :data:`MAX_SCENE_DEPTH` and
:data:`MAX_SCENE_NODES`, each node checked against the schema once, scalars read exactly as
Drake's ``yaml_load_typed`` converts them); then every number must be finite
and within its range: the scene's own here (:data:`SCENE_RANGES` and the tables below it,
:data:`SCENE_EXTENT_M`), the stages' in the ``validate()`` of their params classes
(:mod:`follower.ranges`). A solid obstacle on the robot's start is a bad scene
(:func:`obstacle_on_start`).
"""

import dataclasses
import math
import typing
from pathlib import Path

import yaml

from follower.errors import UserError
from follower.markers import load_template
from follower.ranges import Range
from follower.scene_spec import (  # noqa: F401  (re-exported: the scene's schema)
    DERIVED_FIELDS,
    DriveSegment,
    DriveSettings,
    FaultsSpec,
    FollowSettings,
    LeaderSpec,
    MarkerPlacement,
    ObstacleSpec,
    OdometrySettings,
    PathSpec,
    PersonSpec,
    RobotSpec,
    Scene,
    VariationSpec,
)
from follower.scene_yaml import (  # noqa: F401  (the limits are part of the API)
    MAX_SCENE_BYTES,
    MAX_SCENE_DEPTH,
    MAX_SCENE_NODES,
    _check_node,
    _compose,
    _fail,
    _where,
    decode_scene,
    drake_scalar,
)


def load_scene(path: str | Path) -> Scene:
    """Loads, checks and validates a scene file.

    A scene file is UTF-8 text (a byte-order mark is allowed) of at most
    :data:`MAX_SCENE_BYTES`; an empty file is an error (``{}`` is the default scene).
    Relative ``template_image`` paths are resolved against the scene file's folder.

    Raises:
        UserError: one line naming the file, the line where known, and the field.
    """
    path = Path(path)
    try:
        with path.open("rb") as stream:
            data = stream.read(MAX_SCENE_BYTES + 1)
    except OSError as error:
        raise UserError(f"{path}: cannot read scene file: {error.strerror}") from None
    if len(data) > MAX_SCENE_BYTES:
        raise UserError(f"{path}: the scene file is larger than {MAX_SCENE_BYTES} bytes")
    return load_scene_text(decode_scene(data, str(path)), filename=str(path),
                           base_dir=path.parent)


def load_scene_text(text: str, *, filename: str = "<scene>", base_dir: Path | None = None) -> Scene:
    """:func:`load_scene` on a string (``filename`` is used in messages)."""
    from pydrake.common.yaml import yaml_load_typed

    if len(text) > MAX_SCENE_BYTES:
        raise UserError(f"{filename}: the scene is larger than {MAX_SCENE_BYTES} characters")
    root = _compose(text, filename)
    if root is None or isinstance(root, yaml.ScalarNode) and root.tag.endswith(":null") \
            and not root.value:
        raise UserError(f"{filename}: empty scene file (write `{{}}` for the default scene)")
    lines: dict[str, int] = {}
    _check_node(root, Scene, "", filename, lines, set())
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


SCENE_EXTENT_M = 1000.0
"""Every position in a scene (starts, waypoints, samples, obstacles) lies within this of the
scene origin in x and y [m]."""

SCENE_RANGES = {
    "seed": Range(0, 2**32 - 1, integer=True),
    "duration_s": Range(0.01, 3600.0),
    "time_step_s": Range(0.001, 0.02),
}
"""Ranges of the scene's own numbers; the stages' parameters have theirs in the
``validate()`` of their params class (:mod:`follower.ranges`)."""

ROBOT_RANGES = {
    "start_yaw_deg": Range(-360.0, 360.0),
    "max_speed_mps": Range(0.01, 10.0),
    "max_omega_radps": Range(0.01, 20.0),
    "max_accel_mps2": Range(0.01, 20.0),
    "max_decel_mps2": Range(0.01, 20.0),
    "max_angular_accel_radps2": Range(0.01, 100.0),
    "max_lateral_accel_mps2": Range(0.01, 20.0),
    "wheel_damping_Nms": Range(0.1, 5000.0),
}
DRIVE_SEGMENT_RANGES = {
    "duration_s": Range(0.01, 3600.0),
    "v_mps": Range(-10.0, 10.0),
    "omega_radps": Range(-20.0, 20.0),
}
PERSON_RANGES = {
    "height_m": Range(0.5, 2.5),
    "radius_m": Range(0.05, 1.0),
}
PATH_RANGES = {
    "speed_mps": Range(0.05, PathSpec.HUMAN_MAX_SPEED_MPS),
    "start_time_s": Range(0.0, 3600.0),
    "turn_time_s": Range(0.0, 10.0),
    "stop_decel_mps2": Range(0.0, 20.0),
    "max_turn_rate_degps": Range(1.0, 3600.0),
}
MARKER_RANGES = {
    "height_m": Range(0.05, 3.0),
    "yaw_deg": Range(-90.0, 90.0),
}
MARKER_SPEC_RANGES = {
    "size_m": Range(0.01, 1.0),
    "quiet_zone_m": Range(0.0, 0.5),
}
OBSTACLE_RANGES = {
    "size_m": Range(0.01, 100.0),
    "z_m": Range(-100.0, 100.0),
    "yaw_deg": Range(-360.0, 360.0),
}
TIME_RESOLUTION_S = 1e-3
"""Times in a scene that differ (a path's start after 0, consecutive samples) differ by at
least this [s]: the walkers' knots need distinct times (a start 1e-219 s after 0 broke
the build)."""
NAN_MEANS_DEFAULT = ("z_m",)
"""Fields whose NaN is a value (``ObstacleSpec.z_m``: resting on the ground)."""


def _check_finite(obj, path: str, fail) -> None:
    """Every float in the loaded scene is finite (NaN only where it means the default)."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        here = f"{path}.{f.name}" if path else f.name
        if dataclasses.is_dataclass(value):
            _check_finite(value, here, fail)
        elif isinstance(value, float):
            if not math.isfinite(value) and not (math.isnan(value)
                                                 and f.name in NAN_MEANS_DEFAULT):
                fail(here, f"must be a finite number, got {value}")
        elif isinstance(value, list):
            _check_finite_items(value, here, fail)


def _check_finite_items(items: list, path: str, fail) -> None:
    for i, item in enumerate(items):
        if dataclasses.is_dataclass(item):
            _check_finite(item, f"{path}[{i}]", fail)
        elif isinstance(item, list):
            _check_finite_items(item, f"{path}[{i}]", fail)
        elif isinstance(item, float) and not math.isfinite(item):
            fail(f"{path}[{i}]", f"must be a finite number, got {item}")


def _box_reaches(half_x: float, half_y: float, yaw_rad: float, dx: float, dy: float) -> float:
    """Distance from the point (dx, dy) to a box of half sides (half_x, half_y) at the
    origin turned by ``yaw_rad`` (0 inside)."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    local_x, local_y = c * dx + s * dy, -s * dx + c * dy
    return math.hypot(max(abs(local_x) - half_x, 0.0), max(abs(local_y) - half_y, 0.0))


def obstacle_on_start(scene: Scene, ob: ObstacleSpec) -> bool:
    """True if a solid obstacle overlaps the robot where it starts: its footprint (the
    circle of the model's ``footprint_radius_m``) seen from above, up to the camera's
    height (the mast's top)."""
    from follower.world.robot_model import model_geometry

    if not ob.solid:
        return False
    geometry = model_geometry()
    radius, top = geometry.footprint_radius_m, geometry.camera_xyz_B_m[2]
    half_height = (ob.size_m[2] / 2.0 if ob.shape == "box" else
                   ob.size_m[1] / 2.0 if ob.shape == "cylinder" else ob.size_m[0])
    z = ob.centre_z_m()
    if z - half_height >= top or z + half_height <= 0.0:
        return False
    dx = scene.robot.start_xy_m[0] - ob.xy_m[0]
    dy = scene.robot.start_xy_m[1] - ob.xy_m[1]
    if ob.shape == "box":
        gap = _box_reaches(ob.size_m[0] / 2.0, ob.size_m[1] / 2.0, math.radians(ob.yaw_deg),
                           dx, dy)
    else:
        gap = math.hypot(dx, dy) - ob.size_m[0]
    return gap < radius


def _validate(scene: Scene, filename: str, lines: dict[str, int], base_dir: Path | None) -> None:
    def fail(field_path: str, message: str) -> typing.NoReturn:
        _fail(filename, lines, field_path, message)

    def ranges(obj, table: dict[str, Range], field_path: str) -> None:
        for name, allowed in table.items():
            value = getattr(obj, name)
            here = f"{field_path}.{name}" if field_path else name
            if name in NAN_MEANS_DEFAULT and isinstance(value, float) and math.isnan(value):
                continue
            for i, item in enumerate(value) if isinstance(value, list) else [(None, value)]:
                if not allowed.contains(item):
                    fail(here if i is None else f"{here}[{i}]", f"must be {allowed}, got {item}")

    def xy(value: list[float], field_path: str) -> None:
        if len(value) != 2 or not all(math.isfinite(v) for v in value):
            fail(field_path, f"expected [x, y] (2 finite numbers), got {value}")
        if max(abs(v) for v in value) > SCENE_EXTENT_M:
            fail(field_path, f"must lie within {SCENE_EXTENT_M:g} m of the scene origin in x "
                 f"and y, got {value}")

    def rgba(value: list[float], field_path: str) -> None:
        if len(value) != 4 or not all(0.0 <= v <= 1.0 for v in value):
            fail(field_path, f"expected [r, g, b, a] with each in [0, 1], got {value}")

    def drive(segments: list[DriveSegment], field_path: str) -> None:
        for i, seg in enumerate(segments):
            ranges(seg, DRIVE_SEGMENT_RANGES, f"{field_path}[{i}]")

    def marker(placement: MarkerPlacement, field_path: str) -> None:
        spec = placement.marker
        if placement.placement not in ("back", "chest"):
            fail(f"{field_path}.placement",
                 f"must be 'back' or 'chest', got {placement.placement!r}")
        ranges(placement, MARKER_RANGES, field_path)
        ranges(spec, MARKER_SPEC_RANGES, f"{field_path}.marker")
        if spec.template_image:
            image_path = Path(spec.template_image)
            if not image_path.is_absolute() and base_dir is not None:
                image_path = base_dir / image_path
            if not image_path.is_file():
                fail(f"{field_path}.marker.template_image", f"no such image file: {image_path}")
            spec.template_image = str(image_path.resolve())
        try:
            spec.validate()
            if spec.template_image:  # readable, square, with contrast: what the run needs
                from follower.perception.correlation import CorrelationDetector

                CorrelationDetector(load_template(spec.template_image))
        except (ValueError, FileNotFoundError) as error:
            fail(f"{field_path}.marker", str(error))

    def person(p: PersonSpec, field_path: str) -> None:
        path, here, default = p.path, f"{field_path}.path", PathSpec()
        if path.waypoints_m and path.samples_txy:
            fail(here, "give waypoints_m (walked at speed_mps) or samples_txy (timed), not both")
        if not path.waypoints_m and not path.samples_txy:
            fail(here, "a path needs waypoints_m (at least 2 points) or samples_txy "
                 "(at least 2 samples [t_s, x_m, y_m])")
        if path.samples_txy:
            for name in ("speed_mps", "start_time_s", "turn_time_s", "stop_decel_mps2"):
                if getattr(path, name) != getattr(default, name):
                    fail(f"{here}.{name}", "is for waypoints_m paths: samples_txy carry "
                         "their own times")
            samples = path.samples_txy
            if len(samples) < 2:
                fail(f"{here}.samples_txy", "a timed path needs at least 2 samples")
            for i, row in enumerate(samples):
                if len(row) != 3 or not all(math.isfinite(v) for v in row):
                    fail(f"{here}.samples_txy[{i}]",
                         f"expected [t_s, x_m, y_m] (3 finite numbers), got {row}")
                if not 0.0 <= row[0] <= SCENE_RANGES["duration_s"].high:
                    fail(f"{here}.samples_txy[{i}]", f"times must be >= 0 and at most "
                         f"{SCENE_RANGES['duration_s'].high:g} s, got {row[0]}")
                xy(row[1:], f"{here}.samples_txy[{i}]")
            for i in range(1, len(samples)):
                (t0, x0, y0), (t1, x1, y1) = samples[i - 1], samples[i]
                if not t1 > t0:
                    fail(f"{here}.samples_txy[{i}]",
                         f"times must increase strictly, got {t1} s after {t0} s")
                if t1 - t0 < TIME_RESOLUTION_S:
                    fail(f"{here}.samples_txy[{i}]", f"times must increase by at least "
                         f"{TIME_RESOLUTION_S * 1e3:g} ms, got {t1} s after {t0} s")
                speed = math.hypot(x1 - x0, y1 - y0) / (t1 - t0)  # [m/s]
                if speed > PathSpec.HUMAN_MAX_SPEED_MPS:
                    fail(f"{here}.samples_txy[{i}]",
                         f"{speed:.3g} m/s from the sample before is faster than a person "
                         f"walks (at most {PathSpec.HUMAN_MAX_SPEED_MPS:g} m/s)")
            ranges(path, {"max_turn_rate_degps": PATH_RANGES["max_turn_rate_degps"]}, here)
        else:
            if path.max_turn_rate_degps != default.max_turn_rate_degps:
                fail(f"{here}.max_turn_rate_degps",
                     "is for samples_txy paths (waypoints_m paths turn over turn_time_s)")
            if len(p.path.waypoints_m) < 2:
                fail(f"{field_path}.path.waypoints_m", "a path needs at least 2 points")
            for i, w in enumerate(p.path.waypoints_m):
                xy(w, f"{field_path}.path.waypoints_m[{i}]")
            if len({tuple(w) for w in p.path.waypoints_m}) < 2:
                fail(f"{field_path}.path.waypoints_m", "a path needs at least 2 distinct points")
            ranges(path, {k: v for k, v in PATH_RANGES.items() if k != "max_turn_rate_degps"},
                   here)
            if 0.0 < path.start_time_s < TIME_RESOLUTION_S:
                fail(f"{here}.start_time_s", f"must be 0 or at least {TIME_RESOLUTION_S:g} s, "
                     f"got {path.start_time_s}")
        ranges(p, PERSON_RANGES, field_path)
        rgba(p.shirt_rgba, f"{field_path}.shirt_rgba")
        if p.marker is not None:
            marker(p.marker, f"{field_path}.marker")

    _check_finite(scene, "", fail)
    ranges(scene, SCENE_RANGES, "")
    r = scene.robot
    xy(r.start_xy_m, "robot.start_xy_m")
    ranges(r, ROBOT_RANGES, "robot")
    drive(r.drive, "robot.drive")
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
        ranges(scene.leader, {"start_yaw_deg": ROBOT_RANGES["start_yaw_deg"]}, "leader")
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
            if not s > 0.0:
                fail(f"{here}.size_m[{j}]", f"must be a positive number, got {s}")
        ranges(ob, OBSTACLE_RANGES, here)
        xy(ob.xy_m, f"{here}.xy_m")
        rgba(ob.rgba, f"{here}.rgba")
        if obstacle_on_start(scene, ob):
            fail(here, f"the solid {ob.shape} {ob.name!r} overlaps the robot's start at "
                 f"{r.start_xy_m} (footprint radius "
                 f"{_footprint_radius_m():.2f} m): move it, or make it foliage (solid: false)")
    if scene.follow.detector.rate_hz > 1.0 / scene.time_step_s / 4.0:
        fail("follow.detector.rate_hz", f"must be at most a quarter of the plant rate "
             f"({1.0 / scene.time_step_s / 4.0:g} Hz): detector, tracker, planner and "
             f"controller run one plant step apart, got {scene.follow.detector.rate_hz}")
    for name, block in (("variation", scene.variation), ("faults", scene.faults)):
        if block is not None:
            try:
                block.validate()
            except ValueError as error:
                fail(name, str(error))
    for stage in ("camera", "detector", "tracker", "lidar", "lidar_people", "vfh", "controller",
                  "safety", "odometry", "drive"):
        try:
            getattr(scene.follow, stage).validate()
        except ValueError as error:
            fail(f"follow.{stage}", str(error))


def _footprint_radius_m() -> float:
    from follower.world.robot_model import model_geometry

    return model_geometry().footprint_radius_m


def scene_to_yaml(scene: Scene) -> str:
    """The resolved scene as YAML (what a run used), without the derived fields: it loads
    again with :func:`load_scene` and gives the same run."""
    from pydrake.common.yaml import yaml_dump_typed

    data = yaml.safe_load(yaml_dump_typed(scene))
    if scene.variation is None:  # the dump leaves out None, whose default is the defaults
        data["variation"] = None
    for dotted in DERIVED_FIELDS:
        *parents, leaf = dotted.split(".")
        node = data
        for key in parents:
            node = node.get(key, {}) if isinstance(node, dict) else {}
        if isinstance(node, dict):
            node.pop(leaf, None)
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)
