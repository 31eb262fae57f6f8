"""Every notebook runs top to bottom on small inputs made here (shortened by
FOLLOWER_NOTEBOOK_QUICK=1), prints what it loaded and shows its figures."""

import json
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


def outputs(nb, kind: str):
    return [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
            if o.get("output_type") == kind]


def make_bench(folder: Path) -> str:
    """A real bench of 4 frames (2 distances, 2 yaws, 1 frame each): what it must print."""
    from diagrams.detector_bench import BenchParams, run_bench

    results = run_bench(BenchParams(distances_m=[1.0, 3.0], yaws_deg=[0.0, 60.0],
                                    frames_per_pose=1), folder)
    return f"{sum(r['frames'] for r in results['detectors'].values())} frames"


def make_sweep(folder: Path) -> str:
    """A sweep folder of 2 combinations x 2 runs, written by the sweep's own writers."""
    from follower.evaluation.metrics import METRIC_KEYS
    from follower.sweep.table import write_runs_csv, write_summary

    key = "follow.controller.distance_pid.kp"
    rows = []
    for k, kp in enumerate((0.8, 1.2)):
        for seed in range(2):
            metrics = {m: 0.1 * (k + 1) + 0.01 * seed for m in METRIC_KEYS}
            metrics.update(success=seed == 0, collisions=0)
            rows.append({"run_id": f"r{k}{seed}", "scene": "empty", "variant_seed": seed,
                         key: kp, **metrics, "error": ""})
    folder.mkdir(parents=True)
    write_runs_csv(folder / "runs.csv", rows, [key])
    write_summary(folder, rows, [key])
    return "4 runs in 2 groups"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, tmp_path, monkeypatch):
    monkeypatch.delenv("MPLBACKEND", raising=False)  # the kernel's inline backend shows figures
    monkeypatch.setenv("FOLLOWER_NOTEBOOK_QUICK", "1")
    monkeypatch.setenv("FOLLOWER_RECORDING", str(tmp_path / "run"))
    monkeypatch.setenv("FOLLOWER_BENCH", str(tmp_path / "bench"))
    monkeypatch.setenv("FOLLOWER_SWEEP", str(tmp_path / "sweep"))
    expected = None
    if path.stem == "detectors":
        expected = make_bench(tmp_path / "bench")
    elif path.stem == "sweep":
        expected = make_sweep(tmp_path / "sweep")
    nb = nbformat.read(path, as_version=4)
    assert not any(c.get("outputs") for c in nb.cells if c.cell_type == "code"), \
        "notebooks are committed without outputs"
    # execute() raises CellExecutionError on the first failing cell.
    NotebookClient(nb, timeout=300, kernel_name="python3",
                   resources={"metadata": {"path": str(ROOT)}}).execute()
    printed = "".join(o.get("text", "") for o in outputs(nb, "stream"))
    if path.stem == "run_analysis":
        # It made a quick run and analysed that recording: the scene it printed is the run's,
        # and every metric of the run's metrics.json is in the table it printed.
        meta = json.loads((tmp_path / "run" / "meta.json").read_text())
        assert f"{meta['scene_name']} seed {meta['seed']}" in printed
        metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
        assert all(f"`{key}`" in printed for key in metrics)
    else:  # it loaded the input made above, not some other folder
        assert expected in printed
    # ... and it drew its figures (one PNG per figure cell at least).
    figures = [o for o in outputs(nb, "display_data") + outputs(nb, "execute_result")
               if "image/png" in o.get("data", {})]
    figure_cells = sum("plt.subplots" in c.source or "display(" in c.source
                       for c in nb.cells if c.cell_type == "code")
    assert len(figures) >= figure_cells > 0
