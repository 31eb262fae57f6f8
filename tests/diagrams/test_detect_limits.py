"""``follower detect`` on hostile input (issue 9): bounded cost, bounded ids, clear errors."""

import json
import time

import cv2
import numpy as np
import pytest

import follower.perception.correlation as correlation_module
from diagrams.cli import main
from follower.markers import MarkerSpec, marker_core_image, marker_image
from follower.perception.correlation import CorrelationDetector, CorrelationParams


def one_error_line(capsys) -> str:
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in captured.err, captured.err
    assert captured.out == ""
    return lines[0]


def big_photo(tmp_path, width=6000, height=4000, marker_px=600, at=(2400, 1500)):
    """A textured photo with a printed marker; returns (path, the marker core's corners)."""
    rng = np.random.default_rng(9)
    texture = cv2.resize(rng.integers(60, 200, (height // 8, width // 8), dtype=np.uint8),
                         (width, height), interpolation=cv2.INTER_LINEAR)
    spec = MarkerSpec(aruco_id=5)
    face = marker_image(spec, marker_px)
    border = (face.shape[0] - marker_core_image(spec, marker_px).shape[0]) // 2
    x, y = at
    texture[y:y + face.shape[0], x:x + face.shape[1]] = face
    path = tmp_path / "photo.png"
    assert cv2.imwrite(str(path), texture)
    side = face.shape[0] - 2 * border
    x0, y0 = x + border - 0.5, y + border - 0.5
    corners = np.array([[x0, y0], [x0 + side, y0], [x0 + side, y0 + side], [x0, y0 + side]])
    return path, corners


def test_a_huge_photo_is_searched_at_the_working_resolution(tmp_path, monkeypatch):
    """A 6000 x 4000 photo took 379 s at full size: the detector works on at most
    ``max_image_side_px`` and maps the corners back to the photo's pixels."""
    path, truth = big_photo(tmp_path)
    seen = []
    real = correlation_module.find_quads

    def spy(gray, params):
        seen.append(gray.shape)
        return real(gray, params)

    monkeypatch.setattr(correlation_module, "find_quads", spy)
    detector = CorrelationDetector(marker_core_image(MarkerSpec(aruco_id=5), 60))
    start = time.perf_counter()
    result = detector.detect(cv2.imread(str(path), cv2.IMREAD_COLOR))
    elapsed = time.perf_counter() - start
    assert seen == [(1067, 1600)]
    assert len(result.detections) == 1
    np.testing.assert_allclose(result.detections[0].corners, truth, atol=3.0)
    assert elapsed < 20.0  # ~0.5 s here unloaded


def test_small_frames_are_not_resized():
    detector = CorrelationDetector(marker_core_image(MarkerSpec(aruco_id=5), 60))
    gray = np.full((512, 512), 128, np.uint8)
    out, scale = detector.working_image(gray)
    assert out is gray and scale is None
    full = CorrelationDetector(marker_core_image(MarkerSpec(aruco_id=5), 60),
                               CorrelationParams(max_image_side_px=0))
    out, scale = full.working_image(np.zeros((5000, 100), np.uint8))
    assert out.shape == (5000, 100) and scale is None


def test_detect_help_names_the_working_resolution(capsys):
    with pytest.raises(SystemExit):
        main(["detect", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--max-side" in text and "1600" in text and "working resolution" in text


def test_detect_max_side_option_reaches_the_detector(tmp_path, capsys, monkeypatch):
    path, truth = big_photo(tmp_path, width=2400, height=1600, marker_px=300, at=(900, 500))
    template = tmp_path / "t.png"
    cv2.imwrite(str(template), marker_core_image(MarkerSpec(aruco_id=5), 60))
    seen = []
    real = correlation_module.find_quads
    monkeypatch.setattr(correlation_module, "find_quads",
                        lambda gray, params: seen.append(gray.shape) or real(gray, params))
    assert main(["detect", str(path), "--template", str(template), "--max-side", "800"]) == 0
    entries = json.loads(capsys.readouterr().out)
    assert seen == [(533, 800)]
    np.testing.assert_allclose(entries[0]["corners"], truth, atol=3.0)
    assert main(["detect", str(path), "--template", str(template), "--max-side", "10"]) == 2
    assert "--max-side" in one_error_line(capsys)


@pytest.mark.parametrize("marker_id, dictionary", [
    ("-1", "DICT_4X4_50"), ("50", "DICT_4X4_50"), ("999", "DICT_4X4_50"),
    ("1000", "DICT_5X5_1000"), ("587", "DICT_APRILTAG_36h11")])
def test_aruco_ids_are_bounded_by_the_dictionary(marker_id, dictionary, tmp_path, capsys):
    image = tmp_path / "blank.png"
    cv2.imwrite(str(image), np.full((64, 64), 200, np.uint8))
    assert main(["detect", str(image), "--aruco", dictionary, "--id", marker_id]) == 2
    line = one_error_line(capsys)
    assert "--id" in line and marker_id in line and dictionary in line, line


def test_the_last_id_of_a_dictionary_is_accepted(tmp_path, capsys):
    image = tmp_path / "blank.png"
    cv2.imwrite(str(image), np.full((64, 64), 200, np.uint8))
    assert main(["detect", str(image), "--aruco", "DICT_4X4_50", "--id", "49"]) == 0
    assert json.loads(capsys.readouterr().out) == []


def test_a_missing_image_is_no_such_file(tmp_path, capsys):
    assert main(["detect", str(tmp_path / "nope.png"), "--aruco", "DICT_4X4_50"]) == 2
    line = one_error_line(capsys)
    assert "nope.png" in line and "no such file" in line
    (tmp_path / "folder.png").mkdir()
    assert main(["detect", str(tmp_path / "folder.png"), "--aruco", "DICT_4X4_50"]) == 2
    assert "not a file" in one_error_line(capsys)
    (tmp_path / "text.png").write_text("hello")
    assert main(["detect", str(tmp_path / "text.png"), "--aruco", "DICT_4X4_50"]) == 2
    assert "not a readable image" in one_error_line(capsys)
