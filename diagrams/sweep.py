"""``follower sweep SCENE.yaml...``: N varied runs per scene and ``--set`` combination, as
Ray tasks (a local Ray by default, a running cluster with ``--address``).

For every scene, every combination of the ``--set`` values (:mod:`follower.sweep.overrides`)
and every variant seed ``S, S+1, ..., S+N-1``, the driver draws the variant
(:func:`follower.variation.draw_variant`, after the overrides), writes it to
``DIR/runs/<id>/scene.yaml`` and runs it in a task; the task writes the run's
``metrics.json`` (and with ``--record`` its recording) beside it and returns the metrics.
``DIR/runs.csv``, ``DIR/summary.json`` and ``DIR/summary.md`` (:mod:`follower.sweep.table`)
are rewritten as runs finish, so Ctrl-C keeps every finished row (SIGTERM and SIGHUP
alike, exit 128 + the signal; one the sweep was started ignoring, as under ``nohup``,
stays ignored).

* Resumable: a run whose ``row.json`` exists is not run again; rerunning the same command on
  the same DIR runs only what is missing (another command on that DIR is refused);
  ``--retry-failed`` runs the failed ones again too.
* Fault-tolerant: a run that raises, or whose worker dies, becomes a row with ``error``
  set; the sweep goes on.
* Bad arguments exit 2 with one line before any work starts.

Ray binds all interfaces and talks to itself over the machine's network address by
design; on shared machines run sweeps (and the tests) in a loopback-only network namespace
(DESIGN.md, Ray); on your own machine Ray's defaults are fine.
"""

import json
import math
import sys
import tempfile
import time
import traceback
from pathlib import Path

import yaml

from follower.errors import UserError
from follower.interrupts import interruptible, signals_interrupt
from follower.recording import write_text_atomic
from follower.scene import load_scene, load_scene_text, scene_to_yaml
from follower.sweep.overrides import apply_overrides, combinations, parse_set
from follower.sweep.table import write_runs_csv, write_summary
from follower.variation import draw_variant

SPEC_FILE = "sweep.json"


def add_arguments(parser) -> None:
    parser.add_argument("scenes", type=Path, nargs="+", metavar="SCENE.yaml")
    parser.add_argument("--runs", type=int, default=10, help="variants per scene and "
                        "combination (default 10)")
    parser.add_argument("--seed", type=int, default=0,
                        help="first variant seed; run k uses seed S + k (default 0)")
    parser.add_argument("--set", dest="sets", action="append", default=[],
                        metavar="KEY=V1,V2,...", help="a dotted scene path and its values; "
                        "repeat for a grid (e.g. follow.controller.distance_pid.kp=0.8,1.0)")
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated time of each run [s] (default: each scene's)")
    parser.add_argument("--workers", type=int, default=2,
                        help="CPUs of the local Ray (default 2; ignored with --address)")
    parser.add_argument("--address", default=None,
                        help="a running Ray cluster (e.g. 127.0.0.1:6379 or 'auto')")
    parser.add_argument("--out", type=Path, default=Path("out/sweep"), metavar="DIR",
                        help="sweep folder (default out/sweep)")
    parser.add_argument("--record", action="store_true",
                        help="keep each run's recording.npz and meta.json")
    parser.add_argument("--retry-failed", action="store_true",
                        help="run again the runs whose row has an error (a crashed worker)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


# ---------------------------------------------------------------------------------------
# The task (runs in a Ray worker).


def run_variant(scene_yaml: str, run_dir: str, duration_s: float, record: bool) -> dict:
    """Runs one variant; writes its metrics.json (and recording); returns the metrics."""
    from diagrams.follow import build
    from follower.run_output import write_run
    from follower.runner import simulate

    run_dir = Path(run_dir)
    scene = load_scene_text(scene_yaml, filename=str(run_dir / "scene.yaml"))
    with tempfile.TemporaryDirectory(prefix="follower-assets-") as assets:
        follow = build(scene, asset_dir=Path(assets))
        result = simulate(follow, duration_s=duration_s)
    if record:
        write_run(run_dir, result, scene_yaml=scene_yaml,
                  meta={"scene": str(run_dir / "scene.yaml"), **follow.meta})
    else:
        write_text_atomic(run_dir / "metrics.json",
                          json.dumps(result.metrics, indent=2, sort_keys=True) + "\n")
    return result.metrics


# ---------------------------------------------------------------------------------------
# Planning: every run's id, variant and row, before anything runs.


def plan(args) -> tuple[list[dict], list[str]]:
    """The runs of the command (id, scene name, seed, --set values, variant YAML or the
    error drawing it gave), and the --set keys. Raises UserError on bad arguments."""
    if args.runs < 1:
        raise UserError(f"--runs: must be >= 1, got {args.runs}")
    if args.seed < 0:
        raise UserError(f"--seed: must be >= 0, got {args.seed}")
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise UserError(f"--duration: must be a positive number of seconds, got {args.duration}")
    if args.address is None and args.workers < 1:
        raise UserError(f"--workers: must be >= 1, got {args.workers}")
    sets = [parse_set(option) for option in args.sets]
    combos = combinations(sets)
    set_keys = [key for key, _ in sets]
    runs = []
    names = set()
    for path in args.scenes:
        base = load_scene(path)
        if base.name in names:
            raise UserError(f"{path}: a second scene named {base.name!r} in one sweep")
        names.add(base.name)
        data = yaml.safe_load(scene_to_yaml(base))
        for c, combo in enumerate(combos):
            try:
                scene = load_scene_text(yaml.safe_dump(apply_overrides(data, combo)),
                                        filename=f"{path} with --set {combo}")
            except UserError as error:  # the values are wrong for this scene
                raise UserError(str(error).replace("\n", " ")) from None
            duration = scene.duration_s if args.duration is None else args.duration
            for k in range(args.runs):
                seed = args.seed + k
                run = {"run_id": f"{base.name}-c{c:02d}-s{seed}", "scene": base.name,
                       "variant_seed": seed, "set": combo, "duration_s": duration}
                try:
                    variant = draw_variant(scene, seed)
                    run["scene_yaml"] = scene_to_yaml(variant)
                    load_scene_text(run["scene_yaml"], filename=run["run_id"])
                except (UserError, ValueError) as error:
                    run["error"] = f"invalid variant: {error}"
                runs.append(run)
    return runs, set_keys


def _check_spec(directory: Path, args, set_keys) -> None:
    spec = {"scenes": [str(p) for p in args.scenes], "runs": args.runs, "seed": args.seed,
            "set": args.sets, "duration_s": args.duration, "record": args.record}
    path = directory / SPEC_FILE
    if path.is_file():
        old = json.loads(path.read_text())
        if {k: old.get(k) for k in ("set", "duration_s")} != \
                {k: spec[k] for k in ("set", "duration_s")}:
            raise UserError(f"--out {directory}: holds a sweep with other --set or --duration "
                            f"values ({old.get('set')}, {old.get('duration_s')}); use "
                            "another folder")
    directory.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, json.dumps(spec, indent=2) + "\n")


# ---------------------------------------------------------------------------------------
# Running.


class _Progress:
    def __init__(self, total: int, enabled: bool):
        self.total, self.done, self.failed = total, 0, 0
        self.enabled = enabled and sys.stderr.isatty()
        self.start = time.perf_counter()

    def update(self, failed: bool) -> None:
        self.done += 1
        self.failed += failed
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.start
        eta = elapsed / self.done * (self.total - self.done)
        bar = "#" * int(30 * self.done / max(self.total, 1))
        sys.stderr.write(f"\r[{bar:<30}] {self.done}/{self.total} runs, {self.failed} failed,"
                         f" ETA {int(eta // 60)}m{int(eta % 60):02d}s ")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


def _row(run: dict, metrics: dict | None, error: str | None) -> dict:
    return {"run_id": run["run_id"], "scene": run["scene"], "variant_seed": run["variant_seed"],
            **run["set"], **(metrics or {}), "error": error or ""}


def _start_ray(args):
    import logging
    import os

    os.environ.setdefault("RAY_BACKEND_LOG_LEVEL", "error")  # no C++ INFO lines on stderr
    import ray

    if args.address is not None:
        ray.init(address=args.address, logging_level=logging.WARNING, log_to_driver=False)
    else:
        ray.init(num_cpus=args.workers, include_dashboard=False, logging_level=logging.WARNING,
                 log_to_driver=False)
    return ray


def execute(runs: list[dict], directory: Path, args, set_keys) -> tuple[list[dict], int]:
    """Runs what is missing; returns every row (old and new) and 0, or the exit code of the
    signal that interrupted it (SIGINT 130, SIGTERM 143, SIGHUP 129: each is Ctrl-C here;
    one that arrives while the last row is written ends nothing, but is the exit code). A
    signal ignored when the sweep starts stays ignored (``nohup``'s SIGHUP; SIGINT in a
    background job of a non-interactive shell: stop that with SIGTERM)."""
    rows: dict[str, dict] = {}
    pending = []
    for run in runs:
        row_file = directory / "runs" / run["run_id"] / "row.json"
        old = json.loads(row_file.read_text()) if row_file.is_file() else None
        if old is not None and not (args.retry_failed and old.get("error")):
            rows[run["run_id"]] = old
        else:
            pending.append(run)

    def finish(run, metrics, error):
        row = _row(run, metrics, error)
        write_text_atomic(directory / "runs" / run["run_id"] / "row.json",
                          json.dumps(row, indent=2) + "\n")
        rows[run["run_id"]] = row
        write_runs_csv(directory / "runs.csv", [rows[r["run_id"]] for r in runs
                                                if r["run_id"] in rows], set_keys)
        progress.update(bool(error))

    progress = _Progress(len(pending), not args.quiet)
    interrupted = 0
    for run in pending:
        run_dir = directory / "runs" / run["run_id"]
        run_dir.mkdir(parents=True, exist_ok=True)
        if "scene_yaml" in run:
            write_text_atomic(run_dir / "scene.yaml", run["scene_yaml"])
    for run in [r for r in pending if "error" in r]:
        finish(run, None, run["error"])
    todo = [r for r in pending if "error" not in r]
    if todo:
        ray = _start_ray(args)
        task = ray.remote(num_cpus=1, max_retries=0)(run_variant)
        refs = {task.remote(r["scene_yaml"], str(directory / "runs" / r["run_id"]),
                            r["duration_s"], args.record): r for r in todo}
        # A signal while a row is written waits for the next wait: the files stay whole.
        with signals_interrupt(respect_ignored=True) as signals:
            try:
                while refs:
                    with interruptible():
                        ready, _ = ray.wait(list(refs), num_returns=1)
                    run = refs.pop(ready[0])
                    try:
                        finish(run, ray.get(ready[0]), None)
                    except ray.exceptions.RayError as error:
                        finish(run, None, _error_line(error))
                interrupted = signals.exit_code if signals.received is not None else 0
            except KeyboardInterrupt:
                # Ray's wait re-raises our Interrupted as a plain KeyboardInterrupt: the
                # signal is the one the handler saw.
                interrupted = signals.exit_code
                for ref in refs:
                    ray.cancel(ref, force=True)
            finally:
                progress.close()
                ray.shutdown()
    return [rows[r["run_id"]] for r in runs if r["run_id"] in rows], interrupted


def _error_line(error: BaseException) -> str:
    """One line saying what went wrong in a task."""
    cause = getattr(error, "cause", None)
    if cause is not None:
        lines = traceback.format_exception_only(type(cause), cause)
        return " ".join(lines[-1].split())[:500]
    return " ".join(str(error).split())[:500] or type(error).__name__


def run(args) -> int:
    runs, set_keys = plan(args)  # every argument and variant checked: nothing written yet
    directory = args.out
    if directory.exists() and not directory.is_dir():
        raise UserError(f"--out: {directory} exists and is not a folder")
    _check_spec(directory, args, set_keys)
    rows, interrupted = execute(runs, directory, args, set_keys)
    write_runs_csv(directory / "runs.csv", rows, set_keys)
    groups = write_summary(directory, rows, set_keys)
    _plot(directory, rows, set_keys)
    failed = sum(bool(r.get("error")) for r in rows)
    print(f"{len(rows)} of {len(runs)} runs in {directory} ({failed} failed)")
    for g in groups:
        rate = g["success_rate"]
        combo = ", ".join(f"{k}={v}" for k, v in g["set"].items())
        value = "-" if rate["value"] is None else f"{100 * rate['value']:.0f} %"
        print(f"  {g['scene']}{' ' + combo if combo else ''}: n={g['n']}, success {value}")
    if interrupted:
        print("interrupted: kept every finished run", file=sys.stderr)
    return interrupted


def _plot(directory: Path, rows: list[dict], set_keys) -> None:
    """The metric distributions per combination (``metrics.png``), if any run finished."""
    if not any(not r.get("error") for r in rows):
        return
    try:
        from follower.analysis import sweep_plots
    except ImportError:  # the analysis package is not there
        return
    figure = sweep_plots.plot_sweep_distributions(rows, set_keys)
    figure.savefig(directory / "metrics.png", dpi=90)
