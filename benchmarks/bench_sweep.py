"""Sweep throughput on Ray: the same 8 runs of 10 s simulated time, side by side in one process.

1. in-process, one after the other (no Ray): the reference cost of the runs;
2. as Ray tasks on a local Ray with 1 worker, then with 2 workers (each Ray started and
   stopped around its batch; its start-up is reported apart).

Prints runs per minute for each, the 2-worker / 1-worker throughput ratio (target >= 1.8 on
2 cores), and Ray's overhead per task: (1-worker batch wall time - the tasks' own wall time,
measured inside them) / 8, against a run's own time (target <= 5 %); and how much slower a
run is inside a worker than in-process. Starts Ray: run it in a loopback-only network
namespace on shared machines (``make bench`` does).
"""

import logging
import os
import tempfile
import time
from pathlib import Path

from diagrams.sweep import run_variant
from follower.scene import load_scene, scene_to_yaml
from follower.variation import draw_variant

ROOT = Path(__file__).resolve().parents[1]
RUNS, DURATION_S = 8, 10.0
SCENE = ROOT / "scenes" / "empty.yaml"


def variants() -> list[str]:
    base = load_scene(SCENE)
    return [scene_to_yaml(draw_variant(base, seed)) for seed in range(RUNS)]


def in_process(texts, out: Path) -> float:
    start = time.perf_counter()
    for k, text in enumerate(texts):
        (out / f"p{k}").mkdir(parents=True)
        run_variant(text, str(out / f"p{k}"), DURATION_S, False)
    return time.perf_counter() - start


def timed_run(text: str, run_dir: str, duration_s: float) -> float:
    """run_variant, returning its own wall time (inside the worker) [s]."""
    start = time.perf_counter()
    run_variant(text, run_dir, duration_s, False)
    return time.perf_counter() - start


def on_ray(texts, out: Path, workers: int) -> tuple[float, float, float]:
    os.environ.setdefault("RAY_BACKEND_LOG_LEVEL", "error")
    import ray

    start = time.perf_counter()
    ray.init(num_cpus=workers, include_dashboard=False, logging_level=logging.WARNING,
             log_to_driver=False)
    started = time.perf_counter() - start
    task = ray.remote(num_cpus=1, max_retries=0)(timed_run)
    # Warm the workers (imports) with one short run each, as a long sweep amortises it.
    ray.get([task.remote(texts[0], str(out / f"warm{workers}_{k}"), 0.1)
             for k in range(workers)])
    start = time.perf_counter()
    inside = ray.get([task.remote(text, str(out / f"r{workers}_{k}"), DURATION_S)
                      for k, text in enumerate(texts)])
    wall = time.perf_counter() - start
    ray.shutdown()
    return wall, started, sum(inside)


def main() -> None:
    texts = variants()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        for k in range(2):
            (out / f"warm1_{k}").mkdir()
            (out / f"warm2_{k}").mkdir()
        for k in range(RUNS):
            (out / f"r1_{k}").mkdir()
            (out / f"r2_{k}").mkdir()
        run_variant(texts[0], str(out / "warm1_0"), 0.1, False)  # imports, first render
        reference = in_process(texts, out)
        one, start_one, inside_one = on_ray(texts, out, 1)
        two, start_two, _ = on_ray(texts, out, 2)
    per_run = reference / RUNS
    overhead = (one - inside_one) / RUNS  # Ray's own cost: scheduling, transfer, results
    print(f"{RUNS} runs of {DURATION_S:g} s ({SCENE.name}); a run takes {per_run:.2f} s "
          "in-process")
    print(f"  in-process:  {60 * RUNS / reference:6.1f} runs/min")
    print(f"  Ray, 1 worker: {60 * RUNS / one:6.1f} runs/min (Ray start {start_one:.1f} s)")
    print(f"  Ray, 2 workers: {60 * RUNS / two:6.1f} runs/min (Ray start {start_two:.1f} s)")
    print(f"  throughput 2 / 1 workers: {one / two:.2f}x (target >= 1.8)")
    print(f"  a run inside a 1-worker Ray task: {inside_one / RUNS:.2f} s "
          f"({100 * (inside_one / reference - 1):+.1f} % against in-process)")
    print(f"  Ray overhead per task: {1000 * overhead:.0f} ms = {100 * overhead / per_run:.1f} % "
          "of a run (target <= 5 %)")


if __name__ == "__main__":
    main()
