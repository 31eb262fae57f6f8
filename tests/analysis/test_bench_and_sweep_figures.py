"""The bench figure draws the results' rate curves and limits; the sweep figures draw every
finished run's metric per group, the summary's means and the success rates."""

import numpy as np
from analysis_inputs import SET_KEY, sweep_rows

from follower.analysis.bench_figures import plot_detection_rates
from follower.analysis.sweep_plots import (
    load_sweep,
    plot_success_rate,
    plot_sweep,
    plot_sweep_distributions,
    success_rates,
)


def bench_results() -> dict:
    return {
        "distances_m": [0.5, 1.0, 2.0, 4.0], "yaws_deg": [0.0, 40.0, 70.0],
        "params": {"stable_rate": 0.95, "yaw_sweep_distance_m": 1.5},
        "thesis": {"correlation": {"max_distance_m": 3.5, "stable_distance_m": 3.5,
                                   "max_yaw_deg": 60.0, "stable_yaw_deg": 60.0},
                   "aruco": {"max_distance_m": 5.4, "stable_distance_m": 3.8,
                             "max_yaw_deg": 70.0, "stable_yaw_deg": 55.0}},
        "detectors": {
            "correlation": {"distance_rates": [1.0, 1.0, 0.5, 0.0], "yaw_rates": [1, 0.75, 0],
                            "max_distance_m": 2.0, "stable_distance_m": 1.0,
                            "max_yaw_deg": 40.0, "stable_yaw_deg": 0.0},
            "aruco": {"distance_rates": [1.0, 1.0, 1.0, 0.25], "yaw_rates": [1, 1, 0.5],
                      "max_distance_m": 4.0, "stable_distance_m": 2.0, "max_yaw_deg": 70.0,
                      "stable_yaw_deg": None}}}


def lines(fig, gid):
    return [ln for ax in fig.axes for ln in ax.lines if ln.get_gid() == gid]


def test_bench_figure_draws_each_detectors_rates_and_both_limits():
    results = bench_results()
    fig = plot_detection_rates(results)
    for name, r in results["detectors"].items():
        (distance,) = lines(fig, f"{name}_distance")
        np.testing.assert_array_equal(distance.get_xdata(), results["distances_m"])
        np.testing.assert_array_equal(distance.get_ydata(), r["distance_rates"])
        (yaw,) = lines(fig, f"{name}_yaw")
        np.testing.assert_array_equal(yaw.get_xdata(), results["yaws_deg"])
        np.testing.assert_array_equal(yaw.get_ydata(), r["yaw_rates"])
        (ours,) = lines(fig, f"{name}_stable_distance")
        np.testing.assert_allclose(ours.get_xdata(), [r["stable_distance_m"]] * 2)
        (theirs,) = lines(fig, f"{name}_thesis_max_yaw")
        np.testing.assert_allclose(theirs.get_xdata(),
                                   [results["thesis"][name]["max_yaw_deg"]] * 2)
    assert not lines(fig, "aruco_stable_yaw")  # a limit the bench did not reach: no line
    assert {tuple(ln.get_ydata()) for ln in lines(fig, "stable_rate")} == {(0.95, 0.95)}


def scatter(fig, gid):
    found = [c for ax in fig.axes for c in ax.collections if c.get_gid() == gid]
    assert len(found) == 1, gid
    return found[0].get_offsets()


def test_sweep_figure_draws_every_finished_run_per_group(sweep_dir):
    sweep = load_sweep(sweep_dir)
    assert sweep.set_keys == [SET_KEY]
    groups = [("empty", 0.8), ("empty", 1.2), ("thesis_park", 0.8), ("thesis_park", 1.2)]
    assert sweep.groups == groups
    assert "mean_distance_m" in sweep.metric_keys and SET_KEY not in sweep.metric_keys
    fig = plot_sweep(sweep, metrics=["mean_distance_m", "collisions"])
    rows = sweep_rows()
    for k, (scene, kp) in enumerate(groups):
        finished = [r for r in rows if r["scene"] == scene and r[SET_KEY] == kp
                    and not r["error"]]
        for metric in ("mean_distance_m", "collisions"):
            offsets = scatter(fig, f"runs.{metric}.{k}")
            np.testing.assert_allclose(offsets[:, 1], [r[metric] for r in finished])
            np.testing.assert_allclose(offsets[:, 0].mean(), k + 1)
        # The summary's mean with its interval, beside the points.
        (mean,) = lines(fig, f"summary.mean_distance_m.{k}")
        np.testing.assert_allclose(np.asarray(mean.get_ydata(), float),
                                   [np.mean([r["mean_distance_m"] for r in finished])])
    # The failed run (empty, kp 1.2, seed 2) is left out: two points in that group.
    assert len(scatter(fig, "runs.mean_distance_m.1")) == 2
    assert [ax.get_title() for ax in fig.axes if ax.get_visible()] == \
        ["mean_distance_m", "collisions"]


def test_sweep_rows_in_memory_draw_the_same_figure():
    rows = sweep_rows()
    fig = plot_sweep_distributions(rows, [SET_KEY], metrics=["path_length_m"])
    np.testing.assert_allclose(scatter(fig, "runs.path_length_m.2")[:, 1], [0.5, 0.6, 0.7])


def test_success_rates_are_the_summarys_with_their_intervals(sweep_dir):
    sweep = load_sweep(sweep_dir)
    rates = success_rates(sweep)
    for group, (value, lo, hi) in zip(sweep.groups, rates, strict=True):
        entry = sweep.summary_group(group)
        assert value == entry["success_rate"]["value"]
        assert [lo, hi] == entry["success_rate"]["ci95"]
    # seeds 0 and 2 succeed, seed 1 does not; the failed run does not count.
    np.testing.assert_allclose([r[0] for r in rates], [2 / 3, 1 / 2, 2 / 3, 2 / 3])
    fig = plot_success_rate(sweep)
    bars = fig.axes[0].patches
    np.testing.assert_allclose([b.get_height() for b in bars], [r[0] for r in rates])
    # Without a summary, the share of finished runs with success.
    (sweep_dir / "summary.json").unlink()
    bare = load_sweep(sweep_dir)
    assert bare.set_keys == [SET_KEY]  # the dotted column
    np.testing.assert_allclose([r[0] for r in success_rates(bare)], [2 / 3, 1 / 2, 2 / 3, 2 / 3])
