"""`follower teleop` in a real browser: headless Chromium (Debian's ``chromium`` and
``chromium-driver``) opens the live Meshcat page, presses keys, and the recording shows the
leader obeying them and the robot following.

Selenium is pointed at the system chromedriver and browser, so nothing is downloaded; the
page is on localhost only (CI runs this in a loopback-only network namespace). Set
``FOLLOWER_TELEOP_SCREENSHOT=path.png`` to keep the screenshot (the README's docs/teleop.png).
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from follower.recording import Recording

CHROMIUM = next((p for p in (shutil.which("chromium"), "/usr/bin/chromium") if p and
                 os.access(p, os.X_OK)), None)
CHROMEDRIVER = next((p for p in ("/usr/bin/chromedriver", shutil.which("chromedriver"))
                     if p and os.access(p, os.X_OK)), None)
MISSING = ("Debian's chromium and chromium-driver are not installed (apt-get install -y "
           "chromium chromium-driver; .ci/run installs them when it can): the teleop page "
           "is not tested in a browser here")

pytestmark = [pytest.mark.slow, pytest.mark.skipif(not (CHROMIUM and CHROMEDRIVER),
                                                   reason=MISSING)]

SPEED_MPS = 0.75  # three "faster" presses of 0.25 m/s
TURN_RADPS = 0.5  # two "turn left" presses of 0.25 rad/s
DRIVING_WINDOW = (640, 480)  # [px]
SCREENSHOT_WINDOW = (1000, 800)  # [px], the README's docs/teleop.png (1000 x 657 page)
HOLD_S = 3.5  # simulated time of each phase [s], read from the page's "sim time" line
MAX_DURATION_S = 120.0  # a cap well beyond the ~25 s the presses take (a loaded machine)


def start_teleop(tmp_path: Path):
    """The command in a subprocess; returns (process, Meshcat URL, stdout lines so far)."""
    exe = Path(sys.executable).with_name("follower")
    err = open(tmp_path / "stderr.txt", "w")  # closed in the test, with the process
    proc = subprocess.Popen(
        [str(exe), "teleop", "--record", str(tmp_path / "run"), "--html",
         str(tmp_path / "replay.html"), "--duration", str(MAX_DURATION_S)],
        stdout=subprocess.PIPE, stderr=err, text=True, env={**os.environ})
    proc.stderr_file = err
    lines: list[str] = []
    url = threading.Event()

    def read():
        for line in proc.stdout:
            lines.append(line)
            if line.startswith("Meshcat: "):
                url.set()

    threading.Thread(target=read, daemon=True).start()
    if not url.wait(timeout=60):
        proc.kill()
        raise AssertionError(f"no Meshcat URL printed: {lines}, "
                             f"{(tmp_path / 'stderr.txt').read_text()}")
    address = next(x for x in lines if x.startswith("Meshcat: ")).split(" ", 1)[1].strip()
    return proc, address, lines


def open_browser():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage",
                "--enable-unsafe-swiftshader", "--window-size={},{}".format(*DRIVING_WINDOW),
                "--no-first-run", "--disable-extensions"):
        options.add_argument(arg)
    return webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)


def panel_text(driver) -> str:
    """The text of Meshcat's control panel (one round trip: element-wise reads are slow
    while the page renders)."""
    return driver.execute_script(
        "const p = document.querySelector('.dg.main'); return p ? p.innerText : '';")


def wait_for(predicate, timeout_s: float, what: str):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


def show(driver, line: str, timeout_s: float = 20.0) -> None:
    """Waits until the page's panel shows ``line``."""
    wait_for(lambda: line in panel_text(driver).splitlines(), timeout_s, f"{line!r} on the page")


def page_sim_time(driver) -> float | None:
    """The simulated time [s] the page shows (its "sim time: 12.3 s" line), None if none."""
    line = next((x for x in panel_text(driver).splitlines() if x.startswith("sim time: ")),
                None)
    return None if line is None else float(line.split()[2])


def hold(driver, duration_s: float, timeout_s: float = 90.0) -> None:
    """Waits until the simulation, as the page shows it, is ``duration_s`` further on: the
    phases last that long in simulated time however far the run falls behind real time (a
    loaded machine)."""
    wait_for(lambda: page_sim_time(driver) is not None, 20, "the sim time on the page")
    start = page_sim_time(driver)
    wait_for(lambda: (page_sim_time(driver) or 0.0) >= start + duration_s, timeout_s,
             f"{duration_s} s of simulated time from {start} s")


def press(driver, *keys):
    """Real key presses (WebDriver input, in one round trip)."""
    from selenium.webdriver.common.action_chains import ActionChains

    ActionChains(driver).send_keys(*keys).perform()


def phase_times(command):
    """When the recorded leader command reached full speed, started turning, reached the
    full turn rate, started braking (space) and stood still again. The presses of one key
    may land in different polls (Selenium is slow on a loaded machine), so each phase
    starts where the command reached its final value, not at the first press."""
    v, w, t = command["v_mps"], command["omega_radps"], command.t

    def first(mask, what):
        assert mask.any(), f"the leader's command never {what}: {v.max()=}, {w.max()=}"
        return t[np.argmax(mask)]

    t_full = first(v >= SPEED_MPS - 1e-9, f"reached {SPEED_MPS} m/s")
    t_turn = first(w > 0, "turned left")
    t_turn_full = first(w >= TURN_RADPS - 1e-9, f"reached {TURN_RADPS} rad/s")
    t_brake = first((t > t_turn_full) & (v < SPEED_MPS - 1e-9), "braked")
    t_stopped = first((t > t_brake) & (v == 0) & (w == 0), "stopped")
    return t_full, t_turn, t_turn_full, t_brake, t_stopped


def test_keys_in_the_page_drive_the_leader_and_the_robot_follows(tmp_path):
    from selenium.webdriver.common.keys import Keys

    started = time.monotonic()
    proc, url, _ = start_teleop(tmp_path)
    assert url.startswith("http://localhost:") or url.startswith("http://127.0.0.1:")
    driver = None
    try:
        driver = open_browser()
        driver.get(url)
        wait_for(lambda: "quit [Q]" in panel_text(driver), 30, "the teleop buttons")
        # Meshcat's control panel starts closed: open it (as a user would) to see the keys
        # and the status lines.
        driver.execute_script("document.querySelector('.dg.main .close-button').click();")
        # ... with the scene tree folded, so the keys and the status fit on the screen
        driver.execute_script("""
            for (const t of document.querySelectorAll('.dg.main li.title'))
              if (t.innerText.trim() === 'Scene') { t.click(); break; }""")
        text = panel_text(driver)
        for label in ("faster [W]", "slower [down arrow]", "turn left [A]",
                      "turn right [right arrow]", "stop [space]"):
            assert label in text

        # Each phase lasts HOLD_S of simulated time from when the page shows the command
        # reached (the simulation may run behind real time: the page shows its time).
        press(driver, Keys.ARROW_UP, Keys.ARROW_UP, "w")
        show(driver, f"leader: +{SPEED_MPS:.2f} m/s, +0.00 rad/s")
        hold(driver, HOLD_S)
        press(driver, Keys.ARROW_LEFT, "a")
        # the page shows the leader's command and the follower's status while driving
        show(driver, f"leader: +{SPEED_MPS:.2f} m/s, +{TURN_RADPS:.2f} rad/s")
        live = wait_for(lambda: next((x for x in panel_text(driver).splitlines()
                                      if x.startswith("follower: tracking, ")), None),
                        20, "the follower's status on the page")
        hold(driver, HOLD_S - 1.0)
        # Rendering costs CPU (WebGL on SwiftShader) the real-time run needs: the window is
        # small while driving and screenshot-sized only for the screenshot.
        driver.set_window_size(*SCREENSHOT_WINDOW)
        hold(driver, 1.0)
        driver.save_screenshot(str(tmp_path / "teleop.png"))
        driver.set_window_size(*DRIVING_WINDOW)
        press(driver, Keys.SPACE)
        show(driver, "leader: +0.00 m/s, +0.00 rad/s")
        hold(driver, HOLD_S)
        press(driver, "q")
        assert proc.wait(timeout=60) == 0
    finally:
        if driver is not None:
            driver.quit()
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
        proc.stderr_file.close()
    elapsed = time.monotonic() - started
    if os.environ.get("FOLLOWER_TELEOP_SCREENSHOT"):
        shutil.copy(tmp_path / "teleop.png", os.environ["FOLLOWER_TELEOP_SCREENSHOT"])

    meta = json.loads((tmp_path / "run" / "meta.json").read_text())
    assert meta["completed"] is True and meta["sim_time_s"] < MAX_DURATION_S  # Q ended it
    assert (tmp_path / "replay.html").stat().st_size > 1_000_000
    rec = Recording.load(tmp_path / "run" / "recording.npz")
    leader, robot = rec["leader.pose_true"], rec["robot.pose_true"]
    marker = rec["target.marker.pose_true"]
    t_full, t_turn, t_turn_full, t_brake, t_stopped = phase_times(rec["leader.command"])
    end = leader.t[-1]
    report = {"t_full": t_full, "t_turn": t_turn, "t_turn_full": t_turn_full,
              "t_brake": t_brake, "t_stopped": t_stopped, "end": end, "elapsed_s": elapsed,
              "page": live}

    # Forward: from the command's reaching full speed (plus the drive's lag) to the first
    # turn press, the leader drove straight ahead at the commanded speed.
    t0, t1 = t_full + 0.3, t_turn
    assert t1 - t0 > 1.5, report
    p0, p1 = leader.at(t0), leader.at(t1)
    speed = np.hypot(*(p1[:2] - p0[:2])) / (t1 - t0)
    heading = np.unwrap(leader["heading_rad"])
    along = np.dot(p1[:2] - p0[:2], [np.cos(p0[2]), np.sin(p0[2])])
    assert along > 0.99 * np.hypot(*(p1[:2] - p0[:2])), report
    np.testing.assert_allclose(speed, SPEED_MPS, rtol=0.03, err_msg=str(report))
    assert abs(np.interp(t1, leader.t, heading) - np.interp(t0, leader.t, heading)) < 0.02
    # Turn: left (counter-clockwise, heading increasing) at the commanded rate.
    t2, t3 = t_turn_full + 0.3, t_brake
    assert t3 - t2 > 1.5, report
    rate = (np.interp(t3, leader.t, heading) - np.interp(t2, leader.t, heading)) / (t3 - t2)
    np.testing.assert_allclose(rate, TURN_RADPS, rtol=0.05, err_msg=str(report))
    # Stop: still from the end of the braking ramp to the end of the run.
    assert end - t_stopped > 1.5, report
    moved = np.hypot(*(leader.at(end)[:2] - leader.at(t_stopped + 0.2)[:2]))
    assert moved < 0.005, report
    # The follower followed: it drove, never touched anything, and ends about the
    # reference distance (1 m) behind the marker on the leader's mast.
    assert np.hypot(*(robot.at(end)[:2] - robot.at(0.0)[:2])) > 3.0, report
    gap = np.hypot(*(marker.at(end)[:2] - robot.at(end)[:2]))
    assert 0.7 < gap < 1.3, {**report, "gap_m": gap}
    assert np.all(rec["robot.clearance"]["in_contact"] == 0)
    print(json.dumps({**report, "speed_mps": speed, "turn_radps": rate, "stop_moved_m": moved,
                      "gap_m": gap}, default=float))
