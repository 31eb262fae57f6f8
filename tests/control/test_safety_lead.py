"""Rule 3 with the robot held behind the person it follows (``yield_lead_m``): the sampled
motion model against closed forms, and the case that asked for it (held-out crowd variant
92: fay overtaken while the robot catches up)."""

import dataclasses
import math

import numpy as np
import pytest

from follower.control.safety import SafetyParams, safe_command, yield_clear
from follower.control.safety_geometry import (
    closest_approach,
    closest_approach_held,
    shortfall_s,
)

FOOT = 0.31


@pytest.mark.parametrize("person, velocity, speed, current", [
    ((1.3, 1.3), (0.0, -1.2), 0.9, None),
    ((2.0, -0.8), (-0.3, 0.9), 1.4, 0.6),
    ((-1.0, 0.5), (1.5, -0.4), 0.5, 1.2),
])
def test_a_lead_far_ahead_holds_nothing_back(person, velocity, speed, current):
    free = closest_approach(person, velocity, speed, 1.5, from_speed_mps=current,
                            decel_mps2=1.2)
    held = closest_approach_held(person, velocity, speed, 1.5, (100.0, 0.0),
                                 from_speed_mps=current, decel_mps2=1.2, step_s=0.001)
    assert held[0] == pytest.approx(free[0], abs=2e-3)
    assert math.copysign(1.0, held[1]) == math.copysign(1.0, free[1])


def test_the_held_robot_stops_where_the_lead_holds_it():
    # Someone standing 5 m ahead, 0.5 m to the side; the robot at 2 m/s would end 1 m short
    # of them after 2 s, held 1 m ahead behind a lead walking at 0.5 m/s it ends at 2 m.
    person, still = (5.0, 0.5), (0.0, 0.0)
    free = closest_approach(person, still, 2.0, 2.0)
    held = closest_approach_held(person, still, 2.0, 2.0, (1.0, 0.5))
    assert free[0] == pytest.approx(math.hypot(1.0, 0.5))
    assert held[0] == pytest.approx(math.hypot(3.0, 0.5))
    assert held[1] == pytest.approx(3.0)


def test_a_lead_nearer_than_the_hold_keeps_the_robot_where_it_is_and_never_backs_it():
    # Held 0.4 m behind where the lead must get to first (room -0.4 m, lead at 0.8 m/s):
    # standing for 0.5 s, then walking on at 0.8 m/s; someone standing 1 m behind is never
    # nearer than 1 m.
    behind = closest_approach_held((-1.0, 0.0), (0.0, 0.0), 1.5, 2.0, (-0.4, 0.8))
    assert behind[0] == pytest.approx(1.0)
    ahead = closest_approach_held((3.0, 0.0), (0.0, 0.0), 1.5, 2.0, (-0.4, 0.8))
    assert ahead[0] == pytest.approx(3.0 - 0.8 * 1.5, abs=1e-9)


def test_the_shortfall_of_a_held_robot_is_the_sampled_gap_inside_the_clearance():
    # A person standing 2 m ahead: unheld at 1 m/s the robot is inside 0.6 m from 1.4 s,
    # held 1.5 m short of them (room 0.5 m, a standing lead) it never is.
    assert shortfall_s((2.0, 0.0), (0.0, 0.0), 1.0, 2.0, 0.6) > 0.0
    assert shortfall_s((2.0, 0.0), (0.0, 0.0), 1.0, 2.0, 0.6, lead=(0.5, 0.0)) == 0.0


# Held-out crowd variant 92 at 10.3 s (the run's recording, true poses in B): the robot at
# 0.61 m/s catching up on alice 2.52 m ahead (0.9 m/s), commanded 1.90 m/s; fay behind on
# its left (her surface point) walking diagonally across its way at 1.5 m/s. Held to the
# command it passed in front of her, the follow law then slowed it behind alice, and fay
# walked into its back (1.4 s of intrusion, 0.3 m from the footprint).
FAY = (0.0, 2.35)
FAY_VELOCITY = (1.24, -0.85)
ALICE = (2.515, 0.0)
ALICE_VELOCITY = (0.9, 0.0)
V92 = SafetyParams(yield_horizon_s=2.5)


def test_held_behind_alice_the_robot_lets_fay_pass_in_front():
    people, velocities = np.array([FAY, ALICE]), np.array([FAY_VELOCITY, ALICE_VELOCITY])
    free, clear = yield_clear(1.90, people, velocities, FOOT, V92, 0.61, lead=1)
    assert (free, clear) == (1.90, True)  # driving on at 1.9 m/s it is past her in time
    lead = dataclasses.replace(V92, yield_lead_m=1.0)
    held, clear = yield_clear(1.90, people, velocities, FOOT, lead, 0.61, lead=1)
    assert clear and held < 1.0
    # Held behind alice, that speed lets fay pass in front with the clearance to spare.
    gap, along = closest_approach_held(FAY, FAY_VELOCITY, held, 2.5, (ALICE[0] - 1.0, 0.9),
                                       from_speed_mps=0.61, decel_mps2=lead.brake_decel_mps2)
    assert gap >= FOOT + lead.yield_clearance_m and along > 0.0


def test_the_lead_itself_is_not_yielded_to_and_safe_command_picks_the_nearest_ahead():
    lead = dataclasses.replace(V92, yield_lead_m=1.0)
    # Alice 1.3 m ahead walking at 0.9 m/s, the command 1.2 m/s: unheld she is a walker
    # met within the horizon; held 1 m behind her she is not checked.
    people, velocities = np.array([[1.3, 0.0]]), np.array([[0.9, 0.0]])
    assert yield_clear(1.2, people, velocities, FOOT, V92, 1.0)[0] < 1.2
    assert yield_clear(1.2, people, velocities, FOOT, lead, 1.0, lead=0) == (1.2, True)
    # With fay on the left too, safe_command holds the robot behind alice (index 1), the
    # nearest in its corridor, not behind someone farther ahead.
    people = np.array([FAY, ALICE, (4.0, 0.1)])
    velocities = np.array([FAY_VELOCITY, ALICE_VELOCITY, (0.9, 0.0)])
    v, _, rule = safe_command(1.90, 0.0, people_B=people, returns_B=people,
                              footprint_radius_m=FOOT, params=lead, velocities_B=velocities,
                              current_speed_mps=0.61)
    expected = yield_clear(1.90, people, velocities, FOOT, lead, 0.61, lead=1)[0]
    assert rule == 3 and v == pytest.approx(expected) and v < 1.0
