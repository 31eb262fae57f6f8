"""Odometry LeafSystem: wheel joint angles in, pose estimate in the world frame W out."""

import numpy as np
from pydrake.systems.framework import LeafSystem

from follower.estimation.odometry import OdometryParams, odometry_step


class Odometry(LeafSystem):
    """Integrates wheel encoder angles into a planar pose (SPEC eq. 5.1).

    .. pydrake_system::

        name: Odometry
        input_ports:
        - wheel_angles
        output_ports:
        - pose_estimate

    ``wheel_angles`` is ``[q_L, q_R]`` [rad] (the wheel joints' positions: the encoders).
    ``pose_estimate`` is ``[x_m, y_m, heading_rad]`` of B in W (origin and +x at the start).

    Args:
        params: geometry, period and integration method (:class:`OdometryParams`).

    State ``[x, y, h, q_L_prev, q_R_prev, started]``. Every ``period_s``: on the first
    update the encoder angles are latched (no motion); afterwards
    ``pose <- odometry_step(pose, q_L - q_L_prev, q_R - q_R_prev)``. The output is the state
    (no direct feedthrough).
    """

    def __init__(self, params: OdometryParams | None = None):
        super().__init__()
        self._params = params or OdometryParams()
        self._params.validate()
        self._wheels = self.DeclareVectorInputPort("wheel_angles", 2)
        self._pose = self.DeclareDiscreteState(3)
        self._memory = self.DeclareDiscreteState(3)  # [q_L_prev, q_R_prev, started]
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=self._params.period_s, offset_sec=0.0, update=self._update)
        self.DeclareStateOutputPort("pose_estimate", self._pose)

    @property
    def params(self) -> OdometryParams:
        return self._params

    def _update(self, context, discrete_state):
        q = np.asarray(self._wheels.Eval(context), dtype=float)
        pose = context.get_discrete_state(self._pose).get_value()
        q_prev_l, q_prev_r, started = context.get_discrete_state(self._memory).get_value()
        if not np.all(np.isfinite(q)):  # a bad encoder sample: skip it, keep the memory
            return
        if started:
            pose = odometry_step(pose, q[0] - q_prev_l, q[1] - q_prev_r, self._params)
        discrete_state.get_mutable_vector(self._pose).set_value(pose)
        discrete_state.get_mutable_vector(self._memory).set_value([q[0], q[1], 1.0])
