"""``VfhPlanner``: the VFH+ planner as a Drake LeafSystem around :mod:`follower.planning.vfh`."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from follower.conventions import (
    POSE_SIZE,
    SCALAR_SIZE,
    TARGET_ESTIMATE_SIZE,
    TRACK_STATUS_SIZE,
    TrackStatus,
    rotation_2d,
    wrap_angle,
)
from follower.perception.people_motion import PEOPLE_MOTION_SIZE, unpack
from follower.planning.crossing import crossing_people
from follower.planning.vfh import VfhParams, VfhResult, scan_to_points, vfh_step
from follower.sensors.lidar import LidarParams, beam_angles


def planar_mount(X_BL) -> tuple[float, float, float]:
    """``(x, y, yaw)`` of a mount pose (RigidTransform, 4x4, or None = identity) in B."""
    if X_BL is None:
        return (0.0, 0.0, 0.0)
    X = X_BL.GetAsMatrix4() if isinstance(X_BL, RigidTransform) else np.asarray(X_BL, float)
    return (float(X[0, 3]), float(X[1, 3]), math.atan2(X[1, 0], X[0, 0]))


class VfhPlanner(LeafSystem):
    """VFH+ obstacle avoidance on the lidar scan, steering towards the tracked target.

    .. pydrake_system::

        name: VfhPlanner
        input_ports:
        - scan
        - target_estimate
        - pose_estimate
        - people_motion (optional)
        - track_status (optional)
        output_ports:
        - steering_direction
        - free_way
        - speed_factor
        - primary_histogram
        - binary_histogram

    Ports (layouts of :mod:`follower.conventions`):

    * ``scan``: ``lidar_params.num_beams`` ranges [m] at the beam angles of ``lidar_params``
      (:func:`~follower.sensors.lidar.beam_angles`).
    * ``target_estimate``: ``[x_m, y_m, vx_mps, vy_mps]`` of the target in W.
    * ``pose_estimate``: ``[x_m, y_m, heading_rad]`` of B in W.
    * ``people_motion``: the lidar's person candidates in W with velocities
      (:mod:`follower.perception.people_motion`); those crossing the robot's way
      (:func:`~follower.planning.crossing.crossing_people`) are left off the map. Optional:
      unconnected, the planner plans round everyone.
    * ``track_status``: the tracker's ``[status]`` (:class:`~follower.conventions.TrackStatus`).
      The returns near the target estimate are left off the map (``target_exclusion_radius_m``)
      only while it is TRACKING or COASTING: a lost target's estimate is where she was, and
      what is there now is something else (the wall she stood by), and the WAITING
      placeholder is no one. Optional: unconnected, they are always left off.
    * ``steering_direction``: ``[theta_rad]``, the chosen direction in B, positive left.
    * ``free_way``: ``[1.0]`` if nothing is within ``robot_radius + safety`` of the straight
      way to the target, else ``[0.0]``.
    * ``speed_factor``: ``[s]`` in [0, 1] [1].
    * ``primary_histogram``: the polar obstacle densities H_k, one per sector (``n =
      params.num_sectors``, sector 0 centred forward, counter-clockwise) [1].
    * ``binary_histogram``: the binary histogram (1.0 blocked, 0.0 free), ``n`` sectors.

    Args:
        params: :class:`~follower.planning.vfh.VfhParams` (defaults if None).
        lidar_params: the lidar's :class:`~follower.sensors.lidar.LidarParams` (beam
            angles, max range, rate; defaults if None).
        X_BL: the lidar mount pose in the robot frame B (RigidTransform or 4x4); only its
            planar part (x, y, yaw) is used. None = at the robot origin.
        offset_sec: offset of the periodic update [s], in ``[0, 1 / lidar rate)``; a little
            after the lidar's scan (which has offset 0) so the planner uses the fresh scan,
            not the one a period old.

    Update, every lidar period at ``offset_sec``: the target in B is
    ``t_B = R(-h) (t_W - p_W)``; the returns ``p_B`` come from the scan and the mount pose;
    :func:`~follower.planning.vfh.vfh_step` runs with the binary histogram of the previous
    step (hysteresis) and the previous choice, kept in W (``theta_W = theta_B + h``) and
    brought back into B with the current heading. The previous choice is the direction the
    robot takes: the target bearing when ``free_way`` is 1 (a controller then follows the
    raw bearing), ``steering_direction`` otherwise. When every sector is blocked the direction
    holds and the speed factor is 0. Before the first update: direction 0, free way 1,
    speed factor 1, histograms 0. Non-finite inputs skip the update (the state holds). All
    outputs are state (no direct feedthrough).
    """

    def __init__(self, params: VfhParams | None = None,
                 lidar_params: LidarParams | None = None, X_BL=None,
                 offset_sec: float = 0.01):
        super().__init__()
        self._params = params if params is not None else VfhParams()
        self._params.validate()
        self._lidar_params = lidar_params if lidar_params is not None else LidarParams()
        self._lidar_params.validate()
        period = 1.0 / self._lidar_params.rate_hz
        if not 0.0 <= offset_sec < period:
            raise ValueError(f"VfhPlanner: offset_sec must be in [0, {period}), got "
                             f"{offset_sec!r}")
        self._angles = beam_angles(self._lidar_params)
        self._mount = planar_mount(X_BL)
        n = self._params.num_sectors

        self._scan_input = self.DeclareVectorInputPort("scan", self._lidar_params.num_beams)
        self._target_estimate_input = self.DeclareVectorInputPort("target_estimate",
                                                                  TARGET_ESTIMATE_SIZE)
        self._pose_estimate_input = self.DeclareVectorInputPort("pose_estimate", POSE_SIZE)
        self._people_motion_input = self.DeclareVectorInputPort("people_motion",
                                                                PEOPLE_MOTION_SIZE)
        self._track_status_input = self.DeclareVectorInputPort("track_status",
                                                               TRACK_STATUS_SIZE)
        self._stale_params = dataclasses.replace(self._params, target_exclusion_radius_m=0.0)

        self._steering_index = self.DeclareDiscreteState(SCALAR_SIZE)
        self._free_way_index = self.DeclareDiscreteState([1.0])
        self._speed_index = self.DeclareDiscreteState([1.0])
        self._primary_index = self.DeclareDiscreteState(n)
        self._binary_index = self.DeclareDiscreteState(n)
        # [has_previous (0/1), previous direction in W [rad]]
        self._previous_index = self.DeclareDiscreteState(2)

        self._steering_direction_output = self.DeclareStateOutputPort(
            "steering_direction", self._steering_index)
        self._free_way_output = self.DeclareStateOutputPort("free_way", self._free_way_index)
        self._speed_factor_output = self.DeclareStateOutputPort("speed_factor",
                                                                self._speed_index)
        self._primary_histogram_output = self.DeclareStateOutputPort(
            "primary_histogram", self._primary_index)
        self._binary_histogram_output = self.DeclareStateOutputPort(
            "binary_histogram", self._binary_index)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=period, offset_sec=offset_sec,
                                                update=self._update)

    @property
    def params(self) -> VfhParams:
        return self._params

    def compute(self, context) -> VfhResult | None:
        """The VFH+ step the next update would make (None if an input is not finite)."""
        ranges = self._scan_input.Eval(context)
        target_W = self._target_estimate_input.Eval(context)
        pose_W = self._pose_estimate_input.Eval(context)
        if not (np.all(np.isfinite(target_W[:2])) and np.all(np.isfinite(pose_W))):
            return None
        heading = float(pose_W[2])
        target_B = rotation_2d(-heading) @ (np.asarray(target_W[:2]) - pose_W[:2])
        points_B = scan_to_points(ranges, self._angles, self._lidar_params.max_range_m,
                                  self._mount)
        previous = context.get_discrete_state(self._previous_index).get_value()
        previous_B = wrap_angle(previous[1] - heading) if previous[0] > 0.5 else None
        binary = context.get_discrete_state(self._binary_index).get_value()
        crossing_B = None
        if self._people_motion_input.HasValue(context):
            crossing_W = crossing_people(unpack(self._people_motion_input.Eval(context)),
                                         pose_W[:2], self._params.crossing_speed_mps)
            crossing_B = (crossing_W - pose_W[:2]) @ rotation_2d(-heading).T
        params = self._params
        if self._track_status_input.HasValue(context) and \
                self._track_status_input.Eval(context)[0] not in (TrackStatus.TRACKING,
                                                                   TrackStatus.COASTING):
            params = self._stale_params
        return vfh_step(points_B, target_B, params, previous_binary=binary,
                        previous_direction_rad=previous_B, crossing_B=crossing_B)

    def _update(self, context, discrete_state):
        result = self.compute(context)
        if result is None:
            return
        heading = float(self._pose_estimate_input.Eval(context)[2])
        discrete_state.set_value(self._steering_index, [result.direction_rad])
        discrete_state.set_value(self._free_way_index, [1.0 if result.free_way else 0.0])
        discrete_state.set_value(self._speed_index, [result.speed_factor])
        discrete_state.set_value(self._primary_index, result.primary_histogram)
        discrete_state.set_value(self._binary_index, result.binary_histogram.astype(float))
        if not result.blocked:
            # The direction the robot will take: straight at the target when the way is free.
            driven = result.target_bearing_rad if result.free_way else result.direction_rad
            discrete_state.set_value(self._previous_index, [1.0, wrap_angle(driven + heading)])
