"""``follower compare``: two sweeps paired run by run (same scene and variant seed)."""

import math

import numpy as np
import pytest

from diagrams.cli import main
from follower.analysis.compare import compare_runs, comparison_markdown, select, sign_test_p
from follower.errors import UserError
from follower.sweep.table import write_runs_csv


def _run(scene, seed, **metrics):
    return {"run_id": f"{scene}-c00-s{seed}", "scene": scene, "variant_seed": seed,
            "error": None, **metrics}


def test_the_sign_test_is_the_exact_binomial_tail_doubled():
    # 9 of 10 lower: 2 (C(10,0) + C(10,1)) / 2^10 = 22 / 1024.
    assert sign_test_p(9, 1) == pytest.approx(22 / 1024)
    assert sign_test_p(1, 9) == sign_test_p(9, 1)
    assert sign_test_p(5, 5) == 1.0  # capped at 1
    assert sign_test_p(0, 0) == 1.0
    assert sign_test_p(6, 0) == pytest.approx(2 / 64)


def test_runs_pair_by_scene_and_seed_and_ties_stay_out_of_the_sign_test():
    rng = np.random.default_rng(0)
    base = rng.uniform(1.0, 1.5, 12)
    a = [_run("park", s, mean_distance_m=float(x)) for s, x in enumerate(base)]
    # B: 0.02 lower in seeds 0-7, the same to the bit in 8-10, higher in 11; and a seed
    # A does not have (never paired).
    shift = [-0.02] * 8 + [0.0] * 3 + [0.05]
    b = [_run("park", s, mean_distance_m=float(x + d)) for s, (x, d) in
         enumerate(zip(base, shift, strict=True))] + [_run("park", 99, mean_distance_m=9.0)]
    (row,) = compare_runs(select(a, [], {}, "A"), select(b, [], {}, "B"),
                          ["mean_distance_m"])["park"]
    assert (row.n, row.lower, row.higher, row.same) == (12, 8, 1, 3)
    assert row.sign_p == pytest.approx(sign_test_p(8, 1))
    assert row.median_diff == pytest.approx(-0.02)
    assert row.mean_diff == pytest.approx(sum(shift) / 12)
    lo, hi = row.diff_ci95
    assert lo <= row.median_diff <= hi
    assert row.max_b == pytest.approx(max(base + np.array(shift)))  # seed 99 is unpaired
    assert row.median_a == pytest.approx(float(np.median(base)))


def test_booleans_count_as_0_1_and_missing_values_drop_the_pair():
    a = [_run("crowd", 0, success=True, min_target_distance_m=None),
         _run("crowd", 1, success=True, min_target_distance_m=0.9)]
    b = [_run("crowd", 0, success=False, min_target_distance_m=0.8),
         _run("crowd", 1, success=True, min_target_distance_m=math.nan)]
    rows = {r.metric: r for r in compare_runs(select(a, [], {}, "A"), select(b, [], {}, "B"),
                                              ["success", "min_target_distance_m",
                                               "not_a_metric"])["crowd"]}
    assert set(rows) == {"success"}  # no finite pair for the distance; no such metric
    assert (rows["success"].lower, rows["success"].same) == (1, 1)


def test_a_sweep_of_several_combinations_needs_a_selection():
    runs = [_run("park", 0, mean_distance_m=1.0, **{"follow.k": 1.0}),
            _run("park", 0, mean_distance_m=1.2, **{"follow.k": 2.0})]
    with pytest.raises(UserError, match="pick one of follow.k"):
        select(runs, ["follow.k"], {}, "B")
    assert select(runs, ["follow.k"], {"follow.k": 2.0}, "B")[("park", 0)][
        "mean_distance_m"] == 1.2
    with pytest.raises(UserError, match="not one of the sweep's"):
        select(runs, ["follow.k"], {"follow.x": 1}, "B")
    with pytest.raises(UserError, match="no finished run has follow.k=3"):
        select(runs, ["follow.k"], {"follow.k": 3}, "B")
    flags = [_run("park", 0, mean_distance_m=1.0, **{"follow.on": True}),
             _run("park", 0, mean_distance_m=1.1, **{"follow.on": 1})]
    assert select(flags, ["follow.on"], {"follow.on": True}, "B")[("park", 0)][
        "mean_distance_m"] == 1.0  # a boolean is not a number here (True == 1 in Python)
    with pytest.raises(UserError, match="no finished run has follow.on=false"):
        select(flags, ["follow.on"], {"follow.on": False}, "B")


def test_failed_runs_are_left_out():
    runs = [_run("park", 0, mean_distance_m=1.0), {**_run("park", 1), "error": "crashed"}]
    assert list(select(runs, [], {}, "A")) == [("park", 0)]


def _sweep(folder, rows, set_keys=()):
    folder.mkdir()
    write_runs_csv(folder / "runs.csv", rows, list(set_keys))
    return folder


def test_the_command_prints_and_writes_the_table(tmp_path, capsys):
    a = _sweep(tmp_path / "before", [_run("park", s, mean_distance_m=1.1 + 0.01 * s,
                                          success=True) for s in range(6)])
    b = _sweep(tmp_path / "after",
               [_run("park", s, mean_distance_m=1.1 + 0.01 * s - 0.005 * (s < 5),
                     success=True, **{"follow.controller.kp": kp})
                for s in range(6) for kp in (1.0, 1.5)], ["follow.controller.kp"])
    out = tmp_path / "cmp.md"
    assert main(["compare", str(a), str(b), "--b-set", "follow.controller.kp=1.5",
                 "--metric", "mean_distance_m", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "## park (6 pairs)" in text
    assert "| mean_distance_m |" in text and "| 5 / 0 / 1 |" in text
    assert out.read_text().strip() == text.strip()
    table = comparison_markdown(compare_runs(select(
        [_run("park", 0, mean_distance_m=1.0)], [], {}, "A"), {}), "x", "y")
    assert "No runs pair up" in table


def test_the_command_names_the_bad_input_and_exits_2(tmp_path, capsys):
    a = _sweep(tmp_path / "before", [_run("park", 0, mean_distance_m=1.0)])
    b = _sweep(tmp_path / "after", [_run("park", 0, mean_distance_m=1.0, **{"follow.k": 1}),
                                    _run("park", 0, mean_distance_m=1.1, **{"follow.k": 2})],
               ["follow.k"])
    missing = tmp_path / "nowhere"
    for argv, message in ((["compare", str(missing), str(a)], "not a sweep folder"),
                          (["compare", str(a), str(b)],
                           "pick one of follow.k with --b-set KEY=VALUE"),
                          (["compare", str(a), str(a), "--metric", "mean_distanse_m"],
                           "'mean_distanse_m' is a column of neither"),
                          (["compare", str(a), str(b), "--b-set", "follow.k"],
                           "expected KEY=VALUE"),
                          (["compare", str(a), str(_sweep(tmp_path / "other", [
                              _run("crowd", 0, mean_distance_m=1.0)]))], "no run pairs up")):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and message in err, err
    assert not (tmp_path / "cmp.md").exists()
