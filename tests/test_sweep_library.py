"""The pure parts of sweeps: --set parsing and grids, intervals, the run table."""

import numpy as np
import pytest

from follower.errors import UserError
from follower.sweep.overrides import apply_overrides, combinations, parse_set
from follower.sweep.stats import describe, quantile_interval, wilson_interval
from follower.sweep.table import read_runs_csv, summarize, write_runs_csv


def test_parse_set_reads_yaml_values_and_lists():
    assert parse_set("follow.controller.distance_pid.kp=0.8,1.0,1.2") == \
        ("follow.controller.distance_pid.kp", [0.8, 1.0, 1.2])
    assert parse_set("robot.start_xy_m=[0, 0],[1.5, 0]") == \
        ("robot.start_xy_m", [[0, 0], [1.5, 0]])
    assert parse_set("follow.detector.detector=aruco,correlation")[1] == \
        ["aruco", "correlation"]
    assert parse_set("passers_by[0].path.speed_mps=1.1")[1] == [1.1]


@pytest.mark.parametrize("option, message", [
    ("follow.controller.distance_pid.kq=1", "unknown field 'kq' of PidGains"),
    ("follow.tracker.offset_s=0.1", "is not set in a scene"),
    ("follow.controller.distance_pid.kp[0]=1", "not a list"),
    ("robot.start_xy_m.x=1", "inside a value"),
    ("nonsense", "expected KEY=V1,V2"),
    ("follow..kp=1", "is not a field name"),
])
def test_bad_keys_are_one_line_errors(option, message):
    with pytest.raises(UserError, match=message.replace("[", r"\[")):
        parse_set(option)


def test_combinations_are_the_grid_in_order():
    grid = combinations([("a", [1, 2]), ("b", ["x", "y", "z"])])
    assert len(grid) == 6
    assert grid[0] == {"a": 1, "b": "x"} and grid[-1] == {"a": 2, "b": "z"}
    assert combinations([]) == [{}]
    with pytest.raises(UserError, match="twice"):
        combinations([("a", [1]), ("a", [2])])


def test_apply_overrides_sets_nested_keys_on_a_copy():
    data = {"follow": {"controller": {"distance_pid": {"kp": 1.0}}},
            "passers_by": [{"path": {"speed_mps": 1.0}}]}
    out = apply_overrides(data, {"follow.controller.distance_pid.kp": 2.0,
                                 "passers_by[0].path.speed_mps": 0.5,
                                 "follow.vfh.sector_deg": 10.0})
    assert out["follow"]["controller"]["distance_pid"]["kp"] == 2.0
    assert out["passers_by"][0]["path"]["speed_mps"] == 0.5
    assert out["follow"]["vfh"] == {"sector_deg": 10.0}
    assert data["follow"]["controller"]["distance_pid"]["kp"] == 1.0  # the input is intact
    with pytest.raises(UserError, match=r"no item \[3\]"):
        apply_overrides(data, {"passers_by[3].path.speed_mps": 1.0})


def test_wilson_interval_known_values():
    low, high = wilson_interval(50, 50)
    assert low == pytest.approx(0.9287, abs=1e-4) and high == 1.0
    low, high = wilson_interval(10, 20)
    assert (low, high) == pytest.approx((0.2993, 0.7007), abs=1e-4)


def test_quantile_intervals_cover_the_true_quantile_95_percent_of_the_time():
    rng = np.random.default_rng(0)
    trials, n = 400, 50
    for q, true in ((0.5, 0.0), (0.95, 1.6448536)):
        covered = 0
        for _ in range(trials):
            low, high = quantile_interval(rng.normal(size=n), q)
            covered += (low is None or low <= true) and (high is None or true <= high)
        assert covered / trials >= 0.93, q  # >= 95 % by construction, minus sampling noise


def test_p95_of_few_runs_has_no_upper_bound():
    low, high = quantile_interval(np.arange(10.0), 0.95)
    assert high is None and low is not None


def test_describe_ignores_missing_values():
    d = describe([1.0, None, 3.0, float("nan"), 2.0])
    assert d["n"] == 3 and d["median"] == 2.0 and d["mean"] == 2.0
    assert d["mean_ci95"][0] <= 2.0 <= d["mean_ci95"][1]


def test_runs_csv_round_trip_and_summary(tmp_path):
    rows = [{"run_id": f"s-c00-s{k}", "scene": "s", "variant_seed": k, "kp": 0.8,
             "success": k != 2, "mean_distance_m": 1.0 + 0.1 * k, "error": ""}
            for k in range(4)]
    rows.append({"run_id": "s-c00-s4", "scene": "s", "variant_seed": 4, "kp": 0.8,
                 "error": "RuntimeError: boom"})
    write_runs_csv(tmp_path / "runs.csv", rows, ["kp"])
    back = read_runs_csv(tmp_path / "runs.csv")
    assert [r["success"] for r in back] == [True, True, False, True, None]
    assert back[1]["mean_distance_m"] == pytest.approx(1.1) and back[4]["error"] == \
        "RuntimeError: boom"
    (group,) = summarize(back, ["kp"])
    assert group["n"] == 5 and group["failed"] == 1 and group["set"] == {"kp": 0.8}
    assert group["success_rate"]["value"] == pytest.approx(0.75)
    assert group["metrics"]["mean_distance_m"]["median"] == pytest.approx(1.15)
