"""The whole follow pipeline in closed loop on the thesis's robot-follows-robot scene.

camera -> ArUco detector -> Kalman tracker -> VFH+ -> two PIDs -> wheels, following the
scripted leader robot of ``scenes/leader_robot.yaml`` (renders: about 5 s for 10 s).
"""

from pathlib import Path

import numpy as np
import pytest

from diagrams.follow import run_scene
from follower.evaluation.metrics import true_distance_bearing
from follower.scene import load_scene

ROOT = Path(__file__).resolve().parent.parent.parent
LEADER = ROOT / "scenes" / "leader_robot.yaml"
DURATION_S = 10.0


@pytest.fixture(scope="module")
def leader_run(tmp_path_factory):
    scene = load_scene(LEADER)
    result, _ = run_scene(scene, duration_s=DURATION_S,
                         asset_dir=tmp_path_factory.mktemp("assets"))
    return scene, result


def test_run_completes_with_every_follow_channel(leader_run):
    _, result = leader_run
    assert result.completed
    np.testing.assert_allclose(result.sim_time_s, DURATION_S)
    for name in ("detector.measurement", "tracker.estimate", "tracker.status",
                 "tracker.distance_bearing", "tracker.update_source", "planner.steering",
                 "controller.command", "safety.action",
                 "robot.pose_true", "robot.pose_odometry", "target.marker.pose_true",
                 "leader.pose_true", "robot.clearance"):
        channel = result.recording[name]
        assert np.all(np.isfinite(channel.data)), name
        assert channel.t[-1] == pytest.approx(DURATION_S, abs=0.051), name


def test_keeps_the_reference_distance(leader_run):
    scene, result = leader_run
    m = result.metrics
    reference = scene.follow.controller.reference_distance_m
    assert reference == 1.0
    assert abs(m["mean_distance_m"] - reference) < 0.15, m
    assert m["rmse_distance_m"] < 0.25, m


def test_sees_the_marker_and_turns_towards_it(leader_run):
    _, result = leader_run
    m = result.metrics
    assert m["target_visible_fraction"] > 0.9, m
    assert m["losses"] == 0 and m["reacquired"] is True, m
    # A wrong bearing sign anywhere in the loop would turn away and lose the leader.
    assert m["mean_abs_bearing_rad"] < 0.1, m


def test_follows_the_leader_it_actually_moves(leader_run):
    """The leader drives ~5.5 m in 10 s; the robot covers about as much and ends behind it."""
    _, result = leader_run
    rec = result.recording
    robot, leader = rec["robot.pose_true"].data, rec["leader.pose_true"].data
    leader_path = np.sum(np.linalg.norm(np.diff(leader[:, :2], axis=0), axis=1))
    robot_path = np.sum(np.linalg.norm(np.diff(robot[:, :2], axis=0), axis=1))
    assert leader_path > 5.0
    np.testing.assert_allclose(robot_path, leader_path, rtol=0.1)
    d, phi = true_distance_bearing(rec, rec["robot.pose_true"].t[-1:])
    assert 0.7 < d[0] < 1.4 and abs(phi[0]) < 0.5


def test_no_collision(leader_run):
    _, result = leader_run
    m = result.metrics
    assert m["collisions"] == 0, m
    assert m["min_clearance_m"] > 0.1, m


def test_estimates_are_close_to_the_truth(leader_run):
    _, result = leader_run
    m = result.metrics
    assert m["mean_estimate_error_m"] < 0.15, m
    assert m["odometry_error_m"] < 0.05, m


def test_same_seed_gives_an_identical_recording(tmp_path):
    scene_a, scene_b = load_scene(LEADER), load_scene(LEADER)
    a, _ = run_scene(scene_a, duration_s=2.5, asset_dir=tmp_path / "a")
    b, _ = run_scene(scene_b, duration_s=2.5, asset_dir=tmp_path / "b")
    assert sorted(a.recording) == sorted(b.recording)
    for name, channel in a.recording.items():
        other = b.recording[name]
        assert channel.fields == other.fields, name
        np.testing.assert_array_equal(channel.t, other.t, err_msg=name)
        np.testing.assert_array_equal(channel.data, other.data, err_msg=name)
    # Not a run that did nothing: the robot moved and the marker was seen.
    assert a.recording["robot.pose_true"]["x_m"][-1] > 0.5
    assert np.mean(a.recording["detector.measurement"]["valid"]) > 0.5


def test_when_the_person_stops_the_robot_stops_near_the_reference(tmp_path):
    """scenes/empty.yaml: she walks at 0.8 m/s and slows to a stop at 1 m/s^2 at ~15.8 s.
    The robot follows within 0.1 m of the reference while she walks (the braking cap leaves
    room for her own stop, which the IMM tracker sees within ~0.15 s), stops at > 0.8 m
    behind her (measured 0.85 m; the walk at 1.07 m), and then backs off towards the reference
    (rule 4: nothing behind)."""
    scene = load_scene(ROOT / "scenes" / "empty.yaml")
    result, _ = run_scene(scene, duration_s=20.0, asset_dir=tmp_path)
    rec = result.recording
    t = rec["robot.pose_true"].t
    d, _ = true_distance_bearing(rec, t)
    walking = (t > 5.0) & (t < 15.0)
    assert abs(np.mean(d[walking]) - 1.0) < 0.1  # it does follow while she walks
    assert np.min(d[t > 15.0]) > 0.8
    assert abs(d[-1] - 1.0) < 0.1  # and ends near the reference
