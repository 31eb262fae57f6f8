"""Statistics of a sweep: rates and quantiles with 95 % intervals (pure numpy).

* a rate (``success``): the Wilson score interval;
* the median and the 95th percentile: the distribution-free interval between two order
  statistics, chosen with the exact binomial distribution so that it covers the true
  quantile with at least 95 % probability (``None`` where n is too small for one side);
* the mean: the percentile bootstrap (2000 resamples, a fixed seed: the same rows give
  the same interval).
"""

import math

import numpy as np

Z95 = 1.959963984540054


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def _binomial_cdf(k: int, n: int, p: float) -> float:
    """P(B <= k) for B ~ Binomial(n, p)."""
    return float(sum(math.comb(n, i) * p**i * (1 - p) ** (n - i) for i in range(0, k + 1)))


def quantile_interval(values, q: float, level: float = 0.95) -> tuple[float | None, float | None]:
    """Order-statistic interval [x_(l), x_(u)] covering the q-quantile with >= ``level``.

    Symmetric in tail probability: the largest l with P(B < l) <= (1 - level) / 2 and the
    smallest u with P(B >= u) <= (1 - level) / 2, B ~ Binomial(n, q) (1-based ranks).
    """
    x = np.sort(np.asarray(values, dtype=float))
    n = len(x)
    alpha = (1 - level) / 2
    lower = upper = None
    for rank in range(n, 0, -1):  # P(B <= rank - 1) <= alpha
        if _binomial_cdf(rank - 1, n, q) <= alpha:
            lower = float(x[rank - 1])
            break
    for rank in range(1, n + 1):  # P(B >= rank) <= alpha
        if 1 - _binomial_cdf(rank - 1, n, q) <= alpha:
            upper = float(x[rank - 1])
            break
    return lower, upper


def bootstrap_mean_interval(values, level: float = 0.95, resamples: int = 2000,
                            seed: int = 0) -> tuple[float, float]:
    x = np.asarray(values, dtype=float)
    if len(x) == 1:
        return (float(x[0]), float(x[0]))
    rng = np.random.default_rng(seed)
    means = rng.choice(x, size=(resamples, len(x)), replace=True).mean(axis=1)
    alpha = (1 - level) / 2
    return (float(np.quantile(means, alpha)), float(np.quantile(means, 1 - alpha)))


def describe(values) -> dict:
    """mean / median / p95 of the finite values, each with its 95 % interval, and n."""
    x = np.asarray([v for v in values if v is not None and np.isfinite(v)], dtype=float)
    if len(x) == 0:
        return {"n": 0, "mean": None, "median": None, "p95": None, "mean_ci95": None,
                "median_ci95": None, "p95_ci95": None}
    return {"n": int(len(x)), "mean": float(np.mean(x)), "median": float(np.median(x)),
            "p95": float(np.quantile(x, 0.95)),
            "mean_ci95": list(bootstrap_mean_interval(x)),
            "median_ci95": list(quantile_interval(x, 0.5)),
            "p95_ci95": list(quantile_interval(x, 0.95))}
