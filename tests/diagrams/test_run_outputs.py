"""`follower run`'s outputs under stress (issue 9): output paths checked before simulating,
a lock on the --record folder, and SIGTERM / SIGHUP / SIGINT keeping the partial recording
and removing the temporary folders."""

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

import follower.runner as runner_module
from diagrams.cli import main
from follower.errors import UserError
from follower.recording import Recording
from follower.run_output import lock_record_dir

ROOT = Path(__file__).resolve().parents[2]
EMPTY = ROOT / "scenes" / "empty.yaml"


def run_cli(*args) -> int:
    return main(["run", *[str(a) for a in args], "--quiet"])


def one_line(capfd) -> str:
    captured = capfd.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err + captured.out
    return lines[0]


@pytest.fixture
def no_simulation(monkeypatch):
    """Fails the test if a Simulator is made: the command must stop before simulating."""
    def refuse(*args, **kwargs):
        raise AssertionError("simulated although an output path is bad")

    monkeypatch.setattr(runner_module, "Simulator", refuse)


@pytest.fixture
def private_tmp(tmp_path, monkeypatch):
    """tempfile's folder for this test only (the temporary assets folder goes there)."""
    folder = tmp_path / "tmp"
    folder.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder


@pytest.mark.parametrize("option, make_path", [
    ("--record", lambda tmp: Path("/proc/follower-issue-9/rec")),
    ("--record", lambda tmp: tmp / "afile"),
    ("--record", lambda tmp: tmp / "afile" / "rec"),
    ("--html", lambda tmp: Path("/proc/follower-issue-9.html")),
    ("--html", lambda tmp: tmp / "afile" / "replay.html"),
    ("--html", lambda tmp: tmp / "folder.html"),
    ("--video", lambda tmp: Path("/proc/follower-issue-9.mp4")),
])
def test_an_unwritable_output_path_exits_2_before_simulating(option, make_path, tmp_path, capfd,
                                                             no_simulation, private_tmp):
    (tmp_path / "afile").write_text("keep me")
    (tmp_path / "folder.html").mkdir()
    path = make_path(tmp_path)
    scene = ROOT / "scenes" / "thesis_park.yaml"
    before = sorted(p.name for p in tmp_path.iterdir())
    assert run_cli(scene, option, path) == 2
    assert option in one_line(capfd)
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written
    assert (tmp_path / "afile").read_text() == "keep me"
    assert list(private_tmp.iterdir()) == []


def test_a_second_run_into_a_locked_record_folder_exits_2(tmp_path, capfd, no_simulation):
    record = tmp_path / "rec"
    with lock_record_dir(record):
        files = sorted(p.name for p in record.iterdir())
        assert run_cli(EMPTY, "--duration", 0.5, "--record", record) == 2
        line = one_line(capfd)
        assert "--record" in line and "another run" in line and str(record) in line
        assert sorted(p.name for p in record.iterdir()) == files
    assert not record.exists()  # the lock file goes with the lock, and the folder it made


def test_the_lock_is_exclusive_and_released(tmp_path):
    record = tmp_path / "rec"
    with lock_record_dir(record):
        with pytest.raises(UserError, match="another run"), lock_record_dir(record):
            pass
    with lock_record_dir(record):  # free again
        pass
    with lock_record_dir(None):  # no folder, no lock
        pass


def test_the_lock_leaves_no_folder_it_created(tmp_path):
    record = tmp_path / "new" / "rec"
    with lock_record_dir(record):
        assert record.is_dir()
    assert not (tmp_path / "new").exists()


def test_a_huge_duration_exits_2(tmp_path, capfd, no_simulation):
    assert run_cli(EMPTY, "--duration", "1e9", "--record", tmp_path / "rec") == 2
    assert "--duration" in one_line(capfd)
    assert not (tmp_path / "rec").exists()


class _SignalAt:
    """A Simulator whose AdvanceTo sends ``signum`` to this process on call ``at``."""

    def __init__(self, at: int, signum: int):
        self.calls = 0
        outer = self

        class Signalling(runner_module.Simulator):
            def AdvanceTo(self, t):
                outer.calls += 1
                if outer.calls == at:
                    os.kill(os.getpid(), signum)
                return super().AdvanceTo(t)

        self.cls = Signalling


@pytest.mark.parametrize("signum, code", [(signal.SIGTERM, 143), (signal.SIGHUP, 129),
                                          (signal.SIGINT, 130)])
def test_a_signal_keeps_the_partial_recording_like_ctrl_c(signum, code, tmp_path, monkeypatch,
                                                          capfd, private_tmp):
    """The signal arrives inside the third chunk: what ran (1.0 s and a bit) is written."""
    monkeypatch.setattr(runner_module, "Simulator", _SignalAt(3, signum).cls)
    record = tmp_path / "rec"
    if signum == signal.SIGINT:
        assert run_cli(EMPTY, "--duration", 5.0, "--record", record) == code
    else:
        with pytest.raises(SystemExit) as exited:
            run_cli(EMPTY, "--duration", 5.0, "--record", record)
        assert exited.value.code == code
    assert "interrupted" in one_line(capfd)
    meta = json.loads((record / "meta.json").read_text())
    assert meta["completed"] is False
    assert 1.0 <= meta["sim_time_s"] < 1.6
    recording = Recording.load(record / "recording.npz")
    t = recording["robot.pose_true"].t
    assert t[0] == 0.0 and 0.9 < t[-1] <= meta["sim_time_s"] + 1e-9
    assert sorted(p.name for p in record.iterdir()) == sorted(
        ["recording.npz", "metrics.json", "meta.json", "scene.yaml"])  # no lock file left
    assert list(private_tmp.iterdir()) == []  # the assets folder is gone
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL  # handlers restored


def test_a_signal_while_the_outputs_are_written_does_not_cut_them_short(tmp_path, monkeypatch,
                                                                        capfd, private_tmp):
    import diagrams.run_command as run_command

    real = run_command.write_run

    def write_run_signalled(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGTERM)  # arrives while the run folder is written
        return real(*args, **kwargs)

    monkeypatch.setattr(run_command, "write_run", write_run_signalled)
    record = tmp_path / "rec"
    with pytest.raises(SystemExit) as exited:
        run_cli(EMPTY, "--duration", 0.5, "--record", record)
    assert exited.value.code == 143
    meta = json.loads((record / "meta.json").read_text())
    assert meta["completed"] is True and meta["sim_time_s"] == pytest.approx(0.5)
    Recording.load(record / "recording.npz")
    assert list(private_tmp.iterdir()) == []


def _wait_for(predicate, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.2)
    return False


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP])
def test_a_real_process_killed_mid_run_keeps_its_recording(signum, tmp_path):
    """``follower run`` as a process: a second run into its folder exits 2 while it runs;
    SIGTERM / SIGHUP then end it with 128 + signal, the partial recording written and its
    temporary folder removed."""
    exe = Path(sys.executable).with_name("follower")
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = {**os.environ, "TMPDIR": str(tmp)}
    record = tmp_path / "rec"
    first = subprocess.Popen([str(exe), "run", str(EMPTY), "--duration", "600", "--record",
                              str(record), "--quiet"], env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    try:
        assert _wait_for(lambda: any(tmp.iterdir()), 120), "the run never started building"
        second = subprocess.run([str(exe), "run", str(EMPTY), "--duration", "1", "--record",
                                 str(record), "--quiet"], env=env, capture_output=True,
                                text=True, timeout=120)
        assert second.returncode == 2, second.stderr
        assert len(second.stderr.strip().splitlines()) == 1 and "another run" in second.stderr
        time.sleep(8.0)  # let it simulate a little
        first.send_signal(signum)
        out, err = first.communicate(timeout=120)
    finally:
        if first.poll() is None:
            first.kill()
    assert first.returncode == 128 + signum, err
    assert "Traceback" not in err and "interrupted" in err
    meta = json.loads((record / "meta.json").read_text())
    assert meta["completed"] is False and meta["sim_time_s"] >= 0.0
    with np.load(record / "recording.npz", allow_pickle=False) as npz:
        t = npz["robot.pose_true.t"]
    assert t[-1] == pytest.approx(meta["sim_time_s"], abs=0.06)
    assert list(tmp.iterdir()) == []


@pytest.mark.slow
def test_teleop_killed_mid_run_keeps_its_recording(tmp_path):
    """``follower teleop`` shares run's writing (simulate_and_write): SIGTERM there too."""
    exe = Path(sys.executable).with_name("follower")
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    record = tmp_path / "run"
    proc = subprocess.Popen([str(exe), "teleop", "--record", str(record)],
                            env={**os.environ, "TMPDIR": str(tmp)}, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:  # the Meshcat URL comes first
            if proc.stdout.readline().startswith("Meshcat: ") or proc.poll() is not None:
                break
        assert _wait_for(lambda: any(tmp.iterdir()), 60)
        time.sleep(5.0)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, err
    assert "Traceback" not in err
    meta = json.loads((record / "meta.json").read_text())
    assert meta["completed"] is False and meta["teleop"]["driver"] == "keyboard"
    assert Recording.load(record / "recording.npz")["leader.pose_true"].t[-1] >= 0.0
    assert list(tmp.iterdir()) == []
