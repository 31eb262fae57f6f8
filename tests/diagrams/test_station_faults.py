"""Sensor faults in the station and in closed loop (issue 9).

No fault set: the station holds no fault system (runs are the fault-free ones, bit for bit).
Wheel slip: the odometry's error is the documented ``|f| L``. A camera blackout: the
detector sees nothing for its duration, the robot coasts, and it never drives into the
obstacles on its lidar. The faulted park: 0 collisions, re-acquired.
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from diagrams.follow import run_scene
from diagrams.station import build_station
from follower.control.safety import SafetyParams
from follower.scene import load_scene, load_scene_text, scene_to_yaml
from follower.scene_spec import FaultsSpec

ROOT = Path(__file__).resolve().parents[2]
FAULT_SYSTEMS = {"camera_noise", "camera_faults", "lidar_faults", "encoder_faults"}


def system_names(diagram) -> set[str]:
    return {s.get_name() for s in diagram.GetSystems()}


@pytest.mark.parametrize("faults, expected", [
    (FaultsSpec(), set()),
    (FaultsSpec(image_noise_sigma=3.0), {"camera_noise"}),
    (FaultsSpec(camera_blackouts_s=[[1.0, 2.0]]), {"camera_faults"}),
    (FaultsSpec(frame_drop_probability=0.1), {"camera_faults"}),
    (FaultsSpec(lidar_beam_dropout_probability=0.1), {"lidar_faults"}),
    (FaultsSpec(lidar_extra_noise_sigma_m=0.02), {"lidar_faults"}),
    (FaultsSpec(encoder_noise_rad=0.001), {"encoder_faults"}),
    (FaultsSpec(wheel_slip_fraction=0.02), {"encoder_faults"}),
])
def test_a_fault_system_only_for_the_faults_set(faults, expected, tmp_path):
    scene = load_scene(ROOT / "scenes" / "empty.yaml")
    scene.faults = faults
    names = system_names(build_station(scene, asset_dir=tmp_path).diagram)
    assert names & FAULT_SYSTEMS == expected
    clean = system_names(build_station(load_scene(ROOT / "scenes" / "empty.yaml"),
                                       asset_dir=tmp_path / "clean").diagram)
    assert names - expected == clean  # nothing else changes


def test_the_faulted_park_is_the_park_with_faults():
    park = load_scene(ROOT / "scenes" / "thesis_park.yaml")
    faulted = load_scene(ROOT / "scenes" / "thesis_park_faults.yaml")
    assert faulted.faults == FaultsSpec(camera_blackouts_s=[[11.0, 13.0]],
                                        frame_drop_probability=0.2)
    same = dataclasses.replace(faulted, name=park.name, description=park.description,
                               faults=park.faults)
    assert scene_to_yaml(same) == scene_to_yaml(park)


STRAIGHT = """\
duration_s: 6.0
robot:
  drive: [{duration_s: 5.0, v_mps: 0.6}]
faults: {wheel_slip_fraction: %s}
"""


def test_odometry_error_grows_as_the_documented_slip_predicts(tmp_path):
    """A straight 3 m drive: the odometry reads (1 + f) L, an error of |f| L."""
    errors, lengths = {}, {}
    for f in (0.0, 0.05, -0.1):
        scene = load_scene_text(STRAIGHT % f, filename="straight.yaml")
        result, _ = run_scene(scene, duration_s=6.0, asset_dir=tmp_path / str(f))
        errors[f] = result.metrics["odometry_error_m"]
        lengths[f] = result.metrics["path_length_m"]
    assert lengths[0.0] == pytest.approx(2.9, abs=0.2)
    assert errors[0.0] < 0.01
    for f in (0.05, -0.1):
        np.testing.assert_allclose(errors[f], abs(f) * lengths[f], rtol=0.05, atol=0.01)


BLACKOUT_BEHIND_A_WALL = """\
name: blackout_wall
seed: 3
duration_s: 14.0
target:
  name: alice
  path: {waypoints_m: [[1.3, 0.0], [9.0, 0.0]], speed_mps: 0.9, start_time_s: 1.0}
  marker: {marker: {aruco_id: 0}}
obstacles:   # she walks through it; the robot must not
  - {name: wall, shape: box, size_m: [0.3, 3.0, 1.2], xy_m: [4.5, 0.0]}
faults:
  camera_blackouts_s: [[3.5, 11.0]]   # from just before she reaches the wall
  frame_drop_probability: 0.2
"""


@pytest.mark.slow
def test_blind_the_robot_coasts_and_stops_rather_than_drive_into_the_wall(tmp_path):
    scene = load_scene_text(BLACKOUT_BEHIND_A_WALL, filename="blackout_wall.yaml")
    result, _ = run_scene(scene, duration_s=scene.duration_s, asset_dir=tmp_path)
    rec = result.recording
    measurement = rec["detector.measurement"]
    blind = (measurement.t > 3.55) & (measurement.t < 11.0)
    assert not measurement.data[blind, 0].any()  # no detection during the blackout
    assert rec["robot.pose_true"].data[:, 0].max() > 3.0  # it drove on towards the wall blind
    assert result.metrics["collisions"] == 0
    # It stopped short: searching, it went back to where she was last seen, beside the
    # wall (the planner leaves out returns near the target's estimate, lost or not), and
    # safety rule 5 stopped it outside its stop margin (0.19 m; 0.54 m with the bearing
    # PID limited to 1.2 rad/s, which searched another way).
    safety = SafetyParams()
    assert result.metrics["min_clearance_m"] > safety.obstacle_stop_m + safety.obstacle_margin_m


@pytest.mark.slow
def test_the_faulted_park_has_no_collision_and_reacquires(tmp_path):
    """thesis_park with a 2 s blackout after the first turn and 20 % frame drops."""
    scene = load_scene(ROOT / "scenes" / "thesis_park_faults.yaml")
    result, _ = run_scene(scene, duration_s=scene.duration_s, asset_dir=tmp_path)
    m = result.metrics
    assert m["collisions"] == 0 and m["reacquired"] is True
    measurement = result.recording["detector.measurement"]
    blind = (measurement.t > 11.05) & (measurement.t < 13.0)
    assert not measurement.data[blind, 0].any()
    seen_elsewhere = measurement.data[measurement.t < 8.0, 0].mean()
    assert 0.6 < seen_elsewhere < 0.9  # ~80 % of frames arrive, most show the marker
