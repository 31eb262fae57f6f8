"""Keyboard teleoperation of the leader robot (pure logic, no pydrake).

A person drives the marker-carrying leader from the keyboard (SPEC §5, fig. 5.1). Keys set
a *target* body velocity in steps; the *command* follows the target within the leader's
limits::

    faster (up arrow, W):      n_v += 1          v* = clip(n_v dv, -v_rev, v_max)
    slower (down arrow, S):    n_v -= 1
    turn left (left, A):       n_w += 1          w* = clip(n_w dw, -w_max, w_max)
    turn right (right, D):     n_w -= 1
    stop (space):              n_v = n_w = 0     (wins over every other key of the poll)
    quit (Q):                  ends the run

and every period ``T``, with the acceleration limits ``a_max``, ``alpha_max`` and the grip
limit ``|v w| <= a_lat``::

    v_k = v_{k-1} + clip(v* - v_{k-1}, -a_max T, a_max T)
    w_k = w_{k-1} + clip(w*_lat - w_{k-1}, -alpha_max T, alpha_max T),
          w*_lat = clip(w*, -min(w_max, a_lat / |v_k|), +min(w_max, a_lat / |v_k|))

The targets are kept as whole step counts ``(n_v, n_w)`` so that pressing faster then slower
returns exactly to 0. Keys arrive as click counts per key (Drake's Meshcat buttons bound to
key codes, :mod:`follower.teleop.keyboard_system`); :func:`presses_since` turns two polls of
the counts into key presses. Within one poll the order of presses is unknown, so the rule
above depends only on how many times each key was pressed: given the same counts at the
same polls, the commands are the same.
"""

import enum
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from follower.conventions import TrackStatus


class KeyAction(enum.IntEnum):
    """What a key does."""

    FASTER = 0
    SLOWER = 1
    TURN_LEFT = 2
    TURN_RIGHT = 3
    STOP = 4
    QUIT = 5


@dataclass(frozen=True)
class KeyBinding:
    """One key: the button label shown on the page, the JavaScript ``KeyboardEvent.code``
    that clicks it, and its action."""

    label: str
    keycode: str
    action: KeyAction


KEY_BINDINGS: tuple[KeyBinding, ...] = (
    KeyBinding("faster [up arrow]", "ArrowUp", KeyAction.FASTER),
    KeyBinding("faster [W]", "KeyW", KeyAction.FASTER),
    KeyBinding("slower [down arrow]", "ArrowDown", KeyAction.SLOWER),
    KeyBinding("slower [S]", "KeyS", KeyAction.SLOWER),
    KeyBinding("turn left [left arrow]", "ArrowLeft", KeyAction.TURN_LEFT),
    KeyBinding("turn left [A]", "KeyA", KeyAction.TURN_LEFT),
    KeyBinding("turn right [right arrow]", "ArrowRight", KeyAction.TURN_RIGHT),
    KeyBinding("turn right [D]", "KeyD", KeyAction.TURN_RIGHT),
    KeyBinding("stop [space]", "Space", KeyAction.STOP),
    KeyBinding("quit [Q]", "KeyQ", KeyAction.QUIT),
)
"""Every key, in the order the page lists them (arrows and W/A/S/D; H is taken: it hides
Meshcat's control panel)."""


@dataclass(kw_only=True)
class KeyboardTeleopParams:
    """Steps and limits of keyboard teleoperation.

    Attributes:
        speed_step_mps: change of the target forward speed per faster/slower press [m/s].
        turn_step_radps: change of the target turn rate per turn press [rad/s].
        max_speed_mps: top forward speed v_max (the leader's drive limit).
        max_reverse_speed_mps: top backward speed v_rev (slower below 0 reverses).
        max_omega_radps: top turn rate w_max.
        max_accel_mps2: forward acceleration limit a_max.
        max_angular_accel_radps2: angular acceleration limit alpha_max.
        max_lateral_accel_mps2: grip limit a_lat on |v w|.
        period_s: poll and update period T [s].
    """

    speed_step_mps: float = 0.25
    turn_step_radps: float = 0.25
    max_speed_mps: float = 2.5
    max_reverse_speed_mps: float = 0.5
    max_omega_radps: float = 3.0
    max_accel_mps2: float = 1.5
    max_angular_accel_radps2: float = 6.0
    max_lateral_accel_mps2: float = 3.0
    period_s: float = 0.05

    def validate(self) -> None:
        for name in ("speed_step_mps", "turn_step_radps", "max_speed_mps", "max_omega_radps",
                     "max_accel_mps2", "max_angular_accel_radps2", "max_lateral_accel_mps2",
                     "period_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"KeyboardTeleopParams.{name} must be > 0, got {value}")
        if not (math.isfinite(self.max_reverse_speed_mps) and self.max_reverse_speed_mps >= 0):
            raise ValueError("KeyboardTeleopParams.max_reverse_speed_mps must be >= 0, got "
                             f"{self.max_reverse_speed_mps}")

    def step_limits(self) -> tuple[tuple[int, int], tuple[int, int]]:
        """The ranges of the step counts ``(n_v, n_w)``: the last step may be partial."""
        n_fwd = math.ceil(self.max_speed_mps / self.speed_step_mps - 1e-9)
        n_rev = math.ceil(self.max_reverse_speed_mps / self.speed_step_mps - 1e-9)
        n_turn = math.ceil(self.max_omega_radps / self.turn_step_radps - 1e-9)
        return (-n_rev, n_fwd), (-n_turn, n_turn)


def presses_since(clicks: Sequence[int], previous: Sequence[int],
                  bindings: Sequence[KeyBinding] = KEY_BINDINGS) -> dict[KeyAction, int]:
    """Presses per action between two polls of the click counts (one count per binding).

    A count that went down (the button was re-added, so Meshcat reset it) counts as no press.
    """
    presses = dict.fromkeys(KeyAction, 0)
    for binding, now, before in zip(bindings, clicks, previous, strict=True):
        presses[binding.action] += max(0, int(now) - int(before))
    return presses


def apply_presses(steps: Sequence[int], presses: Mapping[KeyAction, int],
                  params: KeyboardTeleopParams) -> tuple[int, int]:
    """The new step counts ``(n_v, n_w)`` after one poll's presses (stop wins)."""
    if presses.get(KeyAction.STOP, 0) > 0:
        return 0, 0
    (v_lo, v_hi), (w_lo, w_hi) = params.step_limits()
    n_v = int(steps[0]) + presses.get(KeyAction.FASTER, 0) - presses.get(KeyAction.SLOWER, 0)
    n_w = (int(steps[1]) + presses.get(KeyAction.TURN_LEFT, 0)
           - presses.get(KeyAction.TURN_RIGHT, 0))
    return int(np.clip(n_v, v_lo, v_hi)), int(np.clip(n_w, w_lo, w_hi))


def target_velocity(steps: Sequence[int], params: KeyboardTeleopParams) -> np.ndarray:
    """``[v*, w*]`` of the step counts, within the speed limits [m/s, rad/s]."""
    v = np.clip(steps[0] * params.speed_step_mps, -params.max_reverse_speed_mps,
                params.max_speed_mps)
    w = np.clip(steps[1] * params.turn_step_radps, -params.max_omega_radps,
                params.max_omega_radps)
    return np.array([v, w], dtype=float)


def ramp_command(target: Sequence[float], previous: Sequence[float],
                 params: KeyboardTeleopParams) -> np.ndarray:
    """The next command ``[v_k, w_k]``: ``previous`` moved towards ``target`` within the
    acceleration limits, the turn rate within the grip limit at the new speed."""
    T = params.period_s
    v = _toward(float(previous[0]), float(target[0]), params.max_accel_mps2 * T)
    w_cap = params.max_omega_radps
    if abs(v) > 1e-9:
        w_cap = min(w_cap, params.max_lateral_accel_mps2 / abs(v))
    w_target = float(np.clip(target[1], -w_cap, w_cap))
    w = _toward(float(previous[1]), w_target, params.max_angular_accel_radps2 * T)
    return np.array([v, w], dtype=float)


def _toward(value: float, goal: float, max_step: float) -> float:
    """``value`` moved towards ``goal`` by at most ``max_step``; exactly ``goal`` once
    within reach (so a stop is exactly 0)."""
    if abs(goal - value) <= max_step:
        return goal
    return value + math.copysign(max_step, goal - value)


def quit_pressed(presses: Mapping[KeyAction, int]) -> bool:
    return presses.get(KeyAction.QUIT, 0) > 0


STATUS_WORDS = {TrackStatus.WAITING: "waiting", TrackStatus.TRACKING: "tracking",
                TrackStatus.COASTING: "coasting", TrackStatus.LOST: "lost"}


def leader_status_line(command: Sequence[float], target: Sequence[float]) -> str:
    """The page's line for the leader: its commanded speed and turn rate (and the target
    the keys set, while the command is still ramping towards it)."""
    line = f"leader: {command[0]:+.2f} m/s, {command[1]:+.2f} rad/s"
    if abs(command[0] - target[0]) > 5e-3 or abs(command[1] - target[1]) > 5e-3:
        line += f" (set {target[0]:+.2f}, {target[1]:+.2f})"
    return line


def follower_status_line(status: float | None, distance_bearing: Sequence[float] | None) -> str:
    """The page's line for the follower: track status, distance [m] and bearing [deg] of
    the tracked target (as the robot estimates them); ``None``: no follower."""
    if status is None:
        return "follower: not following"
    try:
        word = STATUS_WORDS[TrackStatus(int(round(float(status))))]
    except ValueError:
        word = f"status {status}"
    if word == "waiting" or distance_bearing is None \
            or not np.all(np.isfinite(distance_bearing)):
        return f"follower: {word}"
    d, phi = float(distance_bearing[0]), float(distance_bearing[1])
    return f"follower: {word}, {d:.2f} m, {math.degrees(phi):+.0f} deg"


def sim_time_line(time_s: float) -> str:
    """The page's last line: the simulated time [s], so that whoever drives can see how far
    the simulation runs behind the wall clock (a test times its phases by it)."""
    return f"sim time: {time_s:.1f} s"
