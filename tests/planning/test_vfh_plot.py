"""The VFH+ pictures draw what the step computed (bars, thresholds, grid) and save a PNG."""

import math

import cv2
import numpy as np
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.image import AxesImage

from follower.planning.vfh import VfhParams
from follower.planning.vfh_plot import (
    BLOCKED_COLOUR,
    FREE_COLOUR,
    plot_local_grid,
    plot_polar_histogram,
    plot_scan,
)
from follower.sensors.lidar import LidarParams, Primitive, RayCaster, beam_angles, cast_scan

LIDAR = LidarParams(range_noise_std_m=0.0)


def gap_scan():
    prims = [Primitive("box", (0.1, 6.0, 2.0)), Primitive("box", (0.1, 6.0, 2.0)),
             Primitive("capsule", (0.2, 1.4))]
    poses = np.tile(np.eye(4), (3, 1, 1))
    poses[0, :3, 3] = (1.5, -3.1, 0.5)
    poses[1, :3, 3] = (1.5, 4.1, 0.5)
    poses[2, :3, 3] = (1.0, -1.0, 0.9)  # the target, to the right
    X_WL = np.eye(4)
    X_WL[2, 3] = 0.3
    ranges, _ = cast_scan(RayCaster(prims), X_WL, poses, LIDAR)
    return ranges


def test_figure_shows_histogram_thresholds_and_grid(tmp_path):
    params = VfhParams()
    path = tmp_path / "vfh.png"
    fig, result = plot_scan(gap_scan(), beam_angles(LIDAR), LIDAR.max_range_m,
                            np.array([1.0, -1.0]), params, path=path)
    assert isinstance(fig, Figure)
    grid_ax, hist_ax = fig.axes[:2]

    # Histogram: one bar per sector, heights = H_k at the sector's direction, coloured by the
    # binary histogram; the two threshold lines at tau_low and tau_high.
    bars = hist_ax.patches
    assert len(bars) == params.num_sectors
    for bar in bars:
        centre = bar.get_x() + bar.get_width() / 2
        k = int(round(math.radians(centre) / params.sector_rad)) % params.num_sectors
        np.testing.assert_allclose(bar.get_height(), result.primary_histogram[k])
        colour = BLOCKED_COLOUR if result.binary_histogram[k] else FREE_COLOUR
        np.testing.assert_allclose(bar.get_facecolor(), to_rgba(colour))
    horizontal = sorted(line.get_ydata()[0] for line in hist_ax.lines
                        if np.ptp(line.get_ydata()) == 0 and np.ptp(line.get_xdata()) > 0)
    np.testing.assert_allclose(horizontal, [params.tau_low, params.tau_high])
    assert result.binary_histogram.any() and not result.binary_histogram.all()

    # Grid: the image is the certainty grid (x along columns), centred on the robot.
    images = [im for im in grid_ax.get_children() if isinstance(im, AxesImage)]
    assert len(images) == 1
    np.testing.assert_array_equal(np.asarray(images[0].get_array()),
                                  result.certainty_grid.T)
    edge = (params.grid_half_cells + 0.5) * params.cell_size_m
    np.testing.assert_allclose(images[0].get_extent(), [-edge, edge, -edge, edge])
    # The target's returns were removed and drawn apart from the kept ones.
    assert result.removed_points_B.shape[0] > 5
    drawn = {line.get_label(): line.get_xydata() for line in grid_ax.lines}
    np.testing.assert_allclose(drawn["removed (target)"], result.removed_points_B)
    np.testing.assert_allclose(drawn["returns"], result.points_B)

    # The PNG: valid, the figure's size, not blank.
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    image = cv2.imread(str(path))
    assert image.shape[:2] == (500, 1200)
    assert image.std() > 10.0


def test_single_plots_on_new_axes():
    params = VfhParams()
    _, result = plot_scan(gap_scan(), beam_angles(LIDAR), LIDAR.max_range_m,
                          np.array([1.0, -1.0]), params)
    ax = plot_polar_histogram(result, params)
    assert len(ax.patches) == params.num_sectors
    ax = plot_local_grid(result, params)
    assert ax.get_xlim()[1] >= params.map_radius_m
