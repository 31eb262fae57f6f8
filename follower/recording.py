"""Recordings of runs: named, time-stamped channels in one pickle-free ``.npz`` file.

A channel is a time vector ``t`` (N,) [s], data (N, K) and K field names. In the file a
channel ``name`` is stored as three arrays::

    <name>.t        float64 (N,)
    <name>.data     float64 (N, K)
    <name>.fields   unicode (K,)

so ``np.load(path, allow_pickle=False)`` reads it with numpy alone (notebooks, other tools).
Channel names are dotted, e.g. ``robot.pose_true``, ``robot.pose_odometry``,
``person.alice.pose_true``; poses are in the world frame W of :mod:`follower.conventions`.
"""

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass
class Channel:
    """One recorded signal."""

    t: np.ndarray  # (N,) [s]
    data: np.ndarray  # (N, K)
    fields: tuple[str, ...]

    def __post_init__(self):
        self.t = np.asarray(self.t, dtype=float).reshape(-1)
        self.data = np.asarray(self.data, dtype=float).reshape(len(self.t), -1)
        self.fields = tuple(self.fields)
        if self.data.shape[1] != len(self.fields):
            raise ValueError(
                f"channel has {self.data.shape[1]} columns but {len(self.fields)} field names")

    def __getitem__(self, field: str) -> np.ndarray:
        """The column called ``field``."""
        return self.data[:, self.fields.index(field)]

    def at(self, time_s) -> np.ndarray:
        """Linear interpolation of every column at ``time_s`` (held at the ends)."""
        time_s = np.asarray(time_s, dtype=float)
        return np.stack([np.interp(time_s, self.t, self.data[:, k])
                         for k in range(self.data.shape[1])], axis=-1)


class Recording(dict):
    """A ``dict`` of channel name -> :class:`Channel`, with save and load."""

    def add(self, name: str, t, data, fields) -> Channel:
        if "/" in name or name.endswith((".t", ".data", ".fields")):
            raise ValueError(f"invalid channel name {name!r}")
        self[name] = Channel(t, data, fields)
        return self[name]

    def save(self, path: str | Path) -> Path:
        """Writes the ``.npz`` atomically (a partial file never replaces a good one)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {}
        for name, ch in self.items():
            arrays[f"{name}.t"] = ch.t
            arrays[f"{name}.data"] = ch.data
            arrays[f"{name}.fields"] = np.array(ch.fields, dtype=str)
        return _write_atomic(path, lambda tmp: np.savez_compressed(tmp, **arrays), ".npz")

    @classmethod
    def load(cls, path: str | Path) -> "Recording":
        """Reads a recording written by :meth:`save` (never unpickles)."""
        recording = cls()
        with np.load(path, allow_pickle=False) as npz:
            names = sorted({key.rsplit(".", 1)[0] for key in npz.files})
            for name in names:
                recording[name] = Channel(npz[f"{name}.t"], npz[f"{name}.data"],
                                          tuple(str(f) for f in npz[f"{name}.fields"]))
        return recording


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Writes ``text`` to ``path`` via a temporary file and a rename."""
    return _write_atomic(Path(path), lambda tmp: Path(tmp).write_text(text))


def _write_atomic(path: Path, write, suffix: str = "") -> Path:
    """Calls ``write(tmp)`` on a temporary file beside ``path``, then renames it to ``path``:
    a reader never sees a half-written file, and a failed write leaves the old one."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}-", suffix=suffix)
    os.close(fd)
    try:
        write(tmp)
        _make_readable(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def _make_readable(path: str) -> None:
    """mkstemp creates 0600 files; give them the usual 0644 less the umask."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o644 & ~umask)
