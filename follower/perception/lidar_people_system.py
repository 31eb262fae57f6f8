"""``LidarPeopleDetector``: the LeafSystem around :mod:`follower.perception.lidar_people`."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from follower.perception.lidar_people import (
    PEOPLE_SIZE,
    LidarPeopleParams,
    detect_people,
    pack,
)
from follower.sensors.lidar import LidarParams, beam_angles


class LidarPeopleDetector(LeafSystem):
    """Person candidates in the lidar's scan, in the robot frame B.

    .. pydrake_system::

        name: LidarPeopleDetector
        input_ports:
        - scan
        output_ports:
        - people

    Ports:

    * ``scan`` (input): ranges [m], one per beam of ``lidar`` (a ``Lidar2d``'s ``scan``).
    * ``people`` (output): ``[count, x_0_m, y_0_m, width_0_m, ...]``, the candidates' surface
      points in B and widths, nearest first, zero-padded
      (:data:`~follower.perception.lidar_people.PEOPLE_SIZE`). Computed from the scan when
      evaluated (direct feedthrough; the lidar's output is its state, so there is no loop)
      and cached until the scan changes.

    Args:
        params: :class:`~follower.perception.lidar_people.LidarPeopleParams`.
        lidar: the lidar's parameters (beams, field of view, range).
        mount_xy_yaw: the lidar mount in B: x [m], y [m], yaw [rad].
    """

    def __init__(self, params: LidarPeopleParams, lidar: LidarParams, mount_xy_yaw):
        super().__init__()
        params.validate()
        self._params, self._lidar = params, lidar
        self._angles = beam_angles(lidar)
        self._mount = tuple(float(v) for v in mount_xy_yaw)
        self._scan_input = self.DeclareVectorInputPort("scan", lidar.num_beams)
        # A function of the scan alone: cached until the scan changes (10 Hz), not
        # recomputed at every plant step the drive reads the safety layer.
        self._people_output = self.DeclareVectorOutputPort(
            "people", BasicVector(PEOPLE_SIZE), self._calc,
            prerequisites_of_calc={self._scan_input.ticket()})

    def detect(self, ranges) -> np.ndarray:
        """The ``people`` vector of one scan."""
        return pack(detect_people(ranges, self._angles, self._lidar.max_range_m, self._params,
                                  self._mount, full_circle=self._lidar.fov_deg >= 360.0))

    def _calc(self, context, output: BasicVector) -> None:
        output.SetFromVector(self.detect(self._scan_input.Eval(context)))
