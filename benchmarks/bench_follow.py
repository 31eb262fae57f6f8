"""Real-time factor of whole runs, side by side: scripted drive vs the full follow pipeline.

Prints, for each shipped scene, sim time / wall time over the same simulated duration, and
the ratio of the follow pipeline's cost to the world alone (the camera frame, ~10 ms at
512 x 512, dominates the follow runs).
"""

import tempfile
import time
from pathlib import Path

from diagrams.follow import run_scene
from follower.scene import load_scene

ROOT = Path(__file__).resolve().parents[1]
DURATION_S = 10.0


def run(path: Path, **overrides) -> tuple[float, dict]:
    scene = load_scene(path)
    for key, value in overrides.items():
        setattr(scene.robot, key, value)
    with tempfile.TemporaryDirectory() as assets:
        start = time.perf_counter()
        result, _ = run_scene(scene, duration_s=DURATION_S, asset_dir=Path(assets))
        wall = time.perf_counter() - start
    return DURATION_S / wall, result.metrics


def main() -> None:
    print(f"{'scene':<18}{'mode':<10}{'real-time factor':>18}")
    world_only = {}
    for name in ("odometry_square", "empty", "leader_robot", "thesis_park"):
        path = ROOT / "scenes" / f"{name}.yaml"
        scene = load_scene(path)
        rtf, _ = run(path)
        mode = "follow" if scene.follows() else "scripted"
        print(f"{name:<18}{mode:<10}{rtf:>18.1f}")
        if scene.follows():
            from follower.scene import DriveSegment

            rtf_world, _ = run(path, drive=[DriveSegment(duration_s=DURATION_S)])
            world_only[name] = (rtf_world, rtf)
            print(f"{name:<18}{'scripted':<10}{rtf_world:>18.1f}")
    for name, (world, follow) in world_only.items():
        print(f"{name}: follow pipeline costs {world / follow:.1f}x the world alone")


if __name__ == "__main__":
    main()
