"""Paired comparison of two sweeps: the same varied runs, before and after a change.

The closed loop is chaotic, so one run says little, and two sweeps' medians differ by
chance as much as by the change. Two sweeps of the same scene files with the same seeds run
the same variants (run ``k`` of a scene uses variant seed ``S + k`` in both), so the runs
pair up by ``(scene, variant_seed)``: for each metric, the difference ``B - A`` of every
pair, its median with the distribution-free 95 % interval
(:func:`~follower.sweep.stats.quantile_interval`), how many pairs B makes lower, higher or
leaves the same (to the bit: a change that does not act in a run leaves it identical), and
the two-sided exact sign test over the pairs that differ (the chance of a split at least
that uneven if the change made no difference either way).

A sweep with several ``--set`` combinations holds several rows per pair: pick one side's
combination with ``KEY=VALUE`` selections (``--a-set`` / ``--b-set`` of ``follower
compare``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from follower.errors import UserError
from follower.sweep.stats import quantile_interval
from follower.sweep.table import format_cell

DEFAULT_METRICS = ("success", "mean_distance_m", "rmse_distance_m", "mean_estimate_error_m",
                   "tracked_fraction", "mean_abs_bearing_rad", "other_person_intrusion_s",
                   "min_clearance_m", "min_target_distance_m", "collisions",
                   "identity_switches")
"""The metrics ``follower compare`` reports unless told otherwise."""


@dataclass
class PairedMetric:
    """One metric over the pairs of one scene.

    Attributes:
        metric: the metric's name (a ``metrics.json`` key).
        n: pairs where both runs have a finite value.
        median_a, median_b: the medians of A's and B's values over those pairs.
        median_diff: the median of ``B - A`` over the pairs.
        diff_ci95: its distribution-free 95 % interval (an end is None where n is too
            small for it).
        mean_diff: the mean of ``B - A`` (the median is 0 when most pairs are the same).
        lower, higher, same: pairs where B is lower, higher, or the same to the bit.
        sign_p: the two-sided exact sign test over the ``lower + higher`` pairs that differ
            (1.0 if none differ).
        max_a, max_b: the largest values (the worst run of a metric where lower is better).
    """

    metric: str
    n: int
    median_a: float | None
    median_b: float | None
    median_diff: float | None
    diff_ci95: tuple[float | None, float | None]
    mean_diff: float
    lower: int
    higher: int
    same: int
    sign_p: float
    max_a: float | None
    max_b: float | None


def sign_test_p(lower: int, higher: int) -> float:
    """Two-sided exact sign test: ``min(1, 2 P(X <= min(lower, higher)))`` for ``X ~
    Binomial(lower + higher, 1/2)``."""
    n = lower + higher
    if n == 0:
        return 1.0
    k = min(lower, higher)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


def _number(value) -> float | None:
    """A finite float of a run's cell (booleans as 0/1), else None."""
    if isinstance(value, bool):
        return float(value)
    if isinstance(value, (int, float)) and math.isfinite(float(value)):
        return float(value)
    return None


def _same_value(a, b) -> bool:
    """``a == b`` for CSV cells, but a boolean equals only a boolean (``True == 1`` in
    Python)."""
    if isinstance(a, bool) or isinstance(b, bool):
        return isinstance(a, bool) and isinstance(b, bool) and a == b
    return a == b


def select(runs: list[dict], set_keys, selection: dict, label: str,
           option: str = "KEY=VALUE") -> dict:
    """The finished runs of one ``--set`` combination, keyed by ``(scene, variant_seed)``.

    Args:
        runs: a sweep's rows (``runs.csv`` parsed).
        set_keys: its ``--set`` keys.
        selection: ``{key: value}`` choices among them (values as parsed from the CSV).
        label: the sweep's name in error messages.
        option: the command-line option that makes a selection, for the messages.

    Raises:
        UserError: a selection key that is not one of the sweep's ``--set`` keys, a value
            that no run has, or several runs left for one pair (name the combination).
    """
    for key in selection:
        if key not in set_keys:
            known = ", ".join(set_keys) or "none"
            raise UserError(f"{label}: --set key {key!r} is not one of the sweep's "
                            f"(it has: {known})")
    chosen = [r for r in runs if not r.get("error")
              and all(_same_value(r.get(k), v) for k, v in selection.items())]
    if selection and not chosen:
        wanted = ", ".join(f"{k}={format_cell(v)}" for k, v in selection.items())
        raise UserError(f"{label}: no finished run has {wanted}")
    out: dict[tuple, dict] = {}
    for run in chosen:
        key = (run["scene"], run["variant_seed"])
        if key in out:
            free = [k for k in set_keys if k not in selection]
            raise UserError(f"{label}: several runs of {key[0]} variant {key[1]} (--set "
                            f"combinations); pick one of {', '.join(free)} with {option}")
        out[key] = run
    return out


def compare_runs(a: dict, b: dict, metrics=DEFAULT_METRICS) -> dict[str, list[PairedMetric]]:
    """Per scene (in A's order), every metric over the pairs that A and B share.

    Args:
        a, b: :func:`select`'s ``{(scene, variant_seed): run}`` of each sweep.
        metrics: the metric names to compare (a metric neither side has is left out).
    """
    shared = [k for k in a if k in b]
    scenes = list(dict.fromkeys(k[0] for k in shared))
    out: dict[str, list[PairedMetric]] = {}
    for scene in scenes:
        keys = [k for k in shared if k[0] == scene]
        rows = []
        for metric in metrics:
            pairs = [(x, y) for k in keys
                     if (x := _number(a[k].get(metric))) is not None
                     and (y := _number(b[k].get(metric))) is not None]
            if not pairs:
                continue
            va, vb = (np.array(v, dtype=float) for v in zip(*pairs, strict=True))
            diff = vb - va
            lower, higher = int(np.sum(vb < va)), int(np.sum(vb > va))
            rows.append(PairedMetric(
                metric=metric, n=len(pairs), median_a=float(np.median(va)),
                median_b=float(np.median(vb)), median_diff=float(np.median(diff)),
                diff_ci95=quantile_interval(diff, 0.5), mean_diff=float(np.mean(diff)),
                lower=lower, higher=higher,
                same=len(pairs) - lower - higher, sign_p=sign_test_p(lower, higher),
                max_a=float(np.max(va)), max_b=float(np.max(vb))))
        out[scene] = rows
    return out


def _fmt(value: float | None, digits: int = 4) -> str:
    return "-" if value is None else f"{value:.{digits}g}" if abs(value) >= 1e3 \
        else f"{value:.{digits}f}"


def comparison_markdown(result: dict[str, list[PairedMetric]], label_a: str = "A",
                        label_b: str = "B") -> str:
    """A markdown table per scene of :func:`compare_runs`' result."""
    lines = [f"# {label_b} against {label_a}, paired by scene and variant seed", ""]
    if not result:
        lines.append("No runs pair up (no scene and variant seed in both).")
    for scene, rows in result.items():
        n = max((r.n for r in rows), default=0)
        lines += [f"## {scene} ({n} pairs)", "",
                  f"| metric | {label_a} median | {label_b} median | median of B - A "
                  "[95 %] | mean of B - A | B lower / higher / same | sign test p | "
                  "max A -> B |",
                  "|---|---|---|---|---|---|---|---|"]
        for r in rows:
            lo, hi = r.diff_ci95
            lines.append(
                f"| {r.metric} | {_fmt(r.median_a)} | {_fmt(r.median_b)} | "
                f"{_fmt(r.median_diff)} [{_fmt(lo)}, {_fmt(hi)}] | {_fmt(r.mean_diff)} | "
                f"{r.lower} / {r.higher} / {r.same} | {r.sign_p:.3g} | "
                f"{_fmt(r.max_a)} -> {_fmt(r.max_b)} |")
        lines.append("")
    return "\n".join(lines)
