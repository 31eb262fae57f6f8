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


def compute_metrics(recording: Recording, *, sim_time_s: float, wall_time_s: float) -> dict:
    """The DESIGN.md metrics this recording supports, as a JSON-ready dict (SI units)."""
    metrics: dict[str, float | int | bool] = {}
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
