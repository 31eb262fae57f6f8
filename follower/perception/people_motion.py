"""How the lidar's person candidates move (pure maths): positions in W and velocities over
the ground, from one scan to a scan a while before.

The lidar person detector (:mod:`follower.perception.lidar_people`) sees each scan on its
own. To tell a walker from a pillar, someone crossing from someone standing, and the target
from a passer-by walking another way, the candidates are placed in W with the robot's pose
(odometry) and paired with the nearest candidate of an earlier scan:

* Two *snapshots* of the candidates in W are kept, taken ``window_s`` apart (the newer is
  replaced once it is a window old, so the older one is one to two windows old). A snapshot
  is ``[time_s, count, x_0, y_0, x_1, y_1, ...]`` (:data:`SNAPSHOT_SIZE`).
* A candidate's velocity is ``(p_now - p_then) / (t_now - t_then)`` against the nearest
  candidate of the older snapshot, if that one is within ``max_speed_mps * dt`` (no one walks
  faster); otherwise it is unknown (NaN: it has just appeared, or jumped).

Over 0.3-0.6 s the lidar's centimetre noise gives about 0.05 m/s of velocity noise; a
person changing pace or direction within the window reads as the average over it.

Port layout :data:`PEOPLE_MOTION_SIZE`: ``[count, x_0_m, y_0_m, vx_0_mps, vy_0_mps, ...]``,
the candidates in the order of the detector's ``people`` vector, in W.
"""

import math

import numpy as np

from follower.perception.lidar_people import MAX_CANDIDATES, pack_rows, unpack_rows

MOTION_FIELDS = 4  # x_m, y_m, vx_mps, vy_mps (in W)
PEOPLE_MOTION_SIZE = 1 + MAX_CANDIDATES * MOTION_FIELDS
SNAPSHOT_SIZE = 2 + 2 * MAX_CANDIDATES
MAX_PERSON_SPEED_MPS = 2.5
"""No one walks faster: a nearest earlier candidate farther than this allows is someone else."""


def empty_snapshots() -> np.ndarray:
    """Two empty snapshots (taken at -inf), the initial state."""
    one = np.zeros(SNAPSHOT_SIZE)
    one[0] = -math.inf
    return np.r_[one, one]


def snapshot(time_s: float, people_W) -> np.ndarray:
    """One snapshot of the (finite) candidates, at most :data:`MAX_CANDIDATES`."""
    people_W = np.asarray(people_W, dtype=float).reshape(-1, 2)
    kept = people_W[np.all(np.isfinite(people_W), axis=1)][:MAX_CANDIDATES]
    out = np.zeros(SNAPSHOT_SIZE)
    out[:2] = time_s, len(kept)
    out[2:2 + 2 * len(kept)] = kept.ravel()
    return out


def snapshot_points(one: np.ndarray) -> np.ndarray:
    """The (count, 2) candidates of one snapshot."""
    count = int(min(max(one[1], 0), MAX_CANDIDATES)) if math.isfinite(one[1]) else 0
    return np.asarray(one[2:2 + 2 * count], dtype=float).reshape(-1, 2)


def roll(snapshots, time_s: float, people_W, window_s: float) -> np.ndarray:
    """The snapshots after a scan at ``time_s``: unchanged until the newer one is a window old,
    then (newer, this scan)."""
    pair = np.asarray(snapshots, dtype=float).reshape(2, SNAPSHOT_SIZE)
    if time_s - pair[1, 0] < window_s - 1e-9:
        return pair.ravel().copy()
    return np.r_[pair[1], snapshot(time_s, people_W)]


def velocities(now_W, earlier_W, dt_s: float,
               max_speed_mps: float = MAX_PERSON_SPEED_MPS) -> np.ndarray:
    """(N, 2) velocities [m/s] in W of the candidates ``now_W``, each from the nearest of
    ``earlier_W`` (``dt_s`` before) if one is within ``max_speed_mps * dt_s``; NaN (unknown)
    otherwise."""
    now_W = np.asarray(now_W, dtype=float).reshape(-1, 2)
    earlier_W = np.asarray(earlier_W, dtype=float).reshape(-1, 2)
    out = np.full_like(now_W, np.nan)
    if len(now_W) == 0 or len(earlier_W) == 0 or not dt_s > 0.0:
        return out
    gaps = np.linalg.norm(now_W[:, None, :] - earlier_W[None, :, :], axis=2)
    nearest = np.argmin(gaps, axis=1)
    found = gaps[np.arange(len(now_W)), nearest] <= max_speed_mps * dt_s
    out[found] = (now_W[found] - earlier_W[nearest[found]]) / dt_s
    return out


def motion(snapshots, time_s: float, people_W, window_s: float) -> np.ndarray:
    """(N, 4) ``[x, y, vx, vy]`` in W of the candidates ``people_W`` seen at ``time_s``,
    velocities against the older snapshot if it is one to two windows (and a scan) old."""
    people_W = np.asarray(people_W, dtype=float).reshape(-1, 2)
    older = np.asarray(snapshots, dtype=float).reshape(2, SNAPSHOT_SIZE)[0]
    # Before the first scan its time is -inf (the lidar's stamp), as is the older snapshot's.
    dt = time_s - older[0] if math.isfinite(time_s) else math.nan
    v = np.full_like(people_W, np.nan)
    if math.isfinite(dt) and window_s - 1e-9 <= dt <= 2.0 * window_s + 1e-6:
        v = velocities(people_W, snapshot_points(older), dt)
    return np.c_[people_W, v]


def pack(motion_W) -> np.ndarray:
    """The port vector (:data:`PEOPLE_MOTION_SIZE`) of (N, 4) ``[x, y, vx, vy]``."""
    return pack_rows(motion_W, MOTION_FIELDS)


def unpack(vector) -> np.ndarray:
    """(count, 4) ``[x, y, vx, vy]`` in W from a port vector (NaN velocities: unknown)."""
    return unpack_rows(vector, MOTION_FIELDS)
