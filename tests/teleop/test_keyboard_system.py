"""MeshcatKeyboard and MeshcatTeleopStatus on scripted buttons (Meshcat's button API)."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator, SimulatorStatus

from follower.conventions import TrackStatus
from follower.teleop.buttons import ScriptedButtons
from follower.teleop.keyboard import KEY_BINDINGS, KeyboardTeleopParams
from follower.teleop.keyboard_system import MeshcatKeyboard, MeshcatTeleopStatus


def drive(script, params=None, until_s=3.0):
    """Runs a MeshcatKeyboard alone; ``script``: [(time_s, label, n)] pressed before the
    simulator reaches time_s. Returns (times, commands, targets, final status, buttons)."""
    buttons = ScriptedButtons()
    dut = MeshcatKeyboard(buttons, params)
    simulator = Simulator(dut)
    context = simulator.get_mutable_context()
    simulator.Initialize()
    times, commands, targets = [], [], []
    status = None
    events = sorted(script)
    t = 0.0
    while t < until_s - 1e-9:
        t = round(t + dut.params.period_s, 9)
        for when, label, n in events:
            if abs(when - t) < 1e-9:
                buttons.press(label, n)
        status = simulator.AdvanceTo(t)
        times.append(context.get_time())
        commands.append(dut.GetOutputPort("velocity_command").Eval(context).copy())
        targets.append(dut.GetOutputPort("target_velocity").Eval(context).copy())
        if status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition:
            break
    return np.array(times), np.array(commands), np.array(targets), status, buttons


def test_one_button_per_key_bound_to_its_key_code():
    buttons = ScriptedButtons()
    MeshcatKeyboard(buttons)
    assert buttons.keycodes == {b.label: b.keycode for b in KEY_BINDINGS}


def test_forward_presses_ramp_the_command_within_the_acceleration_limit():
    p = KeyboardTeleopParams(speed_step_mps=0.25, max_accel_mps2=1.5, period_s=0.05)
    t, u, target, _, _ = drive([(0.5, "faster [up arrow]", 2), (0.5, "faster [W]", 1)], p,
                               until_s=2.0)
    before = t < 0.5 - 1e-9
    assert np.all(u[before] == 0.0)
    np.testing.assert_allclose(target[~before], [[0.75, 0.0]] * int(np.sum(~before)))
    # Clicks that come while the simulator waits at 0.45 s are read by the update due at
    # 0.45 s (Drake runs it at the start of the next advance): one step of 0.075 at 0.5 s.
    first = int(np.argmax(u[:, 0] > 0))
    np.testing.assert_allclose([t[first], u[first, 0]], [0.5, 0.075])
    np.testing.assert_allclose(np.diff(u[first - 1:first + 4, 0]), [0.075] * 4)
    assert u[-1].tolist() == [0.75, 0.0]


def test_turn_then_stop():
    t, u, _, _, _ = drive([(0.2, "faster [up arrow]", 2), (0.2, "turn left [A]", 2),
                           (1.0, "turn right [right arrow]", 3), (2.0, "stop [space]", 1)])
    np.testing.assert_allclose(u[np.searchsorted(t, 0.9)], [0.5, 0.5])  # left = +omega
    np.testing.assert_allclose(u[np.searchsorted(t, 1.9)], [0.5, -0.25])
    assert u[-1].tolist() == [0.0, 0.0]


def test_quit_ends_the_simulation_at_the_poll_that_reads_it():
    t, _, _, status, _ = drive([(1.0, "quit [Q]", 1)], until_s=3.0)
    assert status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition
    assert "quit" in status.FormatMessage()
    np.testing.assert_allclose(t[-1], 0.95)  # the update due at 0.95 s read it


def test_same_clicks_same_commands():
    script = [(0.3, "faster [W]", 4), (0.7, "turn right [D]", 1), (1.2, "slower [S]", 2)]
    _, u1, _, _, _ = drive(script)
    _, u2, _, _, _ = drive(script)
    np.testing.assert_array_equal(u1, u2)


@pytest.fixture
def status_dut():
    buttons = ScriptedButtons()
    dut = MeshcatTeleopStatus(buttons, period_s=0.2)
    context = dut.CreateDefaultContext()
    dut.GetInputPort("velocity_command").FixValue(context, [0.5, 0.25])
    dut.GetInputPort("target_velocity").FixValue(context, [0.5, 0.25])
    return dut, context, buttons


def test_status_lines_are_shown_and_only_resent_when_they_change(status_dut):
    dut, context, buttons = status_dut
    dut.GetInputPort("track_status").FixValue(context, [float(TrackStatus.TRACKING)])
    dut.GetInputPort("target_distance_bearing").FixValue(context, [1.03, 0.1])
    dut.ForcedPublish(context)
    assert buttons.order == ["leader: +0.50 m/s, +0.25 rad/s",
                             "follower: tracking, 1.03 m, +6 deg", "sim time: 0.0 s"]
    adds = buttons.adds
    dut.ForcedPublish(context)
    assert buttons.adds == adds
    dut.GetInputPort("track_status").FixValue(context, [float(TrackStatus.LOST)])
    dut.ForcedPublish(context)
    assert buttons.order == ["leader: +0.50 m/s, +0.25 rad/s",
                             "follower: lost, 1.03 m, +6 deg", "sim time: 0.0 s"]
    assert buttons.adds == adds + 2  # the follower's line and the one after it


def test_the_sim_time_is_the_last_line_and_alone_is_resent_as_time_goes_on(status_dut):
    dut, context, buttons = status_dut
    dut.ForcedPublish(context)
    adds = buttons.adds
    context.SetTime(12.34)
    dut.ForcedPublish(context)
    assert buttons.order == ["leader: +0.50 m/s, +0.25 rad/s", "follower: not following",
                             "sim time: 12.3 s"]
    assert buttons.adds == adds + 1


def test_status_without_a_follower(status_dut):
    dut, context, buttons = status_dut
    dut.ForcedPublish(context)
    assert buttons.order[1] == "follower: not following"
