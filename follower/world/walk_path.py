"""A walked path as joint knots: pure maths (no pydrake), the walker's trajectory source data.

A person walks straight segments between waypoints at constant speed, standing still until
``start_time_s``. The body yaw follows the walking direction; at each corner it turns over
``turn_time_s`` centred on the corner (linear in time), so the heading never jumps.

Knots are returned for ``PiecewisePolynomial.FirstOrderHold(t, q)``: the joint positions
``q = [x, y, yaw]`` (yaw unwrapped, so interpolation never spins the long way round).
"""

import numpy as np


def segment_headings(waypoints: np.ndarray) -> np.ndarray:
    """Heading [rad] of each straight segment, unwrapped so consecutive values differ < pi."""
    d = np.diff(waypoints, axis=0)
    return np.unwrap(np.arctan2(d[:, 1], d[:, 0]))

def walk_knots(
    waypoints_m, *, speed_mps: float, start_time_s: float = 0.0, turn_time_s: float = 0.6
) -> tuple[np.ndarray, np.ndarray]:
    """Times ``t`` (K,) and joint positions ``q`` (3, K) of the walk.

    Args:
        waypoints_m: (N, 2) waypoints, N >= 2 (repeated points are dropped).
        speed_mps: walking speed [m/s] (> 0).
        start_time_s: the person stands at the first waypoint until then [s].
        turn_time_s: duration of the yaw change at each corner [s]; limited to half of each
            adjacent segment's duration so turns never overlap.

    Returns:
        (t, q): strictly increasing knot times [s] and positions [m, m, rad].
    """
    w = np.asarray(waypoints_m, dtype=float).reshape(-1, 2)
    keep = np.r_[True, np.linalg.norm(np.diff(w, axis=0), axis=1) > 1e-9]
    w = w[keep]
    if len(w) < 2:
        raise ValueError("waypoints_m: a path needs at least 2 distinct points")
    if not speed_mps > 0:
        raise ValueError(f"speed_mps must be > 0, got {speed_mps}")
    lengths = np.linalg.norm(np.diff(w, axis=0), axis=1)  # [m]
    durations = lengths / speed_mps  # [s]
    t_way = start_time_s + np.r_[0.0, np.cumsum(durations)]
    headings = segment_headings(w)

    times = [0.0]
    qs = [(w[0, 0], w[0, 1], headings[0])]
    if start_time_s > 0:
        times.append(start_time_s)
        qs.append(qs[0])
    for i in range(1, len(w) - 1):  # corners
        tau = 0.5 * min(turn_time_s, durations[i - 1], durations[i])
        if tau > 1e-6:
            for t_k, heading in ((t_way[i] - tau, headings[i - 1]), (t_way[i] + tau, headings[i])):
                seg = i - 1 if t_k < t_way[i] else i
                s = (t_k - t_way[seg]) / durations[seg]
                p = w[seg] + s * (w[seg + 1] - w[seg])
                times.append(t_k)
                qs.append((p[0], p[1], heading))
        else:
            times.append(t_way[i])
            qs.append((w[i, 0], w[i, 1], headings[i]))
    times.append(t_way[-1])
    qs.append((w[-1, 0], w[-1, 1], headings[-1]))
    t = np.asarray(times)
    q = np.asarray(qs).T
    if t[-1] <= t[0] or np.any(np.diff(t) <= 0):
        # start_time_s == 0 gives strictly increasing times already; guard numerically.
        order = np.r_[True, np.diff(t) > 1e-9]
        t, q = t[order], q[:, order]
    return t, q

def position_at(t: np.ndarray, q: np.ndarray, time_s) -> np.ndarray:
    """Linear interpolation of the knots at ``time_s`` (held at the ends): (3,) or (3, M)."""
    time_s = np.asarray(time_s, dtype=float)
    out = np.stack([np.interp(time_s, t, q[k]) for k in range(q.shape[0])])
    return out

def path_duration(waypoints_m, speed_mps: float, start_time_s: float = 0.0) -> float:
    """Time [s] at which the walk ends."""
    w = np.asarray(waypoints_m, dtype=float).reshape(-1, 2)
    return start_time_s + float(np.sum(np.linalg.norm(np.diff(w, axis=0), axis=1))) / speed_mps

__all__ = ["walk_knots", "position_at", "path_duration", "segment_headings"]
