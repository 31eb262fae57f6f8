"""Run metrics from a recording (pure numpy); keys and units are DESIGN.md's contract.

Only the metrics whose channels the recording holds are computed: a run of the world alone
(scripted drive) has ``odometry_error_m``, ``min_clearance_m`` and ``collisions``; the follow
stages add the distance, bearing, estimate and visibility metrics as their channels appear.
"""

import math

import numpy as np

from follower.conventions import TrackStatus
from follower.evaluation.benchmark_metrics import BENCHMARK_KEYS, benchmark_metrics
from follower.evaluation.clearance import count_contact_onsets
from follower.recording import Recording


def odometry_error_m(recording: Recording) -> float:
    """Distance between the odometry and the true robot position at the last common sample."""
    odo, true = recording["robot.pose_odometry"], recording["robot.pose_true"]
    t_end = min(odo.t[-1], true.t[-1])
    p_odo = odo.at(t_end)[:2]
    p_true = true.at(t_end)[:2]
    return float(np.linalg.norm(p_odo - p_true))


def true_distance_bearing(recording: Recording, t: np.ndarray,
                          from_xy_m: tuple[float, float] = (0.0, 0.0)
                          ) -> tuple[np.ndarray, np.ndarray]:
    """True distance [m] (robot base to marker centre, in the plane) and bearing [rad]
    (positive left) at times ``t``.

    The distance is the straight-line one (the thesis's "distance between the robots"), not
    the controller's forward distance of eq. 3.21, which goes negative when the target is
    beside or behind the robot. ``from_xy_m`` measures from another point of the robot
    instead of the base origin (e.g. the camera, to compare with the detector's output).
    """
    pose = recording["robot.pose_true"]
    robot = pose.at(t)
    # The heading is wrapped: interpolate it unwrapped, or a sample between -pi and pi reads 0.
    robot[:, 2] = np.interp(np.asarray(t, dtype=float), pose.t, np.unwrap(pose["heading_rad"]))
    marker = recording["target.marker.pose_true"].at(t)
    c, s = np.cos(robot[:, 2]), np.sin(robot[:, 2])
    origin_x = robot[:, 0] + c * from_xy_m[0] - s * from_xy_m[1]
    origin_y = robot[:, 1] + s * from_xy_m[0] + c * from_xy_m[1]
    dx, dy = marker[:, 0] - origin_x, marker[:, 1] - origin_y
    phi = np.arctan2(dy, dx) - robot[:, 2]
    phi = np.arctan2(np.sin(phi), np.cos(phi))
    return np.hypot(dx, dy), phi


FOLLOW_KEYS = ("mean_distance_m", "rmse_distance_m", "mean_bearing_rad", "mean_abs_bearing_rad",
               "mean_estimate_error_m", "target_visible_fraction", "tracked_fraction", "losses",
               "max_loss_s", "reacquired")
TRACKED_WITHIN_M = 0.3
"""``tracked_fraction`` counts a step when the live track's estimate is this close [m]."""
WORLD_KEYS = ("odometry_error_m", "collisions", "min_clearance_m")
RUN_KEYS = ("sim_time_s", "wall_time_s", "real_time_factor")
METRIC_KEYS = FOLLOW_KEYS + WORLD_KEYS + BENCHMARK_KEYS + RUN_KEYS
"""Every key of metrics.json (DESIGN.md); a metric a run cannot have is ``null``."""


def _update_times(t: np.ndarray, period_s: float | None, offset_s: float) -> np.ndarray:
    """Time of the last periodic update strictly before each log time ``t``.

    A value logged at t is the state before the update at t (DESIGN.md), so a tracker
    estimate logged at t refers to the update before it.
    """
    if period_s is None:
        return t
    k = np.ceil((t - offset_s) / period_s - 1e-9) - 1
    return np.maximum(offset_s + k * period_s, 0.0)


def seen_frames(recording: Recording) -> tuple[np.ndarray, np.ndarray]:
    """``(times, rows)``: the time of each camera frame in which the marker was detected
    (its stamp; the detector's sample time if it has no stamps), and the row of
    ``detector.measurement`` holding it (the log holds a detection until the next frame;
    this keeps one row per frame)."""
    meas = recording["detector.measurement"]
    valid = np.flatnonzero(meas["valid"] > 0.5)
    if "stamp_s" not in meas.fields:
        return meas.t[valid], valid
    stamps, first = np.unique(meas["stamp_s"][valid], return_index=True)
    return stamps, valid[first]


def seen_frame_times(recording: Recording) -> np.ndarray:
    """The times of :func:`seen_frames`."""
    return seen_frames(recording)[0]


def bearing_shares(recording: Recording, standing_mps: float = 0.05) -> dict:
    """Where ``mean_bearing_rad`` comes from: its frames (the marker seen) split by what the
    robot was doing then, each share the sum of those frames' true bearings over all the
    frames, so that the shares add up to the mean bearing [rad]:

    * ``blocked_rad``: the planner's way to her blocked (``planner.steering``'s
      ``free_way`` 0): the robot steers round something, and sees her to one side by the
      detour's geometry, not by lag;
    * ``free_moving_rad``: the way free, the commanded speed over ``standing_mps``;
    * ``free_standing_rad``: the way free, the robot standing (the bearing's dead band).

    Also ``blocked_fraction`` (of the frames) and ``free_mean_rad``, the mean bearing over
    the free-way frames alone (NaN if none). Needs the ``planner.steering`` and
    ``robot.command`` channels (a follow run's recording)."""
    times = seen_frame_times(recording)
    _, phi = true_distance_bearing(recording, times)
    free = recording["planner.steering"].at(times)[:, 1] > 0.5
    moving = np.abs(recording["robot.command"].at(times)[:, 0]) > standing_mps
    n = max(len(times), 1)
    return {"blocked_rad": float(np.sum(phi[~free]) / n),
            "free_moving_rad": float(np.sum(phi[free & moving]) / n),
            "free_standing_rad": float(np.sum(phi[free & ~moving]) / n),
            "blocked_fraction": float(np.mean(~free)) if len(times) else math.nan,
            "free_mean_rad": float(np.mean(phi[free])) if np.any(free) else math.nan}


def follow_metrics(recording: Recording, reference_distance_m: float = 1.0, *,
                   tracker_period_s: float | None = None,
                   tracker_offset_s: float = 0.0) -> dict:
    """Distance, bearing, estimate and visibility metrics of a follow run.

    Evaluated from the first detection of the target on (before it the robot waits):

    * ``mean_distance_m``, ``rmse_distance_m``: true distance from the robot base to the
      marker centre and its RMS error about ``reference_distance_m``;
    * ``mean_bearing_rad``, ``mean_abs_bearing_rad``: true bearing at the time of each
      frame in which the marker was detected (the thesis's "mean bearing error");
    * ``mean_estimate_error_m``: tracker estimate vs the true marker position at the time
      the estimate refers to (its update; give ``tracker_period_s`` / ``tracker_offset_s``);
    * ``target_visible_fraction``: detected frames / frames;
    * ``tracked_fraction``: share of the tracker's samples with the track alive (tracking or
      coasting, from the marker or the lidar) and its estimate within
      :data:`TRACKED_WITHIN_M` of the true marker;
    * ``losses``: times the track went LOST; ``max_loss_s``: the longest time without a
      detection; ``reacquired``: every loss was followed by a new detection.
    """
    meas = recording["detector.measurement"]
    valid = meas["valid"] > 0.5
    out: dict[str, float | int | bool] = {}
    if not np.any(valid):
        out.update(target_visible_fraction=0.0, losses=0, reacquired=False,
                   max_loss_s=float(meas.t[-1] - meas.t[0]) if len(meas.t) else 0.0)
        return out
    t0 = meas.t[np.argmax(valid)]
    out["target_visible_fraction"] = float(np.mean(valid[meas.t >= t0]))
    t = meas.t[meas.t >= t0]
    d, phi = true_distance_bearing(recording, t)
    out["mean_distance_m"] = float(np.mean(d))
    out["rmse_distance_m"] = float(np.sqrt(np.mean((d - reference_distance_m) ** 2)))
    seen = valid[meas.t >= t0]
    _, phi_seen = true_distance_bearing(recording, seen_frame_times(recording))
    out["mean_bearing_rad"] = float(np.mean(phi_seen))
    out["mean_abs_bearing_rad"] = float(np.mean(np.abs(phi_seen)))
    estimate_channel = recording["tracker.estimate"]
    status = recording["tracker.status"]
    # From the first estimate that is not the WAITING placeholder (1 m ahead of the robot).
    started = status["status"] != TrackStatus.WAITING
    t_track = status.t[np.argmax(started)] if np.any(started) \
        else t0
    t_est = estimate_channel.t[estimate_channel.t >= max(t0, t_track)]
    estimate = estimate_channel.at(t_est)[:, :2]
    marker = recording["target.marker.pose_true"].at(
        _update_times(t_est, tracker_period_s, tracker_offset_s))[:, :2]
    errors = np.linalg.norm(estimate - marker, axis=1)
    out["mean_estimate_error_m"] = float(np.mean(errors))
    # Tracked: alive (from the marker or the lidar) and within 0.3 m of the truth, from the
    # first detection on.
    t_all = estimate_channel.t[estimate_channel.t >= t0]
    alive = np.isin(status.at(t_all)[:, 0], [TrackStatus.TRACKING, TrackStatus.COASTING])
    near = np.linalg.norm(estimate_channel.at(t_all)[:, :2] - recording[
        "target.marker.pose_true"].at(_update_times(t_all, tracker_period_s,
                                                    tracker_offset_s))[:, :2], axis=1)
    out["tracked_fraction"] = float(np.mean(alive & (near <= TRACKED_WITHIN_M))) \
        if len(t_all) else 0.0
    seen_times = t[seen]
    gaps = np.diff(np.r_[seen_times, t[-1]])
    out["max_loss_s"] = float(np.max(gaps)) if len(gaps) else 0.0
    lost = status["status"] == TrackStatus.LOST
    onsets = np.flatnonzero(lost[1:] & ~lost[:-1]) + 1
    out["losses"] = int(len(onsets))
    out["reacquired"] = bool(all(np.any(seen_times > status.t[k]) for k in onsets))
    return out


def compute_metrics(recording: Recording, *, sim_time_s: float, wall_time_s: float,
                    reference_distance_m: float = 1.0, tracker_period_s: float | None = None,
                    tracker_offset_s: float = 0.0, other_people: tuple[str, ...] = (),
                    footprint_radius_m: float = 0.0) -> dict:
    """The DESIGN.md metrics as a JSON-ready dict (SI units): every key of
    :data:`METRIC_KEYS`, ``None`` for those the run cannot have (a scripted drive has no
    follow metrics; a run that never saw the target has no distance or estimate error).
    ``other_people`` (names of the people who are not the target) and the robot's
    ``footprint_radius_m`` are for the benchmark metrics
    (:mod:`follower.evaluation.benchmark_metrics`)."""
    metrics: dict[str, float | int | bool | None] = dict.fromkeys(METRIC_KEYS)
    if "detector.measurement" in recording and "target.marker.pose_true" in recording:
        metrics.update(follow_metrics(recording, reference_distance_m,
                                      tracker_period_s=tracker_period_s,
                                      tracker_offset_s=tracker_offset_s))
    if "robot.pose_odometry" in recording and "robot.pose_true" in recording:
        metrics["odometry_error_m"] = odometry_error_m(recording)
    if "robot.clearance" in recording:
        clearance = recording["robot.clearance"]
        metrics["min_clearance_m"] = float(np.min(clearance["min_distance_m"])) \
            if len(clearance.t) else None
        metrics["collisions"] = count_contact_onsets(clearance["in_contact"])
    if "robot.pose_true" in recording:
        metrics.update(benchmark_metrics(recording, other_people=list(other_people),
                                         footprint_radius_m=footprint_radius_m,
                                         collisions=metrics["collisions"]))
    metrics["sim_time_s"] = float(sim_time_s)
    metrics["wall_time_s"] = float(wall_time_s)
    metrics["real_time_factor"] = float(sim_time_s / wall_time_s) if wall_time_s > 0 else 0.0
    return metrics
