"""``follower run SCENE``: simulate a scene; record, replay, live Meshcat.

Loads and validates the scene and checks every output path first (exit 2, one line,
nothing written), builds the follow diagram (:mod:`diagrams.follow`), runs it with
:func:`follower.runner.simulate` and writes the run folder and the HTML replay
(:mod:`follower.run_output`). Ctrl-C, SIGTERM and SIGHUP keep what ran so far
(``meta.json`` says ``"completed": false``), remove the temporary folders and exit 128 +
the signal (130, 143, 129); a second run into a ``--record`` folder in use exits 2
(:func:`follower.run_output.lock_record_dir`).
"""

import shutil
import signal
import sys
import tempfile
from pathlib import Path

from diagrams.follow import build, frame_meshcat
from follower.errors import UserError
from follower.interrupts import signals_interrupt
from follower.run_output import (
    check_output_paths,
    check_writable_file,
    lock_record_dir,
    write_html,
    write_run,
)
from follower.runner import make_meshcat, simulate
from follower.scene import SCENE_RANGES, load_scene, scene_to_yaml

SUMMARY_KEYS = ("mean_distance_m", "rmse_distance_m", "mean_bearing_rad",
                "mean_abs_bearing_rad", "mean_estimate_error_m", "target_visible_fraction",
                "losses", "max_loss_s", "reacquired", "odometry_error_m", "min_clearance_m",
                "collisions")


def add_arguments(parser) -> None:
    parser.add_argument("scene", type=Path, help="scene YAML file")
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated time [s] (default: the scene's duration_s)")
    parser.add_argument("--seed", type=int, default=None,
                        help="seed of every random draw (default: the scene's seed)")
    parser.add_argument("--record", type=Path, default=None, metavar="DIR",
                        help="write recording.npz, metrics.json, meta.json, scene.yaml here")
    parser.add_argument("--html", type=Path, default=None, metavar="FILE",
                        help="write a self-contained Meshcat replay (HTML)")
    parser.add_argument("--meshcat", action="store_true",
                        help="live Meshcat view on localhost (prints the URL)")
    parser.add_argument("--video", type=Path, default=None, metavar="FILE.mp4",
                        help="write what the robot's camera saw, detection drawn (MP4)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def print_summary(name: str, result, stream=None) -> None:
    stream = sys.stdout if stream is None else stream  # bound at call time, not import
    m = result.metrics
    print(f"{name}: {result.sim_time_s:.1f} s simulated in {result.wall_time_s:.1f} s "
          f"({m['real_time_factor']:.1f}x real time)", file=stream)
    for key in SUMMARY_KEYS:
        if m.get(key) is not None:
            value = m[key]
            print(f"  {key}: {value:.4g}" if isinstance(value, float) else f"  {key}: {value}",
                  file=stream)


def print_outputs(record: Path | None, html: Path | None, stream=None) -> None:
    """Where the run folder's recording and the replay were written."""
    stream = sys.stdout if stream is None else stream
    if record is not None:
        print(f"  recording: {record / 'recording.npz'}", file=stream)
    if html is not None:
        print(f"  replay: {html}", file=stream)


def simulate_and_write(scene, scene_path: Path, build_sim, *, duration_s: float,
                       record: Path | None, html: Path | None, meshcat=None,
                       **simulate_args):
    """Builds, simulates and writes a run the way ``follower run`` does (``teleop`` too).

    Args:
        scene: the loaded scene (copied into the run folder as ``scene.yaml``).
        scene_path: its file (``meta.json``'s ``scene``).
        build_sim: ``build_sim(asset_dir)`` -> the :class:`~follower.runner.Simulation`;
            generated textures go to a temporary ``asset_dir``, removed afterwards (the
            HTML replay embeds them), so nothing is written before the run has produced
            something.
        duration_s: simulated time [s].
        record: the run folder (:func:`~follower.run_output.write_run`), or None.
        html: the replay (:func:`~follower.run_output.write_html`), or None.
        meshcat: the Meshcat the diagram's visualizer publishes to (for ``html``; framed on
            the scene when the run starts unless ``simulate_args`` has ``on_initialized``).
        simulate_args: more arguments of :func:`~follower.runner.simulate`.

    Returns:
        the result, or None if Ctrl-C interrupted the run (what ran so far is written,
        ``meta.json`` says ``"completed": false``).

    Raises:
        SystemExit: 128 + the signal after SIGTERM or SIGHUP (143, 129), once what ran is
            written (:mod:`follower.interrupts`: a signal interrupts the simulation like
            Ctrl-C; during the build it waits for the first step; while the outputs are
            written it waits for them).
        UserError: the ``record`` folder is in use by another run (nothing written).
    """
    with signals_interrupt() as signals, lock_record_dir(record):
        result = _simulate_and_write(scene, scene_path, build_sim, duration_s=duration_s,
                                     record=record, html=html, meshcat=meshcat,
                                     **simulate_args)
    if signals.received not in (None, signal.SIGINT):
        raise SystemExit(signals.exit_code)
    return None if signals.received is not None else result


def _simulate_and_write(scene, scene_path: Path, build_sim, *, duration_s: float,
                        record: Path | None, html: Path | None, meshcat=None,
                        **simulate_args):
    asset_dir = Path(tempfile.mkdtemp(prefix="follower-assets-"))
    if meshcat is not None:
        simulate_args.setdefault("on_initialized", lambda: frame_meshcat(meshcat, scene))
    try:
        sim = build_sim(asset_dir)
        meta = {"scene": str(scene_path), **sim.meta}

        def save(result):
            if record is not None:
                write_run(record, result, scene_yaml=scene_to_yaml(scene), meta=meta)
            if html is not None:
                write_html(html, meshcat)

        result = simulate(sim, duration_s=duration_s, record_html=html is not None,
                          on_interrupt=save, **simulate_args)
        save(result)
    except KeyboardInterrupt:
        print("interrupted: kept the recording of what ran so far", file=sys.stderr)
        return None
    finally:
        shutil.rmtree(asset_dir, ignore_errors=True)
    return result


def _check_video(path: Path | None, scene) -> Path | None:
    """``--video``: an .mp4 file in a writable folder, for a robot that follows (UserError)."""
    if path is None:
        return None
    check_writable_file(path, "--video", (".mp4",))
    if not scene.follows():
        raise UserError(f"--video: the robot of scene {scene.name} does not follow (it drives "
                        "a script): there is no detector to watch")
    return path


def run(args) -> int:
    scene = load_scene(args.scene)  # UserError on a bad scene: nothing written yet
    duration = scene.duration_s if args.duration is None else args.duration
    if not SCENE_RANGES["duration_s"].contains(duration):
        raise UserError(f"--duration: must be a number of seconds "
                        f"{SCENE_RANGES['duration_s']}, got {duration}")
    if args.seed is not None:
        if args.seed < 0:
            raise UserError(f"--seed: must be >= 0, got {args.seed}")
        scene.seed = args.seed
    check_output_paths(args.record, args.html)
    video = _check_video(args.video, scene)
    meshcat = make_meshcat() if (args.meshcat or args.html) else None
    if args.meshcat:
        print(f"Meshcat: {meshcat.web_url()}", flush=True)
    built = []  # the diagram, to close its video

    def build_sim(asset_dir):
        built.append(build(scene, asset_dir=asset_dir, meshcat=meshcat, video_path=video))
        return built[-1]

    try:
        result = simulate_and_write(scene, args.scene, build_sim, duration_s=duration,
                                    record=args.record, html=args.html, meshcat=meshcat,
                                    progress=not args.quiet, live_view=args.meshcat)
    finally:
        frames = built[0].diagram.GetSubsystemByName("robot_eye_video").close() \
            if video is not None and built else 0
    if result is None:
        return 130
    print_summary(scene.name, result)
    print_outputs(args.record, args.html)
    if video is not None:
        print(f"  video: {video} ({frames} frames)")
    if args.meshcat and sys.stdin.isatty():
        input("Meshcat is still serving; press Enter to quit. ")
    return 0
