"""VFH+ maths (follower.planning.vfh) against closed forms, brute force and scenes."""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed

from follower.planning.vfh import (
    Valley,
    VfhParams,
    binary_histogram,
    candidate_costs,
    certainty_grid,
    circular_sector_distance,
    direct_way_is_free,
    exclude_target,
    find_valleys,
    primary_histogram,
    scan_to_points,
    valley_candidates,
    vfh_step,
)
from follower.sensors.lidar import LidarParams, Primitive, RayCaster, beam_angles, cast_scan


def thesis_vfh() -> VfhParams:
    """The thesis's 15 deg sectors (s_max 6) and its slowing in narrow valleys: the numbers
    below are worked out for them."""
    return VfhParams(sector_deg=15.0, s_max_sectors=6, min_speed_factor=0.3)


LIDAR = LidarParams(range_noise_std_m=0.0)
ANGLES = beam_angles(LIDAR)
PARAMS = thesis_vfh()


def pose(x, y, z=0.5, yaw=0.0):
    X = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    X[:2, :2] = [[c, -s], [s, c]]
    X[:3, 3] = (x, y, z)
    return X


def scene_points(primitives, poses):
    """Noise-free 360-beam scan from a lidar at the robot origin, 0.3 m up."""
    ranges, _ = cast_scan(RayCaster(primitives), pose(0, 0, 0.3), np.stack(poses), LIDAR)
    return scan_to_points(ranges, ANGLES, LIDAR.max_range_m)


def wall_with_gap(x, y_low, y_high):
    prims = [Primitive("box", (0.1, 6.0, 2.0)), Primitive("box", (0.1, 6.0, 2.0))]
    return scene_points(prims, [pose(x, y_low - 3.0), pose(x, y_high + 3.0)])


def sector_of(direction_rad, params=PARAMS):
    return np.mod(direction_rad / params.sector_rad, params.num_sectors)


def test_scan_to_points_drops_no_returns_and_applies_mount_pose():
    ranges = np.array([1.0, 10.0, 2.0, np.inf])
    angles = np.array([0.0, 0.5, np.pi / 2, 1.0])
    pts = scan_to_points(ranges, angles, 10.0, mount_xy_yaw=(0.15, 0.0, np.pi / 2))
    np.testing.assert_allclose(pts, [[0.15, 1.0], [-1.85, 0.0]], atol=1e-12)


def test_grid_indexing_and_window():
    p = VfhParams(map_radius_m=1.0, cell_size_m=0.5)
    pts = np.array([[0.5, 0.0], [0.52, 0.01], [0.0, -1.0], [0.9, 0.9], [0.49, 0.5]] * 1)
    grid = certainty_grid(pts, p)
    assert grid.shape == (5, 5)
    h = p.grid_half_cells
    assert grid[h + 1, h] == 2  # two returns in the cell at (0.5, 0)
    assert grid[h, h - 2] == 1  # (0, -1)
    assert grid[h + 2, h + 2] == 0  # (1, 1): outside the window disc
    assert grid[h + 1, h + 1] == 1  # (0.5, 0.5) at 0.707 m
    capped = certainty_grid(np.repeat(pts[:1], 10, axis=0), p)
    assert capped.max() == p.certainty_max


def naive_histogram(grid, p):
    """Cell by cell, sector by sector, straight from eqs. 4.1-4.5 (independent reference)."""
    h = p.grid_half_cells
    b = (p.magnitude_a - 1.0) / p.map_radius_m**2
    hist = np.zeros(p.num_sectors)
    for i in range(grid.shape[0]):
        for j in range(grid.shape[1]):
            c = grid[i, j]
            if c == 0:
                continue
            x, y = (i - h) * p.cell_size_m, (j - h) * p.cell_size_m
            d = math.hypot(x, y)
            beta = math.atan2(y, x)
            gamma = math.asin(min(1.0, (p.robot_radius_m + p.safety_distance_m) / d))
            m = c * c * (p.magnitude_a - b * d * d)
            for k in range(p.num_sectors):
                diff = abs(math.remainder(k * p.sector_rad - beta, 2 * math.pi))
                if diff <= gamma + 1e-9:  # ties (tangent exactly on a centre) count
                    hist[k] += m
    return hist


def test_primary_histogram_matches_naive_reference():
    rng = np.random.default_rng(11)
    for _ in range(5):
        pts = rng.uniform(-3.5, 3.5, size=(80, 2))
        pts = pts[np.hypot(pts[:, 0], pts[:, 1]) > 0.2]
        grid = certainty_grid(pts, PARAMS)
        np.testing.assert_allclose(primary_histogram(grid, PARAMS),
                                   naive_histogram(grid, PARAMS), rtol=1e-12)


def test_magnitude_constant_and_direction_sign():
    p = VfhParams(map_radius_m=2.0, cell_size_m=0.1, magnitude_a=5.0, safety_distance_m=0.0,
                  robot_radius_m=0.05)
    # One return on the window's edge, straight left: m = c^2 (a - b r_map^2) = 1 * 1.
    grid = certainty_grid(np.array([[0.0, 2.0]]), p)
    hist = primary_histogram(grid, p)
    left = round(90 / p.sector_deg)
    np.testing.assert_allclose(hist[left], 1.0)
    np.testing.assert_allclose(np.delete(hist, left), 0.0)
    # At 1 m ahead: m = a - b * 1 = 5 - 1 = 4 (b = 4 / 4).
    hist = primary_histogram(certainty_grid(np.array([[1.0, 0.0]]), p), p)
    np.testing.assert_allclose(hist[0], 4.0)


def test_enlargement_widens_with_proximity():
    p = PARAMS
    near = primary_histogram(certainty_grid(np.array([[0.6, 0.0]]), p), p) > 0
    far = primary_histogram(certainty_grid(np.array([[2.5, 0.0]]), p), p) > 0
    gamma_near = math.asin(0.4 / 0.6)
    assert near.sum() == 2 * math.floor(gamma_near / p.sector_rad) + 1
    assert far.sum() == 1


def test_hysteresis():
    prev = np.array([0, 1, 0, 1, 0, 1])
    h = np.array([5.0, 5.0, 50.0, 50.0, 100.0, 100.0])
    np.testing.assert_array_equal(binary_histogram(h, prev, 40.0, 80.0), [0, 0, 0, 1, 1, 1])
    np.testing.assert_array_equal(binary_histogram(h, None, 40.0, 80.0), [0, 0, 0, 0, 1, 1])


def test_find_valleys_wraps_around():
    b = np.array([0, 0, 1, 1, 0, 0, 0, 1, 0])
    valleys = find_valleys(b)
    assert [(v.right, v.width) for v in valleys] == [(4, 3), (8, 3)]
    assert find_valleys(np.zeros(6)) == [Valley(0, 6)]
    assert find_valleys(np.ones(6)) == []


def test_narrow_valley_one_candidate_wide_up_to_three():
    p = VfhParams(sector_deg=15.0, s_max_sectors=6)
    # Narrow (width 3 < 6): centre.
    c, owner = valley_candidates([Valley(2, 3)], target_sector=3.2, params=p)
    np.testing.assert_allclose(c, [3.0])
    # Narrow of even width: the centre falls between two sectors.
    c, _ = valley_candidates([Valley(22, 4)], target_sector=0.0, params=p)
    np.testing.assert_allclose(c, [23.5])
    # Wide (width 12, sectors 4..15): s_max/2 in from each edge of the free arc, plus k_t.
    c, owner = valley_candidates([Valley(4, 12)], target_sector=9.3, params=p)
    np.testing.assert_allclose(c, [4 - 0.5 + 3, 15 + 0.5 - 3, 9.3])
    np.testing.assert_array_equal(owner, [0, 0, 0])
    # Target outside [c_r, c_l]: two candidates.
    c, _ = valley_candidates([Valley(4, 12)], target_sector=20.0, params=p)
    np.testing.assert_allclose(c, [6.5, 12.5])
    # Exactly s_max wide: both edges give the centre, one candidate.
    c, _ = valley_candidates([Valley(4, 6)], target_sector=20.0, params=p)
    np.testing.assert_allclose(c, [6.5])
    # Wide valley across sector 0 (sectors 20..27 -> 20..3), target at 0 (= 24 unwrapped).
    c, _ = valley_candidates([Valley(20, 8)], target_sector=0.0, params=p)
    np.testing.assert_allclose(np.sort(c), np.sort(np.mod([22.5, 24.5, 24.0], 24)))


def test_cost_weights():
    n = PARAMS.num_sectors
    np.testing.assert_allclose(circular_sector_distance([1.0, 23.0, 12.0], 0.0, n),
                               [1.0, 1.0, 12.0])
    g = candidate_costs(np.array([2.0, 20.0]), target_sector=3.0, previous_sector=19.0,
                        params=PARAMS)
    np.testing.assert_allclose(g, [5 * 1 + 2 * 2 + 2 * 7, 5 * 7 + 2 * 4 + 2 * 1])
    with pytest.raises(ValueError, match="mu1"):
        VfhParams(mu1=4.0, mu2=2.0, mu3=2.0).validate()


def test_free_space_goes_straight_to_the_target():
    res = vfh_step(np.zeros((0, 2)), np.array([2.0, 0.0]), PARAMS)
    assert res.free_way and not res.blocked
    assert res.direction_rad == 0.0 and res.speed_factor == 1.0
    np.testing.assert_array_equal(res.binary_histogram, 0)
    res = vfh_step(np.zeros((0, 2)), np.array([1.0, 1.0]), PARAMS)
    np.testing.assert_allclose(res.direction_rad, math.pi / 4)


def test_picks_the_gap_in_a_wall_and_slows_down():
    pts = wall_with_gap(1.5, -0.1, 1.1)
    res = vfh_step(pts, np.array([4.0, 0.0]), PARAMS)
    assert not res.free_way  # the wall is on the straight line
    # Heading along the chosen direction crosses x = 1.5 inside the gap, with clearance.
    y_cross = 1.5 * math.tan(res.direction_rad)
    assert -0.1 + 0.3 <= y_cross <= 1.1 - 0.3
    valley = res.valleys[res.candidate_valleys[np.argmin(res.candidate_costs)]]
    assert valley.width < PARAMS.s_max_sectors
    np.testing.assert_allclose(res.speed_factor,
                               max(PARAMS.min_speed_factor, valley.width / PARAMS.s_max_sectors))
    assert res.speed_factor < 1.0


def test_target_exclusion_keeps_the_person_off_the_map():
    person = Primitive("capsule", (0.2, 1.4))
    target = np.array([1.2, 0.3])
    pts = scene_points([person], [pose(*target, z=0.9)])
    assert pts.shape[0] > 10
    excluded = vfh_step(pts, target, PARAMS)
    assert excluded.free_way and excluded.removed_points_B.shape[0] == pts.shape[0]
    np.testing.assert_allclose(excluded.direction_rad, math.atan2(0.3, 1.2))
    np.testing.assert_array_equal(excluded.binary_histogram, 0)
    # Without exclusion (radius 0), the same person blocks the way to itself.
    p0 = VfhParams(target_exclusion_radius_m=0.0)
    blocked = vfh_step(pts, target, p0)
    assert not blocked.free_way
    assert blocked.binary_histogram[round(sector_of(math.atan2(0.3, 1.2)))] == 1
    # Another person (a passer-by) next to the target stays an obstacle.
    kept, removed = exclude_target(np.array([[1.2, 0.3], [1.2, 1.3]]), target, 0.5)
    np.testing.assert_allclose(kept, [[1.2, 1.3]])


@pytest.mark.parametrize("behind_m", [0.05, 0.1, 0.2, 0.3])
def test_a_face_she_walks_into_still_blocks_the_way(behind_m):
    """She walks into a table's face (the park's people walk through furniture), her
    estimate ``behind_m`` beyond it. The exclusion must not clear a gap in the face the
    robot could drive into: at the default radius, the robot's own corridor
    (``r_rob + d_safety``) no longer fits between what is left, the way is blocked and the
    planner goes round the face's near end (y = -0.6 m). The old 0.5 m cleared a gap the
    way fitted through for all of these, and the robot drove at the park's table until it
    was 0.5 m from it (held-out variant 87), then swung 110 deg away from her."""
    ys = np.arange(-0.6, 1.2 + 1e-9, 0.02)
    face = np.stack([np.full_like(ys, 1.5), ys], axis=1)
    target = np.array([1.5 + behind_m, 0.0])
    params = VfhParams()
    assert params.target_exclusion_radius_m <= params.enlargement_radius_m
    res = vfh_step(face, target, params)
    assert not res.free_way
    assert 1.5 * math.tan(res.direction_rad) < -0.6 - params.robot_radius_m
    old = vfh_step(face, target, dataclasses.replace(params, target_exclusion_radius_m=0.5))
    assert old.free_way


@pytest.mark.parametrize("facing_deg", [0.0, 30.0, 60.0, -60.0])
def test_her_own_body_is_cleared_while_her_marker_can_be_seen(facing_deg):
    """Her body (the scenes' 0.2 m radius) seen from wherever her back-worn marker can be
    read (up to 60 deg off facing the robot): every return on it lies within the default
    radius of the marker, so she never blocks the way to herself."""
    radius, centre = 0.2, np.array([2.0, 0.0])
    phi = np.radians(facing_deg)
    # Her back (the marker) points at the robot turned by facing_deg.
    marker = centre + radius * np.array([-math.cos(phi), math.sin(phi)])
    angles = np.linspace(0.0, 2.0 * math.pi, 720, endpoint=False)
    ring = centre + radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    visible = ring[(ring - centre) @ (-centre / np.linalg.norm(centre)) > 0.0]
    res = vfh_step(visible, marker, VfhParams())
    assert res.removed_points_B.shape[0] == visible.shape[0] and res.free_way


def test_direct_way_corridor():
    target = np.array([3.0, 0.0])
    assert direct_way_is_free(np.array([[1.5, 0.41], [3.5, 0.0], [-0.5, 0.0]]), target, 0.4)
    assert not direct_way_is_free(np.array([[1.5, 0.39]]), target, 0.4)
    assert not direct_way_is_free(np.array([[3.2, 0.2]]), target, 0.4)  # near the end cap


def test_blocked_all_around_stops():
    ring = np.array([[0.7 * math.cos(a), 0.7 * math.sin(a)]
                     for a in np.linspace(0, 2 * np.pi, 72, endpoint=False)])
    res = vfh_step(ring, np.array([3.0, 0.0]), PARAMS, previous_direction_rad=0.2)
    assert res.blocked and res.speed_factor == 0.0 and res.direction_rad == 0.2
    np.testing.assert_array_equal(res.binary_histogram, 1)


def test_previous_choice_breaks_symmetric_ties():
    # Symmetric obstacle straight ahead, target straight behind it: left and right valleys
    # cost the same but for the previous choice.
    pts = scene_points([Primitive("cylinder", (0.3, 2.0))], [pose(1.2, 0.0)])
    target = np.array([3.5, 0.0])
    left = vfh_step(pts, target, PARAMS, previous_direction_rad=0.5)
    right = vfh_step(pts, target, PARAMS, previous_direction_rad=-0.5)
    assert left.direction_rad > 0.0 > right.direction_rad
    np.testing.assert_allclose(left.direction_rad, -right.direction_rad, atol=1e-12)


def test_never_chooses_a_blocked_sector_in_random_scenes():
    rng = np.random.default_rng(2024)
    kinds = [("cylinder", (0.2, 2.0)), ("box", (0.8, 0.5, 1.0)), ("capsule", (0.2, 1.2)),
             ("sphere", (0.4,))]
    checked = 0
    previous_binary, previous_direction = None, None
    for _ in range(150):
        count = int(rng.integers(3, 14))
        prims, poses = [], []
        for _ in range(count):
            kind, dims = kinds[int(rng.integers(len(kinds)))]
            xy = rng.uniform(-3.5, 3.5, 2)
            if np.hypot(*xy) < 0.9:
                continue
            prims.append(Primitive(kind, dims))
            poses.append(pose(*xy, z=0.5, yaw=rng.uniform(-np.pi, np.pi)))
        if not prims:
            continue
        pts = scene_points(prims, poses)
        target = rng.uniform(-3.0, 3.0, 2)
        res = vfh_step(pts, target, PARAMS, previous_binary, previous_direction)
        previous_binary, previous_direction = res.binary_histogram, res.direction_rad
        if res.blocked:
            assert res.speed_factor == 0.0
            assert np.all(res.binary_histogram == 1)
            continue
        s = sector_of(res.direction_rad)
        # The sector(s) nearest the chosen direction are free (both, for a half sector).
        nearest = {int(np.floor(s + 1e-9)) % 24, int(np.ceil(s - 1e-9)) % 24}
        if abs(s - round(s)) < 1e-9:
            nearest = {round(s) % 24}
        for k in nearest:
            assert res.binary_histogram[k] == 0
        # The chosen candidate is the cheapest one.
        assert res.chosen_sector == res.candidates[np.argmin(res.candidate_costs)]
        assert 0.0 < res.speed_factor <= 1.0
        checked += 1
    assert checked > 100


@pytest.mark.parametrize("field,value", [("sector_deg", 7.0), ("tau_high", 1.0),
                                         ("s_max_sectors", 0), ("cell_size_m", 5.0),
                                         ("map_radius_m", -1.0), ("magnitude_a", 0.5),
                                         ("certainty_max", 0), ("min_speed_factor", 1.5),
                                         ("safety_distance_m", -0.1)])
def test_bad_params_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        VfhParams(**{field: value}).validate()


def test_yaml_loading():
    p = yaml_load_typed(schema=VfhParams, data="sector_deg: 10.0\ntau_high: 90.0\n")
    assert p.num_sectors == 36 and p.tau_high == 90.0 and p.mu1 == 5.0


def test_slows_down_between_the_tree_and_a_passer_by():
    """Thesis §5: a narrow gap between the tree and a passer-by, the target beyond it."""
    tree, person = Primitive("cylinder", (0.2, 3.0)), Primitive("capsule", (0.2, 1.4))
    target = np.array([3.0, 0.0])
    pts = scene_points([tree, person, person],
                       [pose(1.5, 0.7), pose(1.5, -0.7, z=0.9), pose(*target, z=0.9)])
    res = vfh_step(pts, target, PARAMS)
    assert res.free_way  # 0.5 m from the line to each surface > r_rob + d_safety = 0.4
    assert res.binary_histogram[0] == 0
    valley = next(v for v in res.valleys if (0 - v.right) % 24 < v.width)
    assert valley.width < PARAMS.s_max_sectors
    np.testing.assert_allclose(res.speed_factor, max(PARAMS.min_speed_factor,
                                                     valley.width / PARAMS.s_max_sectors))
    # Move the passer-by away: the same target is reached at full speed.
    pts = scene_points([tree, person, person],
                       [pose(1.5, 2.5), pose(1.5, -2.5, z=0.9), pose(*target, z=0.9)])
    res = vfh_step(pts, target, PARAMS)
    assert res.free_way and res.speed_factor == 1.0 and res.direction_rad == 0.0


def test_obstacles_behind_the_target_do_not_slow_a_free_way():
    # A wall 0.8 m behind the target blocks the target's sector, not the way to it.
    target = np.array([1.0, 0.1])
    pts = scene_points([Primitive("box", (0.1, 6.0, 2.0)), Primitive("capsule", (0.2, 1.4))],
                       [pose(1.8, 0.0), pose(*target, z=0.9)])
    res = vfh_step(pts, target, PARAMS)
    assert res.free_way
    assert res.binary_histogram[0] == 1
    assert res.speed_factor == 1.0


def test_the_default_sectors_find_a_1_m_door_the_thesis_sectors_miss():
    # A wall 1.6 m ahead with a 1.0 m door whose centre is 0.2 m to the left (7 deg); the
    # robot (0.309 m footprint) wants to go through it to a target 2 m beyond. Enlarged by
    # 0.41 m, the door leaves a free arc of a few degrees only: 5 deg sectors hold it and
    # steer within half a sector of the door's centre; the thesis's 15 deg sectors show no
    # valley there at all and turn the robot away.
    ys = np.r_[np.arange(-3.0, -0.5, 0.02), np.arange(0.52, 3.0, 0.02)] + 0.2
    wall = np.c_[np.full_like(ys, 1.6), ys]
    target = np.array([3.6, 0.2])
    door_deg = math.degrees(math.atan2(0.2, 1.6))
    fine = vfh_step(wall, target, VfhParams(robot_radius_m=0.309))
    assert fine.speed_factor > 0 and abs(math.degrees(fine.direction_rad) - door_deg) <= 2.5
    coarse = vfh_step(wall, target, dataclasses.replace(thesis_vfh(), robot_radius_m=0.309))
    assert abs(math.degrees(coarse.direction_rad)) > 45.0
