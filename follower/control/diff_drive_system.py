"""DiffDriveCommand: (v, omega) in, desired wheel states for the plant's PD actuators out."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from follower.control.diff_drive import DiffDriveParams, limit_command, wheel_speeds


class DiffDriveCommand(LeafSystem):
    """Limits a body velocity command and turns it into wheel speed set points.

    .. pydrake_system::

        name: DiffDriveCommand
        input_ports:
        - velocity_command
        output_ports:
        - desired_state
        - applied_velocity

    ``velocity_command`` is ``[v_mps, omega_radps]``. ``desired_state`` is
    ``[q_L, q_R, omega_L, omega_R]`` for the robot instance's ``desired_state`` input (the
    wheel actuators have p = 0, so only the speeds act; the angles are the integral of the
    speeds, kept consistent for users who raise p). ``applied_velocity`` is the limited
    ``[v, omega]`` actually commanded.

    Args:
        params: geometry and limits (:class:`DiffDriveParams`).

    State and update, every ``params.period_s``::

        u_k      = limit_command(velocity_command, u_{k-1})   # saturate, then rate-limit
        q_{k}    = q_{k-1} + wheel_speeds(u_k) * period_s
    """

    def __init__(self, params: DiffDriveParams | None = None):
        super().__init__()
        self._params = params or DiffDriveParams()
        self._params.validate()
        self._input = self.DeclareVectorInputPort("velocity_command", 2)
        # state: [v, omega, q_L, q_R]
        self._state = self.DeclareDiscreteState(4)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=self._params.period_s, offset_sec=0.0, update=self._update)
        self.DeclareVectorOutputPort("desired_state", 4, self._calc_desired,
                                     prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort("applied_velocity", 2, self._calc_applied,
                                     prerequisites_of_calc={self.xd_ticket()})

    @property
    def params(self) -> DiffDriveParams:
        return self._params

    def _update(self, context, discrete_state):
        p = self._params
        x = context.get_discrete_state(self._state).get_value()
        u = limit_command(self._input.Eval(context), x[:2], p)
        w = np.array(wheel_speeds(u[0], u[1], p.wheel_radius_m, p.half_track_m))
        discrete_state.get_mutable_vector(self._state).set_value(
            np.r_[u, x[2:] + w * p.period_s])

    def _wheel_speeds(self, context) -> np.ndarray:
        p = self._params
        x = context.get_discrete_state(self._state).get_value()
        return np.array(wheel_speeds(x[0], x[1], p.wheel_radius_m, p.half_track_m))

    def _calc_desired(self, context, output: BasicVector):
        x = context.get_discrete_state(self._state).get_value()
        output.SetFromVector(np.r_[x[2:], self._wheel_speeds(context)])

    def _calc_applied(self, context, output: BasicVector):
        output.SetFromVector(context.get_discrete_state(self._state).get_value()[:2])
