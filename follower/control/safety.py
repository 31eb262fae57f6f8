"""The safety layer (pure maths): after the follow law, keep away from people on the lidar.

Whatever the tracker believes, the robot must not drive into anyone: the follow law's
(v, omega) passes through this layer, which looks at the lidar's person candidates
(:mod:`follower.perception.lidar_people`, surface points in the robot frame B) and at the
raw returns behind the robot:

1. **Braking cap.** For every person ahead of the robot in its swept corridor
   (``x > 0``, ``|y| < footprint_radius_m + corridor_margin_m``), at distance ``d`` from
   the base to the body's surface::

       v <= sqrt(2 a (d - d_min)) - a t_r          (0 when d <= d_min)

   with ``a = brake_decel_mps2``, ``d_min = min_person_distance_m`` and the reaction time
   ``t_r = reaction_time_s`` (the command reaches the wheels a control period late), so the
   robot can always stop ``d_min`` short of a person who stands still. The target is a
   person like any other here.
2. **Giving way.** When someone is closer than ``give_way_distance_m`` ahead (the target
   turned round and walks back, a passer-by walks at the robot), the robot backs off at
   ``v = -min(max_reverse_mps, give_way_gain * (give_way_distance_m - d))`` if the rear
   corridor is free of returns for ``rear_clearance_m`` beyond the body (the lidar sees all
   round); otherwise it stands. The turn rate is kept (it keeps facing the target).

The angular speed is never changed except that it is zeroed when the robot is stopped by
rule 1 with someone closer than ``d_min`` (turning in place next to a person sweeps the
chassis corners into them).
"""

import math
from dataclasses import dataclass

import numpy as np


@dataclass(kw_only=True)
class SafetyParams:
    """Parameters of the safety layer.

    Attributes:
        enabled: False passes the command through unchanged.
        min_person_distance_m: the robot stops this far from anyone ahead (base to the
            body's surface) [m].
        brake_decel_mps2: deceleration the cap assumes [m/s^2] (the drive's limit is 1.5).
        reaction_time_s: latency between the scan and the wheels [s].
        corridor_margin_m: people within the footprint radius plus this of the straight
            path ahead count [m].
        give_way_distance_m: someone closer than this ahead makes the robot back off [m].
        give_way_gain: backing speed per metre inside ``give_way_distance_m`` [1/s].
        max_reverse_mps: top backing speed [m/s] (0: never back off).
        rear_clearance_m: backing needs no return within this behind the body, in the
            rear corridor [m].
    """

    enabled: bool = True
    min_person_distance_m: float = 0.5
    brake_decel_mps2: float = 1.2
    reaction_time_s: float = 0.1
    corridor_margin_m: float = 0.15
    give_way_distance_m: float = 0.6
    give_way_gain: float = 1.5
    max_reverse_mps: float = 0.4
    rear_clearance_m: float = 0.5

    def validate(self) -> None:
        for name in ("min_person_distance_m", "brake_decel_mps2", "reaction_time_s",
                     "corridor_margin_m", "give_way_distance_m", "give_way_gain",
                     "max_reverse_mps", "rear_clearance_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 <= value <= 100.0):
                raise ValueError(f"SafetyParams.{name} must be in [0, 100], got {value}")
        if not self.brake_decel_mps2 > 0.0:
            raise ValueError("SafetyParams.brake_decel_mps2 must be > 0")


def in_corridor(points_B: np.ndarray, half_width_m: float, ahead: bool = True) -> np.ndarray:
    """Mask of the points in the straight corridor ahead of (or behind) the base."""
    points_B = np.asarray(points_B, dtype=float).reshape(-1, 2)
    along = points_B[:, 0] if ahead else -points_B[:, 0]
    return (along > 0.0) & (np.abs(points_B[:, 1]) < half_width_m)


def speed_cap(distance_m: float, params: SafetyParams) -> float:
    """The braking cap of rule 1 for a person ``distance_m`` ahead [m/s] (>= 0)."""
    room = distance_m - params.min_person_distance_m
    if room <= 0.0:
        return 0.0
    a = params.brake_decel_mps2
    return max(0.0, math.sqrt(2.0 * a * room) - a * params.reaction_time_s)


def safe_command(v_mps: float, omega_radps: float, *, people_B, returns_B,
                 footprint_radius_m: float, params: SafetyParams) -> tuple[float, float, int]:
    """The command after the safety layer, and which rule acted (0 none, 1 cap, 2 give way).

    Args:
        v_mps, omega_radps: the follow law's command.
        people_B: (N, 2) person candidates' surface points in B [m].
        returns_B: (M, 2) every lidar return in B [m] (for the rear check).
        footprint_radius_m: the robot's footprint radius (from its model) [m].
        params: :class:`SafetyParams`.
    """
    if not params.enabled:
        return v_mps, omega_radps, 0
    people_B = np.asarray(people_B, dtype=float).reshape(-1, 2)
    half_width = footprint_radius_m + params.corridor_margin_m
    ahead = people_B[in_corridor(people_B, half_width)]
    if len(ahead) == 0:
        return v_mps, omega_radps, 0
    nearest = float(np.min(np.hypot(ahead[:, 0], ahead[:, 1])))
    if nearest < params.give_way_distance_m and params.max_reverse_mps > 0.0:
        returns_B = np.asarray(returns_B, dtype=float).reshape(-1, 2)
        behind = returns_B[in_corridor(returns_B, half_width, ahead=False)]
        rear_free = len(behind) == 0 or \
            float(np.min(-behind[:, 0])) > footprint_radius_m + params.rear_clearance_m
        if rear_free:
            back = min(params.max_reverse_mps,
                       params.give_way_gain * (params.give_way_distance_m - nearest))
            return -back, omega_radps, 2
    cap = speed_cap(nearest, params)
    if v_mps <= cap:
        return v_mps, omega_radps, 0
    omega = 0.0 if nearest <= params.min_person_distance_m else omega_radps
    return cap, omega, 1
