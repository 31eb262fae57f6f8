"""`follower run` end to end through the CLI entry point: outputs, errors, replay, seeds."""

import base64
import importlib.metadata
import json
import re
from pathlib import Path

import numpy as np
import pytest

import follower.runner as runner_module
from diagrams.cli import main
from follower.recording import Recording
from follower.scene import load_scene

ROOT = Path(__file__).resolve().parent.parent.parent
SCENES = sorted((ROOT / "scenes").glob("*.yaml"))
METRIC_KEYS = {"odometry_error_m", "min_clearance_m", "collisions", "sim_time_s",
               "wall_time_s", "real_time_factor"}


def run_cli(*args) -> int:
    return main(["run", *[str(a) for a in args], "--quiet"])


def check_recording(path: Path, scene_path: Path, duration_s: float) -> dict:
    """Loads with numpy alone (no pickle) and checks the named, time-stamped channels."""
    with np.load(path, allow_pickle=False) as npz:
        arrays = {key: npz[key] for key in npz.files}
    scene = load_scene(scene_path)
    expected = {"robot.pose_true", "robot.pose_odometry", "robot.wheel_angles"}
    expected |= {f"person.{p.name}.pose_true" for p in scene.people()}
    if scene.leader is not None:
        expected.add("leader.pose_true")
    names = {key.rsplit(".", 1)[0] for key in arrays}
    assert expected <= names
    for name in names:
        t, data, fields = (arrays[f"{name}.{part}"] for part in ("t", "data", "fields"))
        assert t.ndim == 1 and data.shape == (len(t), len(fields)), name
        assert fields.dtype.kind == "U"
        assert np.all(np.diff(t) > 0) and t[0] == 0.0, name
        assert t[-1] == pytest.approx(duration_s, abs=0.051), name
        assert np.all(np.isfinite(data)), name
    assert list(arrays["robot.pose_true.fields"]) == ["x_m", "y_m", "heading_rad"]
    return arrays


@pytest.mark.parametrize("scene_path", SCENES, ids=lambda p: p.stem)
def test_every_scene_runs_one_second(scene_path, tmp_path):
    out = tmp_path / "out"
    assert run_cli(scene_path, "--duration", 1.0, "--record", out) == 0
    assert {"recording.npz", "metrics.json", "meta.json", "scene.yaml"} <= {
        p.name for p in out.iterdir()}
    check_recording(out / "recording.npz", scene_path, 1.0)
    metrics = json.loads((out / "metrics.json").read_text())
    assert METRIC_KEYS <= set(metrics)
    assert metrics["sim_time_s"] == pytest.approx(1.0)
    assert metrics["wall_time_s"] > 0
    np.testing.assert_allclose(metrics["real_time_factor"],
                               metrics["sim_time_s"] / metrics["wall_time_s"])
    assert metrics["odometry_error_m"] >= 0 and isinstance(metrics["collisions"], int)
    meta = json.loads((out / "meta.json").read_text())
    assert meta["completed"] is True
    assert meta["scene_name"] == scene_path.stem and meta["seed"] == load_scene(scene_path).seed
    # The copy of the resolved scene loads back.
    assert load_scene(out / "scene.yaml").name == scene_path.stem


BAD = {
    "unknown_field": ("robot:\n  max_sped_mps: 2.0\n", "robot.max_sped_mps"),
    "wrong_type": ("robot:\n  max_speed_mps: fast\n", "robot.max_speed_mps"),
    "missing_template_image": (
        "target:\n  name: a\n  path: {waypoints_m: [[1, 0], [2, 0]]}\n"
        "  marker: {marker: {template_image: nowhere.png}}\n",
        "target.marker.marker.template_image"),
    "negative_size": ("obstacles:\n  - {name: b, size_m: [1, -1, 1]}\n",
                      "obstacles[0].size_m[1]"),
    "path_with_one_point": ("passers_by:\n  - name: p\n    path: {waypoints_m: [[1, 0]]}\n",
                            "passers_by[0].path.waypoints_m"),
    "yaml_syntax_error": ("robot:\n  drive: [\n", None),
}


def expect_user_error(capfd, args, fragment: str | None, record_dir: Path):
    assert run_cli(*args, "--record", record_dir) == 2
    captured = capfd.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err + captured.out
    if fragment is not None:
        assert fragment in lines[0]
    assert not record_dir.exists()  # nothing written
    return lines[0]


@pytest.mark.parametrize("case", list(BAD))
def test_bad_scene_exits_2_with_one_line_and_writes_nothing(case, tmp_path, capfd):
    text, field = BAD[case]
    path = tmp_path / f"{case}.yaml"
    path.write_text(text)
    line = expect_user_error(capfd, [path, "--duration", 1.0], field, tmp_path / "rec")
    assert f"{path}:" in line
    assert re.search(rf"{re.escape(str(path))}:\d+: ", line), line  # file and line


@pytest.mark.parametrize("args, fragment", [
    (["--duration", "-1"], "--duration"),
    (["--seed", "-3"], "--seed"),
    (["--html", "replay.txt"], "--html"),
])
def test_bad_options_exit_2(args, fragment, tmp_path, capfd):
    expect_user_error(capfd, [SCENES[0], *args], fragment, tmp_path / "rec")


def test_missing_scene_file_exits_2(tmp_path, capfd):
    expect_user_error(capfd, [tmp_path / "nope.yaml"], "nope.yaml", tmp_path / "rec")


def test_repeated_waypoints_exit_2(tmp_path, capfd):
    path = tmp_path / "same.yaml"
    path.write_text("passers_by:\n  - name: p\n    path: {waypoints_m: [[1, 0], [1, 0]]}\n")
    expect_user_error(capfd, [path, "--duration", 0.2], "waypoints_m", tmp_path / "rec")


@pytest.fixture(scope="module")
def park_run(tmp_path_factory):
    """One short thesis_park run with a recording and an HTML replay, shared by the tests."""
    out = tmp_path_factory.mktemp("park")
    scene = ROOT / "scenes" / "thesis_park.yaml"
    code = run_cli(scene, "--duration", 1.0, "--record", out / "rec", "--html",
                   out / "replay.html")
    assert code == 0
    return out


def test_html_replay_is_self_contained(park_run):
    html = (park_run / "replay.html").read_text()
    assert len(html) > 100_000 and "<html" in html.lower()
    scripts = re.findall(r"<script\b[^>]*>", html, flags=re.IGNORECASE)
    assert scripts
    assert not [s for s in scripts if re.search(r"\bsrc\s*=", s, flags=re.IGNORECASE)]
    links = re.findall(r"<link\b[^>]*>", html, flags=re.IGNORECASE)
    assert not [s for s in links if re.search(r"href\s*=\s*[\"']?(https?:)?//", s)]
    # It holds this scene and its animation: Meshcat's msgpack commands, base64-embedded.
    commands = b"".join(base64.b64decode(m) for m in re.findall(
        r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html))
    for name in (b"alice", b"bob", b"carol", b"table", b"pillar", b"tree_foliage",
                 b"set_animation"):
        assert name in commands, name


def test_recording_of_the_html_run_is_complete(park_run):
    arrays = check_recording(park_run / "rec" / "recording.npz",
                             ROOT / "scenes" / "thesis_park.yaml", 1.0)
    recording = Recording.load(park_run / "rec" / "recording.npz")
    assert set(recording) == {key.rsplit(".", 1)[0] for key in arrays}


def test_same_seed_gives_identical_recordings(tmp_path):
    scene = ROOT / "scenes" / "thesis_park.yaml"
    for name in ("a", "b"):
        assert run_cli(scene, "--duration", 1.0, "--seed", 7, "--record", tmp_path / name) == 0
    with np.load(tmp_path / "a" / "recording.npz", allow_pickle=False) as a, \
            np.load(tmp_path / "b" / "recording.npz", allow_pickle=False) as b:
        assert sorted(a.files) == sorted(b.files)
        for key in a.files:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert json.loads((tmp_path / "a" / "meta.json").read_text())["seed"] == 7


class _StopAfter:
    """A Simulator whose AdvanceTo raises ``error`` on call number ``calls + 1``."""

    def __init__(self, calls: int, error: BaseException):
        self.calls, self.error = calls, error
        self.seen = 0
        stopper = self

        class Interrupted(runner_module.Simulator):
            def AdvanceTo(self, t):
                stopper.seen += 1
                if stopper.seen > stopper.calls:
                    raise stopper.error
                return super().AdvanceTo(t)

        self.cls = Interrupted


def test_ctrl_c_keeps_a_valid_partial_recording(tmp_path, monkeypatch, capfd):
    stop = _StopAfter(2, KeyboardInterrupt())  # 2 chunks of 0.5 s, then Ctrl-C
    monkeypatch.setattr(runner_module, "Simulator", stop.cls)
    scene = ROOT / "scenes" / "thesis_park.yaml"
    out = tmp_path / "rec"
    assert run_cli(scene, "--duration", 5.0, "--record", out) == 130
    assert "Traceback" not in capfd.readouterr().err
    meta = json.loads((out / "meta.json").read_text())
    assert meta["completed"] is False
    assert meta["sim_time_s"] == pytest.approx(1.0)
    check_recording(out / "recording.npz", scene, 1.0)
    metrics = json.loads((out / "metrics.json").read_text())
    assert METRIC_KEYS <= set(metrics) and metrics["sim_time_s"] == pytest.approx(1.0)


def test_an_exception_mid_run_keeps_the_recording_and_propagates(tmp_path, monkeypatch):
    stop = _StopAfter(1, RuntimeError("solver exploded"))
    monkeypatch.setattr(runner_module, "Simulator", stop.cls)
    scene = ROOT / "scenes" / "empty.yaml"
    out = tmp_path / "rec"
    with pytest.raises(RuntimeError, match="solver exploded"):
        run_cli(scene, "--duration", 3.0, "--record", out)
    meta = json.loads((out / "meta.json").read_text())
    assert meta["completed"] is False and meta["sim_time_s"] == pytest.approx(0.5)
    check_recording(out / "recording.npz", scene, 0.5)


def test_meta_records_the_drake_version(park_run):
    meta = json.loads((park_run / "rec" / "meta.json").read_text())
    assert meta["versions"]["drake"] == importlib.metadata.version("drake")
