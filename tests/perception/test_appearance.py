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
    from follower.world.marker import MarkerSpec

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
