"""Sensor faults (``faults:`` of a scene, :class:`~follower.scene_spec.FaultsSpec`): pure maths.

Every draw comes from ``numpy.random.default_rng([seed, stream, key])``: the scene's seed, a
stream per fault (so setting one fault never changes another's draws) and a key naming the
reading (a frame's time in microseconds, a scan's index, a wheel reading's time in
microseconds). The same seed gives the same faults, whatever else the run does.

* **Camera**: during a blackout window ``[t0, t1)`` and for each independently dropped frame
  (probability ``frame_drop_probability``), the camera delivers no image. What a driver
  hands on then differs (a timeout, a zero-filled buffer, the last frame again); here the
  detector gets an **all-black frame** (RGB 0, alpha 255), which is what a covered lens or a
  zero-filled buffer looks like and which no detector finds a marker in, so the tracker
  coasts on its prediction, exactly as with a frame in which the marker is hidden. Never the
  previous frame: a stale frame detected again with a new time stamp would tell the tracker
  the target stands still.
* **Lidar**: each beam of scan ``k`` reads "no return" (``max_range_m``) with probability
  ``lidar_beam_dropout_probability``; every return gets extra ``N(0, sigma^2)`` range noise,
  clipped to ``[0, max_range_m]`` like the lidar's own. Scan ``k`` is the one taken at
  ``k / rate_hz`` (:func:`scan_index`).
* **Wheel encoders**: each reading is ``(1 + wheel_slip_fraction) q + n`` per wheel, with
  ``n ~ N(0, encoder_noise_rad^2)`` drawn for that reading (noise does not accumulate in the
  reading; the odometry integrates it). A slipping wheel turns more than the ground it covers,
  so the odometry reads every wheel's travel ``f`` too long: after a straight drive of length
  ``L`` its position is ``(1 + f) L`` along the path, an error of ``|f| L``.
"""

import math

import numpy as np

CAMERA_STREAM = 1
LIDAR_DROPOUT_STREAM = 2
LIDAR_NOISE_STREAM = 3
ENCODER_STREAM = 4


def time_key(time_s: float) -> int:
    """The key of a reading taken at ``time_s``: its time in whole microseconds."""
    return int(round(time_s * 1e6))


def fault_rng(seed: int, stream: int, key: int) -> np.random.Generator:
    """The generator of one reading of one fault."""
    return np.random.default_rng([int(seed), int(stream), max(int(key), 0)])


def in_blackout(time_s: float, windows) -> bool:
    """True if ``time_s`` lies in one of the ``[t0, t1)`` windows [s]."""
    return any(t0 <= time_s < t1 for t0, t1 in windows)


def frame_lost(seed: int, time_s: float, windows, drop_probability: float) -> bool:
    """True if the frame taken at ``time_s`` never arrives (a blackout or a drop)."""
    if in_blackout(time_s, windows):
        return True
    if drop_probability <= 0.0:
        return False
    return bool(fault_rng(seed, CAMERA_STREAM, time_key(time_s)).random() < drop_probability)


def black_frame(height_px: int, width_px: int) -> np.ndarray:
    """The (H, W, 4) RGBA frame a lost frame is replaced by: black, opaque."""
    frame = np.zeros((height_px, width_px, 4), np.uint8)
    frame[..., 3] = 255
    return frame


def scan_index(time_s: float, rate_hz: float) -> int:
    """Index of the scan a lidar at ``rate_hz`` (scans at ``k / rate_hz``, the first at 0)
    holds at ``time_s``: at ``k / rate_hz`` itself every reader still sees scan ``k - 1``
    (Drake updates the state after the readers at that time), just after it scan ``k``."""
    return max(math.ceil(time_s * rate_hz - 1e-6) - 1, 0)


def faulty_scan(ranges, max_range_m: float, seed: int, index: int, *,
                dropout_probability: float = 0.0, extra_sigma_m: float = 0.0) -> np.ndarray:
    """Scan ``index`` with its dropped beams (``max_range_m``) and extra noise on returns."""
    out = np.array(ranges, dtype=float, copy=True)
    returns = out < max_range_m
    if extra_sigma_m > 0.0:
        noise = fault_rng(seed, LIDAR_NOISE_STREAM, index).normal(0.0, extra_sigma_m, out.shape)
        out[returns] = np.clip(out[returns] + noise[returns], 0.0, max_range_m)
    if dropout_probability > 0.0:
        dropped = fault_rng(seed, LIDAR_DROPOUT_STREAM, index).random(out.shape)
        out[dropped < dropout_probability] = max_range_m
    return out


def faulty_wheel_angles(angles, seed: int, time_s: float, *, noise_rad: float = 0.0,
                        slip_fraction: float = 0.0) -> np.ndarray:
    """The encoders' reading at ``time_s`` of the true wheel ``angles`` [rad]."""
    out = (1.0 + slip_fraction) * np.asarray(angles, dtype=float)
    if noise_rad > 0.0:
        out = out + fault_rng(seed, ENCODER_STREAM, time_key(time_s)).normal(
            0.0, noise_rad, out.shape)
    return out
