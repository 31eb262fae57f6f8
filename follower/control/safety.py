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
   1.2 m/s, 1.2 m to the body.) The target is a person like any other here.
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
   are returns too, but rule 1 keeps them much farther.

The angular speed is never changed except that it is zeroed when the robot is stopped by
rule 1 with someone inside its turning circle (the footprint radius plus
``turn_clearance_m``: turning in place would sweep the chassis corners into them).
"""

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from follower.control.safety_geometry import (
    arc_contact_m,
    closest_approach,
    closest_gap,
    in_corridor,
    shortfall_s,
)
from follower.conventions import rotation_2d

NONE, BRAKING_CAP, GIVING_WAY, YIELDING, REAR_BLOCKED, OBSTACLE = 0, 1, 2, 3, 4, 5
"""The ``safety_action`` codes: which rule acted."""


@dataclass(kw_only=True)
class SafetyParams:
    """Parameters of the safety layer.

    Attributes:
        enabled: False passes the command through unchanged.
        min_person_distance_m: the robot stops this far from anyone ahead (base to the
            body's surface) [m].
        brake_decel_mps2: deceleration the cap assumes [m/s^2] (the drive's limit is 1.5).
        person_decel_mps2: the hardest stop rule 1 assumes of a person walking away
            [m/s^2] (3: from 1.2 m/s in 0.4 s; people stop at 1-2); 0: everyone may stop
            dead.
        reaction_time_s: latency between the scan and the wheels [s].
        corridor_margin_m: people within the footprint radius plus this of the straight
            path ahead count [m].
        give_way_distance_m: someone closer than this ahead makes the robot back off [m].
        give_way_gain: backing speed per metre inside ``give_way_distance_m`` [1/s].
        max_reverse_mps: top backing speed [m/s] (0: never back off).
        rear_clearance_m: backing needs no return within this behind the body, in the
            rear corridor [m].
        give_way_approach_mps: the robot gives way only to someone walking at it at least
            this fast (their velocity towards the base) [m/s].
        turn_clearance_m: turning stops when someone is closer than the footprint radius
            plus this [m].
        yield_horizon_s: how far ahead rule 3 looks for a meeting [s] (0: rule 3 off).
        yield_clearance_m: a meeting is a gap (base to body surface) under the footprint
            radius plus this [m]. 0.3: the benchmark's personal space is the footprint plus
            0.45 m to a person's centre, 0.25 m to the surface of a 0.2 m body, and the
            candidates' velocities are some 0.1 m/s off (crowd, 10 variants: median
            intrusion 0.30 s at 0.15, 0 s at 0.3).
        yield_min_speed_mps: people slower than this are left to rules 1-2 and the
            planner [m/s].
        yield_range_m: people farther than this are not considered [m].
        yield_speed_steps: how many speeds from the command down to 0 rule 3 tries.
        yield_boost_mps: how much faster than the command rule 3 may go when no slower
            speed avoids a meeting [m/s] (0: never faster).
        yield_front_margin_m: passing in front of a walker (at the closest approach they
            are behind the base) must clear by this much more [m]: whether the robot is
            past in time rests on its acceleration and on their velocity's error (crowd
            variant 33: rule 3 sped up to pass in front of gus with 0.01 m to spare, where
            stopping left him 0.1 m less, and he walked into the robot's side). 0.15: no
            contact there; crowd, park and doorway, 10 variants each, the same.
        obstacle_horizon_m: rule 5 looks this far along the arc [m] (0: rule 5 off).
        obstacle_margin_m: rule 5's band is the footprint radius plus this [m].
        obstacle_stop_m: rule 5 stops this far along the arc before touching [m].
        yield_veer_rad: when rule 3 slows for a walker, it may instead veer by up to this
            [rad] (and half of it) if that keeps more headway (:func:`yield_veer`; 0: never).
        yield_veer_gain_mps: a veer must keep at least this much more headway [m/s].
        yield_veer_margin_m: a veer must clear everyone by this much more than
            ``yield_clearance_m`` [m] (its turn is not instant, and the follow law turns
            back towards the target after it).
        yield_veer_time_s: a veer turns at ``offset / yield_veer_time_s`` [s].
        returns_now: the scan's returns (rules 2-5's walls, furniture and rear check) are
            placed where they are now, the robot having driven on at its odometry twist for
            the scan's age, and a walker's returns carried on along the walker's velocity
            (:func:`~follower.control.safety_geometry.returns_now_B`); False: where the
            scan saw them, up to a lidar period old (0.15 m at 1.5 m/s). Measured (20
            variants each): doorway, crowd, park and leader_robot the same medians (2, 7,
            1 and 19 runs of 20 differ at all); moving
            every return as if it stood made rule 5 brake for the leader robot and for
            alice ahead (leader_robot 1.018 -> 1.040 m, and crowd variant 4 came within
            0.02 m of fay).
        obstacle_walker_credit: rule 5 gives a walker's returns the room rule 1 gives the
            walker, ``u^2 / (2 b_p)`` for walking away along the heading at ``u`` (off: the
            arc check brakes for her ahead as for a wall, and caps a robot that rule 3
            would speed up away from someone closing in from behind; crowd variant 41).
    """

    enabled: bool = True
    min_person_distance_m: float = 0.5
    brake_decel_mps2: float = 1.2
    person_decel_mps2: float = 3.0
    reaction_time_s: float = 0.1
    corridor_margin_m: float = 0.15
    give_way_distance_m: float = 0.6
    give_way_gain: float = 1.5
    max_reverse_mps: float = 0.4
    rear_clearance_m: float = 0.5
    give_way_approach_mps: float = 0.15
    turn_clearance_m: float = 0.05
    yield_horizon_s: float = 1.5
    yield_clearance_m: float = 0.3
    yield_min_speed_mps: float = 0.3
    yield_range_m: float = 4.0
    yield_speed_steps: int = 11
    yield_boost_mps: float = 0.6
    yield_front_margin_m: float = 0.15
    obstacle_horizon_m: float = 2.0
    obstacle_margin_m: float = 0.02
    obstacle_stop_m: float = 0.05
    returns_now: bool = True
    obstacle_walker_credit: bool = False
    yield_veer_rad: float = 0.0
    yield_veer_gain_mps: float = 0.1
    yield_veer_margin_m: float = 0.15
    yield_veer_time_s: float = 0.3

    def validate(self) -> None:
        for name in ("min_person_distance_m", "brake_decel_mps2", "person_decel_mps2",
                     "reaction_time_s",
                     "corridor_margin_m", "give_way_distance_m", "give_way_gain",
                     "max_reverse_mps", "rear_clearance_m", "give_way_approach_mps",
                     "turn_clearance_m", "yield_horizon_s", "yield_clearance_m",
                     "yield_min_speed_mps", "yield_range_m", "yield_boost_mps",
                     "yield_front_margin_m", "yield_veer_rad", "yield_veer_gain_mps",
                     "yield_veer_margin_m", "yield_veer_time_s",
                     "obstacle_horizon_m", "obstacle_margin_m", "obstacle_stop_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 <= value <= 100.0):
                raise ValueError(f"SafetyParams.{name} must be in [0, 100], got {value}")
        if not self.yield_veer_time_s > 0.0:
            raise ValueError("SafetyParams.yield_veer_time_s must be > 0")
        if not self.brake_decel_mps2 > 0.0:
            raise ValueError("SafetyParams.brake_decel_mps2 must be > 0")
        if not (isinstance(self.yield_speed_steps, int) and 2 <= self.yield_speed_steps <= 1000):
            raise ValueError("SafetyParams.yield_speed_steps must be an int in [2, 1000]")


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
    rule = NONE
    rule_1_cap = math.inf

    def rear_free() -> bool:
        returns = np.asarray(returns_B, dtype=float).reshape(-1, 2)
        behind = returns[in_corridor(returns, half_width, ahead=False)]
        return len(behind) == 0 or \
            float(np.min(-behind[:, 0])) > footprint_radius_m + params.rear_clearance_m

    if np.any(ahead):
        gaps = np.hypot(people_B[:, 0], people_B[:, 1])
        k = int(np.flatnonzero(ahead)[np.argmin(gaps[ahead])])
        nearest = float(gaps[k])
        approach = -float(velocities_B[k] @ people_B[k]) / max(nearest, 1e-9) if known \
            else math.inf
        if nearest < params.give_way_distance_m and params.max_reverse_mps > 0.0 \
                and approach >= params.give_way_approach_mps:
            if rear_free():
                back = min(params.max_reverse_mps,
                           params.give_way_gain * (params.give_way_distance_m - nearest))
                return -back, omega_radps, GIVING_WAY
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
