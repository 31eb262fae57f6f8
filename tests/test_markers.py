"""Marker spec, image and mesh (follower/markers.py, pure)."""

import cv2
import numpy as np
import pytest

from follower.markers import (
    MarkerSpec,
    aruco_dictionary,
    marker_core_image,
    marker_image,
    printed_side_m,
    write_marker_mesh,
)


@pytest.mark.parametrize("dictionary, marker_id", [("DICT_4X4_50", 0), ("DICT_4X4_50", 17),
                                                   ("DICT_APRILTAG_36h11", 5),
                                                   ("DICT_6X6_250", 203)])
def test_marker_image_decodes_to_its_id(dictionary, marker_id):
    dut = marker_image(MarkerSpec(aruco_dictionary=dictionary, aruco_id=marker_id), 240)
    detector = cv2.aruco.ArucoDetector(aruco_dictionary(dictionary))
    corners, ids, _ = detector.detectMarkers(dut)
    assert ids is not None and ids.ravel().tolist() == [marker_id]


def test_quiet_zone_is_white_and_proportional():
    spec = MarkerSpec(size_m=0.10, quiet_zone_m=0.02)
    core = marker_core_image(spec, 480)
    dut = marker_image(spec, 480)
    border = (dut.shape[0] - core.shape[0]) // 2
    np.testing.assert_allclose(border / core.shape[0], 0.02 / 0.10, atol=1.0 / core.shape[0])
    assert np.all(dut[:border] == 255) and np.all(dut[:, -border:] == 255)
    # The black square's outer ring is black (ArUco border bits).
    assert np.all(dut[border, border:-border] == 0)
    np.testing.assert_allclose(printed_side_m(spec, 480), 0.14, rtol=1e-2)
    # Integer pixels per cell: 6 cells for 4x4 codes.
    assert core.shape[0] % 6 == 0


def test_errors_name_the_field(tmp_path):
    with pytest.raises(ValueError, match="aruco_dictionary"):
        marker_image(MarkerSpec(aruco_dictionary="DICT_NOPE"))
    with pytest.raises(ValueError, match="aruco_id"):
        marker_image(MarkerSpec(aruco_id=50))
    with pytest.raises(ValueError, match="size_m"):
        marker_image(MarkerSpec(size_m=0.0))
    with pytest.raises(FileNotFoundError, match="template_image"):
        marker_image(MarkerSpec(template_image=str(tmp_path / "missing.png")))
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not an image")
    with pytest.raises(ValueError, match="template_image"):
        marker_image(MarkerSpec(template_image=str(bad)))
    wide = tmp_path / "wide.png"
    cv2.imwrite(str(wide), np.zeros((20, 30), np.uint8))
    with pytest.raises(ValueError, match="square"):
        marker_image(MarkerSpec(template_image=str(wide)))


def test_template_replaces_code(tmp_path):
    rng = np.random.default_rng(3)
    picture = rng.integers(0, 256, (64, 64, 3), dtype=np.uint8)
    path = tmp_path / "pic.png"
    cv2.imwrite(str(path), picture)
    dut = marker_image(MarkerSpec(template_image=str(path)), 64)
    border = (dut.shape[0] - 64) // 2
    np.testing.assert_array_equal(dut[border:-border, border:-border], picture)


def test_mesh_is_ccw_quad_with_texture(tmp_path):
    spec = MarkerSpec()
    obj = write_marker_mesh(spec, tmp_path, "m")
    text = obj.read_text()
    assert "mtllib m.mtl" in text and "vn 0 0 1" in text
    assert "map_Kd m.png" in (tmp_path / "m.mtl").read_text()
    assert cv2.imread(str(tmp_path / "m.png")) is not None
    v = np.array([[float(x) for x in line.split()[1:]] for line in text.splitlines()
                  if line.startswith("v ")])
    half = 0.5 * printed_side_m(spec)
    np.testing.assert_allclose(np.abs(v[:, :2]), half, rtol=1e-9)
    for line in text.splitlines():
        if line.startswith("f "):
            idx = [int(t.split("/")[0]) - 1 for t in line.split()[1:]]
            a, b, c = v[idx]
            # Counter-clockwise seen from +z: (b - a) x (c - a) along +z.
            assert np.cross(b - a, c - a)[2] > 0.0
