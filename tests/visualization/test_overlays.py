"""MeshcatOverlays draws what it is fed, live and in the recording a StaticHtml replay
carries; `follower run --html` writes a replay with every overlay path in it."""

import base64
import math
import re
import subprocess
import sys
from pathlib import Path

import msgpack
import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from follower.conventions import TrackStatus
from follower.runner import make_meshcat
from follower.scene import load_scene
from follower.visualization.overlay_geometry import (
    STATUS_RGBA,
    estimate_segments,
    point_to_scene,
    pose_to_scene,
)
from follower.visualization.overlays import OVERLAY_PATHS, MeshcatOverlays, OverlaySettings

ROOT = Path(__file__).resolve().parents[2]
X_SW = (1.0, 2.0, math.pi / 2)  # W at (1, 2) in S, turned +90 deg
ROBOT_W = [0.5, 0.0, 0.2]  # at t = 0; it drives along x_W at 2 m/s
ESTIMATE_W = [2.0, 0.5, 0.3, 0.0]
COVARIANCE = np.diag([0.04, 0.01, 0.1, 0.1])
BEAMS = np.radians([0.0, 90.0, 180.0, 270.0])
SCAN = [1.0, 10.0, 2.0, 10.0]  # two returns: ahead and behind the mount (10 m: none)


def robot_W(t: float) -> np.ndarray:
    return np.asarray(ROBOT_W) + [2.0 * t, 0.0, 0.0]


def target_W(t: float) -> np.ndarray:
    return np.array([2.0, 0.5 + t, 0.0])  # walks along y_W at 1 m/s


def replay_commands(html: str) -> list[dict]:
    """Meshcat's commands embedded in a StaticHtml page (base64 msgpack)."""
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    return [msgpack.unpackb(base64.b64decode(b), raw=False, strict_map_key=False)
            for b in blobs]


def positions(command) -> np.ndarray:
    """The vertex positions ``(N, 3)`` of a set_object command."""
    array = command["object"]["geometries"][0]["data"]["attributes"]["position"]["array"]
    data = array.data if isinstance(array, msgpack.ExtType) else array
    return np.frombuffer(data, dtype="<f4").reshape(-1, 3)


def tracks(commands) -> dict:
    """``path -> {property: [(frame, value)]}`` of the recorded animation."""
    out = {}
    for c in commands:
        if c["type"] == "set_animation":
            for a in c["animations"]:
                for track in a["clip"]["tracks"]:
                    out.setdefault(a["path"], {})[track["name"].lstrip(".")] = [
                        (k["time"], k["value"]) for k in track["keys"]]
    return out


@pytest.fixture(scope="module")
def replay():
    """0.5 s of the overlays fed constants, recorded and exported as StaticHtml."""
    settings = OverlaySettings(X_SW=X_SW, beam_angles_rad=tuple(BEAMS), lidar_xyz_B_m=(0.2, 0.0,
                               0.3), lidar_yaw_B_rad=0.0, lidar_period_s=0.1, scan_offset_s=0.005,
                               frame_period_s=0.1, frame_offset_s=0.035, visual_period_s=0.05)
    meshcat = make_meshcat()
    builder = DiagramBuilder()
    dut = builder.AddSystem(MeshcatOverlays(meshcat, settings))
    values = {"robot.pose_true": ROBOT_W, "target.marker.pose_true": target_W(0.0),
              "target_estimate": ESTIMATE_W, "target_covariance": COVARIANCE.ravel(),
              "track_status": [float(TrackStatus.COASTING)], "steering": [0.4, 0.0, 0.5],
              "robot.scan": SCAN}
    for name, value in values.items():
        if name in ("robot.pose_true", "target.marker.pose_true"):
            pose = robot_W if name == "robot.pose_true" else target_W
            source = builder.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(
                [0.0, 1.0], np.c_[pose(0.0), pose(1.0)])))
        else:
            source = builder.AddSystem(ConstantVectorSource(np.asarray(value, dtype=float)))
        builder.Connect(source.get_output_port(), dut.GetInputPort(name))
    simulator = Simulator(builder.Build())
    meshcat.StartRecording(1.0 / settings.visual_period_s, False)
    simulator.Initialize()
    simulator.AdvanceTo(0.5)
    meshcat.StopRecording()
    meshcat.PublishRecording()
    return meshcat, replay_commands(meshcat.StaticHtml()), settings


def objects(commands, prefix):
    return {c["path"]: c for c in commands
            if c["type"] == "set_object" and c["path"].startswith(prefix)}


def test_every_overlay_is_in_the_replay_and_live(replay):
    meshcat, commands, _ = replay
    paths = [c["path"] for c in commands if c["type"] == "set_object"]
    for name in OVERLAY_PATHS:
        assert any(p.startswith(f"/follower/{name}/") for p in paths), name
        assert meshcat.HasPath(f"/follower/{name}")


@pytest.mark.parametrize("name, pose", [("robot", robot_W), ("target", target_W)])
def test_the_trails_are_the_true_paths_in_segments(replay, name, pose):
    _, commands, _ = replay
    trail = objects(commands, f"/follower/trails/{name}/")
    assert len(trail) == 1  # one finished 0.5 s segment in 0.5 s
    xyz = positions(trail[f"/follower/trails/{name}/00000"])
    expected = [pose_to_scene(X_SW, pose(0.05 * k))[:2] for k in range(11)]
    np.testing.assert_allclose(xyz[:, :2], expected, atol=1e-5)
    (keys,) = tracks(commands)[f"/follower/trails/{name}/00000"].values()
    assert keys == [(0, False), (10, True)]  # revealed when finished (0.5 s, frame 10)


def test_the_estimate_is_its_ellipse_in_the_scene_frame_in_the_status_colour(replay):
    _, commands, _ = replay
    frames = objects(commands, "/follower/estimate/")
    assert sorted(frames) == [f"/follower/estimate/{k:05d}" for k in range(5)]  # 0.035 ..
    c = frames["/follower/estimate/00000"]
    R = np.array([[0.0, -1.0], [1.0, 0.0]])  # W -> S rotation (+90 deg)
    start, end = estimate_segments(point_to_scene(X_SW, ESTIMATE_W[:2]),
                                   R @ COVARIANCE[:2, :2] @ R.T, 2.0)
    expected = np.empty((2 * len(start), 2))
    expected[0::2], expected[1::2] = start, end
    xyz = positions(c)
    np.testing.assert_allclose(xyz[:, :2], expected, atol=1e-5)
    np.testing.assert_allclose(xyz[:, 2], 0.03, atol=1e-6)
    # In S the estimate's x variance (0.04) lies along y: the ellipse is 0.8 m tall.
    np.testing.assert_allclose(np.ptp(xyz[:-4, 1]), 0.8, atol=1e-3)
    np.testing.assert_allclose(np.ptp(xyz[:-4, 0]), 0.4, atol=1e-3)
    r, g, b, _ = STATUS_RGBA[TrackStatus.COASTING]
    colour = c["object"]["materials"][0]["color"]
    assert colour == (int(255 * r) << 16) + (int(255 * g) << 8) + int(255 * b)


def test_flipbook_frames_are_shown_one_at_a_time_in_the_recording(replay):
    _, commands, _ = replay
    anim = tracks(commands)
    fps = 20  # 1 / visual_period_s; a time's frame is floor(t * fps)
    times = 0.035 + 0.1 * np.arange(5)
    for k in range(4):
        keys = dict(anim[f"/follower/estimate/{k:05d}"]["visible"])
        shown, hidden = math.floor(times[k] * fps), math.floor(times[k + 1] * fps)
        assert keys == ({0: False} if shown else {}) | {shown: True, hidden: False}
    last = dict(anim["/follower/estimate/00004"]["visible"])
    assert last == {0: False, math.floor(times[4] * fps): True}


def test_steering_and_camera_move_with_the_true_robot_pose(replay):
    _, commands, settings = replay
    anim = tracks(commands)
    fps = 20
    for frame, value in anim["/follower/steering"]["position"]:
        robot_S = pose_to_scene(X_SW, robot_W(frame / fps))  # published at k / fps
        np.testing.assert_allclose(value, [robot_S[0], robot_S[1], 0.0], atol=1e-12)
    assert len(anim["/follower/steering"]["position"]) == 11  # 0, 0.05, ..., 0.5 s
    robot_S = pose_to_scene(X_SW, robot_W(0.0))
    (_, q), *_ = anim["/follower/steering"]["quaternion"]  # [x, y, z, w]
    np.testing.assert_allclose(2 * math.atan2(q[2], q[3]), robot_S[2], atol=1e-12)
    _, camera = anim["/follower/camera"]["position"][0]
    c, s = math.cos(robot_S[2]), math.sin(robot_S[2])
    cam_B = settings.camera_xyz_B_m
    np.testing.assert_allclose(camera, [robot_S[0] + c * cam_B[0] - s * cam_B[1],
                                        robot_S[1] + s * cam_B[0] + c * cam_B[1], cam_B[2]],
                               atol=1e-12)
    # The arrow: in B, along the steering direction, half the full length (speed factor 0.5),
    # orange (the way to the target is not free).
    arrow = objects(commands, "/follower/steering/")["/follower/steering/00000"]
    tip = positions(arrow)[1]
    np.testing.assert_allclose(tip[:2], 0.5 * np.array([math.cos(0.4), math.sin(0.4)]),
                               atol=1e-6)


def test_the_scan_shows_the_returns_at_the_mount_in_the_scene_frame(replay):
    _, commands, _ = replay
    scan = objects(commands, "/follower/scan/")
    assert len(scan) == 5  # 0.005 .. 0.405 s
    xyz = positions(scan["/follower/scan/00000"])
    robot_S = pose_to_scene(X_SW, robot_W(0.005))
    expected = point_to_scene(robot_S, [[0.2 + 1.0, 0.0], [0.2 - 2.0, 0.0]])
    np.testing.assert_allclose(xyz[:, :2], expected, atol=1e-5)
    np.testing.assert_allclose(xyz[:, 2], 0.3, atol=1e-6)


def test_the_run_replay_carries_the_overlays(tmp_path):
    """`follower run --html`: the replay holds every overlay path and its animation."""
    html = tmp_path / "replay.html"
    done = subprocess.run([sys.executable, "-m", "diagrams.cli", "run",
                           str(ROOT / "scenes" / "thesis_park.yaml"), "--duration", "2",
                           "--html", str(html), "--quiet"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    commands = replay_commands(html.read_text())
    paths = {c.get("path", "") for c in commands}
    for name in OVERLAY_PATHS:
        assert any(p.startswith(f"/follower/{name}/") for p in paths), name
    anim = tracks(commands)
    assert "/follower/steering" in anim and "/follower/camera" in anim
    estimates = [p for p in anim if p.startswith("/follower/estimate/")]
    frames = round(2.0 * load_scene(ROOT / "scenes" / "thesis_park.yaml").follow.detector.rate_hz)
    assert len(estimates) == frames  # one per frame, from one plant step after the first
    scans = [p for p in paths if p.startswith("/follower/scan/")]
    assert len(scans) == 20  # the lidar's 10 Hz
