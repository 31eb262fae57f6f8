"""follower.trajectories: ETH/UCY track files read, scenes built from them, synthetic walks."""

import math

import numpy as np
import pytest

from follower.errors import UserError
from follower.scene import load_scene_text, scene_to_yaml
from follower.trajectories import (
    format_eth_ucy,
    parse_others,
    read_eth_ucy,
    scene_from_tracks,
    synthetic_walk,
)

# Three pedestrians, frames every 10 (0.4 s at the default 0.04 s per frame), tabs and spaces,
# an extra column, a comment and a blank line. Pedestrian 1 walks north-west at 1.0 m/s from
# (2, 1) for 8 samples (frames 100-170); 2 walks east during it (frames 120-200, y = 3);
# 3 walks only long after (frames 400-420); 4 stands 0.5 m from 1's path (frames 90-190).
STEP = 0.4 / math.sqrt(2)  # per sample, in x and in y [m]
HAND_WRITTEN = "# frame id x y vx\n\n" + "".join(
    [f"{100 + 10 * k}.0\t1.0\t{2 - STEP * k:.6f}\t{1 + STEP * k:.6f}\t0.0\n" for k in range(8)]
    + [f"{120 + 10 * k} 2 {-1 + 0.5 * k:.3f} 3.0\n" for k in range(9)]
    + [f"{400 + 10 * k} 3 9.0 9.0\n" for k in range(3)]
    + [f"{90 + 10 * k} 4 {2 - STEP * 3 + 0.5 / math.sqrt(2):.6f} "
       f"{1 + STEP * 3 + 0.5 / math.sqrt(2):.6f}\n" for k in range(11)])


def test_reads_every_pedestrian_with_its_frames_positions_and_lines():
    tracks = read_eth_ucy(HAND_WRITTEN, filename="three.txt")
    assert sorted(tracks) == [1, 2, 3, 4]
    one = tracks[1]
    np.testing.assert_array_equal(one.frames, np.arange(100, 180, 10))
    np.testing.assert_allclose(one.xy[3], [2 - 3 * STEP, 1 + 3 * STEP], atol=1e-6)
    np.testing.assert_array_equal(one.lines, np.arange(3, 11))  # after a comment and a blank
    assert tracks[2].lines[0] == 11 and len(tracks[3].frames) == 3


def test_the_hand_written_file_gives_the_expected_scene():
    scene, notes = scene_from_tracks(read_eth_ucy(HAND_WRITTEN, filename="three.txt"),
                                     target_id=1, filename="three.txt")
    assert notes == []
    assert scene.target.name == "ped_1" and scene.target.marker.placement == "back"
    assert [p.name for p in scene.passers_by] == ["ped_2", "ped_4"]  # 3 comes later
    assert all(p.marker is None for p in scene.passers_by)
    # The target's first sample at 1 s, then one every 0.4 s; the scene: 7 x 0.4 + 3 s.
    target = np.asarray(scene.target.path.samples_txy)
    np.testing.assert_allclose(target[:, 0], 1.0 + 0.4 * np.arange(8), atol=1e-9)
    np.testing.assert_allclose(target[0, 1:], [2.0, 1.0], atol=1e-6)
    assert scene.duration_s == pytest.approx(2.8 + 3.0)
    # The robot 1.2 m behind the first position, facing north-west (135 deg).
    assert scene.robot.start_yaw_deg == pytest.approx(135.0, abs=1e-3)
    np.testing.assert_allclose(scene.robot.start_xy_m,
                               [2 + 1.2 / math.sqrt(2), 1 - 1.2 / math.sqrt(2)], atol=1e-3)
    # Passers-by on the same clock: 2's first frame (120) is 0.8 s after the target's.
    bob = np.asarray(scene.passers_by[0].path.samples_txy)
    np.testing.assert_allclose(bob[0], [1.8, -1.0, 3.0], atol=1e-9)
    np.testing.assert_allclose(bob[-1], [1.8 + 3.2, 3.0, 3.0], atol=1e-9)
    # 4's samples from before time 0 are left out (frame 90 is at 0.6 s, all kept).
    stander = np.asarray(scene.passers_by[1].path.samples_txy)
    assert stander[0, 0] == pytest.approx(0.6) and len(stander) == 11
    # And it is a scene: written, it loads and validates.
    assert load_scene_text(scene_to_yaml(scene), filename="imported.yaml") == scene


def test_frame_period_sets_the_clock():
    scene, _ = scene_from_tracks(read_eth_ucy(HAND_WRITTEN), target_id=1, frame_period_s=0.05)
    np.testing.assert_allclose(np.asarray(scene.target.path.samples_txy)[:, 0],
                               1.0 + 0.5 * np.arange(8), atol=1e-9)
    assert scene.duration_s == pytest.approx(3.5 + 3.0)


def test_others_keeps_the_closest_ones_or_none():
    tracks = read_eth_ucy(HAND_WRITTEN)
    nearest, _ = scene_from_tracks(tracks, target_id=1, others=1)
    assert [p.name for p in nearest.passers_by] == ["ped_4"]  # 0.5 m from the target's path
    alone, _ = scene_from_tracks(tracks, target_id=1, others=0)
    assert alone.passers_by == []
    assert [parse_others(v) for v in ("all", "none", "3")] == [None, 0, 3]
    for bad in ("some", "-1", "1.5"):
        with pytest.raises(UserError, match="--others"):
            parse_others(bad)


def test_a_pedestrian_with_one_sample_in_the_scene_is_left_out_with_a_note():
    text = HAND_WRITTEN + "140 7 0.0 0.0\n"
    scene, notes = scene_from_tracks(read_eth_ucy(text, filename="f.txt"), target_id=1,
                                     filename="f.txt")
    assert "ped_7" not in [p.name for p in scene.passers_by]
    assert notes == ["pedestrian 7 left out: fewer than 2 samples in the scene's 5.8 s (line 34)"]


BAD_FILES = {
    "three_columns": ("1 1 0.0 0.0\n2 1 0.1\n", 2, "expected 'frame id x y'"),
    "not_a_number": ("1 1 0.0 0.0\n2 1 0.1 abc\n", 2, "expected numbers"),
    "nan": ("1 1 0.0 0.0\n2 1 nan 0.0\n", 2, "finite"),
    "fractional_id": ("1 1.5 0.0 0.0\n", 1, "id must be an integer"),
    "frames_go_back": ("10 1 0 0\n10 2 5 5\n20 1 0.1 0\n15 1 0.2 0\n", 4,
                       "frame 15 of pedestrian 1 does not come after its frame 20 on line 3"),
    "frame_repeats": ("10 1 0 0\n10 1 0.1 0\n", 2, "does not come after"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_a_bad_line_names_the_file_and_line(case):
    text, line, fragment = BAD_FILES[case]
    with pytest.raises(UserError) as caught:
        read_eth_ucy(text, filename="bad.txt")
    assert str(caught.value).startswith(f"bad.txt:{line}: "), caught.value
    assert fragment in str(caught.value)


def test_no_such_id_one_sample_or_too_fast_is_a_user_error():
    tracks = read_eth_ucy(HAND_WRITTEN, filename="three.txt")
    with pytest.raises(UserError, match=r"^three.txt: no pedestrian with id 9 \(ids in the file: "
                                        r"1, 2, 3, 4\)$"):
        scene_from_tracks(tracks, target_id=9, filename="three.txt")
    with pytest.raises(UserError, match=r"^one.txt:2: pedestrian 5 has only one sample"):
        scene_from_tracks(read_eth_ucy("10 1 0 0\n10 5 1 1\n20 1 0.4 0\n"), target_id=5,
                          filename="one.txt")
    # 1.3 m in 0.4 s is 3.25 m/s: the data or --frame-period is wrong.
    fast = "10 1 0 0\n20 1 0.4 0\n30 1 1.7 0\n"
    with pytest.raises(UserError, match=r"^fast.txt:3: pedestrian 1 moves 3.25 m/s from line 2"):
        scene_from_tracks(read_eth_ucy(fast), target_id=1, filename="fast.txt")
    with pytest.raises(UserError, match="--frame-period"):
        scene_from_tracks(tracks, target_id=1, frame_period_s=0.0)


def test_synthetic_walk_has_the_asked_statistics_and_comes_from_the_seed():
    rng = np.random.default_rng(5)
    walk = synthetic_walk(rng, legs=8, stop_probability=0.5)
    again = synthetic_walk(np.random.default_rng(5), legs=8, stop_probability=0.5)
    np.testing.assert_array_equal(walk, again)
    t, xy = walk[:, 0], walk[:, 1:]
    np.testing.assert_allclose(np.diff(t), 0.4, atol=1e-9)
    speed = np.linalg.norm(np.diff(xy, axis=0), axis=1) / 0.4
    assert speed.max() <= 1.5 + 1e-9 and np.percentile(speed[speed > 0.1], 75) >= 0.8
    # Stops: runs of equal samples lasting 2-10 s (a sample period of slack each end).
    still = np.r_[False, speed < 1e-9, False]
    starts, ends = np.flatnonzero(np.diff(still.astype(int)) == 1), \
        np.flatnonzero(np.diff(still.astype(int)) == -1)
    stops = (ends - starts) * 0.4
    inner = stops[:-1]  # the last one is the end of the walk
    assert len(inner) >= 1 and np.all((inner >= 2.0 - 0.8) & (inner <= 10.0 + 0.4))
    # Legs in axis directions: every direction of travel is a multiple of 90 deg.
    moving = speed > 0.5
    d = np.diff(xy, axis=0)[moving]
    heading = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
    off_axis = np.abs((heading + 45) % 90 - 45)
    assert np.median(off_axis) < 1e-6 and len(set(np.round(heading[off_axis < 1e-6]))) >= 2


def test_format_eth_ucy_reads_back():
    walk = synthetic_walk(np.random.default_rng(1), legs=2)
    text = format_eth_ucy({3: walk, 8: walk + [0.0, 1.0, 0.0]})
    tracks = read_eth_ucy(text)
    np.testing.assert_allclose(tracks[3].frames * 0.04, walk[:, 0], atol=1e-9)
    np.testing.assert_allclose(tracks[8].xy, walk[:, 1:] + [1.0, 0.0], atol=1e-4)
