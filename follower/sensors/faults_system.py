"""The sensor-fault LeafSystems around :mod:`follower.sensors.faults` (one per sensor).

The station puts each between a sensor and its exported port, and only when the scene sets
that sensor's faults. Each output is computed when it is evaluated, from the input and the
context's time alone (no state), so every reader at one time sees the same faulty reading.
"""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from follower.sensors.faults import (
    black_frame,
    faulty_scan,
    faulty_wheel_angles,
    frame_lost,
    scan_index,
)


class CameraFrameFaults(LeafSystem):
    """Camera blackouts and dropped frames: a lost frame is all black.

    .. pydrake_system::

        name: CameraFrameFaults
        input_ports:
        - color_image
        output_ports:
        - color_image

    Ports:

    * ``color_image`` (input): ``ImageRgba8U`` (the camera's, or the noise's).
    * ``color_image`` (output): the input, or for a frame taken in a blackout window or
      dropped (:func:`~follower.sensors.faults.frame_lost`) a black opaque frame of the same
      size, in which case the input is not evaluated (no render). Direct feedthrough.

    Args:
        width_px, height_px: the image size.
        blackouts_s: ``[[t0, t1], ...]`` windows without images [s].
        drop_probability: each frame is lost with this probability.
        seed: the run's seed.
    """

    def __init__(self, *, width_px: int, height_px: int, blackouts_s, drop_probability: float,
                 seed: int):
        super().__init__()
        self._windows = [(float(t0), float(t1)) for t0, t1 in blackouts_s]
        self._drop, self._seed = float(drop_probability), int(seed)
        self._black = black_frame(height_px, width_px)
        model = AbstractValue.Make(ImageRgba8U(width_px, height_px))
        self._input = self.DeclareAbstractInputPort("color_image", model)
        self.DeclareAbstractOutputPort(
            "color_image", lambda: AbstractValue.Make(ImageRgba8U(width_px, height_px)),
            self._calc)

    def _calc(self, context, output) -> None:
        out = output.get_mutable_value()
        if frame_lost(self._seed, context.get_time(), self._windows, self._drop):
            out.mutable_data[:] = self._black
        else:
            out.mutable_data[:] = self._input.Eval(context).data


class LidarFaults(LeafSystem):
    """Lidar beam dropouts and extra range noise.

    .. pydrake_system::

        name: LidarFaults
        input_ports:
        - scan
        output_ports:
        - scan

    Ports: ``scan`` in and out, ``num_beams`` ranges [m]; the output is
    :func:`~follower.sensors.faults.faulty_scan` of the scan the lidar holds at the context's
    time (:func:`~follower.sensors.faults.scan_index`). Direct feedthrough.

    Args:
        num_beams, max_range_m, rate_hz: the lidar's.
        dropout_probability, extra_sigma_m: the faults.
        seed: the run's seed.
    """

    def __init__(self, *, num_beams: int, max_range_m: float, rate_hz: float,
                 dropout_probability: float, extra_sigma_m: float, seed: int):
        super().__init__()
        self._max_range, self._rate = float(max_range_m), float(rate_hz)
        self._dropout, self._sigma = float(dropout_probability), float(extra_sigma_m)
        self._seed = int(seed)
        self._input = self.DeclareVectorInputPort("scan", int(num_beams))
        self.DeclareVectorOutputPort("scan", BasicVector(int(num_beams)), self._calc)

    def _calc(self, context, output) -> None:
        index = scan_index(context.get_time(), self._rate)
        output.SetFromVector(faulty_scan(
            self._input.Eval(context), self._max_range, self._seed, index,
            dropout_probability=self._dropout, extra_sigma_m=self._sigma))


class EncoderFaults(LeafSystem):
    """Wheel-encoder noise and wheel slip on the readings.

    .. pydrake_system::

        name: EncoderFaults
        input_ports:
        - wheel_angles
        output_ports:
        - wheel_angles

    Ports: ``wheel_angles`` in and out, ``[left_rad, right_rad]``; the output is
    :func:`~follower.sensors.faults.faulty_wheel_angles` at the context's time. Direct
    feedthrough.

    Args:
        noise_rad: noise per reading (1 sigma) [rad].
        slip_fraction: the wheels read this fraction long.
        seed: the run's seed.
    """

    def __init__(self, *, noise_rad: float, slip_fraction: float, seed: int):
        super().__init__()
        self._noise, self._slip, self._seed = float(noise_rad), float(slip_fraction), int(seed)
        self._input = self.DeclareVectorInputPort("wheel_angles", 2)
        self.DeclareVectorOutputPort("wheel_angles", BasicVector(2), self._calc)

    def _calc(self, context, output) -> None:
        output.SetFromVector(faulty_wheel_angles(
            np.asarray(self._input.Eval(context)), self._seed, context.get_time(),
            noise_rad=self._noise, slip_fraction=self._slip))
