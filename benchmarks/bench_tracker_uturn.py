"""How late the tracker sees a person turn round (the u_turn scene's hard part), pure modules.

Scenario (per seed): the robot follows a walker 1.3 m behind at her pace (1.0 m/s) along
+x. At 2 s she turns round on a half circle of radius 0.35 m to her left (1.1 s, as u_turn's
path: out along y = 0, back along y = 0.7 m) and walks back towards the robot, which brakes
at 1.5 m/s^2 (the drive's limit) from the moment she starts to turn, and stands. The camera
(20 Hz, the tracker's fitted noise, frames stamped one step old) sees the marker on her back
while it faces the camera within 75 deg and is within +-30 deg of the optical axis; the
lidar (10 Hz, 1 cm of noise) gives her surface point nearest the lidar, and its velocity as
the stack measures it (:func:`follower.perception.people_motion.motion` and ``roll``, with
``motion_point`` "centre", window 0.3 s, carry on). The tracker gets the last scan at every
step, as the ``TargetTracker`` system does (``people_motion`` holds a scan until the next).

Reported per tracker variant, median over the seeds: how long after the truth the tracked
velocity along her way back (-x) passes 0.5 m/s and 0.9 m/s [s], its worst error in the 2 s
after she starts to turn [m/s], and the worst position error of the track from her marker
then [m] (once she faces the robot the marker is on her far side and the lidar sees her
chest: some 0.3 m of it is that). The follow law's braking cap and feed-forward use that
velocity: each 0.1 s late is some 0.1 m she walks at the robot before it brakes for her.
The lidar's velocity is the average over the last 0.3-0.6 s, taken as the velocity now: it
holds the track's velocity back in the turn (position updates alone follow her sooner), but
without it a track carried on the lidar runs on past a turn on the spot and is lost
(tests/estimation/test_tracker_lidar.py).

Run: .venv/bin/python benchmarks/bench_tracker_uturn.py
"""

import dataclasses
import math
import time

import numpy as np

from follower.estimation.target_geometry import world_to_measurement
from follower.estimation.target_tracker import TrackerParams, TrackManager
from follower.perception import people_motion as pm

DT = 0.05            # the tracker's (and camera's) period [s]
LIDAR_DT = 0.1       # the lidar's period [s]
SPEED = 1.0          # her pace [m/s]
TURN_AT_S = 2.0      # she starts to turn [s]
RADIUS = 0.35        # the half circle she turns on [m]
BODY_R = 0.2         # her body radius [m]; the marker is on its surface, on her back
BEHIND = 1.3         # the robot's distance behind her while she walks away [m]
BRAKE = 1.5          # the robot's braking [m/s^2]
DURATION_S = 4.5
SEEDS = 20
WINDOW_S = 0.3       # LidarPeopleParams.motion_window_s


def walker(t: float) -> tuple[np.ndarray, float]:
    """Her centre and heading at ``t``: out along y = 0, a half circle left, back along
    y = 2 RADIUS."""
    turn_s = math.pi * RADIUS / SPEED
    x0 = 1.3 + SPEED * TURN_AT_S
    if t < TURN_AT_S:
        return np.array([1.3 + SPEED * t, 0.0]), 0.0
    if t < TURN_AT_S + turn_s:
        a = (t - TURN_AT_S) / turn_s * math.pi
        return np.array([x0 + RADIUS * math.sin(a), RADIUS - RADIUS * math.cos(a)]), a
    return np.array([x0 - SPEED * (t - TURN_AT_S - turn_s), 2.0 * RADIUS]), math.pi


def robot_x(t: float) -> float:
    """The robot's x: at her pace 1.3 m behind, braking from her turn on, then standing."""
    if t < TURN_AT_S:
        return SPEED * t
    tb = min(t - TURN_AT_S, SPEED / BRAKE)
    return SPEED * TURN_AT_S + SPEED * tb - 0.5 * BRAKE * tb**2


def run_seed(seed: int, params: TrackerParams) -> dict:
    """One u-turn; the tracked velocity and position against the truth."""
    rng = np.random.default_rng(seed)
    manager = TrackManager(params)
    state = manager.initial_state((0.0, 0.0, 0.0))
    snaps = pm.empty_snapshots()
    scan, scan_t = None, -math.inf
    times = np.arange(0.0, DURATION_S, DT)
    vx_est, vx_true, pos_err = [], [], []
    prev_pose = np.zeros(3)
    for k, t in enumerate(times):
        pose = np.array([robot_x(t), 0.0, 0.0])
        # The lidar: a scan every LIDAR_DT, her surface point nearest the lidar.
        if t - scan_t >= LIDAR_DT - 1e-9:
            centre, _ = walker(t)
            ray = centre - pose[:2]
            u = ray / np.linalg.norm(ray)
            surface = centre - BODY_R * u + 0.01 * rng.standard_normal(2)
            centre_seen = surface + BODY_R * u  # lidar_people.centres_B, width 2 BODY_R
            moving = pm.motion(snaps, t, centre_seen[None, :], WINDOW_S, carry=True)
            snaps = pm.roll(snaps, t, centre_seen[None, :], WINDOW_S, carry=True)
            scan, scan_t = np.c_[surface[None, :], moving[:, 2:]], t
        # The camera: the frame of the step before, if the marker on her back faces it.
        m = [0.0, 0.0, 0.0, 0.0]
        if k > 0:
            c_prev, h_prev = walker(t - DT)
            back = -np.array([math.cos(h_prev), math.sin(h_prev)])
            marker = c_prev + BODY_R * back
            to_cam = prev_pose[:2] - marker
            facing = float(back @ to_cam) / np.linalg.norm(to_cam)
            r, b = world_to_measurement(marker, prev_pose, params.camera_offset_m)
            if facing > math.cos(math.radians(75.0)) and abs(b) < math.radians(30.0):
                m = [1.0, r + params.range_sigma(r) * rng.standard_normal(),
                     b + params.bearing_sigma_rad * rng.standard_normal(), t - DT]
        state, _ = manager.step(state, time_s=t, pose=pose, measurement=m,
                                people_W=scan[:, :2], people_velocity_W=scan[:, 2:])
        centre, heading = walker(t)
        vx_true.append(SPEED * math.cos(heading))
        vx_est.append(float(state.mean[2]))
        marker = centre - BODY_R * np.array([math.cos(heading), math.sin(heading)])
        pos_err.append(float(np.linalg.norm(state.mean[:2] - marker)))
        prev_pose = pose
    vx_est, vx_true, pos_err = np.array(vx_est), np.array(vx_true), np.array(pos_err)

    def late(level: float) -> float:
        """Seconds from the truth's velocity along -x passing ``level`` to the estimate's."""
        truth = times[np.argmax(-vx_true >= level)]
        passed = -vx_est >= level
        return float(times[np.argmax(passed)] - truth) if np.any(passed) else math.inf

    after = (times >= TURN_AT_S) & (times < TURN_AT_S + 2.0)
    return {"late_0.5": late(0.5), "late_0.9": late(0.9),
            "worst_dv": float(np.max(np.abs(vx_est - vx_true)[after])),
            "pos_err": float(np.max(pos_err[after]))}


VARIANTS = {
    "defaults": {},
    "no lidar velocity": {"lidar_velocity_sigma_mps": 0.0},
    "lidar velocity sigma 0.15": {"lidar_velocity_sigma_mps": 0.15},
    "lidar velocity sigma 0.6": {"lidar_velocity_sigma_mps": 0.6},
    "manoeuvre 6 m/s^2": {"manoeuvre_acceleration_sigma_mps2": 6.0},
}
"""TrackerParams changes side by side. Also tried here (session 24, not kept): the scan's
candidates moved to the step's time along their velocities; each scan used at one step
only instead of the two the 20 Hz tracker holds it for; the velocity measured only when
within 0.2-0.5 m/s of the track's (all three no better than the defaults);
and the velocity taken as the velocity of half a window ago, each IMM model widening its
noise by ``(sigma_a lag)^2`` (0.225 s: 0.25 s late against 0.35, but in the closed loop,
u_turn variants 0-49, her closest 0.012 m nearer in 40 runs of 50; docs/experiments.md)."""


def main():
    wall = time.perf_counter()
    print(f"u-turn: {SEEDS} seeds, {SPEED} m/s, half circle of {RADIUS} m at {TURN_AT_S} s, "
          f"robot {BEHIND} m behind braking at {BRAKE} m/s^2; tracker {1 / DT:.0f} Hz, "
          f"lidar {1 / LIDAR_DT:.0f} Hz")
    print("variant                     late 0.5 m/s [s]  late 0.9 m/s [s]  worst dv [m/s]"
          "  worst position [m]   (medians)")
    base = None
    for name, change in VARIANTS.items():
        params = dataclasses.replace(TrackerParams(), period_s=DT, **change)
        rows = [run_seed(seed, params) for seed in range(SEEDS)]
        med = {key: float(np.median([r[key] for r in rows])) for key in rows[0]}
        base = base or med
        print(f"  {name:26s} {med['late_0.5']:8.2f} {med['late_0.9']:17.2f} "
              f"{med['worst_dv']:15.2f} {med['pos_err']:15.2f}   "
              f"(late 0.5 ratio to defaults {med['late_0.5'] / base['late_0.5']:.2f})")
    print(f"wall time {time.perf_counter() - wall:.1f} s")


if __name__ == "__main__":
    main()
