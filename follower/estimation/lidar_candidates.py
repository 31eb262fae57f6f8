"""The lidar's person candidates as the tracker sees them (pure numpy): which are usable,
which stand, which move off the track's velocity, which hide the target, which pairs may
merge (:mod:`follower.estimation.target_tracker`, module docstring, for the rules)."""

import numpy as np

from follower.estimation import kalman

CONTINUITY_S = 0.5  #: [s] the latest a lidar update can be for a candidate to continue it

def standing_and_off(velocity_W: np.ndarray, track_velocity, params
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Masks of the candidates whose (known) velocity says they stand while the track walks,
    and of those off the track's velocity by more than the gate (module docstring)."""
    velocity_W = np.asarray(velocity_W, dtype=float).reshape(-1, 2)
    track = np.asarray(track_velocity, dtype=float)
    known = np.all(np.isfinite(velocity_W), axis=1)
    speed = np.hypot(velocity_W[:, 0], velocity_W[:, 1])
    walking = float(np.hypot(track[0], track[1])) >= params.lidar_static_min_speed_mps
    standing = known & walking & (speed < params.lidar_standing_speed_mps)
    off = known & (np.hypot(velocity_W[:, 0] - track[0], velocity_W[:, 1] - track[1])
                   > params.lidar_velocity_gate_mps)
    return standing, off


def finite_candidates(people_W: np.ndarray, people_velocity_W=None):
    """``(positions, velocities)``, (N, 2) each, of the candidates with finite positions;
    velocities NaN where unknown (all, when ``people_velocity_W`` is missing or of another
    shape)."""
    people_W = np.asarray(people_W, dtype=float).reshape(-1, 2)
    velocity = np.full_like(people_W, np.nan)
    if people_velocity_W is not None and np.shape(people_velocity_W) == people_W.shape:
        velocity = np.asarray(people_velocity_W, dtype=float)
    finite = np.all(np.isfinite(people_W), axis=1)
    return people_W[finite], velocity[finite]


def occluders(people_W: np.ndarray, target_xy: np.ndarray, robot_xy: np.ndarray,
              margin_m: float, half_width_m: float) -> np.ndarray:
    """Mask of the candidates that hide ``target_xy`` from ``robot_xy``: at least ``margin_m``
    nearer than it and within ``half_width_m`` of the line of sight to it."""
    people_W = np.asarray(people_W, dtype=float).reshape(-1, 2)
    sight = np.asarray(target_xy, dtype=float) - np.asarray(robot_xy, dtype=float)
    length = float(np.hypot(sight[0], sight[1]))
    if not length > 1e-9:
        return np.zeros(len(people_W), dtype=bool)
    unit = sight / length
    rel = people_W - np.asarray(robot_xy, dtype=float)
    along = rel @ unit
    across = np.abs(rel[:, 0] * unit[1] - rel[:, 1] * unit[0])
    return (along > 0.0) & (along <= length - margin_m) & (across <= half_width_m)


def close_pair(points_W: np.ndarray, gap_m: float) -> bool:
    """Whether two of ``points_W`` ((N, 2)) lie within ``gap_m`` of each other."""
    points_W = np.asarray(points_W, dtype=float).reshape(-1, 2)
    if len(points_W) < 2:
        return False
    gaps = np.linalg.norm(points_W[:, None, :] - points_W[None, :, :], axis=2)
    return bool(np.min(gaps[np.triu_indices(len(points_W), 1)]) <= gap_m)


def continues(people_W, velocity_W, dt_s: float, last_xy, radius_m: float) -> np.ndarray:
    """Mask of the candidates that, moved back along their velocity by ``dt_s`` (the time
    since the last lidar update, at most :data:`CONTINUITY_S`), land within ``radius_m`` of
    that update's candidate ``last_xy``: the same body (none if ``radius_m`` is 0)."""
    people_W = np.asarray(people_W, dtype=float).reshape(-1, 2)
    if not (radius_m > 0.0 and 0.0 < dt_s <= CONTINUITY_S):
        return np.zeros(len(people_W), dtype=bool)
    back = people_W - np.nan_to_num(np.asarray(velocity_W, dtype=float), nan=np.inf) * dt_s
    return np.linalg.norm(back - np.asarray(last_xy, dtype=float), axis=1) <= radius_m


def note_ambiguity(track, people_W: np.ndarray, time_s: float, params,
                   people_velocity_W=None) -> None:
    """Stamps ``track.last_close_pair_s`` when two or more candidates (standing ones left
    out while the track walks, as in the update) lie within ``lidar_ambiguity_radius_m`` of
    the prediction, two of them within ``lidar_merge_gap_m`` of each other: for
    ``lidar_merge_hold_s`` after, they may have merged into one cluster (whose centre may be
    either's) or into one too wide for a person, and one candidate there is no lidar update
    (park variant 3: a passer-by walking through her place).

    With ``lidar_pair_until_standing``, a pair with one or two members of unknown velocity
    (just seen: their velocity is a window away) is *pending* instead
    (``track.pending_pair_s``, ``pending_known``, ``pending_xy``): a member measured
    standing since (a candidate of known velocity slower than ``lidar_standing_speed_mps``
    within ``lidar_continuity_m`` of where it was) leaves it, and a pair left with fewer
    than two members was none (doorway variant 21: a jamb end, seen first as she walked
    past it, held the lidar off her for a second while she turned behind the wall)."""
    if params.lidar_merge_gap_m <= 0.0 or people_W.size == 0:
        return
    people_W, velocity = finite_candidates(people_W, people_velocity_W)
    standing, _ = standing_and_off(velocity, track.mean[2:], params)
    if params.lidar_pair_until_standing and np.isfinite(track.pending_pair_s):
        _drop_standing_members(track, people_W[standing], params.lidar_continuity_m)
    close = np.linalg.norm(people_W - track.mean[:2], axis=1) <= params.lidar_ambiguity_radius_m
    members = close & ~standing
    if not close_pair(people_W[members], params.lidar_merge_gap_m):
        return
    unknown = members & np.isnan(velocity[:, 0])
    if params.lidar_pair_until_standing and 1 <= np.count_nonzero(unknown) <= 2:
        track.pending_pair_s = time_s
        track.pending_known = int(np.count_nonzero(members & ~unknown))
        track.pending_xy = np.full(4, np.nan)
        track.pending_xy[:2 * np.count_nonzero(unknown)] = people_W[unknown].ravel()
    else:
        track.last_close_pair_s = time_s


def _drop_standing_members(track, standing_W: np.ndarray, radius_m: float) -> None:
    """Clears the pending pair's members of unknown velocity that a standing candidate
    (``standing_W``) now continues, and the pending pair if fewer than two members remain."""
    xy = np.asarray(track.pending_xy, dtype=float).reshape(2, 2)
    for k in range(2):
        if np.all(np.isfinite(xy[k])) and len(standing_W) and \
                np.min(np.linalg.norm(standing_W - xy[k], axis=1)) <= radius_m:
            xy[k] = np.nan
    track.pending_xy = xy.ravel()
    if track.pending_known + int(np.count_nonzero(np.isfinite(xy[:, 0]))) < 2:
        track.pending_pair_s = -np.inf


def merge_held(time_s: float, track, params, tolerance_s: float = 0.0) -> bool:
    """Whether two candidates came together near the prediction within the last
    ``lidar_merge_hold_s`` (one there now may be both, merged), the pending pair too."""
    last = max(track.last_close_pair_s, track.pending_pair_s)
    return time_s - last <= params.lidar_merge_hold_s + tolerance_s


def same_body(people_W, velocity_W, time_s: float, track, params) -> np.ndarray:
    """Mask of the candidates that are the body the track last followed (:func:`continues`):
    the last lidar update's (``track.last_lidar_s``, ``last_lidar_xy``); with
    ``lidar_continues_marker``, also the last accepted marker's, if it was the last accepted
    measurement (``last_seen_s == last_marker_s``: the estimate then, ``last_seen_state``,
    is at her back, as the candidate of a lidar behind her is). Doorway variant 19: she
    turns right beyond the door, the marker turns away, and the first lidar update after
    it meets a coasting track whose velocity has not turned with her."""
    same = continues(people_W, velocity_W, time_s - track.last_lidar_s, track.last_lidar_xy,
                     params.lidar_continuity_m)
    if params.lidar_continues_marker and track.last_seen_s == track.last_marker_s:
        same |= continues(people_W, velocity_W, time_s - track.last_marker_s,
                          np.asarray(track.last_seen_state, dtype=float)[:2],
                          params.lidar_continuity_m)
    return same


def velocity_fits(near, velocity, dt_s: float, last_xy, track_velocity, P_vv,
                  params) -> bool:
    """Whether a candidate's velocity is measured too: it must be known and believable. A
    velocity pairs the body with the nearest candidate of an earlier scan, and when the
    body was missed there it is paired with something else (park variant 7: a table
    corner 0.7 m away, 2.4 m/s). After a lidar update ``dt_s`` (at most
    :data:`CONTINUITY_S`) before, the candidate moved back along its velocity must land
    within ``lidar_velocity_check_m`` of that update's ``last_xy``; after none (the marker
    was seen till now), the velocity must pass the gate on the track's,
    ``dv^T (P_vv + sigma_v^2 I)^-1 dv <= gate_mahalanobis_sq``. Else the position alone is
    used."""
    if not np.all(np.isfinite(velocity)):
        return False
    if params.lidar_velocity_check_m > 0.0 and 0.0 < dt_s <= CONTINUITY_S:
        back = np.asarray(near) - np.asarray(velocity) * dt_s
        return bool(np.linalg.norm(back - np.asarray(last_xy)) <= params.lidar_velocity_check_m)
    S = np.asarray(P_vv, dtype=float) + np.eye(2) * params.lidar_velocity_sigma_mps**2
    return bool(kalman.mahalanobis_squared(np.asarray(velocity) - np.asarray(track_velocity), S)
                <= params.gate_mahalanobis_sq)
