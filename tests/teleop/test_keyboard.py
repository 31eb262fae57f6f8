"""Keyboard teleoperation, pure logic: steps, limits, stop, ramp, the page's lines."""

import ast
import math
from pathlib import Path

import numpy as np
import pytest

from follower.conventions import TrackStatus
from follower.teleop.keyboard import (
    KEY_BINDINGS,
    KeyAction,
    KeyboardTeleopParams,
    apply_presses,
    follower_status_line,
    leader_status_line,
    presses_since,
    quit_pressed,
    ramp_command,
    target_velocity,
)

ROOT = Path(__file__).resolve().parents[2]


def press(**counts) -> dict:
    presses = dict.fromkeys(KeyAction, 0)
    for name, n in counts.items():
        presses[KeyAction[name.upper()]] = n
    return presses


def test_every_action_has_an_arrow_and_a_letter_and_keycodes_are_unique():
    codes = [b.keycode for b in KEY_BINDINGS]
    assert len(set(codes)) == len(codes)
    assert len({b.label for b in KEY_BINDINGS}) == len(KEY_BINDINGS)
    by_action = {a: {b.keycode for b in KEY_BINDINGS if b.action == a} for a in KeyAction}
    assert by_action[KeyAction.FASTER] == {"ArrowUp", "KeyW"}
    assert by_action[KeyAction.SLOWER] == {"ArrowDown", "KeyS"}
    assert by_action[KeyAction.TURN_LEFT] == {"ArrowLeft", "KeyA"}
    assert by_action[KeyAction.TURN_RIGHT] == {"ArrowRight", "KeyD"}
    assert by_action[KeyAction.STOP] == {"Space"}
    assert by_action[KeyAction.QUIT] == {"KeyQ"}
    assert "KeyH" not in codes  # Meshcat's panel hides on H


def test_presses_are_click_count_increases_summed_per_action():
    labels = [b.label for b in KEY_BINDINGS]
    before = [0] * len(labels)
    now = list(before)
    now[labels.index("faster [up arrow]")] = 2
    now[labels.index("faster [W]")] = 1
    now[labels.index("turn right [D]")] = 1
    presses = presses_since(now, before)
    assert presses[KeyAction.FASTER] == 3
    assert presses[KeyAction.TURN_RIGHT] == 1
    assert sum(presses.values()) == 4
    # a reset count (the button was re-added) is no press
    assert sum(presses_since(before, now).values()) == 0


def test_steps_set_the_target_within_the_speed_limits():
    p = KeyboardTeleopParams(speed_step_mps=0.25, turn_step_radps=0.25, max_speed_mps=1.0,
                             max_reverse_speed_mps=0.3, max_omega_radps=0.6)
    steps = apply_presses((0, 0), press(faster=3, turn_left=1), p)
    assert steps == (3, 1)
    np.testing.assert_allclose(target_velocity(steps, p), [0.75, 0.25])
    steps = apply_presses(steps, press(faster=10, turn_left=10), p)
    assert steps == (4, 3)  # ceil(0.6 / 0.25) = 3: the last step is partial
    np.testing.assert_allclose(target_velocity(steps, p), [1.0, 0.6])
    steps = apply_presses(steps, press(slower=20, turn_right=20), p)
    assert steps == (-2, -3)  # reverse: ceil(0.3 / 0.25) = 2, capped at 0.3 m/s
    np.testing.assert_allclose(target_velocity(steps, p), [-0.3, -0.6])


def test_faster_then_slower_is_exactly_zero():
    p = KeyboardTeleopParams(speed_step_mps=0.1, turn_step_radps=0.1)
    steps = apply_presses((0, 0), press(faster=7, turn_left=3), p)
    steps = apply_presses(steps, press(slower=7, turn_right=3), p)
    assert target_velocity(steps, p).tolist() == [0.0, 0.0]


def test_stop_wins_over_every_other_key_of_the_same_poll():
    p = KeyboardTeleopParams()
    assert apply_presses((4, -2), press(stop=1, faster=3, turn_left=2), p) == (0, 0)


def test_quit():
    assert quit_pressed(press(quit=1)) and not quit_pressed(press(faster=1))


def test_ramp_keeps_the_acceleration_limits_and_lands_exactly_on_the_target():
    p = KeyboardTeleopParams(max_accel_mps2=1.5, max_angular_accel_radps2=6.0, period_s=0.05)
    u = np.zeros(2)
    history = []
    for _ in range(12):
        u = ramp_command([0.75, 0.5], u, p)
        history.append(u)
    history = np.array(history)
    # 0.075 m/s and 0.3 rad/s per 0.05 s period
    np.testing.assert_allclose(history[:3, 0], [0.075, 0.15, 0.225])
    np.testing.assert_allclose(history[:2, 1], [0.3, 0.5])
    assert history[9, 0] == 0.75 and history[-1, 1] == 0.5  # exactly, not 0.7499999
    for _ in range(20):
        u = ramp_command([0.0, 0.0], u, p)
    assert u.tolist() == [0.0, 0.0]


def test_turn_rate_is_capped_by_the_grip_limit_at_speed():
    p = KeyboardTeleopParams(max_lateral_accel_mps2=3.0, max_omega_radps=3.0)
    u = ramp_command([2.5, 3.0], [2.5, 0.0], p)
    assert u[0] == 2.5
    np.testing.assert_allclose(u[1], 0.3)  # alpha_max T = 6 * 0.05
    for _ in range(20):
        u = ramp_command([2.5, 3.0], u, p)
    np.testing.assert_allclose(u[1], 3.0 / 2.5)  # |v omega| <= a_lat


@pytest.mark.parametrize("name", ["speed_step_mps", "max_speed_mps", "period_s"])
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan])
def test_bad_params_are_rejected(name, value):
    with pytest.raises(ValueError, match=name):
        KeyboardTeleopParams(**{name: value}).validate()


def test_the_pages_lines():
    assert leader_status_line([0.75, 0.0], [0.75, 0.0]) == "leader: +0.75 m/s, +0.00 rad/s"
    assert leader_status_line([0.3, 0.0], [0.75, 0.25]) == \
        "leader: +0.30 m/s, +0.00 rad/s (set +0.75, +0.25)"
    assert follower_status_line(float(TrackStatus.TRACKING), [1.04, -0.05]) == \
        "follower: tracking, 1.04 m, -3 deg"
    assert follower_status_line(float(TrackStatus.COASTING), [2.0, 0.1]).startswith(
        "follower: coasting, 2.00 m")
    assert follower_status_line(float(TrackStatus.LOST), [2.0, 0.1]).startswith(
        "follower: lost")
    assert follower_status_line(float(TrackStatus.WAITING), [0.0, 0.0]) == "follower: waiting"
    assert follower_status_line(None, None) == "follower: not following"


def test_the_pure_module_imports_no_pydrake_and_no_diagrams():
    path = ROOT / "follower" / "teleop" / "keyboard.py"
    tree = ast.parse(path.read_text())
    modules = [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    modules += [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    assert not [m for m in modules if m.split(".")[0] in ("pydrake", "diagrams")], modules
