"""follow_metrics / compute_metrics on recordings built by hand with known answers."""

import json
import math

import numpy as np

from follower.conventions import TrackStatus
from follower.evaluation.metrics import (
    METRIC_KEYS,
    bearing_shares,
    compute_metrics,
    follow_metrics,
    odometry_error_m,
    true_distance_bearing,
)
from follower.recording import Recording

DT = 0.05
N = 101  # 0 .. 5 s
T = np.arange(N) * DT
TRACKING, COASTING = TrackStatus.TRACKING, TrackStatus.COASTING

DESIGN_KEYS = {
    "mean_distance_m", "rmse_distance_m", "mean_bearing_rad", "mean_abs_bearing_rad",
    "mean_estimate_error_m", "odometry_error_m", "collisions", "min_clearance_m",
    "target_visible_fraction", "tracked_fraction", "losses", "max_loss_s", "reacquired",
    "sim_time_s",
    "wall_time_s", "real_time_factor",
    # benchmark metrics (DESIGN.md; the sweep issue)
    "success", "time_in_follow_band_fraction", "other_person_intrusion_s", "identity_switches",
    "min_target_distance_m", "search_time_s", "path_length_m"}


def make_recording(*, robot=None, marker=None, valid=None, status=None, estimate=None,
                   odometry=None, clearance=None, bearing_rad=None, distance_m=1.2):
    """A follow run: by default the robot drives along +x at 0.5 m/s with heading 0 and the
    marker is ``distance_m`` away from it (at ``bearing_rad`` if given), always detected."""
    if robot is None:
        robot = np.c_[0.5 * T, np.zeros(N), np.zeros(N)]
    if marker is None:
        phi = np.zeros(N) if bearing_rad is None else np.broadcast_to(bearing_rad, (N,))
        theta = robot[:, 2] + phi
        marker = np.c_[robot[:, 0] + distance_m * np.cos(theta),
                       robot[:, 1] + distance_m * np.sin(theta),
                       np.zeros(N)]
    if valid is None:
        valid = np.ones(N)
    if status is None:
        status = np.where(np.cumsum(valid) > 0, TRACKING, TrackStatus.WAITING)
    if estimate is None:
        estimate = np.c_[marker[:, :2], np.zeros((N, 2))]
    rec = Recording()
    rec.add("robot.pose_true", T, robot, ("x_m", "y_m", "heading_rad"))
    rec.add("target.marker.pose_true", T, marker, ("x_m", "y_m", "heading_rad"))
    rec.add("detector.measurement", T, np.c_[valid, np.ones(N), np.zeros(N), T],
            ("valid", "range_m", "bearing_rad", "stamp_s"))
    rec.add("tracker.status", T, np.asarray(status, float), ("status",))
    rec.add("tracker.estimate", T, estimate, ("x_m", "y_m", "vx_mps", "vy_mps"))
    if odometry is not None:
        rec.add("robot.pose_odometry", T, odometry, ("x_m", "y_m", "heading_rad"))
    if clearance is not None:
        rec.add("robot.clearance", T, clearance, ("min_distance_m", "in_contact"))
    return rec


def test_constant_distance_gives_its_mean_and_rmse():
    m = follow_metrics(make_recording(distance_m=1.2))
    np.testing.assert_allclose(m["mean_distance_m"], 1.2)
    np.testing.assert_allclose(m["rmse_distance_m"], 0.2)
    np.testing.assert_allclose([m["mean_bearing_rad"], m["mean_abs_bearing_rad"]], [0, 0],
                               atol=1e-12)
    assert m["target_visible_fraction"] == 1.0
    assert m["losses"] == 0 and m["reacquired"] is True
    np.testing.assert_allclose(m["mean_estimate_error_m"], 0.0, atol=1e-12)


def test_rmse_is_about_the_given_reference():
    m = follow_metrics(make_recording(distance_m=1.2), reference_distance_m=1.5)
    np.testing.assert_allclose(m["rmse_distance_m"], 0.3)


def test_varying_distance_mean_and_rmse_vs_numpy():
    d = 1.0 + 0.3 * np.sin(2 * np.pi * T / 5.0) + 0.1
    robot = np.c_[0.5 * T, np.zeros(N), np.zeros(N)]
    marker = np.c_[robot[:, 0] + d, np.zeros(N), np.zeros(N)]
    m = follow_metrics(make_recording(robot=robot, marker=marker))
    np.testing.assert_allclose(m["mean_distance_m"], np.mean(d))
    np.testing.assert_allclose(m["rmse_distance_m"], np.sqrt(np.mean((d - 1.0) ** 2)))


def test_distance_is_the_straight_line_one_in_a_turned_robot_frame():
    # Robot heading 2.5 rad at (3, -1); marker 1.2 m away, 0.3 rad to its left: distance
    # 1.2 (straight line, not the forward r cos(phi) of eq. 3.21), phi = +0.3 (left).
    h = 2.5
    robot = np.tile([3.0, -1.0, h], (N, 1))
    m = follow_metrics(make_recording(robot=robot, bearing_rad=0.3, distance_m=1.2))
    np.testing.assert_allclose(m["mean_distance_m"], 1.2)
    np.testing.assert_allclose([m["mean_bearing_rad"], m["mean_abs_bearing_rad"]], [0.3, 0.3])


def test_true_distance_bearing_wraps_across_pi():
    robot = np.tile([0.0, 0.0, 3.0], (N, 1))  # heading ~ +172 deg
    theta = 3.0 + 0.4  # past +pi: atan2 gives a negative angle
    marker = np.tile([2 * math.cos(theta), 2 * math.sin(theta), 0.0], (N, 1))
    rec = make_recording(robot=robot, marker=marker)
    d, phi = true_distance_bearing(rec, T)
    np.testing.assert_allclose(phi, 0.4)
    np.testing.assert_allclose(d, 2.0)


def test_a_target_beside_the_robot_is_at_its_straight_line_distance():
    # 1 m to the right: the forward distance would be 0, the metric says 1.
    robot = np.zeros((N, 3))
    marker = np.tile([0.0, -1.0, 0.0], (N, 1))
    m = follow_metrics(make_recording(robot=robot, marker=marker))
    np.testing.assert_allclose([m["mean_distance_m"], m["rmse_distance_m"]], [1.0, 0.0],
                               atol=1e-12)
    np.testing.assert_allclose(m["mean_bearing_rad"], -math.pi / 2)


def test_bearing_sign_and_mean_abs_with_alternating_sides():
    phi = np.where(np.arange(N) % 2 == 0, 0.2, -0.1)
    m = follow_metrics(make_recording(bearing_rad=phi))
    np.testing.assert_allclose(m["mean_bearing_rad"], np.mean(phi))
    np.testing.assert_allclose(m["mean_abs_bearing_rad"], np.mean(np.abs(phi)))
    assert m["mean_bearing_rad"] > 0  # more of it on the left


def test_bearing_is_averaged_over_detected_frames_only():
    valid = np.ones(N)
    valid[40:60] = 0.0
    phi = np.where(valid > 0, 0.05, 0.8)  # far off while unseen
    m = follow_metrics(make_recording(bearing_rad=phi, valid=valid))
    np.testing.assert_allclose(m["mean_bearing_rad"], 0.05)
    np.testing.assert_allclose(m["target_visible_fraction"], 81 / 101)


def test_bearing_shares_split_the_mean_bearing_by_the_way_and_add_up_to_it():
    # 0-1 s: the way blocked, her 0.3 rad to the right; 1-4 s: free and driving, 0.01 rad
    # left; 4-5 s: free and standing, 0.006 rad left; 2-2.5 s: the marker unseen (0.5 rad).
    blocked, standing = T < 1.0 - 1e-9, T >= 4.0 - 1e-9
    phi = np.where(blocked, -0.3, np.where(standing, 0.006, 0.01))
    valid = np.ones(N)
    valid[(T >= 2.0) & (T < 2.5)] = 0.0
    phi = np.where(valid > 0, phi, 0.5)
    rec = make_recording(bearing_rad=phi, valid=valid)
    rec.add("planner.steering", T, np.c_[np.zeros(N), ~blocked, np.ones(N)],
            ("direction_rad", "free_way", "speed_factor"))
    rec.add("robot.command", T, np.c_[np.where(standing, 0.0, 0.8), np.zeros(N)],
            ("v_mps", "omega_radps"))
    shares = bearing_shares(rec)
    seen = valid > 0
    n = np.count_nonzero(seen)
    np.testing.assert_allclose(shares["blocked_rad"], -0.3 * np.count_nonzero(blocked & seen) / n)
    np.testing.assert_allclose(shares["free_moving_rad"],
                               0.01 * np.count_nonzero(~blocked & ~standing & seen) / n)
    np.testing.assert_allclose(shares["free_standing_rad"],
                               0.006 * np.count_nonzero(standing & seen) / n)
    np.testing.assert_allclose(shares["blocked_fraction"], np.count_nonzero(blocked) / n)
    free = ~blocked & seen
    np.testing.assert_allclose(shares["free_mean_rad"], np.mean(phi[free]))
    total = shares["blocked_rad"] + shares["free_moving_rad"] + shares["free_standing_rad"]
    np.testing.assert_allclose(total, follow_metrics(rec)["mean_bearing_rad"], atol=1e-12)
    assert shares["free_mean_rad"] > 0.0 > follow_metrics(rec)["mean_bearing_rad"]


def test_metrics_start_at_the_first_detection():
    # The robot waits 1 s with the marker 3 m away and unseen; then it is 1.2 m away and seen.
    valid = (T >= 1.0).astype(float)
    d = np.where(T >= 1.0, 1.2, 3.0)
    robot = np.zeros((N, 3))
    marker = np.c_[d, np.zeros(N), np.zeros(N)]
    estimate = np.c_[np.where(T >= 1.0, 1.2, 0.0), np.zeros((N, 3))]  # estimate 0 before
    m = follow_metrics(make_recording(robot=robot, marker=marker, valid=valid,
                                      estimate=estimate))
    np.testing.assert_allclose(m["mean_distance_m"], 1.2)
    np.testing.assert_allclose(m["rmse_distance_m"], 0.2)
    np.testing.assert_allclose(m["mean_estimate_error_m"], 0.0, atol=1e-12)
    np.testing.assert_allclose(m["max_loss_s"], DT)  # after t0 every frame is seen


def test_visible_fraction_starts_at_the_first_detection():
    valid = (T >= 1.0).astype(float)
    m = follow_metrics(make_recording(valid=valid))
    np.testing.assert_allclose(m["target_visible_fraction"], 1.0)


def test_estimate_error_is_the_mean_euclidean_distance():
    rec = make_recording()
    marker = rec["target.marker.pose_true"].data
    offset = np.where(np.arange(N)[:, None] < 50, [0.3, 0.4], [0.0, -0.1])
    estimate = np.c_[marker[:, :2] + offset, np.ones((N, 2))]
    m = follow_metrics(make_recording(estimate=estimate))
    np.testing.assert_allclose(m["mean_estimate_error_m"], (50 * 0.5 + 51 * 0.1) / N)


def test_a_lost_episode_is_counted_once_and_reacquired():
    valid = np.ones(N)
    valid[30:60] = 0.0  # unseen from t = 1.5 to 2.95 s
    status = np.full(N, TRACKING)
    status[30:45] = COASTING
    status[45:60] = TrackStatus.LOST  # one episode, 15 samples long
    m = follow_metrics(make_recording(valid=valid, status=status))
    assert m["losses"] == 1
    assert m["reacquired"] is True
    # Last detection at t[29] = 1.45 s, next at t[60] = 3.0 s.
    np.testing.assert_allclose(m["max_loss_s"], T[60] - T[29])
    np.testing.assert_allclose(m["target_visible_fraction"], 71 / 101)


def test_two_lost_episodes_and_the_longest_gap():
    valid = np.ones(N)
    valid[10:20] = 0.0
    valid[50:75] = 0.0
    status = np.full(N, TRACKING)
    status[15:20] = TrackStatus.LOST
    status[60:75] = TrackStatus.LOST
    m = follow_metrics(make_recording(valid=valid, status=status))
    assert m["losses"] == 2 and m["reacquired"] is True
    np.testing.assert_allclose(m["max_loss_s"], T[75] - T[49])


def test_a_loss_until_the_end_is_not_reacquired():
    valid = np.ones(N)
    valid[70:] = 0.0
    status = np.full(N, TRACKING)
    status[80:] = TrackStatus.LOST
    m = follow_metrics(make_recording(valid=valid, status=status))
    assert m["losses"] == 1
    assert m["reacquired"] is False
    np.testing.assert_allclose(m["max_loss_s"], T[-1] - T[69])


def test_reacquired_needs_a_detection_after_every_loss():
    valid = np.ones(N)
    valid[20:30] = 0.0
    valid[80:] = 0.0
    status = np.full(N, TRACKING)
    status[25:30] = TrackStatus.LOST  # reacquired at t[30]
    status[90:] = TrackStatus.LOST  # never
    m = follow_metrics(make_recording(valid=valid, status=status))
    assert m["losses"] == 2 and m["reacquired"] is False


def test_never_seen():
    m = follow_metrics(make_recording(valid=np.zeros(N), status=np.zeros(N)))
    assert m["target_visible_fraction"] == 0.0
    assert m["losses"] == 0 and m["reacquired"] is False
    np.testing.assert_allclose(m["max_loss_s"], T[-1])
    assert "mean_distance_m" not in m


def test_odometry_error_at_the_last_common_sample():
    rec = make_recording()
    true = rec["robot.pose_true"].data
    odometry = true + np.c_[np.linspace(0, 0.03, N), np.linspace(0, -0.04, N), np.zeros(N)]
    rec = make_recording(odometry=odometry)
    np.testing.assert_allclose(odometry_error_m(rec), 0.05)


def full_recording():
    rec = make_recording(distance_m=1.1, odometry=np.c_[0.5 * T + 0.01, np.zeros((N, 2))],
                         clearance=np.c_[np.linspace(2.0, 0.4, N), np.zeros(N)])
    return rec


def test_compute_metrics_has_exactly_the_design_keys_and_is_json_ready():
    rec = full_recording()
    m = compute_metrics(rec, sim_time_s=5.0, wall_time_s=2.0)
    assert set(m) == DESIGN_KEYS
    np.testing.assert_allclose(m["mean_distance_m"], 1.1)
    np.testing.assert_allclose(m["odometry_error_m"], 0.01)
    np.testing.assert_allclose(m["min_clearance_m"], 0.4)
    np.testing.assert_allclose(m["real_time_factor"], 2.5)
    assert m["collisions"] == 0 and m["sim_time_s"] == 5.0 and m["wall_time_s"] == 2.0
    assert isinstance(m["collisions"], int) and isinstance(m["losses"], int)
    assert isinstance(m["reacquired"], bool)
    text = json.dumps(m, allow_nan=False)
    assert json.loads(text) == m


def test_compute_metrics_counts_collisions_and_passes_the_reference():
    rec = full_recording()
    contact = np.zeros(N)
    contact[10:15] = 1.0
    contact[40:41] = 1.0
    rec.add("robot.clearance", T, np.c_[np.where(contact > 0, -0.01, 0.5), contact],
            ("min_distance_m", "in_contact"))
    m = compute_metrics(rec, sim_time_s=5.0, wall_time_s=0.0, reference_distance_m=1.3)
    assert m["collisions"] == 2
    np.testing.assert_allclose(m["min_clearance_m"], -0.01)
    np.testing.assert_allclose(m["rmse_distance_m"], 0.2)
    assert m["real_time_factor"] == 0.0  # no wall time measured


def test_compute_metrics_of_a_scripted_run_has_only_the_world_metrics():
    rec = full_recording()
    for name in ("detector.measurement", "tracker.status", "tracker.estimate",
                 "target.marker.pose_true"):
        del rec[name]
    m = compute_metrics(rec, sim_time_s=5.0, wall_time_s=1.0)
    world = {"odometry_error_m", "min_clearance_m", "collisions", "sim_time_s",
             "wall_time_s", "real_time_factor", "path_length_m", "other_person_intrusion_s"}
    assert set(m) == set(METRIC_KEYS)  # every contract key, always
    assert all(m[k] is not None for k in world)
    assert all(m[k] is None for k in set(METRIC_KEYS) - world)  # null: no follow stages


def test_compute_metrics_after_a_save_and_load_round_trip(tmp_path):
    rec = full_recording()
    loaded = Recording.load(rec.save(tmp_path / "recording.npz"))
    assert compute_metrics(loaded, sim_time_s=5.0, wall_time_s=2.0) == \
        compute_metrics(rec, sim_time_s=5.0, wall_time_s=2.0)


def test_tracked_fraction_counts_a_live_track_within_0_3_m():
    # A quarter of the time the estimate is 0.5 m off, another quarter the track is lost.
    base = make_recording()
    marker = base["target.marker.pose_true"].data
    estimate = np.c_[marker[:, :2], np.zeros((N, 2))]
    q = N // 4
    estimate[:q, 1] += 0.5  # off by 0.5 m
    estimate[q:2 * q, 1] += 0.2  # within 0.3 m: tracked
    status = np.full(N, float(TRACKING))
    status[2 * q:3 * q] = TrackStatus.LOST
    status[3 * q:] = COASTING  # coasting counts as alive
    m = follow_metrics(make_recording(estimate=estimate, status=status))
    np.testing.assert_allclose(m["tracked_fraction"], (N - 2 * q) / N)
