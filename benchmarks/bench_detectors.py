"""Both detectors on the same rendered 512 x 512 frames: ms per frame, ratio, render time.

Two timings side by side, in one run:

* warm: each detector over all stored frames, 3 passes back to back (its best case);
* after render: each frame is rendered, then both detectors run on it in an order that
  rotates every frame (what the bench and the simulation see: the first detector after a
  render runs slower, cold caches and CPU clock).

Run: ``.venv/bin/python benchmarks/bench_detectors.py`` (part of ``make bench``).
"""

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from diagrams.detector_bench import (  # noqa: E402
    BenchParams,
    _jitter_frame,
    build,
    make_detectors,
    marker_pose_in_world,
)
from follower.markers import MarkerSpec  # noqa: E402


def main() -> None:
    rng = np.random.default_rng(0)
    bench = build()
    bench.render_rgba()  # warm-up (first VTK render is slow)
    detectors = make_detectors(MarkerSpec())
    names = list(detectors)
    poses = [(distance, np.radians(rng.uniform(-40, 40)), rng.uniform(-0.2, 0.2) * distance)
             for distance in np.linspace(0.7, 6.0, 40)]
    frames, render_s = [], []
    after = {name: [] for name in names}
    for i, pose in enumerate(poses):
        bench.set_marker_pose(marker_pose_in_world(*pose))
        start = time.perf_counter()
        rgba = bench.render_rgba()
        render_s.append(time.perf_counter() - start)
        frame = _jitter_frame(rgba, rng, BenchParams())
        frames.append(frame)
        shift = i % len(names)
        for name in names[shift:] + names[:shift]:
            start = time.perf_counter()
            detectors[name].detect(frame)
            after[name].append(time.perf_counter() - start)
    warm = {}
    for name, detector in detectors.items():
        detector.detect(frames[0])
        times = []
        for _ in range(3):
            for frame in frames:
                start = time.perf_counter()
                detector.detect(frame)
                times.append(time.perf_counter() - start)
        warm[name] = 1e3 * float(np.median(times))
    late = {name: 1e3 * float(np.median(t)) for name, t in after.items()}
    print(f"frames: {len(frames)} rendered 512x512 (0.7-6 m, yaw +-40 deg, bench jitter)")
    print(f"render       {1e3 * np.median(render_s):7.2f} ms/frame")
    print(f"{'':12s} {'warm':>7s} {'after render':>13s}  [median ms/frame]")
    for name in names:
        print(f"{name:12s} {warm[name]:7.2f} {late[name]:13.2f}")
    print(f"ratio correlation / aruco = {warm['correlation'] / warm['aruco']:.2f} (warm), "
          f"{late['correlation'] / late['aruco']:.2f} (after render)")


if __name__ == "__main__":
    main()
