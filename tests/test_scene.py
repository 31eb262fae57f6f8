"""Scenes as typed data: every shipped scene loads; bad scenes give one located line."""

import dataclasses
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from follower.errors import UserError
from follower.scene import DERIVED_FIELDS, Scene, load_scene, load_scene_text, scene_to_yaml

SCENES = sorted((Path(__file__).resolve().parent.parent / "scenes").glob("*.yaml"))


def test_the_shipped_scenes_are_there():
    assert {p.stem for p in SCENES} >= {"thesis_park", "leader_robot", "empty"}


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_every_scene_loads_and_round_trips(path):
    scene = load_scene(path)
    assert isinstance(scene, Scene)
    assert scene.name == path.stem
    assert scene.time_step_s == 0.01  # standard conditions
    # A shipped scene either follows a marker or drives a script (odometry_square).
    assert scene.follows() or scene.robot.drive
    names = ["robot"] + [p.name for p in scene.people()] + [o.name for o in scene.obstacles]
    assert len(names) == len(set(names))
    # The resolved scene written next to a recording loads back to the same scene.
    resolved = scene_to_yaml(scene)
    again = load_scene_text(resolved, filename="resolved.yaml")
    assert scene_to_yaml(again) == resolved  # (not ==: z_m defaults to NaN)
    assert again.people() == scene.people() and again.robot == scene.robot


def test_thesis_park_has_the_thesis_ingredients():
    scene = load_scene(next(p for p in SCENES if p.stem == "thesis_park"))
    assert scene.target is not None and scene.target.marker is not None
    assert len(scene.passers_by) >= 2
    kinds = {o.name: o for o in scene.obstacles}
    for name in ("flowers", "table", "armchair", "pillar"):
        assert any(name in k for k in kinds), name
    assert any(not o.solid for o in scene.obstacles)  # foliage that hides the marker
    # A sharp right turn: some corner of the target's path turns right by >= 60 deg.
    w = np.asarray(scene.target.path.waypoints_m, dtype=float)
    d = np.diff(w, axis=0)
    cross = d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]
    turn = np.arctan2(cross, np.einsum("ij,ij->i", d[:-1], d[1:]))
    assert np.min(turn) <= -np.radians(60)


def line_of(text: str, marker: str = "# <-") -> int:
    """1-based line of the line carrying ``marker`` in ``text``."""
    return next(i for i, line in enumerate(text.splitlines(), 1) if marker in line)


PERSON = """\
target:
  name: alice
  path:
    waypoints_m: {waypoints}
  marker:
    marker: {marker}
"""

BAD_SCENES = {
    "unknown_field": ("""\
name: bad
robot:
  drive: []
  max_sped_mps: 2.0   # <-
""", "robot.max_sped_mps", "unknown field"),
    "wrong_type": ("""\
robot:
  max_speed_mps: fast   # <-
""", "robot.max_speed_mps", "expected a number"),
    "wrong_type_in_list": ("""\
passers_by:
  - name: bob
    path:
      waypoints_m: [[0, 0], [1, x]]   # <-
""", "passers_by[0].path.waypoints_m[1][1]", "expected a number"),
    "missing_template_image": (PERSON.format(
        waypoints="[[1, 0], [2, 0]]",
        marker="{template_image: no_such_logo.png}   # <-"),
        "target.marker.marker.template_image", "no_such_logo.png"),
    "negative_obstacle_size": ("""\
obstacles:
  - name: crate
    shape: box
    size_m: [1.0, -0.5, 1.0]   # <-
""", "obstacles[0].size_m[1]", "positive"),
    "negative_marker_size": (PERSON.format(
        waypoints="[[1, 0], [2, 0]]", marker="{size_m: -0.1}   # <-"),
        "target.marker.marker.size_m", "in [0.01, 1]"),
    "path_with_one_point": (PERSON.format(
        waypoints="[[1, 0]]   # <-", marker="{}"),
        "target.path.waypoints_m", "at least 2 points"),
    "yaml_syntax_error": ("""\
name: bad
robot:
  drive: [{duration_s: 1.0, v_mps: 0.5}
  max_speed_mps: 2.0   # <-
""", None, "YAML syntax error"),
}


@pytest.mark.parametrize("case", list(BAD_SCENES))
def test_bad_scene_gives_one_line_with_file_line_and_field(case, tmp_path):
    text, field, fragment = BAD_SCENES[case]
    path = tmp_path / f"{case}.yaml"
    path.write_text(text)
    with pytest.raises(UserError) as caught:
        load_scene(path)
    message = str(caught.value)
    assert "\n" not in message
    assert message.startswith(f"{path}:{line_of(text)}: "), message
    if field is not None:
        assert f": {field}: " in message, message
    assert fragment in message, message


def test_unknown_field_lists_the_known_ones():
    with pytest.raises(UserError, match=r"known: .*max_speed_mps"):
        load_scene_text("robot:\n  max_sped_mps: 1\n", filename="s.yaml")


@pytest.mark.parametrize("text, field", [
    ("robot:\n  max_speed_mps: -1.0\n", "robot.max_speed_mps"),
    ("duration_s: 0\n", "duration_s"),
    ("seed: 1.5\n", "seed"),
    ("robot:\n  drive:\n    - {duration_s: -1}\n", "robot.drive[0].duration_s"),
    ("obstacles:\n  - {name: a, shape: cone}\n", "obstacles[0].shape"),
    ("obstacles:\n  - {name: a, shape: sphere, size_m: [1, 2]}\n", "obstacles[0].size_m"),
    ("obstacles:\n  - {name: a, xy_m: [5, 5]}\n  - {name: a, xy_m: [7, 7]}\n",
     "obstacles[1].name"),
    ("obstacles:\n  - {name: a, rgba: [1, 0, 0]}\n", "obstacles[0].rgba"),
    ("passers_by:\n  - name: p\n    radius_m: -1\n    path: {waypoints_m: [[0, 0], [1, 1]]}\n",
     "passers_by[0].radius_m"),
    ("passers_by:\n  - name: p\n    path: {waypoints_m: [[0, 0], [1, 1]], speed_mps: 0}\n",
     "passers_by[0].path.speed_mps"),
    ("target:\n  name: t\n  path: {waypoints_m: [[0, 0], [1, 1]]}\n", "target.marker"),
    ("target:\n  name: t\n  path: {waypoints_m: [[0, 0], [1, 1]]}\n"
     "  marker: {placement: belly}\n", "target.marker.placement"),
    ("target:\n  name: t\n  path: {waypoints_m: [[0, 0], [1, 1]]}\n"
     "  marker: {marker: {aruco_dictionary: DICT_NOPE}}\n", "target.marker.marker"),
    ("robot: null\n", "robot"),
    ("- a\n- b\n", "<top>"),
])
def test_more_bad_values_name_their_field(text, field):
    with pytest.raises(UserError) as caught:
        load_scene_text(text, filename="s.yaml")
    message = str(caught.value)
    assert "\n" not in message
    assert message.startswith("s.yaml:")
    assert f": {field}: " in message, message


def test_missing_scene_file_is_a_user_error(tmp_path):
    with pytest.raises(UserError, match="nope.yaml"):
        load_scene(tmp_path / "nope.yaml")


def test_template_image_resolves_against_the_scene_folder(tmp_path):
    (tmp_path / "art").mkdir()
    image = np.zeros((64, 64), np.uint8)
    cv2.circle(image, (32, 32), 20, 255, -1)
    assert cv2.imwrite(str(tmp_path / "art" / "logo.png"), image)
    path = tmp_path / "scene.yaml"
    path.write_text(PERSON.format(waypoints="[[1, 0], [2, 0]]",
                                  marker="{template_image: art/logo.png, size_m: 0.2}"))
    scene = load_scene(path)
    marker = scene.target.marker.marker
    assert Path(marker.template_image) == (tmp_path / "art" / "logo.png").resolve()
    assert marker.size_m == 0.2


def test_yaml_aliases_share_values():
    scene = load_scene_text("robot:\n  drive:\n    - &go {duration_s: 2.0, v_mps: 0.5}\n"
                            "    - *go\n", filename="s.yaml")
    assert [dataclasses.astuple(s) for s in scene.robot.drive] == [(2.0, 0.5, 0.0)] * 2


def test_yaml_merge_keys_make_variants():
    scene = load_scene_text("robot:\n  drive:\n    - &go {duration_s: 2.0, v_mps: 0.5}\n"
                            "    - <<: *go\n      v_mps: 0.7\n", filename="s.yaml")
    assert [s.v_mps for s in scene.robot.drive] == [0.5, 0.7]


def test_path_with_repeated_point_is_a_one_point_path():
    with pytest.raises(UserError, match="passers_by.0..path.waypoints_m"):
        load_scene_text("passers_by:\n  - name: p\n    path: {waypoints_m: [[0, 0], [0, 0]]}\n",
                        filename="s.yaml")


@pytest.mark.parametrize("dotted", sorted(DERIVED_FIELDS))
def test_a_derived_field_set_in_a_scene_is_rejected_with_its_source(dotted, tmp_path):
    *parents, leaf = dotted.split(".")
    text, indent = "", ""
    for key in parents:
        text += f"{indent}{key}:\n"
        indent += "  "
    value = "[0.1, 0.0]" if leaf in ("camera_offset_m", "target_ids") else (
        "{aruco_id: 3}" if leaf == "marker" else "{}" if leaf == "camera" else
        "DICT_5X5_50" if leaf == "dictionary" else "0.5")
    text += f"{indent}{leaf}: {value}\n"
    path = tmp_path / "derived.yaml"
    path.write_text(text)
    with pytest.raises(UserError) as error:
        load_scene(path)
    message = str(error.value)
    assert message.startswith(f"{path}:{len(parents) + 1}: {dotted}: is not set in a scene")
    assert DERIVED_FIELDS[dotted] in message and "\n" not in message


def test_a_written_scene_holds_no_derived_field_and_loads_again():
    scene = load_scene(next(p for p in SCENES if p.stem == "thesis_park"))
    text = scene_to_yaml(scene)
    assert scene_to_yaml(load_scene_text(text, filename="written.yaml")) == text
    for dotted in DERIVED_FIELDS:
        node = yaml.safe_load(text)
        for key in dotted.split("."):
            node = node.get(key) if isinstance(node, dict) else None
        assert node is None, dotted


def test_odometry_and_drive_calibration_blocks_load_and_are_checked():
    scene = load_scene_text("follow:\n  odometry: {integration: euler, wheel_radius_scale: 1.01}\n"
                            "  drive: {half_track_scale: 0.98}\n")
    assert scene.follow.odometry.integration == "euler"
    assert scene.follow.odometry.wheel_radius_scale == 1.01
    assert scene.follow.drive.half_track_scale == 0.98
    with pytest.raises(UserError, match=r"follow.odometry: integration must be one of"):
        load_scene_text("follow:\n  odometry: {integration: rk4}\n", filename="x.yaml")
    with pytest.raises(UserError, match=r"follow.drive: wheel_radius_scale must be in"):
        load_scene_text("follow:\n  drive: {wheel_radius_scale: 0.0}\n", filename="x.yaml")
