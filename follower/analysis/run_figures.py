"""The thesis's figures of one run (figs. 4.1-4.2, 5.3-5.6, 5.8), from a loaded run folder.

The planner's (VFH+ and steering) are in :mod:`follower.analysis.planner_figures`, the
safety layer's in :mod:`follower.analysis.safety_figures`, the shared pieces in
:mod:`follower.analysis.figure_style`; all are re-exported here.

Every function takes a :class:`~follower.analysis.run_data.RunData` and returns a
``matplotlib.figure.Figure`` (object API on an Agg canvas: no pyplot, no display; safe in
scripts, tests and notebooks, where ``display(fig)`` shows it). Each drawn series carries a
``gid`` (``line.get_gid()``) named in the function's docstring, so a caller (or a test) can
find the data behind a line.

Frames: the recording's poses are in W; the scene's obstacles are moved from S into W with
``meta.json``'s ``world_frame_in_scene``; the detector measures from the camera, whose mount
comes from ``meta.json``'s ``robot`` block (:mod:`follower.analysis.run_data`).
Grey bands mark where the track was COASTING (marker not seen, predicting), red ones where
it was LOST.
"""

import math

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle
from matplotlib.transforms import Affine2D

from follower.analysis.figure_style import (  # noqa: F401  (re-exported)
    ESTIMATE_COLOUR,
    ODOMETRY_COLOUR,
    ROBOT_COLOUR,
    STATUS_BANDS,
    TARGET_COLOUR,
    new_figure,
    scene_title,
    shade_status,
)
from follower.analysis.planner_figures import (  # noqa: F401  (re-exported)
    closest_approach_time,
    plot_steering,
    plot_vfh,
    vfh_inputs,
)
from follower.analysis.run_data import (
    RunData,
    camera_xy_B,
    distance_bearing_channel,
    loss_times,
    scene_to_world,
    world_frame,
)
from follower.analysis.safety_figures import (  # noqa: F401  (re-exported)
    SAFETY_CHANNELS,
    passer_by_gaps,
    plot_safety,
    rule_intervals,
)
from follower.conventions import TrackStatus
from follower.evaluation.metrics import seen_frames, true_distance_bearing


def frame_times(run: RunData) -> tuple[np.ndarray, np.ndarray]:
    """``(stamps, rows)`` of the frames in which the target was detected
    (:func:`~follower.evaluation.metrics.seen_frames`)."""
    return seen_frames(run.recording)


def _reference_distance_m(run: RunData) -> float:
    if run.scene is not None:
        return float(run.scene.follow.controller.reference_distance_m)
    return 1.0


# -- fig. 5.8: paths ----------------------------------------------------------------------


def _draw_obstacles(ax, run: RunData) -> None:
    if run.scene is None:
        return
    _, _, yaw_W = world_frame(run.meta)
    for ob in run.scene.obstacles:
        centre = scene_to_world(run.meta, ob.xy_m)
        style = dict(facecolor=ob.rgba[:3], edgecolor="black" if ob.solid else ob.rgba[:3],
                     alpha=0.8 if ob.solid else 0.3, hatch=None if ob.solid else "..",
                     gid=f"obstacle.{ob.name}", lw=0.5)
        if ob.shape == "box":
            lx, ly = ob.size_m[0], ob.size_m[1]
            patch = Rectangle((-lx / 2, -ly / 2), lx, ly, **style)
            patch.set_transform(Affine2D().rotate(math.radians(ob.yaw_deg) - yaw_W)
                                .translate(*centre) + ax.transData)
        else:
            patch = Circle(tuple(centre), ob.size_m[0], **style)
        ax.add_patch(patch)
        ax.annotate(ob.name, centre, fontsize=7, ha="center", va="center")


def plot_paths(run: RunData) -> Figure:
    """Thesis fig. 5.8: every path in the world frame W, the obstacles, where the marker
    was lost and found again.

    Series (``gid``): ``robot_true``, ``robot_odometry``, ``target_true`` (the target marker),
    ``estimate`` (the tracker's estimate, from the first real one), ``person.<name>`` (every
    other person), ``robot_at_loss`` / ``target_at_loss`` (where each was when the track went
    LOST), ``target_at_reacquisition`` (where the marker was when it was seen again),
    ``closest_approach`` (the robot where its clearance was smallest); patches
    ``obstacle.<name>`` (solid filled, foliage hatched).
    """
    rec = run.recording
    fig, ax = new_figure(figsize=(9, 7))
    _draw_obstacles(ax, run)
    target_person = run.scene.target.name if run.scene is not None and run.scene.target \
        else None
    for name in sorted(n for n in rec if n.startswith("person.") and n.endswith(".pose_true")):
        person = name.split(".")[1]
        if person == target_person:
            continue
        ch = rec[name]
        ax.plot(ch["x_m"], ch["y_m"], "-", lw=1, alpha=0.6, gid=f"person.{person}",
                label=person)
        ax.plot(ch["x_m"][-1:], ch["y_m"][-1:], "o", ms=4, alpha=0.6, color="0.4")
    if "leader.pose_true" in rec:
        ch = rec["leader.pose_true"]
        ax.plot(ch["x_m"], ch["y_m"], "-", lw=1, gid="leader", label="leader")
    true = rec["robot.pose_true"]
    ax.plot(true["x_m"], true["y_m"], "-", color=ROBOT_COLOUR, lw=1.5, gid="robot_true",
            label="robot (truth)")
    if "robot.pose_odometry" in rec:
        odo = rec["robot.pose_odometry"]
        ax.plot(odo["x_m"], odo["y_m"], "--", color=ODOMETRY_COLOUR, lw=1,
                gid="robot_odometry", label="robot (odometry)")
    if "target.marker.pose_true" in rec:
        marker = rec["target.marker.pose_true"]
        ax.plot(marker["x_m"], marker["y_m"], "-", color=TARGET_COLOUR, lw=1.5,
                gid="target_true", label="target marker (truth)")
    if "tracker.estimate" in rec and "tracker.status" in rec:
        est, status = rec["tracker.estimate"], rec["tracker.status"]
        started = status["status"] > TrackStatus.WAITING + 0.5
        if np.any(started):
            keep = est.t >= status.t[np.argmax(started)]
            ax.plot(est["x_m"][keep], est["y_m"][keep], ":", color=ESTIMATE_COLOUR, lw=1.2,
                    gid="estimate", label="tracker estimate")
        lost_t, found_t = loss_times(rec)
        if len(lost_t):
            r = true.at(lost_t)
            m = rec["target.marker.pose_true"].at(lost_t)
            ax.plot(r[:, 0], r[:, 1], "X", color="tab:red", ms=10, gid="robot_at_loss",
                    label="robot when the track was lost")
            ax.plot(m[:, 0], m[:, 1], "X", color="tab:purple", ms=10, gid="target_at_loss",
                    label="marker when the track was lost")
            found = found_t[np.isfinite(found_t)]
            if len(found):
                f = rec["target.marker.pose_true"].at(found)
                ax.plot(f[:, 0], f[:, 1], "o", mfc="none", mec="tab:green", ms=11, mew=2,
                        gid="target_at_reacquisition", label="marker when seen again")
    if "robot.clearance" in rec:
        clearance = rec["robot.clearance"]
        k = int(np.argmin(clearance["min_distance_m"]))
        p = true.at(clearance.t[k:k + 1])
        ax.plot(p[:, 0], p[:, 1], "s", mfc="none", mec="black", ms=9, gid="closest_approach",
                label=f"closest approach ({clearance['min_distance_m'][k]:.2f} m, "
                      f"t = {clearance.t[k]:.1f} s)")
    ax.plot([0.0], [0.0], "k^", ms=8)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x_W [m]")
    ax.set_ylabel("y_W [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    ax.set_title(scene_title(run, "paths in the world frame W (thesis fig. 5.8)"))
    return fig


# -- fig. 5.3: Kalman estimate vs truth -------------------------------------------------


def plot_estimate(run: RunData) -> Figure:
    """Thesis fig. 5.3: the target's position, the Kalman estimate against the truth.

    Axes: x (top) and y (middle) over time, ``estimate_x`` / ``estimate_y`` (the recorded
    ``tracker.estimate``) against ``true_x`` / ``true_y`` (``target.marker.pose_true``); the
    bottom axes the distance between them, ``estimate_error``, from the first real estimate
    (before it the estimate is the WAITING placeholder ahead of the robot).
    """
    rec = run.recording
    est, marker = rec["tracker.estimate"], rec["target.marker.pose_true"]
    fig, axes = new_figure(figsize=(9, 8), nrows=3, sharex=True)
    for ax, field in zip(axes[:2], ("x_m", "y_m"), strict=True):
        shade_status(ax, run)
        ax.plot(marker.t, marker[field], "-", color=TARGET_COLOUR, lw=1.5,
                gid=f"true_{field[0]}", label=f"true {field[0]}")
        ax.plot(est.t, est[field], "--", color=ESTIMATE_COLOUR, lw=1.2,
                gid=f"estimate_{field[0]}", label=f"Kalman {field[0]}")
        ax.set_ylabel(f"{field[0]}_W [m]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8, ncol=4, loc="best")
    status = rec["tracker.status"]
    started = status["status"] > TrackStatus.WAITING + 0.5
    ax = axes[2]
    shade_status(ax, run)
    if np.any(started):
        keep = est.t >= status.t[np.argmax(started)]
        t = est.t[keep]
        error = np.linalg.norm(est.data[keep, :2] - marker.at(t)[:, :2], axis=1)
        ax.plot(t, error, "-", color="tab:brown", gid="estimate_error",
                label="|estimate - truth|")
    mean_error = run.metrics.get("mean_estimate_error_m")
    if mean_error is not None:
        ax.axhline(mean_error, color="tab:brown", ls=":", gid="mean_estimate_error",
                   label=f"mean {mean_error:.2f} m (metrics; thesis 0.32 m)")
    ax.set_ylabel("error [m]")
    ax.set_xlabel("t [s]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    axes[0].set_title(scene_title(run, "target position, Kalman estimate vs truth "
                                        "(thesis fig. 5.3)"))
    return fig


# -- figs. 5.4, 5.5: distance and bearing ------------------------------------------------


def plot_distance(run: RunData) -> Figure:
    """Thesis fig. 5.4: the distance to the marker, measured vs truth vs the reference.

    Series (``gid``): ``true_range_camera`` (true horizontal range from the camera, which is
    what the detector measures, at every log time), ``measured_range`` (the detector's range,
    one point per detected frame, at the frame's time), ``true_distance`` (robot base to
    marker, the metric's ``mean_distance_m``), ``tracker_distance`` (the tracker's forward
    distance d of eq. 3.21, the controller's input) and ``reference`` (d_ref).
    """
    rec = run.recording
    meas = rec["detector.measurement"]
    camera = camera_xy_B(run.meta)
    fig, ax = new_figure(figsize=(9, 4))
    shade_status(ax, run)
    range_true, _ = true_distance_bearing(rec, meas.t, tuple(camera))
    distance_true, _ = true_distance_bearing(rec, meas.t)
    ax.plot(meas.t, distance_true, "-", color="0.5", lw=1, gid="true_distance",
            label="true distance (robot base)")
    ax.plot(meas.t, range_true, "-", color="black", lw=1.2, gid="true_range_camera",
            label="true range from the camera")
    stamps, rows = frame_times(run)
    ax.plot(stamps, meas["range_m"][rows], ".", color="tab:blue", ms=3,
            gid="measured_range", label="measured (detector)")
    db = distance_bearing_channel(rec)
    if db is not None:
        ax.plot(db.t, db["distance_m"], "-", color=ESTIMATE_COLOUR, lw=0.8, alpha=0.8,
                gid="tracker_distance", label="tracker d (eq. 3.21)")
    reference = _reference_distance_m(run)
    ax.axhline(reference, color="tab:green", ls="--", gid="reference",
               label=f"reference {reference:g} m")
    mean = run.metrics.get("mean_distance_m")
    title = "distance to the marker (thesis fig. 5.4)"
    if mean is not None:
        title += f"; mean {mean:.2f} m (thesis 0.95 m)"
    ax.set_title(scene_title(run, title))
    ax.set_xlabel("t [s]")
    ax.set_ylabel("distance [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    return fig


def plot_bearing(run: RunData) -> Figure:
    """Thesis fig. 5.5: the bearing of the marker (positive left), measured vs truth vs 0.

    Series (``gid``): ``true_bearing_camera`` (true bearing from the camera at every log
    time), ``measured_bearing`` (the detector's, one point per detected frame),
    ``true_bearing_at_frames`` (the true bearing from the robot base at those frames, whose
    mean is the metric ``mean_bearing_rad``), ``tracker_bearing`` (the tracker's phi, the
    controller's input) and ``reference`` (0).
    """
    rec = run.recording
    meas = rec["detector.measurement"]
    camera = camera_xy_B(run.meta)
    fig, ax = new_figure(figsize=(9, 4))
    shade_status(ax, run)
    _, phi_true = true_distance_bearing(rec, meas.t, tuple(camera))
    ax.plot(meas.t, phi_true, "-", color="black", lw=1.2, gid="true_bearing_camera",
            label="true from the camera")
    stamps, rows = frame_times(run)
    ax.plot(stamps, meas["bearing_rad"][rows], ".", color="tab:blue", ms=3,
            gid="measured_bearing", label="measured (detector)")
    _, phi_base = true_distance_bearing(rec, stamps)
    ax.plot(stamps, phi_base, ".", color="0.5", ms=2, gid="true_bearing_at_frames",
            label="true from the base, at detected frames")
    db = distance_bearing_channel(rec)
    if db is not None:
        ax.plot(db.t, db["bearing_rad"], "-", color=ESTIMATE_COLOUR, lw=0.8, alpha=0.8,
                gid="tracker_bearing", label="tracker phi")
    ax.axhline(0.0, color="tab:green", ls="--", gid="reference", label="reference 0")
    mean = run.metrics.get("mean_bearing_rad")
    title = "bearing of the marker, positive left (thesis fig. 5.5)"
    if mean is not None:
        title += f"; mean {mean:.4f} rad (thesis 0.0023)"
    ax.set_title(scene_title(run, title))
    ax.set_xlabel("t [s]")
    ax.set_ylabel("bearing [rad]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    return fig


# -- fig. 5.6: odometry ------------------------------------------------------------------


def plot_odometry(run: RunData) -> Figure:
    """Thesis fig. 5.6: the robot's position from odometry against the truth.

    Left, the paths in W: ``robot_true``, ``robot_odometry``. Right, over time:
    ``position_error`` (|odometry - truth| [cm], truth interpolated at the odometry's times)
    and ``heading_error`` ([deg], right axis).
    """
    rec = run.recording
    true, odo = rec["robot.pose_true"], rec["robot.pose_odometry"]
    fig, (ax, ax_err) = new_figure(figsize=(11, 4.5), ncols=2, width_ratios=[1, 1.2])
    ax.plot(true["x_m"], true["y_m"], "-", color=ROBOT_COLOUR, gid="robot_true",
            label="truth")
    ax.plot(odo["x_m"], odo["y_m"], "--", color=ODOMETRY_COLOUR, gid="robot_odometry",
            label="odometry")
    ax.set_aspect("equal")
    ax.set_xlabel("x_W [m]")
    ax.set_ylabel("y_W [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("robot position (thesis fig. 5.6)")
    truth_at = true.at(odo.t)
    heading_true = np.interp(odo.t, true.t, np.unwrap(true["heading_rad"]))
    error_cm = 100.0 * np.linalg.norm(odo.data[:, :2] - truth_at[:, :2], axis=1)
    heading_error = np.degrees(np.angle(np.exp(1j * (odo["heading_rad"] - heading_true))))
    ax_err.plot(odo.t, error_cm, "-", color="tab:red", gid="position_error",
                label="|odometry - truth| [cm]")
    ax_err.set_xlabel("t [s]")
    ax_err.set_ylabel("position error [cm]")
    ax_err.grid(True, alpha=0.3)
    ax_h = ax_err.twinx()
    ax_h.plot(odo.t, heading_error, "-", color="tab:purple", lw=0.8, gid="heading_error",
              label="heading error [deg]")
    ax_h.set_ylabel("heading error [deg]")
    final = run.metrics.get("odometry_error_m")
    ax_err.set_title(f"odometry error (final {100 * final:.2f} cm)" if final is not None
                     else "odometry error")
    lines = ax_err.get_lines() + ax_h.get_lines()
    ax_err.legend(lines, [line.get_label() for line in lines], fontsize=8, loc="upper left")
    fig.suptitle(scene_title(run, "odometry vs truth"))
    return fig


RUN_FIGURES = {
    "paths": plot_paths,
    "estimate": plot_estimate,
    "distance": plot_distance,
    "bearing": plot_bearing,
    "odometry": plot_odometry,
    "vfh": lambda run: plot_vfh(run)[0],
    "steering": plot_steering,
    "safety": plot_safety,
}
"""File stem -> figure function of a run report (follow-only figures are skipped for a
scripted drive: see :func:`run_figures`)."""

FOLLOW_ONLY = ("estimate", "distance", "bearing", "vfh", "steering", "safety")


def run_figures(run: RunData) -> dict[str, Figure]:
    """Every figure of :data:`RUN_FIGURES` the run has the channels for, by file stem."""
    follows = all(name in run.recording for name in (
        "detector.measurement", "tracker.estimate", "tracker.status", "lidar.scan",
        "planner.steering", "target.marker.pose_true"))
    has_safety = all(name in run.recording for name in SAFETY_CHANNELS)
    return {name: make(run) for name, make in RUN_FIGURES.items()
            if (follows or name not in FOLLOW_ONLY) and (has_safety or name != "safety")}
