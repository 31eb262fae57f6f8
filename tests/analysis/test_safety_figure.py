"""The safety figure draws the follow law's and the applied speed, a band per rule acting
(sample-held, from ``safety.action``) and each passer-by's gap to the footprint of
meta.json, the target left out."""

import numpy as np
import pytest
from analysis_inputs import BRAKING_S, OBSTACLE_FROM_S, YIELDING_S
from test_run_figures import by_gid, xy

from follower.analysis import run_figures as rf
from follower.analysis.safety_figures import (
    NEAR_M,
    passer_by_gaps,
    passer_by_names,
    plot_safety,
    rule_intervals,
)
from follower.control.safety_params import BRAKING_CAP, OBSTACLE, YIELDING
from follower.evaluation.benchmark_metrics import INTRUSION_DISTANCE_M


def test_rule_intervals_are_the_sample_held_spans_of_each_rule(synthetic_run):
    spans = rule_intervals(synthetic_run)
    assert set(spans) == {YIELDING, BRAKING_CAP, OBSTACLE}
    assert spans[YIELDING] == [pytest.approx(YIELDING_S)]
    assert spans[BRAKING_CAP] == [pytest.approx(BRAKING_S)]
    end = float(synthetic_run.recording["safety.action"].t[-1])
    assert spans[OBSTACLE] == [pytest.approx((OBSTACLE_FROM_S, end))]


def test_gaps_are_each_passer_by_to_the_footprint_of_meta(synthetic_run):
    rec = synthetic_run.recording
    t, gaps = passer_by_gaps(synthetic_run)
    assert list(gaps) == ["bob"]  # alice is the target
    robot, bob = rec["robot.pose_true"], rec["person.bob.pose_true"].at(t)
    expected = np.hypot(bob[:, 0] - robot["x_m"], bob[:, 1] - robot["y_m"]) - 0.31
    np.testing.assert_allclose(gaps["bob"], expected)


def test_without_the_scene_the_target_is_the_person_at_the_marker(synthetic_run):
    synthetic_run.scene = None
    assert passer_by_names(synthetic_run) == ["bob"]


def test_safety_figure_draws_both_speeds_the_rule_bands_and_the_threshold(synthetic_run):
    rec = synthetic_run.recording
    fig = plot_safety(synthetic_run)
    np.testing.assert_array_equal(xy(by_gid(fig, "command_v"))[1],
                                  rec["controller.command"]["v_mps"])
    np.testing.assert_array_equal(xy(by_gid(fig, "applied_v"))[1],
                                  rec["robot.command"]["v_mps"])
    bands = [p for ax in fig.axes for p in ax.patches if p.get_gid() == f"rule_{YIELDING}"]
    assert len(bands) == 1
    x0, x1 = (bands[0].get_x(), bands[0].get_x() + bands[0].get_width())
    assert (x0, x1) == pytest.approx(YIELDING_S)
    threshold = xy(by_gid(fig, "intrusion_threshold"))[1]
    assert np.all(threshold == INTRUSION_DISTANCE_M)
    gap = xy(by_gid(fig, "gap_bob"))[1]
    assert np.min(gap) < NEAR_M
    np.testing.assert_allclose(gap, passer_by_gaps(synthetic_run)[1]["bob"])


def test_run_figures_has_the_safety_figure_only_with_its_channels(synthetic_run):
    assert "safety" in rf.run_figures(synthetic_run)
    synthetic_run.recording.pop("safety.action")
    assert "safety" not in rf.run_figures(synthetic_run)
