"""The tracker with lidar candidates: keeps a person hidden from the camera, never moves to a
passer-by, never starts a track, lets go after max_lidar_only_s."""

import dataclasses

import numpy as np
import pytest

from follower.conventions import TrackStatus, UpdateSource
from follower.estimation.target_geometry import world_to_measurement
from follower.estimation.target_tracker import TrackerParams, TrackManager
from follower.perception.people_motion import velocities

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


def test_a_passer_by_stepping_between_robot_and_target_does_not_take_the_track():
    """The park's bob: he crosses between the robot and alice, hiding her from the camera
    and the lidar alike; the lidar sees only him, near the prediction. He must not become the
    target (the occluder rule), and the track coasts on alice until the marker is back."""
    hidden = (3.0, 4.2)
    crossing_x = 1.0  # 1 m ahead of the robot, alice ~3.9 m ahead at t = 3.4

    def bob(t):
        return np.array([crossing_x + 0.8 * t, -2.0 + 1.5 * (t - 2.0)])  # in front at t ~ 3.3

    def hides(t, alice):  # bob's body (0.25 m) over the line of sight to alice's centre
        ahead, unit = bob(t), alice / np.linalg.norm(alice)
        return abs(ahead[0] * unit[1] - ahead[1] * unit[0]) < 0.25 and \
            ahead @ unit < np.linalg.norm(alice) - 0.4

    def people(t, alice):  # the lidar cannot see alice behind bob
        return np.array([bob(t)]) if hides(t, alice) else np.array([alice, bob(t)])

    log = run(walk, people, lambda t: not hidden[0] <= t < hidden[1], 8.0)
    behind = [(t, s) for t, s in log if hides(t, walk(t))]
    assert len(behind) >= 2
    assert all(s.source != UpdateSource.LIDAR for _, s in behind)
    for t, s in log:
        assert np.linalg.norm(s.mean[:2] - walk(t)) < 0.3, t
    # Without the rule the one candidate near the prediction is bob, and the track follows him.
    taken = run(walk, people, lambda t: not hidden[0] <= t < hidden[1], 8.0,
                params=TrackerParams(camera_offset_m=[0.12, 0.0], lidar_occluder_margin_m=10.0,
                                     lidar_merge_gap_m=0.0))
    assert any(s.source == UpdateSource.LIDAR for t, s in taken if hides(t, walk(t)))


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


def test_walking_past_a_standing_candidate_is_not_ambiguous():
    """Alice walks past a pillar as thin as a person (0.5 m from her path) while the marker
    is hidden: the pillar stands (velocity 0), so it is left out, and the lidar keeps the
    track. Without velocities the two candidates make the gate ambiguous."""
    pillar = np.array([1.5 + 0.8 * 4.0, 0.5 * np.sin(0.3 * 4.0) - 0.5])
    hidden = (2.0, 7.0)

    def go(with_velocities):
        dut = TrackManager(PARAMS)
        state, pose, sources = dut.initial_state(), np.zeros(3), []
        for k in range(int(round(8.0 / DT)) + 1):
            t = k * DT
            people = np.array([walk(t), pillar])
            velocity = np.array([(walk(t + 0.01) - walk(t - 0.01)) / 0.02, [0.0, 0.0]])
            state, _ = dut.step(state, time_s=t, pose=pose,
                                measurement=marker(t, walk(t), pose,
                                                   not hidden[0] <= t < hidden[1]),
                                people_W=people,
                                people_velocity_W=velocity if with_velocities else None)
            if np.linalg.norm(walk(t) - pillar) < 0.7 and hidden[0] <= t < hidden[1]:
                sources.append(state.source)
            assert np.linalg.norm(state.mean[:2] - walk(t)) < 0.5
        return sources

    near = go(True)
    assert len(near) >= 5 and all(s == UpdateSource.LIDAR for s in near)
    assert all(s != UpdateSource.LIDAR for s in go(False))


def test_a_passer_by_walking_another_way_is_not_the_target():
    """The marker is hidden; alice walks on +x at 0.8 m/s and is hidden from the lidar too
    for a moment, while bob crosses at 1.2 m/s in -y close to the prediction: his velocity is
    1.4 m/s off the track's, so he is no candidate for it, and the track never moves to him.
    Without velocities (and without the merge rule, which sees them come together) the lone
    candidate near the prediction is bob."""
    from follower.estimation.target_tracker import standing_and_off

    hidden = (2.0, 5.0)

    def bob(t):
        return np.array([1.5 + 0.8 * 3.5 + 0.3, 1.2 * (3.5 - t)])

    def visible(t):
        return not 3.2 <= t < 3.8  # bob in front of her for the lidar

    def go(with_velocities, merge_gap_m=PARAMS.lidar_merge_gap_m):
        dut = TrackManager(TrackerParams(camera_offset_m=[0.12, 0.0],
                                         lidar_merge_gap_m=merge_gap_m))
        state, pose, worst = dut.initial_state(), np.zeros(3), 0.0
        for k in range(int(round(6.0 / DT)) + 1):
            t = k * DT
            a = walk(t)
            va = (walk(t + 0.01) - walk(t - 0.01)) / 0.02
            people = np.array([a, bob(t)]) if visible(t) else np.array([bob(t)])
            velocity = np.array([va, [0.0, -1.2]]) if visible(t) else np.array([[0.0, -1.2]])
            state, _ = dut.step(state, time_s=t, pose=pose,
                                measurement=marker(t, a, pose, not hidden[0] <= t < hidden[1]),
                                people_W=people,
                                people_velocity_W=velocity if with_velocities else None)
            worst = max(worst, float(np.linalg.norm(state.mean[:2] - a)))
        return worst

    standing, off = standing_and_off([[0.0, -1.2], [0.8, 0.1], [np.nan, np.nan], [0.1, 0.0]],
                                     [0.8, 0.0], PARAMS)
    assert standing.tolist() == [False, False, False, True]
    assert off.tolist() == [True, False, False, False]
    assert go(True) < 0.3 and go(True, merge_gap_m=0.0) < 0.3
    assert go(False, merge_gap_m=0.0) > 0.3


def u_turn(t, side_m=0.7):
    """Walks +x at 1 m/s from (1.5, 0), turns on the spot at t = 3 s (over 0.4 s, ``side_m``
    to the side) and walks back at 1 m/s."""
    if t < 3.0:
        return np.array([1.5 + t, 0.0])
    r = 0.5 * side_m
    if t < 3.4:
        a = np.pi * (t - 3.0) / 0.4
        return np.array([4.5 + r * np.sin(a), r - r * np.cos(a)])
    return np.array([4.5 - (t - 3.4), side_m])


def test_measuring_the_candidates_velocity_keeps_a_person_who_turns_back():
    """The marker faces away after the turn: only the lidar sees her. Position updates alone
    let the constant-velocity prediction run on past the turn and lose her; with the
    velocity measured as well the track turns with her: on one model, and on the IMM. (The
    IMM on positions alone turned with her while the filter took the marker's noise as
    0.01 + 0.011 r^2; with the measured 0.006 + 0.005 r^2 its covariance is too small, at
    the turn, for a lidar gate 0.5 m off the prediction.)"""
    hidden_from = 3.0

    def go(sigma, manoeuvre_sigma=0.0):
        params = TrackerParams(camera_offset_m=[0.12, 0.0], lidar_velocity_sigma_mps=sigma,
                               manoeuvre_acceleration_sigma_mps2=manoeuvre_sigma)
        dut = TrackManager(params)
        state, pose, worst = dut.initial_state(), np.array([-1.0, 0.0, 0.0]), 0.0
        for k in range(int(round(6.0 / DT)) + 1):
            t = k * DT
            a = u_turn(t)
            v = (u_turn(t + 0.15) - u_turn(t - 0.15)) / 0.3  # a 0.3 s window, as measured
            state, _ = dut.step(state, time_s=t, pose=pose,
                                measurement=marker(t, a, pose, t < hidden_from),
                                people_W=np.array([a]), people_velocity_W=np.array([v]))
            worst = max(worst, float(np.linalg.norm(state.mean[:2] - a)))
        return worst, state

    worst, state = go(0.2)
    assert worst < 0.5 and state.source == UpdateSource.LIDAR
    assert state.mean[2] < -0.8  # walking back
    worst_position_only, _ = go(0.0)
    assert worst_position_only > 1.0
    imm_position_only, _ = go(0.0, manoeuvre_sigma=3.0)
    imm_both, state = go(0.2, manoeuvre_sigma=3.0)
    assert imm_both < 0.5 < imm_position_only and state.mean[2] < -0.8


def turn_back(t):
    """A U-turn 0.3 m to the side: back towards the robot, nearly on its line of sight."""
    return u_turn(t, side_m=0.3)


def test_a_person_turning_back_on_the_line_of_sight_is_no_occluder_of_herself():
    """The marker faces away after the turn. Walking back, she comes nearer on the line of
    sight than the lagging prediction: a lone candidate in front of it, the occluder rule's
    case. Continuity with the candidate of the last lidar update (moved back along its own
    velocity) says it is the same body, and the track turns with her; without it the track
    runs on and is lost. (Shown on one model: the IMM turns fast enough to need no
    continuity here.)"""
    def go(continuity_m, manoeuvre_sigma=0.0):
        params = TrackerParams(camera_offset_m=[0.12, 0.0], lidar_continuity_m=continuity_m,
                               manoeuvre_acceleration_sigma_mps2=manoeuvre_sigma)
        dut = TrackManager(params)
        state, pose, worst, sources = dut.initial_state(), np.array([-1.0, 0.0, 0.0]), 0.0, []
        for k in range(int(round(5.0 / DT)) + 1):
            t = k * DT
            a = turn_back(t)
            v = (a - turn_back(t - 0.45)) / 0.45  # as PeopleMotion: 0.3-0.6 s back
            state, _ = dut.step(state, time_s=t, pose=pose,
                                measurement=marker(t, a, pose, t < 3.0),
                                people_W=np.array([a]), people_velocity_W=np.array([v]))
            worst = max(worst, float(np.linalg.norm(state.mean[:2] - a)))
            sources.append(state.source)
        return worst, state, sources

    worst, state, sources = go(0.25)
    assert worst < 0.5 and state.status == TrackStatus.TRACKING
    assert state.mean[2] < -0.8  # walking back
    assert all(s == UpdateSource.LIDAR for s in sources[-15:])
    worst_without, _, _ = go(0.0)
    assert worst_without > 1.0
    for continuity_m in (0.25, 0.0):
        worst_imm, state, _ = go(continuity_m, manoeuvre_sigma=3.0)
        assert worst_imm < 0.5 and state.status == TrackStatus.TRACKING


@pytest.mark.parametrize("lidar_before", [True, False])
def test_a_velocity_from_a_bad_pairing_of_scans_is_not_measured(lidar_before):
    """people_motion pairs a body missed in the earlier scan with whatever was nearest (park
    variant 7: a table corner 0.7 m away, 2.4 m/s across her way). The position is used,
    the velocity is not: it fits neither the last lidar update (moved back along it, the
    candidate lands 0.24 m off) nor, with no lidar update before, the track's own velocity.
    Measured, it turned the track 90 deg and lost her at the next corner."""
    velocity = np.array([0.8, 0.0])
    bogus = np.array([0.6, 2.4])
    hidden_from = 2.0 if lidar_before else 3.0

    def go(check):
        params = TrackerParams(camera_offset_m=[0.12, 0.0],
                               gate_mahalanobis_sq=13.8 if check else 1e9,
                               lidar_velocity_check_m=0.12 if check else 0.0)
        dut = TrackManager(params)
        state, pose = dut.initial_state(), np.zeros(3)
        for k in range(int(round(3.0 / DT)) + 1):
            t = k * DT
            at = np.array([1.5, 0.0]) + velocity * t
            v = bogus if k == 30 else velocity
            state, _ = dut.step(state, time_s=t, pose=pose,
                                measurement=marker(t, at, pose, t < hidden_from),
                                people_W=np.array([at]), people_velocity_W=np.array([v]))
        assert state.source == UpdateSource.LIDAR
        return state.mean[2:]

    np.testing.assert_allclose(go(True), velocity, atol=0.1)
    assert go(False)[1] > 0.25  # measured, the bogus velocity swings the track (0.3-0.4)


def carried_off(t):
    """Someone who merges with the target at t = 2 s (the lidar sees one body) and walks off
    to her left at 1 m/s while she walks on: the lidar's one candidate near the track."""
    her = np.array([1.5 + 0.8 * t, 0.0])
    if t < 2.0:
        return her
    return her + np.array([0.2, 1.0]) * (t - 2.0)


def run_carried_off(params, seen_from=3.0, jitter_m=0.0, duration_s=4.0):
    """The marker is hidden from 2 s (the one who merged with her is in front) and seen
    again from ``seen_from`` (up to ``jitter_m`` off her in x and y); returns
    [(t, state, report)]."""
    dut = TrackManager(params)
    state, pose, log = dut.initial_state(), np.zeros(3), []
    rng = np.random.default_rng(3)
    for k in range(int(round(duration_s / DT)) + 1):
        t = k * DT
        her = np.array([1.5 + 0.8 * t, 0.0])
        at = her + (rng.uniform(-jitter_m, jitter_m, 2) if t >= seen_from else 0.0)
        seen = t < 2.0 or t >= seen_from
        state, report = dut.step(state, time_s=t, pose=pose,
                                 measurement=marker(t, at, pose, seen),
                                 people_W=np.array([carried_off(t)]))
        log.append((t, state, report))
    return log


def test_the_marker_takes_back_a_track_the_lidar_carried_off_with_someone_else():
    """Identity comes from the marker: seen again, gated out of a track the lidar has moved
    onto someone else, marker_override_frames frames in a row in one place, it re-initialises
    the track there, with her velocity (park variant 3, crowd variant 17: a passer-by walking
    through her place while hiding her marker took the track for 10-12 s)."""
    params = TrackerParams(camera_offset_m=[0.12, 0.0])
    log = run_carried_off(params)
    off = [(t, s) for t, s, _ in log if 2.5 <= t < 3.0]
    assert all(s.source == UpdateSource.LIDAR for _, s in off)
    assert np.linalg.norm(off[-1][1].mean[:2] - carried_off(off[-1][0])) < 0.2  # carried off
    outcomes = [r.outcome for t, _, r in log if t >= 3.0 - 1e-9]
    n = params.marker_override_frames
    assert outcomes[:n] == ["gated"] * (n - 1) + ["reinitialized"]
    assert all(o == "accepted" for o in outcomes[n:])
    t, state, _ = log[-1]
    assert state.status == TrackStatus.TRACKING
    np.testing.assert_allclose(state.mean[:2], [1.5 + 0.8 * t, 0.0], atol=0.05)
    np.testing.assert_allclose(state.mean[2:], [0.8, 0.0], atol=0.1)  # her velocity
    # Without the override the marker stays gated out and the lidar keeps the wrong body.
    stuck = run_carried_off(TrackerParams(camera_offset_m=[0.12, 0.0],
                                          marker_override_frames=0))
    assert all(r.outcome == "gated" for t, _, r in stuck if t >= 3.0 - 1e-9)
    assert np.linalg.norm(stuck[-1][1].mean[:2] - carried_off(stuck[-1][0])) < 0.2


def test_scattered_gated_markers_do_not_take_the_track():
    """Gated marker frames that do not stay in one place (each more than
    marker_override_radius_m from the one before: a flicker of false detections) never
    re-initialise the track."""
    params = TrackerParams(camera_offset_m=[0.12, 0.0], marker_override_radius_m=0.1)
    log = run_carried_off(params, jitter_m=0.3)
    outcomes = [r.outcome for t, _, r in log if t >= 3.0 - 1e-9]
    assert "reinitialized" not in outcomes and outcomes.count("gated") >= 8
    assert np.linalg.norm(log[-1][1].mean[:2] - carried_off(log[-1][0])) < 0.3


def test_two_bodies_merged_in_the_scan_give_no_lidar_update():
    """Park variant 3: bob walks through alice's place while he hides her marker. Where
    their bodies touch the scan has one cluster (here at bob's centre), the one candidate
    near the prediction. Two candidates there a moment before, 0.5-0.7 m apart
    (``lidar_merge_gap_m``), make it ambiguous for ``lidar_merge_hold_s``: the track coasts
    on her velocity and stays hers; without it the track follows the merged cluster off
    with bob."""
    def alice(t):
        return np.array([1.5 + 0.8 * t, 0.0])

    def bob(t):  # crosses her way diagonally, through her place at t = 3 s
        return alice(3.0) + np.array([0.3, 1.0]) * (t - 3.0)

    def people(t, her):
        b = bob(t)
        return np.array([b]) if np.linalg.norm(b - her) < 0.5 else np.array([her, b])

    def seen(t):
        return not 2.7 <= t < 4.0

    def worst(gap_m):
        log = run(alice, people, seen, 4.0, params=TrackerParams(
            camera_offset_m=[0.12, 0.0], lidar_merge_gap_m=gap_m))
        return max(np.linalg.norm(s.mean[:2] - alice(t)) for t, s in log)

    assert worst(0.7) < 0.25
    assert worst(0.0) > 0.4


def test_a_passer_by_who_hides_her_is_not_taken_for_her():
    """Crowd variant 11: fay cuts diagonally through alice's place while hiding her from
    the camera and the lidar. The last scan with both shows them 0.84 m apart; then only
    fay's cluster is left near the prediction, and her velocity pairs her with alice's
    earlier place (the nearest body a window before), so she seems to continue alice's last
    lidar update. Any two candidates near the prediction, however far apart
    (``lidar_merge_gap_m`` 1.6, twice ``lidar_ambiguity_radius_m``), make a lone one after
    them no lidar update for ``lidar_merge_hold_s``: the track coasts on alice's velocity.
    At 0.7 (bodies that could merge into one cluster) the track went off with fay."""
    def alice(t):
        return np.array([2.0 + 0.8 * t, 0.0])

    def fay(t):
        return alice(3.0) + np.array([-0.4, 0.0]) + np.array([1.2, -0.9]) * (t - 3.0)

    def worst(params):
        dut = TrackManager(params)
        state, pose, scans, errors = dut.initial_state(), np.zeros(3), [], []
        for k in range(int(round(5.0 / DT)) + 1):
            t = k * DT
            her, she = alice(t), fay(t)
            apart = float(np.linalg.norm(her - she))
            scans.append(np.array([her, she]) if apart > 0.75 else np.array([she]))
            # PeopleMotion: each candidate against the nearest one a 0.3 s window before.
            velocity = velocities(scans[-1], scans[-4], 0.3) if k >= 3 else None
            state, _ = dut.step(state, time_s=t, pose=pose,
                                measurement=marker(t, her, pose, seen=apart > 1.0),
                                people_W=scans[-1], people_velocity_W=velocity)
            errors.append(float(np.linalg.norm(state.mean[:2] - her)))
        return max(errors)

    assert PARAMS.lidar_merge_gap_m == pytest.approx(2.0 * PARAMS.lidar_ambiguity_radius_m)
    assert worst(PARAMS) < 0.05
    assert worst(TrackerParams(camera_offset_m=[0.12, 0.0], lidar_merge_gap_m=0.7)) > 0.5


def test_slowing_into_a_corner_by_people_standing_keeps_the_lidar_update():
    """Park variant 49: she slows to 0.33 m/s into a corner with a pillar and someone
    standing 0.7 m from her, the marker out of sight. A track that walks (faster than
    ``lidar_standing_speed_mps``) is none of those who stand, so her candidate still updates
    it (``lidar_static_min_speed_mps`` 0.25). At 0.4 the slow track counted them: an
    ambiguous gate, no lidar update, and the coasting prediction drifted 0.6 m off."""
    def her(t):
        return np.array([2.0 + 0.9 * min(t, 3.0) + 0.33 * min(max(t - 3.0, 0.0), 2.0)
                         + 0.9 * max(t - 5.0, 0.0), 0.0])

    standing = [np.array([5.0, 0.65]), np.array([5.1, -0.65])]

    def worst(params):
        dut = TrackManager(params)
        state, pose, scans, errors = dut.initial_state(), np.zeros(3), [], []
        for k in range(int(round(7.0 / DT)) + 1):
            t = k * DT
            scans.append(np.array([her(t), *standing]))
            velocity = velocities(scans[-1], scans[-4], 0.3) if k >= 3 else None
            state, _ = dut.step(state, time_s=t, pose=pose,
                                measurement=marker(t, her(t), pose, seen=t < 2.5),
                                people_W=scans[-1], people_velocity_W=velocity)
            errors.append(float(np.linalg.norm(state.mean[:2] - her(t))))
        return max(errors)

    assert PARAMS.lidar_static_min_speed_mps == PARAMS.lidar_standing_speed_mps
    assert worst(PARAMS) < 0.1
    assert worst(TrackerParams(camera_offset_m=[0.12, 0.0],
                               lidar_static_min_speed_mps=0.4)) > 0.4


def turn_right(t, turn_s=3.0):
    """Walks +x at 0.9 m/s from (1.5, 0) and at ``turn_s`` turns right on the spot, walking
    -y at 0.9 m/s (doorway variant 19: beyond the door, with the marker turning away)."""
    if t < turn_s:
        return np.array([1.5 + 0.9 * t, 0.0])
    return np.array([1.5 + 0.9 * turn_s, -0.9 * (t - turn_s)])


def test_the_lidar_keeps_her_through_a_turn_that_hides_the_marker_when_asked():
    """The marker is last seen at 2.9 s; the lidar misses her at 3.0 and 3.1 s, as it does
    beside a door jamb. Then the track coasts on +x and the candidate, walking -y, is 1.3 m/s
    off its velocity: not it, and she is lost. ``lidar_continues_marker``: moved back along
    its velocity to the marker's last stamp she is where the estimate was then, the body it
    followed: the lidar keeps her."""
    def go(continues_marker):
        dut = TrackManager(TrackerParams(camera_offset_m=[0.12, 0.0],
                                         lidar_continues_marker=continues_marker))
        state, pose, worst = dut.initial_state(), np.zeros(3), 0.0
        for k in range(int(round(6.0 / DT)) + 1):
            t = k * DT
            a = turn_right(t)
            v = (turn_right(t + 0.15) - turn_right(t - 0.15)) / 0.3  # a 0.3 s window
            missed = 2.95 < t < 3.15
            state, _ = dut.step(state, time_s=t, pose=pose,
                                measurement=marker(t, a, pose, t < 2.95),
                                people_W=None if missed else np.array([a]),
                                people_velocity_W=None if missed else np.array([v]))
            worst = max(worst, float(np.linalg.norm(state.mean[:2] - a)))
        return worst, state

    worst, state = go(True)
    assert worst < 0.3 and state.status == TrackStatus.TRACKING
    assert state.source == UpdateSource.LIDAR and state.mean[3] < -0.7  # walking -y
    worst_off, state_off = go(False)
    assert worst_off > 1.0 and state_off.status != TrackStatus.TRACKING


def through_the_door(t):
    """Walks along x at 1 m/s through a door at x = 5, then from (5.6, 0) along -y."""
    if t <= 3.6:
        return np.array([2.0 + 1.0 * t, 0.0])
    return np.array([5.6, -0.8 * (t - 3.6)])


def door_errors(params, duration_s=6.0):
    """Doorway variant 21, the tracker alone: the jamb ends (0.55 m either side of her
    way) become person-like candidates as she walks past them and stand; the marker is
    hidden once she turns. The velocities are the PeopleMotion kind (against the scan a
    0.3 s window before): a jamb end just seen has none."""
    jambs = np.array([[5.0, 0.55], [5.0, -0.55]])
    dut = TrackManager(params)
    state, pose, scans, errors = dut.initial_state(), np.zeros(3), [], []
    for k in range(int(round(duration_s / DT)) + 1):
        t = k * DT
        her = through_the_door(t)
        scans.append(np.array([her, *jambs]) if t >= 3.1 - 1e-9 else np.array([her]))
        velocity = velocities(scans[-1], scans[-4], 0.3) if k >= 3 else None
        state, _ = dut.step(state, time_s=t, pose=pose,
                            measurement=marker(t, her, pose, seen=t < 3.6),
                            people_W=scans[-1], people_velocity_W=velocity)
        errors.append(float(np.linalg.norm(state.mean[:2] - her)))
    return errors, state


def test_a_jamb_end_seen_first_beside_her_holds_only_until_it_stands():
    """Just seen, the jamb ends' velocities are unknown: with her they make a close pair,
    and the merge hold keeps the lidar off her for a second, while she turns behind the
    wall and the track coasts straight on until it no longer moves like her (lost). With
    ``lidar_pair_until_standing`` the pair holds only until they are measured standing
    (0.3 s later): the lidar keeps her through the turn."""
    held, _ = door_errors(dataclasses.replace(PARAMS, lidar_pair_until_standing=False))
    until, state = door_errors(dataclasses.replace(PARAMS, lidar_pair_until_standing=True))
    assert max(held) > 1.0
    assert max(until) < 0.3 and state.status == TrackStatus.TRACKING
    assert state.source == UpdateSource.LIDAR


def test_a_walker_just_seen_beside_her_still_makes_a_pair():
    """The pending pair is dropped only for members measured standing: a passer-by of
    unknown velocity who then walks keeps the hold (the merge rule of park variant 3)."""
    from follower.estimation.lidar_candidates import merge_held, note_ambiguity
    from follower.estimation.track_state import TrackState

    params = dataclasses.replace(PARAMS, lidar_pair_until_standing=True)
    track = TrackState(mean=np.array([5.0, 0.0, 1.0, 0.0]), covariance=np.eye(4),
                       status=TrackStatus.TRACKING, distance_bearing=np.zeros(2),
                       filter_time_s=0.0)
    her, him = np.array([5.0, 0.0]), np.array([5.0, 0.6])
    note_ambiguity(track, np.array([her, him]), 1.0, params,
                   np.array([[1.0, 0.0], [np.nan, np.nan]]))
    assert track.pending_pair_s == 1.0 and track.pending_known == 1
    assert merge_held(1.5, track, params)
    # He walks (0.8 m/s): still a pair, now of known members.
    note_ambiguity(track, np.array([her + [0.3, 0], him + [0.3, -0.1]]), 1.3, params,
                   np.array([[1.0, 0.0], [0.8, -0.3]]))
    assert track.last_close_pair_s == 1.3 and merge_held(2.2, track, params)
    # Had he stood there instead, the pending pair would be none.
    track.last_close_pair_s = -np.inf
    note_ambiguity(track, np.array([her, him]), 1.0, params,
                   np.array([[1.0, 0.0], [np.nan, np.nan]]))
    note_ambiguity(track, np.array([her + [0.3, 0], him]), 1.3, params,
                   np.array([[1.0, 0.0], [0.02, 0.0]]))
    assert not merge_held(1.31, track, params)
