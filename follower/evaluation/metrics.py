"""Run metrics from a recording (pure numpy); keys and units are DESIGN.md's contract.

Only the metrics whose channels the recording holds are computed: a run of the world alone
(scripted drive) has ``odometry_error_m``, ``min_clearance_m`` and ``collisions``; the follow
stages add the distance, bearing, estimate and visibility metrics as their channels appear.
"""

import numpy as np

from follower.evaluation.clearance import count_contact_onsets
from follower.recording import Recording


def odometry_error_m(recording: Recording) -> float:
    """Distance between the odometry and the true robot position at the last common sample."""
    odo, true = recording["robot.pose_odometry"], recording["robot.pose_true"]
    t_end = min(odo.t[-1], true.t[-1])
    p_odo = odo.at(t_end)[:2]
    p_true = true.at(t_end)[:2]
    return float(np.linalg.norm(p_odo - p_true))


LOST_STATUS = 3  # follower.estimation.target_tracker.TrackStatus.LOST


def true_distance_bearing(recording: Recording, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """True distance [m] (robot base to marker centre, in the plane) and bearing [rad]
    (positive left) at times ``t``.

    The distance is the straight-line one (the thesis's "distance between the robots"), not
    the controller's forward distance of eq. 3.21, which goes negative when the target is
    beside or behind the robot.
    """
    robot = recording["robot.pose_true"].at(t)
    marker = recording["target.marker.pose_true"].at(t)
    dx, dy = marker[:, 0] - robot[:, 0], marker[:, 1] - robot[:, 1]
    phi = np.arctan2(dy, dx) - robot[:, 2]
    phi = np.arctan2(np.sin(phi), np.cos(phi))
    return np.hypot(dx, dy), phi


def follow_metrics(recording: Recording, reference_distance_m: float = 1.0) -> dict:
    """Distance, bearing, estimate and visibility metrics of a follow run.

    Evaluated from the first detection of the target on (before it the robot waits):

    * ``mean_distance_m``, ``rmse_distance_m``: true distance from the robot base to the
      marker centre and its RMS error about ``reference_distance_m``;
    * ``mean_bearing_rad``, ``mean_abs_bearing_rad``: true bearing at the frames where the
      marker was detected (the thesis's "mean bearing error");
    * ``mean_estimate_error_m``: tracker estimate vs true marker position;
    * ``target_visible_fraction``: detected frames / frames;
    * ``losses``: times the track went LOST; ``max_loss_s``: the longest time without a
      detection; ``reacquired``: every loss was followed by a new detection.
    """
    meas = recording["detector.measurement"]
    valid = meas["valid"] > 0.5
    out: dict[str, float | int | bool] = {
        "target_visible_fraction": float(np.mean(valid)) if len(valid) else 0.0}
    if not np.any(valid):
        out.update(losses=0, max_loss_s=float(meas.t[-1] - meas.t[0]) if len(meas.t) else 0.0,
                   reacquired=False)
        return out
    t0 = meas.t[np.argmax(valid)]
    t = meas.t[meas.t >= t0]
    d, phi = true_distance_bearing(recording, t)
    out["mean_distance_m"] = float(np.mean(d))
    out["rmse_distance_m"] = float(np.sqrt(np.mean((d - reference_distance_m) ** 2)))
    seen = valid[meas.t >= t0]
    out["mean_bearing_rad"] = float(np.mean(phi[seen]))
    out["mean_abs_bearing_rad"] = float(np.mean(np.abs(phi[seen])))
    estimate = recording["tracker.estimate"].at(t)[:, :2]
    marker = recording["target.marker.pose_true"].at(t)[:, :2]
    out["mean_estimate_error_m"] = float(np.mean(np.linalg.norm(estimate - marker, axis=1)))
    seen_times = t[seen]
    gaps = np.diff(np.r_[seen_times, t[-1]])
    out["max_loss_s"] = float(np.max(gaps)) if len(gaps) else 0.0
    status = recording["tracker.status"]
    lost = status["status"] == LOST_STATUS
    onsets = np.flatnonzero(lost[1:] & ~lost[:-1]) + 1
    out["losses"] = int(len(onsets))
    out["reacquired"] = bool(all(np.any(seen_times > status.t[k]) for k in onsets))
    return out


def compute_metrics(recording: Recording, *, sim_time_s: float, wall_time_s: float,
                    reference_distance_m: float = 1.0) -> dict:
    """The DESIGN.md metrics this recording supports, as a JSON-ready dict (SI units)."""
    metrics: dict[str, float | int | bool] = {}
    if "detector.measurement" in recording and "target.marker.pose_true" in recording:
        metrics.update(follow_metrics(recording, reference_distance_m))
    if "robot.pose_odometry" in recording and "robot.pose_true" in recording:
        metrics["odometry_error_m"] = odometry_error_m(recording)
    if "robot.clearance" in recording:
        clearance = recording["robot.clearance"]
        metrics["min_clearance_m"] = float(np.min(clearance["min_distance_m"])) \
            if len(clearance.t) else float("nan")
        metrics["collisions"] = count_contact_onsets(clearance["in_contact"])
    metrics["sim_time_s"] = float(sim_time_s)
    metrics["wall_time_s"] = float(wall_time_s)
    metrics["real_time_factor"] = float(sim_time_s / wall_time_s) if wall_time_s > 0 else 0.0
    return metrics
