"""Target geometry: camera measurement <-> world position, and the controller's (d, phi).

Sign convention (the one of :mod:`follower.conventions`, used throughout): a bearing is
measured counter-clockwise from the forward axis, **positive to the left**,
``phi = atan2(y_B, x_B)``. A marker left of the camera's optical axis therefore has
``phi > 0`` in the detector (``phi = atan2(c_x - u, f_x)``), in the measurement fed to the
tracker and in the tracker's ``target_distance_bearing`` output read by the controller.

Camera: the optical centre sits at ``camera_offset_m = (x_c, y_c)`` in ``B`` and looks along
``+x_B``, so a measurement ``(range, phi)`` (horizontal range from the optical centre, bearing
from the optical axis) points in the world direction ``theta = h + phi``.

Equations (thesis §3.4, with the sign of eq. 3.20 fixed to the convention above)::

    c_W   = p_WB + R(h) [x_c, y_c]                       camera centre in W
    p_WT  = c_W + range [cos(h + phi), sin(h + phi)]     measurement -> world
    x_t = x - x_r,  y_t = y - y_r                        (3.18-3.19)
    phi = wrap(atan2(y_t, x_t) - h)                      (3.20; thesis has h - atan2)
    d   = sqrt(x_t^2 + y_t^2) cos(phi)                   (3.21)

``d`` and ``phi`` of eqs. 3.20-3.21 are taken from the base frame origin (axle midpoint), as
in the thesis; ``d`` is the target's distance along the robot's forward axis.

All functions are pure, numpy only. Poses are ``[x_m, y_m, heading_rad]`` of ``B`` in ``W``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from follower.conventions import rotation_2d, wrap_angle


def camera_position_in_world(pose: Sequence[float], camera_offset_m: Sequence[float]) -> np.ndarray:
    """``c_W = p_WB + R(h) [x_c, y_c]``: the camera's optical centre in ``W`` [m]."""
    x_r, y_r, h = (float(v) for v in pose)
    return np.array([x_r, y_r]) + rotation_2d(h) @ np.asarray(camera_offset_m, dtype=float)


def measurement_to_world(
    range_m: float,
    bearing_rad: float,
    pose: Sequence[float],
    camera_offset_m: Sequence[float],
) -> np.ndarray:
    """Target position ``[x, y]`` in ``W`` from a camera range/bearing and the robot pose."""
    theta = float(pose[2]) + bearing_rad
    c_W = camera_position_in_world(pose, camera_offset_m)
    return c_W + range_m * np.array([math.cos(theta), math.sin(theta)])


def world_to_measurement(
    target_xy: Sequence[float],
    pose: Sequence[float],
    camera_offset_m: Sequence[float],
) -> tuple[float, float]:
    """Inverse of :func:`measurement_to_world`: ``(range_m, bearing_rad)`` seen by the camera."""
    delta = np.asarray(target_xy[:2], dtype=float) - camera_position_in_world(
        pose, camera_offset_m
    )
    range_m = float(math.hypot(delta[0], delta[1]))
    bearing_rad = wrap_angle(math.atan2(delta[1], delta[0]) - float(pose[2]))
    return range_m, bearing_rad


def target_distance_bearing(
    target_xy: Sequence[float], pose: Sequence[float]
) -> tuple[float, float]:
    """The controller's input ``(d_m, phi_rad)`` from eqs. 3.18-3.21 (sign fixed, see module).

    ``phi = wrap(atan2(y_t, x_t) - h)``, positive when the target is left of the robot;
    ``d = sqrt(x_t^2 + y_t^2) cos(phi)``, measured from the base origin.
    """
    x_t = float(target_xy[0]) - float(pose[0])
    y_t = float(target_xy[1]) - float(pose[1])
    phi = wrap_angle(math.atan2(y_t, x_t) - float(pose[2]))
    d = math.hypot(x_t, y_t) * math.cos(phi)
    return d, phi


def point_ahead(pose: Sequence[float], distance_m: float) -> np.ndarray:
    """The point ``distance_m`` straight ahead of the base origin, in ``W``.

    A target estimate placed here gives the controller ``d = distance_m`` and ``phi = 0``.
    """
    h = float(pose[2])
    return np.array([float(pose[0]), float(pose[1])]) + distance_m * np.array(
        [math.cos(h), math.sin(h)]
    )


def interpolate_pose(
    time_s: float,
    time_a_s: float,
    pose_a: Sequence[float],
    time_b_s: float,
    pose_b: Sequence[float],
) -> np.ndarray:
    """Pose at ``time_s`` by linear interpolation between two stamped poses (heading wrapped).

    Clamped to the nearer pose outside ``[time_a_s, time_b_s]``.
    """
    pose_a = np.asarray(pose_a, dtype=float)
    pose_b = np.asarray(pose_b, dtype=float)
    span = time_b_s - time_a_s
    if not span > 0.0 or not math.isfinite(span):
        return pose_b.copy()
    s = min(max((time_s - time_a_s) / span, 0.0), 1.0)
    xy = (1.0 - s) * pose_a[:2] + s * pose_b[:2]
    h = wrap_angle(pose_a[2] + s * wrap_angle(pose_b[2] - pose_a[2]))
    return np.array([xy[0], xy[1], h])
