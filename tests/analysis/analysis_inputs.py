"""Inputs of the analysis tests (imported by conftest.py and the tests): a synthetic run with
known arrays, odd mounts and an odd world frame (so a figure that used a constant instead of
meta.json would be caught), and the rows of a small sweep."""

import math

import numpy as np

from follower.control.safety_params import BRAKING_CAP, OBSTACLE, YIELDING
from follower.conventions import TrackStatus
from follower.recording import Recording
from follower.scene import MarkerPlacement, ObstacleSpec, PersonSpec, Scene

# W sits at (2, 1) in the scene, turned +90 deg: a scene point (3, 2) is (1, -1) in W.
WORLD_IN_SCENE = {"x_m": 2.0, "y_m": 1.0, "yaw_rad": math.pi / 2}
CAMERA_XYZ_B = [0.5, 0.1, 0.9]  # not the model's 0.12 m: the figures must read meta.json
LIDAR_XYZ_B, LIDAR_YAW_B = [-0.1, 0.05, 0.2], math.pi / 2
LOST_FROM_S, LOST_TO_S = 2.0, 2.5  # tracker LOST (after coasting from 1.5 s)
UNSEEN_FROM_S, UNSEEN_TO_S = 1.5, 2.5  # no detection
YIELDING_S, BRAKING_S, OBSTACLE_FROM_S = (1.0, 1.5), (2.0, 2.25), 3.9  # safety rules acting


def synthetic_recording() -> Recording:
    rec = Recording()
    t = np.round(np.arange(0.0, 4.0 + 1e-9, 0.05), 10)
    n = len(t)
    heading = 0.3 * np.sin(t)
    x, y = 0.5 * t, 0.2 * t**2
    rec.add("robot.pose_true", t, np.c_[x, y, heading], ("x_m", "y_m", "heading_rad"))
    rec.add("robot.pose_odometry", t, np.c_[x + 0.01 * t, y - 0.02 * t, heading + 0.001 * t],
            ("x_m", "y_m", "heading_rad"))
    marker = np.c_[x + 1.5, y + 0.4 * np.cos(t), np.zeros(n)]
    rec.add("target.marker.pose_true", t, marker, ("x_m", "y_m", "heading_rad"))
    rec.add("person.alice.pose_true", t, marker, ("x_m", "y_m", "heading_rad"))
    rec.add("person.bob.pose_true", t, np.c_[3.0 - t, -1.0 + 0 * t, 0 * t],
            ("x_m", "y_m", "heading_rad"))
    stamp = np.floor(t / 0.1 + 1e-9) * 0.1
    valid = ~((t >= UNSEEN_FROM_S) & (t < UNSEEN_TO_S))
    valid[:2] = False  # the first detection at 0.1 s
    range_m = np.where(valid, 1.4 + 0.1 * np.sin(3 * t), 0.0)
    bearing = np.where(valid, 0.2 * np.cos(2 * t), 0.0)
    rec.add("detector.measurement", t, np.c_[valid, range_m, bearing, np.where(valid, stamp, 0)],
            ("valid", "range_m", "bearing_rad", "stamp_s"))
    rec.add("tracker.estimate", t, np.c_[marker[:, 0] + 0.1 * np.sin(t), marker[:, 1] - 0.05,
                                         np.full(n, 0.5), np.zeros(n)],
            ("x_m", "y_m", "vx_mps", "vy_mps"))
    status = np.where(t < 0.2, TrackStatus.WAITING, TrackStatus.TRACKING).astype(float)
    status[(t >= UNSEEN_FROM_S) & (t < LOST_FROM_S)] = TrackStatus.COASTING
    status[(t >= LOST_FROM_S) & (t < LOST_TO_S)] = TrackStatus.LOST
    rec.add("tracker.status", t, status[:, None], ("status",))
    rec.add("tracker.range_bearing", t, np.c_[1.3 + 0.1 * t, 0.1 * np.sin(t)],
            ("distance_m", "bearing_rad"))
    rec.add("planner.steering", t, np.c_[0.2 * np.sin(t), t < 2, 1 - 0.1 * t],
            ("direction_rad", "free_way", "speed_factor"))
    rec.add("controller.command", t, np.c_[0.5 + 0 * t, 0.1 * np.cos(t)],
            ("v_mps", "omega_radps"))
    rec.add("robot.command", t, np.c_[np.minimum(0.5, 0.3 * t), 0.1 * np.cos(t)],
            ("v_mps", "omega_radps"))
    rule = np.zeros(n)
    rule[(t >= YIELDING_S[0]) & (t < YIELDING_S[1])] = YIELDING
    rule[(t >= BRAKING_S[0]) & (t < BRAKING_S[1])] = BRAKING_CAP
    rule[t >= OBSTACLE_FROM_S] = OBSTACLE
    rec.add("safety.action", t, rule[:, None], ("rule",))
    clearance = 0.5 + np.abs(t - 1.0)
    rec.add("robot.clearance", t, np.c_[clearance, np.zeros(n)], ("min_distance_m", "in_contact"))
    ts = np.round(np.arange(0.0, 4.0 + 1e-9, 0.1), 10)
    scans = np.full((len(ts), 36), 10.0)
    scans[:, 3:7] = 1.2  # a wall segment to the mount's left-front
    scans[:, 20:23] = 2.0 + 0.1 * ts[:, None]
    rec.add("lidar.scan", ts, scans, tuple(f"range_{k:03d}_m" for k in range(36)))
    return rec


def synthetic_meta() -> dict:
    return {"scene_name": "synthetic", "seed": 7, "completed": True, "sim_time_s": 4.0,
            "wall_time_s": 1.0, "world_frame_in_scene": dict(WORLD_IN_SCENE),
            "robot": {"wheel_radius_m": 0.1, "half_track_m": 0.2, "camera_xyz_B_m": CAMERA_XYZ_B,
                      "camera_rpy_B_rad": [-math.pi / 2, 0.0, -math.pi / 2],
                      "lidar_xyz_B_m": LIDAR_XYZ_B, "lidar_yaw_B_rad": LIDAR_YAW_B,
                      "footprint_radius_m": 0.31},
            "lidar": {"num_beams": 36, "rate_hz": 10.0, "max_range_m": 10.0}}


def synthetic_scene() -> Scene:
    scene = Scene(name="synthetic", target=PersonSpec(name="alice", marker=MarkerPlacement()),
                  passers_by=[PersonSpec(name="bob")],
                  obstacles=[
        ObstacleSpec(name="crate", shape="box", size_m=[1.0, 0.4, 0.5], xy_m=[3.0, 2.0],
                     yaw_deg=30.0),
        ObstacleSpec(name="bush", shape="sphere", size_m=[0.3], xy_m=[1.0, -2.0], solid=False)])
    scene.follow.controller.reference_distance_m = 1.25
    return scene



SET_KEY = "follow.controller.distance_pid.kp"


def sweep_rows() -> list[dict]:
    """2 scenes x 2 values of SET_KEY x 3 runs; one run failed (its metrics are empty)."""
    from follower.evaluation.metrics import METRIC_KEYS

    rows = []
    for scene in ("empty", "thesis_park"):
        for k, kp in enumerate((0.8, 1.2)):
            for seed in range(3):
                metrics = {m: None for m in METRIC_KEYS}
                error = "RuntimeError: boom" if (scene, kp, seed) == ("empty", 1.2, 2) else ""
                if not error:
                    metrics.update({m: 0.5 + k + 0.1 * seed + (scene == "empty")
                                    for m in METRIC_KEYS})
                    metrics.update(success=seed != 1, collisions=seed, reacquired=True)
                rows.append({"run_id": f"{scene}-{k}-{seed}", "scene": scene,
                             "variant_seed": seed, SET_KEY: kp, **metrics, "error": error})
    return rows
