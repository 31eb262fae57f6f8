"""What a run writes: ``recording.npz``, ``metrics.json``, ``meta.json``, ``scene.yaml``, and
the HTML replay (DESIGN.md's contract for ``follower run --record DIR --html FILE``).

Every file is written atomically (a partial file never replaces a good one).
:func:`check_output_paths` is called before simulating, so a bad path fails in a second
with one line rather than after the whole run.
"""

import json
import os
import platform
from pathlib import Path

from follower.errors import UserError
from follower.recording import write_text_atomic
from follower.runner import RunResult

RUN_FILES = ("recording.npz", "metrics.json", "meta.json", "scene.yaml")


def versions() -> dict:
    """Versions of Python, Drake, numpy, OpenCV and this package."""
    from importlib.metadata import PackageNotFoundError, version

    import cv2
    import numpy as np

    def dist(name: str) -> str:
        try:
            return version(name)
        except PackageNotFoundError:
            return "unknown"

    return {"python": platform.python_version(), "drake": dist("drake"),
            "numpy": np.__version__, "opencv": cv2.__version__, "follower": dist("follower")}


def _writable_dir(directory: Path, option: str) -> None:
    probe = directory
    while not probe.exists():  # the nearest existing parent must be a writable folder
        probe = probe.parent
    if not probe.is_dir():
        raise UserError(f"{option}: {probe} is not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise UserError(f"{option}: cannot write into {probe}")


def check_output_paths(record_dir: Path | None, html_path: Path | None) -> None:
    """Raises :class:`UserError` (one line) if a run could not write its outputs there."""
    if record_dir is not None:
        if record_dir.exists() and not record_dir.is_dir():
            raise UserError(f"--record: {record_dir} exists and is not a folder")
        _writable_dir(record_dir, "--record")
    if html_path is not None:
        if html_path.suffix.lower() not in (".html", ".htm"):
            raise UserError(f"--html: expected a .html file name, got {html_path}")
        if html_path.is_dir():
            raise UserError(f"--html: {html_path} is a folder")
        _writable_dir(html_path.parent, "--html")


def write_run(record_dir: Path, result: RunResult, *, scene_yaml: str, meta: dict) -> None:
    """Writes the run folder: the recording, its metrics, ``meta`` (plus the run's own
    facts: completed, times, versions, channels) and the resolved scene."""
    record_dir.mkdir(parents=True, exist_ok=True)
    result.recording.save(record_dir / "recording.npz")
    write_text_atomic(record_dir / "metrics.json",
                      json.dumps(result.metrics, indent=2, sort_keys=True) + "\n")
    meta = {**meta, "completed": result.completed, "sim_time_s": result.sim_time_s,
            "wall_time_s": result.wall_time_s, "versions": versions(),
            "channels": {name: list(ch.fields) for name, ch in result.recording.items()}}
    write_text_atomic(record_dir / "meta.json", json.dumps(meta, indent=2) + "\n")
    write_text_atomic(record_dir / "scene.yaml", scene_yaml)


def write_html(html_path: Path, meshcat) -> None:
    """The self-contained Meshcat replay (``Meshcat.StaticHtml``)."""
    html_path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(html_path, meshcat.StaticHtml())
