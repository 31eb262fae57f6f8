"""The tracker with lidar candidates: keeps a person hidden from the camera, never moves to a
passer-by, never starts a track, lets go after max_lidar_only_s."""

import numpy as np
import pytest

from follower.conventions import TrackStatus, UpdateSource
from follower.estimation.target_geometry import world_to_measurement
from follower.estimation.target_tracker import TrackerParams, TrackManager

DT = 0.1
PARAMS = TrackerParams(camera_offset_m=[0.12, 0.0])


def marker(t, target, pose, seen=True):
    if not seen:
        return np.zeros(4)
    r, b = world_to_measurement(target, pose, PARAMS.camera_offset_m)
    return np.array([1.0, r, b, t])


def run(target_of, people_of, seen_of, duration_s, params=PARAMS):
    """Robot at the origin facing +x; returns [(t, state)]."""
    dut = TrackManager(params)
    state = dut.initial_state()
    pose = np.zeros(3)
    log = []
    for k in range(int(round(duration_s / DT)) + 1):
        t = k * DT
        target = target_of(t)
        state, _ = dut.step(state, time_s=t, pose=pose, measurement=marker(
            t, target, pose, seen_of(t)), people_W=people_of(t, target))
        log.append((t, state))
    return log


def walk(t):
    return np.array([1.5 + 0.8 * t, 0.5 * np.sin(0.3 * t)])  # walks on, weaving a little


def test_a_person_hidden_from_the_camera_for_5_s_is_kept_by_the_lidar():
    hidden = (3.0, 8.0)

    def seen(t):
        return not hidden[0] <= t < hidden[1]

    with_lidar = run(walk, lambda t, x: np.array([x]), seen, 10.0)
    without = run(walk, lambda t, x: None, seen, 10.0)
    during = [(t, s) for t, s in with_lidar if hidden[0] <= t < hidden[1]]
    assert all(s.status == TrackStatus.TRACKING and s.source == UpdateSource.LIDAR
               for _, s in during)
    errors = [np.linalg.norm(s.mean[:2] - walk(t)) for t, s in during]
    assert max(errors) < 0.1
    # Without the lidar the same gap is lost (the 3 s coast limit).
    assert any(s.status == TrackStatus.LOST for t, s in without if t < hidden[1])
    # Back in view, the marker updates it again.
    assert with_lidar[-1][1].source == UpdateSource.MARKER


def test_a_passer_by_crossing_within_05_m_does_not_take_the_track():
    """While the marker is hidden, bob crosses 0.4 m from alice: two candidates near the
    prediction give no update, and the track stays on alice."""
    hidden = (2.0, 6.0)

    def bob(t):
        return np.array([1.5 + 0.8 * 4.0 + 0.4, -3.0 + 1.2 * (t - 1.5)])  # crosses at t ~ 4

    def people(t, alice):
        return np.array([alice, bob(t)])

    log = run(walk, people, lambda t: not hidden[0] <= t < hidden[1], 9.0)
    for t, s in log:
        assert np.linalg.norm(s.mean[:2] - walk(t)) < np.linalg.norm(s.mean[:2] - bob(t)) \
            or np.linalg.norm(walk(t) - bob(t)) < 0.2, t
    near_crossing = [s for t, s in log if np.linalg.norm(walk(t) - bob(t)) < 0.6]
    assert len(near_crossing) >= 2
    assert all(s.source != UpdateSource.LIDAR for s in near_crossing)
    assert np.linalg.norm(log[-1][1].mean[:2] - walk(log[-1][0])) < 0.15


def test_the_lidar_never_starts_or_reacquires_a_track():
    log = run(walk, lambda t, x: np.array([x]), lambda t: False, 3.0)
    assert all(s.status == TrackStatus.WAITING for _, s in log)


def test_the_lidar_alone_lets_go_after_max_lidar_only_s():
    params = TrackerParams(camera_offset_m=[0.12, 0.0], max_lidar_only_s=2.0,
                           max_coast_time_s=1.0)
    log = run(walk, lambda t, x: np.array([x]), lambda t: t < 1.0, 6.0, params)
    sources = {round(t, 1): s.source for t, s in log}
    assert sources[2.5] == UpdateSource.LIDAR  # within 2 s of the last marker frame (0.9 s)
    assert sources[3.1] == UpdateSource.NONE
    assert log[-1][1].status == TrackStatus.LOST


@pytest.mark.parametrize("people", [np.zeros((0, 2)), np.array([[np.nan, np.nan]])])
def test_no_or_broken_candidates_change_nothing(people):
    a = run(walk, lambda t, x: people, lambda t: t < 1.0, 2.0)
    b = run(walk, lambda t, x: None, lambda t: t < 1.0, 2.0)
    for (_, sa), (_, sb) in zip(a, b, strict=True):
        np.testing.assert_array_equal(sa.mean, sb.mean)
