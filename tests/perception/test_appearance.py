"""Small-marker appearance fit (follower/perception/appearance.py) and its false positives."""

import numpy as np

from follower.perception.appearance import flat_codes, quad_samples, score_codes, score_models
from follower.perception.aruco import ArucoMarkerDetector, ArucoParams


def test_codes_matmul_equals_gather_and_corrcoef():
    rng = np.random.default_rng(4)
    gray = rng.integers(0, 256, (40, 40), dtype=np.uint8)
    quad = np.array([[10.3, 9.1], [22.7, 10.2], [21.9, 23.4], [9.6, 22.0]])
    codes = (rng.random((12, 6, 6)) > 0.5).astype(np.float32)
    dut = score_codes(gray, quad, flat_codes(codes), ring=0.1)
    np.testing.assert_allclose(dut, score_models(gray, quad, codes, ring=0.1), atol=1e-6)
    ys, xs, uv = quad_samples(quad, gray.shape, ring=0.1)
    cells = np.floor(uv * 6).astype(int)
    inside = np.all((cells >= 0) & (cells < 6), axis=2)
    c = np.clip(cells, 0, 5)
    pred = np.where(inside, codes[3][c[..., 1], c[..., 0]], 1.0).mean(axis=1)
    np.testing.assert_allclose(dut[3], np.corrcoef(gray[ys, xs], pred)[0, 1], atol=1e-9)


def test_no_false_target_on_distractor_or_empty_frames(tmp_path):
    from diagrams.detector_bench import (
        BenchParams,
        _jitter_frame,
        build,
        marker_pose_in_world,
    )
    from follower.markers import MarkerSpec

    bench = build(marker=MarkerSpec(aruco_id=7), mesh_dir=tmp_path)  # only id 7 in view
    dut = ArucoMarkerDetector(ArucoParams(target_ids=[0]))
    rng = np.random.default_rng(11)
    frames = false = seen7 = 0
    for distance in (1.0, 2.5, 3.5, 4.0, 4.5, 5.0, 6.0, 50.0):  # 50 m: nothing visible
        for _ in range(3):
            bench.set_marker_pose(marker_pose_in_world(distance, rng.normal(0, 0.05),
                                                       rng.uniform(-0.3, 0.3)))
            frame = _jitter_frame(bench.render_rgba(), rng, BenchParams())
            result = dut.detect(frame)
            false += len([d for d in result.detections if d.marker_id == 0])
            seen7 += any(d.marker_id == 7 for d in result.detections)
            frames += 1
    assert frames == 24 and false == 0
    assert seen7 >= 12  # the distractor is read as itself, not as the target


def _synthetic_marker(corners, shape=(40, 48), factor=8, noise=2.0, seed=0):
    """A 4x4 ArUco code (id 0, white quiet zone of 0.2 sides) on a grey background, drawn
    at ``factor`` times the resolution and area-averaged down (pixel integration)."""
    import cv2

    d = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)
    cell = 40
    code = cv2.aruco.generateImageMarker(d, 0, 6 * cell, borderBits=1)
    face = cv2.copyMakeBorder(code, cell * 6 // 5, cell * 6 // 5, cell * 6 // 5,
                              cell * 6 // 5, cv2.BORDER_CONSTANT, value=255)
    q = cell * 6 // 5
    src = np.array([[q, q], [q + 6 * cell, q], [q + 6 * cell, q + 6 * cell],
                    [q, q + 6 * cell]], np.float32) - 0.5
    dst = (factor * (np.asarray(corners, np.float32) + 0.5) - 0.5).astype(np.float32)
    H = cv2.getPerspectiveTransform(src, dst)
    big = cv2.warpPerspective(face, H, (shape[1] * factor, shape[0] * factor),
                              flags=cv2.INTER_LINEAR, borderValue=90)
    small = cv2.resize(big.astype(np.float32), (shape[1], shape[0]),
                       interpolation=cv2.INTER_AREA)
    rng = np.random.default_rng(seed)
    small = 40.0 + 0.7 * small + noise * rng.standard_normal(small.shape)
    return np.clip(np.round(small), 0, 255).astype(np.uint8), cv2.aruco.generateImageMarker(
        d, 0, 6, borderBits=1).astype(np.float32) / 255.0


def test_fit_corners_recovers_true_corners_of_a_small_marker():
    from follower.perception.appearance import SmoothModel, fit_corners

    true = np.array([[15.2, 12.7], [25.1, 13.3], [24.6, 23.4], [14.8, 22.6]])  # ~10 px
    gray, grid = _synthetic_marker(true)
    rng = np.random.default_rng(3)
    start = true + rng.uniform(-0.8, 0.8, true.shape)
    dut = SmoothModel(grid, ring=0.15)
    fitted, r = fit_corners(gray, start, dut, iterations=6)
    err0 = np.abs(start - true).max()
    err = np.abs(fitted - true).max()
    assert err < 0.3 < err0, (err0, err)
    assert r > 0.95
    # The fit of the right code beats the fits of the other codes at the same start.
    import cv2

    d = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)
    others = [fit_corners(gray, start, SmoothModel(cv2.aruco.generateImageMarker(
        d, i, 6, borderBits=1) / 255.0, ring=0.15), iterations=6)[1] for i in range(1, 8)]
    assert r > max(others) + 0.02
