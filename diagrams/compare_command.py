"""``follower compare A B [--metric M]... [--a-set KEY=VALUE]... [--b-set KEY=VALUE]...
[--out FILE.md]``: sweep B against sweep A, run by run (the same scene and variant seed);
see :mod:`follower.analysis.compare`."""

from pathlib import Path

from follower.analysis.compare import DEFAULT_METRICS, compare_runs, comparison_markdown, select
from follower.errors import UserError
from follower.recording import write_text_atomic
from follower.sweep.table import parse_cell


def add_arguments(parser) -> None:
    parser.add_argument("a", type=Path, help="the sweep folder to compare against "
                        "(follower sweep --out)")
    parser.add_argument("b", type=Path, help="the sweep folder of the change")
    parser.add_argument("--metric", action="append", default=None, metavar="M",
                        help="a metrics.json key; repeat for several (default: "
                             + ", ".join(DEFAULT_METRICS) + ")")
    for side in ("a", "b"):
        parser.add_argument(f"--{side}-set", action="append", default=[],
                            metavar="KEY=VALUE",
                            help=f"the --set combination of sweep {side.upper()} to use, "
                                 "when it has several (repeat for several keys)")
    parser.add_argument("--out", type=Path, default=None, metavar="FILE.md",
                        help="also write the tables to this markdown file")


def _selection(items: list[str], option: str) -> dict:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise UserError(f"{option}: expected KEY=VALUE, got {item!r}")
        out[key] = parse_cell(value)
    return out


def _runs(path: Path, items: list[str], option: str) -> dict:
    from follower.analysis.sweep_plots import is_sweep_dir, load_sweep

    if not is_sweep_dir(path) or not (path / "runs.csv").is_file():
        raise UserError(f"{path}: not a sweep folder (no runs.csv; see follower sweep --out)")
    sweep = load_sweep(path)
    return select(sweep.runs, sweep.set_keys, _selection(items, option), str(path),
                  f"{option} KEY=VALUE")


def run(args) -> int:
    a = _runs(args.a, args.a_set, "--a-set")
    b = _runs(args.b, args.b_set, "--b-set")
    if args.metric:
        known = {k for runs in (a, b) for run in runs.values() for k in run}
        for metric in args.metric:
            if metric not in known:
                raise UserError(f"--metric: {metric!r} is a column of neither {args.a} nor "
                                f"{args.b} (see metrics.json)")
    result = compare_runs(a, b, args.metric or DEFAULT_METRICS)
    if not result:
        raise UserError(f"{args.b}: no run pairs up with {args.a} (no scene and variant seed "
                        "in both)")
    text = comparison_markdown(result, label_a=args.a.name or str(args.a),
                               label_b=args.b.name or str(args.b))
    print(text)
    if args.out is not None:
        write_text_atomic(args.out, text + "\n")
    return 0
