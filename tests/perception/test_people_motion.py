"""People motion (pure): snapshots, velocities against an earlier scan, the port layout; and
the PeopleMotion system on a tiny Drake context."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from follower.perception import people_motion as pm
from follower.perception.lidar_people import CANDIDATE_FIELDS, MAX_CANDIDATES, pack_rows
from follower.perception.people_motion_system import PeopleMotion
from follower.sensors.lidar import LidarParams


def test_velocities_pair_each_with_the_nearest_earlier_one():
    now = [[1.0, 0.0], [3.0, 2.12], [8.0, 8.0]]
    earlier = [[0.9, 0.0], [3.0, 2.0]]
    v = pm.velocities(now, earlier, 0.2)
    np.testing.assert_allclose(v[:2], [[0.5, 0.0], [0.0, 0.6]])
    assert np.all(np.isnan(v[2]))  # nobody within 2.5 m/s * 0.2 s: unknown
    assert np.all(np.isnan(pm.velocities(now, np.zeros((0, 2)), 0.2)))


def test_two_walkers_who_cross_in_the_window_are_each_paired_with_themselves():
    # Crowd variant 15: dan walks up B's y at 1.3 m/s, erin down it at 1.0 m/s, 0.3 m apart
    # across; over 0.45 s they pass each other. Each one's nearest earlier candidate is
    # the other one: nearest-neighbour pairing gave erin dan's way at ~2 m/s.
    dt = 0.45
    v_dan, v_erin = np.array([0.0, 1.3]), np.array([0.0, -1.0])
    then = np.array([[0.0, -0.3, *v_dan], [0.3, 0.25, *v_erin]])
    now = then[:, :2] + then[:, 2:] * dt
    gaps = np.linalg.norm(now[:, None] - then[None, :, :2], axis=2)
    assert np.all(np.argmin(gaps, axis=1) == [1, 0])  # the nearest is the other one
    np.testing.assert_allclose(pm.velocities(now, then, dt), [v_dan, v_erin], atol=1e-12)
    # Without their velocities the pairing is the nearest one, one to one.
    v = pm.velocities(now, then[:, :2], dt)
    np.testing.assert_allclose(v, (now - then[[1, 0], :2]) / dt)


def test_pairs_are_one_to_one_nearest_first():
    then = np.array([[1.0, 0.0]])
    now = np.array([[1.3, 0.0], [1.1, 0.0]])  # a body seen as two candidates
    v = pm.velocities(now, then, 0.5)
    np.testing.assert_allclose(v[1], [0.2, 0.0])
    assert np.all(np.isnan(v[0]))  # the earlier one is taken: unknown


def test_someone_far_off_their_predicted_walk_is_not_paired():
    dt = 0.4
    then = np.array([[0.0, 0.0, 1.0, 0.0]])  # walking along x at 1 m/s
    gate = pm.deviation_gate_m(dt)
    assert gate == pytest.approx(pm.PAIRING_SLACK_M + 0.5 * pm.MAX_PERSON_ACCEL_MPS2 * dt**2)
    inside = np.array([[0.4, gate - 0.01]])
    outside = np.array([[0.4, gate + 0.01]])  # within 2.5 m/s of where they were
    assert np.linalg.norm(outside) < pm.MAX_PERSON_SPEED_MPS * dt
    np.testing.assert_allclose(pm.velocities(inside, then, dt), inside / dt)
    assert np.all(np.isnan(pm.velocities(outside, then, dt)))
    # Of unknown velocity, only the speed limit gates.
    np.testing.assert_allclose(pm.velocities(outside, then[:, :2], dt), outside / dt)


def test_a_rolled_snapshot_keeps_each_candidates_velocity():
    snaps = pm.empty_snapshots()
    walker = lambda t: np.array([[1.0 + 0.8 * t, 2.0], [5.0, 5.0]])  # noqa: E731
    for k in range(7):  # scans every 0.1 s, window 0.3 s: rolls at 0, 0.3, 0.6
        snaps = pm.roll(snaps, 0.1 * k, walker(0.1 * k), 0.3)
    older, newer = (pm.snapshot_rows(one) for one in snaps.reshape(-1, pm.SNAPSHOT_SIZE)[:2])
    np.testing.assert_allclose(newer, np.c_[walker(0.6), [[0.8, 0.0], [0.0, 0.0]]],
                               atol=1e-9)
    np.testing.assert_allclose(older[:, 2:], [[0.8, 0.0], [0.0, 0.0]], atol=1e-9)
    # The first snapshot had nothing before it: unknown.
    first = pm.roll(pm.empty_snapshots(), 0.0, walker(0.0), 0.3).reshape(pm.SNAPSHOTS, -1)[1]
    assert np.all(np.isnan(pm.snapshot_rows(first)[:, 2:]))


def test_snapshots_roll_once_a_window_and_motion_uses_the_older():
    snaps = pm.empty_snapshots()
    walker = lambda t: np.array([[1.0 + 0.8 * t, 2.0], [5.0, 5.0]])  # noqa: E731
    for k in range(12):  # scans every 0.1 s, window 0.3 s
        t = 0.1 * k
        if k >= 4:
            m = pm.motion(snaps, t, walker(t), 0.3)
            np.testing.assert_allclose(m[:, :2], walker(t))
            np.testing.assert_allclose(m[:, 2:], [[0.8, 0.0], [0.0, 0.0]], atol=1e-9)
        snaps = pm.roll(snaps, t, walker(t), 0.3)
    pair = snaps.reshape(pm.SNAPSHOTS, pm.SNAPSHOT_SIZE)
    assert pair[1, 0] - pair[0, 0] == pytest.approx(0.3)
    # Before any snapshot is old enough: unknown.
    assert np.all(np.isnan(pm.motion(pm.empty_snapshots(), 0.0, walker(0.0), 0.3)[:, 2:]))


def test_pack_unpack_round_trip_and_limits():
    rows = np.arange(8.0).reshape(2, 4)
    np.testing.assert_array_equal(pm.unpack(pm.pack(rows)), rows)
    many = np.ones((MAX_CANDIDATES + 3, 4))
    assert len(pm.unpack(pm.pack(many))) == MAX_CANDIDATES
    assert pm.unpack(np.full(pm.PEOPLE_MOTION_SIZE, np.nan)).shape == (0, 4)
    assert len(pm.snapshot_points(pm.snapshot(0.0, [[1.0, np.nan], [2.0, 3.0]]))) == 1


def people_B(*points):
    """The detector's port vector of people 0.4 m wide at these surface points in B."""
    return pack_rows([[x, y, 0.4] for x, y in points], CANDIDATE_FIELDS)


def test_the_system_places_candidates_in_w_and_measures_them_over_the_ground():
    # The robot drives at 0.5 m/s along W's y (heading 90 deg); a person walks along W's x at
    # 1.0 m/s and a pillar stands. In B both move; over the ground only the person does.
    lidar = LidarParams(num_beams=36, rate_hz=10.0)
    # The points given are the bodies' surface points, moving rigidly with them.
    dut = PeopleMotion(lidar, window_s=0.3, offset_s=0.02, point="surface")
    context = dut.CreateDefaultContext()
    simulator = Simulator(dut, context)
    h = math.pi / 2
    rotation = np.array([[np.cos(h), -np.sin(h)], [np.sin(h), np.cos(h)]])
    for k in range(8):
        t = 0.1 * k
        robot = np.array([0.0, 0.5 * t])
        person_W, pillar_W = np.array([1.0 * t, 3.0]), np.array([-1.0, 2.0])
        dut.GetInputPort("people").FixValue(context, people_B((person_W - robot) @ rotation,
                                                              (pillar_W - robot) @ rotation))
        dut.GetInputPort("pose_estimate").FixValue(context, [*robot, h])
        dut.GetInputPort("scan_time").FixValue(context, [t])
        simulator.AdvanceTo(t + 0.02 + 1e-6)
    m = pm.unpack(dut.GetOutputPort("people_motion").Eval(context))
    np.testing.assert_allclose(m[:, :2], [person_W, pillar_W], atol=1e-9)
    np.testing.assert_allclose(m[:, 2:], [[1.0, 0.0], [0.0, 0.0]], atol=1e-6)


def test_between_scans_the_candidates_stay_where_the_scan_saw_them():
    """The ``people`` input holds the last scan's candidates in B as the robot stood then;
    the robot drives on at 1.5 m/s. Placed with the pose of the moment they would move with
    the robot (0.15 m and 0.5 m/s of bogus velocity 0.1 s on); placed with the scan's pose
    they stand still, as they do."""
    lidar = LidarParams(num_beams=36, rate_hz=10.0)
    dut = PeopleMotion(lidar, window_s=0.3, offset_s=0.01, point="surface")
    context = dut.CreateDefaultContext()
    simulator = Simulator(dut, context)
    pillar_W = np.array([3.0, 1.0])
    for k in range(6):
        t_scan = 0.1 * k
        robot = np.array([1.5 * t_scan, 0.0])
        dut.GetInputPort("people").FixValue(context, people_B(pillar_W - robot))
        dut.GetInputPort("scan_time").FixValue(context, [t_scan])
        # The roll at t_scan + 0.01 latches the pose then; step 10 is the next scan's own
        # time, before the lidar's update: the input is still this scan, and so is its stamp.
        for step in range(1, 11):
            t = t_scan + 0.01 * step
            dut.GetInputPort("pose_estimate").FixValue(context, [1.5 * t, 0.0, 0.0])
            simulator.AdvanceTo(t + 1e-6 if step < 10 else round(t, 9))
            m = pm.unpack(dut.GetOutputPort("people_motion").Eval(context))
            np.testing.assert_allclose(m[0, :2], pillar_W + [0.015, 0.0], atol=1e-9)
            if k >= 3:
                np.testing.assert_allclose(m[0, 2:], [0.0, 0.0], atol=1e-9)


def test_carried_takes_the_velocity_of_the_pair_in_the_scan_before():
    last = np.array([[1.0, 0.0, 1.0, 0.0],        # walking along x
                     [3.0, 3.0, np.nan, np.nan]])  # unknown
    now = np.array([[1.1, 0.01], [3.0, 3.02], [6.0, 0.0]])
    v = pm.carried(now, last, 0.1)
    np.testing.assert_allclose(v[0], [1.0, 0.0])
    assert np.all(np.isnan(v[1:]))  # its pair's velocity is unknown; nobody near


def hidden_walker_velocities(carry: bool) -> list[float]:
    """A walker at 1.2 m/s along x, hidden (behind someone else) in the scan at 0.3 s, the
    one the snapshots roll to then; scans every 0.1 s, a window of 0.3 s (rolls at 0, 0.3,
    0.6, ...). The x-velocity given out at each scan from 0.4 s on, after its roll."""
    snaps, out = pm.empty_snapshots(), []
    for k in range(13):
        t = 0.1 * k
        seen = np.array([[1.0 + 1.2 * t, 2.0]]) if k != 3 else np.zeros((0, 2))
        snaps = pm.roll(snaps, t, seen, 0.3, carry)
        if k >= 4:
            out.append(float(pm.motion(snaps, t, seen, 0.3, carry)[0, 2]))
    return out


def test_a_walker_seen_again_keeps_its_velocity_with_carry():
    without, carried = hidden_walker_velocities(False), hidden_walker_velocities(True)
    # At 0.4-0.5 s the older snapshot (0 s) has the walker; from the roll at 0.6 s to the
    # one at 0.9 s the older one is the scan it was hidden in: unknown, ...
    np.testing.assert_allclose(without[:2], 1.2)
    assert np.all(np.isnan(without[2:5]))
    np.testing.assert_allclose(without[5:], 1.2)
    # ... and with carry it keeps the velocity it had in the scan before.
    np.testing.assert_allclose(carried, 1.2)


def test_nearest_pairing_is_the_old_rule():
    """"nearest" (sessions 5-11): the nearest earlier one, even if another candidate has it
    too, and crossing walkers swap."""
    dt = 0.45
    then = np.array([[0.0, -0.3, 0.0, 1.3], [0.3, 0.25, 0.0, -1.0]])
    now = then[:, :2] + then[:, 2:] * dt
    v = pm.velocities(now, then, dt, pairing="nearest")
    np.testing.assert_allclose(v, (now - then[[1, 0], :2]) / dt)
    one = np.array([[1.0, 0.0]])
    v = pm.velocities([[1.3, 0.0], [1.1, 0.0]], one, 0.5, pairing="nearest")
    np.testing.assert_allclose(v, [[0.6, 0.0], [0.2, 0.0]])
    with pytest.raises(ValueError, match="pairing"):
        pm.pairs(now, then, dt, pairing="hungarian")
    with pytest.raises(ValueError, match="pairing"):
        PeopleMotion(LidarParams(num_beams=36, rate_hz=10.0), pairing="hungarian")


def test_the_pairing_parameter_is_checked():
    from follower.perception.lidar_people import LidarPeopleParams

    LidarPeopleParams(motion_pairing="nearest").validate()
    with pytest.raises(ValueError, match="motion_pairing"):
        LidarPeopleParams(motion_pairing="hungarian").validate()


def pillar_ranges(angles, centre_B, radius_m: float, max_range_m: float) -> np.ndarray:
    """Closed-form ranges from B's origin to a circle (a pillar) at ``centre_B``."""
    u = np.c_[np.cos(angles), np.sin(angles)]
    along = u @ centre_B
    disc = radius_m**2 - (centre_B @ centre_B - along**2)
    r = along - np.sqrt(np.maximum(disc, 0.0))
    return np.where((disc >= 0.0) & (r > 0.0), r, max_range_m)


def pillar_speeds(point: str) -> list[float]:
    """A pillar of 0.25 m radius stands 0.8 m right of the lidar's path; the robot drives
    past it at 1.1 m/s. The pillar's speed over the ground given out after each scan while
    it is within 1.5 m, measured on its candidate's ``point``."""
    from follower.perception.lidar_people import LidarPeopleParams, detect_people, pack
    from follower.sensors.lidar import beam_angles

    lidar = LidarParams(num_beams=360, rate_hz=10.0, max_range_m=10.0)
    angles = beam_angles(lidar)
    dut = PeopleMotion(lidar, window_s=0.3, offset_s=0.02, carry=True, point=point)
    context = dut.CreateDefaultContext()
    simulator = Simulator(dut, context)
    pillar_W, speeds = np.array([2.0, -0.8]), []
    for k in range(36):
        t = 0.1 * k
        robot = np.array([1.1 * t, 0.0])
        ranges = pillar_ranges(angles, pillar_W - robot, 0.25, lidar.max_range_m)
        found = detect_people(ranges, angles, lidar.max_range_m, LidarPeopleParams())
        assert len(found) == 1
        dut.GetInputPort("people").FixValue(context, pack(found))
        dut.GetInputPort("pose_estimate").FixValue(context, [*robot, 0.0])
        dut.GetInputPort("scan_time").FixValue(context, [t])
        simulator.AdvanceTo(t + 0.02 + 1e-6)
        m = pm.unpack(dut.GetOutputPort("people_motion").Eval(context))
        # The output places it at its surface point, whichever point is measured on.
        np.testing.assert_allclose(m[0, :2], robot + found[0].surface_xy_m, atol=1e-9)
        if np.hypot(*(pillar_W - robot)) < 1.5 and np.isfinite(m[0, 2]):
            speeds.append(float(np.hypot(*m[0, 2:])))
    assert len(speeds) >= 15
    return speeds


def test_a_pillar_the_robot_drives_past_stands_still_on_its_centre():
    """Its surface point (the return nearest the sensor) slides round it at ``R v / D``,
    0.25 * 1.1 / 0.8 = 0.34 m/s abeam: above the safety layer's walking speed (0.3), as park
    variant 4's pillar read. Its centre, half the candidate's width further along the
    beam, stands still but for the middle beam and the chord stepping a beam at a time
    (1 deg: 0.01 m at 0.6 m, over a 0.3 s window)."""
    surface, centre = pillar_speeds("surface"), pillar_speeds("centre")
    assert 0.3 < max(surface) < 0.4
    assert max(centre) < 0.1 and np.median(centre) < 0.06
    with pytest.raises(ValueError, match="point"):
        PeopleMotion(LidarParams(num_beams=36, rate_hz=10.0), point="middle")


def test_centres_are_half_the_width_further_along_the_beam():
    from follower.perception.lidar_people import LidarPeopleParams, centres_B

    c = centres_B([[1.0, 1.0], [0.2, -2.0]], [0.4, 0.3], sensor_xy_m=(0.2, 0.4))
    np.testing.assert_allclose(c, [[1.0 + 0.2 * 0.8, 1.0 + 0.2 * 0.6], [0.2, -2.15]])
    LidarPeopleParams(motion_point="centre").validate()
    with pytest.raises(ValueError, match="motion_point"):
        LidarPeopleParams(motion_point="middle").validate()
