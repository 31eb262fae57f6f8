"""`follower teleop`: the keyboard drives the leader in the follow diagram (scripted keys,
no browser: see test_teleop_browser.py for the real page), the command's errors and Ctrl-C."""

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator, SimulatorStatus

from diagrams.cli import main
from diagrams.follow import build
from diagrams.teleop import build_teleop, build_teleop_stack
from follower.recording import Recording
from follower.scene import load_scene
from follower.teleop.buttons import ScriptedButtons

ROOT = Path(__file__).resolve().parents[2]
LEADER_SCENE = ROOT / "scenes" / "leader_robot.yaml"


def heading_change(pose, t0, t1):
    h = np.unwrap(pose["heading_rad"])
    return float(np.interp(t1, pose.t, h) - np.interp(t0, pose.t, h))


def displacement(pose, t0, t1):
    xy = np.stack([pose["x_m"], pose["y_m"]], axis=1)
    a = np.array([np.interp(t0, pose.t, xy[:, k]) for k in range(2)])
    b = np.array([np.interp(t1, pose.t, xy[:, k]) for k in range(2)])
    return b - a


@pytest.mark.slow
def test_keys_drive_the_leader_and_the_robot_follows(tmp_path):
    scene = load_scene(LEADER_SCENE)
    buttons = ScriptedButtons()
    sim = build_teleop(scene, asset_dir=tmp_path, buttons=buttons)
    simulator = Simulator(sim.diagram)
    context = simulator.get_mutable_context()
    simulator.Initialize()
    script = [(1.0, "faster [up arrow]", 2), (1.0, "faster [W]", 1),
              (6.0, "turn left [A]", 1), (6.0, "turn left [left arrow]", 1),
              (9.0, "stop [space]", 1), (12.0, "quit [Q]", 1)]
    for when, label, times in script:
        simulator.AdvanceTo(when)
        buttons.press(label, times)
    status = simulator.AdvanceTo(30.0)
    assert status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition
    np.testing.assert_allclose(context.get_time(), 12.0)  # the poll due at 12 s read Q
    rec = sim.recording(context)
    leader, robot = rec["leader.pose_true"], rec["robot.pose_true"]
    command = rec["leader.command"]

    np.testing.assert_allclose(command.at(5.0), [0.75, 0.0])
    np.testing.assert_allclose(command.at(8.0), [0.75, 0.5])
    np.testing.assert_allclose(command.at(11.0), [0.0, 0.0])
    # forward at 0.75 m/s, straight
    d = displacement(leader, 2.0, 6.0)
    np.testing.assert_allclose(np.linalg.norm(d) / 4.0, 0.75, rtol=0.03)
    assert abs(heading_change(leader, 2.0, 6.0)) < 0.02
    # turning left (counter-clockwise) at 0.5 rad/s
    np.testing.assert_allclose(heading_change(leader, 6.5, 9.0) / 2.5, 0.5, rtol=0.05)
    # stopped on space
    assert np.linalg.norm(displacement(leader, 9.8, 11.9)) < 1e-3
    # the follower came along and stands about the reference distance (1 m) behind the
    # marker on the leader's mast (it closes in a little while the leader brakes: 0.88 m)
    assert np.linalg.norm(displacement(robot, 0.0, 11.9)) > 3.5
    gap = np.hypot(*(rec["target.marker.pose_true"].at(11.9)[:2] - robot.at(11.9)[:2]))
    assert 0.75 < gap < 1.25, gap
    assert np.all(rec["robot.clearance"]["in_contact"] == 0)
    assert sim.meta["teleop"]["driver"] == "keyboard"


def test_the_teleop_stack_exports_the_ports_the_follow_diagram_wires():
    scene = load_scene(LEADER_SCENE)
    stack = build_teleop_stack(scene, ScriptedButtons()).diagram
    inputs = {stack.get_input_port(k).get_name() for k in range(stack.num_input_ports())}
    outputs = {stack.get_output_port(k).get_name() for k in range(stack.num_output_ports())}
    assert inputs == {"track_status", "target_distance_bearing"}
    assert outputs == {"velocity_command", "target_velocity"}


def test_a_leader_driver_needs_a_leader():
    scene = load_scene(ROOT / "scenes" / "empty.yaml")
    stack = build_teleop_stack(load_scene(LEADER_SCENE), ScriptedButtons())
    with pytest.raises(ValueError, match="leader"):
        build(scene, asset_dir=Path(tempfile.mkdtemp()), leader_stack=stack)


@pytest.mark.parametrize("args, message", [
    ([str(ROOT / "scenes" / "empty.yaml")], "no leader robot"),
    (["no_such_scene.yaml"], "no_such_scene.yaml"),
    (["--duration", "-1"], "--duration"),
    (["--html", "replay.txt"], "--html"),
])
def test_bad_input_exits_2_with_one_line(args, message, capsys, tmp_path):
    args = [a.replace("replay.txt", str(tmp_path / "replay.txt")) for a in args]
    assert main(["teleop", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and err.startswith("follower teleop: error")
    assert not list(tmp_path.iterdir())


def read_url(proc, timeout_s=60.0) -> str:
    """The Meshcat URL the command prints first."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if line.startswith("Meshcat: "):
            return line.split(" ", 1)[1].strip()
        if not line and proc.poll() is not None:
            break
    raise AssertionError(f"no Meshcat URL printed (exit code {proc.poll()})")


@pytest.mark.slow
def test_ctrl_c_writes_what_ran_so_far(tmp_path):
    exe = Path(sys.executable).with_name("follower")
    with open(tmp_path / "stderr.txt", "w") as err:
        proc = subprocess.Popen([str(exe), "teleop", "--record", str(tmp_path / "run")],
                                stdout=subprocess.PIPE, stderr=err, text=True,
                                env={**os.environ})
        try:
            assert read_url(proc).startswith("http://localhost:")
            time.sleep(3.0)
            proc.send_signal(signal.SIGINT)
            assert proc.wait(timeout=60) == 130
        finally:
            if proc.poll() is None:
                proc.kill()
    meta = json.loads((tmp_path / "run" / "meta.json").read_text())
    assert meta["completed"] is False and meta["teleop"]["driver"] == "keyboard"
    rec = Recording.load(tmp_path / "run" / "recording.npz")
    assert rec["leader.pose_true"].t[-1] > 0.5  # real time: about 3 s minus start-up
    assert rec["leader.command"]["v_mps"].max() == 0.0  # nobody pressed a key
    assert "interrupted" in (tmp_path / "stderr.txt").read_text()
