"""VFH+ on a faulty lidar (issue 9): with 30 % of the beams dropped, no blocked sector is
ever chosen, blocked as the remaining beams see it."""

import math

import numpy as np

from follower.planning.vfh import (
    VfhParams,
    binary_histogram,
    certainty_grid,
    exclude_target,
    primary_histogram,
    scan_to_points,
    vfh_step,
)
from follower.sensors.faults import faulty_scan
from follower.sensors.lidar import LidarParams, Primitive, RayCaster, beam_angles, cast_scan

LIDAR = LidarParams(range_noise_std_m=0.0)
ANGLES = beam_angles(LIDAR)
PARAMS = VfhParams()


def pose(x, y, z=0.5, yaw=0.0):
    X = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    X[:2, :2] = [[c, -s], [s, c]]
    X[:3, 3] = (x, y, z)
    return X


def nearest_sectors(direction_rad: float) -> set[int]:
    n = PARAMS.num_sectors
    s = np.mod(direction_rad / PARAMS.sector_rad, n)
    if abs(s - round(s)) < 1e-9:
        return {round(s) % n}
    return {int(np.floor(s)) % n, int(np.ceil(s)) % n}


def test_never_chooses_a_sector_the_remaining_beams_block():
    rng = np.random.default_rng(909)
    kinds = [("cylinder", (0.2, 2.0)), ("box", (0.8, 0.5, 1.0)), ("sphere", (0.4,))]
    checked = blocked_in_full_scan = dropped_total = 0
    previous_binary, previous_direction = None, None
    for k in range(150):
        prims, poses = [], []
        for _ in range(int(rng.integers(3, 14))):
            kind, dims = kinds[int(rng.integers(len(kinds)))]
            xy = rng.uniform(-3.5, 3.5, 2)
            if np.hypot(*xy) > 0.9:
                prims.append(Primitive(kind, dims))
                poses.append(pose(*xy, yaw=rng.uniform(-np.pi, np.pi)))
        if not prims:
            continue
        ranges, _ = cast_scan(RayCaster(prims), pose(0, 0, 0.3), np.stack(poses), LIDAR)
        faulty = faulty_scan(ranges, LIDAR.max_range_m, 9, k, dropout_probability=0.3)
        dropped_total += int(np.sum((faulty == LIDAR.max_range_m) & (ranges < LIDAR.max_range_m)))
        points = scan_to_points(faulty, ANGLES, LIDAR.max_range_m)
        target = rng.uniform(-3.0, 3.0, 2)
        res = vfh_step(points, target, PARAMS, previous_binary, previous_direction)
        # Blocked as the remaining beams see it, recomputed here from their returns.
        kept, _ = exclude_target(points, target, PARAMS.target_exclusion_radius_m)
        seen = binary_histogram(primary_histogram(certainty_grid(kept, PARAMS), PARAMS),
                                previous_binary, PARAMS.tau_low, PARAMS.tau_high)
        np.testing.assert_array_equal(seen, res.binary_histogram)
        previous_binary, previous_direction = res.binary_histogram, res.direction_rad
        if res.blocked:
            assert res.speed_factor == 0.0 and np.all(seen == 1)
            continue
        for sector in nearest_sectors(res.direction_rad):
            assert seen[sector] == 0
        full_points = scan_to_points(ranges, ANGLES, LIDAR.max_range_m)
        full_kept, _ = exclude_target(full_points, target, PARAMS.target_exclusion_radius_m)
        full = binary_histogram(primary_histogram(certainty_grid(full_kept, PARAMS), PARAMS),
                                None, PARAMS.tau_low, PARAMS.tau_high)
        blocked_in_full_scan += any(full[s] for s in nearest_sectors(res.direction_rad))
        checked += 1
    assert checked > 100
    assert dropped_total > 1000  # the faults did drop returns
    # What the dropped beams hide: a choice blocked by the whole scan stays rare.
    assert blocked_in_full_scan <= 0.1 * checked, (blocked_in_full_scan, checked)
