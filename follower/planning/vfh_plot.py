"""Pictures of one VFH+ step: the polar histogram (thesis fig. 4.2) and the local grid (fig. 4.1).

Matplotlib's object API only (``matplotlib.figure.Figure``, Agg canvas): no pyplot, no
display, safe in tests and scripts.
"""

import math
import os

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from follower.planning.vfh import VfhParams, VfhResult, scan_to_points, vfh_step

FREE_COLOUR = "tab:green"
BLOCKED_COLOUR = "tab:red"


def _wrap_deg(angle_rad):
    """Degrees in (-180, 180]."""
    return float(180.0 - np.mod(180.0 - math.degrees(angle_rad), 360.0))


def plot_polar_histogram(result: VfhResult, params: VfhParams, ax=None):
    """Primary histogram ``H_k`` as bars over the sector directions, thresholds as lines.

    Bars are coloured by the binary histogram (green free, red blocked); horizontal lines
    mark ``tau_low`` and ``tau_high``; dotted verticals the candidates, a solid vertical the
    chosen direction, a dashed one the target direction. The x axis runs over the sector
    centres in degrees, -180 (behind, via the right) .. 180 (positive = left).

    Returns:
        The axes (a new figure's if ``ax`` is None).
    """
    if ax is None:
        ax = Figure(figsize=(6, 3.5)).add_subplot()
    n = params.num_sectors
    centres = np.array([_wrap_deg(k * params.sector_rad) for k in range(n)])
    order = np.argsort(centres)
    colours = [BLOCKED_COLOUR if result.binary_histogram[k] else FREE_COLOUR for k in order]
    ax.bar(centres[order], result.primary_histogram[order], width=params.sector_deg * 0.9,
           color=colours, edgecolor="black", linewidth=0.5, label="H_k")
    ax.axhline(params.tau_low, color="tab:blue", linestyle="--", label="tau_low")
    ax.axhline(params.tau_high, color="tab:purple", linestyle="-", label="tau_high")
    for c in result.candidates:
        ax.axvline(_wrap_deg(c * params.sector_rad), color="gray", linestyle=":")
    ax.axvline(_wrap_deg(result.target_bearing_rad), color="tab:orange", linestyle="--",
               label="target")
    if not result.blocked:
        ax.axvline(_wrap_deg(result.direction_rad), color="black", linewidth=2.0,
                   label="chosen")
    ax.set_xlim(-180.0 - params.sector_deg / 2, 180.0 + params.sector_deg / 2)
    ax.set_xticks(np.arange(-180, 181, 45))
    ax.set_xlabel("direction in the robot frame [deg] (positive = left)")
    ax.set_ylabel("polar obstacle density H_k")
    ax.set_title("VFH+ polar histogram")
    ax.legend(loc="upper right", fontsize="small")
    return ax


def plot_local_grid(result: VfhResult, params: VfhParams, ax=None):
    """The certainty grid around the robot (top view, x_B right, y_B up), as in fig. 4.1.

    Shows the cell certainties, the window of radius ``r_map``, the robot and its enlarged
    radius, the kept scan returns, the returns removed around the target (and the exclusion
    circle), the target and the chosen direction.

    Returns:
        The axes (a new figure's if ``ax`` is None).
    """
    if ax is None:
        ax = Figure(figsize=(5, 5)).add_subplot()
    h = params.grid_half_cells
    s = params.cell_size_m
    edge = (h + 0.5) * s
    # grid[i, j]: i along x, j along y; imshow wants rows = y (origin lower), cols = x.
    ax.imshow(result.certainty_grid.T, origin="lower", extent=(-edge, edge, -edge, edge),
              cmap="Greys", vmin=0, vmax=params.certainty_max, interpolation="nearest")
    ax.add_patch(Circle((0.0, 0.0), params.map_radius_m, fill=False, color="gray",
                        linestyle="--", label="window r_map"))
    ax.add_patch(Circle((0.0, 0.0), params.robot_radius_m, color="tab:blue", alpha=0.5,
                        label="robot"))
    ax.add_patch(Circle((0.0, 0.0), params.enlargement_radius_m, fill=False,
                        color="tab:blue", label="r_rob + d_safety"))
    if result.points_B.size:
        ax.plot(result.points_B[:, 0], result.points_B[:, 1], ".", color=BLOCKED_COLOUR,
                markersize=3, label="returns")
    if result.removed_points_B.size:
        ax.plot(result.removed_points_B[:, 0], result.removed_points_B[:, 1], ".",
                color="tab:orange", markersize=3, label="removed (target)")
    target = np.asarray(result.target_B)
    ax.add_patch(Circle(tuple(target), params.target_exclusion_radius_m, fill=False,
                        color="tab:orange", linestyle=":"))
    ax.plot([target[0]], [target[1]], "*", color="tab:orange", markersize=12, label="target")
    if not result.blocked:
        length = params.map_radius_m
        ax.annotate("", xy=(length * math.cos(result.direction_rad),
                            length * math.sin(result.direction_rad)), xytext=(0.0, 0.0),
                    arrowprops=dict(arrowstyle="->", color="black", linewidth=2.0))
    limit = max(edge, float(np.max(np.abs(target))) + params.target_exclusion_radius_m)
    ax.set_xlim(-limit, limit)
    ax.set_ylim(-limit, limit)
    ax.set_aspect("equal")
    ax.set_xlabel("x_B [m] (forward)")
    ax.set_ylabel("y_B [m] (left)")
    ax.set_title("local grid (certainty)")
    ax.legend(loc="lower left", fontsize="x-small")
    return ax


def vfh_figure(result: VfhResult, params: VfhParams, path: str | os.PathLike | None = None,
               dpi: int = 100) -> Figure:
    """Grid (left) and polar histogram (right) in one figure; saved as PNG if ``path``."""
    fig = Figure(figsize=(12, 5), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    grid_ax, hist_ax = fig.subplots(1, 2, width_ratios=[1, 1.3])
    plot_local_grid(result, params, grid_ax)
    plot_polar_histogram(result, params, hist_ax)
    way = "free" if result.free_way else "blocked"
    fig.suptitle(f"direction {math.degrees(result.direction_rad):+.1f} deg, way to target "
                 f"{way}, speed factor {result.speed_factor:.2f}")
    if path is not None:
        fig.savefig(path, format="png", dpi=dpi)
    return fig


def plot_scan(ranges, angles, max_range_m: float, target_B, params: VfhParams | None = None,
              mount_xy_yaw=(0.0, 0.0, 0.0), path: str | os.PathLike | None = None,
              previous_binary=None):
    """Runs one VFH+ step on a scan and draws it: returns ``(Figure, VfhResult)``."""
    params = params if params is not None else VfhParams()
    points_B = scan_to_points(ranges, angles, max_range_m, mount_xy_yaw)
    result = vfh_step(points_B, target_B, params, previous_binary=previous_binary)
    return vfh_figure(result, params, path), result
