"""FollowController LeafSystem: tracker + planner outputs in, (v, omega) command out."""

import numpy as np
from pydrake.systems.framework import LeafSystem

from follower.control.follow_controller import FollowMemory, FollowParams, follow_step
from follower.estimation.target_geometry import target_distance_bearing


class FollowController(LeafSystem):
    """Two PIDs (distance -> v, bearing -> omega) steering round obstacles, searching when lost.

    .. pydrake_system::

        name: FollowController
        input_ports:
        - target_range_bearing
        - track_status
        - steering_direction
        - free_way
        - speed_factor
        - target_estimate
        - pose_estimate
        output_ports:
        - velocity_command

    ``target_range_bearing`` is the tracker's ``[d_m, phi_rad]`` (bearing positive left),
    ``track_status`` its status (0 waiting, 1 tracking, 2 coasting, 3 lost); the last three
    come from the VFH+ planner; ``target_estimate`` ``[x, y, vx, vy]`` and ``pose_estimate``
    ``[x, y, h]`` (both in W) give the target's forward speed for the feed-forward and, with
    ``params.fresh_geometry`` (the default), d and phi themselves: eqs. 3.18-3.21 on the
    estimate extrapolated by ``lead_time_s`` and the current pose, fresher than the
    tracker's ``target_range_bearing`` (used as it is otherwise).
    ``velocity_command`` is ``[v_mps, omega_radps]`` (state: no
    direct feedthrough).

    Args:
        params: references, PID gains, search rate, period (:class:`FollowParams`).

    Update every ``period_s``: :func:`follower.control.follow_controller.follow_step`;
    state ``[v, omega, I_d, E_d, I_phi, E_phi, last_phi, active, search_turning]``.
    """

    def __init__(self, params: FollowParams | None = None):
        super().__init__()
        self._params = params or FollowParams()
        self._params.validate()
        self._range_bearing = self.DeclareVectorInputPort("target_range_bearing", 2)
        self._status = self.DeclareVectorInputPort("track_status", 1)
        self._steering = self.DeclareVectorInputPort("steering_direction", 1)
        self._free_way = self.DeclareVectorInputPort("free_way", 1)
        self._speed_factor = self.DeclareVectorInputPort("speed_factor", 1)
        self._target = self.DeclareVectorInputPort("target_estimate", 4)
        self._pose = self.DeclareVectorInputPort("pose_estimate", 3)
        self._command = self.DeclareDiscreteState(2)
        self._memory = self.DeclareDiscreteState(7)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=self._params.period_s, offset_sec=self._params.offset_s,
            update=self._update)
        self.DeclareStateOutputPort("velocity_command", self._command)

    @property
    def params(self) -> FollowParams:
        return self._params

    def _update(self, context, discrete_state):
        d, phi = self._range_bearing.Eval(context)
        m = context.get_discrete_state(self._memory).get_value()
        memory = FollowMemory(distance_integral=m[0], distance_E=m[1], bearing_integral=m[2],
                              bearing_E=m[3], last_bearing_rad=m[4], active=bool(m[5]),
                              search_turning=bool(m[6]))
        p = self._params
        target = self._target.Eval(context)
        pose = self._pose.Eval(context)
        heading = pose[2]
        forward = float(target[2] * np.cos(heading) + target[3] * np.sin(heading))
        target_xy = target[:2] + (target[2:] * p.lead_time_s if p.fresh_geometry else 0.0)
        range_m = float(np.hypot(target_xy[0] - pose[0], target_xy[1] - pose[1]))
        if p.fresh_geometry and np.all(np.isfinite(target_xy)) and np.all(np.isfinite(pose)):
            d, phi = target_distance_bearing(target_xy, pose)
        v, omega, memory = follow_step(
            target_forward_speed_mps=forward, range_m=range_m, distance_m=float(d),
            bearing_rad=float(phi),
            status=_status_value(self._status.Eval(context)[0]),
            steering_rad=float(self._steering.Eval(context)[0]),
            free_way=bool(self._free_way.Eval(context)[0] > 0.5),
            speed_factor=float(self._speed_factor.Eval(context)[0]),
            memory=memory, params=self._params)
        discrete_state.get_mutable_vector(self._command).set_value([v, omega])
        discrete_state.get_mutable_vector(self._memory).set_value(np.array([
            memory.distance_integral, memory.distance_E, memory.bearing_integral,
            memory.bearing_E, memory.last_bearing_rad, float(memory.active),
            float(memory.search_turning)]))


def _status_value(value: float) -> int:
    """The track status as an int; a non-finite value counts as -1 (not tracking)."""
    return int(round(value)) if np.isfinite(value) else -1
