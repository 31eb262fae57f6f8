"""``follower diagram SCENE --out FILE.svg``: the wired follow diagram as a picture.

Uses Drake's ``GetGraphvizString`` and Graphviz's ``dot`` program (Debian/Ubuntu: ``apt
install graphviz``). Without ``dot`` the Graphviz source is written next to the requested file
(``FILE.dot``) and the command says how to render it.
"""

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from follower.errors import UserError
from follower.recording import write_text_atomic
from follower.scene import load_scene

FORMATS = {".svg": "svg", ".png": "png", ".pdf": "pdf", ".dot": None}


def graphviz_source(scene_path: Path, max_depth: int = 1) -> str:
    """The Graphviz text of the follow diagram of a scene."""
    from diagrams.follow import build

    scene = load_scene(scene_path)
    with tempfile.TemporaryDirectory(prefix="follower-assets-") as assets:
        follow = build(scene, asset_dir=Path(assets))
        return follow.diagram.GetGraphvizString(max_depth=max_depth)


def add_arguments(parser) -> None:
    parser.add_argument("scene", type=Path, help="scene YAML file")
    parser.add_argument("--out", type=Path, required=True, metavar="FILE",
                        help="output picture: .svg (default format), .png, .pdf or .dot")
    parser.add_argument("--depth", type=int, default=1,
                        help="how many levels of nested diagrams to expand (default 1)")


def run(args) -> int:
    suffix = args.out.suffix.lower()
    if suffix not in FORMATS:
        raise UserError(f"--out: unsupported picture type {suffix!r}; use .svg, .png, .pdf, .dot")
    source = graphviz_source(args.scene, max_depth=args.depth)
    if FORMATS[suffix] is None:
        write_text_atomic(args.out, source)
        print(f"wrote {args.out}")
        return 0
    dot = shutil.which("dot")
    if dot is None:  # not the user's input at fault: exit 1, and say what was written
        fallback = args.out.with_suffix(".dot")
        write_text_atomic(fallback, source)
        print(f"follower diagram: Graphviz 'dot' not found (apt install graphviz); wrote "
              f"{fallback} instead: dot -T{FORMATS[suffix]} {fallback} -o {args.out}",
              file=sys.stderr)
        return 1
    args.out.parent.mkdir(parents=True, exist_ok=True)
    result = subprocess.run([dot, f"-T{FORMATS[suffix]}", "-o", str(args.out)], input=source,
                            text=True, capture_output=True, check=False)
    if result.returncode != 0:
        raise UserError(f"dot failed: {result.stderr.strip().splitlines()[-1:]}")
    print(f"wrote {args.out}")
    return 0
