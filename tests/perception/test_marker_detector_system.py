"""MarkerDetector LeafSystem: ports, rate, state, target selection."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.sensors import ImageRgba8U

from follower.conventions import MEAS_BEARING, MEAS_RANGE, MEAS_STAMP, MEAS_VALID
from follower.markers import MarkerSpec
from follower.perception.marker_detection import FRAME_MARKER_ID
from follower.perception.marker_detector_system import MarkerDetector, MarkerDetectorParams


def _image(rgba):
    image = ImageRgba8U(rgba.shape[1], rgba.shape[0])
    image.mutable_data[:] = rgba
    return image


@pytest.mark.parametrize("detector", ["aruco", "correlation"])
def test_periodic_detection_on_fixed_frame(bench, detector):
    from diagrams.detector_bench import marker_pose_in_world

    bench.set_marker_pose(marker_pose_in_world(2.0, 0.0, 0.3))
    rgba = bench.render_rgba()
    dut = MarkerDetector(MarkerDetectorParams(detector=detector, rate_hz=5.0))
    assert dut.get_input_port(0).get_name() == "color_image"
    names = [dut.get_output_port(i).get_name() for i in range(dut.num_output_ports())]
    assert names == ["measurement", "corners", "marker_id", "score", "detect_time_s"]
    context = dut.CreateDefaultContext()
    dut.GetInputPort("color_image").FixValue(context, _image(rgba))
    np.testing.assert_allclose(dut.GetOutputPort("measurement").Eval(context), [0.0, 0.0, 0.0, 0.0])
    simulator = Simulator(dut, context)
    simulator.AdvanceTo(0.3)  # events at 0.0 and 0.2
    m = dut.GetOutputPort("measurement").Eval(context)
    assert m[MEAS_VALID] == 1.0
    np.testing.assert_allclose(m[MEAS_STAMP], 0.2)
    np.testing.assert_allclose(m[MEAS_RANGE], math.hypot(2.0, 0.3), rtol=0.03)
    np.testing.assert_allclose(m[MEAS_BEARING], math.atan2(0.3, 2.0), atol=math.radians(0.5))
    corners = dut.GetOutputPort("corners").Eval(context).reshape(4, 2)
    assert corners[0, 0] < corners[1, 0] and corners[0, 1] < corners[3, 1]  # TL, TR, BR, BL
    assert dut.GetOutputPort("marker_id").Eval(context)[0] == (0 if detector == "aruco" else -1)


def test_only_the_target_id_counts(tmp_path):
    from diagrams.detector_bench import build, marker_pose_in_world

    bench = build(marker=MarkerSpec(aruco_id=0), distractor=MarkerSpec(aruco_id=7),
                  mesh_dir=tmp_path)
    bench.set_marker_pose(marker_pose_in_world(2.5, 0.0, -0.5))
    bench.set_distractor_pose(marker_pose_in_world(1.5, 0.0, 0.4))
    rgba = bench.render_rgba()
    for target_id, lateral in ((0, -0.5), (7, 0.4)):
        dut = MarkerDetector(MarkerDetectorParams(marker=MarkerSpec(aruco_id=target_id)))
        state = dut.detect_frame(rgba, 1.0)
        assert state[MEAS_VALID] == 1.0 and state[FRAME_MARKER_ID] == target_id
        distance = 2.5 if target_id == 0 else 1.5
        np.testing.assert_allclose(state[MEAS_BEARING], math.atan2(lateral, distance),
                                   atol=math.radians(0.5))
    dut = MarkerDetector(MarkerDetectorParams(marker=MarkerSpec(aruco_id=3)))
    state = dut.detect_frame(rgba, 1.0)
    assert state[MEAS_VALID] == 0.0 and np.all(state[1:3] == 0.0)


def test_bad_params_name_the_field():
    with pytest.raises(ValueError, match="detector"):
        MarkerDetector(MarkerDetectorParams(detector="sift"))
    with pytest.raises(ValueError, match="rate_hz"):
        MarkerDetector(MarkerDetectorParams(rate_hz=0.0))


def test_params_load_from_yaml():
    from pydrake.common.yaml import yaml_load_typed

    dut = yaml_load_typed(schema=MarkerDetectorParams, data="""
detector: correlation
measurement: thesis
rate_hz: 20.0
marker: {aruco_id: 3, size_m: 0.15}
correlation: {threshold: 0.7, preprocess: {block_px: 21}}
""")
    assert dut.detector == "correlation" and dut.marker.size_m == 0.15
    assert dut.correlation.preprocess.block_px == 21
