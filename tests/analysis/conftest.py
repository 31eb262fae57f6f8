"""Fixtures of the analysis tests (inputs in analysis_inputs.py)."""

import subprocess
import sys
from pathlib import Path

import pytest
from analysis_inputs import (
    SET_KEY,
    sweep_rows,
    synthetic_meta,
    synthetic_recording,
    synthetic_scene,
)

from follower.analysis.run_data import RunData


@pytest.fixture
def synthetic_run(tmp_path) -> RunData:
    metrics = {"mean_distance_m": 1.5, "mean_bearing_rad": 0.01, "mean_estimate_error_m": 0.2,
               "odometry_error_m": 0.09}
    return RunData(path=tmp_path, recording=synthetic_recording(), meta=synthetic_meta(),
                   metrics=metrics, scene=synthetic_scene())


@pytest.fixture(scope="session")
def park_run_dir(tmp_path_factory):
    """A real 2.5 s thesis_park run folder (``follower run --record``)."""
    out = tmp_path_factory.mktemp("park") / "run"
    scene = Path(__file__).resolve().parents[2] / "scenes" / "thesis_park.yaml"
    follower_cli("run", scene, "--duration", 2.5, "--record", out, "--quiet")
    return out


def follower_cli(*args) -> str:
    """Runs ``follower ARGS`` in its own process (as a user would); returns its stdout."""
    done = subprocess.run([sys.executable, "-m", "diagrams.cli", *map(str, args)],
                          capture_output=True, text=True, cwd=Path(__file__).resolve().parents[2])
    assert done.returncode == 0, done.stderr
    return done.stdout


@pytest.fixture
def sweep_dir(tmp_path):
    from follower.sweep.table import write_runs_csv, write_summary

    folder = tmp_path / "sweep"
    folder.mkdir()
    rows = sweep_rows()
    write_runs_csv(folder / "runs.csv", rows, [SET_KEY])
    write_summary(folder, rows, [SET_KEY])
    return folder
