"""``follower teleop [SCENE]``: drive the leader robot from the keyboard; the follower follows.

The thesis's first experiment (SPEC §5, fig. 5.1): a person drives the marker-carrying
leader robot from the keyboard while the robot follows it. This is the follow diagram
(:func:`diagrams.follow.build`) with the keyboard's stack as the leader's driver instead of
its script::

    Meshcat page keys -> MeshcatKeyboard -> velocity_command -> station.<leader>.velocity_command
    follower stack.{track_status, target_distance_bearing} -> MeshcatTeleopStatus -> page

Keys (:data:`follower.teleop.keyboard.KEY_BINDINGS`): up/W faster, down/S slower, left/A
turn left, right/D turn right, space stop, Q quit. The run is simulated in real time and
ends on Q (complete) or Ctrl-C (interrupted); either way the run folder and the replay are
written exactly like ``follower run --record/--html`` (:func:`diagrams.run_command.
simulate_and_write`). Bad input exits 2 with one line before Meshcat starts.
"""

import math
import sys
from dataclasses import asdict
from pathlib import Path

import numpy as np
from pydrake.systems.framework import DiagramBuilder

from diagrams.follow import FollowDiagram, build
from diagrams.follower_stack import Stack
from diagrams.run_command import print_outputs, print_summary, simulate_and_write
from follower.errors import UserError
from follower.run_output import check_output_paths
from follower.runner import make_meshcat
from follower.scene import load_scene
from follower.scene_spec import Scene
from follower.teleop.keyboard import KEY_BINDINGS, KeyAction, KeyboardTeleopParams
from follower.teleop.keyboard_system import MeshcatKeyboard, MeshcatTeleopStatus

DEFAULT_SCENE = Path(__file__).resolve().parents[1] / "scenes" / "leader_robot.yaml"
DEFAULT_MAX_DURATION_S = 600.0

ACTION_HELP = {KeyAction.FASTER: "faster", KeyAction.SLOWER: "slower",
               KeyAction.TURN_LEFT: "turn left", KeyAction.TURN_RIGHT: "turn right",
               KeyAction.STOP: "stop", KeyAction.QUIT: "quit (writes the outputs)"}


def teleop_params(scene: Scene) -> KeyboardTeleopParams:
    """The keyboard's steps (defaults) within the leader's limits: every robot's drive has
    the scene's ``robot.max_*`` limits (:func:`follower.world.world.diff_drive_params`)."""
    r = scene.robot
    return KeyboardTeleopParams(
        max_speed_mps=r.max_speed_mps, max_omega_radps=r.max_omega_radps,
        max_accel_mps2=r.max_accel_mps2, max_angular_accel_radps2=r.max_angular_accel_radps2,
        max_lateral_accel_mps2=r.max_lateral_accel_mps2)


def build_teleop_stack(scene: Scene, meshcat, params: KeyboardTeleopParams | None = None,
                       status_period_s: float = 0.2) -> Stack:
    """The leader's keyboard driver: a Diagram with inputs ``track_status`` and
    ``target_distance_bearing`` (the follower's, for the page) and outputs
    ``velocity_command`` and ``target_velocity`` ([m/s, rad/s]).

    ``meshcat`` is Drake's Meshcat (or a stand-in with its button methods, for tests).
    """
    params = params if params is not None else teleop_params(scene)
    builder = DiagramBuilder()
    keyboard = builder.AddNamedSystem("keyboard", MeshcatKeyboard(meshcat, params))
    status = builder.AddNamedSystem("teleop_status",
                                    MeshcatTeleopStatus(meshcat, period_s=status_period_s))
    for name in ("velocity_command", "target_velocity"):
        builder.Connect(keyboard.GetOutputPort(name), status.GetInputPort(name))
        builder.ExportOutput(keyboard.GetOutputPort(name), name)
    for name in ("track_status", "target_distance_bearing"):
        builder.ExportInput(status.GetInputPort(name), name)
    diagram = builder.Build()
    diagram.set_name(f"{scene.leader.name}_teleop_stack")
    return Stack(diagram=diagram)


def build_teleop(scene: Scene, *, asset_dir: Path, meshcat=None, buttons=None,
                 params: KeyboardTeleopParams | None = None) -> FollowDiagram:
    """The follow diagram with the keyboard driving the leader.

    Args:
        scene: a scene with a leader robot.
        asset_dir: folder for generated textures and meshes.
        meshcat: the live Meshcat (visualizer and, unless ``buttons`` is given, keys).
        buttons: where the keys are read and the status shown (default ``meshcat``).
        params: the keyboard's steps and limits (default :func:`teleop_params`).
    """
    if scene.leader is None:
        raise ValueError(f"scene {scene.name}: no leader robot to drive")
    buttons = meshcat if buttons is None else buttons
    if buttons is None:
        raise ValueError("build_teleop: needs a meshcat or buttons to read the keys from")
    params = params if params is not None else teleop_params(scene)
    follow = build(scene, asset_dir=asset_dir, meshcat=meshcat,
                   leader_stack=build_teleop_stack(scene, buttons, params))
    follow.meta["teleop"] = {"driver": "keyboard", **asdict(params)}
    follow.diagram.set_name(f"teleop_{scene.name}")
    return follow


def frame_teleop(meshcat, scene: Scene, ahead_m: float = 2.5, back_m: float = 3.0,
                 height_m: float = 3.0) -> None:
    """Hides the grid and looks over the robot's shoulder at the ground ahead of the leader,
    where it will be driven (the user can orbit and zoom from there)."""
    yaw = math.radians(scene.robot.start_yaw_deg)
    forward = np.array([math.cos(yaw), math.sin(yaw)])
    target = np.asarray(scene.leader.start_xy_m, dtype=float) + ahead_m * forward
    camera = np.asarray(scene.robot.start_xy_m, dtype=float) - back_m * forward
    meshcat.SetProperty("/Grid", "visible", False)
    meshcat.SetCameraPose(camera_in_world=[*camera, height_m], target_in_world=[*target, 0.0])


def add_arguments(parser) -> None:
    parser.add_argument("scene", type=Path, nargs="?", default=DEFAULT_SCENE,
                        help="scene YAML file with a leader robot (default: "
                             "scenes/leader_robot.yaml)")
    parser.add_argument("--record", type=Path, default=None, metavar="DIR",
                        help="write recording.npz, metrics.json, meta.json, scene.yaml here")
    parser.add_argument("--html", type=Path, default=None, metavar="FILE",
                        help="write a self-contained Meshcat replay (HTML)")
    parser.add_argument("--duration", type=float, default=DEFAULT_MAX_DURATION_S,
                        metavar="S", help="longest simulated time [s] (Q ends earlier; "
                                          f"default {DEFAULT_MAX_DURATION_S:g})")


def controls_help() -> str:
    """The keys, one line per action."""
    keys: dict[KeyAction, list[str]] = {}
    for binding in KEY_BINDINGS:
        keys.setdefault(binding.action, []).append(binding.label.split("[")[1].rstrip("]"))
    return "\n".join(f"  {' / '.join(k):<22} {ACTION_HELP[a]}" for a, k in keys.items())


def run(args) -> int:
    scene = load_scene(args.scene)  # UserError on a bad scene: nothing written yet
    if scene.leader is None:
        raise UserError(f"{args.scene}: the scene has no leader robot to drive (leader:)")
    if not (math.isfinite(args.duration) and args.duration > 0):
        raise UserError(f"--duration: must be a positive number of seconds, got "
                        f"{args.duration}")
    check_output_paths(args.record, args.html)
    meshcat = make_meshcat()
    print(f"Meshcat: {meshcat.web_url()}", flush=True)
    print("Open it in a browser, click into the page (Open Controls lists the keys and the "
          "status), and drive the leader:\n" + controls_help(), flush=True)
    built = []

    def build_sim(asset_dir):
        built.append(build_teleop(scene, asset_dir=asset_dir, meshcat=meshcat))
        return built[-1]

    def on_initialized():
        frame_teleop(meshcat, scene)
        if args.html is not None:
            # simulate() records the replay without updating the live view (right for
            # `follower run --html`); the person driving needs both. Meshcat keeps the
            # frames recorded so far and only turns the live updates back on.
            built[-1].visualizer.StartRecording(True)

    result = simulate_and_write(
        scene, args.scene, build_sim, duration_s=args.duration, record=args.record,
        html=args.html, meshcat=meshcat, realtime_rate=1.0, on_initialized=on_initialized)
    if result is None:
        return 130
    if result.sim_time_s < args.duration - 1e-6:
        print(f"quit at {result.sim_time_s:.2f} s", file=sys.stderr)
    print_summary(scene.name, result)
    print_outputs(args.record, args.html)
    return 0
