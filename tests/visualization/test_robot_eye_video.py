"""`follower run --video`: one frame per camera period, at the camera's size and rate, each
the very frame the detector used (rendered once)."""

import hashlib
import subprocess
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np
import pytest

from diagrams.cli import main
from diagrams.follow import build
from follower.perception.marker_detector_system import MarkerDetector
from follower.runner import simulate
from follower.scene import load_scene
from follower.visualization.robot_eye_video import RobotEyeVideo

ROOT = Path(__file__).resolve().parents[2]
PARK = ROOT / "scenes" / "thesis_park.yaml"


def read_video(path: Path):
    capture = cv2.VideoCapture(str(path))
    fps = capture.get(cv2.CAP_PROP_FPS)
    frames = []
    while True:
        ok, frame = capture.read()
        if not ok:
            break
        frames.append(frame)
    capture.release()
    return frames, fps


def digest(image) -> str:
    return hashlib.md5(np.ascontiguousarray(image.data)).hexdigest()


def test_the_video_holds_the_detectors_own_frames(tmp_path, monkeypatch):
    seen: dict[float, dict[str, str]] = {}
    detector_update, video_grab = MarkerDetector._update, RobotEyeVideo._grab

    def spy_detector(self, context, discrete_state):
        seen.setdefault(context.get_time(), {})["detector"] = digest(
            self.get_input_port(0).Eval(context))
        return detector_update(self, context, discrete_state)

    def spy_video(self, context, discrete_state):
        seen.setdefault(context.get_time(), {})["video"] = digest(
            self.GetInputPort("robot.color_image").Eval(context))
        return video_grab(self, context, discrete_state)

    monkeypatch.setattr(MarkerDetector, "_update", spy_detector)
    monkeypatch.setattr(RobotEyeVideo, "_grab", spy_video)
    scene = load_scene(PARK)
    path = tmp_path / "eye.mp4"
    follow = build(scene, asset_dir=Path(tempfile.mkdtemp(dir=tmp_path)), video_path=path)
    simulate(follow, duration_s=2.0)
    video = follow.diagram.GetSubsystemByName("robot_eye_video")
    rate = scene.follow.detector.rate_hz
    n = round(2.0 * rate)  # frames at 0, 1/rate, .. < 2 s; the one at 2.0 s was not detected
    assert video.close() == n
    assert video.mismatches == 0  # its detection on the grab == the detector's measurement
    assert len(seen) == n and all(v["video"] == v["detector"] for v in seen.values())
    # The pixels differ from frame to frame (the scene moves): a hash that matched by
    # accident would not match every time.
    assert len({v["video"] for v in seen.values()}) > n // 2
    frames, fps = read_video(path)
    assert len(frames) == n and fps == pytest.approx(rate)
    assert frames[0].shape == (512, 512, 3)


def test_follower_run_video_one_frame_per_camera_period(tmp_path):
    path = tmp_path / "out" / "eye.mp4"  # its folder is made
    done = subprocess.run([sys.executable, "-m", "diagrams.cli", "run", str(PARK), "--duration",
                           "3", "--video", str(path), "--quiet"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    scene = load_scene(PARK)
    assert f"video: {path} ({round(3.0 * scene.follow.detector.rate_hz)} frames)" in done.stdout
    frames, fps = read_video(path)
    assert len(frames) == round(3.0 * scene.follow.detector.rate_hz)
    assert fps == pytest.approx(scene.follow.detector.rate_hz)
    height, width = frames[0].shape[:2]
    assert (width, height) == (scene.follow.camera.width_px, scene.follow.camera.height_px)


@pytest.mark.parametrize("args, fragment", [
    (["--video", "eye.avi"], "--video: expected a .mp4"),
    (["--video", "."], "--video"),
])
def test_bad_video_options_exit_2_with_one_line(args, fragment, tmp_path, capsys):
    assert main(["run", str(PARK), "--duration", "1", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and fragment in err


def test_a_scripted_drive_has_no_video(tmp_path, capsys):
    path = tmp_path / "eye.mp4"
    assert main(["run", str(ROOT / "scenes" / "odometry_square.yaml"), "--duration", "1",
                 "--video", str(path)]) == 2
    assert "does not follow" in capsys.readouterr().err
    assert not path.exists()
