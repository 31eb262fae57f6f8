"""The detector bench's results as the thesis's table 5.1 (pure: no Drake): the limits read
off the detection-rate curves, and the table with the thesis's numbers beside ours.
:mod:`diagrams.detector_bench` renders the frames and re-exports these."""

import numpy as np

THESIS_TABLE = {
    "correlation": {"max_distance_m": 3.5, "stable_distance_m": 3.5, "max_yaw_deg": 60.0,
                    "stable_yaw_deg": 60.0, "ms_per_frame": 15.0},
    "aruco": {"max_distance_m": 5.4, "stable_distance_m": 3.8, "max_yaw_deg": 70.0,
              "stable_yaw_deg": 55.0, "ms_per_frame": 15.0},
}


def stable_limit(values, rates, stable_rate: float) -> float:
    """Largest value such that the rate is >= stable_rate there and at every smaller value."""
    best = float("nan")
    for value, rate in sorted(zip(values, rates, strict=True)):
        if rate < stable_rate:
            break
        best = float(value)
    return best


def max_limit(values, rates) -> float:
    """Largest value with any detection (nan if none)."""
    hits = [float(v) for v, r in zip(values, rates, strict=True) if r > 0.0]
    return max(hits) if hits else float("nan")


def _fmt(value, unit_digits=1):
    return "-" if value is None or not np.isfinite(value) else f"{value:.{unit_digits}f}"


def table_markdown(results: dict) -> str:
    """Thesis table 5.1 layout, thesis numbers beside ours."""
    rows = [("max distance [m]", "max_distance_m", 2), ("stable distance [m]",
             "stable_distance_m", 2), ("max marker yaw [deg]", "max_yaw_deg", 0),
            ("stable yaw [deg]", "stable_yaw_deg", 0), ("time per frame [ms]",
                                                        "ms_per_frame", 2)]
    ours = results["detectors"]
    lines = ["| | correlation (thesis) | correlation (ours) | ArUco (thesis) | ArUco (ours) |",
             "|---|---|---|---|---|"]
    for label, key, digits in rows:
        lines.append(f"| {label} | {_fmt(THESIS_TABLE['correlation'][key], digits)} | "
                     f"{_fmt(ours['correlation'][key], digits)} | "
                     f"{_fmt(THESIS_TABLE['aruco'][key], digits)} | "
                     f"{_fmt(ours['aruco'][key], digits)} |")
    corr, aruco = ours["correlation"], ours["aruco"]
    lines.append(f"| false detections [frames] | - | {corr['false_detection_frames']} / "
                 f"{corr['frames']} | - | {aruco['false_detection_frames']} / "
                 f"{aruco['frames']} |")
    lines.append("")
    lines.append(f"Render time per 512 x 512 frame: {results['render_ms_per_frame']:.1f} ms. "
                 "Stable = at least 95 % of jittered frames detected there and at every nearer "
                 "distance (smaller yaw); yaw sweep at "
                 f"{results['params']['yaw_sweep_distance_m']} m. A detection counts only if "
                 "it is the true marker (centre and size); false detections = frames with a "
                 "reported target that is not.")
    return "\n".join(lines) + "\n"
