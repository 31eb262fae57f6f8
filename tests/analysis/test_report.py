"""``follower report``: every figure as a PNG and a report.md listing every metric with the
thesis's numbers beside ours; sweeps and benches too; bad folders exit 2 with one line."""

import json
import re

import pytest
from test_bench_and_sweep_figures import bench_results

from diagrams.cli import main
from follower.analysis.report import THESIS_METRICS
from follower.analysis.run_figures import RUN_FIGURES

PNG = b"\x89PNG\r\n\x1a\n"


def table_rows(markdown: str) -> dict[str, list[str]]:
    """``metric -> [ours, thesis, what]`` of the report's metrics table."""
    rows = {}
    for line in markdown.splitlines():
        m = re.match(r"^\| `([a-z0-9_]+)` \| (.*) \|$", line)
        if m:
            rows[m.group(1)] = [c.strip() for c in re.split(r"(?<!\\)\|", m.group(2))]
    return rows


def test_run_report_writes_every_figure_and_every_metric(park_run_dir, tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["report", str(park_run_dir), "--out", str(out)]) == 0
    assert "report.md" in capsys.readouterr().out
    for name in RUN_FIGURES:
        png = out / f"{name}.png"
        assert png.read_bytes()[:8] == PNG, name
        assert png.stat().st_size > 10_000  # a drawn figure, not an empty canvas
    markdown = (out / "report.md").read_text()
    metrics = json.loads((park_run_dir / "metrics.json").read_text())
    rows = table_rows(markdown)
    assert set(rows) == set(metrics)
    for key, value in metrics.items():
        ours, thesis, _ = rows[key]
        if value is None:
            assert ours == "-"
        elif isinstance(value, bool):
            assert ours == ("yes" if value else "no")
        elif isinstance(value, float):
            assert float(ours) == pytest.approx(value, rel=1e-3, abs=1e-12)
        else:
            assert ours == str(value)
        assert thesis == ({True: "yes"}.get(THESIS_METRICS.get(key))
                          or str(THESIS_METRICS.get(key, "")))
    assert rows["mean_distance_m"][1] == "0.95"
    assert rows["mean_bearing_rad"][1] == "0.0023"
    assert rows["mean_estimate_error_m"][1] == "0.32"
    for name in RUN_FIGURES:
        assert f"![{name}]({name}.png)" in markdown


def test_report_defaults_to_a_report_folder_in_the_run(park_run_dir):
    assert main(["report", str(park_run_dir)]) == 0
    assert (park_run_dir / "report" / "report.md").is_file()
    assert (park_run_dir / "report" / "paths.png").is_file()


def test_sweep_report_writes_its_figures_and_a_table_per_metric(sweep_dir, tmp_path):
    out = tmp_path / "report"
    assert main(["report", str(sweep_dir), "--out", str(out)]) == 0
    for name in ("sweep_metrics.png", "success_rate.png"):
        assert (out / name).read_bytes()[:8] == PNG
    markdown = (out / "report.md").read_text()
    assert "12 runs (1 failed" in markdown
    for label in ("| empty | distance_pid.kp=0.8 | 3 |", "| empty | distance_pid.kp=1.2 | 3 |",
                  "| thesis_park | distance_pid.kp=1.2 | 3 |"):
        assert label in markdown
    summary = json.loads((sweep_dir / "summary.json").read_text())
    for metric in summary["groups"][0]["metrics"]:
        assert f"### `{metric}`" in markdown
    assert "### `mean_distance_m` (thesis 0.95)" in markdown


def test_bench_report(tmp_path):
    bench = tmp_path / "bench"
    bench.mkdir()
    (bench / "results.json").write_text(json.dumps(bench_results()))
    assert main(["report", str(bench), "--out", str(tmp_path / "out")]) == 0
    assert (tmp_path / "out" / "detection_rate.png").read_bytes()[:8] == PNG
    markdown = (tmp_path / "out" / "report.md").read_text()
    assert "| stable distance [m] | 3.5 | 1 | 3.8 | 2 |" in markdown


@pytest.mark.parametrize("make", ["missing", "empty"])
def test_a_folder_that_is_no_report_source_exits_2_with_one_line(make, tmp_path, capsys):
    folder = tmp_path / "nothing"
    if make == "empty":
        folder.mkdir()
    assert main(["report", str(folder)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("follower report: error:")
    assert not (folder / "report").exists()


def test_a_run_whose_scene_this_version_cannot_read_is_reported_without_it(park_run_dir,
                                                                          tmp_path):
    import shutil

    from follower.analysis.run_data import load_run

    old = tmp_path / "old_run"
    shutil.copytree(park_run_dir, old, ignore=shutil.ignore_patterns("report"))
    with open(old / "scene.yaml", "a") as f:
        f.write("removed_field: 1\n")  # a field of another version
    with pytest.warns(UserWarning, match=r"scene\.yaml.*removed_field"):
        run = load_run(old)
    assert run.scene is None and len(run.recording) > 0
    with pytest.warns(UserWarning, match="removed_field"):
        assert main(["report", str(old)]) == 0
    assert (old / "report" / "paths.png").is_file()
    assert (old / "report" / "safety.png").is_file()
