"""Frames, signs and signal layouts shared by every stage (one convention, stated once).

Frames (SPEC §2.2)
------------------
* ``W`` (world, "odometry frame"): origin at the robot's start pose, +x along its initial
  heading, +y to its left, +z up. The simulator's own world frame is called ``S`` where the
  two differ; ``diagrams`` converts ground truth into ``W`` for evaluation.
* ``B`` (robot body): origin midway between the wheel centres projected on the ground,
  +x forward, +y left, +z up. Heading ``h`` is the yaw of ``B`` in ``W``, counter-clockwise
  positive, wrapped to (-pi, pi].
* ``C`` (camera optical frame, Drake/OpenCV convention): +z along the optical axis, +x to the
  image right, +y to the image bottom.
* ``M`` (marker): centre of the black square, +z out of the printed face (towards a viewer),
  +x to the image right, +y to the image top of the printed marker.

Bearing sign (one convention throughout: detector, tracker, planner, controller)
-------------------------------------------------------------------------------
A bearing ``phi`` is the angle of a point in the robot's (or camera's) horizontal plane,
measured counter-clockwise from the forward axis: ``phi = atan2(y_B, x_B)``.
**Positive = to the left.** In the image, a marker whose centre column ``u`` is left of the
principal point ``c_x`` (``u < c_x``) has ``phi > 0``: ``phi = atan2(c_x - u, f_x)``.
The thesis's eq. 3.8, ``phi = (x_c - x_t) * APP``, has the same sign. The thesis's eq. 3.20,
``phi = h - atan2(y_t, x_t)``, has the opposite sign; here ``phi = wrap(atan2(y_t, x_t) - h)``.
A positive angular velocity ``omega`` turns the robot left, so ``omega = K * phi`` steers
towards the target.

Signal layouts (vector ports)
-----------------------------
* ``pose_estimate`` / poses: ``[x_m, y_m, heading_rad]`` of ``B`` in ``W``.
* ``measurement`` (marker detector -> tracker): ``[valid, range_m, bearing_rad, stamp_s]``,
  see :data:`MEASUREMENT_SIZE`. ``range_m`` is the horizontal distance from the camera's
  optical centre to the marker centre, ``bearing_rad`` as above, seen from the camera.
  ``valid`` is 1.0 for a fresh detection of the target marker in the frame taken at
  ``stamp_s``, else 0.0 (range and bearing are then NaN-free zeros and must be ignored).
* ``target_estimate``: ``[x_m, y_m, vx_mps, vy_mps]`` of the target in ``W``.
* ``velocity_command``: ``[v_mps, omega_radps]`` of ``B``.
"""

from __future__ import annotations

import math

import numpy as np

MEASUREMENT_SIZE = 4
MEAS_VALID, MEAS_RANGE, MEAS_BEARING, MEAS_STAMP = range(MEASUREMENT_SIZE)

POSE_SIZE = 3
TARGET_ESTIMATE_SIZE = 4


def wrap_angle(angle):
    """Wraps an angle [rad] (scalar or array) to (-pi, pi]."""
    wrapped = np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2.0 * np.pi)
    if np.ndim(wrapped) == 0:
        return float(wrapped)
    return wrapped


def rotation_2d(angle: float) -> np.ndarray:
    """2x2 rotation matrix R(angle), counter-clockwise positive."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])
