"""What the safety layer did in one run, and how near the other people came: the figure
to read first when a sweep shows intrusion, a contact or a slow run among passers-by.

The follow law's speed (``controller.command``) against what reached the wheels
(``robot.command``: after the safety layer and the drive's limits), with a band wherever a
rule of :mod:`follower.control.safety` acted (``safety.action``); below, each passer-by's
gap from the robot's footprint to their centre (true poses, as the benchmark's
``other_person_intrusion_s`` measures it) with the intrusion threshold. Conventions as in
:mod:`follower.analysis.run_figures`.
"""

import numpy as np
from matplotlib.figure import Figure

from follower.analysis.figure_style import new_figure, scene_title, shade_status
from follower.analysis.run_data import RunData, held_intervals
from follower.control.safety_params import (
    BRAKING_CAP,
    GIVING_WAY,
    OBSTACLE,
    REAR_BLOCKED,
    YIELDING,
)
from follower.evaluation.benchmark_metrics import INTRUSION_DISTANCE_M, footprint_gaps

SAFETY_CHANNELS = ("controller.command", "robot.command", "safety.action", "robot.pose_true")
"""The channels :func:`plot_safety` needs."""

RULE_BANDS = {BRAKING_CAP: ("tab:orange", "braking cap (1)"),
              GIVING_WAY: ("tab:purple", "giving way (2)"),
              YIELDING: ("tab:green", "yielding to a walker (3)"),
              REAR_BLOCKED: ("tab:brown", "rear blocked (4)"),
              OBSTACLE: ("tab:red", "obstacle on the arc (5)")}
"""Safety rule -> (colour, label) of its bands."""

NEAR_M = 2.0
"""Passers-by whose gap never falls below this are not drawn [m]."""


def rule_intervals(run: RunData) -> dict[int, list[tuple[float, float]]]:
    """``{rule: [(t_start, t_end)]}`` over which each rule of :data:`RULE_BANDS` acted
    (``safety.action``, sample-held to the next sample)."""
    action = run.recording["safety.action"]
    rule = np.rint(action["rule"]).astype(int)
    spans = {r: held_intervals(action.t, rule == r) for r in RULE_BANDS}
    return {r: s for r, s in spans.items() if s}


def passer_by_names(run: RunData) -> list[str]:
    """The people who are not the target: the scene's passers-by, or without the scene
    every ``person.<name>.pose_true`` channel but the target's (the one nearest the
    target marker at the start)."""
    if run.scene is not None:
        return [p.name for p in run.scene.passers_by]
    rec = run.recording
    names = [n[len("person."):-len(".pose_true")] for n in rec
             if n.startswith("person.") and n.endswith(".pose_true")]
    if "target.marker.pose_true" in rec and names:
        marker = rec["target.marker.pose_true"].data[0, :2]
        target = min(names, key=lambda n: np.hypot(
            *(rec[f"person.{n}.pose_true"].data[0, :2] - marker)))
        names.remove(target)
    return names


def passer_by_gaps(run: RunData) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """``(t, {name: gap})``: each passer-by's centre to the robot's footprint (a circle of
    ``meta.json``'s ``footprint_radius_m`` about the base) [m], at the robot's samples
    (:func:`~follower.evaluation.benchmark_metrics.footprint_gaps`)."""
    footprint = float(run.meta["robot"]["footprint_radius_m"])
    return run.recording["robot.pose_true"].t, footprint_gaps(
        run.recording, passer_by_names(run), footprint)


def plot_safety(run: RunData) -> Figure:
    """The safety layer over time (module docstring).

    Top: the follow law's ``command_v`` and the ``applied_v`` [m/s], a band per rule acting
    (gid ``rule_<n>``); bottom: ``gap_<name>`` for each passer-by who comes within
    :data:`NEAR_M`, and ``intrusion_threshold`` at
    :data:`~follower.evaluation.benchmark_metrics.INTRUSION_DISTANCE_M`.
    """
    rec = run.recording
    fig, axes = new_figure(figsize=(9, 6), nrows=2, sharex=True)
    shade_status(axes[0], run)
    for rule, spans in rule_intervals(run).items():
        colour, label = RULE_BANDS[rule]
        for k, (a, b) in enumerate(spans):
            axes[0].axvspan(a, b, color=colour, alpha=0.18, lw=0, gid=f"rule_{rule}",
                            label=label if k == 0 else None)
    command, applied = rec["controller.command"], rec["robot.command"]
    axes[0].plot(command.t, command["v_mps"], "-", color="0.45", lw=1.0, gid="command_v",
                 label="follow law's v")
    axes[0].plot(applied.t, applied["v_mps"], "-", color="black", lw=1.4, gid="applied_v",
                 label="applied v (after safety and drive)")
    axes[0].set_ylabel("forward speed [m/s]")
    axes[0].legend(fontsize=7, loc="best", ncol=2)
    t, gaps = passer_by_gaps(run)
    shade_status(axes[1], run)
    for name, gap in gaps.items():
        if len(gap) and np.min(gap) < NEAR_M:
            axes[1].plot(t, gap, "-", lw=1.0, gid=f"gap_{name}", label=name)
    axes[1].axhline(INTRUSION_DISTANCE_M, color="tab:red", ls="--", lw=1.0,
                    gid="intrusion_threshold", label="intrusion")
    axes[1].set_ylim(0.0, NEAR_M + 0.5)
    axes[1].set_ylabel("footprint to a passer-by [m]")
    axes[1].set_xlabel("t [s]")
    axes[1].legend(fontsize=7, loc="best", ncol=2)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    intrusion = run.metrics.get("other_person_intrusion_s")
    what = "safety layer" + (f" (intrusion {intrusion:.2f} s)" if intrusion else "")
    axes[0].set_title(scene_title(run, what))
    return fig
