"""The IMM of two constant-velocity models: the mode chain in closed form, the algebra against
filterpy's IMMEstimator, and what it is for (a stop seen sooner, a walk kept smooth)."""

import numpy as np
import pytest
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import IMMEstimator, KalmanFilter
from hypothesis import given, settings
from hypothesis import strategies as st

from follower.estimation import imm, kalman

DT = 0.1
SIGMAS = (0.7, 3.0)
SOJOURN = (5.0, 1.0)
R = np.diag([0.03**2, 0.03**2])


@given(dt1=st.floats(0.0, 2.0), dt2=st.floats(0.0, 2.0), tau0=st.floats(0.1, 20.0),
       tau1=st.floats(0.1, 20.0))
@settings(max_examples=60, deadline=None)
def test_the_mode_chain_is_a_markov_semigroup(dt1, dt2, tau0, tau1):
    P1, P2 = imm.transition(dt1, (tau0, tau1)), imm.transition(dt2, (tau0, tau1))
    np.testing.assert_allclose(P1.sum(axis=1), 1.0, atol=1e-12)
    assert np.all(P1 >= 0.0)
    np.testing.assert_allclose(P1 @ P2, imm.transition(dt1 + dt2, (tau0, tau1)), atol=1e-12)
    # The stationary distribution [lambda_1, lambda_0] / s is kept.
    stationary = np.array([1.0 / tau1, 1.0 / tau0]) / (1.0 / tau0 + 1.0 / tau1)
    np.testing.assert_allclose(stationary @ P1, stationary, atol=1e-12)


def test_the_mode_chain_for_a_short_step_is_the_rates_times_dt():
    P = imm.transition(1e-4, SOJOURN)
    np.testing.assert_allclose(imm.transition(0.0, SOJOURN), np.eye(2), atol=1e-15)
    np.testing.assert_allclose(P[0, 1], 1e-4 / SOJOURN[0], rtol=1e-3)
    np.testing.assert_allclose(P[1, 0], 1e-4 / SOJOURN[1], rtol=1e-3)


def walk_then_stop(t):
    """1.2 m/s along x, braking at 1.2 m/s^2 from t = 4 s to a stand at t = 5 s."""
    if t < 4.0:
        return np.array([1.2 * t, 0.3])
    tb = min(t - 4.0, 1.0)
    return np.array([4.8 + 1.2 * tb - 0.6 * tb**2, 0.3])


def speed_of(t):
    return 1.2 if t < 4.0 else max(0.0, 1.2 - 1.2 * (t - 4.0))


def measurements(seed, steps=100):
    rng = np.random.default_rng(seed)
    return [walk_then_stop(k * DT) + rng.normal(0.0, 0.03, 2) for k in range(steps)]


def start(z0):
    mean = np.array([z0[0], z0[1], 1.2, 0.0])
    cov = np.diag([R[0, 0], R[1, 1], 0.2**2, 0.2**2])
    return mean, cov


def test_the_algebra_is_filterpys_imm_estimator():
    zs = measurements(3)
    mean, cov = start(zs[0])
    filters = []
    for sigma in SIGMAS:
        f = KalmanFilter(dim_x=4, dim_z=2)
        f.x, f.P = mean.copy(), cov.copy()
        f.F, f.H, f.R = kalman.transition_matrix(DT), kalman.H.copy(), R.copy()
        f.Q = Q_discrete_white_noise(dim=2, dt=DT, var=sigma**2, block_size=2,
                                     order_by_dim=False)
        filters.append(f)
    ref = IMMEstimator(filters, np.array([0.5, 0.5]), imm.transition(DT, SOJOURN))
    means, covs, probs = np.tile(mean, (2, 1)), np.tile(cov, (2, 1, 1)), np.full(2, 0.5)
    worst = 0.0
    for z in zs[1:]:
        ref.predict()
        ref.update(z)
        means, covs, probs = imm.predict(means, covs, probs, DT, SIGMAS, SOJOURN)
        means, covs, probs = imm.update(means, covs, probs, z, R)
        x, P = imm.combine(means, covs, probs)
        worst = max(worst, np.max(np.abs(x - ref.x)), np.max(np.abs(P - ref.P)),
                    np.max(np.abs(probs - ref.mu)))
    assert worst < 1e-9, worst


def test_with_equal_models_it_is_the_plain_filter():
    zs = measurements(4, steps=60)
    mean, cov = start(zs[0])
    means, covs, probs = np.tile(mean, (2, 1)), np.tile(cov, (2, 1, 1)), np.array([0.3, 0.7])
    x, P = mean, cov
    for z in zs[1:]:
        means, covs, probs = imm.predict(means, covs, probs, DT, (1.0, 1.0), SOJOURN)
        means, covs, probs = imm.update(means, covs, probs, z, R)
        x, P = kalman.predict(x, P, DT, 1.0)
        x, P = kalman.update(x, P, z, R)
    combined = imm.combine(means, covs, probs)
    np.testing.assert_allclose(combined[0], x, atol=1e-10)
    np.testing.assert_allclose(combined[1], P, atol=1e-10)


def run_filter(zs, kind):
    """Speed estimates over the walk and stop: 'walking', 'manoeuvring' (one model each) or
    'imm'."""
    mean, cov = start(zs[0])
    means, covs, probs = np.tile(mean, (2, 1)), np.tile(cov, (2, 1, 1)), np.full(2, 0.5)
    speeds, manoeuvring = [np.hypot(*mean[2:])], [0.5]
    for z in zs[1:]:
        if kind == "imm":
            means, covs, probs = imm.predict(means, covs, probs, DT, SIGMAS, SOJOURN)
            means, covs, probs = imm.update(means, covs, probs, z, R)
            x, _ = imm.combine(means, covs, probs)
        else:
            sigma = SIGMAS[0] if kind == "walking" else SIGMAS[1]
            mean, cov = kalman.predict(mean, cov, DT, sigma)
            mean, cov = kalman.update(mean, cov, z, R)
            x = mean
        speeds.append(float(np.hypot(*x[2:])))
        manoeuvring.append(float(probs[1]))
    return np.array(speeds), np.array(manoeuvring)


@pytest.mark.parametrize("seed", [5, 6, 7])
def test_it_sees_a_stop_like_the_manoeuvring_model_and_walks_like_the_walking_one(seed):
    zs = measurements(seed)
    t = np.arange(len(zs)) * DT
    truth = np.array([speed_of(x) for x in t])
    results = {kind: run_filter(zs, kind) for kind in ("walking", "manoeuvring", "imm")}

    def lag_at(kind, level=0.6):
        """How long after the truth the speed estimate falls below ``level``."""
        speeds = results[kind][0]
        return t[np.argmax((speeds < level) & (t > 4.0))] - t[np.argmax(truth < level)]

    def walking_noise(kind):
        steady = (t > 2.0) & (t < 4.0)
        return float(np.sqrt(np.mean((results[kind][0][steady] - truth[steady]) ** 2)))

    # The walking model alone is ~0.25 s late, the IMM within 0.15 s like the manoeuvring one.
    assert lag_at("walking") >= 0.2
    assert lag_at("imm") <= 0.15
    assert lag_at("imm") < lag_at("walking")
    # On the steady walk the IMM's speed is as smooth as the walking model's (within 30 %),
    # the manoeuvring model's is noisier.
    assert walking_noise("imm") <= 1.3 * walking_noise("walking")
    assert walking_noise("manoeuvring") > 1.3 * walking_noise("walking")
    # The mode probability says so: manoeuvring during the stop, walking before it.
    manoeuvring = results["imm"][1]
    before = np.median(manoeuvring[(t > 2.0) & (t < 4.0)])
    assert before < 0.1
    assert np.max(manoeuvring[(t > 4.0) & (t < 5.2)]) > max(0.3, 5.0 * before)
