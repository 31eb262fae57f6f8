"""The ``follower`` command line: every subcommand of :data:`SUBCOMMANDS` (``run``,
``sweep``, ``report``, ``compare``, ``teleop``, ``tune``, ``detect``, ``bench-detectors``,
``diagram``, ``import-trajectories``).

The command line is the application layer: it lives in ``diagrams/`` with the diagrams it
runs, and the library (``follower/``) never imports it. Each subcommand lives in its own
module exposing ``add_arguments(parser)`` and ``run(args) -> int``; this file only
dispatches. User errors (:class:`UserError`) print one line and exit 2; Ctrl-C exits 130.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from follower.errors import UserError, one_line

# subcommand -> (module, help). Modules are imported lazily so `follower --help` is instant.
SUBCOMMANDS = {
    "run": ("diagrams.run_command", "simulate a scene; record, replay, live Meshcat"),
    "diagram": ("diagrams.follow_graph", "draw the wired diagram of a scene as SVG"),
    "detect": ("diagrams.detect_command", "run a marker detector on image files"),
    "bench-detectors": ("diagrams.detector_bench", "the thesis's table 5.1 for each detector"),
    "import-trajectories": ("diagrams.import_trajectories",
                            "a follow scene from recorded pedestrian tracks (ETH/UCY)"),
    "teleop": ("diagrams.teleop", "drive the leader robot from the keyboard in Meshcat"),
    "sweep": ("diagrams.sweep", "many varied runs per scene and --set combination, on Ray"),
    "report": ("diagrams.report_command", "a run's, sweep's or bench's figures as PNG + report.md"),
    "compare": ("diagrams.compare_command", "sweep B against sweep A, paired run by run "
                "(same scene and variant seed)"),
    "tune": ("diagrams.tune", "critical gain and period of a PID loop by simulation; "
             "Ziegler-Nichols gains"),
}


class _QuietDeformableWarning(logging.Filter):
    """Drops Drake's warning that half-spaces do not take part in deformable contact (the
    ground is a half-space; nothing here is deformable)."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "deformable contact" not in record.getMessage()


def main(argv: list[str] | None = None) -> int:
    logging.getLogger("drake").addFilter(_QuietDeformableWarning())
    parser = argparse.ArgumentParser(prog="follower", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    argv = sys.argv[1:] if argv is None else argv
    wanted = argv[0] if argv and argv[0] in SUBCOMMANDS else None
    modules = {}
    for name, (module_name, help_text) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_text)
        if name == wanted or wanted is None and any(a in ("-h", "--help") for a in argv[1:]):
            modules[name] = importlib.import_module(module_name)
            modules[name].add_arguments(p)
    args = parser.parse_args(argv)
    try:
        return int(modules[args.command].run(args) or 0)
    except UserError as error:
        print(f"follower {args.command}: error: {one_line(str(error))}", file=sys.stderr)
        return UserError.exit_code
    except KeyboardInterrupt:
        print(f"follower {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
