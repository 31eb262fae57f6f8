"""The detector bench's figure (thesis fig. 5.1 / table 5.1): detection rate against distance
and against marker yaw, for each detector, from ``follower bench-detectors``'s
``results.json``.

Series (``gid``): ``<detector>_distance`` and ``<detector>_yaw`` (the rates of the results),
``stable_rate`` (the rate that counts as stable), ``<detector>_stable_distance`` /
``<detector>_max_distance`` (and ``_yaw``: our limits, vertical lines) and
``<detector>_thesis_stable_distance`` / ``..._max_distance`` (the thesis's, dotted).
"""

import json
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

COLOURS = {"correlation": "tab:blue", "aruco": "tab:orange"}


def load_bench(path: str | Path) -> dict:
    """``results.json`` of a bench folder (or the file itself)."""
    path = Path(path)
    return json.loads((path / "results.json" if path.is_dir() else path).read_text())


def is_bench_dir(path: str | Path) -> bool:
    path = Path(path)
    if not (path / "results.json").is_file():
        return False
    try:
        return "detectors" in load_bench(path)
    except ValueError:
        return False


def plot_detection_rates(results: dict) -> Figure:
    """Detection rate vs distance (marker facing the camera) and vs yaw, per detector."""
    fig = Figure(figsize=(11, 4.2), layout="constrained")
    FigureCanvasAgg(fig)
    ax_d, ax_y = fig.subplots(1, 2, sharey=True)
    stable = float(results.get("params", {}).get("stable_rate", 0.95))
    thesis = results.get("thesis", {})
    sweeps = ((ax_d, "distance", results["distances_m"], "distance_m"),
              (ax_y, "yaw", results["yaws_deg"], "yaw_deg"))
    for k, (name, r) in enumerate(results["detectors"].items()):
        colour = COLOURS.get(name, f"C{k + 2}")
        for ax, kind, xs, unit in sweeps:
            ax.plot(xs, r[f"{kind}_rates"], "o-", color=colour, ms=4, gid=f"{name}_{kind}",
                    label=name)
            for limit, style in (("stable", "-"), ("max", "--")):
                ours = r.get(f"{limit}_{unit}")
                if ours is not None:
                    ax.axvline(ours, color=colour, ls=style, lw=0.8, alpha=0.7,
                               gid=f"{name}_{limit}_{kind}",
                               label=f"{name} {limit} {ours:g}")
                theirs = thesis.get(name, {}).get(f"{limit}_{unit}")
                if theirs is not None:
                    ax.axvline(theirs, color=colour, ls=":", lw=1.2,
                               gid=f"{name}_thesis_{limit}_{kind}",
                               label=f"{name} {limit} (thesis) {theirs:g}")
    for ax in (ax_d, ax_y):
        ax.axhline(stable, color="grey", lw=0.6, ls="--", gid="stable_rate")
        ax.set_ylim(-0.05, 1.05)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=6.5, loc="lower left")
    ax_d.set_xlabel("distance camera - marker [m]")
    ax_d.set_ylabel("detection rate (true marker)")
    ax_d.set_title("marker facing the camera")
    sweep_distance = results.get("params", {}).get("yaw_sweep_distance_m")
    ax_y.set_xlabel("marker yaw [deg]")
    ax_y.set_title(f"marker yawed, at {sweep_distance} m" if sweep_distance else "marker yawed")
    fig.suptitle("detection rate per detector (thesis table 5.1); solid: stable limit, "
                 "dashed: max, dotted: the thesis's")
    return fig
