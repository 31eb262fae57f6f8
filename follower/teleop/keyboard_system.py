"""MeshcatKeyboard and MeshcatTeleopStatus: keyboard teleoperation in the Meshcat page.

Drake's Meshcat binds a button to a key code (``Meshcat.AddButton(name, keycode)``): a key
pressed in the page clicks the button, and ``GetButtonClicks(name)`` counts the clicks.
:class:`MeshcatKeyboard` polls those counts on a periodic event and turns them into a
velocity command with :mod:`follower.teleop.keyboard`; :class:`MeshcatTeleopStatus` shows the
leader's command and the follower's status on the page, as labels in the control panel.
"""

import numpy as np
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from follower.conventions import (
    DISTANCE_BEARING_SIZE,
    TRACK_STATUS_SIZE,
    VELOCITY_COMMAND_SIZE,
)
from follower.teleop.keyboard import (
    KEY_BINDINGS,
    KeyboardTeleopParams,
    apply_presses,
    follower_status_line,
    leader_status_line,
    presses_since,
    quit_pressed,
    ramp_command,
    sim_time_line,
    target_velocity,
)


class MeshcatKeyboard(LeafSystem):
    """Keys pressed in the Meshcat page -> a (v, omega) command within the limits.

    .. pydrake_system::

        name: MeshcatKeyboard
        output_ports:
        - velocity_command
        - target_velocity

    Ports:

    * ``velocity_command``: ``[v_mps, omega_radps]``, the ramped command (for a robot's
      ``<name>.velocity_command`` station input).
    * ``target_velocity``: ``[v_mps, omega_radps]``, the target the keys set.

    Args:
        meshcat: Drake's ``Meshcat`` (or anything with its ``AddButton(name, keycode)`` and
            ``GetButtonClicks(name)``); one button per key of ``bindings`` is added to it.
        params: steps and limits (:class:`~follower.teleop.keyboard.KeyboardTeleopParams`;
            defaults if None).
        bindings: the keys (:data:`~follower.teleop.keyboard.KEY_BINDINGS` by default).

    State ``[c_1 .. c_K, n_v, n_w, v, omega]`` (the click count of each key at the last poll,
    the target's step counts, the command) and update, every ``params.period_s`` from 0::

        p_k = presses_since(clicks now, c)       # clicks read from Meshcat
        (n_v, n_w) = apply_presses((n_v, n_w), p_k)
        u_k = ramp_command(target_velocity(n_v, n_w), u_{k-1})

    A quit key ends the simulation (``EventStatus.ReachedTermination``) at that poll.
    Given the click counts read at each poll the commands are deterministic; in a live run
    the counts depend on when the person presses, so only a run that replays them (a test
    with a scripted button source) is reproducible. The outputs come from the state only.
    """

    def __init__(self, meshcat, params: KeyboardTeleopParams | None = None,
                 bindings=KEY_BINDINGS):
        super().__init__()
        self._params = params if params is not None else KeyboardTeleopParams()
        self._params.validate()
        self._meshcat = meshcat
        self._bindings = tuple(bindings)
        for binding in self._bindings:
            meshcat.AddButton(binding.label, binding.keycode)
        k = len(self._bindings)
        self._clicks = slice(0, k)
        self._steps = slice(k, k + 2)
        self._command = slice(k + 2, k + 2 + VELOCITY_COMMAND_SIZE)
        self._state_index = self.DeclareDiscreteState(k + 2 + VELOCITY_COMMAND_SIZE)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=self._params.period_s, offset_sec=0.0, update=self._update)
        self._velocity_command_output = self.DeclareVectorOutputPort(
            "velocity_command", VELOCITY_COMMAND_SIZE, self._calc_command,
            prerequisites_of_calc={self.xd_ticket()})
        self._target_velocity_output = self.DeclareVectorOutputPort(
            "target_velocity", VELOCITY_COMMAND_SIZE, self._calc_target,
            prerequisites_of_calc={self.xd_ticket()})

    @property
    def params(self) -> KeyboardTeleopParams:
        return self._params

    @property
    def bindings(self):
        return self._bindings

    def _update(self, context, discrete_state):
        x = context.get_discrete_state(self._state_index).get_value()
        clicks = np.array([self._meshcat.GetButtonClicks(b.label) for b in self._bindings],
                          dtype=float)
        presses = presses_since(clicks, x[self._clicks], self._bindings)
        steps = apply_presses(x[self._steps], presses, self._params)
        command = ramp_command(target_velocity(steps, self._params), x[self._command],
                               self._params)
        discrete_state.get_mutable_vector(self._state_index).set_value(
            np.r_[clicks, steps, command])
        if quit_pressed(presses):
            return EventStatus.ReachedTermination(self, "quit key pressed")
        return EventStatus.Succeeded()

    def _calc_command(self, context, output: BasicVector):
        output.SetFromVector(context.get_discrete_state(self._state_index).get_value()[
            self._command])

    def _calc_target(self, context, output: BasicVector):
        steps = context.get_discrete_state(self._state_index).get_value()[self._steps]
        output.SetFromVector(target_velocity(steps, self._params))


class MeshcatTeleopStatus(LeafSystem):
    """Shows the leader's command and the follower's status in the Meshcat control panel.

    .. pydrake_system::

        name: MeshcatTeleopStatus
        input_ports:
        - velocity_command
        - target_velocity
        - track_status
        - target_distance_bearing

    Ports:

    * ``velocity_command``, ``target_velocity``: ``[v_mps, omega_radps]`` of the leader
      (:class:`MeshcatKeyboard`'s outputs).
    * ``track_status``: ``[status]`` (:class:`~follower.conventions.TrackStatus`) of the
      follower's tracker; unconnected: "not following".
    * ``target_distance_bearing``: ``[distance_m, bearing_rad]`` of the tracked target.

    Args:
        meshcat: Drake's ``Meshcat`` (``AddButton``, ``DeleteButton``).
        period_s: refresh period of the labels [s].

    Every ``period_s`` (a publish event; also on ``ForcedPublish``) the two lines of
    :func:`~follower.teleop.keyboard.leader_status_line` and
    :func:`~follower.teleop.keyboard.follower_status_line` and the simulated time
    (:func:`~follower.teleop.keyboard.sim_time_line`) are shown as the labels of three
    buttons at the bottom of the control panel (Meshcat has no text element; clicking them
    does nothing). Only the lines from the first that changed are re-sent (the time, the
    last line, changes at every refresh). The system has no state: what the page shows is
    kept as a display cache, like a visualizer's.
    """

    def __init__(self, meshcat, period_s: float = 0.2):
        super().__init__()
        if not (np.isfinite(period_s) and period_s > 0):
            raise ValueError(f"MeshcatTeleopStatus: period_s must be > 0, got {period_s}")
        self._meshcat = meshcat
        self._shown: list[str] = []
        self._velocity_command_input = self.DeclareVectorInputPort("velocity_command",
                                                                   VELOCITY_COMMAND_SIZE)
        self._target_velocity_input = self.DeclareVectorInputPort("target_velocity",
                                                                  VELOCITY_COMMAND_SIZE)
        self._track_status_input = self.DeclareVectorInputPort("track_status",
                                                               TRACK_STATUS_SIZE)
        self._target_distance_bearing_input = self.DeclareVectorInputPort(
            "target_distance_bearing", DISTANCE_BEARING_SIZE)
        self.DeclarePeriodicPublishEvent(period_sec=period_s, offset_sec=0.0,
                                         publish=self._publish)
        self.DeclareForcedPublishEvent(self._publish)

    def lines(self, context) -> list[str]:
        """The lines the page shows for ``context``."""
        command = self._velocity_command_input.Eval(context)
        target = self._target_velocity_input.Eval(context)
        status = (float(self._track_status_input.Eval(context)[0])
                  if self._track_status_input.HasValue(context) else None)
        distance_bearing = (self._target_distance_bearing_input.Eval(context)
                            if self._target_distance_bearing_input.HasValue(context) else None)
        return [leader_status_line(command, target),
                follower_status_line(status, distance_bearing),
                sim_time_line(context.get_time())]

    def _publish(self, context):
        lines = self.lines(context)
        if lines == self._shown:
            return EventStatus.DidNothing()
        # Buttons are listed in the order they were added: re-add every line from the first
        # that changed, so the lines keep their order.
        pairs = zip(self._shown, lines, strict=False)
        first = next((i for i, (old, new) in enumerate(pairs) if old != new),
                     min(len(self._shown), len(lines)))
        for line in self._shown[first:]:
            self._meshcat.DeleteButton(line, strict=False)
        for line in lines[first:]:
            self._meshcat.AddButton(line)
        self._shown = lines
        return EventStatus.Succeeded()
