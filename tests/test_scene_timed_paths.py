"""Scenes with timed paths (``samples_txy``): loaded, written back, and every bad value
rejected with one line naming the file, the line and the field."""

import pytest

from follower.errors import UserError
from follower.scene import PathSpec, load_scene, load_scene_text, scene_to_yaml

TIMED = """\
passers_by:
  - name: bob
    path:
      samples_txy:
        - [0.5, 1.0, 2.0]
        - [1.0, 1.5, 2.0]
        - [3.0, 1.5, 2.0]
      max_turn_rate_degps: 90
"""


def test_a_timed_path_loads_and_a_written_one_loads_again():
    scene = load_scene_text(TIMED, filename="timed.yaml")
    path = scene.passers_by[0].path
    assert path.samples_txy == [[0.5, 1.0, 2.0], [1.0, 1.5, 2.0], [3.0, 1.5, 2.0]]
    assert path.max_turn_rate_degps == 90.0 and path.waypoints_m == []
    text = scene_to_yaml(scene)
    again = load_scene_text(text, filename="written.yaml")
    assert again.passers_by[0].path == path


def person(path_lines: str) -> str:
    return "passers_by:\n  - name: bob\n    path:\n" + path_lines


BAD = {
    "both": (person("      waypoints_m: [[0, 0], [1, 0]]\n"
                    "      samples_txy: [[0, 0, 0], [1, 1, 0]]\n"),
             4, "passers_by[0].path", "not both"),
    "neither": ("passers_by:\n  - name: bob\n", 2, "passers_by[0].path",
                "waypoints_m (at least 2 points) or samples_txy"),
    "one_sample": (person("      samples_txy: [[0, 0, 0]]\n"), 4,
                   "passers_by[0].path.samples_txy", "at least 2 samples"),
    "two_numbers": (person("      samples_txy:\n        - [0, 0, 0]\n        - [1, 1]\n"), 6,
                    "passers_by[0].path.samples_txy[1]", "expected [t_s, x_m, y_m]"),
    "negative_time": (person("      samples_txy:\n        - [-0.5, 0, 0]\n        - [1, 1, 0]\n"),
                      5, "passers_by[0].path.samples_txy[0]", "times must be >= 0"),
    "time_repeats": (person("      samples_txy:\n        - [0, 0, 0]\n        - [1, 1, 0]\n"
                            "        - [1, 1, 0]\n"),
                     7, "passers_by[0].path.samples_txy[2]", "times must increase strictly"),
    "time_goes_back": (person("      samples_txy:\n        - [0, 0, 0]\n        - [2, 1, 0]\n"
                              "        - [1.5, 1, 0]\n"),
                       7, "passers_by[0].path.samples_txy[2]", "1.5 s after 2.0 s"),
    "too_fast": (person("      samples_txy:\n        - [0, 0, 0]\n        - [1, 3.1, 0]\n"), 6,
                 "passers_by[0].path.samples_txy[1]", "3.1 m/s from the sample before"),
    "speed_with_samples": (person("      samples_txy: [[0, 0, 0], [1, 1, 0]]\n"
                                  "      speed_mps: 1.3\n"),
                           5, "passers_by[0].path.speed_mps", "is for waypoints_m paths"),
    "start_time_with_samples": (person("      samples_txy: [[0, 0, 0], [1, 1, 0]]\n"
                                       "      start_time_s: 2\n"),
                                5, "passers_by[0].path.start_time_s", "is for waypoints_m"),
    "turn_rate_with_waypoints": (person("      waypoints_m: [[0, 0], [1, 0]]\n"
                                        "      max_turn_rate_degps: 90\n"),
                                 5, "passers_by[0].path.max_turn_rate_degps",
                                 "is for samples_txy paths"),
    "zero_turn_rate": (person("      samples_txy: [[0, 0, 0], [1, 1, 0]]\n"
                              "      max_turn_rate_degps: 0\n"),
                       5, "passers_by[0].path.max_turn_rate_degps", "in [1, 3600]"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_timed_path_gives_one_line_with_file_line_and_field(case, tmp_path):
    text, line, field, fragment = BAD[case]
    path = tmp_path / f"{case}.yaml"
    path.write_text(text)
    with pytest.raises(UserError) as caught:
        load_scene(path)
    message = str(caught.value)
    assert "\n" not in message
    assert message.startswith(f"{path}:{line}: {field}: "), message
    assert fragment in message, message


def test_the_speed_limit_is_the_documented_human_one():
    assert PathSpec.HUMAN_MAX_SPEED_MPS == 3.0
    ok = person("      samples_txy: [[0, 0, 0], [1, 3.0, 0]]\n")
    assert load_scene_text(ok).passers_by[0].path.samples_txy[1] == [1.0, 3.0, 0.0]
