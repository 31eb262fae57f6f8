"""``follower report DIR [--out DIR]``: the figures of a run, a sweep or a detector bench as
PNG and a ``report.md`` (no Jupyter needed); see :mod:`follower.analysis.report`."""

from pathlib import Path

from follower.analysis.report import write_report


def add_arguments(parser) -> None:
    parser.add_argument("source", type=Path,
                        help="a run folder (follower run --record), a sweep folder "
                             "(follower sweep --out) or a bench folder (bench-detectors --out)")
    parser.add_argument("--out", type=Path, default=None, metavar="DIR",
                        help="where to write the PNGs and report.md (default: SOURCE/report)")


def run(args) -> int:
    written = write_report(args.source, args.out)
    report = next(p for p in written if p.name == "report.md")
    print(f"wrote {report} and {len(written) - 1} figures")
    return 0
