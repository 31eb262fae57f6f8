"""The best a follower on her line could do (pure numpy): a hindsight bound on the distance
RMSE of a scene with passers-by.

Passers-by who cross between the robot and the target make it give way (the safety layer's
rule 3), and how far behind that leaves it decides the distance RMSE. How much of a scene's
RMSE is the scene's, and how much the follower's? For a follower that keeps to her path
this module answers with a bound. The robot moves along her path (the straight line from
its start to her first waypoint, then her waypoints), at ``|a| <= max_accel_mps2`` and a
speed in ``[-max_reverse_mps, max_speed_mps]``. It never comes nearer her marker than
``min_target_distance_m`` (or than it starts, if nearer), can always stop short of that
should she stop hard (``target_stop_decel_mps2``, seen ``target_reaction_s`` late), and
never comes within ``clearance_m`` of anyone else's centre from its footprint (the
benchmark's intrusion, 0.45 m, plus a margin). Knowing every walker's future, dynamic
programming over (arc position, speed) on a grid (``dt_s``, ``dv_mps``; arc cells of
``dv_mps dt_s / 2``, so that every step moves a whole number of them) finds the motion of
least ``sum (d - d_ref)^2``, with ``d`` the distance from the base to her marker, sampled
every ``dt_s`` over the scene's duration.

No follower on her line, with that margin and those limits, has a smaller RMSE (up to the
grid's speeds and accelerations, and the limits checked every ``dt_s``). It sees no noise
and no latency (but, with ``target_reaction_s``, its own late view of her stop). A
follower that leaves her line, steering round the crossers, may do better.
"""

import math
from dataclasses import dataclass

import numpy as np

from follower.world.walk_path import path_knots, position_at

MARKER_STANDOFF_M = 0.005
"""The marker's standoff from the torso (as :mod:`follower.world.world` places it) [m]."""


@dataclass(kw_only=True)
class LineBoundParams:
    """Limits and grid of :func:`line_bound`.

    Attributes:
        reference_distance_m: d_ref [m].
        min_target_distance_m: the robot base never nearer her marker than this [m].
        clearance_m: the footprint never within this of another person's centre [m]
            (0.45: the benchmark's ``other_person_intrusion_s`` threshold).
        max_accel_mps2: the drive's acceleration and braking limit [m/s^2].
        max_speed_mps, max_reverse_mps: the speed range [m/s].
        target_stop_decel_mps2: the robot can always stop (at ``max_accel_mps2``) short of
            ``min_target_distance_m`` from her should she stop this hard now, taking
            ``u^2 / (2 b)`` at her speed ``u`` (the follow law's braking cap in company,
            without its reaction time: no follower that keeps person_stops' distance goes
            faster) [m/s^2]; 0: no such limit.
        target_reaction_s: with ``target_stop_decel_mps2``, the robot sees her stop this
            late and only then brakes, needing ``u t_r + u^2 / (2 a)`` to stop (the follow
            law's ``reaction_time_s``, 0.24 s: a follower that knows every passer-by's
            future but sees her stop as late as ours does) [s]; 0: at once.
        dt_s, dv_mps: the grid's time step and speed cell.
        accel_steps: accelerations tried each step, evenly from -max to +max (odd, so 0 is
            one); neighbours must be a whole number of speed cells apart after ``dt_s``.
    """

    reference_distance_m: float = 1.0
    min_target_distance_m: float = 0.85
    clearance_m: float = 0.45
    max_accel_mps2: float = 1.5
    max_speed_mps: float = 2.5
    max_reverse_mps: float = 0.4
    target_stop_decel_mps2: float = 3.0
    target_reaction_s: float = 0.0
    dt_s: float = 0.1
    dv_mps: float = 0.05
    accel_steps: int = 7


@dataclass
class LineBound:
    """The result of :func:`line_bound`: ``rmse_m`` (inf if no motion keeps the limits)
    and the optimal motion, sampled at ``t_s``: arc position ``s_m`` along her path,
    speed ``v_mps``, position ``xy_m`` and distance to her marker ``distance_m``."""

    rmse_m: float
    t_s: np.ndarray
    s_m: np.ndarray
    v_mps: np.ndarray
    xy_m: np.ndarray
    distance_m: np.ndarray


def _positions(path, t: np.ndarray) -> np.ndarray:
    """(T, 3) ``[x, y, yaw]`` of a scene path at times ``t``."""
    knots_t, q = path_knots(path)
    return position_at(knots_t, q, t).T


def _polyline(points: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points at arc lengths ``s`` along a polyline (extended straight beyond both ends)."""
    seg = np.diff(points, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    cum = np.r_[0.0, np.cumsum(lengths)]
    k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    frac = (s - cum[k]) / lengths[k]
    return points[k] + frac[:, None] * seg[k]


def line_bound(scene, footprint_radius_m: float,
               params: LineBoundParams | None = None) -> LineBound:
    """The hindsight bound of a scene (a :class:`~follower.scene_spec.Scene` with a
    walking target; its passers-by are the others). See the module docstring."""
    p = params if params is not None else LineBoundParams()
    if scene.target is None:
        raise ValueError("line_bound: the scene has no walking target")
    accels = np.linspace(-p.max_accel_mps2, p.max_accel_mps2, p.accel_steps)
    cells = accels * p.dt_s / p.dv_mps
    if p.accel_steps % 2 != 1 or np.any(np.abs(cells - np.rint(cells)) > 1e-9):
        raise ValueError("LineBoundParams: accel_steps must be odd, and each acceleration "
                         "times dt_s a whole number of dv_mps")
    ds = p.dv_mps * p.dt_s / 2.0
    t = np.arange(0.0, scene.duration_s + 1e-9, p.dt_s)
    her = _positions(scene.target.path, t)
    offset = scene.target.radius_m + MARKER_STANDOFF_M
    marker = her[:, :2] - offset * np.column_stack([np.cos(her[:, 2]), np.sin(her[:, 2])])
    path = np.asarray(scene.target.path.samples_txy, dtype=float)[:, 1:] \
        if scene.target.path.samples_txy else np.asarray(scene.target.path.waypoints_m, float)
    line = np.vstack([scene.robot.start_xy_m, path])
    line = line[np.r_[True, np.hypot(*np.diff(line, axis=0).T) > 1e-9]]
    length = float(np.sum(np.hypot(*np.diff(line, axis=0).T)))
    back = p.max_reverse_mps * scene.duration_s
    S = np.arange(-min(back, 1.0), length + ds, ds)
    P = _polyline(line, S)
    V = np.arange(-p.max_reverse_mps, p.max_speed_mps + 1e-9, p.dv_mps)
    # Stage cost per (time, arc cell): (d - d_ref)^2, inf where a limit is broken.
    d = np.hypot(P[None, :, 0] - marker[:, None, 0], P[None, :, 1] - marker[:, None, 1])
    stage = (d - p.reference_distance_m) ** 2
    start = int(np.argmin(np.abs(S)))
    nearest = min(p.min_target_distance_m, d[0, start] - 1e-9)
    stage[d < nearest] = np.inf
    for person in scene.passers_by:
        q = _positions(person.path, t)
        gap = np.hypot(P[None, :, 0] - q[:, None, 0], P[None, :, 1] - q[:, None, 1]) \
            - footprint_radius_m
        stage[gap < p.clearance_m] = np.inf
    ns, nv = len(S), len(V)
    moves = []  # per acceleration: the next (arc, speed) cell of every cell, and if legal
    for a in accels:
        v2 = V + a * p.dt_s
        legal = (v2 >= V[0] - 1e-9) & (v2 <= V[-1] + 1e-9)
        j2 = np.clip(np.rint((v2 - V[0]) / p.dv_mps).astype(int), 0, nv - 1)
        i2 = np.arange(ns)[:, None] + np.rint((V + v2) / 2.0 * p.dt_s / ds).astype(int)
        legal = legal[None, :] & (i2 >= 0) & (i2 < ns)
        moves.append((np.clip(i2, 0, ns - 1), np.broadcast_to(j2, (ns, nv)), legal))
    her_speed = np.r_[0.0, np.hypot(*np.diff(her[:, :2], axis=0).T) / p.dt_s]
    stopping = np.maximum(V, 0.0) ** 2 / (2.0 * p.max_accel_mps2) \
        + np.maximum(V, 0.0) * p.target_reaction_s

    def unstoppable(k: int) -> np.ndarray:
        """(ns, nv): the cells from which the robot cannot stop short of her."""
        if p.target_stop_decel_mps2 <= 0.0:
            return np.zeros((ns, nv), dtype=bool)
        room = d[k] - nearest + her_speed[k] ** 2 / (2.0 * p.target_stop_decel_mps2)
        return (V[None, :] > 0.0) & (stopping[None, :] > room[:, None])

    cost = np.repeat(stage[-1][:, None], nv, axis=1)
    cost[unstoppable(len(t) - 1)] = np.inf
    choice = np.zeros((len(t) - 1, ns, nv), dtype=np.int8)
    for k in range(len(t) - 2, -1, -1):
        best = np.full((ns, nv), np.inf)
        for m, (i2, j2, legal) in enumerate(moves):
            c = np.where(legal, cost[i2, j2], np.inf)
            better = c < best
            best[better] = c[better]
            choice[k][better] = m
        cost = stage[k][:, None] + best
        cost[unstoppable(k)] = np.inf
    i, j = start, int(np.argmin(np.abs(V)))
    total = float(cost[i, j])
    path_cells = [(i, j)]
    for k in range(len(t) - 1):
        i2, j2, _ = moves[choice[k][i, j]]
        i, j = int(i2[i, j]), int(j2[i, j])
        path_cells.append((i, j))
    si, vj = np.array(path_cells).T
    rmse = math.sqrt(total / len(t)) if math.isfinite(total) else math.inf
    return LineBound(rmse_m=rmse, t_s=t, s_m=S[si], v_mps=V[vj], xy_m=P[si],
                     distance_m=d[np.arange(len(t)), si])
