"""Odometry LeafSystem: wheel joint angles in, pose estimate in the world frame W out."""

import numpy as np
from pydrake.systems.framework import LeafSystem

from follower.conventions import POSE_SIZE, WHEEL_ANGLES_SIZE, wrap_angle
from follower.estimation.odometry import OdometryParams, odometry_step


class Odometry(LeafSystem):
    """Integrates wheel encoder angles into a planar pose (SPEC eq. 5.1).

    .. pydrake_system::

        name: Odometry
        input_ports:
        - wheel_angles
        output_ports:
        - pose_estimate
        - twist_estimate

    Ports (layouts of :mod:`follower.conventions`):

    * ``wheel_angles``: ``[q_left_rad, q_right_rad]``, the wheel joints' positions (the
      encoders).
    * ``pose_estimate``: ``[x_m, y_m, heading_rad]`` of B in W (origin and +x at the start).
    * ``twist_estimate``: ``[v_mps, omega_radps]``, the forward and turn rates over the last
      period (the last step's displacement along the heading it started from, its heading
      change, over ``period_s``).

    Args:
        params: geometry, period and integration method
            (:class:`~follower.estimation.odometry.OdometryParams`; defaults if None).

    State ``[x, y, h]``, ``[q_L_prev, q_R_prev, started]`` and ``[v, omega]``. Every
    ``period_s``: on the first update the encoder angles are latched (no motion); afterwards
    ``pose <- odometry_step(pose, q_L - q_L_prev, q_R - q_R_prev)``; a non-finite encoder
    sample is skipped (state kept). The output is the state (no direct feedthrough).
    """

    def __init__(self, params: OdometryParams | None = None):
        super().__init__()
        self._params = params if params is not None else OdometryParams()
        self._params.validate()
        self._wheel_angles_input = self.DeclareVectorInputPort("wheel_angles",
                                                               WHEEL_ANGLES_SIZE)
        self._pose_index = self.DeclareDiscreteState(POSE_SIZE)
        # [q_L_prev, q_R_prev, started]
        self._memory_index = self.DeclareDiscreteState(WHEEL_ANGLES_SIZE + 1)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=self._params.period_s, offset_sec=0.0, update=self._update)
        self._twist_index = self.DeclareDiscreteState(2)
        self._pose_estimate_output = self.DeclareStateOutputPort("pose_estimate",
                                                                 self._pose_index)
        self._twist_estimate_output = self.DeclareStateOutputPort("twist_estimate",
                                                                  self._twist_index)

    @property
    def params(self) -> OdometryParams:
        return self._params

    def _update(self, context, discrete_state):
        q = np.asarray(self._wheel_angles_input.Eval(context), dtype=float)
        pose = context.get_discrete_state(self._pose_index).get_value()
        q_prev_l, q_prev_r, started = context.get_discrete_state(self._memory_index).get_value()
        if not np.all(np.isfinite(q)):  # a bad encoder sample: skip it, keep the memory
            return
        twist = np.zeros(2)
        if started:
            new = odometry_step(pose, q[0] - q_prev_l, q[1] - q_prev_r, self._params)
            dt = self._params.period_s
            twist = np.array([((new[0] - pose[0]) * np.cos(pose[2])
                               + (new[1] - pose[1]) * np.sin(pose[2])) / dt,
                              wrap_angle(new[2] - pose[2]) / dt])
            pose = new
        discrete_state.get_mutable_vector(self._twist_index).set_value(twist)
        discrete_state.get_mutable_vector(self._pose_index).set_value(pose)
        discrete_state.get_mutable_vector(self._memory_index).set_value([q[0], q[1], 1.0])
