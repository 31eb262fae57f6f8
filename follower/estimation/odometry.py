"""Wheel odometry of a differential-drive robot (SPEC §5.3, eq. 5.1), pure maths.

From the wheel angle increments dL, dR [rad] over one step, wheel radius r_k and half track
r_r, the travelled distance and heading change are::

    ds = (dR + dL) r_k / 2          dh = (dR - dL) r_k / (2 r_r)

The thesis integrates with the heading at the start of the step (``"euler"``, eq. 5.1)::

    x += ds cos h,  y += ds sin h,  h += dh

``"midpoint"`` uses h + dh/2; ``"arc"`` is exact for a constant-curvature step::

    x += ds sinc(dh/2) cos(h + dh/2),  y += ds sinc(dh/2) sin(h + dh/2)

Frame: ``W`` of :mod:`follower.conventions` (origin and +x at the robot's start pose).
Odometry only sees the wheels: when they slip, it drifts, as a real robot's does.
"""

from dataclasses import dataclass

import numpy as np

from follower.conventions import wrap_angle

INTEGRATION_METHODS = ("euler", "midpoint", "arc")


@dataclass(kw_only=True)
class OdometryParams:
    """Parameters of :class:`Odometry`.

    Attributes:
        wheel_radius_m: r_k (the model's 0.10 m; set it wrong to study calibration error).
        half_track_m: r_r, half the wheel separation.
        period_s: encoder sampling period.
        integration: ``"euler"`` (thesis eq. 5.1), ``"midpoint"`` or ``"arc"`` (exact for
            constant curvature over a step; the default).
    """

    wheel_radius_m: float = 0.10
    half_track_m: float = 0.20
    period_s: float = 0.01
    integration: str = "arc"

    def validate(self) -> None:
        for name in ("wheel_radius_m", "half_track_m", "period_s"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"OdometryParams.{name} must be > 0, got {value}")
        if self.integration not in INTEGRATION_METHODS:
            raise ValueError(
                f"OdometryParams.integration must be one of {INTEGRATION_METHODS}, "
                f"got {self.integration!r}")


def odometry_step(pose, d_left_rad: float, d_right_rad: float,
                  params: OdometryParams) -> np.ndarray:
    """The pose [x, y, h] after wheel increments (dL, dR) [rad]; h wrapped to (-pi, pi]."""
    x, y, h = (float(v) for v in pose)
    ds = (d_right_rad + d_left_rad) * params.wheel_radius_m / 2.0  # [m]
    dh = (d_right_rad - d_left_rad) * params.wheel_radius_m / (2.0 * params.half_track_m)
    if params.integration == "euler":
        heading, scale = h, 1.0
    elif params.integration == "midpoint":
        heading, scale = h + dh / 2.0, 1.0
    else:
        heading, scale = h + dh / 2.0, float(np.sinc(dh / 2.0 / np.pi))  # sin(a)/a
    return np.array([x + ds * scale * np.cos(heading), y + ds * scale * np.sin(heading),
                     wrap_angle(h + dh)])


def integrate_odometry(wheel_angles: np.ndarray, params: OdometryParams,
                       start_pose=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Poses (N, 3) from a sequence of wheel angles (N, 2) [rad]; the first pose is ``start``."""
    wheel_angles = np.asarray(wheel_angles, dtype=float)
    poses = np.empty((len(wheel_angles), 3))
    poses[0] = start_pose
    for k in range(1, len(wheel_angles)):
        d = wheel_angles[k] - wheel_angles[k - 1]
        poses[k] = odometry_step(poses[k - 1], d[0], d[1], params)
    return poses
