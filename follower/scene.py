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

The work is bounded whatever the input: a file is UTF-8 of at most :data:`MAX_SCENE_BYTES`,
composed by PyYAML (what Drake's loader uses) under :data:`MAX_SCENE_DEPTH` and
:data:`MAX_SCENE_NODES` (aliases and merge keys counted as what they expand to), and each
node is checked against the schema once. Scalars are accepted exactly as Drake's
``yaml_load_typed`` converts them (:func:`drake_scalar`); then every number must be finite
and within its range: the scene's own here (:data:`SCENE_RANGES` and the tables below it,
:data:`SCENE_EXTENT_M`), the stages' in the ``validate()`` of their params classes
(:mod:`follower.ranges`). A solid obstacle on the robot's start is a bad scene
(:func:`obstacle_on_start`).
"""

import dataclasses
import math
import types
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


def decode_scene(data: bytes, filename: str) -> str:
    """The text of a scene file's bytes: UTF-8 (with or without a byte-order mark).

    Raises:
        UserError: binary data (a NUL byte), UTF-16/32, or bytes that are not UTF-8 (e.g.
            Latin-1), naming the line of the first bad byte.
    """
    def line_of(offset: int) -> int:
        return data[:offset].count(b"\n") + 1

    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise UserError(f"{filename}:1: the scene file is UTF-16 or UTF-32 text: save it as "
                        "UTF-8")
    if b"\x00" in data:
        line = line_of(data.index(b"\x00"))
        raise UserError(f"{filename}:{line}: a binary file (NUL byte), not a YAML scene")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        bad = data[error.start]
        raise UserError(f"{filename}:{line_of(error.start)}: not UTF-8 text (byte 0x{bad:02x}): "
                        "save the scene as UTF-8") from None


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


class _LimitExceeded(Exception):
    def __init__(self, mark, message: str):
        super().__init__(message)
        self.mark, self.message = mark, message


class _BoundedLoader(yaml.SafeLoader):
    """PyYAML's SafeLoader (what Drake's ``yaml_load_typed`` parses with) composing nodes
    under :data:`MAX_SCENE_DEPTH` and :data:`MAX_SCENE_NODES`.

    Each node counts once, and an alias counts as the whole subtree it names (a merge key
    ``<<: *anchor`` too), so the count is the size of what the loader will build; the
    sizes of anchored subtrees are remembered, so counting costs one pass over the text.
    """

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0
        self._expanded = 0
        self._subtree_size: dict[int, int] = {}

    def _count(self, nodes: int, mark) -> None:
        self._expanded += nodes
        if self._expanded > MAX_SCENE_NODES:
            raise _LimitExceeded(mark, f"aliases expand the scene to more than "
                                 f"{MAX_SCENE_NODES} YAML nodes")

    def compose_node(self, parent, index):
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent):
            node = self.anchors.get(event.anchor)
            if node is not None:
                self._count(self._subtree_size.get(id(node), 1), event.start_mark)
            return super().compose_node(parent, index)
        self._depth += 1
        if self._depth > MAX_SCENE_DEPTH:
            raise _LimitExceeded(event.start_mark, f"mappings and lists nested deeper than "
                                 f"{MAX_SCENE_DEPTH} levels")
        before = self._expanded
        self._count(1, event.start_mark)
        node = super().compose_node(parent, index)
        self._depth -= 1
        self._subtree_size[id(node)] = self._expanded - before
        return node


def _check_depth(text: str, filename: str) -> None:
    """Rejects nesting deeper than :data:`MAX_SCENE_DEPTH` with libyaml's C parser before
    PyYAML's own scanner sees it (that one costs O(depth) per token in deep flow nesting:
    seconds for 5000 brackets). A syntax error here is left to :func:`_compose` to report."""
    if not getattr(yaml, "__with_libyaml__", False):
        return
    depth = 0
    opening = (yaml.MappingStartEvent, yaml.SequenceStartEvent)
    closing = (yaml.MappingEndEvent, yaml.SequenceEndEvent)
    try:
        for event in yaml.parse(text, Loader=yaml.CSafeLoader):
            if isinstance(event, opening):
                depth += 1
                if depth > MAX_SCENE_DEPTH:
                    raise UserError(f"{_where(filename, event.start_mark.line + 1)}: mappings "
                                    f"and lists nested deeper than {MAX_SCENE_DEPTH} levels")
            elif isinstance(event, closing):
                depth -= 1
    except yaml.YAMLError:
        return


def _compose(text: str, filename: str):
    """The YAML node graph of ``text`` (None for an empty document), within the limits."""
    _check_depth(text, filename)
    loader = None
    try:
        loader = _BoundedLoader(text)  # checks that every character is printable
        return loader.get_single_node()
    except _LimitExceeded as error:
        raise UserError(f"{_where(filename, error.mark.line + 1)}: {error.message}") from None
    except yaml.reader.ReaderError as error:  # a control character
        line = text[:error.position].count("\n") + 1
        raise UserError(f"{_where(filename, line)}: YAML syntax error: character "
                        f"#x{error.character:04x} is not allowed in YAML") from None
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        line = mark.line + 1 if mark is not None else None
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        raise UserError(f"{_where(filename, line)}: YAML syntax error: {problem}") from None
    finally:
        if loader is not None:
            loader.dispose()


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
_CONSTRUCTOR = yaml.constructor.SafeConstructor()
_STANDARD_TAG = "tag:yaml.org,2002:"
MAX_INTEGER = 2**53
"""Largest integer magnitude in a scene (exact as a float); each field has its own range."""


def drake_scalar(value, schema):
    """``value`` (as PyYAML's SafeLoader reads a plain scalar) as Drake's
    ``yaml_load_typed`` converts it into a field of type ``schema``, or None if Drake
    rejects it (mirrors ``pydrake.common.yaml._convert_yaml_primitive_to_schema_type``).

    So a scene accepts exactly what Drake accepts: besides YAML 1.1 numbers, strings that
    Python's ``float()`` / ``int()`` read (``1e-2``, ``2.0e1``, ``'12.5'``: YAML 1.2 numbers),
    whole floats into integers (``7.0``), and only ``true`` / ``false`` spelled out as strings
    into booleans. Whether the number is finite and in range is checked afterwards.
    """
    kind = type(value)
    if kind is schema:
        return value
    if kind is int and schema is float:
        return float(value) if abs(value) <= MAX_INTEGER else None
    if kind is float and schema is int:
        return int(value) if value.is_integer() else None
    if kind is str and schema in (float, int):
        try:
            return schema(value)
        except ValueError:
            return None
    if kind is str and schema is bool:
        return {"true": True, "false": False}.get(value)
    return None


def _check_node(node, schema, path: str, filename: str, lines: dict[str, int],
                done: set) -> None:
    """Checks a composed YAML node against a type from the schema; records field lines.

    Every (node, schema) pair is checked once (``done``): an alias or a merge key naming a
    node already checked costs nothing, so the work is linear in the file, however the
    aliases nest. (Pairs under a derived field's parents also key on the path, whose
    derived fields differ.)
    """
    lines[path] = node.start_mark.line + 1
    key = (id(node), schema, path if any(d.startswith(path) for d in DERIVED_FIELDS) else None)
    if key in done:
        return
    done.add(key)
    origin = typing.get_origin(schema)
    if origin in (typing.Union, types.UnionType):
        options = [a for a in typing.get_args(schema) if a is not type(None)]
        if isinstance(node, yaml.ScalarNode) and node.tag.endswith(":null"):
            return
        return _check_node(node, options[0], path, filename, lines, done)
    if not node.tag.startswith(_STANDARD_TAG):
        _fail(filename, lines, path or "<top>", f"YAML tags such as {node.tag!r} are not used "
              "in scenes")
    if dataclasses.is_dataclass(schema):
        if not isinstance(node, yaml.MappingNode):
            _fail(filename, lines, path or "<top>",
                  f"expected a mapping of {schema.__name__} fields")
        fields = {f.name: f for f in dataclasses.fields(schema)}
        hints = typing.get_type_hints(schema)
        for key_node, value_node in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":  # `<<: *anchor` (scene variants)
                merged = value_node.value if isinstance(value_node, yaml.SequenceNode) \
                    else [value_node]
                for m in merged:
                    _check_node(m, schema, path, filename, lines, done)
                continue
            if not isinstance(key_node, yaml.ScalarNode):
                _fail(filename, lines, path or "<top>", "a field name must be a plain word")
            key = key_node.value
            child = f"{path}.{key}" if path else key
            lines[child] = key_node.start_mark.line + 1
            if key not in fields:
                known = ", ".join(f for f in fields if f"{path}.{f}" not in DERIVED_FIELDS)
                _fail(filename, lines, child,
                      f"unknown field of {schema.__name__} (known: {known})")
            if child in DERIVED_FIELDS:
                _fail(filename, lines, child, f"is not set in a scene: the diagram derives "
                      f"it from {DERIVED_FIELDS[child]}")
            _check_node(value_node, hints[key], child, filename, lines, done)
        return
    if origin is list:
        (item_type,) = typing.get_args(schema)
        if not isinstance(node, yaml.SequenceNode):
            _fail(filename, lines, path, "expected a list")
        for i, item in enumerate(node.value):
            _check_node(item, item_type, f"{path}[{i}]", filename, lines, done)
        return
    if schema in _SCALARS:
        if not isinstance(node, yaml.ScalarNode):
            _fail(filename, lines, path, f"expected {_SCALARS[schema]}")
        try:
            value = _CONSTRUCTOR.construct_object(node)
        except (yaml.YAMLError, ValueError, OverflowError):
            value = None
        converted = drake_scalar(value, schema) if value is not None else None
        if converted is None:
            _fail(filename, lines, path, f"expected {_SCALARS[schema]}, got {node.value!r}")
        if schema is int and abs(converted) > MAX_INTEGER:
            _fail(filename, lines, path, f"{node.value} is out of range for an integer")
        return
    raise TypeError(f"scene schema type {schema!r} at {path} is not supported")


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
