"""Every notebook runs top to bottom (shortened by FOLLOWER_NOTEBOOK_QUICK=1) and shows its
figures."""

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


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, tmp_path, monkeypatch):
    monkeypatch.delenv("MPLBACKEND", raising=False)  # the kernel's inline backend shows figures
    monkeypatch.setenv("FOLLOWER_NOTEBOOK_QUICK", "1")
    monkeypatch.setenv("FOLLOWER_RECORDING", str(tmp_path / "run"))
    nb = nbformat.read(path, as_version=4)
    assert not any(c.get("outputs") for c in nb.cells if c.cell_type == "code"), \
        "notebooks are committed without outputs"
    # execute() raises CellExecutionError on the first failing cell.
    NotebookClient(nb, timeout=300, kernel_name="python3",
                   resources={"metadata": {"path": str(ROOT)}}).execute()
    # It made a quick run and analysed that recording: the scene it printed is the run's ...
    meta = json.loads((tmp_path / "run" / "meta.json").read_text())
    printed = "".join(o.get("text", "") for o in outputs(nb, "stream"))
    assert f"{meta['scene_name']} seed {meta['seed']}" in printed
    # ... and it drew its figures (one PNG per figure cell at least).
    figures = [o for o in outputs(nb, "display_data") + outputs(nb, "execute_result")
               if "image/png" in o.get("data", {})]
    figure_cells = sum("plt.subplots" in c.source or "display(fig)" in c.source
                       for c in nb.cells if c.cell_type == "code")
    assert len(figures) >= figure_cells > 0
