"""The speed choices of the safety layer's rules 1, 3 and 5 (pure maths; what each rule
does, and why, is in :mod:`follower.control.safety`, which applies them in order)."""

import dataclasses
import math

import numpy as np

from follower.control.safety_geometry import (
    arc_contact_m,
    closest_approach,
    closest_gap,
    shortfall_s,
)
from follower.control.safety_params import SafetyParams
from follower.conventions import rotation_2d


def yield_speed(v_mps: float, people_B, velocities_B, footprint_radius_m: float,
                params: SafetyParams, current_speed_mps: float | None = None,
                max_speed_mps: float = math.inf, min_speed_mps: float = 0.0) -> float:
    """The speed of :func:`yield_clear` (whether it avoids everyone or not)."""
    return yield_clear(v_mps, people_B, velocities_B, footprint_radius_m, params,
                       current_speed_mps, max_speed_mps, min_speed_mps)[0]


def yield_clear(v_mps: float, people_B, velocities_B, footprint_radius_m: float,
                params: SafetyParams, current_speed_mps: float | None = None,
                max_speed_mps: float = math.inf, min_speed_mps: float = 0.0
                ) -> tuple[float, bool]:
    """``(speed, clear)``, clear if the speed meets nobody. Rule 3: the fastest speed in
    [0, v_mps] that meets nobody who walks (v_mps itself if nobody walks near or the
    command is not forward), reached from ``current_speed_mps`` (default: ``v_mps``) at
    ``brake_decel_mps2``; if there is none, the slowest speed up to ``yield_boost_mps``
    faster (at most ``max_speed_mps``) that does; if none, the fastest backing speed down
    to ``min_speed_mps`` (< 0 only when the rear is free) that does; and if nothing avoids
    a meeting, the one of all these speeds that keeps the largest closest gap (standing
    still waits for whoever walks into the robot's side). Passing in front of a walker
    (they pass behind the base,
    :func:`~follower.control.safety_geometry.closest_approach`) must clear by
    ``yield_front_margin_m`` more, and its gap counts that much less in the last choice,
    but never less than a touch (the footprint radius): of two contacts the lighter; of
    speeds equal by that count, the one with the largest gap without the margin; of speeds
    equal by both (the gap now is every speed's closest), the one with the least
    :func:`~follower.control.safety_geometry.shortfall_s` summed over the walkers."""
    if current_speed_mps is None or not math.isfinite(current_speed_mps):
        current_speed_mps = v_mps
    if v_mps <= 0.0 or params.yield_horizon_s <= 0.0:
        return v_mps, True
    people_B = np.asarray(people_B, dtype=float).reshape(-1, 2)
    velocities_B = np.asarray(velocities_B, dtype=float).reshape(-1, 2)
    speed = np.hypot(velocities_B[:, 0], velocities_B[:, 1])
    gap = np.hypot(people_B[:, 0], people_B[:, 1])
    walking = (speed >= params.yield_min_speed_mps) & (gap <= params.yield_range_m)
    if not np.any(walking):
        return v_mps, True
    clearance = footprint_radius_m + params.yield_clearance_m

    def worst_gap(u: float) -> tuple[float, float]:
        """(the worst gap with the front margin, the worst gap without it)."""
        worst, worst_raw = math.inf, math.inf
        for p, w in zip(people_B[walking], velocities_B[walking], strict=True):
            g, along = closest_approach(p, w, u, params.yield_horizon_s,
                                        from_speed_mps=current_speed_mps,
                                        decel_mps2=params.brake_decel_mps2)
            worst_raw = min(worst_raw, g)
            if along < 0.0:  # passing in front: the margin, down to a touch at worst
                g -= min(params.yield_front_margin_m, max(g - footprint_radius_m, 0.0))
            worst = min(worst, g)
        return worst, worst_raw

    steps = params.yield_speed_steps
    candidates = list(np.linspace(v_mps, 0.0, steps))
    # Nothing slower avoids them (someone walking into the robot from the side or from
    # behind): speed up, if that lets them pass behind, up to max_speed_mps (rule 1's cap);
    # then back off, if that lets them pass in front.
    top = min(v_mps + params.yield_boost_mps, max_speed_mps)
    if top > v_mps:
        candidates += list(np.linspace(v_mps, top, steps)[1:])
    if min_speed_mps < 0.0:
        candidates += list(np.linspace(0.0, min_speed_mps, steps)[1:])
    gaps = []
    for u in candidates:
        gaps.append(worst_gap(float(u)))
        if gaps[-1][0] >= clearance:
            return float(u), True
    # The largest gap with the margin; of equal ones (the margin takes passes in front down
    # to a touch alike), the largest without it; of those (someone already inside the
    # clearance whom no speed takes nearer: every speed's closest gap is the gap now), the
    # least time-and-depth inside it (crowd variant 41: fay crossing the robot's back).
    best = max(gaps)
    tied = [k for k, g in enumerate(gaps) if g == best]
    if len(tied) == 1:
        return float(candidates[tied[0]]), False

    def inside(u: float) -> float:
        return sum(shortfall_s(p, w, u, params.yield_horizon_s, clearance,
                               from_speed_mps=current_speed_mps,
                               decel_mps2=params.brake_decel_mps2)
                   for p, w in zip(people_B[walking], velocities_B[walking], strict=True))

    return float(candidates[min(tied, key=lambda k: inside(float(candidates[k])))]), False


def yield_veer(v_mps: float, yielded_mps: float, people_B, velocities_B,
               footprint_radius_m: float, params: SafetyParams,
               current_speed_mps: float | None = None) -> tuple[float, float] | None:
    """Rule 3's veer: ``(speed, heading offset [rad])`` of the heading ``yield_veer_rad``
    (or half of it) off the current one along which the fastest speed in [0, v_mps] that
    meets nobody by ``yield_veer_margin_m`` more (:func:`yield_clear`, the robot heading
    that way from now) makes more headway along the current heading, ``u cos(offset)``,
    than ``yielded_mps`` straight on by ``yield_veer_gain_mps``; None if no veer does. The
    veer is towards the side the walkers met at ``v_mps`` come from (their velocity across
    the heading; none if they come from both sides): a crosser is passed behind by turning
    towards where they come from, as people do, rather than by stopping. (Turning their
    way would only put off the meeting beyond the horizon.)"""
    if params.yield_veer_rad <= 0.0 or v_mps <= 0.0:
        return None
    people_B = np.asarray(people_B, dtype=float).reshape(-1, 2)
    velocities_B = np.asarray(velocities_B, dtype=float).reshape(-1, 2)
    # Who makes the robot yield (met at the command's speed), and from which side they come:
    # the veer goes behind them, towards the side they come from, for all of them alike.
    clearance = footprint_radius_m + params.yield_clearance_m
    speed = np.hypot(velocities_B[:, 0], velocities_B[:, 1])
    sides = {int(np.sign(-w[1])) for p, w, walks in zip(
        people_B, velocities_B, speed >= params.yield_min_speed_mps, strict=True)
        if walks and np.hypot(*p) <= params.yield_range_m
        and closest_gap(p, w, v_mps, params.yield_horizon_s, current_speed_mps,
                        params.brake_decel_mps2) < clearance}
    if len(sides) != 1 or 0 in sides:
        return None
    side = sides.pop()
    best, best_headway = None, yielded_mps + params.yield_veer_gain_mps
    veer_params = dataclasses.replace(
        params, yield_clearance_m=params.yield_clearance_m + params.yield_veer_margin_m)
    for offset in (0.5, 1.0):
        delta = side * offset * params.yield_veer_rad
        turned = rotation_2d(delta)  # row vectors @ R = R^T v: into the frame turned by delta
        u, clear = yield_clear(v_mps, people_B @ turned, velocities_B @ turned,
                               footprint_radius_m, veer_params, current_speed_mps,
                               max_speed_mps=v_mps)
        headway = u * math.cos(delta)
        if clear and headway > best_headway:
            best, best_headway = (u, delta), headway
    return best


def obstacle_speed(v_mps: float, omega_radps: float, returns_B, footprint_radius_m: float,
                   params: SafetyParams, credit_m=None) -> float:
    """Rule 5: the fastest of ``yield_speed_steps`` speeds in [0, v_mps] whose own arc
    (at ``omega_radps``) leaves braking room to the first return it would touch (a return
    ``credit_m`` farther along than it is: a walker's, who walks on)."""
    if v_mps <= 0.0 or params.obstacle_horizon_m <= 0.0:
        return v_mps
    a, t_r = params.brake_decel_mps2, params.reaction_time_s
    band = footprint_radius_m + params.obstacle_margin_m
    for u in np.linspace(v_mps, 0.0, params.yield_speed_steps):
        if u <= 0.0:
            return 0.0
        s = arc_contact_m(returns_B, float(u), omega_radps, band, params.obstacle_horizon_m,
                          credit_m)
        room = s - params.obstacle_stop_m
        if s == math.inf or (room > 0.0 and u <= math.sqrt(2.0 * a * room) - a * t_r):
            return float(u)
    return 0.0


def speed_cap(distance_m: float, params: SafetyParams, away_mps: float = 0.0) -> float:
    """The braking cap of rule 1 for a person ``distance_m`` ahead [m/s] (>= 0), walking
    away from the robot at ``away_mps`` (their stop takes ``away^2 / (2 b_p)``)."""
    room = distance_m - params.min_person_distance_m
    if room <= 0.0:
        return 0.0
    a = params.brake_decel_mps2
    their_stop = 0.0
    if params.person_decel_mps2 > 0.0 and math.isfinite(away_mps) and away_mps > 0.0:
        their_stop = away_mps**2 / (2.0 * params.person_decel_mps2)
    return max(0.0, math.sqrt(2.0 * a * (room + their_stop)) - a * params.reaction_time_s)


def walker_credit_m(walkers, velocities_B, params: SafetyParams) -> np.ndarray:
    """Rule 5's credit per return [m]: ``u^2 / (2 b_p)`` for a return on a walker's body
    (``walkers``: the returns'
    :func:`~follower.control.safety_geometry.walker_of_returns`) who walks away along the
    heading at ``u`` (``velocities_B`` in B's axes), as rule 1 gives them; 0 for
    everything else."""
    k = np.asarray(walkers, dtype=int).reshape(-1)
    credit = np.zeros(len(k))
    if params.person_decel_mps2 > 0.0 and np.any(k >= 0):
        away = np.maximum(np.asarray(velocities_B, dtype=float)[k[k >= 0], 0], 0.0)
        credit[k >= 0] = away**2 / (2.0 * params.person_decel_mps2)
    return credit
