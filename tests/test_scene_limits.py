"""The scene loader's classes of bad input (issue 9): each gives one located line, fast.

Bounded work (every YAML node walked once; size, nesting and alias-expansion limits),
encodings, YAML numbers as Drake reads them, non-finite and huge values, a sane range for
every numeric field (checked for every field of the schema), and bad scenes that only failed
while the diagram was built.
"""

import copy
import dataclasses
import math
import time
import types
import typing

import cv2
import numpy as np
import pytest
import yaml

from follower.errors import UserError
from follower.scene import (
    DERIVED_FIELDS,
    MAX_SCENE_BYTES,
    MAX_SCENE_DEPTH,
    MAX_SCENE_NODES,
    Scene,
    load_scene,
    load_scene_text,
)

PERSON = {"name": "p", "path": {"waypoints_m": [[2.0, 3.0], [4.0, 3.0]]}}


def user_error(text: str, filename: str = "s.yaml") -> str:
    """The one-line message of the UserError that loading ``text`` raises."""
    with pytest.raises(UserError) as caught:
        load_scene_text(text, filename=filename)
    message = str(caught.value)
    assert "\n" not in message and message.startswith(filename), message
    return message


def merge_chain(depth: int, fan: int = 9) -> str:
    """Passers-by each merging ``fan`` copies of the one before: 9**depth merged entries."""
    lines = ["passers_by:", "  - &m0 {name: a, path: {waypoints_m: [[0, 5], [1, 5]]}}"]
    for d in range(1, depth + 1):
        refs = ", ".join([f"*m{d - 1}"] * fan)
        lines.append(f"  - &m{d} {{<<: [{refs}], name: b{d}}}")
    return "\n".join(lines) + "\n"


# --- 1. bounded work -------------------------------------------------------------------------

def test_nested_merge_keys_are_walked_once():
    """Depth 4 took 6.7 s (9**4 walks of the innermost node), depth 5 26 s."""
    start = time.perf_counter()
    scene = load_scene_text(merge_chain(4), filename="m.yaml")
    assert time.perf_counter() - start < 2.0
    assert [p.name for p in scene.passers_by] == ["a", "b1", "b2", "b3", "b4"]


def test_merge_keys_that_expand_too_far_are_rejected_quickly():
    start = time.perf_counter()
    message = user_error(merge_chain(7), "m.yaml")
    assert time.perf_counter() - start < 2.0
    assert "aliases expand" in message and f"{MAX_SCENE_NODES}" in message


def test_an_alias_bomb_is_rejected_with_its_line():
    lines = ["a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    for k in range(1, 9):
        lines.append(f"a{k}: &a{k} [{', '.join([f'*a{k - 1}'] * 10)}]")
    message = user_error("\n".join(lines) + "\n")
    assert message.startswith("s.yaml:") and "aliases expand" in message


def test_deep_nesting_is_a_located_error_not_a_recursion_error():
    message = user_error("robot: " + "[" * 5000 + "]" * 5000 + "\n")
    assert message.startswith("s.yaml:1: ") and f"deeper than {MAX_SCENE_DEPTH}" in message


def test_a_huge_file_is_rejected_before_parsing(tmp_path):
    path = tmp_path / "big.yaml"
    path.write_text("description: >\n" + ("  " + "x" * 99 + "\n") * (MAX_SCENE_BYTES // 100 + 2))
    start = time.perf_counter()
    with pytest.raises(UserError, match=r"big.yaml: .*larger than"):
        load_scene(path)
    assert time.perf_counter() - start < 1.0


# --- 4. encodings ----------------------------------------------------------------------------

@pytest.mark.parametrize("data, fragment", [
    ("name: caf\xe9\n".encode("latin-1"), "not UTF-8"),
    (b"name: ok\nseed: 1\n\x00\x01\x02\xff\xfe binary", "binary"),
    ("name: ok\n".encode("utf-16"), "UTF-16"),
    (b"name: ok\nseed: 1\x01\n", "#x0001 is not allowed"),  # found by the fuzzing
])
def test_undecodable_files_exit_2_with_their_line(tmp_path, data, fragment):
    path = tmp_path / "enc.yaml"
    path.write_bytes(data)
    with pytest.raises(UserError) as caught:
        load_scene(path)
    message = str(caught.value)
    assert message.startswith(f"{path}:") and fragment in message and "\n" not in message


def test_utf8_with_a_byte_order_mark_loads(tmp_path):
    path = tmp_path / "bom.yaml"
    path.write_bytes("\ufeffname: café\n".encode())
    assert load_scene(path).name == "café"


def test_an_empty_scene_file_is_rejected(tmp_path):
    for text in ("", "# only a comment\n", "---\n"):
        path = tmp_path / "blank.yaml"
        path.write_text(text)
        with pytest.raises(UserError, match=r"blank.yaml: empty scene file"):
            load_scene(path)
    assert load_scene_text("{}\n").robot == Scene().robot  # `{}` is the default scene


# --- 6. YAML numbers as Drake reads them -----------------------------------------------------

@pytest.mark.parametrize("text, get, value", [
    ("time_step_s: 1e-2\n", lambda s: s.time_step_s, 0.01),
    ("duration_s: 2.0e1\n", lambda s: s.duration_s, 20.0),
    ("follow: {lidar: {max_range_m: 1.0e1}}\n", lambda s: s.follow.lidar.max_range_m, 10.0),
    ("duration_s: 1E+1\n", lambda s: s.duration_s, 10.0),
    ("duration_s: '12.5'\n", lambda s: s.duration_s, 12.5),
    ("seed: 7.0\n", lambda s: s.seed, 7),
])
def test_numbers_drake_reads_are_accepted(text, get, value):
    assert get(load_scene_text(text)) == value


@pytest.mark.parametrize("text, field", [
    ("seed: 1.5\n", "seed"),
    ("seed: 1.0e6x\n", "seed"),
    ("follow: {lidar: {num_beams: 1.8e2}}\n", "follow.lidar.num_beams"),  # int('1.8e2') fails
    ("name: 3.0e+4\n", "name"),
    ("name: yes\n", "name"),
    ("duration_s: [1]\n", "duration_s"),
    ("duration_s: !custom 3\n", "duration_s"),
])
def test_values_drake_rejects_are_rejected_with_their_field(text, field):
    assert f": {field}: " in user_error(text)


# --- 4, 5, 7. non-finite, huge and out-of-range values ---------------------------------------

@pytest.mark.parametrize("text, field", [
    ("obstacles:\n  - {name: a, xy_m: [3, 3], z_m: .inf}\n", "obstacles[0].z_m"),
    ("robot: {start_yaw_deg: .nan}\n", "robot.start_yaw_deg"),
    ("robot: {start_xy_m: [1.0e+300, 0]}\n", "robot.start_xy_m"),
    ("robot:\n  drive: [{duration_s: 1, v_mps: .nan}]\n", "robot.drive[0].v_mps"),
    ("passers_by:\n  - {name: p, path: {waypoints_m: [[0, 5], [1, 5]], speed_mps: 1.0e+300}}\n",
     "passers_by[0].path.speed_mps"),
    ("passers_by:\n  - {name: p, path: {waypoints_m: [[0, 5], [1, 5]], turn_time_s: 1.0e+6}}\n",
     "passers_by[0].path.turn_time_s"),
    ("follow:\n  lidar: {num_beams: 99999999999999999999}\n", "follow.lidar.num_beams"),
    ("follow:\n  lidar: {num_beams: 100000000}\n", "follow.lidar"),
    ("time_step_s: 1.0e-9\n", "time_step_s"),
    ("duration_s: 1.0e+9\n", "duration_s"),
    ("seed: -1\n", "seed"),
    ("follow: {camera: {width_px: 100000}}\n", "follow.camera"),
    ("follow: {vfh: {cell_size_m: 0.0001}}\n", "follow.vfh"),
])
def test_bad_numbers_name_their_field(text, field):
    message = user_error(text)
    assert f": {field}" in message, message


@pytest.mark.parametrize("obstacle", [
    "{name: crate, shape: box, size_m: [0.6, 0.6, 0.5], xy_m: [2.2, 1.1]}",
    "{name: post, shape: cylinder, size_m: [0.1, 1.0], xy_m: [2.35, 1.0]}",
    "{name: ball, shape: sphere, size_m: [0.3], xy_m: [2.0, 0.6]}",
    "{name: wall, shape: box, size_m: [0.2, 4.0, 1.0], xy_m: [2.3, 1.3], yaw_deg: 90}",
])
def test_an_obstacle_on_the_robots_start_is_a_bad_scene(obstacle):
    """The robot (footprint radius 0.31 m, from the model) starts at (2, 1)."""
    message = user_error(f"robot: {{start_xy_m: [2.0, 1.0]}}\nobstacles:\n  - {obstacle}\n")
    assert ": obstacles[0]: " in message and "robot's start" in message, message


@pytest.mark.parametrize("obstacle", [
    "{name: crate, shape: box, size_m: [0.6, 0.6, 0.5], xy_m: [2.7, 1.0]}",
    "{name: leaves, shape: sphere, size_m: [0.5], xy_m: [2.0, 1.0], solid: false}",
    "{name: branch, shape: sphere, size_m: [0.3], xy_m: [2.0, 1.0], z_m: 2.5}",
    "{name: wall, shape: box, size_m: [0.2, 4.0, 1.0], xy_m: [2.0, 2.0], yaw_deg: 90}",
])
def test_obstacles_clear_of_the_start_are_fine(obstacle):
    scene = load_scene_text(f"robot: {{start_xy_m: [2.0, 1.0]}}\nobstacles:\n  - {obstacle}\n")
    assert len(scene.obstacles) == 1


# --- 4. a template image that is not one -----------------------------------------------------

@pytest.mark.parametrize("kind", ["not_an_image", "not_square", "constant"])
def test_a_bad_template_image_fails_at_load(kind, tmp_path):
    image = tmp_path / "logo.png"
    if kind == "not_an_image":
        image.write_text("hello")
    else:
        pixels = np.zeros((40, 60 if kind == "not_square" else 40), np.uint8)
        if kind == "not_square":
            pixels[10:30, 10:30] = 255
        assert cv2.imwrite(str(image), pixels)
    path = tmp_path / "scene.yaml"
    path.write_text("target:\n  name: t\n  path: {waypoints_m: [[2, 0], [3, 0]]}\n"
                    "  marker:\n    marker: {template_image: logo.png}\n")
    with pytest.raises(UserError) as caught:
        load_scene(path)
    message = str(caught.value)
    assert message.startswith(f"{path}:5: target.marker.marker"), message


# --- every numeric field has a range ---------------------------------------------------------

def _numeric_leaves(schema, prefix: str):
    """(dotted path, kind) of every number a scene can set under ``schema``; kind is
    ``"float"``, ``"int"``, ``"list"`` (list[float]) or ``"rows"`` (list[list[float]])."""
    hints = typing.get_type_hints(schema)
    for f in dataclasses.fields(schema):
        path = f"{prefix}.{f.name}" if prefix else f.name
        if path in DERIVED_FIELDS:
            continue
        hint = hints[f.name]
        if typing.get_origin(hint) in (typing.Union, types.UnionType):
            hint = next(a for a in typing.get_args(hint) if a is not type(None))
        if hint in (float, int):
            yield path, hint.__name__
        elif dataclasses.is_dataclass(hint):
            yield from _numeric_leaves(hint, path)
        elif typing.get_origin(hint) is list:
            (item,) = typing.get_args(hint)
            if item is float:
                yield path, "list"
            elif typing.get_origin(item) is list:
                yield path, "rows"
            elif dataclasses.is_dataclass(item):
                yield from _numeric_leaves(item, f"{path}[0]")


LEAVES = [leaf for leaf in _numeric_leaves(Scene, "") if not (
    # each kind of path's own fields are checked on a person with that kind of path
    leaf[0].startswith("target.path.") and leaf[0].split(".")[-1] in (
        "samples_txy", "max_turn_rate_degps")
    or leaf[0].startswith("passers_by[0].path.") and leaf[0].split(".")[-1] in (
        "waypoints_m", "speed_mps", "start_time_s", "turn_time_s"))]


def _scene_for(path: str) -> dict:
    """The smallest scene in which ``path`` is set (its parents exist)."""
    top = path.split(".")[0].split("[")[0]
    base = {"target": {**PERSON, "name": "t", "marker": {}},
            "passers_by": [{"name": "p", "path": {"samples_txy": [[0, 2, 3], [1, 3, 3]]}}],
            "leader": {"start_xy_m": [3.0, 0.0], "drive": [{"duration_s": 1.0}]},
            "obstacles": [{"name": "o", "xy_m": [5.0, 5.0], "z_m": 0.5}],
            "robot": {"drive": [{"duration_s": 1.0}]},
            "follow": {"camera": {"lights": [{}]}}}
    return copy.deepcopy({top: base[top]} if top in base else {})


def _set(data: dict, path: str, value) -> dict:
    node = data
    keys = [int(k) if k.isdigit() else k
            for k in path.replace("[", ".").replace("]", "").split(".")]
    for key in keys[:-1]:
        if isinstance(key, int):
            while len(node) <= key:
                node.append({})
            node = node[key]
        else:
            node = node.setdefault(key, {})
    node[keys[-1]] = value
    return data


def _bad(kind: str, value: float):
    if kind == "int":
        return int(value) if math.isfinite(value) else value
    if kind == "list":
        return [value, 0.0, 0.0, 0.0]
    if kind == "rows":
        return [[0.0, 2.0, 3.0], [value, value, value]]
    return value


def test_the_schema_has_numeric_fields_everywhere():
    paths = {p for p, _ in LEAVES}
    assert len(paths) > 150
    for expected in ("robot.drive[0].v_mps", "follow.vfh.mu1", "follow.detector.aruco.cell_px",
                     "follow.detector.correlation.preprocess.offset", "faults.encoder_noise_rad",
                     "follow.controller.distance_pid.kp", "follow.camera.lights[0].intensity",
                     "obstacles[0].z_m", "passers_by[0].path.samples_txy"):
        assert expected in paths, expected


UNRANGED: set[str] = set()
"""Fields whose params class has no upper bound yet (none left)."""


@pytest.mark.parametrize("path, kind", [
    pytest.param(p, k, marks=pytest.mark.xfail(reason="no upper bound yet (issue 12)"))
    if p in UNRANGED else (p, k) for p, k in LEAVES], ids=[p for p, _ in LEAVES])
def test_every_numeric_field_rejects_huge_and_non_finite_values(path, kind):
    """1e12, -1e12 and NaN in any number a scene can set is one line naming the field."""
    name = path.rsplit(".", 1)[-1].split("[")[0]
    where = path.split(".")[0]  # the top-level block (a stage's messages name its class)
    values = [1e12, -1e12] if path.endswith("z_m") else [1e12, -1e12, math.nan]
    for value in values:
        text = yaml.safe_dump(_set(_scene_for(path), path, _bad(kind, value)))
        message = user_error(text)
        assert name in message and f": {where}" in message, (path, message)


@pytest.mark.parametrize("text, field", [  # found by the fuzzing: tiny positive numbers
    ("passers_by:\n  - name: c\n    path: {waypoints_m: [[4, 4], [5, 4]]}\n"
     "    marker: {marker: {aruco_id: 7, size_m: 5.0e-324}}\n",
     "passers_by[0].marker.marker.size_m"),
    ("robot:\n  drive: [{duration_s: 5.0e-324}]\n", "robot.drive[0].duration_s"),
    ("follow: {lidar: {rate_hz: 1.0e-300}}\n", "follow.lidar"),
    ("follow: {camera: {near_clip_m: 1.0e-300}}\n", "follow.camera"),
    ("duration_s: 1.0e-300\n", "duration_s"),
])
def test_tiny_positive_numbers_are_out_of_range(text, field):
    assert f": {field}" in user_error(text)


@pytest.mark.parametrize("text, field", [  # found by the fuzzing: times too close together
    ("target:\n  name: t\n  path: {waypoints_m: [[2, 0], [3, 0]], start_time_s: 8.0e-219}\n"
     "  marker: {}\n", "target.path.start_time_s"),
    ("passers_by:\n  - name: p\n"
     "    path: {samples_txy: [[0, 1, 1], [1.0e-300, 1, 1], [1, 2, 2]]}\n",
     "passers_by[0].path.samples_txy[1]"),
])
def test_times_closer_than_a_millisecond_are_rejected(text, field):
    assert f": {field}: " in user_error(text)


@pytest.mark.parametrize("depth", [5000, 50000])
@pytest.mark.parametrize("opener, closer", [("[", "]"), ("{a: ", "}")])
def test_deep_nesting_costs_little(opener, closer, depth):
    """PyYAML's scanner costs O(depth) per token in deep flow nesting; the depth is checked
    by libyaml's parser first (found by the fuzzing: 2 s of CPU for 5000 levels)."""
    load_scene_text("{}\n")
    start = time.process_time()
    message = user_error("robot: " + opener * depth + "1" + closer * depth + "\n")
    assert time.process_time() - start < 0.05 and "deeper than" in message
