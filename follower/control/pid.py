"""Discrete PID with dead band and anti-windup (SPEC §4.2), and the follow law (pure maths).

One PID per channel: distance error -> forward speed, bearing error -> angular speed.
With error e, dead band e0, step dt, gains Kp, Ki, Kd, output limit V_max::

    E   = e - sign(e) e0  if |e| > e0  else 0                 (4.12, sign corrected)
    D   = (E_t - E_{t-1}) / dt                                 (4.14)
    V   = Kp E + Ki I + Kd D                                   (4.11)
    I  += Ka E dt  if |V| > V_max  else  E dt                  (4.15, 4.13)
    out = clip(V, -V_max, V_max)

``Ka`` in [0, 1]: 0 freezes the integral while saturated, 1 disables anti-windup.
Tuning helpers: Ziegler-Nichols from the critical gain and period (table 4.3) and the
empirical ``Kp = V_max / E_max`` (4.16).
"""

import math
from dataclasses import dataclass

import numpy as np


@dataclass(kw_only=True)
class PidGains:
    """Gains and limits of one PID channel.

    Attributes:
        kp: proportional gain [output / error].
        ki: integral gain [output / (error s)].
        kd: derivative gain [output s / error].
        dead_band: e0: errors with |e| <= e0 give E = 0 [error units].
        output_limit: V_max, the output saturates at +-V_max [output units].
        anti_windup_ka: Ka of eq. 4.15 in [0, 1].
    """

    kp: float = 1.0
    ki: float = 0.0
    kd: float = 0.0
    dead_band: float = 0.0
    output_limit: float = 1.0
    anti_windup_ka: float = 0.0

    def validate(self, name: str = "PidGains") -> None:
        """Raises ValueError naming the field. Ranges: ``kp``, ``ki``, ``kd`` [0, 1000],
        ``dead_band`` [0, 10], ``output_limit`` [1e-3, 100], ``anti_windup_ka`` [0, 1]."""
        from follower.ranges import Range, check_ranges

        check_ranges(self, name, {
            "kp": Range(0.0, 1000.0), "ki": Range(0.0, 1000.0), "kd": Range(0.0, 1000.0),
            "dead_band": Range(0.0, 10.0), "output_limit": Range(1e-3, 100.0),
        })
        for field in ("kp", "ki", "kd", "dead_band"):
            value = getattr(self, field)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name}.{field} must be >= 0, got {value}")
        if not (math.isfinite(self.output_limit) and self.output_limit > 0):
            raise ValueError(f"{name}.output_limit must be > 0, got {self.output_limit}")
        if not 0.0 <= self.anti_windup_ka <= 1.0:
            raise ValueError(f"{name}.anti_windup_ka must be in [0, 1], got {self.anti_windup_ka}")


def dead_band(error: float, e0: float) -> float:
    """E of eq. 4.12 with the sign following e: e - sign(e) e0 outside the band, else 0."""
    if abs(error) <= e0:
        return 0.0
    return error - math.copysign(e0, error)


def pid_step(error: float, integral: float, previous_E: float, dt: float,
             gains: PidGains) -> tuple[float, float, float]:
    """One PID step. Returns (output, new integral, E) for the next call's ``previous_E``."""
    E = dead_band(error, gains.dead_band)
    derivative = (E - previous_E) / dt
    V = gains.kp * E + gains.ki * integral + gains.kd * derivative
    if abs(V) > gains.output_limit:
        integral += gains.anti_windup_ka * E * dt
    else:
        integral += E * dt
    return float(np.clip(V, -gains.output_limit, gains.output_limit)), integral, E


def ziegler_nichols(kind: str, critical_gain: float, critical_period_s: float,
                    dt: float) -> tuple[float, float, float]:
    """(Kp, Ki, Kd) by Ziegler-Nichols (thesis table 4.3, discrete form with step ``dt``).

    The thesis writes the discrete gains: Ki = Kp_c-scaled dt / P_c and Kd scaled by 1/dt,
    for an integral accumulated as sum(E) and a derivative as a difference. This function
    returns the continuous-time gains the PID above uses (I = sum E dt, D = dE/dt), which
    are the same controller: Ki_cont = Ki_thesis / dt, Kd_cont = Kd_thesis * dt.
    """
    for name, value in (("critical_gain", critical_gain),
                        ("critical_period_s", critical_period_s), ("dt", dt)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"ziegler_nichols: {name} must be > 0, got {value}")
    K, P = critical_gain, critical_period_s
    table = {
        "P": (0.5 * K, 0.0, 0.0),
        "PI": (0.45 * K, 1.2 * K * dt / P, 0.0),
        "PD": (0.8 * K, 0.0, K * P / (8 * dt)),
        "PID": (0.6 * K, 2 * K * dt / P, K * P / (8 * dt)),
    }
    if kind not in table:
        raise ValueError(f"kind must be one of {sorted(table)}, got {kind!r}")
    kp, ki_discrete, kd_discrete = table[kind]
    return kp, ki_discrete / dt, kd_discrete * dt


def empirical_kp(output_limit: float, max_error: float) -> float:
    """Kp = V_max / E_max (eq. 4.16): full output at the largest expected error."""
    for name, value in (("output_limit", output_limit), ("max_error", max_error)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"empirical_kp: {name} must be > 0, got {value}")
    return output_limit / max_error
