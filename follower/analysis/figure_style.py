"""What every figure of a run shares: an Agg figure, the status bands, colours, titles."""

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from follower.analysis.run_data import RunData, status_intervals
from follower.conventions import TrackStatus

STATUS_BANDS = {TrackStatus.COASTING: ("0.6", 0.25, "coasting (unseen)"),
                TrackStatus.LOST: ("tab:red", 0.2, "lost")}
"""Track status -> (colour, alpha, label) of the background bands of the time plots."""

ROBOT_COLOUR, ODOMETRY_COLOUR, TARGET_COLOUR, ESTIMATE_COLOUR = (
    "black", "tab:red", "tab:blue", "tab:orange")


def new_figure(*, figsize, **subplots) -> tuple[Figure, object]:
    """A constrained-layout Figure on an Agg canvas and its ``subplots(**subplots)``."""
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.subplots(**subplots)


def shade_status(ax, run: RunData) -> None:
    """Background bands where the track was COASTING or LOST (:data:`STATUS_BANDS`)."""
    if "tracker.status" not in run.recording:
        return
    for value, (colour, alpha, label) in STATUS_BANDS.items():
        for k, (a, b) in enumerate(status_intervals(run.recording["tracker.status"], value)):
            ax.axvspan(a, b, color=colour, alpha=alpha, lw=0, label=label if k == 0 else None,
                       gid=f"band_{value.name.lower()}")


def scene_title(run: RunData, what: str) -> str:
    """``scene (seed N)`` over ``what``: every figure's title."""
    return f"{run.meta.get('scene_name', '')} (seed {run.meta.get('seed', '?')})\n{what}"
