"""Benchmark metrics on hand-made recordings with known answers."""

import numpy as np
import pytest

from follower.conventions import TrackStatus
from follower.evaluation.benchmark_metrics import (
    BENCHMARK_KEYS,
    benchmark_metrics,
    identity_switches,
    longest_run_s,
    runs_of,
)
from follower.evaluation.metrics import METRIC_KEYS
from follower.recording import Recording

DT = 0.05
POSE = ("x_m", "y_m", "heading_rad")


def recording_with(target_x, *, robot_x=None, duration_s=30.0, people=None, estimate=None,
                   status=None):
    """The robot at x = robot_x(t) (default 0), the target marker at x = target_x(t), on y = 0;
    people: name -> (x(t), y(t)); estimate: (x(t), y(t)); status: s(t)."""
    t = np.arange(0.0, duration_s, DT)
    rec = Recording()
    rx = np.zeros_like(t) if robot_x is None else robot_x(t)
    rec.add("robot.pose_true", t, np.c_[rx, 0 * t, 0 * t], POSE)
    rec.add("target.marker.pose_true", t, np.c_[target_x(t), 0 * t, 0 * t], POSE)
    for name, (px, py) in (people or {}).items():
        rec.add(f"person.{name}.pose_true", t, np.c_[px(t), py(t), 0 * t], POSE)
    if estimate is not None:
        ex, ey = estimate
        rec.add("tracker.estimate", t, np.c_[ex(t), ey(t), 0 * t, 0 * t],
                ("x_m", "y_m", "vx_mps", "vy_mps"))
        s = status(t) if status is not None else np.full_like(t, TrackStatus.TRACKING)
        rec.add("tracker.status", t, s[:, None], ("status",))
    return rec


def metrics(rec, other=(), collisions=0, footprint=0.3):
    return benchmark_metrics(rec, other_people=list(other), footprint_radius_m=footprint,
                             collisions=collisions)


def test_every_benchmark_key_is_a_metrics_json_key():
    assert set(BENCHMARK_KEYS) <= set(METRIC_KEYS)


def test_runs_and_their_lengths():
    mask = np.array([0, 1, 1, 0, 1, 1, 1, 0], dtype=bool)
    assert runs_of(mask) == [(1, 3), (4, 7)]
    assert longest_run_s(mask, np.arange(8) * 0.5) == pytest.approx(1.5)


@pytest.mark.parametrize("loss_s, success", [(11.0, False), (9.0, True)])
def test_a_loss_of_11_s_is_long_term_and_9_s_is_not(loss_s, success):
    # The target walks 5 m away from t = 5 s for loss_s seconds, then comes back to 1 m.
    def target(t):
        return np.where((t >= 5.0) & (t < 5.0 + loss_s), 5.0, 1.0)

    m = metrics(recording_with(target))
    assert m["success"] is success
    assert m["min_target_distance_m"] == pytest.approx(1.0)
    assert m["time_in_follow_band_fraction"] == pytest.approx(1 - loss_s / 30.0, abs=DT / 30)


def test_success_needs_no_collision_and_a_final_distance_within_3_m():
    assert metrics(recording_with(lambda t: 1.0 + 0 * t), collisions=1)["success"] is False
    far_at_the_end = recording_with(lambda t: np.where(t > 28.0, 4.0, 1.0))
    assert metrics(far_at_the_end)["success"] is False  # a 2 s loss, but at the end


def test_follow_band_and_path_length():
    # The robot drives at 0.5 m/s; the target is 0.5 m ahead for 10 s, then 1.2 m, then 2 m.
    m = metrics(recording_with(lambda t: 0.5 * t + np.select([t < 10, t < 20], [0.5, 1.2], 2.0),
                               robot_x=lambda t: 0.5 * t))
    assert m["time_in_follow_band_fraction"] == pytest.approx(1 / 3, abs=0.01)
    assert m["path_length_m"] == pytest.approx(0.5 * (30.0 - DT), rel=1e-9)


def test_intrusion_counts_the_time_the_footprint_is_within_045_m_of_another_person():
    # bob walks along y = 0.6 m past the robot (footprint 0.3 m): his centre is within
    # 0.3 + 0.45 m of the base while |x| < sqrt(0.75^2 - 0.6^2) = 0.45 m, at 1 m/s: 0.9 s.
    people = {"bob": (lambda t: t - 10.0, lambda t: 0.6 + 0 * t)}
    m = metrics(recording_with(lambda t: 1.0 + 0 * t, people=people), other=["bob"])
    assert m["other_person_intrusion_s"] == pytest.approx(0.9, abs=DT + 1e-9)
    assert metrics(recording_with(lambda t: 1.0 + 0 * t, people=people))[
        "other_person_intrusion_s"] == 0.0  # bob is the target's: not another person


def test_an_estimate_sitting_on_a_passer_by_for_1_s_is_one_switch():
    # The target stays at x = 1; carol stands at (1, 2). The estimate jumps onto carol for
    # 1 s at t = 10 s, and for 0.3 s (too short) at t = 20 s.
    def ey(t):
        return np.where(((t >= 10) & (t < 11)) | ((t >= 20) & (t < 20.3)), 2.0, 0.0)

    rec = recording_with(lambda t: 1.0 + 0 * t, estimate=(lambda t: 1.0 + 0 * t, ey),
                         people={"carol": (lambda t: 1.0 + 0 * t, lambda t: 2.0 + 0 * t)})
    assert identity_switches(rec, ["carol"]) == 1
    assert metrics(rec, other=["carol"])["identity_switches"] == 1


def test_a_lost_track_near_a_passer_by_is_no_switch_and_counts_as_search_time():
    def status(t):
        return np.where((t >= 10) & (t < 13), TrackStatus.LOST, TrackStatus.TRACKING)

    rec = recording_with(lambda t: 1.0 + 0 * t, status=status,
                         estimate=(lambda t: 1.0 + 0 * t,
                                   lambda t: np.where((t >= 10) & (t < 13), 2.0, 0.0)),
                         people={"carol": (lambda t: 1.0 + 0 * t, lambda t: 2.0 + 0 * t)})
    m = metrics(rec, other=["carol"])
    assert m["identity_switches"] == 0
    assert m["search_time_s"] == pytest.approx(3.0, abs=DT + 1e-9)
