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

Signal layouts (vector ports; the ``*_SIZE`` constants below)
-------------------------------------------------------------
* ``pose_estimate`` / poses: ``[x_m, y_m, heading_rad]`` of ``B`` in ``W``
  (:data:`POSE_SIZE`).
* ``measurement`` (marker detector -> tracker): ``[valid, range_m, bearing_rad, stamp_s]``,
  see :data:`MEASUREMENT_SIZE`. ``range_m`` is the horizontal distance from the camera's
  optical centre to the marker centre, ``bearing_rad`` as above, seen from the camera.
  ``valid`` is 1.0 for a fresh detection of the target marker in the frame taken at
  ``stamp_s``, else 0.0 (range and bearing are then NaN-free zeros and must be ignored).
* ``corners``: ``[x0_px, y0_px, ..., x3_px, y3_px]`` of the detected black square in image
  pixels (top-left, top-right, bottom-right, bottom-left of the printed marker; see
  :mod:`follower.perception.detection`), :data:`CORNERS_SIZE`.
* ``target_estimate``: ``[x_m, y_m, vx_mps, vy_mps]`` of the target in ``W``
  (:data:`TARGET_ESTIMATE_SIZE`); ``target_covariance`` its 4x4 covariance, row-major
  (16 values) [m^2, m^2/s, m^2/s^2].
* ``track_status``: ``[status]``, a :class:`TrackStatus` value as a float
  (:data:`TRACK_STATUS_SIZE`).
* ``target_distance_bearing`` (tracker -> controller): ``[distance_m, bearing_rad]``, the
  forward distance ``d = |r| cos(phi)`` (SPEC eq. 3.21) and the bearing ``phi`` of the target
  from the robot (eq. 3.20, positive to the left), :data:`DISTANCE_BEARING_SIZE`.
* ``velocity_command`` / ``applied_velocity``: ``[v_mps, omega_radps]`` of ``B``
  (:data:`VELOCITY_COMMAND_SIZE`).
* ``wheel_angles``: ``[q_left_rad, q_right_rad]``, the wheel joint angles (the encoders),
  :data:`WHEEL_ANGLES_SIZE`.
* ``desired_state`` (drive -> plant): ``[q_left_rad, q_right_rad, w_left_radps,
  w_right_radps]``, :data:`DESIRED_WHEEL_STATE_SIZE`.
* One-number ports (``marker_id``, ``score``, ``detect_time_s``, ``steering_direction``,
  ``free_way``, ``speed_factor``): ``[value]``, :data:`SCALAR_SIZE`.
"""

from __future__ import annotations

import enum
import math

import numpy as np

MEASUREMENT_SIZE = 4
MEAS_VALID, MEAS_RANGE, MEAS_BEARING, MEAS_STAMP = range(MEASUREMENT_SIZE)

POSE_SIZE = 3
TARGET_ESTIMATE_SIZE = 4
CORNERS_SIZE = 8
TRACK_STATUS_SIZE = 1
DISTANCE_BEARING_SIZE = 2
VELOCITY_COMMAND_SIZE = 2
WHEEL_ANGLES_SIZE = 2
DESIRED_WHEEL_STATE_SIZE = 2 * WHEEL_ANGLES_SIZE
SCALAR_SIZE = 1


class TrackStatus(enum.IntEnum):
    """Status of the target track; ``track_status`` carries ``float(status)``.

    The numeric values are part of the output contract (recordings store them).
    """

    WAITING = 0  #: no detection yet; estimate keeps the robot still
    TRACKING = 1  #: a measurement was accepted at this step
    COASTING = 2  #: predicting only (marker unseen or gated out)
    LOST = 3  #: coasted too long / too uncertain; re-acquire anywhere


class UpdateSource(enum.IntEnum):
    """What updated the target track at a step; ``track_update_source`` carries it."""

    NONE = 0  #: nothing (predicted only)
    MARKER = 1  #: the marker detector's measurement
    LIDAR = 2  #: the lidar's person candidate near the prediction (marker unseen)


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
