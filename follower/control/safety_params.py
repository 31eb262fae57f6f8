"""The safety layer's parameters and its action codes (the rules are in
:mod:`follower.control.safety`)."""

import math
from dataclasses import dataclass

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
            [rad] (and half of it) if that keeps more headway
            (:func:`~follower.control.safety_rules.yield_veer`; 0: never).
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
            walker, ``u^2 / (2 b_p)`` for walking away along the heading at ``u`` (False: the
            arc check brakes for her ahead as for a wall, and caps a robot that rule 3
            would speed up away from someone closing in from behind; crowd variant 41).
            On since session 18 (50 variants each, paired with its defaults): crowd
            intrusion in 1 run of 50 instead of 3 (variants 13 and 41 clear, 49 0.75 s as
            before; p95 0.11 -> 0 s), RMSE better in 23 runs, worse in 4; person_stops' closest
            stop of all 0.854 -> 0.863 m; the park and the doorway the same (43 and 49 of 50
            runs to the bit). Session 15, before the tracker's ``manoeuvre_velocity``, it had
            stopped person_stops variant 25 0.842 m from her, and is why it stayed off then.
        corridor_at_stop: rule 1 judges who is in the corridor where each would stand if
            they stopped now at ``person_decel_mps2``, ``p + w |w| / (2 b_p)`` (``w`` their
            velocity over the ground; as measured now without a velocity): a crosser
            walking out of the way no longer caps the robot, one walking into it caps it
            sooner; only those ahead of the base now count (braking for someone behind
            walks them into the robot). The cap itself, and rule 2's choice, are
            unchanged. Session 16, 50 variants each: crowd RMSE better in 39 runs, worse in
            7 (median 0.624 -> 0.613 m), park the same within noise, doorway the same to
            the bit; off, the crosser is judged where she is.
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
    obstacle_walker_credit: bool = True
    corridor_at_stop: bool = True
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
