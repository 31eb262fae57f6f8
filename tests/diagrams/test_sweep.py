"""``follower sweep`` on Ray: files, resume, failures, a variant re-run, a real cluster.

These start Ray: run them in a loopback-only network namespace on shared machines
(``.ci/run`` does; DESIGN.md, Ray).
"""

import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from diagrams import sweep
from diagrams.cli import main
from follower.sweep.table import read_runs_csv

ROOT = Path(__file__).resolve().parents[2]
EMPTY = ROOT / "scenes" / "empty.yaml"
DURATION = "1.5"
pytestmark = pytest.mark.slow


def sweep_args(*argv) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    sweep.add_arguments(parser)
    return parser.parse_args([str(a) for a in argv])


@pytest.fixture(scope="module")
def four_runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "s"
    code = main(["sweep", str(EMPTY), "--runs", "2", "--duration", DURATION, "--workers", "2",
                 "--set", "follow.controller.distance_pid.kp=0.8,1.2", "--out", str(out),
                 "--quiet"])
    return code, out


def test_a_4_run_sweep_on_2_workers_writes_every_file(four_runs):
    code, out = four_runs
    assert code == 0
    rows = read_runs_csv(out / "runs.csv")
    assert [r["run_id"] for r in rows] == ["empty-c00-s0", "empty-c00-s1", "empty-c01-s0",
                                           "empty-c01-s1"]
    assert [r["follow.controller.distance_pid.kp"] for r in rows] == [0.8, 0.8, 1.2, 1.2]
    assert all(r["error"] == "" and r["sim_time_s"] == pytest.approx(1.5) for r in rows)
    assert all(isinstance(r["mean_distance_m"], float) for r in rows)
    for r in rows:
        run = out / "runs" / r["run_id"]
        metrics = json.loads((run / "metrics.json").read_text())
        assert metrics["mean_distance_m"] == pytest.approx(r["mean_distance_m"])
        assert f"seed: {r['variant_seed']}" in (run / "scene.yaml").read_text()
        assert f"kp: {r['follow.controller.distance_pid.kp']}" in (run / "scene.yaml").read_text()
    groups = json.loads((out / "summary.json").read_text())["groups"]
    assert [(g["scene"], g["set"], g["n"]) for g in groups] == [
        ("empty", {"follow.controller.distance_pid.kp": 0.8}, 2),
        ("empty", {"follow.controller.distance_pid.kp": 1.2}, 2)]
    first = [r["mean_distance_m"] for r in rows[:2]]
    assert groups[0]["metrics"]["mean_distance_m"]["median"] == pytest.approx(np.median(first))
    assert "follow.controller.distance_pid.kp=1.2" in (out / "summary.md").read_text()
    # The two seeds are different variants: different scenes, different runs.
    assert rows[0]["mean_distance_m"] != rows[1]["mean_distance_m"]


def test_resume_runs_nothing_the_second_time(four_runs, capsys):
    _, out = four_runs
    stamps = {p: p.stat().st_mtime_ns for p in (out / "runs").glob("*/metrics.json")}
    assert len(stamps) == 4
    code = main(["sweep", str(EMPTY), "--runs", "2", "--duration", DURATION,
                 "--set", "follow.controller.distance_pid.kp=0.8,1.2", "--out", str(out),
                 "--quiet"])
    assert code == 0 and "4 of 4 runs" in capsys.readouterr().out
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps


def test_more_runs_on_the_same_folder_runs_only_the_new_ones(four_runs):
    _, out = four_runs
    stamps = {p: p.stat().st_mtime_ns for p in (out / "runs").glob("*/metrics.json")}
    args = sweep_args(EMPTY, "--runs", "3", "--duration", DURATION, "--out", out,
                      "--set", "follow.controller.distance_pid.kp=0.8,1.2", "--quiet")
    runs, _ = sweep.plan(args)
    missing = [r["run_id"] for r in runs
               if not (out / "runs" / r["run_id"] / "row.json").is_file()]
    assert missing == ["empty-c00-s2", "empty-c01-s2"]
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps


def test_a_variant_rerun_with_follower_run_gives_the_same_metrics(four_runs, tmp_path):
    _, out = four_runs
    run = out / "runs" / "empty-c01-s1"
    assert main(["run", str(run / "scene.yaml"), "--duration", DURATION, "--record",
                 str(tmp_path / "again"), "--quiet"]) == 0
    old = json.loads((run / "metrics.json").read_text())
    new = json.loads((tmp_path / "again" / "metrics.json").read_text())
    for key in ("wall_time_s", "real_time_factor"):
        old.pop(key), new.pop(key)
    assert new == old


def test_bad_arguments_exit_2_with_one_line_before_any_work(tmp_path, capsys):
    out = tmp_path / "never"
    cases = [
        (["--set", "follow.controller.distance_pid.kq=1"], "unknown field 'kq'"),
        (["--set", "follow.controller.distance_pid.kp=fast"], "expected a number"),
        (["--set", "follow.tracker.period_s=0.1"], "is not set in a scene"),
        (["--set", "follow.vfh"], "expected KEY=V1,V2"),
        (["--runs", "0"], "--runs: must be >= 1"),
        (["--duration", "-1"], "--duration"),
    ]
    for extra, message in cases:
        code = main(["sweep", str(EMPTY), "--out", str(out), "--quiet", *extra])
        err = capsys.readouterr().err
        assert code == 2, extra
        assert message in err and err.count("\n") == 1, (extra, err)
    assert not out.exists()


def test_failed_runs_are_rows_with_their_error_and_the_others_finish(tmp_path):
    # 1. Variants that are invalid: the marker's yaw on the body 80 +- 60 deg, past 90 for
    #    some seeds. 2. A task that raises: the template picture is gone when it runs.
    picture = tmp_path / "logo.png"
    rng = np.random.default_rng(0)
    cv2.imwrite(str(picture), (rng.random((32, 32)) > 0.5).astype(np.uint8) * 255)
    text = EMPTY.read_text()
    yawed = tmp_path / "yawed.yaml"
    yawed.write_text(text.replace("name: empty", "name: yawed") + "\nvariation:\n"
                     "  marker_yaw_deg: 60.0\n")
    yawed.write_text(yawed.read_text().replace("marker:\n    marker:",
                                               "marker:\n    yaw_deg: 80.0\n    marker:"))
    logo = tmp_path / "logo.yaml"
    logo.write_text(text.replace("name: empty", "name: logo").replace(
        "{aruco_dictionary: DICT_4X4_50, aruco_id: 0, size_m: 0.10}",
        f"{{template_image: {picture}, size_m: 0.10}}"))
    args = sweep_args(yawed, logo, "--runs", "4", "--duration", "1.0", "--workers", "2",
                      "--out", tmp_path / "s", "--quiet")
    runs, keys = sweep.plan(args)
    invalid = [r["run_id"] for r in runs if "error" in r]
    assert invalid and all(r.startswith("yawed") for r in invalid)
    assert len(invalid) < 4  # some yawed variants are fine
    picture.unlink()
    rows, interrupted = sweep.execute(runs, tmp_path / "s", args, keys)
    assert not interrupted and len(rows) == 8
    by_id = {r["run_id"]: r for r in rows}
    for run_id in invalid:
        assert "invalid variant" in by_id[run_id]["error"]
        assert "yaw_deg" in by_id[run_id]["error"]
    logo_rows = [r for r in rows if r["scene"] == "logo"]
    assert all("no such image file" in r["error"] for r in logo_rows)
    fine = [r for r in rows if r["scene"] == "yawed" and r["run_id"] not in invalid]
    assert fine and all(r["error"] == "" and r["sim_time_s"] == pytest.approx(1.0)
                        for r in fine)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_sweep_against_a_running_one_machine_cluster(tmp_path):
    """`ray start --head --block` in its own process group, stopped by signalling that group
    (not `ray stop`, which would stop every Ray on the machine)."""
    ray = shutil.which("ray", path=str(Path(sys.executable).parent))
    port = _free_port()
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0"}
    # A short folder: Ray's socket paths must fit in 107 characters.
    ray_dir = tempfile.mkdtemp(prefix="ray-", dir="/tmp")
    head = subprocess.Popen([ray, "start", "--head", "--block", f"--port={port}",
                             "--num-cpus=2", "--include-dashboard=false",
                             "--disable-usage-stats", f"--temp-dir={ray_dir}"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 150
        while subprocess.run([ray, "status", f"--address=127.0.0.1:{port}"], env=env,
                             capture_output=True).returncode != 0:
            assert head.poll() is None and time.monotonic() < deadline, "no Ray head"
            time.sleep(1.0)
        out = tmp_path / "c"
        code = main(["sweep", str(EMPTY), "--runs", "2", "--duration", "1.0",
                     "--address", f"127.0.0.1:{port}", "--out", str(out), "--quiet"])
        assert code == 0
        rows = read_runs_csv(out / "runs.csv")
        assert len(rows) == 2 and all(r["error"] == "" for r in rows)
    finally:
        if head.poll() is None:
            os.killpg(head.pid, signal.SIGTERM)
            try:
                head.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(head.pid, signal.SIGKILL)
        shutil.rmtree(ray_dir, ignore_errors=True)


@pytest.mark.parametrize("signum, background", [(signal.SIGTERM, True),
                                                (signal.SIGINT, False)])
def test_a_signal_stops_a_sweep_and_keeps_every_finished_row(tmp_path, signum, background):
    """On one worker; a signal after the first row ends it with 128 + the signal, the
    finished rows in runs.csv and resumable. SIGTERM stops a sweep started as a
    non-interactive shell starts a background job (SIGINT ignored, and left so)."""
    out = tmp_path / "s"
    argv = [sys.executable, "-m", "diagrams.cli", "sweep", str(EMPTY), "--runs", "6",
            "--duration", "2.0", "--workers", "1", "--out", str(out), "--quiet"]
    sigint = signal.SIG_IGN if background else signal.SIG_DFL  # not inherited either way
    proc = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=lambda: signal.signal(signal.SIGINT, sigint))
    try:
        deadline = time.monotonic() + 240
        while not list(out.glob("runs/*/row.json")):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no run finished"
            time.sleep(0.2)
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 128 + signum, err
    assert "interrupted: kept every finished run" in err
    rows = read_runs_csv(out / "runs.csv")
    assert 1 <= len(rows) < 6 and all(r["error"] == "" for r in rows)
    assert sorted(p.parent.name for p in out.glob("runs/*/row.json")) == sorted(
        r["run_id"] for r in rows)


def test_an_ignored_signal_stays_ignored_when_asked():
    """``signals_interrupt(respect_ignored=True)`` (the sweep's) leaves ``nohup``'s SIGHUP
    ignored; without it the handler takes it over (``follower run``'s)."""
    from follower.interrupts import signals_interrupt

    old = signal.signal(signal.SIGHUP, signal.SIG_IGN)
    old_term = signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        with signals_interrupt(respect_ignored=True):
            assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
            assert signal.getsignal(signal.SIGTERM) not in (signal.SIG_IGN, signal.SIG_DFL)
        with signals_interrupt():
            assert signal.getsignal(signal.SIGHUP) not in (signal.SIG_IGN, signal.SIG_DFL)
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGHUP, old)
        signal.signal(signal.SIGTERM, old_term)
