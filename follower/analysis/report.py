"""Reports without Jupyter: every figure of a run, a sweep or a detector bench as PNG, and a
``report.md`` that shows them with the numbers (``follower report DIR [--out DIR]``).

* run folder (``follower run --record``): the figures of :mod:`follower.analysis.run_figures`
  and a table of every ``metrics.json`` key, the thesis's number beside ours where it has one;
* sweep folder (``follower sweep``): the figures of :mod:`follower.analysis.sweep_plots` and the
  summary per scene and ``--set`` combination;
* bench folder (``follower bench-detectors``): fig. 5.1's rate curves and table 5.1.
"""

import math
from pathlib import Path

from follower.analysis.bench_figures import is_bench_dir, load_bench, plot_detection_rates
from follower.analysis.run_data import is_run_dir, load_run
from follower.analysis.run_figures import run_figures
from follower.analysis.sweep_plots import (
    group_label,
    is_sweep_dir,
    load_sweep,
    plot_success_rate,
    plot_sweep,
    plotted_metrics,
    success_rates,
)
from follower.errors import UserError
from follower.recording import write_text_atomic

THESIS_METRICS = {"mean_distance_m": 0.95, "mean_bearing_rad": 0.0023,
                  "mean_estimate_error_m": 0.32, "reacquired": True}
"""The thesis's results (SPEC §5: park scene, 1 m reference; it always found the marker
again)."""

METRIC_MEANINGS = {
    "mean_distance_m": "mean true distance robot base - marker [m] (reference 1 m)",
    "rmse_distance_m": "RMS error of that distance about the reference [m]",
    "mean_bearing_rad": "mean true bearing at the detected frames [rad] (positive left)",
    "mean_abs_bearing_rad": "mean absolute true bearing at the detected frames [rad]",
    "mean_estimate_error_m": "mean |Kalman estimate - true marker| [m]",
    "odometry_error_m": "final |odometry - true position| [m]",
    "collisions": "contacts with anything solid",
    "min_clearance_m": "smallest distance to anything solid [m]",
    "target_visible_fraction": "share of frames with the target detected",
    "losses": "times the track went LOST",
    "max_loss_s": "longest time without a detection [s]",
    "reacquired": "every loss was followed by a new detection",
    "sim_time_s": "simulated time [s]",
    "wall_time_s": "wall-clock time [s]",
    "real_time_factor": "simulated / wall-clock time",
    "success": "no collision, no long-term loss, final distance <= 3 m",
    "time_in_follow_band_fraction": "share of time at 0.7-1.5 m from the target",
    "other_person_intrusion_s": "time closer than 0.45 m to another person [s]",
    "identity_switches": "times the track moved to another person",
    "min_target_distance_m": "smallest distance to the target [m]",
    "search_time_s": "time spent searching for a lost target [s]",
    "path_length_m": "distance the robot drove [m]",
    "tracked_fraction": "share of time the track was alive and within 0.3 m of the truth",
}

RUN_CAPTIONS = {
    "paths": "Paths in the world frame W (thesis fig. 5.8): robot (truth, odometry), target "
             "marker, tracker estimate, other people; obstacles (solid filled, foliage "
             "hatched); where the track was lost and the marker seen again; the closest "
             "approach to an obstacle.",
    "estimate": "Target position, Kalman estimate vs truth (thesis fig. 5.3); bottom: the "
                "estimate error. Grey: coasting (marker unseen), red: lost.",
    "distance": "Distance to the marker (thesis fig. 5.4): the detector's range against the "
                "true range from the camera, the true distance from the robot base, the "
                "tracker's forward distance and the reference.",
    "bearing": "Bearing of the marker, positive left (thesis fig. 5.5): measured against the "
               "truth, the tracker's bearing and the reference 0.",
    "odometry": "Odometry against the truth (thesis fig. 5.6): paths and the error over time.",
    "vfh": "VFH+ at the closest approach to an obstacle (thesis figs. 4.1-4.2): the local "
           "certainty grid and the polar histogram, recomputed from the logged scan.",
    "steering": "What the planner and the controller did: VFH+'s direction against the "
                "target's bearing, the speed factor and free way, the velocity command.",
}


def format_value(value) -> str:
    """A metric for a table: 4 significant digits, yes/no, '-' for null."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return "-" if not math.isfinite(value) else f"{value:.4g}"
    return str(value)


def metrics_table(metrics: dict) -> str:
    """Markdown table of every key of ``metrics`` (file order), the thesis's beside ours."""
    lines = ["| metric | ours | thesis | what |", "|---|---|---|---|"]
    for key, value in metrics.items():
        thesis = format_value(THESIS_METRICS[key]) if key in THESIS_METRICS else ""
        meaning = METRIC_MEANINGS.get(key, "").replace("|", "\\|")
        lines.append(f"| `{key}` | {format_value(value)} | {thesis} | {meaning} |")
    return "\n".join(lines) + "\n"


def _save(fig, path: Path) -> Path:
    fig.savefig(path, format="png", dpi=100)
    return path


def write_run_report(run_dir: str | Path, out_dir: str | Path) -> list[Path]:
    """Every figure of the run as ``<name>.png`` and ``report.md``; returns the files."""
    run = load_run(run_dir)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = [_save(fig, out_dir / f"{name}.png") for name, fig in run_figures(run).items()]
    meta = run.meta
    lines = [f"# Run report: {meta.get('scene_name', run.path.name)} (seed "
             f"{meta.get('seed', '?')})", "",
             f"Run folder `{run.path}`; scene `{meta.get('scene', '')}`; "
             f"{format_value(meta.get('sim_time_s'))} s simulated in "
             f"{format_value(meta.get('wall_time_s'))} s; completed: "
             f"{format_value(meta.get('completed'))}; drake "
             f"{meta.get('versions', {}).get('drake', '?')}.", "",
             "## Metrics", "",
             "Thesis (SPEC §5, the park with a 1 m reference): mean distance 0.95 m, mean "
             "bearing 0.0023 rad, Kalman estimate error 0.32 m; it always found the marker "
             "again. '-' marks a metric this run cannot have.", "",
             metrics_table(run.metrics), "## Figures", ""]
    for path in written:
        lines += [f"### {path.stem}", "", f"![{path.stem}]({path.name})", "",
                  RUN_CAPTIONS.get(path.stem, ""), ""]
    written.append(write_text_atomic(out_dir / "report.md", "\n".join(lines)))
    return written


def _stat(stats: dict | None, name: str) -> str:
    if not stats or stats.get(name) is None:
        return "-"
    ci = stats.get(f"{name}_ci95")
    text = format_value(float(stats[name]))
    if not ci:
        return text
    lo, hi = (format_value(None if v is None else float(v)) for v in ci)
    return f"{text} [{lo}, {hi}]"  # '-': too few runs for that side of the interval


def write_sweep_report(sweep_dir: str | Path, out_dir: str | Path) -> list[Path]:
    """``sweep_metrics.png``, ``success_rate.png`` and ``report.md`` (groups, then one table
    per metric: mean, median and p95 with their 95 % intervals)."""
    sweep = load_sweep(sweep_dir)
    if not sweep.groups:
        raise UserError(f"{sweep_dir}: the sweep has no runs yet (runs.csv / summary.json)")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = [_save(plot_sweep(sweep), out_dir / "sweep_metrics.png"),
               _save(plot_success_rate(sweep), out_dir / "success_rate.png")]
    failed = sum(1 for r in sweep.runs if r.get("error"))
    keys = ", ".join(f"`{k}`" for k in sweep.set_keys) or "none"
    lines = [f"# Sweep report: {sweep.path.name}", "",
             f"{len(sweep.runs)} runs ({failed} failed, left out of the statistics) in "
             f"{len(sweep.groups)} groups; set keys: {keys}.", "",
             "## Groups", "", "| scene | set | n | success rate [95 % CI] |", "|---|---|---|---|"]
    rates = success_rates(sweep)
    for group, (rate, lo, hi) in zip(sweep.groups, rates, strict=True):
        entry = sweep.summary_group(group) or {}
        n = entry.get("n", len(sweep.group_runs(group, finished=False)))
        label = ", ".join(group_label(sweep, group).split("\n")[1:]) or "-"
        lines.append(f"| {group[0]} | {label} | {n} | {format_value(rate)} "
                     f"[{format_value(lo)}, {format_value(hi)}] |")
    lines += ["", "![success rate](success_rate.png)", "", "## Metrics", "",
              "![every metric per group](sweep_metrics.png)", ""]
    thesis_note = {k: f" (thesis {format_value(v)})" for k, v in THESIS_METRICS.items()}
    summary_metrics = list(dict.fromkeys(
        m for g in (sweep.summary or {}).get("groups", []) for m in g.get("metrics", {})))
    for metric in dict.fromkeys(plotted_metrics(sweep) + summary_metrics):
        lines += [f"### `{metric}`{thesis_note.get(metric, '')}", "",
                  f"{METRIC_MEANINGS.get(metric, '')}", "",
                  "| group | n | mean [95 % CI] | median [95 % CI] | p95 [95 % CI] |",
                  "|---|---|---|---|---|"]
        for group in sweep.groups:
            stats = (sweep.summary_group(group) or {}).get("metrics", {}).get(metric)
            label = group_label(sweep, group).replace("\n", ", ")
            lines.append(f"| {label} | {len(sweep.values(group, metric))} | "
                         f"{_stat(stats, 'mean')} | {_stat(stats, 'median')} | "
                         f"{_stat(stats, 'p95')} |")
        lines.append("")
    written.append(write_text_atomic(out_dir / "report.md", "\n".join(lines)))
    return written


def write_bench_report(bench_dir: str | Path, out_dir: str | Path) -> list[Path]:
    """``detection_rate.png`` (fig. 5.1) and ``report.md`` with table 5.1."""
    results = load_bench(bench_dir)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = [_save(plot_detection_rates(results), out_dir / "detection_rate.png")]
    thesis = results.get("thesis", {})
    rows = [("max distance [m]", "max_distance_m"), ("stable distance [m]",
            "stable_distance_m"), ("max marker yaw [deg]", "max_yaw_deg"),
            ("stable yaw [deg]", "stable_yaw_deg"), ("time per frame [ms]", "ms_per_frame")]
    names = list(results["detectors"])
    header = " | ".join(f"{n} (thesis) | {n}" for n in names)
    lines = [f"# Detector bench: {Path(bench_dir).name}", "", f"| | {header} |",
             "|---|" + "---|" * (2 * len(names))]
    for label, key in rows:
        cells = " | ".join(f"{format_value(thesis.get(n, {}).get(key))} | "
                           f"{format_value(results['detectors'][n].get(key))}" for n in names)
        lines.append(f"| {label} | {cells} |")
    lines += ["", "![detection rate](detection_rate.png)", ""]
    written.append(write_text_atomic(out_dir / "report.md", "\n".join(lines)))
    return written


def write_report(source: str | Path, out_dir: str | Path | None = None) -> list[Path]:
    """The report of a run, sweep or bench folder into ``out_dir`` (default
    ``<source>/report``); :class:`UserError` if ``source`` is none of them."""
    source = Path(source)
    if not source.is_dir():
        raise UserError(f"{source}: no such folder")
    out_dir = source / "report" if out_dir is None else Path(out_dir)
    if is_run_dir(source):
        return write_run_report(source, out_dir)
    if is_sweep_dir(source):
        return write_sweep_report(source, out_dir)
    if is_bench_dir(source):
        return write_bench_report(source, out_dir)
    raise UserError(f"{source}: not a run folder (recording.npz, meta.json), a sweep folder "
                    "(runs.csv, summary.json) or a bench folder (results.json)")
