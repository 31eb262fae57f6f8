"""Each run figure draws the recording's arrays (after the documented frame transforms),
with the mounts and the world frame read from meta.json."""

import math

import numpy as np
import pytest
from analysis_inputs import LIDAR_XYZ_B, LIDAR_YAW_B, LOST_FROM_S, LOST_TO_S, UNSEEN_FROM_S
from matplotlib.figure import Figure

from follower.analysis import run_figures as rf
from follower.analysis.run_data import (
    loss_times,
    scene_to_world,
    status_intervals,
    world_to_scene,
)
from follower.conventions import TrackStatus, rotation_2d
from follower.planning.vfh import scan_to_points, vfh_step
from follower.sensors.lidar import beam_angles


def by_gid(fig: Figure, gid: str, kind: str = "lines"):
    found = [a for ax in fig.axes for a in getattr(ax, kind) if a.get_gid() == gid]
    assert len(found) == 1, f"{gid}: {len(found)} artists"
    return found[0]


def xy(line):
    return np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)


def camera_in_world(rec, t, camera_xy):
    p = rec["robot.pose_true"].at(t)
    c, s = np.cos(p[:, 2]), np.sin(p[:, 2])
    return np.c_[p[:, 0] + c * camera_xy[0] - s * camera_xy[1],
                 p[:, 1] + s * camera_xy[0] + c * camera_xy[1]], p[:, 2]


def test_scene_points_move_into_the_world_frame_of_meta(synthetic_run):
    meta = synthetic_run.meta  # W at (2, 1) in S, turned +90 deg
    np.testing.assert_allclose(scene_to_world(meta, [3.0, 2.0]), [1.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(scene_to_world(meta, [2.0, 1.0]), [0.0, 0.0], atol=1e-12)
    pts = np.array([[0.3, -4.0], [7.0, 2.5]])
    np.testing.assert_allclose(world_to_scene(meta, scene_to_world(meta, pts)), pts)


def test_paths_draw_every_recorded_path_and_the_obstacles_in_w(synthetic_run):
    rec = synthetic_run.recording
    fig = rf.plot_paths(synthetic_run)
    for gid, channel in (("robot_true", "robot.pose_true"),
                         ("robot_odometry", "robot.pose_odometry"),
                         ("target_true", "target.marker.pose_true"),
                         ("person.bob", "person.bob.pose_true")):
        x, y = xy(by_gid(fig, gid))
        np.testing.assert_array_equal(x, rec[channel]["x_m"])
        np.testing.assert_array_equal(y, rec[channel]["y_m"])
    # The target person's body is the marker's path: not drawn twice as a passer-by.
    assert not [ln for ln in fig.axes[0].lines if ln.get_gid() == "person.alice"]
    # The estimate from the first real one (WAITING before 0.2 s).
    est = rec["tracker.estimate"]
    x, y = xy(by_gid(fig, "estimate"))
    np.testing.assert_array_equal(x, est["x_m"][est.t >= 0.2])
    # Where the track went LOST: the robot and the marker at that time; seen again at 2.5 s.
    lost_t, found_t = loss_times(rec)
    np.testing.assert_allclose(lost_t, [LOST_FROM_S])
    np.testing.assert_allclose(found_t, [LOST_TO_S])
    x, y = xy(by_gid(fig, "robot_at_loss"))
    np.testing.assert_allclose(np.c_[x, y], rec["robot.pose_true"].at(lost_t)[:, :2])
    x, y = xy(by_gid(fig, "target_at_reacquisition"))
    np.testing.assert_allclose(np.c_[x, y], rec["target.marker.pose_true"].at(found_t)[:, :2])
    # Closest approach: clearance is smallest at t = 1 s.
    x, y = xy(by_gid(fig, "closest_approach"))
    np.testing.assert_allclose(np.c_[x, y], rec["robot.pose_true"].at([1.0])[:, :2])
    # The crate (scene (3, 2), yaw 30 deg) sits at (1, -1) in W, turned 30 - 90 deg.
    crate = by_gid(fig, "obstacle.crate", "patches")
    corners = crate.get_transform().transform(crate.get_path().vertices[:4])
    corners = fig.axes[0].transData.inverted().transform(corners)
    np.testing.assert_allclose(corners.mean(axis=0), [1.0, -1.0], atol=1e-9)
    edge = corners[1] - corners[0]
    np.testing.assert_allclose(np.linalg.norm(edge), 1.0, atol=1e-9)
    np.testing.assert_allclose(math.degrees(math.atan2(edge[1], edge[0])), 30.0 - 90.0,
                               atol=1e-9)
    bush = by_gid(fig, "obstacle.bush", "patches")
    np.testing.assert_allclose(bush.center, scene_to_world(synthetic_run.meta, [1.0, -2.0]))
    np.testing.assert_allclose(bush.center, [-3.0, 1.0], atol=1e-12)
    assert bush.get_hatch()  # foliage is drawn hatched, solid filled


def test_estimate_figure_draws_the_estimate_the_truth_and_their_distance(synthetic_run):
    rec = synthetic_run.recording
    fig = rf.plot_estimate(synthetic_run)
    est, marker = rec["tracker.estimate"], rec["target.marker.pose_true"]
    for axis in ("x", "y"):
        np.testing.assert_array_equal(xy(by_gid(fig, f"estimate_{axis}"))[1], est[f"{axis}_m"])
        np.testing.assert_array_equal(xy(by_gid(fig, f"true_{axis}"))[1], marker[f"{axis}_m"])
    t, error = xy(by_gid(fig, "estimate_error"))
    np.testing.assert_array_equal(t, est.t[est.t >= 0.2])
    keep = est.t >= 0.2
    np.testing.assert_allclose(error, np.hypot(est["x_m"][keep] - marker["x_m"][keep],
                                               est["y_m"][keep] - marker["y_m"][keep]))
    # The status bands: one LOST band over [2.0, 2.5], one COASTING band before it.
    bands = [p for p in fig.axes[2].patches if p.get_gid() == "band_lost"]
    assert len(bands) == 1
    lost = bands[0]
    x0, x1 = lost.get_x(), lost.get_x() + lost.get_width()
    np.testing.assert_allclose([x0, x1], [LOST_FROM_S, LOST_TO_S])
    assert status_intervals(rec["tracker.status"], TrackStatus.COASTING)[0][0] == \
        pytest.approx(UNSEEN_FROM_S)


def test_distance_figure_measures_from_the_camera_of_meta(synthetic_run):
    rec = synthetic_run.recording
    meas = rec["detector.measurement"]
    fig = rf.plot_distance(synthetic_run)
    camera = synthetic_run.meta["robot"]["camera_xyz_B_m"][:2]
    c_W, _ = camera_in_world(rec, meas.t, camera)
    marker = rec["target.marker.pose_true"].at(meas.t)[:, :2]
    t, d = xy(by_gid(fig, "true_range_camera"))
    np.testing.assert_array_equal(t, meas.t)
    np.testing.assert_allclose(d, np.linalg.norm(marker - c_W, axis=1))
    base = rec["robot.pose_true"].at(meas.t)[:, :2]
    np.testing.assert_allclose(xy(by_gid(fig, "true_distance"))[1],
                               np.linalg.norm(marker - base, axis=1))
    # One point per detected frame, at the frame's time.
    t, r = xy(by_gid(fig, "measured_range"))
    valid = meas["valid"] > 0.5
    stamps, first = np.unique(meas["stamp_s"][valid], return_index=True)
    np.testing.assert_array_equal(t, stamps)
    np.testing.assert_array_equal(r, meas["range_m"][valid][first])
    assert len(t) == 30  # frames 0.1 .. 1.4 and 2.5 .. 4.0
    db = rec["tracker.range_bearing"]
    np.testing.assert_array_equal(xy(by_gid(fig, "tracker_distance"))[1], db["distance_m"])
    np.testing.assert_allclose(xy(by_gid(fig, "reference"))[1], [1.25, 1.25])


def test_bearing_figure_and_the_renamed_distance_bearing_channel(synthetic_run):
    rec = synthetic_run.recording
    meas = rec["detector.measurement"]
    fig = rf.plot_bearing(synthetic_run)
    camera = synthetic_run.meta["robot"]["camera_xyz_B_m"][:2]
    c_W, h = camera_in_world(rec, meas.t, camera)
    marker = rec["target.marker.pose_true"].at(meas.t)[:, :2]
    expected = np.angle(np.exp(1j * (np.arctan2(marker[:, 1] - c_W[:, 1],
                                                marker[:, 0] - c_W[:, 0]) - h)))
    np.testing.assert_allclose(xy(by_gid(fig, "true_bearing_camera"))[1], expected, atol=1e-12)
    valid = meas["valid"] > 0.5
    _, first = np.unique(meas["stamp_s"][valid], return_index=True)
    np.testing.assert_array_equal(xy(by_gid(fig, "measured_bearing"))[1],
                                  meas["bearing_rad"][valid][first])
    np.testing.assert_allclose(xy(by_gid(fig, "reference"))[1], [0.0, 0.0])
    # The tracker's (d, phi) under its newer name is drawn the same way.
    renamed = rec.pop("tracker.range_bearing")
    rec["tracker.distance_bearing"] = renamed
    fig = rf.plot_bearing(synthetic_run)
    np.testing.assert_array_equal(xy(by_gid(fig, "tracker_bearing"))[1], renamed["bearing_rad"])


def test_odometry_figure_draws_both_paths_and_the_error(synthetic_run):
    rec = synthetic_run.recording
    fig = rf.plot_odometry(synthetic_run)
    odo = rec["robot.pose_odometry"]
    np.testing.assert_array_equal(xy(by_gid(fig, "robot_odometry"))[0], odo["x_m"])
    t, error = xy(by_gid(fig, "position_error"))
    np.testing.assert_array_equal(t, odo.t)
    np.testing.assert_allclose(error, 100 * np.hypot(0.01 * odo.t, 0.02 * odo.t), atol=1e-9)
    np.testing.assert_allclose(xy(by_gid(fig, "heading_error"))[1],
                               np.degrees(0.001 * odo.t), atol=1e-9)


def test_vfh_figure_is_the_step_on_the_logged_scan_with_the_mount_of_meta(synthetic_run):
    rec = synthetic_run.recording
    fig, result = rf.plot_vfh(synthetic_run, time_s=1.23)
    assert isinstance(fig, Figure)
    scans = rec["lidar.scan"]
    j = int(np.flatnonzero(np.isclose(scans.t, 1.2))[0])  # the scan nearest 1.23 s
    lidar = synthetic_run.scene.follow.lidar
    lidar.num_beams = 36
    x, y, h = rec["robot.pose_odometry"].at(1.2)
    target_B = rotation_2d(-h) @ (rec["tracker.estimate"].at(1.2)[:2] - [x, y])
    points = scan_to_points(scans.data[j], beam_angles(lidar), 10.0,
                            (LIDAR_XYZ_B[0], LIDAR_XYZ_B[1], LIDAR_YAW_B))
    expected = vfh_step(points, target_B, synthetic_run.scene.follow.vfh)
    np.testing.assert_allclose(result.primary_histogram, expected.primary_histogram)
    np.testing.assert_allclose(result.target_B, target_B)
    assert result.primary_histogram.any()
    # The wall at beams 3-6 (30-60 deg from the mount, turned +90 deg in B) lies at
    # 120-150 deg in B: the histogram is high there and empty at 30-60 deg.
    def density_at(deg):
        k = round(math.radians(deg) / synthetic_run.scene.follow.vfh.sector_rad)
        return result.primary_histogram[k % len(result.primary_histogram)]

    assert density_at(135) > 0 and density_at(45) == 0
    # The default moment is the closest approach (1.0 s).
    assert rf.closest_approach_time(synthetic_run) == pytest.approx(1.0)


def test_steering_figure_draws_the_planner_and_controller_channels(synthetic_run):
    rec = synthetic_run.recording
    fig = rf.plot_steering(synthetic_run)
    np.testing.assert_allclose(xy(by_gid(fig, "steering_direction"))[1],
                               np.degrees(rec["planner.steering"]["direction_rad"]))
    np.testing.assert_array_equal(xy(by_gid(fig, "speed_factor"))[1],
                                  rec["planner.steering"]["speed_factor"])
    np.testing.assert_array_equal(xy(by_gid(fig, "command_omega"))[1],
                                  rec["controller.command"]["omega_radps"])


def test_a_scripted_drive_gets_the_figures_it_has_channels_for(synthetic_run):
    for name in ("detector.measurement", "tracker.estimate", "lidar.scan"):
        synthetic_run.recording.pop(name)
    assert set(rf.run_figures(synthetic_run)) == {"paths", "odometry"}
