"""Track management: gate, coasting, loss, re-acquisition, robustness (pure module)."""

import dataclasses
import math

import numpy as np
import pytest
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter

from follower.conventions import TrackStatus
from follower.estimation import kalman
from follower.estimation.target_geometry import measurement_to_world, world_to_measurement
from follower.estimation.target_tracker import TrackerParams, TrackManager, TrackState

DT = 0.1
NO_MEASUREMENT = [0.0, 0.0, 0.0, 0.0]


def noisy_measurement(params, rng, target_xy, pose, stamp_s):
    """What a detector with the tracker's own noise model reports for a target at target_xy."""
    r, b = world_to_measurement(target_xy, pose, params.camera_offset_m)
    r += params.range_sigma(r) * rng.standard_normal()
    b += params.bearing_sigma_rad * rng.standard_normal()
    return [1.0, r, b, stamp_s]


def walk_straight(t):
    """A person walking along +x at 1 m/s, 0.3 m left of the robot's line."""
    return np.array([2.0 + 1.0 * t, 0.3])


def follower_pose(t):
    """An idealised follower 1.2 m behind the walker, facing +x."""
    return np.array([walk_straight(t)[0] - 1.2, 0.0, 0.0])


def run(manager, n_steps, measure, pose_of=follower_pose, state=None):
    """Steps the tracker; measure(k, t) -> measurement. Returns per-step (t, state, report)."""
    state = manager.initial_state(pose_of(0.0)) if state is None else state
    log = []
    for k in range(n_steps):
        t = k * DT
        state, report = manager.step(state, time_s=t, pose=pose_of(t), measurement=measure(k, t))
        log.append((t, state, report))
    return log


# -- parameters --------------------------------------------------------------------------

@pytest.mark.parametrize(
    "field, value",
    [
        ("period_s", 0.0),
        ("range_sigma_m", -0.1),
        ("bearing_sigma_rad", 0.0),
        ("acceleration_sigma_mps2", -1.0),
        ("gate_mahalanobis_sq", math.nan),
        ("gate_min_radius_m", -0.5),
        ("gate_max_track_sigma_m", 0.0),
        ("lost_position_sigma_m", math.inf),
        ("max_coast_time_s", 0.0),
        ("reference_distance_m", -1.0),
        ("camera_offset_m", [0.1]),
        ("initial_velocity_sigma_mps", "fast"),
    ],
)
def test_bad_parameter_raises_value_error_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        TrackerParams(**{field: value}).validate()
    params = TrackerParams()
    setattr(params, field, value)  # as yaml_load_typed would
    with pytest.raises(ValueError, match=field):
        TrackManager(params)


def test_params_load_from_yaml():
    from pydrake.common.yaml import yaml_load_typed

    params = yaml_load_typed(
        schema=TrackerParams, data="camera_offset_m: [0.2, 0.01]\nmax_coast_time_s: 2.5\n"
    )
    assert params.camera_offset_m == [0.2, 0.01]
    assert params.max_coast_time_s == 2.5
    assert params.gate_mahalanobis_sq == TrackerParams().gate_mahalanobis_sq


def test_range_noise_grows_with_range():
    params = TrackerParams()
    assert params.range_sigma(4.0) > params.range_sigma(1.0) > params.range_sigma(0.0)
    np.testing.assert_allclose(
        params.range_sigma(2.0), params.range_sigma_m + 4.0 * params.range_sigma_coeff_per_m
    )


# -- waiting / first detection -----------------------------------------------------------

def test_waiting_estimate_keeps_the_robot_still():
    dut = TrackManager(TrackerParams(reference_distance_m=1.5))
    state = dut.initial_state()
    assert state.status == TrackStatus.WAITING
    np.testing.assert_allclose(state.mean, [1.5, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(state.distance_bearing, [1.5, 0.0])
    # Odometry drifts/turns while waiting: the estimate stays straight ahead at 1.5 m.
    pose = [0.3, -0.2, 2.0]
    state, report = dut.step(state, time_s=0.1, pose=pose, measurement=NO_MEASUREMENT)
    assert state.status == TrackStatus.WAITING and report.outcome == "none"
    np.testing.assert_allclose(
        state.mean[:2], [0.3 + 1.5 * math.cos(2.0), -0.2 + 1.5 * math.sin(2.0)]
    )
    np.testing.assert_allclose(state.mean[2:], 0.0)
    np.testing.assert_allclose(state.distance_bearing, [1.5, 0.0])


def test_first_detection_initialises_at_the_measurement_with_polar_covariance():
    dut = TrackManager()
    p = dut.params
    pose = [1.0, 1.0, 0.5]
    state, report = dut.step(
        dut.initial_state(), time_s=0.0, pose=pose, measurement=[1.0, 2.0, 0.2, 0.0]
    )
    assert state.status == TrackStatus.TRACKING and report.outcome == "initialized"
    expected_xy = measurement_to_world(2.0, 0.2, pose, p.camera_offset_m)
    np.testing.assert_allclose(state.mean, [*expected_xy, 0.0, 0.0], atol=1e-15)
    R = kalman.polar_measurement_covariance(2.0, 0.7, p.range_sigma(2.0), p.bearing_sigma_rad)
    np.testing.assert_allclose(state.covariance[:2, :2], R, atol=1e-15)
    np.testing.assert_allclose(
        state.covariance[2:, 2:], np.eye(2) * p.initial_velocity_sigma_mps**2
    )


# -- cross-check with filterpy ----------------------------------------------------------

def test_tracker_matches_filterpy_on_a_seeded_walk_with_dropouts():
    # Gate open, one model: compare the constant-velocity filter's algebra.
    params = TrackerParams(gate_mahalanobis_sq=1e9, manoeuvre_acceleration_sigma_mps2=0.0)
    dut = TrackManager(params)
    rng = np.random.default_rng(11)
    dropouts = rng.random(200) < 0.25
    dropouts[60:80] = True  # a 2 s occlusion
    measurements = [
        NO_MEASUREMENT if (dropouts[k] or k == 0) else
        noisy_measurement(params, rng, walk_straight(k * DT), follower_pose(k * DT), k * DT)
        for k in range(200)
    ]
    # k == 0 has no measurement (waiting); the first detection initialises both filters.
    log = run(dut, 200, lambda k, t: measurements[k])

    ref = None
    worst = 0.0
    for k, (t, state, _) in enumerate(log):
        m = measurements[k]
        if ref is None:
            if m[0] == 0.0:
                continue
            pose = follower_pose(t)
            z = measurement_to_world(m[1], m[2], pose, params.camera_offset_m)
            ref = KalmanFilter(dim_x=4, dim_z=2)
            ref.x = np.array([*z, 0.0, 0.0])
            ref.P = np.diag([0.0, 0.0, 1.0, 1.0])
            ref.P[:2, :2] = dut.measurement_covariance(m[1], pose[2] + m[2])
            ref.F = kalman.transition_matrix(DT)
            ref.H = kalman.H.copy()
            ref.Q = Q_discrete_white_noise(
                dim=2, dt=DT, var=params.acceleration_sigma_mps2**2, block_size=2,
                order_by_dim=False,
            )
        else:
            ref.predict()
            if m[0] == 1.0:
                pose = follower_pose(t)
                z = measurement_to_world(m[1], m[2], pose, params.camera_offset_m)
                ref.update(z, R=dut.measurement_covariance(m[1], pose[2] + m[2]))
        worst = max(worst, float(np.max(np.abs(state.mean - ref.x.ravel()))),
                    float(np.max(np.abs(state.covariance - ref.P))))
    assert ref is not None
    assert worst <= 1e-9, worst


# -- occlusion, coasting, re-detection -----------------------------------------------------

def test_two_second_occlusion_of_a_straight_walk_keeps_error_below_0_3_m():
    dut = TrackManager(TrackerParams(camera_offset_m=[0.12, 0.0]))  # the robot's mast camera
    rng = np.random.default_rng(5)
    occluded = (3.0, 5.0)

    def measure(k, t):
        if occluded[0] <= t < occluded[1]:
            return NO_MEASUREMENT
        return noisy_measurement(dut.params, rng, walk_straight(t), follower_pose(t), t)

    log = run(dut, 70, measure)
    during = [(t, s) for t, s, _ in log if occluded[0] <= t < occluded[1]]
    errors = [np.linalg.norm(s.mean[:2] - walk_straight(t)) for t, s in during]
    assert len(errors) == 20
    assert max(errors) < 0.3, max(errors)
    assert all(s.status == TrackStatus.COASTING for _, s in during)
    # Re-detection right after: accepted through the gate (not re-initialised), tracking again.
    after = [(s, r) for t, s, r in log if t >= occluded[1]]
    assert after[0][1].outcome == "accepted"
    assert all(s.status == TrackStatus.TRACKING for s, _ in after)


def test_covariance_grows_while_coasting_and_shrinks_on_redetection():
    dut = TrackManager()
    rng = np.random.default_rng(6)

    def measure(k, t):
        if 20 <= k < 35:
            return NO_MEASUREMENT
        return noisy_measurement(dut.params, rng, walk_straight(t), follower_pose(t), t)

    log = run(dut, 40, measure)
    traces = [np.trace(s.covariance[:2, :2]) for _, s, _ in log]
    coasting = traces[19:35]  # from the last update into the gap
    assert all(b > a for a, b in zip(coasting, coasting[1:], strict=False))
    assert traces[35] < 0.5 * traces[34]
    assert log[35][2].outcome == "accepted"


def test_second_target_1_5_m_away_does_not_capture_the_track():
    dut = TrackManager()
    rng = np.random.default_rng(8)
    distractor_offset = np.array([0.0, 1.5])

    def measure(k, t):
        target = walk_straight(t)
        if 30 <= k < 50 and k % 2 == 0:  # the detector alternates between the two markers
            target = target + distractor_offset
        elif 50 <= k < 62:  # then only the distractor is seen for 1.2 s
            target = target + distractor_offset
        return noisy_measurement(dut.params, rng, target, follower_pose(t), t)

    log = run(dut, 80, measure)
    distractor_steps = [(k, r) for k, (_, _, r) in enumerate(log)
                        if (30 <= k < 50 and k % 2 == 0) or 50 <= k < 62]
    assert all(r.outcome == "gated" for _, r in distractor_steps)
    errors = [np.linalg.norm(s.mean[:2] - walk_straight(t)) for t, s, _ in log[30:]]
    assert max(errors) < 0.3, max(errors)
    assert all(s.status != TrackStatus.LOST for _, s, _ in log)
    assert log[62][2].outcome == "accepted"


def test_lost_after_max_coast_time_then_reacquired_anywhere():
    params = TrackerParams(max_coast_time_s=1.0, lost_position_sigma_m=100.0)
    dut = TrackManager(params)
    rng = np.random.default_rng(9)
    jump = np.array([3.0, -2.0])  # the target comes back far from where it was lost

    def measure(k, t):
        if k < 20:
            return noisy_measurement(params, rng, walk_straight(t), follower_pose(t), t)
        if k < 40:
            return NO_MEASUREMENT
        return noisy_measurement(params, rng, walk_straight(t) + jump, follower_pose(t), t)

    log = run(dut, 45, measure)
    statuses = [s.status for _, s, _ in log]
    last_seen_t = log[19][0]
    for t, s, _ in log[20:40]:
        expected = TrackStatus.COASTING if t - last_seen_t <= 1.0 + 1e-9 else TrackStatus.LOST
        assert s.status == expected, (t, s.status)
    assert TrackStatus.LOST in statuses
    # While lost the estimate holds still with zero velocity and a frozen covariance.
    lost = [s for _, s, _ in log[20:40] if s.status == TrackStatus.LOST]
    assert len(lost) >= 2
    np.testing.assert_allclose(lost[-1].mean[2:], 0.0)
    np.testing.assert_allclose(lost[-1].mean[:2], lost[0].mean[:2])
    np.testing.assert_allclose(lost[-1].covariance, lost[0].covariance)
    # Re-acquired far away, at the new position.
    t40, s40, r40 = log[40]
    assert r40.outcome == "initialized" and s40.status == TrackStatus.TRACKING
    assert np.linalg.norm(s40.mean[:2] - (walk_straight(t40) + jump)) < 0.2


def test_lost_when_position_covariance_passes_the_bound():
    params = TrackerParams(lost_position_sigma_m=0.2, max_coast_time_s=100.0)
    dut = TrackManager(params)
    rng = np.random.default_rng(10)

    def measure(k, t):
        if k < 20:
            return noisy_measurement(params, rng, walk_straight(t), follower_pose(t), t)
        return NO_MEASUREMENT

    log = run(dut, 60, measure)
    first_lost = next(k for k, (_, s, _) in enumerate(log) if s.status == TrackStatus.LOST)
    assert log[first_lost][1].position_sigma_m() > 0.2
    assert log[first_lost - 1][1].position_sigma_m() <= 0.2
    assert log[first_lost - 1][1].status == TrackStatus.COASTING


def test_coasting_track_reacquires_only_near_the_prediction():
    dut = TrackManager()
    rng = np.random.default_rng(12)

    def measure(k, t):
        if k < 20:
            return noisy_measurement(dut.params, rng, walk_straight(t), follower_pose(t), t)
        return NO_MEASUREMENT

    log = run(dut, 25, measure)
    state = log[-1][1]
    assert state.status == TrackStatus.COASTING
    t = 25 * DT
    pose = follower_pose(t)
    far = noisy_measurement(dut.params, rng, walk_straight(t) + [0.0, -2.0], pose, t)
    _, report = dut.step(state, time_s=t, pose=pose, measurement=far)
    assert report.outcome == "gated"
    near = noisy_measurement(dut.params, rng, walk_straight(t), pose, t)
    new_state, report = dut.step(state, time_s=t, pose=pose, measurement=near)
    assert report.outcome == "accepted" and new_state.status == TrackStatus.TRACKING


# -- robustness ------------------------------------------------------------------------------

def tracking_state(dut, seed=13):
    rng = np.random.default_rng(seed)
    log = run(dut, 15, lambda k, t: noisy_measurement(
        dut.params, rng, walk_straight(t), follower_pose(t), t))
    return log[-1][1]


def assert_same_state(a: TrackState, b: TrackState):
    np.testing.assert_array_equal(a.mean, b.mean)
    np.testing.assert_array_equal(a.covariance, b.covariance)
    np.testing.assert_array_equal(a.distance_bearing, b.distance_bearing)
    assert a.status == b.status


@pytest.mark.parametrize(
    "bad",
    [
        [1.0, math.nan, 0.1, 1.5],
        [1.0, 2.0, math.inf, 1.5],
        [1.0, -1.0, 0.1, 1.5],
        [1.0, 0.0, 0.1, 1.5],
        [1.0, 2.0, 0.1, math.nan],
        [math.nan, 2.0, 0.1, 1.5],
    ],
)
def test_non_finite_or_impossible_measurement_is_rejected_without_corruption(bad):
    dut = TrackManager()
    state = tracking_state(dut)
    t, pose = 1.5, follower_pose(1.5)
    predicted, _ = dut.step(state, time_s=t, pose=pose, measurement=NO_MEASUREMENT)
    got, report = dut.step(state, time_s=t, pose=pose, measurement=bad)
    assert report.outcome in ("invalid", "none")
    assert_same_state(got, predicted)
    assert np.all(np.isfinite(got.mean)) and np.all(np.isfinite(got.covariance))


def test_non_finite_pose_does_not_corrupt_the_track():
    dut = TrackManager()
    state = tracking_state(dut)
    t = 1.5
    got, report = dut.step(state, time_s=t, pose=[math.nan, 0.0, 0.0],
                           measurement=[1.0, 1.2, 0.1, t])
    assert report.outcome == "invalid"
    assert np.all(np.isfinite(got.mean)) and np.all(np.isfinite(got.covariance))
    assert np.all(np.isfinite(got.distance_bearing)) and np.all(np.isfinite(got.pose))
    np.testing.assert_array_equal(got.pose, state.pose)


def test_a_measurement_is_never_used_twice():
    dut = TrackManager()
    state = tracking_state(dut)
    pose = follower_pose(1.5)
    m = noisy_measurement(dut.params, np.random.default_rng(1), walk_straight(1.5), pose, 1.5)
    once, r1 = dut.step(state, time_s=1.5, pose=pose, measurement=m)
    assert r1.outcome == "accepted"
    twice, r2 = dut.step(once, time_s=1.6, pose=follower_pose(1.6), measurement=m)
    predict_only, _ = dut.step(once, time_s=1.6, pose=follower_pose(1.6),
                               measurement=NO_MEASUREMENT)
    assert r2.outcome == "stale"
    assert_same_state(twice, predict_only)
    older = list(m)
    older[3] = 1.4  # an older frame arriving late is not used either
    _, r3 = dut.step(once, time_s=1.6, pose=follower_pose(1.6), measurement=older)
    assert r3.outcome == "stale"


def test_step_does_not_modify_its_input_state():
    dut = TrackManager()
    state = tracking_state(dut)
    before = dataclasses.replace(state, mean=state.mean.copy(),
                                 covariance=state.covariance.copy())
    dut.step(state, time_s=1.5, pose=follower_pose(1.5), measurement=[1.0, 1.2, 0.0, 1.5])
    assert_same_state(state, before)


def test_measurement_between_steps_uses_the_pose_at_its_stamp():
    """A robot spinning at 1 rad/s sees a still target; each frame is stamped at the previous
    step (the detector's output is one step old). Noise-free, the estimate must stay exact."""
    dut = TrackManager()
    p = dut.params
    target = np.array([2.0, 1.0])

    def pose_of(t):
        return np.array([0.1 * t, 0.0, -0.5 + 1.0 * t])

    def measure(k, t):
        if k == 0:
            return NO_MEASUREMENT
        stamp = t - DT
        r, b = world_to_measurement(target, pose_of(stamp), p.camera_offset_m)
        return [1.0, r, b, stamp]

    log = run(dut, 10, measure, pose_of=pose_of)
    for _, s, r in log[1:]:
        assert r.outcome in ("initialized", "accepted")
        np.testing.assert_allclose(s.mean, [*target, 0.0, 0.0], atol=1e-9)
    # Controller's input uses the current pose.
    t, s, _ = log[-1]
    pose = pose_of(t)
    expected_phi = math.atan2(target[1] - pose[1], target[0] - pose[0]) - pose[2]
    np.testing.assert_allclose(s.distance_bearing[1], expected_phi, atol=1e-9)


def test_state_round_trips_through_vectors():
    dut = TrackManager()
    state = tracking_state(dut)
    back = TrackState.from_vectors(state.mean, state.covariance.ravel(), [float(state.status)],
                                   state.distance_bearing, state.bookkeeping())
    assert_same_state(back, state)
    np.testing.assert_array_equal(back.bookkeeping(), state.bookkeeping())


# -- the reported velocity ---------------------------------------------------------------

def brisk_stop(t):
    """1.2 m/s along +x from (2, 0.2), braking at 1.2 m/s^2 from t = 3 s to a stand at 4 s."""
    tb = min(max(t - 3.0, 0.0), 1.0)
    return np.array([2.0 + 1.2 * min(t, 3.0) + 1.2 * tb - 0.6 * tb**2, 0.2])


def stop_speed(t):
    return 1.2 if t < 3.0 else max(0.0, 1.2 - 1.2 * (t - 3.0))


def run_stop(manoeuvre_velocity, seed):
    """The camera's rate (20 Hz) and the fitted noise, a follower 1.2 m behind: per step the
    time, the reported state and the manoeuvring model's velocity."""
    params = TrackerParams(period_s=0.05, manoeuvre_velocity=manoeuvre_velocity)
    manager, rng = TrackManager(params), np.random.default_rng(seed)

    def pose(t):
        return np.array([brisk_stop(t)[0] - 1.2, 0.0, 0.0])

    state, log = manager.initial_state(pose(0.0)), []
    for k in range(120):
        t = 0.05 * k
        z = noisy_measurement(params, rng, brisk_stop(t), pose(t), t)
        state, _ = manager.step(state, time_s=t, pose=pose(t), measurement=z)
        log.append((t, state))
    return log


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_manoeuvre_velocity_reports_a_stop_sooner_and_leaves_the_filter_alone(seed):
    mixed, reported = run_stop(False, seed), run_stop(True, seed)
    t = np.array([row[0] for row in mixed])
    for (_, a), (_, b) in zip(mixed, reported, strict=True):
        # The filter is the same to the bit: the position, the covariance, the models.
        np.testing.assert_array_equal(a.mean[:2], b.mean[:2])
        np.testing.assert_array_equal(a.covariance, b.covariance)
        np.testing.assert_array_equal(a.model_means, b.model_means)
        # Only the reported velocity differs: the manoeuvring model's.
        np.testing.assert_array_equal(b.mean[2:], b.model_means[1][2:])
    truth = np.array([stop_speed(x) for x in t])

    def speed(log):
        return np.array([np.hypot(*s.mean[2:]) for _, s in log])

    braking = (t > 3.0) & (t <= 4.0)
    late_mix = np.mean(speed(mixed)[braking] - truth[braking])
    late_reported = np.mean(speed(reported)[braking] - truth[braking])
    # At 20 Hz and ~1 cm of noise the mix hardly sees the stop as a manoeuvre: it is late
    # by a walking model's lag (~0.1 s); the manoeuvring model is at most 80 % as late.
    assert late_mix > 0.05
    assert late_reported < 0.8 * late_mix
    # Walking steadily both are unbiased (the reported speed is noisier, not slower).
    walking = (t > 1.5) & (t < 3.0)
    assert abs(np.mean(speed(reported)[walking] - 1.2)) < 0.03
