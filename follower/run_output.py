"""What a run writes: ``recording.npz``, ``metrics.json``, ``meta.json``, ``scene.yaml``, and
the HTML replay (DESIGN.md's contract for ``follower run --record DIR --html FILE``).

Every file is written atomically (a partial file never replaces a good one).
:func:`check_output_paths` is called before simulating, so a bad path fails in a second
with one line rather than after the whole run; :func:`lock_record_dir` keeps two runs out of
one run folder.
"""

import contextlib
import errno
import fcntl
import json
import os
import platform
import tempfile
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
    """The nearest existing folder of ``directory`` takes a new file (tried: a permission
    check alone says yes to root on a read-only file system or in ``/proc``)."""
    probe = Path(os.path.abspath(directory))
    while not probe.exists():  # the nearest existing parent must be a writable folder
        probe = probe.parent
    if not probe.is_dir():
        raise UserError(f"{option}: {probe} is not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise UserError(f"{option}: cannot write into {probe}")
    try:
        with tempfile.NamedTemporaryFile(dir=probe, prefix=".follower-probe-"):
            pass
    except OSError as error:
        raise UserError(f"{option}: cannot write into {probe}: {error.strerror}") from None


def check_writable_file(path: Path, option: str, suffixes: tuple[str, ...]) -> None:
    """Raises :class:`UserError` (one line) unless ``path`` can be written as a new file
    with one of ``suffixes`` (``--html``, ``--video``)."""
    if path.suffix.lower() not in suffixes:
        raise UserError(f"{option}: expected a {suffixes[0]} file name, got {path}")
    if path.is_dir():
        raise UserError(f"{option}: {path} is a folder")
    if path.exists() and not os.access(path, os.W_OK):
        raise UserError(f"{option}: cannot overwrite {path}")
    _writable_dir(path.parent, option)


def check_output_paths(record_dir: Path | None, html_path: Path | None) -> None:
    """Raises :class:`UserError` (one line) if a run could not write its outputs there."""
    if record_dir is not None:
        if record_dir.exists() and not record_dir.is_dir():
            raise UserError(f"--record: {record_dir} exists and is not a folder")
        _writable_dir(record_dir, "--record")
    if html_path is not None:
        check_writable_file(html_path, "--html", (".html", ".htm"))


LOCK_NAME = ".follower-run.lock"
"""The lock file a run keeps in its ``--record`` folder while it runs (then removes)."""


@contextlib.contextmanager
def lock_record_dir(record_dir: Path | None):
    """Holds an exclusive lock on a run folder (``flock`` on :data:`LOCK_NAME` in it) for
    the run; another run into the same folder meanwhile gets a :class:`UserError`. The
    folder is made if needed and removed again if the run left it empty.

    Raises:
        UserError: another run holds the lock (it is left alone), or the folder cannot be
            made.
    """
    if record_dir is None:
        yield
        return
    made = []
    probe = Path(os.path.abspath(record_dir))
    while not probe.exists():
        made.append(probe)
        probe = probe.parent
    try:
        record_dir.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UserError(f"--record: cannot make {record_dir}: {error.strerror}") from None
    lock_path = record_dir / LOCK_NAME
    while True:
        fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as error:
            os.close(fd)
            if error.errno in (errno.EWOULDBLOCK, errno.EAGAIN):
                raise UserError(f"--record: {record_dir} is in use by another run (it holds "
                                f"{LOCK_NAME}); wait for it or choose another folder") from None
            raise
        try:  # the file may have been removed by the run that held it: lock the new one
            if os.fstat(fd).st_ino == os.stat(lock_path).st_ino:
                break
        except FileNotFoundError:
            pass
        os.close(fd)
    try:
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        with contextlib.suppress(OSError):
            os.unlink(lock_path)
        os.close(fd)
        for folder in made:  # innermost first; only the empty folders this run made
            with contextlib.suppress(OSError):
                folder.rmdir()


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
