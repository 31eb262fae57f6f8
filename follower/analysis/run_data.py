"""A run folder loaded for analysis, and the frame transforms the figures need.

A run folder (``follower run SCENE --record DIR``) holds ``recording.npz``,
``metrics.json``, ``meta.json`` and ``scene.yaml``. Every pose in the recording is in the
world frame W (the robot's start pose, :mod:`follower.conventions`); the scene's obstacles
and waypoints are in the scene frame S. ``meta.json`` says where W sits in S
(``world_frame_in_scene``: ``x_m``, ``y_m``, ``yaw_rad``) and how the robot is built
(``robot``: the camera and lidar mounts in B, measured from the model), so nothing here
states a mount or a frame of its own:

    p_W = R(-yaw) (p_S - [x, y])            (:func:`scene_to_world`)
"""

import json
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from follower.conventions import TrackStatus, rotation_2d
from follower.recording import Channel, Recording

RUN_FILES = ("recording.npz", "metrics.json", "meta.json", "scene.yaml")

DISTANCE_BEARING_CHANNELS = ("tracker.distance_bearing", "tracker.range_bearing")
"""The tracker's (d, phi) output: the newer name first (both are accepted)."""


@dataclass
class RunData:
    """What a run folder holds.

    Attributes:
        path: the folder.
        recording: every channel (poses in W).
        meta: ``meta.json`` (robot geometry, lidar, world frame in the scene, timing).
        metrics: ``metrics.json``.
        scene: the resolved scene the run used (``scene.yaml``), or None if absent.
    """

    path: Path
    recording: Recording
    meta: dict
    metrics: dict
    scene: object = None


def is_run_dir(path: str | Path) -> bool:
    """True if ``path`` holds a recording and its meta.json."""
    path = Path(path)
    return (path / "recording.npz").is_file() and (path / "meta.json").is_file()


def load_run(path: str | Path) -> RunData:
    """Loads a run folder written by ``follower run --record``.

    A ``scene.yaml`` this version cannot read (written by another version, with a field
    since removed or renamed) leaves ``scene`` None with a warning naming the file and the
    field: the figures are drawn without the scene (no obstacles, the default planner and
    lidar parameters), the recording being what they draw."""
    from follower.errors import UserError
    from follower.scene import load_scene

    path = Path(path)
    recording = Recording.load(path / "recording.npz")
    meta = json.loads((path / "meta.json").read_text())
    metrics_path = path / "metrics.json"
    metrics = json.loads(metrics_path.read_text()) if metrics_path.is_file() else {}
    scene_path = path / "scene.yaml"
    scene = None
    if scene_path.is_file():
        try:
            scene = load_scene(scene_path)
        except UserError as error:
            warnings.warn(f"{error}; drawing without the scene", stacklevel=2)
    return RunData(path=path, recording=recording, meta=meta, metrics=metrics, scene=scene)


def world_frame(meta: dict) -> tuple[float, float, float]:
    """``(x_m, y_m, yaw_rad)`` of W in the scene frame S, from ``meta.json``."""
    w = meta.get("world_frame_in_scene", {"x_m": 0.0, "y_m": 0.0, "yaw_rad": 0.0})
    return float(w["x_m"]), float(w["y_m"]), float(w["yaw_rad"])


def scene_to_world(meta: dict, xy_S) -> np.ndarray:
    """Points ``(..., 2)`` in the scene frame S -> the world frame W (module docstring)."""
    x, y, yaw = world_frame(meta)
    xy_S = np.asarray(xy_S, dtype=float)
    return (xy_S - [x, y]) @ rotation_2d(-yaw).T


def world_to_scene(meta: dict, xy_W) -> np.ndarray:
    """Inverse of :func:`scene_to_world`."""
    x, y, yaw = world_frame(meta)
    return np.asarray(xy_W, dtype=float) @ rotation_2d(yaw).T + [x, y]


def camera_xy_B(meta: dict) -> np.ndarray:
    """(x, y) of the camera's optical centre in B [m] (``meta.json``'s robot block)."""
    return np.asarray(meta["robot"]["camera_xyz_B_m"][:2], dtype=float)


def lidar_mount_xy_yaw(meta: dict) -> tuple[float, float, float]:
    """``(x, y, yaw)`` of the lidar mount in B (``meta.json``'s robot block)."""
    robot = meta["robot"]
    return (float(robot["lidar_xyz_B_m"][0]), float(robot["lidar_xyz_B_m"][1]),
            float(robot["lidar_yaw_B_rad"]))


def distance_bearing_channel(recording: Recording) -> Channel | None:
    """The tracker's (d, phi) channel under either of its names, or None."""
    for name in DISTANCE_BEARING_CHANNELS:
        if name in recording:
            return recording[name]
    return None


def held_intervals(t, mask) -> list[tuple[float, float]]:
    """``[(t_start, t_end)]`` of the runs of ``mask`` over the samples ``t``, each sample
    held to the next one (the last to its own time)."""
    mask = np.asarray(mask, dtype=bool)
    out = []
    k = 0
    while k < len(mask):
        if mask[k]:
            j = k
            while j + 1 < len(mask) and mask[j + 1]:
                j += 1
            end = t[j + 1] if j + 1 < len(t) else t[j]
            out.append((float(t[k]), float(end)))
            k = j + 1
        else:
            k += 1
    return out


def status_intervals(status: Channel, value: int) -> list[tuple[float, float]]:
    """``[(t_start, t_end)]`` over which the track status equals ``value`` (sample-held)."""
    return held_intervals(status.t, np.rint(status["status"]).astype(int) == int(value))


def loss_times(recording: Recording) -> tuple[np.ndarray, np.ndarray]:
    """Times the track went LOST and the times of the first detection after each.

    Returns:
        ``(lost_t, found_t)``; ``found_t[k]`` is NaN if the marker was never seen again.
    """
    status = recording["tracker.status"]
    lost = np.rint(status["status"]).astype(int) == TrackStatus.LOST
    onsets = status.t[np.flatnonzero(lost[1:] & ~lost[:-1]) + 1]
    if len(lost) and lost[0]:
        onsets = np.r_[status.t[0], onsets]
    meas = recording["detector.measurement"]
    seen_t = meas.t[meas["valid"] > 0.5]
    found = np.array([seen_t[seen_t > t][0] if np.any(seen_t > t) else np.nan
                      for t in onsets])
    return onsets, found

