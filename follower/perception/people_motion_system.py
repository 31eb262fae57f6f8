"""``PeopleMotion``: the LeafSystem around :mod:`follower.perception.people_motion`."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from follower.conventions import POSE_SIZE, rotation_2d
from follower.perception import people_motion
from follower.perception.lidar_people import (
    MOTION_POINTS,
    PEOPLE_SIZE,
    LidarPeopleParams,
    centres_B,
    unpack,
)
from follower.sensors.lidar import LidarParams


class PeopleMotion(LeafSystem):
    """The lidar's person candidates in W, with their velocities over the ground.

    .. pydrake_system::

        name: PeopleMotion
        input_ports:
        - people
        - scan_time
        - pose_estimate
        output_ports:
        - people_motion

    Ports:

    * ``people``: the detector's candidates in B (``[count, x_m, y_m, width_m, ...]``).
    * ``scan_time``: ``[t_s]``, when the scan they were found in was taken (the lidar's
      stamp, :class:`~follower.sensors.lidar_system.Lidar2d`): the snapshots and the
      velocities are timed by it. The clock would not do: at a scan's own time a reader
      evaluated before the lidar's update (the plant's step, through the safety layer) still
      gets the scan before, and timing that by the clock gave its velocities a window a
      period too long and placed it with the pose of the moment (crowd variant 33).
    * ``pose_estimate``: ``[x_m, y_m, heading_rad]`` of B in W (odometry).
    * ``people_motion``: ``[count, x_m, y_m, vx_mps, vy_mps, ...]`` in W, the candidates in
      the order of ``people`` (:mod:`follower.perception.people_motion`; NaN velocity:
      unknown). Direct feedthrough from ``people`` (and from ``pose_estimate`` until the
      first roll after a scan).

    State: the four snapshots of :mod:`follower.perception.people_motion`, rolled once a scan
    (``offset_s`` after it) and stamped with ``scan_time``; and the pose the scan was placed
    in W with, ``[scan_time_s, x_m, y_m, heading_rad]``, latched at the roll. Between scans
    the ``people`` input holds the last scan's candidates in B *as the robot stood then*:
    placing them with the pose of the moment would carry them along with the robot (1.5 m/s,
    0.1 s after the scan: 0.15 m, and 0.5 m/s of velocity over a 0.3 s window; crowd
    variant 33), so the output uses the latched pose.

    Args:
        lidar: the lidar's parameters (its rate).
        window_s: the snapshots' spacing [s].
        offset_s: when, after each scan, the snapshots roll [s] (less than a lidar period).
        carry: a candidate of unknown velocity keeps the one it had in the scan before, if
            it pairs with itself there (:func:`~follower.perception.people_motion.motion`).
        pairing: how candidates pair with an earlier scan's, one of
            :data:`~follower.perception.people_motion.PAIRINGS`.
        point: the point of each candidate the snapshots hold and its velocity is
            measured on, one of :data:`~follower.perception.lidar_people.MOTION_POINTS`:
            "surface", or "centre" (:func:`~follower.perception.lidar_people.centres_B`,
            seen from ``sensor_xy_m``; a surface point slides round a body the robot
            drives past, ``LidarPeopleParams.motion_point``).
        sensor_xy_m: the lidar's position in B [m] (the centres' beams).
    """

    def __init__(self, lidar: LidarParams,
                 window_s: float = LidarPeopleParams.motion_window_s, offset_s: float = 0.0,
                 carry: bool = LidarPeopleParams.motion_carry,
                 pairing: str = LidarPeopleParams.motion_pairing,
                 point: str = LidarPeopleParams.motion_point, sensor_xy_m=(0.0, 0.0)):
        super().__init__()
        if not (np.isfinite(window_s) and window_s > 0.0):
            raise ValueError(f"PeopleMotion: window_s must be > 0, got {window_s}")
        self._period = 1.0 / lidar.rate_hz
        self._window = float(window_s)
        self._carry = bool(carry)
        if pairing not in people_motion.PAIRINGS:
            raise ValueError(f"PeopleMotion: pairing must be one of {people_motion.PAIRINGS}, "
                             f"got {pairing!r}")
        self._pairing = pairing
        if point not in MOTION_POINTS:
            raise ValueError(f"PeopleMotion: point must be one of {MOTION_POINTS}, got "
                             f"{point!r}")
        self._centres = point == "centre"
        self._sensor = np.asarray(sensor_xy_m, dtype=float).reshape(2)
        self._people_input = self.DeclareVectorInputPort("people", BasicVector(PEOPLE_SIZE))
        self._scan_time_input = self.DeclareVectorInputPort("scan_time", BasicVector(1))
        self._pose_estimate_input = self.DeclareVectorInputPort("pose_estimate",
                                                                BasicVector(POSE_SIZE))
        self._snapshots_index = self.DeclareDiscreteState(people_motion.empty_snapshots())
        self._scan_pose_index = self.DeclareDiscreteState(np.r_[-np.inf, np.zeros(POSE_SIZE)])
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=self._period, offset_sec=offset_s,
                                                update=self._update)
        self._people_motion_output = self.DeclareVectorOutputPort(
            "people_motion", BasicVector(people_motion.PEOPLE_MOTION_SIZE), self._calc)

    def _scan_time(self, context) -> float:
        return float(self._scan_time_input.Eval(context)[0])

    def _pose(self, context) -> np.ndarray:
        """The pose the current scan is placed with: latched at its roll, or (before the
        roll, ``offset_s`` after the scan) the pose estimate of the moment."""
        latched = context.get_discrete_state(self._scan_pose_index).value()
        scan_time = self._scan_time(context)  # -inf before the first scan, as latched[0]
        if np.isfinite(scan_time) and abs(latched[0] - scan_time) < 1e-9:
            return np.asarray(latched[1:], dtype=float)
        return np.asarray(self._pose_estimate_input.Eval(context), dtype=float)

    def _points_W(self, context, pose) -> tuple[np.ndarray, np.ndarray]:
        """(the candidates' surface points, the points their velocities are measured on),
        both (N, 2) in W (the same array unless ``point`` is "centre")."""
        people = unpack(self._people_input.Eval(context))
        surface_B = people[:, :2]
        if not np.all(np.isfinite(pose)):
            surface = np.full_like(surface_B, np.nan)
            return surface, surface
        to_W = rotation_2d(float(pose[2])).T
        surface = pose[:2] + surface_B @ to_W
        if not self._centres:
            return surface, surface
        return surface, pose[:2] + centres_B(surface_B, people[:, 2], self._sensor) @ to_W

    def _update(self, context, discrete_state):
        snapshots = context.get_discrete_state(self._snapshots_index).value()
        scan_time = self._scan_time(context)
        pose = np.asarray(self._pose_estimate_input.Eval(context), dtype=float)
        discrete_state.get_mutable_vector(self._snapshots_index).SetFromVector(
            people_motion.roll(snapshots, scan_time, self._points_W(context, pose)[1],
                               self._window, self._carry, self._pairing))
        discrete_state.get_mutable_vector(self._scan_pose_index).SetFromVector(
            np.r_[scan_time, pose])

    def _calc(self, context, output: BasicVector) -> None:
        snapshots = context.get_discrete_state(self._snapshots_index).value()
        surface, measured = self._points_W(context, self._pose(context))
        moving = people_motion.motion(snapshots, self._scan_time(context), measured,
                                      self._window, self._carry, self._pairing)
        moving[:, :2] = surface  # the surface points, with their bodies' velocities
        output.SetFromVector(people_motion.pack(moving))
