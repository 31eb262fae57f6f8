"""A walked path as joint knots: pure maths (no pydrake), the walker's trajectory source data.

A person walks straight segments between waypoints at constant speed, standing still until
``start_time_s``. The body yaw follows the walking direction; at each corner it turns over
``turn_time_s`` centred on the corner (linear in time), so the heading never jumps.

A person on timed samples (``samples_txy``, e.g. a recorded pedestrian track) passes through
every sample at its time on a C1 cubic (:func:`timed_knots`), stands at the first sample
before its time and at the last after, faces its direction of motion and keeps its heading
while standing, turning at a limited rate.

Knots are returned for ``PiecewisePolynomial.FirstOrderHold(t, q)``: the joint positions
``q = [x, y, yaw]`` (yaw unwrapped, so interpolation never spins the long way round).
"""

import math

import numpy as np

HEADING_MIN_SPEED_MPS = 0.2
"""A body on a timed path slower than this keeps its heading (standing, shuffling) [m/s]."""

KNOT_PERIOD_S = 0.02
"""Largest spacing of the knots a timed walk is sampled at [s]: the piecewise-linear knots
stray from the cubic by at most a**2 KNOT_PERIOD_S**2 / 8 (0.25 mm at a = 5 m/s**2)."""

STANDING_TOLERANCE_M = 1e-9
"""Consecutive samples closer than this are a stop: the body stands still between them [m]."""


def segment_headings(waypoints: np.ndarray) -> np.ndarray:
    """Heading [rad] of each straight segment, unwrapped so consecutive values differ < pi."""
    d = np.diff(waypoints, axis=0)
    return np.unwrap(np.arctan2(d[:, 1], d[:, 0]))

def walk_knots(
    waypoints_m, *, speed_mps: float, start_time_s: float = 0.0, turn_time_s: float = 0.6,
    stop_decel_mps2: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Times ``t`` (K,) and joint positions ``q`` (3, K) of the walk.

    Args:
        waypoints_m: (N, 2) waypoints, N >= 2 (repeated points are dropped).
        speed_mps: walking speed [m/s] (> 0).
        start_time_s: the person stands at the first waypoint until then [s].
        turn_time_s: duration of the yaw change at each corner [s]; limited to half of each
            adjacent segment's duration so turns never overlap.
        stop_decel_mps2: the walker slows to a stop at the last waypoint at this uniform
            deceleration [m/s^2] (0: stops dead), starting ``v^2 / (2 a)`` before it, and
            arrives ``v / (2 a)`` later than at full speed; harder if the last segment (after
            its corner turn) is too short for it.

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
    if stop_decel_mps2 > 0.0:
        _append_stop(times, qs, w[-1], headings[-1], t_way[-1], speed_mps, stop_decel_mps2)
    else:
        times.append(t_way[-1])
        qs.append((w[-1, 0], w[-1, 1], headings[-1]))
    t = np.asarray(times)
    q = np.asarray(qs).T
    if t[-1] <= t[0] or np.any(np.diff(t) <= 0):
        # start_time_s == 0 gives strictly increasing times already; guard numerically.
        order = np.r_[True, np.diff(t) > 1e-9]
        t, q = t[order], q[:, order]
    return t, q

def _stop_duration(speed_mps: float, room_s: float, stop_decel_mps2: float) -> tuple[float, float]:
    """``(braking time, deceleration)`` of a uniform stop from ``speed_mps`` that begins at
    most ``room_s`` (of full-speed walking) before the end: ``v / a`` at ``a``, or harder."""
    decel = max(stop_decel_mps2, speed_mps / (2.0 * max(room_s, 1e-9)))
    return speed_mps / decel, decel


def _append_stop(times, qs, end, heading, t_end, speed, decel):
    """Knots of a uniform stop at ``end`` (walked at ``speed``, reaching it at ``t_end`` at
    full speed), every :data:`KNOT_PERIOD_S`."""
    duration, decel = _stop_duration(speed, t_end - times[-1], decel)
    t_brake = t_end - 0.5 * duration  # full speed until here; at rest at t_brake + duration
    unit = np.array([math.cos(heading), math.sin(heading)])
    for tau in np.linspace(0.0, duration, max(2, int(math.ceil(duration / KNOT_PERIOD_S)) + 1)):
        left = 0.5 * decel * (duration - tau) ** 2  # distance still to go
        times.append(t_brake + tau)
        qs.append((end[0] - left * unit[0], end[1] - left * unit[1], heading))


def position_at(t: np.ndarray, q: np.ndarray, time_s) -> np.ndarray:
    """Linear interpolation of the knots at ``time_s`` (held at the ends): (3,) or (3, M)."""
    time_s = np.asarray(time_s, dtype=float)
    out = np.stack([np.interp(time_s, t, q[k]) for k in range(q.shape[0])])
    return out

def path_duration(waypoints_m, speed_mps: float, start_time_s: float = 0.0,
                  stop_decel_mps2: float = 0.0) -> float:
    """Time [s] at which the walk ends (with a stop at ``stop_decel_mps2`` that has room)."""
    w = np.asarray(waypoints_m, dtype=float).reshape(-1, 2)
    end = start_time_s + float(np.sum(np.linalg.norm(np.diff(w, axis=0), axis=1))) / speed_mps
    return end + (0.5 * speed_mps / stop_decel_mps2 if stop_decel_mps2 > 0.0 else 0.0)

def sample_velocities(t: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Velocities (N, 2) [m/s] at timed samples for a C1 cubic Hermite spline through them.

    Interior samples take the three-point (Bessel) slope, the derivative at ``t_k`` of the
    parabola through samples k-1, k, k+1: ``(h_k s_{k-1} + h_{k-1} s_k) / (h_{k-1} + h_k)``
    with segment durations ``h`` and secant velocities ``s``. It is rotation invariant (unlike
    a per-coordinate shape-preserving cubic, which stops the body at every axis-aligned
    corner) and exact on uniformly accelerated motion. The velocity is zero at the first and
    last sample (the body stands before and after the samples, so the walk stays C1) and at
    both ends of a standing segment (two samples closer than :data:`STANDING_TOLERANCE_M`),
    so the cubic is constant between them: no overshoot into or out of a stop.
    """
    h = np.diff(t)  # [s]
    d = np.diff(xy, axis=0)  # [m]
    s = d / h[:, None]  # [m/s]
    v = np.zeros_like(xy)
    v[1:-1] = (h[1:, None] * s[:-1] + h[:-1, None] * s[1:]) / (h[:-1] + h[1:])[:, None]
    standing = np.linalg.norm(d, axis=1) < STANDING_TOLERANCE_M
    v[:-1][standing] = 0.0
    v[1:][standing] = 0.0
    v[0] = v[-1] = 0.0
    return v


def hermite_samples(t: np.ndarray, xy: np.ndarray, v: np.ndarray,
                    knot_period_s: float = KNOT_PERIOD_S):
    """The cubic Hermite spline through ``(t, xy)`` with velocities ``v``, sampled at every
    sample time and in between at most ``knot_period_s`` apart.

    Returns:
        (tau, p, pdot): times (K,) [s], positions (K, 2) [m], velocities (K, 2) [m/s]; the
        samples themselves are among them, exactly.
    """
    taus, ps, vs = [], [], []
    for k in range(len(t) - 1):
        h = t[k + 1] - t[k]
        n = max(1, math.ceil(h / knot_period_s - 1e-9))
        u = (np.arange(n) / n)[:, None]  # [0, 1): the next segment starts at 1
        h00, h10 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u
        h01, h11 = -2 * u**3 + 3 * u**2, u**3 - u**2
        ps.append(h00 * xy[k] + h10 * h * v[k] + h01 * xy[k + 1] + h11 * h * v[k + 1])
        d00, d10 = (6 * u**2 - 6 * u) / h, 3 * u**2 - 4 * u + 1
        d01, d11 = (-6 * u**2 + 6 * u) / h, 3 * u**2 - 2 * u
        vs.append(d00 * xy[k] + d10 * v[k] + d01 * xy[k + 1] + d11 * v[k + 1])
        taus.append(t[k] + h * u[:, 0])
    taus.append(t[-1:])
    ps.append(xy[-1:])
    vs.append(v[-1:])
    return np.concatenate(taus), np.concatenate(ps), np.concatenate(vs)


def first_heading(t: np.ndarray, xy: np.ndarray) -> float:
    """Heading [rad] of the first motion faster than :data:`HEADING_MIN_SPEED_MPS` on the
    spline through timed samples (0 if the body never moves that fast): where a person on
    ``samples_txy`` faces at the start, and where an imported scene's robot faces."""
    t, xy = np.asarray(t, dtype=float), np.asarray(xy, dtype=float)
    _, _, pdot = hermite_samples(t, xy, sample_velocities(t, xy))
    return _first_heading(pdot)


def _first_heading(pdot: np.ndarray) -> float:
    moving = np.flatnonzero(np.linalg.norm(pdot, axis=1) >= HEADING_MIN_SPEED_MPS)
    if len(moving) == 0:
        return 0.0
    vx, vy = pdot[moving[0]]
    return math.atan2(vy, vx)


def timed_knots(samples_txy, *, max_turn_rate_radps: float, lead_s: float = 0.0,
                knot_period_s: float = KNOT_PERIOD_S) -> tuple[np.ndarray, np.ndarray]:
    """Times ``t`` (K,) and joint positions ``q`` (3, K) of a walk through timed samples.

    Position: the C1 cubic Hermite spline through the samples with the velocities of
    :func:`sample_velocities` (zero at the ends and at stops), sampled every sample time and
    at most ``knot_period_s`` apart in between (knots for a first-order hold).
    Before the first sample's time the body stands there; after the last it stands there.

    Heading: the direction of the spline's velocity where it is at least
    :data:`HEADING_MIN_SPEED_MPS`, else the heading held; the body turns towards it at most
    ``max_turn_rate_radps`` (so it lags a sharp turn by angle / rate), and faces its first
    direction of motion from the start (:func:`first_heading`).

    Args:
        samples_txy: (N, 3) rows ``[t_s, x_m, y_m]``, N >= 2, times >= 0 and strictly
            increasing.
        max_turn_rate_radps: top yaw rate of the body [rad/s] (> 0).
        lead_s: the knots run this much ahead of the samples' clock [s]. A PD-tracked joint of a
            discrete plant lags its desired state by one time step; pass the plant's step and
            the body is at each sample at the sample's time.
        knot_period_s: largest knot spacing [s].

    Returns:
        (t, q): strictly increasing knot times from 0 [s] and positions [m, m, rad].
    """
    samples = np.asarray(samples_txy, dtype=float)
    if samples.ndim != 2 or samples.shape[1] != 3 or len(samples) < 2:
        raise ValueError("samples_txy: a timed path needs at least 2 rows [t_s, x_m, y_m]")
    t, xy = samples[:, 0], samples[:, 1:]
    if not np.all(np.isfinite(samples)) or t[0] < 0 or np.any(np.diff(t) <= 0):
        raise ValueError("samples_txy: times must be finite, >= 0 and strictly increasing")
    if not max_turn_rate_radps > 0:
        raise ValueError(f"max_turn_rate_radps must be > 0, got {max_turn_rate_radps}")
    tau, p, pdot = hermite_samples(t, xy, sample_velocities(t, xy), knot_period_s)
    speed = np.linalg.norm(pdot, axis=1)
    yaw = np.empty(len(tau))
    yaw[0] = _first_heading(pdot)
    for j in range(1, len(tau)):
        if speed[j] >= HEADING_MIN_SPEED_MPS:
            wanted = math.atan2(pdot[j, 1], pdot[j, 0])
            turn = (wanted - yaw[j - 1] + math.pi) % (2 * math.pi) - math.pi
            limit = max_turn_rate_radps * (tau[j] - tau[j - 1])
            yaw[j] = yaw[j - 1] + min(max(turn, -limit), limit)
        else:
            yaw[j] = yaw[j - 1]
    times = tau - lead_s
    q = np.vstack([p.T, yaw])
    if times[0] > 0:  # stands at the first sample until its time
        times, q = np.r_[0.0, times], np.hstack([q[:, :1], q])
    elif times[0] < 0:  # starts part-way: the knots from 0 on, the first one interpolated
        later = times > 0
        q0 = position_at(times, q, 0.0)[:, None]
        times, q = np.r_[0.0, times[later]], np.hstack([q0, q[:, later]])
    return times, q


def path_knots(path, *, lead_s: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Knots of a scene path (a :class:`~follower.scene_spec.PathSpec`): :func:`timed_knots`
    of its ``samples_txy`` (leading by ``lead_s``) if it has them, else :func:`walk_knots` of
    its waypoints (which keep their own timing: ``lead_s`` does not apply)."""
    if path.samples_txy:
        return timed_knots(path.samples_txy, lead_s=lead_s,
                           max_turn_rate_radps=math.radians(path.max_turn_rate_degps))
    return walk_knots(path.waypoints_m, speed_mps=path.speed_mps,
                      start_time_s=path.start_time_s, turn_time_s=path.turn_time_s,
                      stop_decel_mps2=path.stop_decel_mps2)


__all__ = ["walk_knots", "position_at", "path_duration", "segment_headings", "timed_knots",
           "sample_velocities", "hermite_samples", "first_heading", "path_knots",
           "HEADING_MIN_SPEED_MPS", "KNOT_PERIOD_S", "STANDING_TOLERANCE_M"]
