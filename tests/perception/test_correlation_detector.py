"""Correlation detector (follower/perception/correlation.py)."""

import json

import cv2
import numpy as np
import pytest

from follower.markers import MarkerSpec, marker_core_image
from follower.perception.correlation import (
    CorrelationDetector,
    CorrelationParams,
    pearson,
    rotation_scores,
    warp_quad,
)
from follower.perception.preprocess import find_quads


def test_pearson_matches_numpy_corrcoef():
    rng = np.random.default_rng(1)
    a = rng.random((16, 16))
    b = 0.3 * a + rng.random((16, 16))
    np.testing.assert_allclose(pearson(a, b), np.corrcoef(a.ravel(), b.ravel())[0, 1],
                               rtol=1e-12)
    assert pearson(a, np.ones((16, 16))) == 0.0


def test_score_equals_opencv_matchtemplate(real_data):
    image = cv2.imread(str(real_data / "aruco/opencv_contrib/singlemarkersoriginal.jpg"))
    assert image is not None
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    dut = CorrelationDetector(marker_core_image(MarkerSpec(aruco_dictionary="DICT_6X6_250",
                                                           aruco_id=23)))
    quads = find_quads(gray, dut.params.preprocess)
    assert len(quads) >= 6
    for quad in quads:
        patch = warp_quad(gray, quad, dut.params.template_px)
        all_four = rotation_scores(patch, dut.template)  # what detect() uses
        for k in range(4):
            ours = pearson(np.rot90(patch, k), dut.template)
            ref = cv2.matchTemplate(np.ascontiguousarray(np.rot90(patch, k)), dut.template,
                                    cv2.TM_CCOEFF_NORMED)[0, 0]
            # OpenCV sums in float32 (5.x differs from ours, in float64, by up to 2e-6 on a
            # score of 0.06; 4.x by less than 1e-6): agreement to 1e-5 of a score in [-1, 1].
            np.testing.assert_allclose(ours, ref, atol=1e-5)
            np.testing.assert_allclose(all_four[k], ref, atol=1e-5)


@pytest.mark.parametrize("marker_id", [23, 40, 98])
def test_finds_generated_marker_in_real_photo(real_data, marker_id):
    folder = real_data / "aruco/opencv_contrib"
    entry = json.loads((folder / "detections.json").read_text())["images"][
        "singlemarkersoriginal.jpg"]
    truth = {i: np.asarray(c) for i, c in zip(entry["ids"], entry["corners"], strict=True)}
    image = cv2.imread(str(folder / "singlemarkersoriginal.jpg"))
    assert image is not None
    template = marker_core_image(MarkerSpec(aruco_dictionary="DICT_6X6_250",
                                            aruco_id=marker_id))
    found = CorrelationDetector(template).detect(image).detections
    assert len(found) == 1, [d.score for d in found]
    np.testing.assert_allclose(found[0].corners, truth[marker_id], atol=2.0)
    for other, corners in truth.items():
        if other != marker_id:
            assert np.linalg.norm(found[0].centre() - corners.mean(axis=0)) > 10.0


def _picture(size=96):
    """A non-binary 'logo': dark frame around smooth shaded shapes (thesis fig. 5.2)."""
    y, x = np.mgrid[0:size, 0:size] / size
    img = np.full((size, size, 3), 30, np.uint8)
    inner = (slice(12, size - 12), slice(12, size - 12))
    img[inner] = np.stack([200 * x, 120 + 100 * y, 180 * (1 - x)], axis=-1)[inner].astype(
        np.uint8)
    cv2.circle(img, (size // 3, size // 2), size // 7, (20, 40, 200), -1)
    cv2.ellipse(img, (2 * size // 3, size // 3), (size // 6, size // 10), 30, 0, 360,
                (240, 240, 60), -1)
    return img


def test_picture_template_found_in_rendered_scene(tmp_path):
    from diagrams.detector_bench import build, marker_pose_in_world

    picture = _picture()
    path = tmp_path / "logo.png"
    cv2.imwrite(str(path), picture)
    spec = MarkerSpec(template_image=str(path))
    bench = build(marker=spec, mesh_dir=tmp_path)
    bench.set_marker_pose(marker_pose_in_world(1.5, np.radians(20.0), -0.2))
    rgba = bench.render_rgba()
    dut = CorrelationDetector(marker_core_image(spec, 96))
    found = dut.detect(rgba).detections
    assert len(found) >= 1 and found[0].score > 0.9
    fx = 256.0 / np.tan(np.radians(30.0))
    np.testing.assert_allclose(found[0].centre(), [255.5 + fx * 0.2 / 1.5,
                                                   255.5 - fx * 0.1 / 1.5], atol=1.5)
    # Rotated the wrong way (upside down), corner 0 must still be the picture's top-left.
    assert found[0].corners[0][1] < found[0].corners[3][1]


def test_bad_threshold_names_field():
    with pytest.raises(ValueError, match="threshold"):
        CorrelationDetector(np.eye(8, dtype=np.uint8) * 255, CorrelationParams(threshold=2.0))


def _jittered_frames(bench, distances, seed, per_distance=3):
    from diagrams.detector_bench import BenchParams, _jitter_frame, marker_pose_in_world

    rng = np.random.default_rng(seed)
    for distance in distances:
        for _ in range(per_distance):
            X_WM = marker_pose_in_world(distance, rng.normal(0, 0.05), rng.uniform(-0.3, 0.3))
            bench.set_marker_pose(X_WM)
            yield distance, X_WM, _jitter_frame(bench.render_rgba(), rng, BenchParams())


def test_small_markers_found_by_the_corner_fit(bench):
    from diagrams.detector_bench import BenchParams, matches_truth, project_corners
    from follower.perception.measurement import range_bearing
    from follower.sensors.camera import CameraParams, camera_matrix

    K = camera_matrix(CameraParams())
    dut = CorrelationDetector(marker_core_image(MarkerSpec()))
    for distance, X_WM, frame in _jittered_frames(bench, (3.5, 4.0, 4.5), seed=5):
        truth = project_corners(X_WM, CameraParams(), 0.1)
        found = dut.detect(frame).detections
        assert len(found) == 1 and matches_truth(found[0].corners, truth, BenchParams())
        assert found[0].score >= dut.params.fit_threshold
        np.testing.assert_allclose(found[0].corners, truth, atol=1.0)
        true_range = float(np.hypot(*X_WM.translation()[:2] - [0.12, 0.0]))
        m = range_bearing(found[0].corners, 0.1, K, 512, "exact")
        assert abs(m.range_m / true_range - 1.0) < 0.05, (distance, m.range_m, true_range)


def test_no_false_match_on_another_marker_or_empty_frames(tmp_path):
    from diagrams.detector_bench import build

    bench = build(marker=MarkerSpec(aruco_id=7), mesh_dir=tmp_path)  # only id 7 in view
    dut = CorrelationDetector(marker_core_image(MarkerSpec(aruco_id=0)))
    own = CorrelationDetector(marker_core_image(MarkerSpec(aruco_id=7)))
    false = seen7 = frames = 0
    for _, _, frame in _jittered_frames(bench, (1.0, 2.5, 3.5, 4.0, 4.5, 5.0, 6.0, 50.0),
                                        seed=12):
        false += len(dut.detect(frame).detections)
        seen7 += len(own.detect(frame).detections) > 0
        frames += 1
    assert frames == 24 and false == 0
    assert seen7 >= 12  # the same frames hold a findable marker (id 7 up to ~5 m)
