"""How the lidar's person candidates move (pure maths): positions in W and velocities over
the ground, from one scan to a scan a while before.

The lidar person detector (:mod:`follower.perception.lidar_people`) sees each scan on its
own. To tell a walker from a pillar, someone crossing from someone standing, and the target
from a passer-by walking another way, the candidates are placed in W with the robot's pose
(odometry) and paired with a candidate of an earlier scan:

* Two *snapshots* of the candidates in W are kept, taken ``window_s`` apart (the newer is
  replaced once it is a window old, so the older one is one to two windows old). A snapshot
  is ``[time_s, count, x_0, y_0, vx_0, vy_0, ...]`` (:data:`SNAPSHOT_SIZE`): each candidate
  with its velocity at the time (NaN: unknown), measured against the snapshot before it.
* A candidate's velocity is ``(p_now - p_then) / (t_now - t_then)`` against the candidate of
  the older snapshot it is paired with; otherwise it is unknown (NaN: it has just appeared,
  or jumped). The pairing is one to one and by the earlier candidates *predicted* to now
  along their velocities (unknown: where they were), nearest pairs first
  (:func:`pairs`): two walkers who cross each other within the window are each still
  paired with themselves, not with where the other one was (crowd variant 15: erin,
  crossing dan 1.5 m ahead of the robot, read dan's way at 2 m/s for half a second, and
  walked into the robot's side). A pair must be within ``max_speed_mps * dt`` (no one walks
  faster) and, for an earlier candidate of known velocity, within
  :func:`deviation_gate_m` of its prediction (no one turns or stops harder).
* With ``carry`` (:func:`motion`'s argument, off unless given; the stack's
  ``LidarPeopleParams.motion_carry`` is on), a candidate the older snapshot does not pair
  keeps the velocity it had in the scan before, if it pairs with itself there (its
  prediction, one scan on). Someone hidden behind another walker when the older snapshot
  was taken is otherwise of unknown velocity for a window or two after being seen again,
  and the safety layer takes them for standing
  (crowd variant 15: erin, measured walking at the robot's path 1.6 m ahead, then unknown
  for 0.3 s while the robot sped up from 0.7 to 1.1 m/s).
* The state is four snapshots (:func:`empty_snapshots`): the older and the newer, and the
  last two scans' candidates with the velocities given out for them (the carry's source).

Port layout :data:`PEOPLE_MOTION_SIZE`: ``[count, x_0_m, y_0_m, vx_0_mps, vy_0_mps, ...]``,
the candidates in the order of the detector's ``people`` vector, in W.
"""

import math

import numpy as np

from follower.perception.lidar_people import MAX_CANDIDATES, PAIRINGS, pack_rows, unpack_rows

MOTION_FIELDS = 4  # x_m, y_m, vx_mps, vy_mps (in W)
PEOPLE_MOTION_SIZE = 1 + MAX_CANDIDATES * MOTION_FIELDS
SNAPSHOT_SIZE = 2 + MOTION_FIELDS * MAX_CANDIDATES
MAX_PERSON_SPEED_MPS = 2.5
"""No one walks faster: an earlier candidate farther than this allows is someone else."""
MAX_PERSON_ACCEL_MPS2 = 3.0
"""No one changes velocity harder (the hardest stop people make, as the safety layer's
``person_decel_mps2``)."""
PAIRING_SLACK_M = 0.15
"""The deviation gate's allowance for the lidar's noise and a velocity that is a window's
average [m]."""


SNAPSHOTS = 4
"""The state's snapshots: older, newer (a window apart), the scan before last, the last."""


def empty_snapshots() -> np.ndarray:
    """:data:`SNAPSHOTS` empty snapshots (taken at -inf), the initial state."""
    one = np.zeros(SNAPSHOT_SIZE)
    one[0] = -math.inf
    return np.tile(one, SNAPSHOTS)


def snapshot(time_s: float, people_W) -> np.ndarray:
    """One snapshot of the candidates with finite positions, at most :data:`MAX_CANDIDATES`:
    rows ``[x, y]`` (velocity unknown) or ``[x, y, vx, vy]``."""
    rows = _rows(people_W)
    kept = rows[np.all(np.isfinite(rows[:, :2]), axis=1)][:MAX_CANDIDATES]
    out = np.zeros(SNAPSHOT_SIZE)
    out[:2] = time_s, len(kept)
    out[2:2 + MOTION_FIELDS * len(kept)] = kept.ravel()
    return out


def snapshot_rows(one: np.ndarray) -> np.ndarray:
    """The (count, 4) ``[x, y, vx, vy]`` of one snapshot (NaN velocity: unknown)."""
    count = int(min(max(one[1], 0), MAX_CANDIDATES)) if math.isfinite(one[1]) else 0
    return np.asarray(one[2:2 + MOTION_FIELDS * count], dtype=float).reshape(-1, MOTION_FIELDS)


def snapshot_points(one: np.ndarray) -> np.ndarray:
    """The (count, 2) candidates of one snapshot."""
    return snapshot_rows(one)[:, :2]


def roll(snapshots, time_s: float, people_W, window_s: float, carry: bool = False,
         pairing: str = "predicted") -> np.ndarray:
    """The snapshots after a scan at ``time_s``: the older and the newer unchanged until the
    newer one is a window old, then (newer, this scan), this scan's candidates with their
    velocities against the newer (a window before); and, with ``carry``, the last two
    scans, this one with the velocities :func:`motion` gives it."""
    snaps = np.asarray(snapshots, dtype=float).reshape(SNAPSHOTS, SNAPSHOT_SIZE)
    people_W = np.asarray(people_W, dtype=float).reshape(-1, 2)
    out = snaps.copy()
    if carry:  # only the carry reads the last two scans: no second motion() per scan else
        out[2:] = snaps[3], snapshot(time_s, motion(snaps, time_s, people_W, window_s,
                                                    carry, pairing))
    dt = time_s - snaps[1, 0]
    if dt >= window_s - 1e-9:
        v = velocities(people_W, snapshot_rows(snaps[1]), dt, pairing=pairing) \
            if math.isfinite(dt) \
            else np.full_like(people_W, np.nan)
        out[:2] = snaps[1], snapshot(time_s, np.c_[people_W, v])
    return out.ravel()


def deviation_gate_m(dt_s: float) -> float:
    """How far [m] from its prediction along its velocity someone known to walk may be
    ``dt_s`` later: :data:`PAIRING_SLACK_M` plus ``a dt^2 / 2`` at
    :data:`MAX_PERSON_ACCEL_MPS2` (0.45 m over 0.45 s)."""
    return PAIRING_SLACK_M + 0.5 * MAX_PERSON_ACCEL_MPS2 * dt_s * dt_s


def pairs(now_W, earlier_W, dt_s: float, max_speed_mps: float = MAX_PERSON_SPEED_MPS,
          pairing: str = "predicted") -> np.ndarray:
    """(N,) index into ``earlier_W`` (rows ``[x, y]`` or ``[x, y, vx, vy]``, NaN velocity
    unknown; ``dt_s`` before) of each candidate of ``now_W``'s pair, -1 if none.

    "predicted": the earlier candidates are predicted to now along their velocities
    (unknown: they stay), and the pairs are taken nearest first between the candidates and
    the predictions, each candidate and each earlier one at most once. A pair must be within
    ``max_speed_mps * dt_s`` of where the earlier one was and, if its velocity is known,
    within :func:`deviation_gate_m` of its prediction. "nearest" (sessions 5-11): each
    candidate pairs with the nearest earlier one within ``max_speed_mps * dt_s``, two
    candidates with the same one if it is the nearest to both."""
    if pairing not in PAIRINGS:
        raise ValueError(f"people motion: pairing must be one of {PAIRINGS}, got {pairing!r}")
    now_W = np.asarray(now_W, dtype=float).reshape(-1, 2)
    earlier = _rows(earlier_W)
    out = np.full(len(now_W), -1, dtype=int)
    if len(now_W) == 0 or len(earlier) == 0 or not dt_s > 0.0:
        return out
    then = earlier[:, :2]
    if pairing == "nearest":
        gaps = np.linalg.norm(now_W[:, None, :] - then[None, :, :], axis=2)
        nearest = np.argmin(gaps, axis=1)
        found = gaps[np.arange(len(now_W)), nearest] <= max_speed_mps * dt_s
        out[found] = nearest[found]
        return out
    known = np.all(np.isfinite(earlier[:, 2:4]), axis=1)
    predicted = then + np.where(known[:, None], np.nan_to_num(earlier[:, 2:4]) * dt_s, 0.0)
    moved = np.linalg.norm(now_W[:, None, :] - then[None, :, :], axis=2)
    off = np.linalg.norm(now_W[:, None, :] - predicted[None, :, :], axis=2)
    allowed = (moved <= max_speed_mps * dt_s) \
        & ~(known[None, :] & (off > deviation_gate_m(dt_s)))
    cost = np.where(allowed, off, np.inf)
    paired_then = np.zeros(len(earlier), dtype=bool)
    for flat in np.argsort(cost, axis=None, kind="stable"):
        i, j = divmod(int(flat), len(earlier))
        if not np.isfinite(cost[i, j]):
            break
        if out[i] >= 0 or paired_then[j]:
            continue
        out[i] = j
        paired_then[j] = True
    return out


def velocities(now_W, earlier_W, dt_s: float,
               max_speed_mps: float = MAX_PERSON_SPEED_MPS, pairing: str = "predicted"
               ) -> np.ndarray:
    """(N, 2) velocities [m/s] in W of the candidates ``now_W``, each paired one to one with
    a candidate of ``earlier_W`` (:func:`pairs`), NaN (unknown) for those left unpaired. The
    velocity is the displacement from where the earlier one was over ``dt_s``: the average
    over the window, not the prediction."""
    now_W = np.asarray(now_W, dtype=float).reshape(-1, 2)
    then = _rows(earlier_W)[:, :2]
    j = pairs(now_W, earlier_W, dt_s, max_speed_mps, pairing)
    out = np.full_like(now_W, np.nan)
    out[j >= 0] = (now_W[j >= 0] - then[j[j >= 0]]) / dt_s
    return out


def carried(now_W, last_W, dt_s: float, pairing: str = "predicted") -> np.ndarray:
    """(N, 2): the velocity of each candidate's pair among ``last_W`` (the scan before,
    ``dt_s`` earlier; :func:`pairs`) if that one's velocity is known, NaN otherwise."""
    now_W = np.asarray(now_W, dtype=float).reshape(-1, 2)
    last = _rows(last_W)
    j = pairs(now_W, last, dt_s, pairing=pairing)
    out = np.full_like(now_W, np.nan)
    out[j >= 0] = last[j[j >= 0], 2:4]
    return out


def _rows(rows) -> np.ndarray:
    """(M, 4) ``[x, y, vx, vy]`` of rows ``[x, y]`` (velocity unknown) or ``[x, y, vx, vy]``."""
    rows = np.asarray(rows, dtype=float)
    rows = rows.reshape(-1, rows.shape[-1] if rows.ndim == 2 and rows.size else 2)
    if rows.shape[1] == 2:
        rows = np.c_[rows, np.full((len(rows), 2), np.nan)]
    return rows[:, :MOTION_FIELDS]


def motion(snapshots, time_s: float, people_W, window_s: float, carry: bool = False,
           pairing: str = "predicted") -> np.ndarray:
    """(N, 4) ``[x, y, vx, vy]`` in W of the candidates ``people_W`` seen at ``time_s``,
    velocities against the older snapshot if it is one to two windows (and a scan) old;
    with ``carry``, those left unknown keep their velocity of the last scan before
    ``time_s`` (:func:`carried`)."""
    people_W = np.asarray(people_W, dtype=float).reshape(-1, 2)
    snaps = np.asarray(snapshots, dtype=float).reshape(SNAPSHOTS, SNAPSHOT_SIZE)
    older = snaps[0]
    # Before the first scan its time is -inf (the lidar's stamp), as is the older snapshot's.
    dt = time_s - older[0] if math.isfinite(time_s) else math.nan
    v = np.full_like(people_W, np.nan)
    if math.isfinite(dt) and window_s - 1e-9 <= dt <= 2.0 * window_s + 1e-6:
        v = velocities(people_W, snapshot_rows(older), dt, pairing=pairing)
    unknown = np.isnan(v[:, 0])
    if carry and np.any(unknown) and math.isfinite(time_s):
        # The last scan before this one: after this scan's roll, the one before it.
        last = snaps[3] if snaps[3, 0] < time_s - 1e-9 else snaps[2]
        dt_last = time_s - last[0]
        if math.isfinite(dt_last) and 0.0 < dt_last <= window_s + 1e-6:
            v[unknown] = carried(people_W, snapshot_rows(last), dt_last, pairing)[unknown]
    return np.c_[people_W, v]


def pack(motion_W) -> np.ndarray:
    """The port vector (:data:`PEOPLE_MOTION_SIZE`) of (N, 4) ``[x, y, vx, vy]``."""
    return pack_rows(motion_W, MOTION_FIELDS)


def unpack(vector) -> np.ndarray:
    """(count, 4) ``[x, y, vx, vy]`` in W from a port vector (NaN velocities: unknown)."""
    return unpack_rows(vector, MOTION_FIELDS)
