"""The safety layer: stops before anyone at 0.5 m whatever the command; gives way."""

import numpy as np
import pytest

from follower.control.safety import SafetyParams, safe_command, speed_cap

P = SafetyParams()
FOOT = 0.31


def closing_run(v_cmd, person_x, dt=0.01, decel=1.5, steps=800):
    """A robot from rest at x = 0 commanded v_cmd (a stubborn follow law), accelerating and
    braking at most ``decel`` (the drive's limit), the command through the safety layer at
    10 Hz (held)."""
    x, v, cmd = 0.0, 0.0, 0.0
    closest = np.inf
    for k in range(steps):
        if k % 10 == 0:
            cmd, _, _ = safe_command(v_cmd, 0.0, people_B=[[person_x - x, 0.0]],
                                     returns_B=[[person_x - x, 0.0]], footprint_radius_m=FOOT,
                                     params=SafetyParams(max_reverse_mps=0.0))
        v = max(cmd, v - decel * dt) if cmd < v else min(cmd, v + decel * dt)
        x += v * dt
        closest = min(closest, person_x - x)
    return closest, v


@pytest.mark.parametrize("v_cmd", [0.5, 1.0, 2.5])
@pytest.mark.parametrize("start_gap", [1.0, 2.0, 4.0])
def test_the_robot_stops_before_any_person_at_05_m_whatever_the_command(v_cmd, start_gap):
    closest, v_end = closing_run(v_cmd, start_gap)
    if start_gap > P.min_person_distance_m:
        assert closest >= P.min_person_distance_m - 0.02
    assert abs(v_end) < 1e-9


def test_the_cap_closed_form():
    assert speed_cap(0.5, P) == 0.0 and speed_cap(0.3, P) == 0.0
    np.testing.assert_allclose(speed_cap(1.5, P), np.sqrt(2 * 1.2 * 1.0) - 1.2 * 0.1)


def test_people_beside_the_path_or_behind_do_not_brake():
    for person in ([1.0, 0.8], [-0.7, 0.0]):
        assert safe_command(1.0, 0.2, people_B=[person], returns_B=[person],
                            footprint_radius_m=FOOT, params=P) == (1.0, 0.2, 0)


def test_giving_way_backs_off_when_the_rear_is_free_and_stands_when_not():
    v, omega, rule = safe_command(0.0, 0.3, people_B=[[0.45, 0.0]], returns_B=[[0.45, 0.0]],
                                  footprint_radius_m=FOOT, params=P)
    assert rule == 2 and v == pytest.approx(-min(P.max_reverse_mps, 1.5 * 0.15))
    assert omega == 0.3
    wall_behind = [[0.45, 0.0], [-0.6, 0.05]]
    v, omega, rule = safe_command(0.5, 0.3, people_B=[[0.45, 0.0]], returns_B=wall_behind,
                                  footprint_radius_m=FOOT, params=P)
    assert (v, omega, rule) == (0.0, 0.0, 1)


def test_disabled_passes_through():
    assert safe_command(2.0, 1.0, people_B=[[0.3, 0.0]], returns_B=[[0.3, 0.0]],
                        footprint_radius_m=FOOT, params=SafetyParams(enabled=False)) == \
        (2.0, 1.0, 0)
