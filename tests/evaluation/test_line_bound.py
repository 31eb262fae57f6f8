"""The hindsight bound of a follower on her line: limits kept, never worse than a feasible
motion, infeasible when no motion on the line keeps them."""

import math

import numpy as np
import pytest

from follower.evaluation.line_bound import MARKER_STANDOFF_M, LineBoundParams, line_bound
from follower.scene import load_scene_text
from follower.world.walk_path import path_knots, position_at

FOOT = 0.31


def scene(target_path: str, passers: str = "", duration_s: float = 8.0):
    return load_scene_text(f"""
name: bound
duration_s: {duration_s}
robot: {{start_xy_m: [0.0, 0.0]}}
target:
  name: alice
  path: {target_path}
  marker:
    marker: {{aruco_dictionary: DICT_4X4_50, aruco_id: 0, size_m: 0.10}}
passers_by: [{passers}]
""")


# Her marker exactly 1 m ahead of the robot's start: her centre 1 m + radius + standoff.
START_X = 1.0 + 0.2 + MARKER_STANDOFF_M
WALKING = f"{{waypoints_m: [[{START_X}, 0.0], [10.0, 0.0]], speed_mps: 1.0, start_time_s: 1.0}}"
# Ben crosses her line at x = 4.2 at 5.2 s, right where a robot 1 m behind her marker is
# then: it must hang back 0.76 m short of his path (0.45 m + the footprint).
BEN = "{name: ben, path: {waypoints_m: [[4.2, -4.0], [4.2, 4.0]], speed_mps: 1.3, " \
      "start_time_s: 2.12}}"


def test_a_target_standing_at_the_reference_costs_nothing():
    standing = f"{{waypoints_m: [[{START_X}, 0.0], [3.0, 0.0]], start_time_s: 100.0}}"
    bound = line_bound(scene(standing), FOOT)
    assert bound.rmse_m == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(bound.distance_m, 1.0, atol=1e-9)
    np.testing.assert_allclose(bound.v_mps, 0.0, atol=1e-9)


def test_behind_a_steady_walker_the_robot_ends_at_the_reference():
    bound = line_bound(scene(WALKING), FOOT)
    late = bound.t_s > 5.0
    np.testing.assert_allclose(bound.distance_m[late], 1.0, atol=0.02)
    np.testing.assert_allclose(bound.v_mps[late], 1.0, atol=0.051)
    # Starting from rest behind a walker who sets off at 1 m/s costs a little.
    assert 0.0 < bound.rmse_m < 0.1


def test_the_optimal_motion_keeps_every_limit_and_its_cost_is_its_rmse():
    s = scene(WALKING, BEN)
    params = LineBoundParams()
    bound = line_bound(s, FOOT, params)
    assert math.isfinite(bound.rmse_m)
    assert bound.rmse_m == pytest.approx(
        math.sqrt(np.mean((bound.distance_m - 1.0) ** 2)), rel=1e-9)
    accel = np.diff(bound.v_mps) / params.dt_s
    assert np.all(np.abs(accel) <= params.max_accel_mps2 + 1e-6)
    assert np.all(bound.v_mps <= params.max_speed_mps + 1e-9)
    assert np.all(bound.v_mps >= -params.max_reverse_mps - 1e-9)
    assert np.all(bound.distance_m >= params.min_target_distance_m)
    t, q = path_knots(s.passers_by[0].path)
    ben = position_at(t, q, bound.t_s)[:2].T
    gaps = np.hypot(*(bound.xy_m - ben).T) - FOOT
    assert np.all(gaps >= params.clearance_m)
    # Ben makes it give way: it is well behind her while he crosses.
    assert bound.distance_m.max() > 1.2


def test_the_bound_is_no_worse_than_a_feasible_motion():
    """Standing at the start until ben has crossed, then nothing better known: the bound
    is at most the cost of standing still all the time, which keeps every limit here."""
    s = scene(WALKING, BEN, duration_s=6.0)
    bound = line_bound(s, FOOT)
    t, q = path_knots(s.target.path)
    her = position_at(t, q, bound.t_s)[:2].T
    ben = position_at(*path_knots(s.passers_by[0].path), bound.t_s)[:2].T
    assert np.all(np.hypot(*ben.T) - FOOT >= 0.45)  # standing is feasible
    standing = np.hypot(*her.T) - 0.2 - MARKER_STANDOFF_M
    assert bound.rmse_m <= math.sqrt(np.mean((standing - 1.0) ** 2))


def test_more_margin_never_lowers_the_bound():
    s = scene(WALKING, BEN)
    low = line_bound(s, FOOT, LineBoundParams(clearance_m=0.45)).rmse_m
    high = line_bound(s, FOOT, LineBoundParams(clearance_m=0.65)).rmse_m
    assert high > low


def test_someone_walking_at_the_robot_along_her_line_makes_it_infeasible():
    """A walker coming down her line at 1.3 m/s catches a robot that backs off at 0.4 m/s:
    no motion on the line keeps clear of him."""
    head_on = "{name: dan, path: {waypoints_m: [[6.0, 0.0], [-10.0, 0.0]], speed_mps: 1.3}}"
    bound = line_bound(scene(WALKING, head_on), FOOT)
    assert bound.rmse_m == math.inf


def test_a_scene_without_a_walking_target_is_refused():
    s = scene(WALKING)
    s.target = None
    with pytest.raises(ValueError, match="no walking target"):
        line_bound(s, FOOT)


def test_accelerations_off_the_speed_grid_are_refused():
    with pytest.raises(ValueError, match="accel_steps"):
        line_bound(scene(WALKING), FOOT, LineBoundParams(accel_steps=6))
    with pytest.raises(ValueError, match="accel_steps"):
        line_bound(scene(WALKING), FOOT, LineBoundParams(max_accel_mps2=1.4))


def test_with_her_hardest_stop_the_robot_can_always_stop_short_of_her():
    s = scene(WALKING, BEN)
    free = line_bound(s, FOOT, LineBoundParams(target_stop_decel_mps2=0.0))
    params = LineBoundParams(target_stop_decel_mps2=3.0)
    safe = line_bound(s, FOOT, params)
    assert safe.rmse_m >= free.rmse_m
    her = position_at(*path_knots(s.target.path), safe.t_s)[:2].T
    her_speed = np.r_[0.0, np.hypot(*np.diff(her, axis=0).T) / params.dt_s]
    stopping = np.maximum(safe.v_mps, 0.0) ** 2 / (2.0 * params.max_accel_mps2)
    room = safe.distance_m - params.min_target_distance_m + her_speed**2 / 6.0
    assert np.all(stopping <= room + 1e-9)
    # Without the limit, the fastest catch-up after ben breaks it somewhere.
    free_stopping = np.maximum(free.v_mps, 0.0) ** 2 / (2.0 * params.max_accel_mps2)
    assert np.any(free_stopping > free.distance_m - params.min_target_distance_m
                  + her_speed**2 / 6.0 + 1e-9)


@pytest.mark.parametrize("reaction_s", [0.0, 0.24])
def test_seeing_her_stop_late_keeps_the_robot_back_by_the_closed_form(reaction_s):
    # Behind a steady 1 m/s walker the robot must be able to stop 0.85 m short of her
    # should she stop at 3 m/s^2 now, seeing it reaction_s late and braking at 1.5 m/s^2:
    # d - 0.85 + 1 / 6 >= reaction_s + 1 / 3, so it keeps 1.0167 m + reaction_s behind.
    params = LineBoundParams(target_stop_decel_mps2=3.0, target_reaction_s=reaction_s)
    bound = line_bound(scene(WALKING, duration_s=12.0), FOOT, params)
    late = (bound.t_s > 4.0) & (bound.t_s < 9.0)  # caught up, before she stops at x = 10
    steady = 0.85 - 1.0 / 6.0 + 1.0 / 3.0 + reaction_s
    np.testing.assert_allclose(bound.distance_m[late], steady, atol=0.02)
    assert np.all(bound.distance_m[late] >= steady - 0.005)
