"""ArUco second stage on clutter: bounded work, no target reported."""

import numpy as np

import follower.perception.aruco as aruco_module


def test_stage_two_scores_a_bounded_number_of_candidates_on_clutter(monkeypatch):
    # A frame full of small code-like squares (640 candidates OpenCV rejects) must not make
    # the small-candidate stage score every one of them (it took ~0.5 s per frame).
    rng = np.random.default_rng(3)
    frame = np.full((512, 512), 200, np.uint8)
    for i in range(25):
        for j in range(25):
            y, x = 8 + 20 * i, 8 + 20 * j
            frame[y:y + 11, x:x + 11] = 30
            frame[y + 3:y + 8, x + 3:x + 8][rng.random((5, 5)) < 0.4] = 220
    calls = []
    real = aruco_module.score_codes
    monkeypatch.setattr(aruco_module, "score_codes",
                        lambda *a, **k: calls.append(1) or real(*a, **k))
    detector = aruco_module.ArucoMarkerDetector(aruco_module.ArucoParams(target_ids=[0]))
    result = detector.detect(frame)
    assert 0 < len(calls) <= detector.params.max_small_candidates
    assert all(d.marker_id != 0 for d in result.detections)  # no target in clutter
