"""``PeopleMotion``: the LeafSystem around :mod:`follower.perception.people_motion`."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from follower.conventions import POSE_SIZE, rotation_2d
from follower.perception import people_motion
from follower.perception.lidar_people import PEOPLE_SIZE, unpack
from follower.sensors.lidar import LidarParams


class PeopleMotion(LeafSystem):
    """The lidar's person candidates in W, with their velocities over the ground.

    .. pydrake_system::

        name: PeopleMotion
        input_ports:
        - people
        - pose_estimate
        output_ports:
        - people_motion

    Ports:

    * ``people``: the detector's candidates in B (``[count, x_m, y_m, width_m, ...]``).
    * ``pose_estimate``: ``[x_m, y_m, heading_rad]`` of B in W (odometry).
    * ``people_motion``: ``[count, x_m, y_m, vx_mps, vy_mps, ...]`` in W, the candidates in
      the order of ``people`` (:mod:`follower.perception.people_motion`; NaN velocity:
      unknown). Direct feedthrough from ``people`` and ``pose_estimate``.

    State: the two snapshots of :mod:`follower.perception.people_motion`, rolled once a scan
    (``offset_s`` after it) and stamped with the scan's time (the lidar scans at multiples
    of its period).

    Args:
        lidar: the lidar's parameters (its rate).
        window_s: the snapshots' spacing [s].
        offset_s: when, after each scan, the snapshots roll [s].
    """

    def __init__(self, lidar: LidarParams, window_s: float = 0.3, offset_s: float = 0.0):
        super().__init__()
        if not (np.isfinite(window_s) and window_s > 0.0):
            raise ValueError(f"PeopleMotion: window_s must be > 0, got {window_s}")
        self._period = 1.0 / lidar.rate_hz
        self._window = float(window_s)
        self._people_input = self.DeclareVectorInputPort("people", BasicVector(PEOPLE_SIZE))
        self._pose_estimate_input = self.DeclareVectorInputPort("pose_estimate",
                                                                BasicVector(POSE_SIZE))
        self._snapshots_index = self.DeclareDiscreteState(people_motion.empty_snapshots())
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=self._period, offset_sec=offset_s,
                                                update=self._update)
        self._people_motion_output = self.DeclareVectorOutputPort(
            "people_motion", BasicVector(people_motion.PEOPLE_MOTION_SIZE), self._calc)

    def _scan_time(self, t: float) -> float:
        return float(np.floor(t / self._period + 1e-9) * self._period)

    def _people_W(self, context) -> np.ndarray:
        people_B = unpack(self._people_input.Eval(context))[:, :2]
        pose = np.asarray(self._pose_estimate_input.Eval(context), dtype=float)
        if not np.all(np.isfinite(pose)):
            return np.full_like(people_B, np.nan)
        return pose[:2] + people_B @ rotation_2d(float(pose[2])).T

    def _update(self, context, discrete_state):
        snapshots = context.get_discrete_state(self._snapshots_index).value()
        discrete_state.get_mutable_vector(self._snapshots_index).SetFromVector(
            people_motion.roll(snapshots, self._scan_time(context.get_time()),
                               self._people_W(context), self._window))

    def _calc(self, context, output: BasicVector) -> None:
        snapshots = context.get_discrete_state(self._snapshots_index).value()
        output.SetFromVector(people_motion.pack(people_motion.motion(
            snapshots, self._scan_time(context.get_time()), self._people_W(context),
            self._window)))
