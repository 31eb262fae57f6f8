"""DiffDriveCommand: (v, omega) in, desired wheel states for the plant's PD actuators out."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from follower.control.diff_drive import DiffDriveParams, limit_command, wheel_speeds
from follower.conventions import (
    DESIRED_WHEEL_STATE_SIZE,
    VELOCITY_COMMAND_SIZE,
    WHEEL_ANGLES_SIZE,
)


class DiffDriveCommand(LeafSystem):
    """Limits a body velocity command and turns it into wheel speed set points.

    .. pydrake_system::

        name: DiffDriveCommand
        input_ports:
        - velocity_command
        output_ports:
        - desired_state
        - applied_velocity

    Ports (layouts of :mod:`follower.conventions`):

    * ``velocity_command``: ``[v_mps, omega_radps]`` of B, as asked for; left unconnected
      it reads ``[0, 0]`` (the robot stands still).
    * ``desired_state``: ``[q_left_rad, q_right_rad, w_left_radps, w_right_radps]`` for the
      robot instance's ``desired_state`` input (the wheel actuators have p = 0, so only the
      speeds act; the angles are the integral of the speeds, kept consistent for users who
      raise p).
    * ``applied_velocity``: ``[v_mps, omega_radps]``, the limited command actually applied.

    Args:
        params: geometry and limits (:class:`~follower.control.diff_drive.DiffDriveParams`;
            defaults if None).

    State ``[v, omega, q_L, q_R]`` and update, every ``params.period_s`` (from 0)::

        u_k      = limit_command(velocity_command, u_{k-1})   # saturate, then rate-limit
        q_{k}    = q_{k-1} + wheel_speeds(u_k) * period_s

    The outputs are computed from the state only (no direct feedthrough).
    """

    def __init__(self, params: DiffDriveParams | None = None):
        super().__init__()
        self._params = params if params is not None else DiffDriveParams()
        self._params.validate()
        self._velocity_command_input = self.DeclareVectorInputPort("velocity_command",
                                                                   VELOCITY_COMMAND_SIZE)
        # state: [v, omega, q_L, q_R]
        self._state_index = self.DeclareDiscreteState(VELOCITY_COMMAND_SIZE
                                                      + WHEEL_ANGLES_SIZE)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=self._params.period_s, offset_sec=0.0, update=self._update)
        self._desired_state_output = self.DeclareVectorOutputPort(
            "desired_state", DESIRED_WHEEL_STATE_SIZE, self._calc_desired,
            prerequisites_of_calc={self.xd_ticket()})
        self._applied_velocity_output = self.DeclareVectorOutputPort(
            "applied_velocity", VELOCITY_COMMAND_SIZE, self._calc_applied,
            prerequisites_of_calc={self.xd_ticket()})

    @property
    def params(self) -> DiffDriveParams:
        return self._params

    def _update(self, context, discrete_state):
        p = self._params
        x = context.get_discrete_state(self._state_index).get_value()
        command = (self._velocity_command_input.Eval(context)
                   if self._velocity_command_input.HasValue(context)
                   else np.zeros(VELOCITY_COMMAND_SIZE))
        u = limit_command(command, x[:2], p)
        w = np.array(wheel_speeds(u[0], u[1], p.wheel_radius_m, p.half_track_m))
        discrete_state.get_mutable_vector(self._state_index).set_value(
            np.r_[u, x[2:] + w * p.period_s])

    def _wheel_speeds(self, context) -> np.ndarray:
        p = self._params
        x = context.get_discrete_state(self._state_index).get_value()
        return np.array(wheel_speeds(x[0], x[1], p.wheel_radius_m, p.half_track_m))

    def _calc_desired(self, context, output: BasicVector):
        x = context.get_discrete_state(self._state_index).get_value()
        output.SetFromVector(np.r_[x[2:], self._wheel_speeds(context)])

    def _calc_applied(self, context, output: BasicVector):
        output.SetFromVector(context.get_discrete_state(self._state_index).get_value()[:2])
