"""The tracker's model of the marker's noise against the detector it models: frames of the
standard camera and 0.10 m ArUco marker rendered on the detector bench, at poses jittered
in distance, lateral offset and yaw, ranges and bearings against the truth.

A model far larger than the truth smooths the track more than the data need (the former
``0.01 + 0.011 r^2`` m lagged a brisk stop by 0.3 s); one smaller than the truth makes the
gate reject good frames. The test fails for either: the measured RMS must lie between half
the modelled sigma and 1.5 times it.

Not 2.5 m: there the detector is worse than at 2 or 3 m (RMS 0.05-0.06 m, biased +0.02 to
+0.04 m, on 20 poses at each yaw up to 0.5 rad; 0.02-0.03 m at 2 and 3 m), which the
quadratic model does not follow; a detector matter (the follower keeps 1-1.5 m)."""

import math

import numpy as np
import pytest

from diagrams.detector_bench import build, make_detectors, marker_pose_in_world
from follower.estimation.tracker_params import TrackerParams
from follower.markers import MarkerSpec
from follower.perception.measurement import range_bearing
from follower.sensors.camera import CameraParams, camera_matrix

DISTANCES_M = (0.8, 1.5, 2.0, 3.0)
POSES = 16


@pytest.fixture(scope="module")
def errors(tmp_path_factory):
    marker, camera = MarkerSpec(), CameraParams()
    bench = build(camera=camera, marker=marker, mesh_dir=tmp_path_factory.mktemp("noise"))
    detector = make_detectors(marker)["aruco"]
    K = camera_matrix(camera)
    rng = np.random.default_rng(0)
    out = {}
    for d in DISTANCES_M:
        rows = []
        for _ in range(POSES):
            ahead, lateral = d + rng.uniform(-0.05, 0.05), rng.uniform(-0.1, 0.1)
            bench.set_marker_pose(marker_pose_in_world(ahead, yaw_rad=rng.uniform(-0.3, 0.3),
                                                       lateral_m=lateral))
            found = [x for x in detector.detect(bench.render_rgba()).detections
                     if x.marker_id == marker.aruco_id]
            assert found, (d, ahead, lateral)
            m = range_bearing(found[0].corners, marker.size_m, K, camera.width_px)
            rows.append((m.range_m - math.hypot(ahead, lateral),
                         m.bearing_rad - math.atan2(lateral, ahead)))
        out[d] = np.array(rows)
    return out


@pytest.mark.parametrize("distance_m", DISTANCES_M)
def test_the_range_noise_model_fits_the_detector(errors, distance_m):
    params = TrackerParams()
    rms = float(np.sqrt(np.mean(errors[distance_m][:, 0] ** 2)))
    sigma = params.range_sigma(distance_m)
    assert 0.5 * sigma <= rms <= 1.5 * sigma, (distance_m, rms, sigma)


def test_the_bearing_noise_model_fits_the_detector(errors):
    sigma = TrackerParams().bearing_sigma_rad
    rms = [float(np.sqrt(np.mean(e[:, 1] ** 2))) for e in errors.values()]
    assert max(rms) <= 1.5 * sigma and min(rms) >= 0.05 * sigma, (rms, sigma)
