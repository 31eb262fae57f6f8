"""Interacting multiple model (IMM) filter over two constant-velocity models (pure numpy).

A person walks steadily most of the time and now and then stops, starts or turns. One
constant-velocity filter has one bandwidth: with a small acceleration noise its velocity is
smooth (good for coasting while the marker is hidden) but follows a stop ~0.3 s late; with a
large one it follows the stop but its velocity is noisy. The IMM (Blom and Bar-Shalom 1988;
Bar-Shalom, Li and Kirubarajan, *Estimation with Applications to Tracking and Navigation*,
2001, §11.6.6; the algebra of filterpy's ``IMMEstimator``) runs both, *walking* (model 0,
``sigma_0``) and *manoeuvring* (model 1, ``sigma_1``), and weighs them by how well each
predicted the measurements.

Mode switching is a continuous-time Markov chain: model ``j`` lasts ``tau_j`` seconds on
average (rate ``lambda_j = 1 / tau_j``), so over ``dt`` (``s = lambda_0 + lambda_1``,
``e = exp(-s dt)``)::

    Pi(dt) = 1/s [[lambda_1 + lambda_0 e,  lambda_0 (1 - e)],
                  [lambda_1 (1 - e),       lambda_0 + lambda_1 e]]

(``Pi[i, j]``: from model ``i`` to ``j``; the rows sum to 1.) One cycle:

1. *Mixing* (at each prediction): ``c_j = sum_i Pi_ij mu_i``; ``w_ij = Pi_ij mu_i / c_j``;
   ``x0_j = sum_i w_ij x_i``, ``P0_j = sum_i w_ij (P_i + (x_i - x0_j)(x_i - x0_j)^T)``; then
   each model predicts from ``(x0_j, P0_j)`` with its own noise, and ``mu = c`` (the
   predicted mode probabilities: without a measurement they relax towards the chain's
   stationary ``[lambda_1, lambda_0] / s``).
2. *Update*: each model is updated with the measurement (:func:`kalman.update`), its
   likelihood is ``N(y_j; 0, S_j)``, and ``mu_j <- mu_j N_j / sum_k mu_k N_k``.
3. *Output*: ``x = sum_j mu_j x_j``, ``P = sum_j mu_j (P_j + (x_j - x)(x_j - x)^T)``.

After an update the probabilities and the combined estimate equal filterpy's; after a
prediction filterpy keeps the last posterior ``mu`` for the output, this module the
predicted ``c`` (the difference vanishes at the next update). All functions return new
arrays.
"""

from __future__ import annotations

import math

import numpy as np

from follower.estimation import kalman

MODELS = 2
WALKING, MANOEUVRING = 0, 1
"""The models' indices in ``means``, ``covs`` and ``probs``."""
PROBABILITY_FLOOR = 1e-6
"""No model's probability drops below this (a model at 0 could never come back)."""


def transition(dt_s: float, sojourn_s: tuple[float, float]) -> np.ndarray:
    """``Pi(dt)`` of the two-state chain whose model ``j`` lasts ``sojourn_s[j]`` on average."""
    rate_0, rate_1 = 1.0 / sojourn_s[0], 1.0 / sojourn_s[1]
    total = rate_0 + rate_1
    e = math.exp(-total * dt_s)
    return np.array([[rate_1 + rate_0 * e, rate_0 * (1.0 - e)],
                     [rate_1 * (1.0 - e), rate_0 + rate_1 * e]]) / total


def combine(means: np.ndarray, covs: np.ndarray, probs: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
    """The moment-matched Gaussian ``(x, P)`` of the models weighted by ``probs``."""
    x = probs @ means
    spread = means - x
    P = np.einsum("j,jab->ab", probs, covs) + np.einsum("j,ja,jb->ab", probs, spread, spread)
    return x, 0.5 * (P + P.T)


def predict(means, covs, probs, dt_s: float, sigmas: tuple[float, float],
            sojourn_s: tuple[float, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mixing, then each model's prediction over ``dt_s`` with its acceleration noise."""
    means, covs, probs = (np.array(a, dtype=float) for a in (means, covs, probs))
    if dt_s == 0.0:
        return means, covs, probs
    Pi = transition(dt_s, sojourn_s)
    predicted = probs @ Pi
    weights = Pi * probs[:, None] / predicted[None, :]  # w[i, j]
    new_means, new_covs = np.empty_like(means), np.empty_like(covs)
    for j in range(MODELS):
        x0, P0 = combine(means, covs, weights[:, j])
        new_means[j], new_covs[j] = kalman.predict(x0, P0, dt_s, sigmas[j])
    return new_means, new_covs, _floored(predicted)


def update(means, covs, probs, z, R, h=kalman.H) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each model's update with ``z`` (covariance ``R``, measurement matrix ``h``), and the
    mode probabilities by the models' likelihoods of it."""
    means, covs, probs = (np.array(a, dtype=float) for a in (means, covs, probs))
    log_likelihood = np.empty(MODELS)
    for j in range(MODELS):
        y, S = kalman.innovation(means[j], covs[j], z, R, h)
        _, log_det = np.linalg.slogdet(S)
        log_likelihood[j] = -0.5 * (kalman.mahalanobis_squared(y, S) + log_det
                                    + len(y) * math.log(2.0 * math.pi))
        means[j], covs[j] = kalman.update(means[j], covs[j], z, R, h)
    weighted = np.log(probs) + log_likelihood
    posterior = np.exp(weighted - np.max(weighted))
    return means, covs, _floored(posterior / np.sum(posterior))


def _floored(probs: np.ndarray) -> np.ndarray:
    out = np.maximum(probs, PROBABILITY_FLOOR)
    return out / np.sum(out)
