"""Constant-velocity Kalman filter of the target in the world frame (SPEC §3.4).

State ``x = [x_m, y_m, vx_mps, vy_mps]`` of the target in ``W`` (thesis eq. 3.9), measurement
``z = [x_m, y_m]`` of the target in ``W`` (built from range, bearing and the odometry pose by
:mod:`follower.estimation.target_geometry`).

Model
-----
* Transition (constant velocity). The thesis prints
  ``F = [[1,0,1,0],[0,1,0,1],[0,0,dt,0],[0,0,0,dt]]`` (eq. 3.11); that is a typo. The
  constant-velocity model used here is::

      F(dt) = [[1, 0, dt, 0],
               [0, 1, 0, dt],
               [0, 0, 1,  0],
               [0, 0, 0,  1]]

* Process noise: discrete white-noise acceleration (Labbe, "Kalman and Bayesian Filters in
  Python", ch. 7; Bar-Shalom p. 274). Over each prediction interval the acceleration is a
  constant drawn with variance ``sigma_a^2`` per axis, ``G = [dt^2/2, dt]^T``, so per axis
  ``Q_axis = G G^T sigma_a^2 = sigma_a^2 [[dt^4/4, dt^3/2], [dt^3/2, dt^2]]``; ordered
  ``[x, y, vx, vy]`` this equals filterpy's
  ``Q_discrete_white_noise(2, dt, sigma_a^2, block_size=2, order_by_dim=False)``.
* Measurement ``H = [[1,0,0,0],[0,1,0,0]]`` (eqs. 3.13-3.17). ``R`` comes from the camera's
  range/bearing noise carried into ``W`` by the Jacobian of the polar-to-Cartesian map
  (:func:`polar_measurement_covariance`), so it grows with range (the bearing noise becomes a
  lateral position noise ``range * sigma_bearing``).

Update (same algebra as filterpy's ``KalmanFilter.update``, Joseph form for ``P``)::

    y = z - H x              innovation
    S = H P H^T + R          innovation covariance
    K = P H^T S^-1           gain
    x+ = x + K y
    P+ = (I - K H) P (I - K H)^T + K R K^T

All functions are pure (inputs are never modified) and use numpy only.
"""

from __future__ import annotations

import math

import numpy as np

STATE_SIZE = 4
MEASUREMENT_SIZE = 2

#: Measurement matrix: the filter observes the target's world position.
H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])


def transition_matrix(dt_s: float) -> np.ndarray:
    """Constant-velocity transition ``F(dt)`` (the corrected eq. 3.11)."""
    F = np.eye(STATE_SIZE)
    F[0, 2] = dt_s
    F[1, 3] = dt_s
    return F


def process_noise(dt_s: float, acceleration_sigma_mps2: float) -> np.ndarray:
    """Discrete white-noise acceleration ``Q(dt)`` for state order ``[x, y, vx, vy]``.

    ``sigma_a^2 * [[dt^4/4, dt^3/2], [dt^3/2, dt^2]]`` per axis, axes uncorrelated.
    """
    var = acceleration_sigma_mps2**2
    q_pp = 0.25 * dt_s**4 * var  # [m^2]
    q_pv = 0.5 * dt_s**3 * var  # [m^2/s]
    q_vv = dt_s**2 * var  # [m^2/s^2]
    return np.array(
        [
            [q_pp, 0.0, q_pv, 0.0],
            [0.0, q_pp, 0.0, q_pv],
            [q_pv, 0.0, q_vv, 0.0],
            [0.0, q_pv, 0.0, q_vv],
        ]
    )


def polar_measurement_covariance(
    range_m: float,
    direction_rad: float,
    range_sigma_m: float,
    bearing_sigma_rad: float,
) -> np.ndarray:
    """World-frame covariance ``R`` of a point measured in polar coordinates.

    The point is ``p = c + range * [cos(theta), sin(theta)]`` with ``theta`` its direction in
    ``W`` (robot heading + bearing). With ``J = d p / d(range, theta)``::

        J = [[cos(theta), -range sin(theta)],
             [sin(theta),  range cos(theta)]]
        R = J diag(sigma_range^2, sigma_bearing^2) J^T

    i.e. ``sigma_range`` along the line of sight and ``range * sigma_bearing`` across it.
    """
    c, s = math.cos(direction_rad), math.sin(direction_rad)
    J = np.array([[c, -range_m * s], [s, range_m * c]])
    return J @ np.diag([range_sigma_m**2, bearing_sigma_rad**2]) @ J.T


def predict(
    x: np.ndarray, P: np.ndarray, dt_s: float, acceleration_sigma_mps2: float
) -> tuple[np.ndarray, np.ndarray]:
    """Prediction step: ``x = F x``, ``P = F P F^T + Q`` (returns new arrays)."""
    if dt_s == 0.0:
        return np.array(x, dtype=float), np.array(P, dtype=float)
    F = transition_matrix(dt_s)
    Q = process_noise(dt_s, acceleration_sigma_mps2)
    return F @ x, F @ P @ F.T + Q


def innovation(
    x: np.ndarray, P: np.ndarray, z: np.ndarray, R: np.ndarray, h: np.ndarray = H
) -> tuple[np.ndarray, np.ndarray]:
    """Innovation ``y = z - h x`` and its covariance ``S = h P h^T + R`` (``h``: the
    position measurement :data:`H` unless given)."""
    y = np.asarray(z, dtype=float) - h @ x
    S = h @ P @ h.T + R
    return y, S


def mahalanobis_squared(y: np.ndarray, S: np.ndarray) -> float:
    """Squared Mahalanobis distance ``y^T S^-1 y`` (chi-square with 2 dof if consistent)."""
    return float(y @ np.linalg.solve(S, y))


def update(
    x: np.ndarray, P: np.ndarray, z: np.ndarray, R: np.ndarray, h: np.ndarray = H
) -> tuple[np.ndarray, np.ndarray]:
    """Measurement update with ``h`` (:data:`H`, the position, unless given; e.g. ``I`` for
    position and velocity); Joseph form; returns new arrays."""
    y, S = innovation(x, P, z, R, h)
    PHt = P @ h.T
    # K = P H^T S^-1, computed as (S^-1 H P^T)^T = solve(S, H P)^T since S and P are symmetric.
    K = np.linalg.solve(S, PHt.T).T
    x_new = x + K @ y
    I_KH = np.eye(STATE_SIZE) - K @ h
    P_new = I_KH @ P @ I_KH.T + K @ R @ K.T
    return x_new, 0.5 * (P_new + P_new.T)
