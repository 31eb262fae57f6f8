"""`follower tune`: the tuning copy of a scene, the loop's error, bad input, and one real run."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from diagrams.cli import main
from diagrams.tune import (
    excitation,
    loop_error,
    tuning_copy_data,
    tuning_overrides,
)
from follower.control.tuning import thesis_table_4_3, ziegler_nichols_classic
from follower.conventions import TrackStatus
from follower.errors import UserError
from follower.recording import Recording
from follower.scene import load_scene, load_scene_text, scene_to_yaml
from follower.sweep.overrides import apply_overrides

SCENES = Path(__file__).resolve().parents[2] / "scenes"


def tune_cli(*args) -> int:
    return main(["tune", *[str(a) for a in args]])


def test_the_tuning_copy_empties_the_world_and_makes_the_loop_p_only():
    park = load_scene(SCENES / "thesis_park.yaml")
    for loop in ("distance", "bearing"):
        motion = excitation(loop, park, speed_mps=0.8, offset_m=0.5, duration_s=10.0)
        copy = load_scene_text(yaml.safe_dump(tuning_copy_data(park, loop, motion)))
        assert copy.passers_by == [] and copy.obstacles == [] and copy.variation is None
        pid = getattr(copy.follow.controller, f"{loop}_pid")
        assert pid.ki == 0.0 and pid.kd == 0.0 and pid.dead_band == 0.0
        other = "bearing" if loop == "distance" else "distance"
        assert getattr(copy.follow.controller, f"{other}_pid") == \
            getattr(park.follow.controller, f"{other}_pid")  # the other loop as it was
        path = copy.target.path
        assert path.samples_txy == [] and path.speed_mps == 0.8 and path.start_time_s == 0.0
        np.testing.assert_allclose(path.waypoints_m[0], motion["start_xy_m"])
        # Everything else of the robot is the scene's.
        assert copy.robot == park.robot and copy.follow.camera == park.follow.camera
    c = load_scene_text(yaml.safe_dump(tuning_copy_data(park, "distance", motion))
                        ).follow.controller
    assert not c.velocity_feedforward and c.braking_decel_mps2 == 0.0
    assert c.max_reverse_mps == park.follow.controller.distance_pid.output_limit
    assert not load_scene_text(yaml.safe_dump(tuning_copy_data(park, "distance", motion))
                               ).follow.safety.enabled
    assert load_scene_text(yaml.safe_dump(tuning_copy_data(park, "bearing", motion))
                           ).follow.safety.enabled
    assert set(tuning_overrides("bearing", park)) == {
        f"follow.controller.bearing_pid.{k}" for k in ("ki", "kd", "dead_band")} | {
        "follow.controller.bearing_feedforward"}


def test_the_excitation_starts_the_target_off_the_reference_along_the_robots_heading():
    scene = load_scene(SCENES / "empty.yaml")
    scene.robot.start_xy_m = [2.0, 1.0]
    scene.robot.start_yaw_deg = 90.0  # facing +y of the scene
    d_ref = scene.follow.controller.reference_distance_m
    m = excitation("distance", scene, speed_mps=0.8, offset_m=0.5, duration_s=10.0)
    np.testing.assert_allclose(m["start_xy_m"], [2.0, 1.0 + d_ref + 0.5], atol=1e-12)
    direction = np.subtract(m["end_xy_m"], m["start_xy_m"])
    np.testing.assert_allclose(direction / np.linalg.norm(direction), [0.0, 1.0], atol=1e-12)
    assert np.linalg.norm(direction) >= 0.8 * 10.0  # never runs out during a trial
    m = excitation("bearing", scene, speed_mps=0.8, offset_m=0.25, duration_s=10.0)
    np.testing.assert_allclose(m["start_xy_m"], [2.0 - 0.25, 1.0 + d_ref], atol=1e-12)  # left


def test_a_leader_drives_the_excitation():
    scene = load_scene(SCENES / "leader_robot.yaml")
    motion = excitation("distance", scene, speed_mps=0.6, offset_m=0.5, duration_s=10.0)
    copy = load_scene_text(yaml.safe_dump(tuning_copy_data(scene, "distance", motion)))
    np.testing.assert_allclose(copy.leader.start_xy_m, [1.5, 0.0])
    assert [(d.v_mps, d.omega_radps) for d in copy.leader.drive] == [(0.6, 0.0)]
    assert copy.leader.drive[0].duration_s * 0.6 == pytest.approx(
        math.dist(motion["start_xy_m"], motion["end_xy_m"]))


def recording(status, distance, bearing, dt=0.1):
    r = Recording()
    t = np.arange(len(status)) * dt
    r.add("tracker.status", t, np.asarray(status, float)[:, None], ("status",))
    r.add("tracker.distance_bearing", t, np.column_stack([distance, bearing]),
          ("distance_m", "bearing_rad"))
    return r


def test_the_loop_error_is_the_controllers_from_the_first_detection_nan_when_lost():
    W, T, C, L = (TrackStatus.WAITING, TrackStatus.TRACKING, TrackStatus.COASTING,
                  TrackStatus.LOST)
    r = recording([W, W, T, T, C, L, T], [1.0, 1.0, 1.5, 1.4, 1.3, 1.2, 1.1],
                  [0.0, 0.0, 0.3, 0.2, 0.1, 0.0, -0.1])
    t, e = loop_error(r, "distance", 1.0)
    np.testing.assert_allclose(t, [0.2, 0.3, 0.4, 0.5, 0.6])
    np.testing.assert_allclose(e, [0.5, 0.4, 0.3, np.nan, 0.1], equal_nan=True)
    t, e = loop_error(r, "bearing", 0.0)
    np.testing.assert_allclose(e, [0.3, 0.2, 0.1, np.nan, -0.1], equal_nan=True)
    with pytest.raises(UserError, match="never saw the target"):
        loop_error(recording([W, W], [1.0, 1.0], [0.0, 0.0]), "distance", 1.0)


@pytest.mark.parametrize("args, message", [
    (["scenes/empty.yaml", "--loop", "heading"], "--loop: must be distance or bearing"),
    (["scenes/odometry_square.yaml"], "does not follow a marker"),
    (["scenes/empty.yaml", "--speed", "-1"], "--speed: must be in [0, 2.5]"),
    (["scenes/empty.yaml", "--rel-tol", "0"], "--rel-tol: must be in (0, 0.5]"),
    (["scenes/empty.yaml", "--trial-duration", "nan"], "--trial-duration"),
    (["scenes/no_such_scene.yaml"], "cannot read scene file"),
])
def test_bad_input_exits_2_with_one_line(args, message, capfd, monkeypatch):
    monkeypatch.chdir(SCENES.parent)
    assert tune_cli(*args) == 2
    err = capfd.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err


def test_out_must_be_a_file(tmp_path, capfd):
    assert tune_cli(SCENES / "empty.yaml", "--out", tmp_path) == 2
    assert "is a folder" in capfd.readouterr().err


@pytest.mark.slow
def test_tune_finds_the_bearing_loops_critical_gain_on_a_scene(tmp_path, capfd):
    """End to end, kept short: the bearing loop of ``empty`` from Kp = 12 (its search
    doubles to 24, then bisects to 20 % width), 5 s trials.

    ``follower tune scenes/empty.yaml --loop bearing`` (10 s trials, 5 %) measures
    K_pc = 15 and P_c = 0.54 s there; the coarse search must land in the same place. (The
    period depends on the amplitude, this loop saturating at 1.2 rad/s, and on the distance
    loop it runs beside: with the braking cap's 0.2 m margin, P_c = 0.80 s.)
    """
    # The conditions of that measurement (README): a 10 Hz camera and a 1.2 rad/s limit; at
    # 20 Hz the loop's delay halves and K_pc is about 30.
    data = apply_overrides(yaml.safe_load(scene_to_yaml(load_scene(SCENES / "empty.yaml"))),
                           {"follow.controller.bearing_pid.kp": 12.0,
                            "follow.detector.rate_hz": 10.0,
                            "follow.controller.bearing_pid.output_limit": 1.2})
    scene_path = tmp_path / "empty_kp12.yaml"
    scene_path.write_text(yaml.safe_dump(data))
    out = tmp_path / "tune" / "bearing.json"
    assert tune_cli(scene_path, "--loop", "bearing", "--trial-duration", 5, "--rel-tol", 0.2,
                    "--out", out) == 0
    printed = capfd.readouterr().out
    result = json.loads(out.read_text())
    K, P = result["critical_gain"], result["critical_period_s"]
    assert result["loop"] == "bearing" and result["trials"][0]["kp"] == 12.0
    low, high = result["bracket"]
    assert high == K and (high - low) / high <= 0.2
    assert 14.0 <= K <= 24.0 and 0.45 <= P <= 1.1
    verdicts = {t["kp"]: t["verdict"] for t in result["trials"]}
    assert verdicts[low] in ("decaying", "settled")
    assert verdicts[high] in ("sustained", "growing")
    for kind, gains in ziegler_nichols_classic(K, P).items():
        assert result["ziegler_nichols"][kind] == pytest.approx(gains.to_dict())
    for kind, gains in thesis_table_4_3(K, P, 0.1).items():
        assert result["thesis_table_4_3"][kind] == pytest.approx(gains.to_dict())
    # The scene's own gains (its kp, the default ki and kd), not the trials' (I = 0).
    assert result["current_gains"] == {"kp": 12.0, "ki": 0.5, "kd": 0.05}
    assert f"critical gain K_pc = {K:.4g}" in printed
    assert "K_pc in place of Kp" in printed and "classic rule" in printed
