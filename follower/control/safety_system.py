"""``SafetyLayer``: the LeafSystem around :mod:`follower.control.safety`."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from follower.control.safety import SafetyParams, safe_command
from follower.control.safety_geometry import returns_now_B, walker_of_returns
from follower.control.safety_rules import walker_credit_m
from follower.conventions import POSE_SIZE, SCALAR_SIZE, VELOCITY_COMMAND_SIZE, rotation_2d
from follower.perception import people_motion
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
        - scan_time
        - people_motion
        - pose_estimate
        - twist_estimate (optional)
        output_ports:
        - velocity_command
        - safety_action

    Ports:

    * ``velocity_command`` (input): ``[v_mps, omega_radps]`` from the follow law.
    * ``people``: the lidar's person candidates in B (``[count, x_m, y_m, width_m, ...]``).
    * ``scan``: the lidar's ranges [m] (for the rear check before backing off).
    * ``scan_time``: ``[t_s]``, when that scan was taken (the lidar's stamp): its age.
    * ``people_motion``: the same candidates in W with their velocities
      (:class:`~follower.perception.people_motion_system.PeopleMotion`).
    * ``pose_estimate``: ``[x_m, y_m, heading_rad]`` of B in W (odometry), to turn the
      velocities into B's axes, and to place the candidates where they are *now*: the scan
      is up to a lidar period old (the plant's step at a scan's own time still gets the scan
      before: a full period), and the robot has moved since (0.15 m at 1.5 m/s), and
      so have they. Each candidate's W position is moved on along its velocity (if known)
      by the scan's age and put into the current B; without ``people_motion`` (or if it
      does not match ``people``), the scan's B positions as they are.
    * ``twist_estimate``: ``[v_mps, omega_radps]`` (odometry): the speed rule 3 starts from,
      and (``params.returns_now``) how far the robot has driven since the scan, to place
      the scan's returns where they are now (a walker's carried on along the walker's
      velocity). Optional: unconnected, the command's speed,
      and the returns as the scan saw them.
    * ``velocity_command`` (output): ``[v_mps, omega_radps]`` after
      :func:`~follower.control.safety.safe_command` (direct feedthrough).
    * ``safety_action``: ``[rule]``, 0 none, 1 braking cap, 2 giving way, 3 yielding, 4 backing
      refused (something behind), 5 something in the way along the arc.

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
        self._scan_time_input = self.DeclareVectorInputPort("scan_time", BasicVector(1))
        self._people_motion_input = self.DeclareVectorInputPort(
            "people_motion", BasicVector(people_motion.PEOPLE_MOTION_SIZE))
        self._pose_estimate_input = self.DeclareVectorInputPort("pose_estimate",
                                                                BasicVector(POSE_SIZE))
        self._twist_estimate_input = self.DeclareVectorInputPort("twist_estimate",
                                                                 BasicVector(2))
        # Both outputs come from one evaluation of the rules, cached until a source
        # (time, an input) changes.
        self._result_cache = self.DeclareCacheEntry(
            "safe_command", ValueProducer(
                allocate=AbstractValue.Make(BasicVector(VELOCITY_COMMAND_SIZE + 1)).Clone,
                calc=lambda context, value: value.get_mutable_value().SetFromVector(
                    self._apply(context))),
            {self.all_sources_ticket()})
        self._velocity_command_output = self.DeclareVectorOutputPort(
            "velocity_command", BasicVector(VELOCITY_COMMAND_SIZE),
            lambda context, out: out.SetFromVector(self._result(context)[:2]),
            {self._result_cache.ticket()})
        self._safety_action_output = self.DeclareVectorOutputPort(
            "safety_action", BasicVector(SCALAR_SIZE),
            lambda context, out: out.SetFromVector(self._result(context)[2:]),
            {self._result_cache.ticket()})

    def _result(self, context) -> np.ndarray:
        """``[v, omega, rule]`` of :meth:`_apply`, from the cache."""
        return self._result_cache.Eval(context).get_value()

    @staticmethod
    def _velocities_B(moving: np.ndarray, pose: np.ndarray, count: int) -> np.ndarray | None:
        """The candidates' velocities in B's axes (None if they do not match ``people``)."""
        if len(moving) != count or not np.isfinite(pose[2]):
            return None
        return moving[:, 2:4] @ rotation_2d(float(pose[2]))  # R^T v, row by row

    @staticmethod
    def _people_now_B(age_s: float, moving: np.ndarray, pose: np.ndarray,
                      people_B: np.ndarray) -> np.ndarray:
        """The candidates where they are now, ``age_s`` after the scan, in the current B
        (see ``pose_estimate``)."""
        if len(moving) != len(people_B) or not np.all(np.isfinite(pose)) \
                or not np.all(np.isfinite(moving[:, :2])) or not np.isfinite(age_s):
            return people_B
        age = max(age_s, 0.0)
        now_W = moving[:, :2] + np.nan_to_num(moving[:, 2:4]) * age
        return (now_W - pose[:2]) @ rotation_2d(float(pose[2]))  # R^T (p - o), row by row

    def _apply(self, context) -> np.ndarray:
        v, omega = self._velocity_command_input.Eval(context)
        points, hit = scan_points_B(self._scan_input.Eval(context), self._angles,
                                    self._lidar.max_range_m, self._mount)
        moving = people_motion.unpack(self._people_motion_input.Eval(context))
        pose = np.asarray(self._pose_estimate_input.Eval(context), dtype=float)
        age = context.get_time() - float(self._scan_time_input.Eval(context)[0])
        candidates = unpack(self._people_input.Eval(context))
        people_B = self._people_now_B(age, moving, pose, candidates[:, :2])
        velocities_B = self._velocities_B(moving, pose, len(people_B))
        returns_B, speed, credit, walkers = points[hit], None, None, None
        if self._params.obstacle_walker_credit:
            walkers = walker_of_returns(returns_B, candidates[:, :2], candidates[:, 2],
                                        velocities_B)
            credit = walker_credit_m(walkers, velocities_B, self._params)
        if self._twist_estimate_input.HasValue(context):
            speed, turn_rate = (float(x) for x in self._twist_estimate_input.Eval(context))
            if self._params.returns_now:
                returns_B = returns_now_B(returns_B, speed, turn_rate, age, candidates[:, :2],
                                          candidates[:, 2], velocities_B, walkers=walkers)
        v, omega, rule = safe_command(
            float(v), float(omega), people_B=people_B, returns_B=returns_B,
            footprint_radius_m=self._footprint, params=self._params,
            velocities_B=velocities_B, current_speed_mps=speed, returns_credit_m=credit)
        return np.array([v, omega, float(rule)])
