"""FollowController LeafSystem: tracker + planner outputs in, (v, omega) command out."""

import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from follower.control.follow_controller import FollowMemory, FollowParams, follow_step
from follower.conventions import (
    DISTANCE_BEARING_SIZE,
    POSE_SIZE,
    SCALAR_SIZE,
    TARGET_ESTIMATE_SIZE,
    TRACK_STATUS_SIZE,
    VELOCITY_COMMAND_SIZE,
)
from follower.estimation.target_geometry import target_distance_bearing
from follower.perception.people_motion import PEOPLE_MOTION_SIZE, unpack

COMPANY_TARGET_RADIUS_M = 0.6
"""A candidate this close to the target's estimate is the target (its body on the lidar)."""

_MEMORY_SIZE = 9  # [I_d, E_d, I_phi, E_phi, last_phi, active, search_turning, pace, coast_s]


class FollowController(LeafSystem):
    """Two PIDs (distance -> v, bearing -> omega) steering round obstacles, searching when lost.

    .. pydrake_system::

        name: FollowController
        input_ports:
        - target_distance_bearing
        - track_status
        - steering_direction
        - free_way
        - speed_factor
        - target_estimate
        - pose_estimate
        - people_motion (optional)
        output_ports:
        - velocity_command

    Ports (layouts of :mod:`follower.conventions`):

    * ``target_distance_bearing``: the tracker's ``[distance_m, bearing_rad]``, forward
      distance ``d`` [m] and bearing ``phi`` [rad] (positive left) of eqs. 3.20-3.21.
    * ``track_status``: ``[status]``, a :class:`~follower.conventions.TrackStatus`.
    * ``steering_direction``: ``[theta_rad]`` in B from the VFH+ planner, positive left.
    * ``free_way``: ``[1.0]`` if the straight way to the target is free, else ``[0.0]``.
    * ``speed_factor``: ``[s]`` in [0, 1] [1] from the planner.
    * ``target_estimate``: ``[x_m, y_m, vx_mps, vy_mps]`` of the target in W.
    * ``pose_estimate``: ``[x_m, y_m, heading_rad]`` of B in W.
    * ``people_motion`` (optional): the lidar's person candidates in W
      (:mod:`follower.perception.people_motion`); one within ``company_radius_m`` of the
      robot, more than 0.6 m from the target's estimate and walking (at least
      ``company_min_speed_mps``; or of unknown velocity, with ``company_unknown_velocity``)
      puts the robot *in company*
      (:func:`~follower.control.follow_controller.follow_step`). Unconnected: never.
    * ``velocity_command``: ``[v_mps, omega_radps]`` of B.

    Args:
        params: references, PID gains, search rate, period
            (:class:`~follower.control.follow_controller.FollowParams`; defaults if None).

    Update every ``period_s`` from ``offset_s``:
    :func:`follower.control.follow_controller.follow_step` on the inputs. The target's
    forward speed is ``v_t . (cos h, sin h)`` and her receding speed ``v_t . u`` (``u`` the
    unit vector from the base to her) from ``target_estimate`` and ``pose_estimate``; the
    feed-forward uses the one that ``params.feedforward_along`` names. With
    ``params.fresh_geometry`` (the default) d and phi are recomputed by eqs. 3.18-3.21 from
    the estimate extrapolated by ``lead_time_s`` and the current pose, fresher than the
    tracker's ``target_distance_bearing`` (used as it is otherwise). The bearing
    feed-forward is :func:`line_of_sight_rate` of the estimate. A non-finite
    ``track_status`` counts as not tracking. State ``[v, omega]`` (the output: no direct
    feedthrough) and ``[I_d, E_d, I_phi, E_phi, last_phi, active, search_turning, pace]`` (the
    PID memory, and her pace for ``params.stop_keeps_decel``).
    """

    def __init__(self, params: FollowParams | None = None):
        super().__init__()
        self._params = params if params is not None else FollowParams()
        self._params.validate()
        self._target_distance_bearing_input = self.DeclareVectorInputPort(
            "target_distance_bearing", DISTANCE_BEARING_SIZE)
        self._track_status_input = self.DeclareVectorInputPort("track_status",
                                                               TRACK_STATUS_SIZE)
        self._steering_direction_input = self.DeclareVectorInputPort("steering_direction",
                                                                     SCALAR_SIZE)
        self._free_way_input = self.DeclareVectorInputPort("free_way", SCALAR_SIZE)
        self._speed_factor_input = self.DeclareVectorInputPort("speed_factor", SCALAR_SIZE)
        self._target_estimate_input = self.DeclareVectorInputPort("target_estimate",
                                                                  TARGET_ESTIMATE_SIZE)
        self._pose_estimate_input = self.DeclareVectorInputPort("pose_estimate", POSE_SIZE)
        self._people_motion_input = self.DeclareVectorInputPort("people_motion",
                                                                PEOPLE_MOTION_SIZE)
        self._command_index = self.DeclareDiscreteState(VELOCITY_COMMAND_SIZE)
        self._memory_index = self.DeclareDiscreteState(_MEMORY_SIZE)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=self._params.period_s, offset_sec=self._params.offset_s,
            update=self._update)
        self._velocity_command_output = self.DeclareStateOutputPort("velocity_command",
                                                                    self._command_index)

    @property
    def params(self) -> FollowParams:
        return self._params

    def _in_company(self, context, target_xy, robot_xy) -> bool:
        if not self._people_motion_input.HasValue(context):
            return False
        people = unpack(self._people_motion_input.Eval(context))
        return in_company(people[:, :2], target_xy, robot_xy, self._params.company_radius_m,
                          velocities_W=people[:, 2:4],
                          min_speed_mps=self._params.company_min_speed_mps,
                          unknown_counts=self._params.company_unknown_velocity)

    def _update(self, context, discrete_state):
        d, phi = self._target_distance_bearing_input.Eval(context)
        m = context.get_discrete_state(self._memory_index).get_value()
        memory = FollowMemory(distance_integral=m[0], distance_E=m[1], bearing_integral=m[2],
                              bearing_E=m[3], last_bearing_rad=m[4], active=bool(m[5]),
                              search_turning=bool(m[6]), target_pace_mps=m[7],
                              coast_s=m[8])
        p = self._params
        target = self._target_estimate_input.Eval(context)
        pose = self._pose_estimate_input.Eval(context)
        heading = pose[2]
        forward = float(target[2] * np.cos(heading) + target[3] * np.sin(heading))
        target_xy = target[:2] + (target[2:] * p.lead_time_s if p.fresh_geometry else 0.0)
        range_m = float(np.hypot(target_xy[0] - pose[0], target_xy[1] - pose[1]))
        if p.fresh_geometry and np.all(np.isfinite(target_xy)) and np.all(np.isfinite(pose)):
            d, phi = target_distance_bearing(target_xy, pose)
        v, omega, memory = follow_step(
            target_forward_speed_mps=forward, range_m=range_m, distance_m=float(d),
            target_speed_mps=float(np.hypot(target[2], target[3])),
            target_receding_speed_mps=receding_speed(target_xy, target[2:], pose),
            in_company=self._in_company(context, target[:2], pose[:2]),
            line_of_sight_rate_radps=line_of_sight_rate(target_xy, target[2:], pose),
            bearing_rad=float(phi),
            status=_status_value(self._track_status_input.Eval(context)[0]),
            steering_rad=float(self._steering_direction_input.Eval(context)[0]),
            free_way=bool(self._free_way_input.Eval(context)[0] > 0.5),
            speed_factor=float(self._speed_factor_input.Eval(context)[0]),
            memory=memory, params=self._params)
        discrete_state.get_mutable_vector(self._command_index).set_value([v, omega])
        discrete_state.get_mutable_vector(self._memory_index).set_value(np.array([
            memory.distance_integral, memory.distance_E, memory.bearing_integral,
            memory.bearing_E, memory.last_bearing_rad, float(memory.active),
            float(memory.search_turning), memory.target_pace_mps, memory.coast_s]))


def in_company(people_W, target_xy, robot_xy, radius_m: float,
               target_radius_m: float = COMPANY_TARGET_RADIUS_M, *, velocities_W=None,
               min_speed_mps: float = 0.0, unknown_counts: bool = True) -> bool:
    """Whether a candidate other than the target (farther than ``target_radius_m`` from
    its estimate) is within ``radius_m`` of the robot and, with ``velocities_W`` ((N, 2),
    NaN rows unknown), moving at ``min_speed_mps`` or more or of unknown velocity (a pillar,
    a tree trunk or someone standing by the path does not cross her way; with
    ``unknown_counts`` False, only those measured walking count)."""
    people_W = np.asarray(people_W, dtype=float).reshape(-1, 2)
    if radius_m <= 0.0 or len(people_W) == 0:
        return False
    near = np.hypot(*(people_W - np.asarray(robot_xy, dtype=float)).T) <= radius_m
    if velocities_W is not None and min_speed_mps > 0.0:
        speed = np.hypot(*np.asarray(velocities_W, dtype=float).reshape(-1, 2).T)
        near &= ~(speed < min_speed_mps) if unknown_counts else speed >= min_speed_mps
    if np.all(np.isfinite(target_xy)):
        near &= np.hypot(*(people_W - np.asarray(target_xy, dtype=float)).T) > target_radius_m
    return bool(np.any(near))


def line_of_sight_rate(target_xy, target_velocity, pose) -> float:
    """``(x_t v_y - y_t v_x) / r^2`` [rad/s]: how fast the target's own motion turns the line
    of sight from the base (0 when anything is non-finite or the target is on the base)."""
    x_t, y_t = float(target_xy[0] - pose[0]), float(target_xy[1] - pose[1])
    r2 = x_t * x_t + y_t * y_t
    rate = (x_t * float(target_velocity[1]) - y_t * float(target_velocity[0])) / r2 \
        if r2 > 1e-6 else 0.0
    return rate if np.isfinite(rate) else 0.0


def receding_speed(target_xy, target_velocity, pose) -> float:
    """``v_t . u`` [m/s]: the target's velocity along the line of sight from the base, away
    from it (``u`` the unit vector from the base to her); NaN when anything is non-finite or
    the target is on the base (the follow law then uses her forward speed)."""
    x_t, y_t = float(target_xy[0] - pose[0]), float(target_xy[1] - pose[1])
    r = math.hypot(x_t, y_t)
    if not r > 1e-6:
        return math.nan
    return (x_t * float(target_velocity[0]) + y_t * float(target_velocity[1])) / r


def _status_value(value: float) -> int:
    """The track status as an int; a non-finite value counts as -1 (not tracking)."""
    return int(round(value)) if np.isfinite(value) else -1
