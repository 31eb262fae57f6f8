"""`follower import-trajectories` end to end through the CLI entry point."""

import json
import math

import numpy as np
import pytest

from diagrams.cli import main
from follower.scene import load_scene
from follower.trajectories import format_eth_ucy, synthetic_walk

# Three pedestrians: 1 walks east at 1 m/s from (0, 0) (frames 50-150 = 2-6 s), 2 crosses
# north during it, 3 comes after it has gone.
THREE = "".join(
    [f"{50 + 10 * k}\t1\t{0.4 * k:.2f}\t0.00\n" for k in range(11)]
    + [f"{80 + 10 * k}\t2\t2.00\t{-2 + 0.4 * k:.2f}\n" for k in range(10)]
    + [f"{300 + 10 * k}\t3\t5.00\t5.00\n" for k in range(4)])


def import_cli(*args) -> int:
    return main(["import-trajectories", *[str(a) for a in args]])


def test_imports_the_target_its_passers_by_start_pose_and_duration(tmp_path, capfd):
    tracks = tmp_path / "three.txt"
    tracks.write_text(THREE)
    out = tmp_path / "scenes" / "three.yaml"
    assert import_cli(tracks, "--target", 1, "--out", out) == 0
    err = capfd.readouterr().err
    assert "ped_1 (11 samples), 1 passers-by, 7 s" in err
    scene = load_scene(out)
    assert scene.name == "three_ped1" and scene.follows()
    assert scene.target.name == "ped_1" and scene.target.marker.placement == "back"
    assert [p.name for p in scene.passers_by] == ["ped_2"]
    np.testing.assert_allclose(scene.robot.start_xy_m, [-1.2, 0.0])
    assert scene.robot.start_yaw_deg == 0.0
    assert scene.duration_s == pytest.approx(4.0 + 3.0)
    target = np.asarray(scene.target.path.samples_txy)
    np.testing.assert_allclose(target[[0, -1]], [[1.0, 0.0, 0.0], [5.0, 4.0, 0.0]])
    crosser = np.asarray(scene.passers_by[0].path.samples_txy)
    np.testing.assert_allclose(crosser[0], [2.2, 2.0, -2.0])  # frame 80: 1.2 s after frame 50
    # The file is compact: the follow stages keep their defaults, so they are not written.
    assert "follow:" not in out.read_text()


def test_without_out_the_scene_goes_to_standard_output(tmp_path, capfd):
    tracks = tmp_path / "three.txt"
    tracks.write_text(THREE)
    assert import_cli(tracks, "--target", 2, "--others", "none", "--frame-period", 0.05) == 0
    captured = capfd.readouterr()
    assert "name: three_ped2" in captured.out and "passers_by" not in captured.out
    assert "duration_s: 7.5" in captured.out  # 9 x 10 frames x 0.05 s + 3 s
    assert "standard output" in captured.err


BAD = {
    "no_such_id": (THREE, ["--target", "7"], "three.txt: no pedestrian with id 7"),
    "unparsable": (THREE.replace("\t2\t2.00\t-1.20", "\t2\ttwo\t-1.20"), ["--target", "1"],
                   "three.txt:14: expected numbers"),
    "frames_not_monotonic": (THREE + "60\t3\t5.00\t5.00\n", ["--target", "1"],
                             "three.txt:26: frame 60 of pedestrian 3 does not come after"),
    "too_fast": (THREE, ["--target", "1", "--frame-period", "0.01"],
                 "three.txt:", ),
    "bad_others": (THREE, ["--target", "1", "--others", "many"], "--others"),
    "bad_frame_period": (THREE, ["--target", "1", "--frame-period", "-0.04"], "--frame-period"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_file_or_argument_exits_2_with_one_line_and_writes_nothing(case, tmp_path, capfd):
    text, args, fragment = BAD[case]
    tracks = tmp_path / "three.txt"
    tracks.write_text(text)
    out = tmp_path / "scene.yaml"
    assert import_cli(tracks, *args, "--out", out) == 2
    captured = capfd.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in captured.err, captured.err
    assert lines[0].startswith("follower import-trajectories: error: ")
    assert fragment.replace("three.txt", str(tracks)) in lines[0], lines[0]
    assert not out.exists() and captured.out == ""


def test_a_missing_file_exits_2(tmp_path, capfd):
    assert import_cli(tmp_path / "none.txt", "--target", 1) == 2
    assert "none.txt: cannot read track file" in capfd.readouterr().err


def test_a_too_fast_track_names_the_line_and_the_frame_period(tmp_path, capfd):
    tracks = tmp_path / "three.txt"
    tracks.write_text(THREE)
    assert import_cli(tracks, "--target", 1, "--frame-period", 0.01) == 2
    line = capfd.readouterr().err.strip()
    assert f"{tracks}:2: pedestrian 1 moves 4 m/s from line 1" in line  # 0.4 m in 0.1 s
    assert "--frame-period" in line


@pytest.mark.slow
def test_an_imported_synthetic_walk_runs_and_is_followed(tmp_path, capfd):
    """A synthetic track (a 3 s stop, then on straight ahead; a 90 deg turn walked on an arc;
    0.8-1.5 m/s) imported and run for 22 s: the robot keeps the target in sight, at about
    the reference distance, touching no one. (A turn on the spot after a stop shows the
    follower the marker edge-on, and it may lose the target: the closing note's numbers.)"""
    walk = synthetic_walk(np.random.default_rng(2), legs=3, stop_s=(3.0, 3.0),
                          stop_probability=0.5, stop_turn_deg=0.0, turn_radius_m=1.5)
    tracks = tmp_path / "walk.txt"
    tracks.write_text(format_eth_ucy({4: walk}))
    scene_path = tmp_path / "walk.yaml"
    assert import_cli(tracks, "--target", 4, "--out", scene_path) == 0
    record = tmp_path / "run"
    assert main(["run", str(scene_path), "--duration", "22", "--record", str(record),
                 "--quiet"]) == 0
    metrics = json.loads((record / "metrics.json").read_text())
    assert metrics["collisions"] == 0 and metrics["losses"] == 0
    assert metrics["target_visible_fraction"] > 0.9
    assert abs(metrics["mean_distance_m"] - 1.0) < 0.4
    assert math.isfinite(metrics["mean_estimate_error_m"])
    assert metrics["mean_estimate_error_m"] < 0.2


def test_the_meshcat_view_frames_timed_paths():
    from diagrams.follow import frame_meshcat
    from follower.scene import PathSpec, PersonSpec, RobotSpec, Scene

    class FakeMeshcat:
        def SetProperty(self, *args):
            pass

        def SetCameraPose(self, camera_in_world, target_in_world):
            self.target = target_in_world

    scene = Scene(robot=RobotSpec(start_xy_m=[0.0, 0.0]), passers_by=[PersonSpec(
        name="p", path=PathSpec(samples_txy=[[0.0, 10.0, 4.0], [5.0, 20.0, 8.0]]))])
    meshcat = FakeMeshcat()
    frame_meshcat(meshcat, scene)
    np.testing.assert_allclose(meshcat.target, [10.0, 4.0, 0.0])  # the middle of all points
