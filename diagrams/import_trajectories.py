"""``follower import-trajectories FILE --target ID``: a follow scene from recorded tracks.

Reads a pedestrian track file (ETH/UCY: ``frame id x y`` per line, :mod:`follower.trajectories`),
makes pedestrian ``ID`` the target and the pedestrians around it passers-by, all on timed
paths, and writes the scene (``--out``, else standard output). Every problem with the file
or the arguments exits 2 with one line naming the file and line, and writes nothing.
"""

import math
import sys
from pathlib import Path

from follower.errors import UserError
from follower.recording import write_text_atomic
from follower.scene import Scene, load_scene_text
from follower.trajectories import (
    ETH_UCY_FRAME_PERIOD_S,
    parse_others,
    read_eth_ucy,
    scene_from_tracks,
)


def add_arguments(parser) -> None:
    parser.add_argument("file", type=Path, help="pedestrian track file")
    parser.add_argument("--format", choices=["eth-ucy"], default="eth-ucy",
                        help="file format: eth-ucy = whitespace-separated 'frame id x y' "
                             "(extra columns ignored)")
    parser.add_argument("--target", type=int, required=True, metavar="ID",
                        help="id of the pedestrian the robot follows")
    parser.add_argument("--frame-period", type=float, default=ETH_UCY_FRAME_PERIOD_S,
                        metavar="S", help="seconds per frame number (default "
                        f"{ETH_UCY_FRAME_PERIOD_S:g}: 25 fps, the files keep every 10th)")
    parser.add_argument("--others", default="all", metavar="all|none|N",
                        help="passers-by: everyone present during the target's track "
                             "(all, default), none, or the N who come closest to it")
    parser.add_argument("--out", type=Path, default=None, metavar="SCENE.yaml",
                        help="scene file to write (default: standard output)")


def scene_yaml(scene: Scene, source: Path) -> str:
    """The scene as compact YAML (fields at their defaults left out), checked to load back
    into the same scene with :func:`follower.scene.load_scene_text`."""
    from pydrake.common.yaml import yaml_dump_typed

    text = (f"# Imported by `follower import-trajectories` from {source.name}.\n"
            + yaml_dump_typed(scene, defaults=Scene()))
    loaded = load_scene_text(text, filename="<imported scene>")
    if loaded != scene:  # a bug here, not a problem with the user's file
        raise RuntimeError("the imported scene does not load back into itself")
    return text


def run(args) -> int:
    others = parse_others(args.others)
    if not (math.isfinite(args.frame_period) and args.frame_period > 0):
        raise UserError(f"--frame-period: must be a positive number of seconds, "
                        f"got {args.frame_period}")
    if args.out is not None and args.out.is_dir():
        raise UserError(f"--out: {args.out} is a folder; give a scene file name")
    try:
        text = args.file.read_text()
    except (OSError, UnicodeDecodeError) as error:
        reason = getattr(error, "strerror", None) or str(error)
        raise UserError(f"{args.file}: cannot read track file: {reason}") from None
    tracks = read_eth_ucy(text, filename=str(args.file))
    scene, notes = scene_from_tracks(tracks, target_id=args.target,
                                     frame_period_s=args.frame_period, others=others,
                                     filename=str(args.file),
                                     name=f"{args.file.stem}_ped{args.target}")
    out_text = scene_yaml(scene, args.file)
    for note in notes:
        print(f"follower import-trajectories: {note}", file=sys.stderr)
    if args.out is None:
        sys.stdout.write(out_text)
    else:
        try:
            write_text_atomic(args.out, out_text)
        except OSError as error:
            raise UserError(f"--out: cannot write {args.out}: {error.strerror}") from None
    print(f"follower import-trajectories: target ped_{args.target} "
          f"({len(scene.target.path.samples_txy)} samples), {len(scene.passers_by)} passers-by, "
          f"{scene.duration_s:g} s -> {args.out or 'standard output'}", file=sys.stderr)
    return 0
