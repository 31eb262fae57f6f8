"""The thesis's park in closed loop: the robot keeps to its target through the hard parts.

One 16 s run of scenes/thesis_park.yaml (about 5 s of wall time, it renders) covers the sharp
right turn, the table the target walks through, `bob` crossing between robot and target, the
narrow gap at the tree with `carol` (who wears another marker, id 7) and the corner.
"""

from pathlib import Path

import numpy as np
import pytest

from diagrams.follow import run_scene
from follower.conventions import TrackStatus
from follower.evaluation.metrics import true_distance_bearing
from follower.scene import load_scene

ROOT = Path(__file__).resolve().parents[2]

TRACKING = TrackStatus.TRACKING


@pytest.fixture(scope="module")
def park(tmp_path_factory):
    scene = load_scene(ROOT / "scenes" / "thesis_park.yaml")
    result, _ = run_scene(scene, duration_s=16.0, asset_dir=tmp_path_factory.mktemp("assets"))
    return scene, result


def test_the_track_never_switches_to_another_person(park):
    scene, result = park
    rec = result.recording
    status = rec["tracker.status"]
    estimate = rec["tracker.estimate"]
    marker = rec["target.marker.pose_true"].at(estimate.t)[:, :2]
    tracking = status.at(estimate.t)[:, 0] == TRACKING
    error = np.linalg.norm(estimate.data[:, :2] - marker, axis=1)
    assert tracking.mean() > 0.6
    # While the track is held it is on alice; bob and carol pass within ~1 m of her.
    assert np.max(error[tracking]) < 0.4
    # (Scripted people walk through each other: while bob's body overlaps hers, centres
    # within two body radii, 0.4 m, the lidar sees one body and "nearer to whom" means
    # nothing; the estimate, dragged by < 0.25 m, is back on her when they part.)
    others = [rec[f"person.{p.name}.pose_true"].at(estimate.t)[:, :2] for p in scene.passers_by]
    for other in others:
        closer_to_other = np.linalg.norm(estimate.data[:, :2] - other, axis=1) < error
        apart = np.linalg.norm(marker - other, axis=1) > 0.4
        assert not np.any(closer_to_other & tracking & apart)


def test_it_follows_without_touching_anything(park):
    _, result = park
    m = result.metrics
    assert m["collisions"] == 0
    assert m["min_clearance_m"] > 0.1
    assert m["odometry_error_m"] < 0.05  # no slip worth the name on the way
    rec = result.recording
    t = rec["detector.measurement"].t
    d, _ = true_distance_bearing(rec, t)
    # It keeps up: half the time within 2 m (a robot that lost her for good falls 5-9 m
    # behind by 16 s; the catch-ups after the table and the corner keep it above 1 m).
    assert np.median(d[t > 2.0]) < 2.0
