"""Target tracker benchmark: estimate error on seeded synthetic walks with occlusions, the
filterpy cross-check residual, and time per step (pure step, filterpy, Drake system).

Scenario (per seed): a person walks a random polyline at 1.0-1.4 m/s with turns of up to
60 deg at its waypoints; a kinematic follower robot steers on the tracker's own
``target_distance_bearing`` and velocity estimate (P control towards 1 m plus speed
feed-forward) with odometry = truth; the camera reports the target's range/bearing with the
tracker's noise model when it is within 5 m and +-30 deg, drops 10 % of frames at random,
and is blind during two occlusions (2 s and 2.5 s). Frames are stamped one step old (the
detector's output is state). Errors are the tracker's estimate vs the true target position,
in metres. A LOST track holds still, so the (search-less) robot stops; a walker that leaves
its view then is never seen again, which the "all steps" numbers include.

A second scenario, *stops*: at the camera's 20 Hz and the fitted noise, a walker at
0.9-1.4 m/s brakes to a stand in 0.7-1.2 s, walks on and stops again, a follower 1.1 m
behind; the reported speed's bias while she slows, while she starts and while she walks
steadily, with the IMM's mix and with ``manoeuvre_velocity`` (the manoeuvring model's),
side by side on the same measurements.

Run: .venv/bin/python benchmarks/bench_tracker.py
"""

import math
import time

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter
from pydrake.systems.analysis import Simulator

from follower.conventions import TrackStatus, wrap_angle
from follower.estimation import kalman
from follower.estimation.target_geometry import measurement_to_world, world_to_measurement
from follower.estimation.target_tracker import TrackerParams, TrackManager
from follower.estimation.tracker_system import TargetTracker

DT = 0.1
DURATION_S = 60.0
OCCLUSIONS_S = ((15.0, 17.0), (35.0, 37.5))
N_SEEDS = 20


def noisy_measurement(params, rng, range_m, bearing_rad, stamp_s):
    """A detection of the true range and bearing with the tracker's own noise model."""
    return [1.0, range_m + params.range_sigma(range_m) * rng.standard_normal(),
            bearing_rad + params.bearing_sigma_rad * rng.standard_normal(), stamp_s]


def walker_path(rng):
    """Positions at every step of a walk along random waypoints (turns up to 60 deg)."""
    speed = rng.uniform(1.0, 1.4)
    heading, p = 0.0, np.array([1.5, 0.0])
    points = [p.copy()]
    for _ in range(12):
        heading += rng.uniform(-1.05, 1.05)
        p = p + rng.uniform(4.0, 8.0) * np.array([math.cos(heading), math.sin(heading)])
        points.append(p.copy())
    points = np.array(points)
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    s = speed * np.arange(0.0, DURATION_S, DT)
    return np.column_stack([np.interp(s, arc, points[:, 0]), np.interp(s, arc, points[:, 1])])


def run_seed(seed, params):
    rng = np.random.default_rng(seed)
    path = walker_path(rng)
    manager = TrackManager(params)
    state = manager.initial_state()
    pose = np.zeros(3)
    prev_pose = pose.copy()
    errors, occluded_flags, statuses = [], [], []
    for k, target in enumerate(path):
        t = k * DT
        occluded = any(a <= t < b for a, b in OCCLUSIONS_S)
        m = [0.0, 0.0, 0.0, 0.0]
        if k > 0 and not occluded and rng.random() > 0.1:
            # The frame was taken at the previous step, from the previous pose.
            r, b = world_to_measurement(path[k - 1], prev_pose, params.camera_offset_m)
            if r < 5.0 and abs(b) < math.radians(30.0):
                m = noisy_measurement(params, rng, r, b, t - DT)
        state, _ = manager.step(state, time_s=t, pose=pose, measurement=m)
        errors.append(float(np.linalg.norm(state.mean[:2] - target)))
        occluded_flags.append(m[0] == 0.0)  # no frame this step: occluded, out of view, dropped
        statuses.append(int(state.status))
        # Kinematic follower: v on the distance error plus the estimated target speed along
        # the heading, omega on the bearing (both saturated).
        d, phi = state.distance_bearing
        v_target = state.mean[2] * math.cos(pose[2]) + state.mean[3] * math.sin(pose[2])
        v = float(np.clip(v_target + 1.0 * (d - params.reference_distance_m), -0.5, 2.5))
        omega = float(np.clip(2.0 * phi, -2.0, 2.0))
        prev_pose = pose.copy()
        pose = np.array([pose[0] + v * DT * math.cos(pose[2]),
                         pose[1] + v * DT * math.sin(pose[2]),
                         wrap_angle(pose[2] + omega * DT)])
    errors = np.array(errors)
    occluded_flags = np.array(occluded_flags)
    statuses = np.array(statuses)
    # Error statistics from the first detection on.
    started = np.argmax(statuses != int(TrackStatus.WAITING))
    return errors[started:], occluded_flags[started:], statuses[started:]


def filterpy_residual(params, seed=0, n_steps=600):
    """Max |difference| in mean and covariance vs filterpy's KalmanFilter, open gate, with
    the tracker's single constant-velocity model (no IMM; its algebra is checked against
    filterpy's IMMEstimator in tests/estimation/test_imm.py)."""
    params = TrackerParams(**{**params.__dict__, "gate_mahalanobis_sq": 1e9,
                              "manoeuvre_acceleration_sigma_mps2": 0.0})
    manager = TrackManager(params)
    rng = np.random.default_rng(seed)
    state = manager.initial_state()
    ref = None
    worst = 0.0
    for k in range(n_steps):
        t = k * DT
        target = np.array([2.0 + math.sin(0.1 * t) * 3.0, 0.5 * t])
        pose = np.array([0.02 * t, 0.4 * t, 0.01 * t])
        seen = rng.random() > 0.3 and not (200 <= k < 230)
        m = [0.0, 0.0, 0.0, 0.0]
        if seen:
            r, b = world_to_measurement(target, pose, params.camera_offset_m)
            m = [1.0, r + 0.03 * rng.standard_normal(), b + 0.005 * rng.standard_normal(), t]
        state, _ = manager.step(state, time_s=t, pose=pose, measurement=m)
        if seen:
            z = measurement_to_world(m[1], m[2], pose, params.camera_offset_m)
            R = manager.measurement_covariance(m[1], pose[2] + m[2])
        if ref is None:
            if not seen:
                continue
            ref = KalmanFilter(dim_x=4, dim_z=2)
            ref.x = np.array([*z, 0.0, 0.0])
            ref.P = np.diag([0.0, 0.0, 1.0, 1.0]) * params.initial_velocity_sigma_mps**2
            ref.P[:2, :2] = R
            ref.F = kalman.transition_matrix(DT)
            ref.H = kalman.H.copy()
            ref.Q = Q_discrete_white_noise(2, DT, params.acceleration_sigma_mps2**2,
                                           block_size=2, order_by_dim=False)
        else:
            ref.predict()
            if seen:
                ref.update(z, R=R)
        worst = max(worst, float(np.max(np.abs(state.mean - ref.x.ravel()))),
                    float(np.max(np.abs(state.covariance - ref.P))))
    return worst


def time_per_step(params, n_steps=3000):
    rng = np.random.default_rng(1)
    meas = [[1.0, 2.0 + 0.02 * rng.standard_normal(), 0.005 * rng.standard_normal(), k * DT]
            for k in range(n_steps)]
    manager = TrackManager(params)
    state = manager.initial_state()
    start = time.perf_counter()
    for k in range(n_steps):
        state, _ = manager.step(state, time_s=k * DT, pose=(0.0, 0.0, 0.0), measurement=meas[k])
    pure_ms = (time.perf_counter() - start) / n_steps * 1e3

    ref = KalmanFilter(dim_x=4, dim_z=2)
    ref.x = np.array([2.12, 0.0, 0.0, 0.0])
    ref.F = kalman.transition_matrix(DT)
    ref.H = kalman.H.copy()
    ref.Q = kalman.process_noise(DT, params.acceleration_sigma_mps2)
    start = time.perf_counter()
    for k in range(n_steps):
        ref.predict()
        z = measurement_to_world(meas[k][1], meas[k][2], (0.0, 0.0, 0.0), params.camera_offset_m)
        ref.update(z, R=manager.measurement_covariance(meas[k][1], meas[k][2]))
    filterpy_ms = (time.perf_counter() - start) / n_steps * 1e3

    dut = TargetTracker(params)
    context = dut.CreateDefaultContext()
    dut.GetInputPort("pose_estimate").FixValue(context, np.zeros(3))
    port = dut.GetInputPort("measurement")
    simulator = Simulator(dut, context)
    start = time.perf_counter()
    for k in range(n_steps):
        port.FixValue(context, np.array(meas[k]))
        simulator.AdvanceTo(k * DT + 0.05)
    drake_ms = (time.perf_counter() - start) / n_steps * 1e3
    return pure_ms, filterpy_ms, drake_ms


STOP_SEEDS = 20
STOP_DT = 0.05


def stop_walk(rng):
    """Times, positions and speeds of walk, stop, stand, walk on, stop (along +x)."""
    pace, brake_s = rng.uniform(0.9, 1.4), rng.uniform(0.7, 1.2)
    phases = [(3.0, pace, pace), (brake_s, pace, 0.0), (2.0, 0.0, 0.0), (brake_s, 0.0, pace),
              (3.0, pace, pace), (brake_s, pace, 0.0), (2.0, 0.0, 0.0)]
    t, x, v = [0.0], [2.0], [pace]
    for duration, v0, v1 in phases:
        for k in range(1, int(round(duration / STOP_DT)) + 1):
            s = k * STOP_DT / duration
            speed = v0 + (v1 - v0) * s
            x.append(x[-1] + 0.5 * (v[-1] + speed) * STOP_DT)
            v.append(speed)
            t.append(t[-1] + STOP_DT)
    return np.array(t), np.array(x), np.array(v)


def stop_biases(manoeuvre_velocity):
    """Mean reported-minus-true speed [m/s] while slowing, starting and walking steadily."""
    params = TrackerParams(period_s=STOP_DT, manoeuvre_velocity=manoeuvre_velocity)
    errors = {"slowing": [], "starting": [], "steady": []}
    for seed in range(STOP_SEEDS):
        rng = np.random.default_rng(seed)
        t, x, v = stop_walk(rng)
        manager = TrackManager(params)
        state = manager.initial_state((x[0] - 1.1, 0.0, 0.0))
        accel = np.gradient(v, t)
        for k in range(len(t)):
            pose = (x[k] - 1.1, 0.0, 0.0)
            r, b = world_to_measurement((x[k], 0.2), pose, params.camera_offset_m)
            state, _ = manager.step(state, time_s=t[k], pose=pose,
                                    measurement=noisy_measurement(params, rng, r, b, t[k]))
            if t[k] < 1.0:
                continue
            error = math.hypot(*state.mean[2:]) - v[k]
            kind = ("slowing" if accel[k] < -0.3 else "starting" if accel[k] > 0.3
                    else "steady" if v[k] > 0.5 else None)
            if kind:
                errors[kind].append(error)
    return {kind: (np.mean(e), np.sqrt(np.mean(np.square(e)))) for kind, e in errors.items()}


def main():
    params = TrackerParams()
    wall = time.perf_counter()
    all_err, all_occ, all_alive, n_unrecovered = [], [], [], 0
    for seed in range(N_SEEDS):
        err, occ, status = run_seed(seed, params)
        all_err.append(err)
        all_occ.append(occ)
        all_alive.append(status != int(TrackStatus.LOST))
        n_unrecovered += int(status[-1] == int(TrackStatus.LOST))
    err = np.concatenate(all_err)
    occ = np.concatenate(all_occ)
    alive = np.concatenate(all_alive)
    print(f"synthetic walks: {N_SEEDS} seeds x {DURATION_S:.0f} s, occlusions {OCCLUSIONS_S} s, "
          f"10 % random dropouts, camera 5 m / +-30 deg, tracker at {1 / DT:.0f} Hz")
    print(f"  track alive (not LOST) {alive.mean():.1%} of steps; "
          f"{n_unrecovered} seeds lost the walker for good (it left the view of a stopped robot)")
    print(f"  estimate error [m], track alive: mean {err[alive].mean():.3f}  "
          f"max {err[alive].max():.3f}  p95 {np.percentile(err[alive], 95):.3f}")
    vis, hid = alive & ~occ, alive & occ
    print(f"    with a frame: mean {err[vis].mean():.3f}  max {err[vis].max():.3f};  "
          f"without (occluded/out of view/dropped): mean {err[hid].mean():.3f}  "
          f"max {err[hid].max():.3f}")
    print(f"  estimate error [m], all steps incl. LOST: mean {err.mean():.3f}  max {err.max():.3f}")
    print(f"filterpy cross-check: max |mean, covariance difference| = "
          f"{filterpy_residual(params):.2e}")
    pure_ms, filterpy_ms, drake_ms = time_per_step(params)
    print(f"time per step [ms]: pure TrackManager.step {pure_ms:.4f}, "
          f"filterpy predict+update {filterpy_ms:.4f} (ratio pure/filterpy "
          f"{pure_ms / filterpy_ms:.2f}), TargetTracker in Simulator {drake_ms:.4f} "
          f"(ratio drake/pure {drake_ms / pure_ms:.2f})")
    mix, model = stop_biases(False), stop_biases(True)
    print(f"stops: {STOP_SEEDS} seeds at {1 / STOP_DT:.0f} Hz, reported speed minus true [m/s], "
          f"mean (rms): the IMM's mix | manoeuvre_velocity")
    for kind in ("slowing", "starting", "steady"):
        (b0, r0), (b1, r1) = mix[kind], model[kind]
        print(f"  {kind:8s} {b0:+.3f} ({r0:.3f}) | {b1:+.3f} ({r1:.3f})   bias ratio "
              f"{b1 / b0 if abs(b0) > 1e-9 else math.nan:.2f}")
    print(f"wall time {time.perf_counter() - wall:.1f} s")


if __name__ == "__main__":
    main()
