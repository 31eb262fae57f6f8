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
"""

import dataclasses
import math
import types
import typing
from pathlib import Path

import yaml

from follower.errors import UserError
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

MAX_SCENE_BYTES = 2 * 1024 * 1024
"""Largest scene file [bytes] (2 MiB: ~80 000 timed samples; a file this size loads in
seconds, PyYAML reads ~1 MB/s)."""
MAX_SCENE_NODES = 200_000
"""Most YAML nodes a scene may have once its aliases and merge keys are expanded (what the
loader builds; a "billion laughs" file is a few lines of aliases)."""
MAX_SCENE_DEPTH = 32
"""Deepest nesting of mappings and sequences (the schema's deepest field is 7 levels)."""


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
                known = ", ".join(f for f in fields if f"{path}.{f}" not in DERIVED_FIELDS)
                _fail(filename, lines, child,
                      f"unknown field of {schema.__name__} (known: {known})")
            if child in DERIVED_FIELDS:
                _fail(filename, lines, child, f"is not set in a scene: the diagram derives "
                      f"it from {DERIVED_FIELDS[child]}")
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
        if not (math.isfinite(placement.yaw_deg) and abs(placement.yaw_deg) <= 90.0):
            fail(f"{field_path}.yaw_deg", f"must be in [-90, 90], got {placement.yaw_deg}")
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
        path, here, default = p.path, f"{field_path}.path", PathSpec()
        if path.waypoints_m and path.samples_txy:
            fail(here, "give waypoints_m (walked at speed_mps) or samples_txy (timed), not both")
        if not path.waypoints_m and not path.samples_txy:
            fail(here, "a path needs waypoints_m (at least 2 points) or samples_txy "
                 "(at least 2 samples [t_s, x_m, y_m])")
        if path.samples_txy:
            for name in ("speed_mps", "start_time_s", "turn_time_s"):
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
            if samples[0][0] < 0:
                fail(f"{here}.samples_txy[0]", f"times must be >= 0, got {samples[0][0]}")
            for i in range(1, len(samples)):
                (t0, x0, y0), (t1, x1, y1) = samples[i - 1], samples[i]
                if not t1 > t0:
                    fail(f"{here}.samples_txy[{i}]",
                         f"times must increase strictly, got {t1} s after {t0} s")
                speed = math.hypot(x1 - x0, y1 - y0) / (t1 - t0)  # [m/s]
                if speed > PathSpec.HUMAN_MAX_SPEED_MPS:
                    fail(f"{here}.samples_txy[{i}]",
                         f"{speed:.3g} m/s from the sample before is faster than a person "
                         f"walks (at most {PathSpec.HUMAN_MAX_SPEED_MPS:g} m/s)")
            positive(path.max_turn_rate_degps, f"{here}.max_turn_rate_degps")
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
