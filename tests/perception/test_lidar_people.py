"""The lidar person detector on scans with a known answer (analytic ray casts)."""

import numpy as np
import pytest

from follower.perception.lidar_people import (
    MAX_CANDIDATES,
    PEOPLE_SIZE,
    LidarPeopleParams,
    PersonCandidate,
    detect_people,
    pack,
    unpack,
)

N_BEAMS = 360
ANGLES = np.arange(N_BEAMS) * 2 * np.pi / N_BEAMS
MAX_RANGE = 10.0
PARAMS = LidarPeopleParams()


def cast(circles=(), boxes=(), noise_m=0.0, seed=0):
    """Ranges of a 360-beam scan from the origin: circles (x, y, r), axis-aligned boxes
    (x_min, y_min, x_max, y_max)."""
    d = np.c_[np.cos(ANGLES), np.sin(ANGLES)]
    r = np.full(N_BEAMS, MAX_RANGE)
    for cx, cy, radius in circles:
        c = np.array([cx, cy])
        b = d @ c
        disc = b**2 - (c @ c - radius**2)
        t = b - np.sqrt(np.maximum(disc, 0.0))
        r = np.where((disc > 0) & (t > 0), np.minimum(r, t), r)
    for x0, y0, x1, y1 in boxes:
        with np.errstate(divide="ignore", invalid="ignore"):
            tx = np.sort(np.c_[(x0 - 0) / d[:, 0], (x1 - 0) / d[:, 0]], axis=1)
            ty = np.sort(np.c_[(y0 - 0) / d[:, 1], (y1 - 0) / d[:, 1]], axis=1)
        near, far = np.maximum(tx[:, 0], ty[:, 0]), np.minimum(tx[:, 1], ty[:, 1])
        r = np.where((near <= far) & (near > 0), np.minimum(r, near), r)
    if noise_m:
        hit = r < MAX_RANGE
        r[hit] += np.random.default_rng(seed).normal(0, noise_m, hit.sum())
    return r


def people(ranges, params=PARAMS):
    return detect_people(ranges, ANGLES, MAX_RANGE, params)


def test_one_person_is_one_candidate_at_its_back():
    (c,) = people(cast([(2.0, 0.5, 0.2)], noise_m=0.01))
    centre = np.array([2.0, 0.5])
    ray = centre / np.linalg.norm(centre)
    np.testing.assert_allclose(c.surface_xy_m, centre - 0.2 * ray, atol=0.03)
    np.testing.assert_allclose(c.centre_xy_m, centre, atol=0.1)
    assert 0.25 < c.width_m < 0.4


def test_two_people_06_m_apart_are_two_candidates():
    found = people(cast([(2.5, 0.3, 0.2), (2.5, -0.3, 0.2)], noise_m=0.01))
    assert len(found) == 2
    ys = sorted(c.surface_xy_m[1] for c in found)
    np.testing.assert_allclose(ys, [-0.3, 0.3], atol=0.06)


def test_a_person_beside_a_pillar_wider_than_a_body():
    # A 0.8 m pillar (too wide) 0.3 m from the person: only the person is a candidate.
    (c,) = people(cast([(3.0, 0.0, 0.2), (3.2, 0.9, 0.4)], noise_m=0.01))
    np.testing.assert_allclose(c.surface_xy_m, [2.8, 0.0], atol=0.03)


def test_a_person_6_m_away_with_three_returns():
    ranges = cast([(6.0, 0.0, 0.2)])
    assert np.sum(ranges < MAX_RANGE) == 3  # 1 degree a beam: 10.5 cm apart at 6 m
    (c,) = people(ranges)
    assert c.points == 3
    np.testing.assert_allclose(c.surface_xy_m, [5.8, 0.0], atol=0.02)
    assert people(ranges, LidarPeopleParams(min_points=4)) == []


def test_walls_poles_and_hollows_are_not_people():
    wall = cast(boxes=[(3.0, -2.0, 3.1, 2.0)])
    pole = cast([(2.0, 0.0, 0.03)])
    # The inside of a hollow 0.5 m across (a niche, the inside of a bin), concave towards
    # the sensor: the far side of a circle seen through its open front.
    d = np.c_[np.cos(ANGLES), np.sin(ANGLES)]
    c = np.array([2.0, 0.0])
    b = d @ c
    disc = b**2 - (c @ c - 0.25**2)
    hollow = np.where((disc > 0) & (b > 0), b + np.sqrt(np.maximum(disc, 0.0)), MAX_RANGE)
    assert np.sum(hollow < MAX_RANGE) >= 5
    assert people(wall) == [] and people(pole) == [] and people(hollow) == []
    # The same circle from outside (convex) is a candidate.
    assert len(people(cast([(2.0, 0.0, 0.25)]))) == 1


def test_a_cluster_across_the_beam_wrap_is_one_person():
    # Straight behind the robot: beams 179-181 deg; and straight ahead: beams 359 and 0.
    for centre in ((-2.0, 0.0), (2.0, 0.0)):
        (c,) = people(cast([(*centre, 0.2)]))
        np.testing.assert_allclose(c.surface_xy_m[0], np.sign(centre[0]) * 1.8, atol=0.01)


def test_candidates_are_nearest_first_and_pack_round_trips():
    found = people(cast([(4.0, 1.0, 0.2), (2.0, -1.0, 0.2), (3.0, 2.5, 0.2)]))
    distances = [np.hypot(*c.surface_xy_m) for c in found]
    assert distances == sorted(distances) and len(found) == 3
    vector = pack(found)
    assert vector.shape == (PEOPLE_SIZE,)
    back = unpack(vector)
    np.testing.assert_allclose(back[:, :2], [c.surface_xy_m for c in found])
    many = [PersonCandidate(surface_xy_m=(k, 0.0), centre_xy_m=(k, 0.0), width_m=0.3,
                            points=5) for k in range(MAX_CANDIDATES + 4)]
    assert len(unpack(pack(many))) == MAX_CANDIDATES
    assert len(unpack(np.full(PEOPLE_SIZE, np.nan))) == 0


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="min_width_m must be < max_width_m"):
        LidarPeopleParams(min_width_m=0.7).validate()
    with pytest.raises(ValueError, match="min_points"):
        LidarPeopleParams(min_points=0).validate()


def test_the_system_detects_once_per_scan_not_once_per_evaluation():
    from follower.perception.lidar_people_system import LidarPeopleDetector
    from follower.sensors.lidar import LidarParams

    lidar = LidarParams(num_beams=N_BEAMS, max_range_m=MAX_RANGE)
    dut = LidarPeopleDetector(PARAMS, lidar, (0.0, 0.0, 0.0))
    context = dut.CreateDefaultContext()
    calls = []
    detect = dut.detect
    dut.detect = lambda ranges: calls.append(1) or detect(ranges)
    scan = cast(circles=[(2.0, 0.5, 0.2)])
    dut.GetInputPort("scan").FixValue(context, scan)
    first = dut.GetOutputPort("people").Eval(context).copy()
    np.testing.assert_allclose(first, pack(people(scan)), atol=1e-12)
    for t in (0.01, 0.02, 0.03):  # plant steps between scans: the cached value
        context.SetTime(t)
        np.testing.assert_array_equal(dut.GetOutputPort("people").Eval(context), first)
    assert len(calls) == 1
    dut.GetInputPort("scan").FixValue(context, cast(circles=[(3.0, -0.5, 0.2)]))
    assert not np.array_equal(dut.GetOutputPort("people").Eval(context), first)
    assert len(calls) == 2
