"""The planner's figures of one run: VFH+ at a chosen time (thesis figs. 4.1-4.2) and what
the planner and the controller did over time. Conventions as in
:mod:`follower.analysis.run_figures`."""

import math

import numpy as np
from matplotlib.figure import Figure

from follower.analysis.figure_style import (
    ESTIMATE_COLOUR,
    new_figure,
    scene_title,
    shade_status,
)
from follower.analysis.run_data import RunData, distance_bearing_channel, lidar_mount_xy_yaw
from follower.conventions import rotation_2d

# -- figs. 4.1, 4.2: VFH+ at a chosen time -----------------------------------------------


def closest_approach_time(run: RunData) -> float:
    """Time of the smallest clearance to an obstacle (the default moment for the VFH+ figure)."""
    clearance = run.recording["robot.clearance"]
    return float(clearance.t[int(np.argmin(clearance["min_distance_m"]))])


def vfh_inputs(run: RunData, time_s: float):
    """What the planner had at the scan nearest ``time_s``: ``(t_scan, ranges, angles,
    max_range_m, target_B, mount_xy_yaw, params)``.

    The target is the tracker's estimate moved into B with the odometry pose (what the
    planner reads); the beams are the run's lidar (``meta.json``'s ``lidar`` block, the rest
    of the lidar from the scene); the mount is ``meta.json``'s.
    """
    import dataclasses

    from follower.planning.vfh import VfhParams
    from follower.sensors.lidar import LidarParams, beam_angles

    rec = run.recording
    scans = rec["lidar.scan"]
    j = int(np.argmin(np.abs(scans.t - time_s)))
    t = float(scans.t[j])
    lidar = run.scene.follow.lidar if run.scene is not None else LidarParams()
    lidar = dataclasses.replace(lidar, **{k: run.meta["lidar"][k] for k in
                                          ("num_beams", "rate_hz", "max_range_m")})
    x, y, h = rec["robot.pose_odometry"].at(t)
    target_W = rec["tracker.estimate"].at(t)[:2]
    target_B = rotation_2d(-h) @ (target_W - [x, y])
    params = run.scene.follow.vfh if run.scene is not None else VfhParams()
    return (t, scans.data[j], beam_angles(lidar), float(lidar.max_range_m), target_B,
            lidar_mount_xy_yaw(run.meta), params)


def plot_vfh(run: RunData, time_s: float | None = None):
    """Thesis figs. 4.1-4.2: the local grid and the polar histogram at ``time_s``.

    One VFH+ step recomputed from the logged scan nearest ``time_s`` (default: the closest
    approach to an obstacle) with the odometry pose and the tracker estimate of that time
    (:func:`vfh_inputs`). The recomputed step has no hysteresis memory of the run, so its
    binary histogram can differ from the one the robot used; the recorded direction is in
    the title beside the recomputed one. Drawn by :mod:`follower.planning.vfh_plot`.

    Returns:
        ``(Figure, VfhResult)``.
    """
    from follower.planning.vfh_plot import plot_scan

    if time_s is None:
        time_s = closest_approach_time(run)
    t, ranges, angles, max_range_m, target_B, mount, params = vfh_inputs(run, time_s)
    fig, result = plot_scan(ranges, angles, max_range_m, target_B, params, mount_xy_yaw=mount)
    recorded = ""
    if "planner.steering" in run.recording:
        d = run.recording["planner.steering"].at(t)
        recorded = (f"; recorded: direction {math.degrees(d[0]):+.1f} deg, "
                    f"speed factor {d[2]:.2f}")
    fig.suptitle(f"{run.meta.get('scene_name', '')}: VFH+ at t = {t:.1f} s (thesis figs. "
                 f"4.1-4.2)\nrecomputed: direction {math.degrees(result.direction_rad):+.1f} deg, "
                 f"way {'free' if result.free_way else 'blocked'}, speed factor "
                 f"{result.speed_factor:.2f}{recorded}")
    return fig, result


# -- what the planner and the controller did over time --------------------------------------


def plot_steering(run: RunData) -> Figure:
    """The planner's and the controller's outputs over time (why the robot went where it went).

    Top: ``steering_direction`` (VFH+'s chosen direction in B) and ``tracker_bearing``
    [deg]; middle: ``speed_factor`` and ``free_way``; bottom: the controller's command
    ``command_v`` [m/s] and ``command_omega`` [rad/s].
    """
    rec = run.recording
    fig, axes = new_figure(figsize=(9, 7.5), nrows=3, sharex=True)
    steering = rec["planner.steering"]
    shade_status(axes[0], run)
    axes[0].plot(steering.t, np.degrees(steering["direction_rad"]), "-", color="black",
                 gid="steering_direction", label="VFH+ direction")
    db = distance_bearing_channel(rec)
    if db is not None:
        axes[0].plot(db.t, np.degrees(db["bearing_rad"]), "--", color=ESTIMATE_COLOUR,
                     gid="tracker_bearing", label="target bearing (tracker)")
    axes[0].set_ylabel("direction in B [deg]")
    axes[0].legend(fontsize=8, loc="best")
    shade_status(axes[1], run)
    axes[1].plot(steering.t, steering["speed_factor"], "-", color="tab:green",
                 gid="speed_factor", label="speed factor")
    axes[1].plot(steering.t, steering["free_way"], drawstyle="steps-post", color="tab:blue",
                 lw=0.8, gid="free_way", label="free way to the target")
    axes[1].set_ylim(-0.05, 1.05)
    axes[1].legend(fontsize=8, loc="best")
    command = rec["controller.command"]
    shade_status(axes[2], run)
    axes[2].plot(command.t, command["v_mps"], "-", gid="command_v", label="v [m/s]")
    axes[2].plot(command.t, command["omega_radps"], "-", gid="command_omega",
                 label="omega [rad/s]")
    axes[2].set_xlabel("t [s]")
    axes[2].legend(fontsize=8, loc="best")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].set_title(scene_title(run, "planner and controller"))
    return fig
