"""A sweep folder (``follower sweep``) loaded for analysis, and its figures.

A sweep folder holds ``runs.csv`` (one row per run: ``run_id``, ``scene``, ``variant_seed``,
one column per ``--set`` key named by its dotted path, e.g.
``follow.controller.distance_pid.kp``, every ``metrics.json`` key, and ``error``, empty when
the run finished), ``summary.json`` (``{"groups": [{"scene", "set": {dotted: value}, "n",
"success_rate": {"value", "ci95"}, "metrics": {metric: {"mean", "median", "p95",
"mean_ci95", "median_ci95", "p95_ci95"}}}]}``) and ``summary.md``
(:mod:`follower.sweep.table` writes them).

A *group* is one scene and one combination of the ``--set`` values. The figures show, per
metric, the distribution over each group's finished runs (a box and every run as a point)
with the summary's mean and its 95 % interval beside it.
"""

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

RUN_COLUMNS = ("run_id", "scene", "variant_seed", "error")
"""Columns of runs.csv that are neither a ``--set`` key nor a metric."""


def _hashable(value):
    return json.dumps(value, sort_keys=True) if isinstance(value, (list, dict)) else value


@dataclass
class SweepData:
    """What a sweep folder holds (or a sweep's rows in memory).

    Attributes:
        path: the folder (None for rows in memory).
        runs: one dict per run (``runs.csv`` parsed: numbers, booleans, None for empty).
        set_keys: the ``--set`` keys (dotted paths), in file order.
        metric_keys: the metric columns, in file order.
        summary: ``summary.json`` (None if absent).
        groups: ``(scene, value of each set key)`` of every group, in the order first seen.
    """

    path: Path | None
    runs: list[dict]
    set_keys: list[str]
    metric_keys: list[str]
    summary: dict | None = None
    groups: list[tuple] = field(default_factory=list)

    def group_of(self, run: dict) -> tuple:
        """``(scene, value of each set key)`` of a run."""
        return (run["scene"],) + tuple(_hashable(run.get(k)) for k in self.set_keys)

    def group_runs(self, group: tuple, *, finished: bool = True) -> list[dict]:
        """The runs of ``group`` (only those without an error unless ``finished`` is False)."""
        return [r for r in self.runs if self.group_of(r) == group
                and (not finished or not r.get("error"))]

    def values(self, group: tuple, metric: str) -> np.ndarray:
        """The finite values of ``metric`` over the group's finished runs (booleans 0/1)."""
        out = [float(v) for r in self.group_runs(group)
               if isinstance((v := r.get(metric)), (int, float)) and math.isfinite(float(v))]
        return np.asarray(out, dtype=float)

    def summary_group(self, group: tuple) -> dict | None:
        """The ``summary.json`` entry of ``group`` (matched on scene and set values)."""
        for entry in (self.summary or {}).get("groups", []):
            key = (entry.get("scene"),) + tuple(_hashable(entry.get("set", {}).get(k))
                                                for k in self.set_keys)
            if key == group:
                return entry
        return None


def sweep_from_rows(rows: list[dict], set_keys, summary: dict | None = None,
                    path: Path | None = None) -> SweepData:
    """A :class:`SweepData` of rows (``runs.csv``'s, parsed, or the sweep's in memory)."""
    set_keys = list(set_keys)
    columns = list(dict.fromkeys(k for r in rows for k in r))
    metric_keys = [c for c in columns if c not in RUN_COLUMNS and c not in set_keys]
    if not rows and summary:
        metric_keys = list(dict.fromkeys(m for g in summary.get("groups", [])
                                         for m in g.get("metrics", {})))
    sweep = SweepData(path=path, runs=list(rows), set_keys=set_keys, metric_keys=metric_keys,
                      summary=summary)
    groups = [sweep.group_of(r) for r in rows]
    if not groups and summary:
        groups = [(g.get("scene"),) + tuple(_hashable(g.get("set", {}).get(k))
                                            for k in set_keys)
                  for g in summary.get("groups", [])]
    sweep.groups = list(dict.fromkeys(groups))
    return sweep


def is_sweep_dir(path: str | Path) -> bool:
    """True if ``path`` holds a sweep's ``runs.csv`` or ``summary.json``."""
    path = Path(path)
    return (path / "runs.csv").is_file() or (path / "summary.json").is_file()


def load_sweep(path: str | Path) -> SweepData:
    """Loads a sweep folder (see the module docstring for the format).

    The ``--set`` keys are the summary's; without a summary, the dotted columns of runs.csv
    (metric names have no dots)."""
    from follower.sweep.table import read_runs_csv

    path = Path(path)
    summary_path = path / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.is_file() else None
    rows = read_runs_csv(path / "runs.csv") if (path / "runs.csv").is_file() else []
    if summary and summary.get("groups"):
        set_keys = list(dict.fromkeys(k for g in summary["groups"] for k in g.get("set", {})))
    else:
        set_keys = [c for c in dict.fromkeys(k for r in rows for k in r)
                    if "." in c and c not in RUN_COLUMNS]
    return sweep_from_rows(rows, set_keys, summary, path)


def group_label(sweep: SweepData, group: tuple) -> str:
    """``scene`` and ``key=value`` of each set key (the last two parts of its dotted path)."""
    parts = [str(group[0])]
    for key, value in zip(sweep.set_keys, group[1:], strict=True):
        short = ".".join(key.split(".")[-2:])
        parts.append(f"{short}={value:g}" if isinstance(value, float) else f"{short}={value}")
    return "\n".join(parts)


def plotted_metrics(sweep: SweepData) -> list[str]:
    """The metrics with at least one finite value in some group."""
    return [m for m in sweep.metric_keys
            if any(len(sweep.values(g, m)) for g in sweep.groups)]


def plot_sweep(sweep: SweepData, metrics: list[str] | None = None, ncols: int = 3) -> Figure:
    """The distribution of each metric per scene and ``--set`` combination.

    One axes per metric (titled with its name); per group a box over its finished runs and
    every run as a point (``gid`` ``runs.<metric>.<group index>``, y = the runs' values in
    row order), and the summary's mean with its 95 % interval
    (``summary.<metric>.<group index>``) where ``summary.json`` has it.
    """
    metrics = plotted_metrics(sweep) if metrics is None else list(metrics)
    nrows = max(1, math.ceil(len(metrics) / ncols))
    width = max(3.2, 0.9 * len(sweep.groups) + 1.5)
    fig = Figure(figsize=(ncols * width, 2.9 * nrows + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False)).ravel()
    positions = np.arange(1, len(sweep.groups) + 1)
    labels = [group_label(sweep, g) for g in sweep.groups]
    for ax, metric in zip(axes, metrics, strict=False):
        data = [sweep.values(g, metric) for g in sweep.groups]
        present = [k for k, d in enumerate(data) if len(d)]
        if present:
            ax.boxplot([data[k] for k in present], positions=positions[present], widths=0.5,
                       showfliers=False, medianprops={"color": "tab:orange"})
        for k, values in enumerate(data):
            if not len(values):
                continue
            offsets = np.linspace(-0.15, 0.15, len(values)) if len(values) > 1 else [0.0]
            ax.scatter(positions[k] + np.asarray(offsets), values, s=9, color="tab:blue",
                       alpha=0.6, zorder=3, gid=f"runs.{metric}.{k}")
            stats = ((sweep.summary_group(sweep.groups[k]) or {}).get("metrics", {})
                     .get(metric))
            if stats and stats.get("mean") is not None:
                mean = float(stats["mean"])
                lo, hi = [mean if v is None else float(v)
                          for v in (stats.get("mean_ci95") or [None, None])]
                bar = ax.errorbar([positions[k] + 0.32], [mean],
                                  yerr=[[mean - lo], [hi - mean]], fmt="D", ms=4,
                                  color="tab:red", capsize=3)
                bar.lines[0].set_gid(f"summary.{metric}.{k}")
        ax.set_title(metric, fontsize=9)
        ax.set_xticks(positions, labels, fontsize=7)
        ax.set_xlim(0.4, len(positions) + 0.6)
        ax.grid(True, axis="y", alpha=0.3)
    for ax in axes[len(metrics):]:
        ax.set_visible(False)
    failed = sum(1 for r in sweep.runs if r.get("error"))
    name = sweep.path.name if sweep.path is not None else "sweep"
    fig.suptitle(f"{name}: {len(sweep.runs)} runs in {len(sweep.groups)} groups"
                 f"{f', {failed} failed (left out)' if failed else ''}; box and points: "
                 "finished runs, red: summary mean and its 95 % interval")
    return fig


def plot_sweep_distributions(rows: list[dict], set_keys, summary: dict | None = None,
                             metrics: list[str] | None = None) -> Figure:
    """:func:`plot_sweep` of a sweep's rows (what ``follower sweep`` draws as metrics.png)."""
    return plot_sweep(sweep_from_rows(rows, set_keys, summary), metrics)


def success_rates(sweep: SweepData) -> list[tuple[float, float, float]]:
    """``(rate, lo, hi)`` per group: the summary's ``success_rate``, else the share of
    finished runs whose ``success`` metric is true (no interval then: lo = hi = rate);
    NaN where no run finished."""
    out = []
    for group in sweep.groups:
        rate = (sweep.summary_group(group) or {}).get("success_rate")
        if rate and rate.get("value") is not None:
            value = float(rate["value"])
            lo, hi = [value if v is None else float(v)
                      for v in (rate.get("ci95") or [None, None])]
            out.append((value, lo, hi))
            continue
        values = [bool(r.get("success")) for r in sweep.group_runs(group)]
        value = float(np.mean(values)) if values else float("nan")
        out.append((value, value, value))
    return out


def plot_success_rate(sweep: SweepData) -> Figure:
    """Success rate per group with its 95 % interval (``gid`` ``success_rate``: the bars)."""
    fig = Figure(figsize=(max(5.0, 1.0 * len(sweep.groups) + 2.0), 3.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    rates = success_rates(sweep)
    positions = np.arange(1, len(rates) + 1)
    values = np.array([r[0] for r in rates])
    ax.bar(positions, values, width=0.6, color="tab:green", alpha=0.7, gid="success_rate")
    ax.errorbar(positions, values, yerr=[values - [r[1] for r in rates],
                                         [r[2] for r in rates] - values],
                fmt="none", color="black", capsize=4)
    ax.set_xticks(positions, [group_label(sweep, g) for g in sweep.groups], fontsize=7)
    ax.set_ylim(0.0, 1.05)
    ax.set_ylabel("success rate")
    ax.grid(True, axis="y", alpha=0.3)
    ax.set_title("success (no collision, no long-term loss, final distance <= 3 m), 95 % CI")
    return fig
