"""``follower detect`` (diagrams/detect_command.py)."""

import json

import cv2
import numpy as np

from diagrams.cli import main


def test_aruco_json_on_real_photo(real_data, tmp_path, capsys):
    folder = real_data / "aruco/ubiquity_fiducials"
    image = folder / "tag_245-246_d7_14cm.png"
    code = main(["detect", str(image), "--aruco", "DICT_5X5_1000", "--id", "246",
                 "--annotate", str(tmp_path)])
    assert code == 0
    entries = json.loads(capsys.readouterr().out)
    assert [e["id"] for e in entries] == [246]
    ref = json.loads((folder / "detections.json").read_text())["images"][image.name]
    np.testing.assert_allclose(entries[0]["corners"],
                               ref["corners"][ref["ids"].index(246)], atol=3.0)
    assert cv2.imread(str(tmp_path / "000_tag_245-246_d7_14cm_detections.png")) is not None


def test_template_json(tmp_path, capsys):
    from follower.markers import MarkerSpec, marker_core_image, marker_image

    spec = MarkerSpec(aruco_id=5)
    canvas = np.full((300, 300), 200, np.uint8)
    face = marker_image(spec, 96)
    border = (face.shape[0] - marker_core_image(spec, 96).shape[0]) // 2
    canvas[50:50 + face.shape[0], 100:100 + face.shape[1]] = face
    cv2.imwrite(str(tmp_path / "scene.png"), canvas)
    cv2.imwrite(str(tmp_path / "t.png"), marker_core_image(spec, 60))
    assert main(["detect", str(tmp_path / "scene.png"), "--template",
                 str(tmp_path / "t.png")]) == 0
    entries = json.loads(capsys.readouterr().out)
    assert len(entries) == 1 and entries[0]["score"] > 0.9
    # Corner 0 = top-left edge of the black square (pixel-centre coordinates).
    np.testing.assert_allclose(entries[0]["corners"][0],
                               [100 + border - 0.5, 50 + border - 0.5], atol=0.3)


def test_user_errors_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"nope")
    assert main(["detect", str(bad), "--aruco", "DICT_4X4_50"]) == 2
    err = capsys.readouterr().err
    assert "bad.png" in err and len(err.strip().splitlines()) == 1
    assert main(["detect", str(bad), "--template", str(tmp_path / "none.png")]) == 2
    assert "--template" in capsys.readouterr().err
    assert main(["detect", str(bad), "--aruco", "DICT_NOPE"]) == 2
    assert "DICT_NOPE" in capsys.readouterr().err


def test_threshold_with_aruco_is_an_error(tmp_path, capsys):
    image = tmp_path / "blank.png"
    cv2.imwrite(str(image), np.full((64, 64), 200, np.uint8))
    assert main(["detect", str(image), "--aruco", "DICT_4X4_50", "--threshold", "0.5"]) == 2
    err = capsys.readouterr().err
    assert "--threshold" in err and len(err.strip().splitlines()) == 1


def test_annotate_same_names_from_different_folders(tmp_path, capsys):
    from follower.markers import MarkerSpec, marker_image

    paths = []
    for folder, marker_id in (("a", 3), ("b", 9)):
        canvas = np.full((200, 200), 220, np.uint8)
        face = marker_image(MarkerSpec(aruco_id=marker_id), 96)
        canvas[30:30 + face.shape[0], 40:40 + face.shape[1]] = face
        (tmp_path / folder).mkdir()
        paths.append(tmp_path / folder / "img.png")
        cv2.imwrite(str(paths[-1]), canvas)
    out = tmp_path / "out"
    assert main(["detect", *map(str, paths), "--aruco", "DICT_4X4_50", "--annotate",
                 str(out)]) == 0
    entries = json.loads(capsys.readouterr().out)
    assert [(e["file"], e["id"]) for e in entries] == [(str(paths[0]), 3), (str(paths[1]), 9)]
    written = sorted(p.name for p in out.iterdir())
    assert written == ["000_img_detections.png", "001_img_detections.png"]
    first, second = (cv2.imread(str(out / name)) for name in written)
    assert np.abs(first.astype(int) - second.astype(int)).max() > 0  # two different images
