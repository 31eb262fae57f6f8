"""Sensor faults (follower.sensors.faults and its systems): seeded, at their rates, exact."""

import math

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.sensors import ImageRgba8U

from follower.sensors.faults import (
    black_frame,
    faulty_scan,
    faulty_wheel_angles,
    frame_lost,
    in_blackout,
    scan_index,
)
from follower.sensors.faults_system import CameraFrameFaults, EncoderFaults, LidarFaults


def test_blackout_windows_are_half_open():
    windows = [[1.0, 3.0], [10.0, 10.5]]
    assert [in_blackout(t, windows) for t in (0.99, 1.0, 2.99, 3.0, 10.2, 10.5)] == [
        False, True, True, False, True, False]
    assert all(frame_lost(0, t, windows, 0.0) for t in np.arange(1.0, 3.0, 0.1))


def test_frame_drops_are_seeded_and_at_their_rate():
    times = np.round(np.arange(0.0, 400.0, 0.1), 6)  # 4000 frames at 10 Hz
    lost = np.array([frame_lost(3, t, [], 0.2) for t in times])
    again = np.array([frame_lost(3, t, [], 0.2) for t in times])
    other = np.array([frame_lost(4, t, [], 0.2) for t in times])
    np.testing.assert_array_equal(lost, again)
    assert not np.array_equal(lost, other)
    # Binomial(4000, 0.2): sd 25 frames; 4 sd either way.
    assert abs(lost.sum() - 800) < 100
    # Drops are independent of each other: a lost frame does not make the next one likelier.
    after_lost = lost[1:][lost[:-1]].mean()
    assert abs(after_lost - 0.2) < 0.05
    assert not any(frame_lost(3, t, [], 0.0) for t in times[:100])
    assert all(frame_lost(3, t, [], 1.0) for t in times[:100])


def test_a_black_frame_is_black_and_opaque():
    frame = black_frame(4, 6)
    assert frame.shape == (4, 6, 4) and frame.dtype == np.uint8
    assert not frame[..., :3].any() and np.all(frame[..., 3] == 255)


def test_scan_index_is_the_scan_every_reader_sees():
    rate = 10.0
    # At k / rate the readers still see scan k - 1 (the update comes after them); just
    # after it, scan k.
    assert [scan_index(t, rate) for t in (0.0, 0.05, 0.1, 0.10001, 0.3, 0.30000000000000004,
                                           0.32, 1.0)] == [0, 0, 0, 1, 2, 2, 3, 9]


def test_beam_dropout_rate_and_what_a_dropped_beam_reads():
    ranges = np.full(360, 4.0)
    ranges[:30] = 10.0  # no return already
    out = np.array([faulty_scan(ranges, 10.0, 7, k, dropout_probability=0.3)
                    for k in range(200)])
    dropped = out[:, 30:] == 10.0
    assert set(np.unique(out)) == {4.0, 10.0}  # a dropped beam reads max range, others intact
    # Binomial(66000, 0.3): sd 118 beams.
    assert abs(dropped.sum() - 0.3 * dropped.size) < 600
    np.testing.assert_array_equal(out[5], faulty_scan(ranges, 10.0, 7, 5,
                                                      dropout_probability=0.3))
    assert not np.array_equal(out[5], out[6])
    np.testing.assert_array_equal(faulty_scan(ranges, 10.0, 7, 5), ranges)


def test_extra_lidar_noise_on_returns_only_with_its_sigma():
    ranges = np.full(2000, 5.0)
    ranges[:500] = 10.0
    out = faulty_scan(ranges, 10.0, 1, 3, extra_sigma_m=0.05)
    np.testing.assert_array_equal(out[:500], 10.0)
    np.testing.assert_allclose(np.std(out[500:] - 5.0), 0.05, rtol=0.1)
    assert abs(np.mean(out[500:] - 5.0)) < 0.01
    clipped = faulty_scan(np.full(100, 9.99), 10.0, 1, 3, extra_sigma_m=0.5)
    assert clipped.max() <= 10.0 and clipped.min() >= 0.0


def test_dropout_and_noise_draw_from_their_own_streams():
    ranges = np.full(360, 5.0)
    noisy = faulty_scan(ranges, 10.0, 2, 4, extra_sigma_m=0.02)
    both = faulty_scan(ranges, 10.0, 2, 4, dropout_probability=0.3, extra_sigma_m=0.02)
    kept = both < 10.0
    np.testing.assert_array_equal(both[kept], noisy[kept])  # noise unchanged by the dropout
    dropped_only = faulty_scan(ranges, 10.0, 2, 4, dropout_probability=0.3)
    np.testing.assert_array_equal(dropped_only == 10.0, ~kept)


def test_encoder_slip_scales_and_noise_is_per_reading():
    q = np.array([3.0, -1.5])
    np.testing.assert_allclose(faulty_wheel_angles(q, 0, 1.0, slip_fraction=0.05),
                               [3.15, -1.575], rtol=0, atol=1e-15)
    readings = np.array([faulty_wheel_angles(q, 0, t, noise_rad=0.01)
                         for t in np.arange(0, 50, 0.01)])
    np.testing.assert_allclose(readings.std(axis=0), [0.01, 0.01], rtol=0.05)
    np.testing.assert_allclose(readings.mean(axis=0), q, atol=0.001)
    np.testing.assert_array_equal(faulty_wheel_angles(q, 0, 1.23, noise_rad=0.01),
                                  faulty_wheel_angles(q, 0, 1.23, noise_rad=0.01))
    np.testing.assert_array_equal(faulty_wheel_angles(q, 0, 1.0), q)


def _image(width=8, height=6, value=200):
    image = ImageRgba8U(width, height)
    image.mutable_data[:] = value
    return image


def test_camera_frame_faults_system_passes_or_blacks_out():
    dut = CameraFrameFaults(width_px=8, height_px=6, blackouts_s=[[1.0, 2.0]],
                            drop_probability=0.0, seed=0)
    context = dut.CreateDefaultContext()
    dut.GetInputPort("color_image").FixValue(context, AbstractValue.Make(_image()))
    context.SetTime(0.5)
    np.testing.assert_array_equal(dut.GetOutputPort("color_image").Eval(context).data, 200)
    context.SetTime(1.5)
    out = dut.GetOutputPort("color_image").Eval(context).data
    np.testing.assert_array_equal(out, black_frame(6, 8))


def test_a_lost_frame_does_not_render():
    """During a blackout the camera's port is not evaluated (no render cost)."""
    dut = CameraFrameFaults(width_px=8, height_px=6, blackouts_s=[[0.0, 5.0]],
                            drop_probability=0.0, seed=0)
    context = dut.CreateDefaultContext()  # input left unconnected: evaluating it would throw
    out = dut.GetOutputPort("color_image").Eval(context).data
    np.testing.assert_array_equal(out, black_frame(6, 8))
    context.SetTime(5.0)
    with pytest.raises(RuntimeError):
        dut.GetOutputPort("color_image").Eval(context)


def test_lidar_and_encoder_fault_systems_match_the_pure_maths():
    lidar = LidarFaults(num_beams=36, max_range_m=10.0, rate_hz=10.0, dropout_probability=0.3,
                        extra_sigma_m=0.01, seed=5)
    context = lidar.CreateDefaultContext()
    ranges = np.linspace(1.0, 9.0, 36)
    lidar.GetInputPort("scan").FixValue(context, ranges)
    context.SetTime(0.42)
    np.testing.assert_array_equal(
        lidar.GetOutputPort("scan").Eval(context),
        faulty_scan(ranges, 10.0, 5, 4, dropout_probability=0.3, extra_sigma_m=0.01))
    encoders = EncoderFaults(noise_rad=0.002, slip_fraction=-0.1, seed=5)
    context = encoders.CreateDefaultContext()
    encoders.GetInputPort("wheel_angles").FixValue(context, [1.0, 2.0])
    context.SetTime(0.37)
    np.testing.assert_array_equal(
        encoders.GetOutputPort("wheel_angles").Eval(context),
        faulty_wheel_angles([1.0, 2.0], 5, 0.37, noise_rad=0.002, slip_fraction=-0.1))
    assert not math.isclose(encoders.GetOutputPort("wheel_angles").Eval(context)[0], 0.9)
