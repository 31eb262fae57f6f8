"""Both detectors on the same rendered 512 x 512 frames: ms per frame, ratio, render time.

Run: ``.venv/bin/python benchmarks/bench_detectors.py`` (part of ``make bench``).
"""

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from diagrams.detector_bench import build, make_detectors, marker_pose_in_world  # noqa: E402
from follower.world.marker import MarkerSpec  # noqa: E402


def main() -> None:
    rng = np.random.default_rng(0)
    bench = build()
    bench.render_rgba()  # warm-up (first VTK render is slow)
    frames, render_s = [], []
    for distance in np.linspace(0.7, 6.0, 40):
        bench.set_marker_pose(marker_pose_in_world(distance, np.radians(rng.uniform(-40, 40)),
                                                   rng.uniform(-0.2, 0.2) * distance))
        start = time.perf_counter()
        frames.append(bench.render_rgba())
        render_s.append(time.perf_counter() - start)
    detectors = make_detectors(MarkerSpec())
    per = {}
    for name, detector in detectors.items():
        detector.detect(frames[0])
        times = []
        for _ in range(3):
            for frame in frames:
                start = time.perf_counter()
                detector.detect(frame)
                times.append(time.perf_counter() - start)
        per[name] = 1e3 * float(np.median(times))
    print(f"frames: {len(frames)} rendered 512x512, 3 passes each")
    print(f"render       {1e3 * np.median(render_s):7.2f} ms/frame")
    for name, ms in per.items():
        print(f"{name:12s} {ms:7.2f} ms/frame")
    print(f"ratio correlation / aruco = {per['correlation'] / per['aruco']:.2f}")


if __name__ == "__main__":
    main()
