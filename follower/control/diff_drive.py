"""Differential-drive kinematics and command limiting (pure maths, no pydrake).

Wheel speeds from body velocity (and back), for wheel radius ``r_k`` and half track ``r_r``
(SPEC eq. 5.1's symbols)::

    omega_L = (v - omega * r_r) / r_k        v     = r_k (omega_R + omega_L) / 2
    omega_R = (v + omega * r_r) / r_k        omega = r_k (omega_R - omega_L) / (2 r_r)

Commands are saturated (|v| <= v_max, |omega| <= omega_max, and |v omega| <= a_lat: the
centripetal acceleration the tyres can hold) and rate limited (|dv/dt| <= a_max while the
speed grows, <= b_max while it shrinks towards 0, |domega/dt| <= alpha_max): step changes in
command make real wheels slip. b_max is the robot's own (motors can brake harder than they
accelerate; a tall robot tips forward first); a command that reverses brakes to 0 at b_max
and then speeds up at a_max, within the same step.
"""

import math
from dataclasses import dataclass

import numpy as np


@dataclass(kw_only=True)
class DiffDriveParams:
    """Limits and geometry of :class:`DiffDriveCommand`.

    Attributes:
        wheel_radius_m: r_k.
        half_track_m: r_r, half the distance between the wheels.
        max_speed_mps: top forward (and backward) speed; thesis: 2.5 m/s.
        max_omega_radps: top angular speed.
        max_accel_mps2: forward acceleration limit (while |v| grows).
        max_decel_mps2: braking limit (while |v| shrinks towards 0); None: ``max_accel_mps2``.
        max_angular_accel_radps2: angular acceleration limit.
        max_lateral_accel_mps2: limit on |v omega|, the centripetal acceleration (friction 1
            holds ~5.5 m/s^2 on this robot; beyond it the robot spins out).
        period_s: update period of the rate limiter (the plant step).
    """

    wheel_radius_m: float = 0.10
    half_track_m: float = 0.20
    max_speed_mps: float = 2.5
    max_omega_radps: float = 3.0
    max_accel_mps2: float = 1.5
    max_decel_mps2: float | None = None
    max_angular_accel_radps2: float = 6.0
    max_lateral_accel_mps2: float = 3.0
    period_s: float = 0.01

    def validate(self) -> None:
        for name in ("wheel_radius_m", "half_track_m", "max_speed_mps", "max_omega_radps",
                     "max_accel_mps2", "max_angular_accel_radps2", "max_lateral_accel_mps2",
                     "period_s"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"DiffDriveParams.{name} must be > 0, got {value}")
        if self.max_decel_mps2 is not None and not (
                np.isfinite(self.max_decel_mps2) and self.max_decel_mps2 > 0):
            raise ValueError(f"DiffDriveParams.max_decel_mps2 must be > 0, got "
                             f"{self.max_decel_mps2}")

    @property
    def braking_mps2(self) -> float:
        """The braking limit in use: ``max_decel_mps2``, or ``max_accel_mps2`` if None."""
        return self.max_accel_mps2 if self.max_decel_mps2 is None else self.max_decel_mps2


def wheel_speeds(v_mps: float, omega_radps: float, wheel_radius_m: float,
                 half_track_m: float) -> tuple[float, float]:
    """(omega_L, omega_R) [rad/s] of the wheels for body velocity (v, omega)."""
    left = (v_mps - omega_radps * half_track_m) / wheel_radius_m
    right = (v_mps + omega_radps * half_track_m) / wheel_radius_m
    return left, right


def body_velocity(omega_left_radps: float, omega_right_radps: float, wheel_radius_m: float,
                  half_track_m: float) -> tuple[float, float]:
    """(v, omega) of the body for wheel speeds (omega_L, omega_R): inverse of wheel_speeds."""
    v = wheel_radius_m * (omega_right_radps + omega_left_radps) / 2.0
    omega = wheel_radius_m * (omega_right_radps - omega_left_radps) / (2.0 * half_track_m)
    return v, omega


def limit_command(command, previous, params: DiffDriveParams) -> np.ndarray:
    """The next (v, omega): ``command`` saturated, then rate limited from ``previous``.

    Non-finite commands are treated as a stop (0, 0): a NaN must never reach the plant.
    """
    target = np.asarray(command, dtype=float).copy()
    target[~np.isfinite(target)] = 0.0
    target[0] = np.clip(target[0], -params.max_speed_mps, params.max_speed_mps)
    omega_max = params.max_omega_radps
    if abs(target[0]) > 1e-9:
        omega_max = min(omega_max, params.max_lateral_accel_mps2 / abs(target[0]))
    target[1] = np.clip(target[1], -omega_max, omega_max)
    previous = np.asarray(previous, dtype=float)
    alpha_step = params.max_angular_accel_radps2 * params.period_s
    omega = previous[1] + np.clip(target[1] - previous[1], -alpha_step, alpha_step)
    v = rate_limit_speed(float(previous[0]), float(target[0]),
                         params.max_accel_mps2 * params.period_s,
                         params.braking_mps2 * params.period_s)
    return np.array([v, omega])


def rate_limit_speed(previous: float, target: float, accel_step: float,
                     brake_step: float) -> float:
    """The speed one step from ``previous`` towards ``target``: |v| grows by at most
    ``accel_step`` and shrinks by at most ``brake_step``; going through 0 brakes first, and
    speeds up with what is left of the step (the time fraction ``1 - |previous| / brake_step``).
    """
    if accel_step == brake_step:  # one limit: a plain slew
        return previous + float(np.clip(target - previous, -accel_step, accel_step))
    if previous == 0.0 or target * previous > 0.0:
        if abs(target) > abs(previous):  # speeding up, same sign (or from rest)
            return previous + float(np.clip(target - previous, -accel_step, accel_step))
        return previous + float(np.clip(target - previous, -brake_step, brake_step))
    # Reversing (or stopping: target 0): brake to 0, then speed up the other way.
    if abs(previous) >= brake_step:
        return previous - math.copysign(brake_step, previous)
    rest = (1.0 - abs(previous) / brake_step) * accel_step
    return float(np.clip(target, -rest, rest))
