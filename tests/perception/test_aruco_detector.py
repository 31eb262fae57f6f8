"""ArUco detector on real photos and rendered frames (follower/perception/aruco.py)."""

import json

import cv2
import numpy as np
import pytest

from follower.perception.aruco import ArucoMarkerDetector, ArucoParams


def _cases(real, folder):
    data = json.loads((real / folder / "detections.json").read_text())
    for name, entry in data["images"].items():
        dictionary = entry.get("dictionary", data.get("dictionary"))
        if dictionary and dictionary.startswith("DICT_"):
            yield real / folder / name, dictionary, entry


@pytest.mark.parametrize("folder", ["aruco/opencv_contrib", "aruco/ubiquity_fiducials",
                                    "sequences/sksurgery_output_avi",
                                    "apriltag/duckietown_dt_apriltags"])
def test_finds_the_listed_ids_in_real_images(real_data, folder):
    checked = 0
    for path, dictionary, entry in _cases(real_data, folder):
        if not entry["ids"]:
            continue
        dut = ArucoMarkerDetector(ArucoParams(dictionary=dictionary))
        image = cv2.imread(str(path))
        assert image is not None, f"missing or unreadable: {path}"
        found = sorted(d.marker_id for d in dut.detect(image).detections)
        assert set(entry["ids"]) <= set(found), path.name
        checked += 1
    assert checked > 0


def test_corners_match_opencv_on_a_real_sequence(real_data):
    folder = real_data / "sequences" / "sksurgery_output_avi"
    data = json.loads((folder / "detections.json").read_text())
    dut = ArucoMarkerDetector(ArucoParams(dictionary="DICT_4X4_50", target_ids=[0]))
    for name, entry in data["images"].items():
        image = cv2.imread(str(folder / name))
        assert image is not None, f"missing or unreadable: {folder / name}"
        result = dut.detect_targets(image)
        assert [d.marker_id for d in result.detections] == [0], name
        np.testing.assert_allclose(result.detections[0].corners,
                                   np.asarray(entry["corners"][0]), atol=3.0)  # ref: unrefined
        assert result.time_s > 0.0


def test_small_rendered_marker_found_by_second_stage(bench):
    from diagrams.detector_bench import marker_pose_in_world

    bench.set_marker_pose(marker_pose_in_world(4.0))
    rgba = bench.render_rgba()
    plain = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50))
    _, ids, _ = plain.detectMarkers(cv2.cvtColor(rgba, cv2.COLOR_RGBA2GRAY))
    assert ids is None or 0 not in np.ravel(ids)  # OpenCV's defaults miss it
    dut = ArucoMarkerDetector(ArucoParams(target_ids=[0]))
    found = dut.detect_targets(rgba).detections
    assert [d.marker_id for d in found] == [0]
    np.testing.assert_allclose(found[0].centre(), [255.5, 255.5 - 443.405 * 0.1 / 4.0],
                               atol=1.0)


def test_bad_dictionary_raises():
    with pytest.raises(ValueError, match="aruco_dictionary"):
        ArucoMarkerDetector(ArucoParams(dictionary="DICT_9X9"))


def test_corner_fit_reads_markers_at_5_m(bench):
    """9 px markers (1.5 px per cell): stage 2's fitted corners read the right id."""
    from diagrams.detector_bench import (
        BenchParams,
        _jitter_frame,
        marker_pose_in_world,
        matches_truth,
        project_corners,
    )
    from follower.sensors.camera import CameraParams

    rng = np.random.default_rng(21)
    dut = ArucoMarkerDetector(ArucoParams(target_ids=[0]))
    plain = ArucoMarkerDetector(ArucoParams(target_ids=[0], corner_fit=False,
                                            appearance_decoder=False))
    found = found_plain = 0
    for distance in (4.5, 4.75, 5.0):
        for _ in range(3):
            X_WM = marker_pose_in_world(distance + 0.01 * rng.standard_normal(),
                                        rng.normal(0, 0.05), rng.uniform(-0.3, 0.3))
            bench.set_marker_pose(X_WM)
            frame = _jitter_frame(bench.render_rgba(), rng, BenchParams())
            truth = project_corners(X_WM, CameraParams(), 0.1)
            result = dut.detect(frame)
            assert all(d.marker_id == 0 for d in result.detections)  # nothing else in view
            hits = [d for d in result.detections if matches_truth(d.corners, truth,
                                                                  BenchParams())]
            found += len(hits) == 1
            if hits:
                np.testing.assert_allclose(hits[0].corners, truth, atol=1.0)
            found_plain += any(d.marker_id == 0 for d in plain.detect(frame).detections)
    assert found == 9
    assert found_plain < 9  # cell voting alone misses some of them
