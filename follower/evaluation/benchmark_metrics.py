"""Person-following benchmark metrics of a run (pure numpy), added to ``metrics.json``.

After the person-following benchmarks (e.g. Follow-Bench: success over 100 seeds per
configuration), over the whole run, on the recording's common sample times:

* a *loss step* is a sample where the true robot-target distance (robot base to the target
  marker's centre) exceeds :data:`LOSS_DISTANCE_M` (3 m); a *long-term loss* is more than
  :data:`LONG_LOSS_S` (10 s) of loss steps in a row;
* ``success``: no collision, no long-term loss, and a final distance of at most 3 m;
* ``time_in_follow_band_fraction``: share of the samples at 0.7-1.5 m from the target
  (:data:`FOLLOW_BAND_M`; the reference is 1 m);
* ``other_person_intrusion_s``: time the robot's footprint (a circle of the model's
  footprint radius about the base) comes within :data:`INTRUSION_DISTANCE_M` (0.45 m) of
  another person's centre;
* ``identity_switches``: episodes, longer than :data:`SWITCH_MIN_S` (0.5 s), in which the
  live track's estimate (status tracking or coasting) is nearer another person's centre
  than the target marker;
* ``min_target_distance_m``, ``search_time_s`` (time in the lost state) and
  ``path_length_m`` (of the true robot base path).

A sample stands for the time to the next one; a run sampled every 0.05 s counts 0.05 s per
sample.
"""

import numpy as np

from follower.conventions import TrackStatus
from follower.recording import Recording

LOSS_DISTANCE_M = 3.0
LONG_LOSS_S = 10.0
FOLLOW_BAND_M = (0.7, 1.5)
INTRUSION_DISTANCE_M = 0.45
SWITCH_MIN_S = 0.5

BENCHMARK_KEYS = ("success", "time_in_follow_band_fraction", "other_person_intrusion_s",
                  "identity_switches", "min_target_distance_m", "search_time_s",
                  "path_length_m")


def _sample_durations(t: np.ndarray) -> np.ndarray:
    """Time each sample stands for: to the next sample (the last one: the median step)."""
    if len(t) < 2:
        return np.zeros(len(t))
    dt = np.diff(t)
    return np.r_[dt, np.median(dt)]


def runs_of(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index ranges of the runs of True in a boolean array."""
    padded = np.r_[False, np.asarray(mask, dtype=bool), False]
    edges = np.flatnonzero(np.diff(padded.astype(int)))
    return list(zip(edges[::2], edges[1::2], strict=True))


def longest_run_s(mask: np.ndarray, t: np.ndarray) -> float:
    """The longest time [s] ``mask`` stays True (sample durations as above)."""
    durations = _sample_durations(t)
    return max((float(np.sum(durations[a:b])) for a, b in runs_of(mask)), default=0.0)


def target_distances(recording: Recording) -> tuple[np.ndarray, np.ndarray]:
    """(t, true distance robot base -> target marker centre) at the robot's samples."""
    robot = recording["robot.pose_true"]
    marker = recording["target.marker.pose_true"].at(robot.t)
    return robot.t, np.hypot(marker[:, 0] - robot["x_m"], marker[:, 1] - robot["y_m"])


def identity_switches(recording: Recording, other_people: list[str]) -> int:
    """Episodes longer than :data:`SWITCH_MIN_S` with the live estimate nearer another
    person (channels ``person.<name>.pose_true``) than the target marker."""
    if "tracker.estimate" not in recording or not other_people:
        return 0
    estimate = recording["tracker.estimate"]
    t = estimate.t
    alive = np.isin(recording["tracker.status"].at(t)[:, 0],
                    [TrackStatus.TRACKING, TrackStatus.COASTING])
    xy = estimate.data[:, :2]
    target = recording["target.marker.pose_true"].at(t)[:, :2]
    d_target = np.linalg.norm(xy - target, axis=1)
    d_other = np.min([np.linalg.norm(xy - recording[f"person.{name}.pose_true"].at(t)[:, :2],
                                     axis=1) for name in other_people], axis=0)
    wrong = alive & (d_other < d_target)
    durations = _sample_durations(t)
    return int(sum(np.sum(durations[a:b]) > SWITCH_MIN_S for a, b in runs_of(wrong)))


def footprint_gaps(recording: Recording, people, footprint_radius_m: float
                   ) -> dict[str, np.ndarray]:
    """``{name: gap}``: each person's centre (channel ``person.<name>.pose_true``) to the
    robot's footprint, a circle of ``footprint_radius_m`` about the base [m], at the
    samples of ``robot.pose_true`` (what ``other_person_intrusion_s`` thresholds)."""
    robot = recording["robot.pose_true"]
    gaps = {}
    for name in people:
        person = recording[f"person.{name}.pose_true"].at(robot.t)
        gaps[name] = np.hypot(person[:, 0] - robot["x_m"], person[:, 1] - robot["y_m"]) \
            - footprint_radius_m
    return gaps


def benchmark_metrics(recording: Recording, *, other_people: list[str],
                      footprint_radius_m: float, collisions: int | None) -> dict:
    """The :data:`BENCHMARK_KEYS` of a run (``None`` where the run has no target).

    Args:
        recording: the run's channels.
        other_people: names of the people who are not the target.
        footprint_radius_m: the robot's footprint radius (from the model) [m].
        collisions: the run's collision count (``metrics.json``'s ``collisions``).
    """
    out: dict = dict.fromkeys(BENCHMARK_KEYS)
    robot = recording["robot.pose_true"]
    steps = np.diff(robot.data[:, :2], axis=0)
    out["path_length_m"] = float(np.sum(np.linalg.norm(steps, axis=1)))
    durations = _sample_durations(robot.t)
    near = np.zeros(len(robot.t), dtype=bool)
    for gap in footprint_gaps(recording, other_people, footprint_radius_m).values():
        near |= gap < INTRUSION_DISTANCE_M
    out["other_person_intrusion_s"] = float(np.sum(durations[near]))
    if "tracker.status" in recording:
        status = recording["tracker.status"]
        lost = status["status"] == TrackStatus.LOST
        out["search_time_s"] = float(np.sum(_sample_durations(status.t)[lost]))
    if "target.marker.pose_true" not in recording or len(robot.t) == 0:
        return out
    t, d = target_distances(recording)
    out["min_target_distance_m"] = float(np.min(d))
    low, high = FOLLOW_BAND_M
    out["time_in_follow_band_fraction"] = float(np.mean((d >= low) & (d <= high)))
    long_loss = longest_run_s(d > LOSS_DISTANCE_M, t) > LONG_LOSS_S
    out["success"] = bool(collisions == 0 and not long_loss and d[-1] <= LOSS_DISTANCE_M)
    out["identity_switches"] = identity_switches(recording, other_people)
    return out
