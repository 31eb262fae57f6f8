"""TargetTracker LeafSystem: ports, rate, state, no feedthrough, one-step closed forms."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from follower.conventions import TrackStatus
from follower.estimation import kalman
from follower.estimation.target_geometry import measurement_to_world, world_to_measurement
from follower.estimation.target_tracker import TrackManager
from follower.estimation.tracker_system import TargetTracker, TrackerParams
from follower.perception.people_motion import PEOPLE_MOTION_SIZE

INPUTS = {"measurement": 4, "pose_estimate": 3, "people_motion": PEOPLE_MOTION_SIZE}
OUTPUTS = {"target_estimate": 4, "target_covariance": 16, "track_status": 1,
           "target_distance_bearing": 2, "update_source": 1}


def make(params=None, measurement=(0.0, 0.0, 0.0, 0.0), pose=(0.0, 0.0, 0.0)):
    dut = TargetTracker(params)
    context = dut.CreateDefaultContext()
    dut.GetInputPort("measurement").FixValue(context, np.asarray(measurement, float))
    dut.GetInputPort("pose_estimate").FixValue(context, np.asarray(pose, float))
    return dut, context


def output(dut, context, name):
    return dut.GetOutputPort(name).Eval(context)


def test_ports_have_the_documented_names_and_sizes():
    dut = TargetTracker()
    assert {dut.get_input_port(i).get_name(): dut.get_input_port(i).size()
            for i in range(dut.num_input_ports())} == INPUTS
    assert {dut.get_output_port(i).get_name(): dut.get_output_port(i).size()
            for i in range(dut.num_output_ports())} == OUTPUTS


def test_no_direct_feedthrough():
    dut = TargetTracker()
    for i in range(dut.num_input_ports()):
        for o in range(dut.num_output_ports()):
            assert not dut.HasDirectFeedthrough(input_port=i, output_port=o)


@pytest.mark.parametrize("period", [0.1, 1.0 / 30.0])
def test_periodic_update_at_the_parameter_period(period):
    dut = TargetTracker(TrackerParams(period_s=period))
    attribute = dut.GetUniquePeriodicDiscreteUpdateAttribute()
    assert attribute is not None
    np.testing.assert_allclose(attribute.period_sec(), period, rtol=1e-15)
    assert attribute.offset_sec() == 0.0


def test_default_context_is_waiting_and_keeps_the_robot_still():
    dut, context = make(TrackerParams(reference_distance_m=1.0))
    np.testing.assert_allclose(output(dut, context, "target_estimate"), [1.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(output(dut, context, "target_distance_bearing"), [1.0, 0.0])
    assert output(dut, context, "track_status")[0] == float(TrackStatus.WAITING)
    P = output(dut, context, "target_covariance").reshape(4, 4)
    assert np.all(np.linalg.eigvalsh(P) > 0)


def test_one_update_from_waiting_matches_the_closed_form():
    params = TrackerParams(camera_offset_m=[0.12, 0.0])
    pose = np.array([0.5, -0.2, 0.4])
    r, phi = 2.0, 0.15
    dut, context = make(params, measurement=[1.0, r, phi, 0.0], pose=pose)
    new = dut.EvalUniquePeriodicDiscreteUpdate(context)
    mean = new.get_vector(0).value()
    cov = new.get_vector(1).value().reshape(4, 4)
    status = new.get_vector(2).value()
    distance_bearing = new.get_vector(3).value()

    # Closed form: camera at p + R(h) [0.12, 0]; target = camera + r [cos(h+phi), sin(h+phi)].
    h = pose[2]
    cam = pose[:2] + 0.12 * np.array([math.cos(h), math.sin(h)])
    target = cam + r * np.array([math.cos(h + phi), math.sin(h + phi)])
    np.testing.assert_allclose(mean, [*target, 0.0, 0.0], atol=1e-14)
    s_r = params.range_sigma_m + params.range_sigma_coeff_per_m * r**2
    s_b = params.bearing_sigma_rad
    c, s = math.cos(h + phi), math.sin(h + phi)
    R = np.array([[c * c * s_r**2 + s * s * (r * s_b) ** 2, c * s * (s_r**2 - (r * s_b) ** 2)],
                  [c * s * (s_r**2 - (r * s_b) ** 2), s * s * s_r**2 + c * c * (r * s_b) ** 2]])
    np.testing.assert_allclose(cov[:2, :2], R, rtol=1e-12)
    np.testing.assert_allclose(cov[2:, 2:], np.eye(2) * params.initial_velocity_sigma_mps**2)
    np.testing.assert_allclose(cov[:2, 2:], 0.0)
    assert status[0] == float(TrackStatus.TRACKING)
    rel = target - pose[:2]
    phi_c = math.atan2(rel[1], rel[0]) - h
    np.testing.assert_allclose(distance_bearing, [np.hypot(*rel) * math.cos(phi_c), phi_c],
                               atol=1e-14)
    # The context itself is unchanged by evaluating the update (outputs are state).
    assert output(dut, context, "track_status")[0] == float(TrackStatus.WAITING)


def test_a_held_measurement_is_used_once_then_the_track_coasts():
    params = TrackerParams(camera_offset_m=[0.12, 0.0], manoeuvre_acceleration_sigma_mps2=0.0)
    dut, context = make(params, measurement=[1.0, 2.0, 0.0, 0.0])
    simulator = Simulator(dut, context)
    simulator.AdvanceTo(0.05)  # the update at t = 0 has run
    assert output(dut, context, "track_status")[0] == float(TrackStatus.TRACKING)
    P0 = output(dut, context, "target_covariance").reshape(4, 4)
    simulator.AdvanceTo(0.55)  # 5 more updates with the same (stale) frame
    assert output(dut, context, "track_status")[0] == float(TrackStatus.COASTING)
    # Predict-only from t = 0 to 0.5 s: mean unchanged (zero velocity), P = F P F^T + Q chain.
    x = np.array(output(dut, context, "target_estimate"))
    expected = P0
    for _ in range(5):
        _, expected = kalman.predict(np.zeros(4), expected, 0.1, params.acceleration_sigma_mps2)
    P = output(dut, context, "target_covariance").reshape(4, 4)
    np.testing.assert_allclose(P, expected, rtol=1e-12)
    np.testing.assert_allclose(x[:2], [2.12, 0.0], atol=1e-12)


def test_simulation_matches_the_pure_track_manager():
    params = TrackerParams()
    rng = np.random.default_rng(21)
    dut, context = make(params)
    simulator = Simulator(dut, context)
    manager = TrackManager(params)
    state = manager.initial_state()
    meas_port, pose_port = dut.GetInputPort("measurement"), dut.GetInputPort("pose_estimate")
    for k in range(40):
        t = 0.1 * k
        pose = np.array([0.8 * t, 0.1 * t, 0.05 * t])
        target = np.array([1.5 + t, 0.3])
        if 15 <= k < 25:
            m = [0.0, 0.0, 0.0, 0.0]
        else:
            r, b = world_to_measurement(target, pose, params.camera_offset_m)
            m = [1.0, r + 0.02 * rng.standard_normal(), b + 0.005 * rng.standard_normal(), t]
        meas_port.FixValue(context, np.array(m))
        pose_port.FixValue(context, pose)
        simulator.AdvanceTo(t + 0.05)  # runs the update at t with these inputs
        state, _ = manager.step(state, time_s=t, pose=pose, measurement=m)
        np.testing.assert_allclose(output(dut, context, "target_estimate"), state.mean,
                                   rtol=0, atol=1e-12)
        np.testing.assert_allclose(output(dut, context, "target_covariance"),
                                   state.covariance.ravel(), rtol=0, atol=1e-12)
        assert output(dut, context, "track_status")[0] == float(state.status)
        np.testing.assert_allclose(output(dut, context, "target_distance_bearing"),
                                   state.distance_bearing, rtol=0, atol=1e-12)
    assert state.status == TrackStatus.TRACKING
    np.testing.assert_allclose(state.mean[:2], [1.5 + 3.9, 0.3], atol=0.2)


def test_marker_left_of_the_camera_gives_a_positive_controller_bearing():
    params = TrackerParams()
    pose = np.array([1.0, 2.0, -0.7])
    dut, context = make(params, measurement=[1.0, 1.5, 0.2, 0.0], pose=pose)
    Simulator(dut, context).AdvanceTo(0.05)
    d, phi = output(dut, context, "target_distance_bearing")
    assert phi > 0
    target = measurement_to_world(1.5, 0.2, pose, params.camera_offset_m)
    np.testing.assert_allclose(output(dut, context, "target_estimate")[:2], target, atol=1e-12)


def test_nan_measurement_leaves_the_state_finite():
    dut, context = make(measurement=[1.0, math.nan, math.inf, 0.0])
    Simulator(dut, context).AdvanceTo(0.35)
    for name in OUTPUTS:
        assert np.all(np.isfinite(output(dut, context, name))), name
    assert output(dut, context, "track_status")[0] == float(TrackStatus.WAITING)


def test_bad_params_raise_value_error():
    params = TrackerParams()
    params.period_s = -0.1
    with pytest.raises(ValueError, match="period_s"):
        TargetTracker(params)
