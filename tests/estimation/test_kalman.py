"""The pure constant-velocity Kalman filter, cross-checked against filterpy."""

import math

import numpy as np
import pytest
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter

from follower.estimation import kalman


def test_transition_matrix_is_the_corrected_constant_velocity_model():
    dt = 0.1
    F = kalman.transition_matrix(dt)
    x = np.array([1.0, -2.0, 0.5, 3.0])
    # Closed form: position += velocity * dt, velocity unchanged (not the thesis's eq. 3.11).
    np.testing.assert_allclose(F @ x, [1.0 + 0.05, -2.0 + 0.3, 0.5, 3.0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(
        kalman.transition_matrix(0.2), kalman.transition_matrix(0.1) @ F, rtol=0, atol=1e-15
    )


@pytest.mark.parametrize("dt", [0.01, 0.1, 0.25])
def test_process_noise_matches_filterpy_discrete_white_noise(dt):
    sigma_a = 0.7
    expected = Q_discrete_white_noise(
        dim=2, dt=dt, var=sigma_a**2, block_size=2, order_by_dim=False
    )
    np.testing.assert_allclose(kalman.process_noise(dt, sigma_a), expected, rtol=1e-14, atol=0)


def test_polar_covariance_has_range_and_cross_range_axes():
    r, theta, s_r, s_b = 3.0, 0.6, 0.05, 0.01
    R = kalman.polar_measurement_covariance(r, theta, s_r, s_b)
    los = np.array([math.cos(theta), math.sin(theta)])
    across = np.array([-math.sin(theta), math.cos(theta)])
    np.testing.assert_allclose(los @ R @ los, s_r**2, rtol=1e-12)
    np.testing.assert_allclose(across @ R @ across, (r * s_b) ** 2, rtol=1e-12)
    np.testing.assert_allclose(los @ R @ across, 0.0, atol=1e-15)
    # Grows with range: the cross-range standard deviation is r * sigma_bearing.
    R_far = kalman.polar_measurement_covariance(2 * r, theta, s_r, s_b)
    np.testing.assert_allclose(across @ R_far @ across, 4 * (r * s_b) ** 2, rtol=1e-12)


def test_polar_covariance_matches_monte_carlo():
    rng = np.random.default_rng(7)
    r, theta, s_r, s_b = 2.0, -2.5, 0.04, 0.02
    n = 200_000
    rr = r + s_r * rng.standard_normal(n)
    tt = theta + s_b * rng.standard_normal(n)
    pts = np.column_stack([rr * np.cos(tt), rr * np.sin(tt)])
    sample = np.cov(pts.T)
    R = kalman.polar_measurement_covariance(r, theta, s_r, s_b)
    # Linearisation error is O(s_b^2) relative; sampling error ~ 1/sqrt(n).
    np.testing.assert_allclose(sample, R, rtol=0, atol=0.02 * np.max(np.abs(R)))


def test_update_is_the_closed_form_for_a_diagonal_case():
    # Scalar per axis: K = P / (P + R), x+ = x + K (z - x), P+ = P R / (P + R).
    x = np.array([1.0, 2.0, 0.0, 0.0])
    P = np.diag([0.04, 0.09, 1.0, 1.0])
    R = np.diag([0.01, 0.01])
    z = np.array([1.5, 1.0])
    x_new, P_new = kalman.update(x, P, z, R)
    k = np.array([0.04 / 0.05, 0.09 / 0.10])
    np.testing.assert_allclose(x_new, [1.0 + k[0] * 0.5, 2.0 - k[1] * 1.0, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(
        P_new, np.diag([0.04 * 0.01 / 0.05, 0.09 * 0.01 / 0.10, 1.0, 1.0]), atol=1e-15
    )
    y, S = kalman.innovation(x, P, z, R)
    np.testing.assert_allclose(
        kalman.mahalanobis_squared(y, S), 0.5**2 / 0.05 + 1.0**2 / 0.10, rtol=1e-12
    )


def test_functions_do_not_modify_their_inputs():
    x = np.array([1.0, 2.0, 0.3, -0.1])
    P = np.eye(4) * 0.5
    x0, P0 = x.copy(), P.copy()
    kalman.predict(x, P, 0.1, 1.0)
    kalman.update(x, P, np.array([1.1, 2.1]), np.eye(2) * 0.01)
    np.testing.assert_array_equal(x, x0)
    np.testing.assert_array_equal(P, P0)


def test_matches_filterpy_on_a_seeded_sequence_with_dropouts():
    rng = np.random.default_rng(2024)
    dt, sigma_a, n_steps = 0.1, 0.7, 400
    x = np.array([2.0, 0.5, 0.0, 0.0])
    P = np.diag([0.05, 0.05, 1.0, 1.0])

    ref = KalmanFilter(dim_x=4, dim_z=2)
    ref.x = x.copy()
    ref.P = P.copy()
    ref.F = kalman.transition_matrix(dt)
    ref.H = kalman.H.copy()
    ref.Q = Q_discrete_white_noise(dim=2, dt=dt, var=sigma_a**2, block_size=2, order_by_dim=False)

    truth = np.array([2.0, 0.5])
    velocity = np.array([1.0, 0.2])
    worst_x = worst_P = 0.0
    n_updates = 0
    for k in range(n_steps):
        velocity = velocity + rng.normal(0.0, 0.1, 2)
        truth = truth + velocity * dt
        x, P = kalman.predict(x, P, dt, sigma_a)
        ref.predict()
        dropped = rng.random() < 0.3 or 150 <= k < 170  # random dropouts + a 2 s gap
        if not dropped:
            r = float(np.hypot(*truth))
            R = kalman.polar_measurement_covariance(r, math.atan2(truth[1], truth[0]), 0.05, 0.01)
            z = rng.multivariate_normal(truth, R)
            x, P = kalman.update(x, P, z, R)
            ref.update(z, R=R)
            n_updates += 1
        worst_x = max(worst_x, float(np.max(np.abs(x - ref.x.ravel()))))
        worst_P = max(worst_P, float(np.max(np.abs(P - ref.P))))
    assert 200 < n_updates < 300
    assert worst_x <= 1e-9, worst_x
    assert worst_P <= 1e-9, worst_P
