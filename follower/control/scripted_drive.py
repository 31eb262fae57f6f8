"""A scripted (v, omega) profile: piecewise-constant segments, then stop (pure maths)."""

import numpy as np


def drive_knots(segments) -> tuple[np.ndarray, np.ndarray]:
    """Break times (K,) and values (2, K) of a zero-order-hold (v, omega) profile.

    Args:
        segments: objects with ``duration_s``, ``v_mps`` and ``omega_radps`` (e.g.
            :class:`follower.scene.DriveSegment`), driven one after the other from t = 0.

    Returns:
        (t, u) for ``PiecewisePolynomial.ZeroOrderHold``: value ``u[:, k]`` holds on
        [t[k], t[k+1]); after the script a (0, 0) segment of 1 s: the robot stops when the
        script ends (a ZOH trajectory holds its last *segment* beyond its end, so the stop
        needs a segment of its own, not just a final knot).
    """
    times, values = [0.0], []
    for seg in segments:
        values.append((seg.v_mps, seg.omega_radps))
        times.append(times[-1] + seg.duration_s)
    values += [(0.0, 0.0), (0.0, 0.0)]
    times.append(times[-1] + 1.0)
    return np.asarray(times), np.asarray(values, dtype=float).T

