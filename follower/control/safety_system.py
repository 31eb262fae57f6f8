"""``SafetyLayer``: the LeafSystem around :mod:`follower.control.safety`."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from follower.control.safety import SafetyParams, safe_command
from follower.conventions import SCALAR_SIZE, VELOCITY_COMMAND_SIZE
from follower.perception.lidar_people import PEOPLE_SIZE, scan_points_B, unpack
from follower.sensors.lidar import LidarParams, beam_angles


class SafetyLayer(LeafSystem):
    """Caps the follow law's command so the robot never drives into a person on the lidar.

    .. pydrake_system::

        name: SafetyLayer
        input_ports:
        - velocity_command
        - people
        - scan
        output_ports:
        - velocity_command
        - safety_action

    Ports:

    * ``velocity_command`` (input): ``[v_mps, omega_radps]`` from the follow law.
    * ``people``: the lidar's person candidates in B (``[count, x_m, y_m, width_m, ...]``).
    * ``scan``: the lidar's ranges [m] (for the rear check before backing off).
    * ``velocity_command`` (output): ``[v_mps, omega_radps]`` after
      :func:`~follower.control.safety.safe_command` (direct feedthrough).
    * ``safety_action``: ``[rule]``, 0 none, 1 braking cap, 2 giving way.

    Args:
        params: :class:`~follower.control.safety.SafetyParams`.
        lidar: the lidar's parameters; mount_xy_yaw: its mount in B [m, m, rad].
        footprint_radius_m: the robot's footprint radius (from its model) [m].
    """

    def __init__(self, params: SafetyParams, lidar: LidarParams, mount_xy_yaw,
                 footprint_radius_m: float):
        super().__init__()
        params.validate()
        self._params, self._lidar = params, lidar
        self._angles = beam_angles(lidar)
        self._mount = tuple(float(v) for v in mount_xy_yaw)
        self._footprint = float(footprint_radius_m)
        self._velocity_command_input = self.DeclareVectorInputPort(
            "velocity_command", BasicVector(VELOCITY_COMMAND_SIZE))
        self._people_input = self.DeclareVectorInputPort("people", BasicVector(PEOPLE_SIZE))
        self._scan_input = self.DeclareVectorInputPort("scan", lidar.num_beams)
        self._velocity_command_output = self.DeclareVectorOutputPort(
            "velocity_command", BasicVector(VELOCITY_COMMAND_SIZE),
            lambda context, out: out.SetFromVector(self._apply(context)[:2]))
        self._safety_action_output = self.DeclareVectorOutputPort(
            "safety_action", BasicVector(SCALAR_SIZE),
            lambda context, out: out.SetFromVector(self._apply(context)[2:]))

    def _apply(self, context) -> np.ndarray:
        v, omega = self._velocity_command_input.Eval(context)
        points, hit = scan_points_B(self._scan_input.Eval(context), self._angles,
                                    self._lidar.max_range_m, self._mount)
        v, omega, rule = safe_command(
            float(v), float(omega), people_B=unpack(self._people_input.Eval(context))[:, :2],
            returns_B=points[hit], footprint_radius_m=self._footprint, params=self._params)
        return np.array([v, omega, float(rule)])
