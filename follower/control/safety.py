"""The safety layer (pure maths): after the follow law, keep away from people on the lidar.

Whatever the tracker believes, the robot must not drive into anyone: the follow law's
(v, omega) passes through this layer, which looks at the lidar's person candidates
(:mod:`follower.perception.lidar_people`, surface points in the robot frame B), their
velocities over the ground (:mod:`follower.perception.people_motion`, turned into B's axes)
and the raw returns behind the robot:

1. **Braking cap.** For every person ahead of the robot in its swept corridor
   (``x > 0``, ``|y| < footprint_radius_m + corridor_margin_m``; in the margin outside the
   footprint's band only within 45 deg of the heading, ``x > |y|``: a tree trunk 0.45 m
   beside the base is passed, not driven into, and must not wedge the robot in a narrow
   gap), at distance ``d`` from the base to the body's surface::

       v <= sqrt(2 a (d - d_min + u^2 / (2 b_p))) - a t_r          (0 when d <= d_min)

   with ``a = brake_decel_mps2``, ``d_min = min_person_distance_m``, the reaction time
   ``t_r = reaction_time_s`` (the command reaches the wheels a control period late), ``u``
   the person's speed away from the robot (0 if unknown or coming nearer) and
   ``b_p = person_decel_mps2``, the hardest stop a walking person makes: the robot can
   always stop ``d_min`` short of a person who stands, or who walks away and stops that
   hard. (Without ``u``, a follower is held at ``d_min + v^2 / (2a)`` behind a walker: at
   1.2 m/s, 1.2 m to the body.) The target is a person like any other here. Who is in the
   corridor is judged where each would stand if they stopped now, ``p + w |w| / (2 b_p)``
   (``corridor_at_stop``; of those ahead of the base now): a crosser walking out of the
   way does not cap the robot, one walking into it caps it sooner.
2. **Giving way.** When someone closer than ``give_way_distance_m`` ahead walks *towards*
   the robot (the target turned round and walks back, a passer-by walks at the robot: the
   nearest person's velocity towards the base is at least ``give_way_approach_mps``), the
   robot backs off at ``v = -min(max_reverse_mps, give_way_gain * (give_way_distance_m -
   d))`` if the rear corridor is free of returns for ``rear_clearance_m`` beyond the body
   (the lidar sees all round); otherwise it stands. The turn rate is kept (it keeps facing
   the target). Someone who stands (or a pillar as thin as a person) is not given way to:
   rule 1 stops the robot and it may turn away.
3. **Yielding to people who cross.** Scripted passers-by, like many real ones, do not avoid
   the robot. For every candidate within ``yield_range_m`` walking at
   ``yield_min_speed_mps`` or more, the robot driving straight on at ``u`` and the person
   at their velocity ``w`` meet when the gap ``|p + (w - u e_x) tau|`` falls below
   ``footprint_radius_m + yield_clearance_m`` within ``yield_horizon_s``; the robot gets
   from its speed now (odometry) to ``u`` at ``brake_decel_mps2`` first. The forward speed is
   the fastest of ``yield_speed_steps`` speeds from the command down to 0 with no meeting:
   the robot slows and lets them pass in front. If none (someone walking into the robot's
   side or from behind, whom slowing cannot avoid), the slowest of the speeds up to
   ``yield_boost_mps`` faster (within rule 1's cap) with no meeting: it lets them pass
   behind; else, if the rear corridor is free (as for rule 2), the fastest backing speed
   down to ``-max_reverse_mps`` with no meeting: it lets them pass in front; else the one of
   all these speeds with the largest closest approach (standing still waits for someone
   walking into the robot's side: crowd variant 5, gus). A speed at which the robot passes
   in front of a walker (they pass behind the base) needs ``yield_front_margin_m`` more
   gap, and its gap counts that much less in the last choice (down to a touch; of speeds
   that this ties, the largest true gap: crowd variant 41, someone closing in on the
   robot's back, whom the command let in to 0.05 m while speeding up kept her off; of
   speeds still tied, someone already inside the clearance whom no speed takes nearer,
   the least time and depth inside it, :func:`~follower.control.safety_geometry.
   shortfall_s`: the one that opens the gap soonest). With
   ``yield_veer_rad`` (off by default: measured, it cost a contact in the crowd) the robot
   may instead veer behind walkers who all come from one side (:func:`yield_veer`).

4. **Nothing behind when backing.** A command to back up (the follow law backs off to the
   reference when it ended too close) is cut to 0 unless the rear corridor is free of
   returns for ``rear_clearance_m`` beyond the body, as for rule 2.

5. **Nothing in the way along the arc.** The planner steers round walls and furniture, but
   a robot turning hard at speed sweeps a band the straight corridors above do not see
   (doorway variant 10: turning at 1.2 rad/s at 0.7 m/s into a door jamb). For the
   command's arc (curvature ``omega / v``), the arc length ``s`` at which the footprint
   plus ``obstacle_margin_m`` first touches any lidar return within ``obstacle_horizon_m``
   caps the speed like rule 1: the fastest of ``yield_speed_steps`` speeds from the command
   down to 0 with ``u <= sqrt(2 a (s - obstacle_stop_m)) - a t_r`` on its own arc. People
   are returns too, but rule 1 keeps them much farther; a walker's returns count the room
   rule 1 gives the walker, ``u^2 / (2 b_p)`` farther along (``obstacle_walker_credit``):
   she walks on, a wall does not.

The angular speed is never changed except that it is zeroed when the robot is stopped by
rule 1 with someone inside its turning circle (the footprint radius plus
``turn_clearance_m``: turning in place would sweep the chassis corners into them).
"""

import math

import numpy as np

from follower.control.safety_geometry import in_corridor
from follower.control.safety_params import (
    BRAKING_CAP,
    GIVING_WAY,
    NONE,
    OBSTACLE,
    REAR_BLOCKED,
    YIELDING,
    SafetyParams,
)
from follower.control.safety_rules import (
    obstacle_speed,
    speed_cap,
    yield_clear,
    yield_speed,
    yield_veer,
)

__all__ = ["BRAKING_CAP", "GIVING_WAY", "NONE", "OBSTACLE", "REAR_BLOCKED", "YIELDING",
           "SafetyParams", "obstacle_speed", "safe_command", "speed_cap", "yield_clear",
           "yield_speed", "yield_veer"]


def safe_command(v_mps: float, omega_radps: float, *, people_B, returns_B,
                 footprint_radius_m: float, params: SafetyParams,
                 velocities_B=None, current_speed_mps: float | None = None,
                 returns_credit_m=None) -> tuple[float, float, int]:
    """The command after the safety layer, and which rule acted (:data:`NONE`,
    :data:`BRAKING_CAP`, :data:`GIVING_WAY`, :data:`YIELDING`, :data:`REAR_BLOCKED`,
    :data:`OBSTACLE`).

    Args:
        v_mps, omega_radps: the follow law's command.
        people_B: (N, 2) person candidates' surface points in B [m].
        returns_B: (M, 2) every lidar return in B [m] (the rear check, rule 5).
        footprint_radius_m: the robot's footprint radius (from its model) [m].
        params: :class:`SafetyParams`.
        velocities_B: (N, 2) the candidates' velocities over the ground in B's axes [m/s]
            (a NaN one counts as standing); None (all unknown): everyone close ahead is
            given way to, and rule 3 is off.
        current_speed_mps: the robot's forward speed now (odometry), for rule 3; None: the
            command's.
        returns_credit_m: (M,) rule 5's credit per return [m], added to the arc length at
            which it is touched (``obstacle_walker_credit``); None: none.
    """
    if not params.enabled:
        return v_mps, omega_radps, NONE
    people_B = np.asarray(people_B, dtype=float).reshape(-1, 2)
    known = velocities_B is not None and np.shape(velocities_B) == people_B.shape
    velocities_B = np.nan_to_num(np.asarray(velocities_B, dtype=float).reshape(-1, 2)) \
        if known else np.zeros_like(people_B)
    half_width = footprint_radius_m + params.corridor_margin_m
    ahead = in_corridor(people_B, half_width, footprint_radius_m=footprint_radius_m)
    capping = ahead  # rule 1's: with corridor_at_stop, judged at their stop points
    if params.corridor_at_stop and known and params.person_decel_mps2 > 0.0:
        stop_B = people_B + velocities_B * (np.hypot(velocities_B[:, 0], velocities_B[:, 1])
                                            / (2.0 * params.person_decel_mps2))[:, None]
        # ... of those ahead now: braking for someone behind walks them into the robot
        # (crowd variant 41: fay crossing its back, her stop point just ahead of the base).
        capping = in_corridor(stop_B, half_width, footprint_radius_m=footprint_radius_m) \
            & (people_B[:, 0] > 0.0)
    rule = NONE
    rule_1_cap = math.inf

    def rear_free() -> bool:
        returns = np.asarray(returns_B, dtype=float).reshape(-1, 2)
        behind = returns[in_corridor(returns, half_width, ahead=False)]
        return len(behind) == 0 or \
            float(np.min(-behind[:, 0])) > footprint_radius_m + params.rear_clearance_m

    gaps = np.hypot(people_B[:, 0], people_B[:, 1])

    def nearest_of(mask) -> tuple[float, float]:
        """(distance, speed towards the base) of the nearest person in ``mask``."""
        k = int(np.flatnonzero(mask)[np.argmin(gaps[mask])])
        approach = -float(velocities_B[k] @ people_B[k]) / max(float(gaps[k]), 1e-9) \
            if known else math.inf
        return float(gaps[k]), approach

    if np.any(ahead):
        nearest, approach = nearest_of(ahead)
        if nearest < params.give_way_distance_m and params.max_reverse_mps > 0.0 \
                and approach >= params.give_way_approach_mps:
            if rear_free():
                back = min(params.max_reverse_mps,
                           params.give_way_gain * (params.give_way_distance_m - nearest))
                return -back, omega_radps, GIVING_WAY
    if np.any(capping):
        nearest, approach = nearest_of(capping)
        cap = rule_1_cap = speed_cap(nearest, params, away_mps=-approach if known else 0.0)
        if v_mps > cap:
            v_mps, rule = cap, BRAKING_CAP
            if nearest <= footprint_radius_m + params.turn_clearance_m:
                omega_radps = 0.0
    if known:
        backing = -params.max_reverse_mps if rear_free() else 0.0
        yielded = yield_speed(v_mps, people_B, velocities_B, footprint_radius_m, params,
                              current_speed_mps, max_speed_mps=rule_1_cap,
                              min_speed_mps=backing)
        if yielded < v_mps and rule == NONE and not np.any(
                np.hypot(people_B[:, 0], people_B[:, 1])
                <= footprint_radius_m + params.turn_clearance_m):
            veer = yield_veer(v_mps, yielded, people_B, velocities_B, footprint_radius_m,
                              params, current_speed_mps)
            if veer is not None:
                yielded, omega_radps = veer[0], veer[1] / params.yield_veer_time_s
        if yielded != v_mps:
            v_mps, rule = yielded, YIELDING
    clear = obstacle_speed(v_mps, omega_radps, returns_B, footprint_radius_m, params,
                           returns_credit_m)
    if clear < v_mps:
        v_mps, rule = clear, OBSTACLE
    if v_mps < 0.0 and not rear_free():
        v_mps, rule = 0.0, REAR_BLOCKED
    return v_mps, omega_radps, rule
