"""Where the robot and the lidar's people and returns are, and when they meet (pure
geometry for :mod:`follower.control.safety`, all in the robot's frame B: x ahead, y left).

* :func:`in_corridor`, :func:`nearest_ahead`: the straight corridor ahead of (or behind)
  the base.
* :func:`closest_approach`, :func:`closest_gap`, :func:`meets`: the closest approach of a
  person walking straight and the robot driving straight on (closed form);
  :func:`shortfall_s`, how deep and how long inside a clearance (sampled).
* :func:`arc_contact_m`: how far the footprint goes along an arc before it touches a return.
* :func:`since_scan_B`, :func:`returns_now_B`: a scan's points where they are now, the robot
  (and the walkers) having moved on since it was taken.
"""

import math

import numpy as np

from follower.conventions import rotation_2d


def in_corridor(points_B: np.ndarray, half_width_m: float, ahead: bool = True,
                footprint_radius_m: float = 0.0) -> np.ndarray:
    """Mask of the points in the straight corridor ahead of (or behind) the base,
    ``half_width_m`` either side of its path. A point ahead outside the footprint's own band
    (``|y| >= footprint_radius_m``) counts only within 45 deg of the heading (``x > |y|``):
    something that far beside the robot is passed, not driven into."""
    points_B = np.asarray(points_B, dtype=float).reshape(-1, 2)
    along = points_B[:, 0] if ahead else -points_B[:, 0]
    lateral = np.abs(points_B[:, 1])
    inside = (along > 0.0) & (lateral < half_width_m)
    if ahead:
        inside &= (lateral < footprint_radius_m) | (along > lateral)
    return inside


def nearest_ahead(people_B, half_width_m: float, footprint_radius_m: float = 0.0) -> float:
    """Distance [m] from the base to the nearest person point in the corridor ahead (inf if
    none; :func:`in_corridor`)."""
    people_B = np.asarray(people_B, dtype=float).reshape(-1, 2)
    ahead = people_B[in_corridor(people_B, half_width_m, footprint_radius_m=footprint_radius_m)]
    return float(np.min(np.hypot(ahead[:, 0], ahead[:, 1]))) if len(ahead) else math.inf


def _speed_change_s(speed_mps: float, horizon_s: float, from_speed_mps: float | None,
                    decel_mps2: float) -> float | None:
    """How long the robot takes to change from ``from_speed_mps`` to ``speed_mps`` at
    ``decel_mps2`` (at most ``horizon_s``) [s]; None if it is there at once (no speed now,
    the same speed, or an infinite rate)."""
    if from_speed_mps is None or from_speed_mps == speed_mps or not decel_mps2 < math.inf:
        return None
    return min(abs(from_speed_mps - speed_mps) / decel_mps2, horizon_s)


def _ramp_m(tau: np.ndarray, speed_mps: float, from_speed_mps: float,
            decel_mps2: float) -> np.ndarray:
    """How far the robot has driven at each ``tau`` within its speed change [m]: from
    ``from_speed_mps`` towards ``speed_mps`` at ``decel_mps2``."""
    return from_speed_mps * tau \
        + 0.5 * math.copysign(decel_mps2, speed_mps - from_speed_mps) * tau**2


def _travelled_m(tau: np.ndarray, braking_s: float, speed_mps: float, from_speed_mps: float,
                 decel_mps2: float) -> np.ndarray:
    """How far the robot has driven at each ``tau`` [m]: :func:`_ramp_m` for ``braking_s``,
    then at ``speed_mps``."""
    return _ramp_m(np.minimum(tau, braking_s), speed_mps, from_speed_mps, decel_mps2) \
        + speed_mps * np.maximum(tau - braking_s, 0.0)


def closest_approach(person_B, velocity_B, speed_mps: float, horizon_s: float,
                     from_speed_mps: float | None = None, decel_mps2: float = math.inf
                     ) -> tuple[float, float]:
    """``(gap, along)``: the smallest distance [m] between the base and the person (both
    moving straight: the robot on at ``speed_mps``, the person at ``velocity_B``) within
    ``horizon_s`` (closed form: the closest approach of a straight relative motion), and
    where the person is then along the robot's heading (``x`` in the moving B [m]: < 0, they
    pass behind it, the robot in front of them). With ``from_speed_mps`` (the robot's speed
    now) the robot first changes speed to ``speed_mps`` at ``decel_mps2`` (sampled every
    0.02 s): a fast robot cannot stop where it stands, a slow one is late."""
    p = np.asarray(person_B, dtype=float)
    w = np.asarray(velocity_B, dtype=float)
    best, along = math.inf, math.nan
    braking = _speed_change_s(speed_mps, horizon_s, from_speed_mps, decel_mps2)
    if braking is not None:
        tau = np.linspace(0.0, braking, int(math.ceil(braking / 0.02)) + 1)
        x = _ramp_m(tau, speed_mps, from_speed_mps, decel_mps2)  # tau <= braking: the hot path
        rel_x, rel_y = p[0] + w[0] * tau - x, p[1] + w[1] * tau
        gaps = np.hypot(rel_x, rel_y)
        k = int(np.argmin(gaps))
        best, along = float(gaps[k]), float(rel_x[k])
        p = p + w * braking - np.array([x[-1], 0.0])
        horizon_s -= braking
    rel = w - np.array([speed_mps, 0.0])
    rel2 = float(rel @ rel)
    tau = 0.0 if rel2 < 1e-12 else min(max(-float(p @ rel) / rel2, 0.0), horizon_s)
    closest = p + rel * tau
    gap = float(np.hypot(closest[0], closest[1]))
    return (gap, float(closest[0])) if gap < best else (best, along)


def shortfall_s(person_B, velocity_B, speed_mps: float, horizon_s: float,
                clearance_m: float, from_speed_mps: float | None = None,
                decel_mps2: float = math.inf, step_s: float = 0.02) -> float:
    """``integral over [0, horizon_s] of max(0, clearance_m - gap(tau)) d tau`` [m s]: how
    deep and how long the person is inside ``clearance_m`` of the base, both moving as in
    :func:`closest_approach` (sampled every ``step_s``, trapezoidal). Two speeds that leave
    the same closest gap (someone already inside the clearance, whom no speed takes
    nearer) differ here: the one that opens the gap sooner has less."""
    p = np.asarray(person_B, dtype=float)
    w = np.asarray(velocity_B, dtype=float)
    tau = np.linspace(0.0, horizon_s, int(math.ceil(horizon_s / step_s)) + 1)
    braking = _speed_change_s(speed_mps, horizon_s, from_speed_mps, decel_mps2)
    x = speed_mps * tau if braking is None \
        else _travelled_m(tau, braking, speed_mps, from_speed_mps, decel_mps2)
    gaps = np.hypot(p[0] + w[0] * tau - x, p[1] + w[1] * tau)
    short = np.maximum(clearance_m - gaps, 0.0)
    return float(np.sum((short[1:] + short[:-1]) * np.diff(tau)) / 2.0) if len(tau) > 1 \
        else 0.0


def closest_gap(person_B, velocity_B, speed_mps: float, horizon_s: float,
                from_speed_mps: float | None = None, decel_mps2: float = math.inf) -> float:
    """The gap of :func:`closest_approach` [m]."""
    return closest_approach(person_B, velocity_B, speed_mps, horizon_s, from_speed_mps,
                            decel_mps2)[0]


def meets(person_B, velocity_B, speed_mps: float, clearance_m: float,
          horizon_s: float, from_speed_mps: float | None = None,
          decel_mps2: float = math.inf) -> bool:
    """Whether the robot driving straight on at ``speed_mps`` and the person at
    ``velocity_B`` come closer than ``clearance_m`` within ``horizon_s``
    (:func:`closest_gap`)."""
    return closest_gap(person_B, velocity_B, speed_mps, horizon_s, from_speed_mps,
                       decel_mps2) < clearance_m


def arc_contact_m(points_B, v_mps: float, omega_radps: float, band_m: float,
                  horizon_m: float, credit_m=None) -> float:
    """Arc length [m] the base travels on the arc of curvature ``omega / v`` (straight for
    ``|omega / v| < 1e-3``) before a circle of radius ``band_m`` about it first touches one
    of ``points_B`` ahead of the base (0 if one is inside it now, inf if none within
    ``horizon_m``). On an arc
    of radius ``R`` about ``c = (0, R)``, a point at ``delta = ||p - c| - |R||`` from the
    path and at angle ``theta`` along it is touched at ``|R| theta - sqrt(band^2 -
    delta^2)`` (exact on a straight line). ``credit_m`` ((N,), optional) is added to each
    point's arc length."""
    p = np.asarray(points_B, dtype=float).reshape(-1, 2)
    if len(p) == 0 or not v_mps > 0.0:
        return math.inf
    kappa = omega_radps / v_mps
    if abs(kappa) < 1e-3:
        delta, along = np.abs(p[:, 1]), p[:, 0]
    else:
        radius = 1.0 / kappa
        rel = p - np.array([0.0, radius])
        delta = np.abs(np.hypot(rel[:, 0], rel[:, 1]) - abs(radius))
        # Angle swept from the base (at -c) to the point, in the direction of motion.
        theta = np.arctan2(rel[:, 0], -rel[:, 1] * np.sign(radius)) % (2.0 * math.pi)
        along = abs(radius) * theta
    # A point already inside the band counts (at 0) only if the base moves towards it.
    inside = np.hypot(p[:, 0], p[:, 1]) < band_m
    hit = (delta < band_m) & (along > 0.0) & (~inside | (p[:, 0] > 0.0))
    s = np.maximum(along[hit] - np.sqrt(band_m**2 - delta[hit] ** 2), 0.0)
    if credit_m is not None:
        s = s + np.asarray(credit_m, dtype=float).reshape(-1)[hit]
    s = s[s <= horizon_m]
    return float(np.min(s)) if len(s) else math.inf


def since_scan_B(points_B, v_mps: float, omega_radps: float, age_s: float) -> np.ndarray:
    """Static points seen in the scan's B, in the B of ``age_s`` later, the robot having
    driven on at ``(v, omega)`` since (an arc: it turned by ``omega age`` and moved
    ``(v / omega) (sin, 1 - cos)`` of that angle, straight ahead as ``omega -> 0``). A
    non-finite or non-positive age, or a non-finite speed or rate, leaves them as they are."""
    p = np.asarray(points_B, dtype=float).reshape(-1, 2)
    if not (math.isfinite(age_s) and age_s > 0.0 and math.isfinite(v_mps)
            and math.isfinite(omega_radps)):
        return p
    turn = omega_radps * age_s
    if abs(turn) < 1e-9:
        moved = np.array([v_mps * age_s, 0.0])
    else:
        moved = v_mps / omega_radps * np.array([math.sin(turn), 1.0 - math.cos(turn)])
    return (p - moved) @ rotation_2d(turn)  # R(turn)^T (p - moved), row by row


def walker_of_returns(returns_B, people_B, widths_m, velocities_B,
                      margin_m: float = 0.1) -> np.ndarray:
    """Per return, the index of the person candidate whose body it is on (within
    ``width / 2 + margin_m`` of the nearest candidate's surface point) if that candidate's
    velocity is known, else -1. All in one B (the scan's)."""
    p = np.asarray(returns_B, dtype=float).reshape(-1, 2)
    out = np.full(len(p), -1)
    if people_B is None or velocities_B is None or not len(p):
        return out
    people_B = np.asarray(people_B, dtype=float).reshape(-1, 2)
    widths_m = np.asarray(widths_m, dtype=float).reshape(-1)
    velocities_B = np.asarray(velocities_B, dtype=float).reshape(-1, 2)
    if not (len(people_B) and len(widths_m) == len(people_B) == len(velocities_B)):
        return out
    gaps = np.hypot(p[:, None, 0] - people_B[None, :, 0], p[:, None, 1] - people_B[None, :, 1])
    k = np.argmin(gaps, axis=1)
    near = gaps[np.arange(len(p)), k] <= widths_m[k] / 2.0 + margin_m
    moved = near & np.all(np.isfinite(velocities_B[k]), axis=1)
    out[moved] = k[moved]
    return out


def returns_now_B(returns_B, v_mps: float, omega_radps: float, age_s: float,
                  people_B=None, widths_m=None, velocities_B=None,
                  margin_m: float = 0.1, walkers=None) -> np.ndarray:
    """The scan's returns where they are ``age_s`` after it, in the B of now: a return
    on a person candidate's body (:func:`walker_of_returns`) whose velocity is known
    (``velocities_B`` (N, 2) in B's axes, NaN unknown) is carried on along it; then
    every return is moved by the robot's own drive (:func:`since_scan_B`). A walker's
    body is where the walker is now, a wall where it was. ``walkers``: the returns'
    :func:`walker_of_returns` if already found (with the same arguments)."""
    p = np.asarray(returns_B, dtype=float).reshape(-1, 2).copy()
    if math.isfinite(age_s) and age_s > 0.0:
        k = walker_of_returns(p, people_B, widths_m, velocities_B, margin_m) \
            if walkers is None else np.asarray(walkers)
        moved = k >= 0
        if np.any(moved):
            p[moved] += np.asarray(velocities_B, dtype=float).reshape(-1, 2)[k[moved]] * age_s
    return since_scan_B(p, v_mps, omega_radps, age_s)
