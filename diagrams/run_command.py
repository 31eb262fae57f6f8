"""``follower run SCENE``: simulate a scene; record, replay, live Meshcat.

Loads and validates the scene and checks every output path first (exit 2, one line,
nothing written), builds the follow diagram (:mod:`diagrams.follow`), runs it with
:func:`follower.runner.simulate` and writes the run folder and the HTML replay
(:mod:`follower.run_output`). Ctrl-C keeps what ran so far (``meta.json`` says
``"completed": false``) and exits 130.
"""

import math
import shutil
import sys
import tempfile
from pathlib import Path

from diagrams.follow import build, frame_meshcat
from follower.errors import UserError
from follower.run_output import check_output_paths, write_html, write_run
from follower.runner import make_meshcat, simulate
from follower.scene import load_scene, scene_to_yaml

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
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def print_summary(name: str, result, stream=sys.stdout) -> None:
    m = result.metrics
    print(f"{name}: {result.sim_time_s:.1f} s simulated in {result.wall_time_s:.1f} s "
          f"({m['real_time_factor']:.1f}x real time)", file=stream)
    for key in SUMMARY_KEYS:
        if m.get(key) is not None:
            value = m[key]
            print(f"  {key}: {value:.4g}" if isinstance(value, float) else f"  {key}: {value}",
                  file=stream)


def run(args) -> int:
    scene = load_scene(args.scene)  # UserError on a bad scene: nothing written yet
    duration = scene.duration_s if args.duration is None else args.duration
    if not (math.isfinite(duration) and duration > 0):
        raise UserError(f"--duration: must be a positive number of seconds, got {duration}")
    if args.seed is not None:
        if args.seed < 0:
            raise UserError(f"--seed: must be >= 0, got {args.seed}")
        scene.seed = args.seed
    check_output_paths(args.record, args.html)
    meshcat = make_meshcat() if (args.meshcat or args.html) else None
    if args.meshcat:
        print(f"Meshcat: {meshcat.web_url()}", flush=True)
    # Generated textures live in a temporary folder: nothing is written next to the
    # recording until the run has produced something (the HTML replay embeds them).
    asset_dir = Path(tempfile.mkdtemp(prefix="follower-assets-"))
    try:
        follow = build(scene, asset_dir=asset_dir, meshcat=meshcat)
        meta = {"scene": str(args.scene), **follow.meta}

        def save(result):
            if args.record is not None:
                write_run(args.record, result, scene_yaml=scene_to_yaml(scene), meta=meta)
            if args.html is not None:
                write_html(args.html, meshcat)

        result = simulate(follow, duration_s=duration, record_html=args.html is not None,
                          progress=not args.quiet, on_interrupt=save,
                          on_initialized=(lambda: frame_meshcat(meshcat, scene))
                          if meshcat is not None else None)
        save(result)
    except KeyboardInterrupt:
        print("interrupted: kept the recording of what ran so far", file=sys.stderr)
        return 130
    finally:
        shutil.rmtree(asset_dir, ignore_errors=True)
    print_summary(scene.name, result)
    if args.record is not None:
        print(f"  recording: {args.record / 'recording.npz'}")
    if args.html is not None:
        print(f"  replay: {args.html}")
    if args.meshcat and sys.stdin.isatty():
        input("Meshcat is still serving; press Enter to quit. ")
    return 0
