"""The files of a sweep folder: ``runs.csv``, ``summary.json``, ``summary.md``.

``runs.csv``: one row per run: ``run_id``, ``scene``, ``variant_seed``, one column per
``--set`` key (named by its dotted path), every ``metrics.json`` key, ``error`` (empty for
a run that finished). ``summary.json``: ``{"groups": [...]}``, one group per scene and
``--set`` combination: ``scene``, ``set``, ``n`` (runs), ``failed`` (runs with an error),
``success_rate`` (``value`` and Wilson ``ci95`` over the runs that finished) and
``metrics`` (:func:`follower.sweep.stats.describe` of every numeric metric).
"""

import csv
import io
import json
from pathlib import Path

from follower.evaluation.metrics import METRIC_KEYS
from follower.recording import write_text_atomic
from follower.sweep.stats import describe, wilson_interval

ID_COLUMNS = ("run_id", "scene", "variant_seed")
SUMMARY_METRICS = ("mean_distance_m", "rmse_distance_m", "target_visible_fraction",
                   "mean_estimate_error_m", "time_in_follow_band_fraction",
                   "min_target_distance_m", "collisions")
"""The metrics in ``summary.md`` (``summary.json`` has them all)."""


def columns(set_keys) -> list[str]:
    return [*ID_COLUMNS, *set_keys, *METRIC_KEYS, "error"]


def format_cell(value) -> str:
    """A value as a ``runs.csv`` cell (the inverse of :func:`parse_cell`)."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, dict)):
        return json.dumps(value)
    return str(value)


def write_runs_csv(path: Path, rows: list[dict], set_keys) -> None:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=columns(set_keys), extrasaction="ignore",
                            lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: format_cell(row.get(k)) for k in columns(set_keys)})
    write_text_atomic(path, buffer.getvalue())


def parse_cell(text: str):
    """A ``runs.csv`` cell parsed back: None (empty), a boolean, a number or JSON value,
    else the text."""
    if text == "":
        return None
    if text in ("true", "false"):
        return text == "true"
    try:
        return json.loads(text)
    except ValueError:
        return text


def read_runs_csv(path: Path) -> list[dict]:
    """Rows with numbers, booleans and empty cells (None) parsed back."""
    with open(path, newline="") as f:
        return [{k: (v if k in ("run_id", "scene", "error") else parse_cell(v))
                 for k, v in row.items()} for row in csv.DictReader(f)]


def summarize(rows: list[dict], set_keys) -> list[dict]:
    """One group per (scene, --set combination), in the order first seen."""
    groups: dict[tuple, dict] = {}
    for row in rows:
        combo = {k: row.get(k) for k in set_keys}
        key = (row["scene"], json.dumps(combo, sort_keys=True))
        group = groups.setdefault(key, {"scene": row["scene"], "set": combo, "rows": []})
        group["rows"].append(row)
    out = []
    for group in groups.values():
        finished = [r for r in group["rows"] if not r.get("error")]
        successes = sum(bool(r.get("success")) for r in finished)
        metrics = {}
        for key in METRIC_KEYS:
            values = [r.get(key) for r in finished]
            numbers = [float(v) for v in values if isinstance(v, (int, float))]
            if numbers:
                metrics[key] = describe(numbers)
        out.append({"scene": group["scene"], "set": group["set"], "n": len(group["rows"]),
                    "failed": len(group["rows"]) - len(finished),
                    "success_rate": {"value": successes / len(finished) if finished else None,
                                     "ci95": list(wilson_interval(successes, len(finished)))},
                    "metrics": metrics})
    return out


def _fmt(stat: dict, name: str) -> str:
    value, ci = stat.get(name), stat.get(f"{name}_ci95")
    if value is None:
        return "-"
    low, high = (ci or [None, None])
    interval = f" [{'-' if low is None else f'{low:.3g}'}, " \
               f"{'-' if high is None else f'{high:.3g}'}]"
    return f"{value:.3g}{interval}"


def summary_markdown(groups: list[dict]) -> str:
    """One section per scene and ``--set`` combination: the success rate, then a row per
    metric (:data:`SUMMARY_METRICS`) with its median, p95 and mean, each with its 95 %
    interval (``-`` where n is too small for that side)."""
    lines = ["# Sweep summary", "",
             "Success: Wilson 95 % interval. Median and p95: 95 % intervals from order "
             "statistics; mean: bootstrap. All of them for every metric are in "
             "`summary.json`.", ""]
    for g in groups:
        combo = ", ".join(f"`{k}={v}`" for k, v in g["set"].items())
        rate = g["success_rate"]
        success = "-" if rate["value"] is None else \
            f"{100 * rate['value']:.0f} % [{100 * rate['ci95'][0]:.0f}, " \
            f"{100 * rate['ci95'][1]:.0f}]"
        lines += [f"## {g['scene']}{' ' + combo if combo else ''}", "",
                  f"{g['n']} runs, {g['failed']} failed; success {success}", "",
                  "| metric | median | p95 | mean |", "|---|---|---|---|"]
        for key in SUMMARY_METRICS:
            stat = g["metrics"].get(key)
            if stat:
                lines.append(f"| {key} | {_fmt(stat, 'median')} | {_fmt(stat, 'p95')} | "
                             f"{_fmt(stat, 'mean')} |")
        lines.append("")
    return "\n".join(lines)


def write_summary(directory: Path, rows: list[dict], set_keys) -> list[dict]:
    groups = summarize(rows, set_keys)
    write_text_atomic(directory / "summary.json", json.dumps({"groups": groups}, indent=2) + "\n")
    write_text_atomic(directory / "summary.md", summary_markdown(groups))
    return groups
