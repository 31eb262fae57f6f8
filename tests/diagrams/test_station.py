"""The station and the stacks: named Diagrams, ports exported by name, composed one way."""

from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram

from diagrams.follow import build
from diagrams.follower_stack import build_follower_stack
from diagrams.station import build_station
from follower.scene import load_scene

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def park(tmp_path_factory):
    return load_scene(ROOT / "scenes" / "thesis_park.yaml"), tmp_path_factory.mktemp("assets")


def port_names(system, kind):
    count = system.num_input_ports() if kind == "in" else system.num_output_ports()
    get = system.get_input_port if kind == "in" else system.get_output_port
    return {get(i).get_name() for i in range(count)}


def test_the_station_exports_the_robot_s_sensors_actuation_and_ground_truth(park):
    scene, assets = park
    station = build_station(scene, asset_dir=assets)
    assert station.diagram.get_name() == "station"
    assert port_names(station.diagram, "in") == {"robot.velocity_command"}
    outputs = port_names(station.diagram, "out")
    assert {"robot.color_image", "robot.scan", "robot.scan_time", "robot.wheel_angles",
            "robot.applied_velocity", "robot.clearance", "query_object", "robot.pose_true",
            "target.marker.pose_true", "person.alice.pose_true", "person.bob.pose_true"} <= outputs
    assert station.diagram.GetOutputPort("robot.scan").size() == station.lidar.num_beams
    assert station.lidar.seed == scene.seed  # derived, not from the scene's lidar block


def test_the_follower_stack_is_a_diagram_with_the_stage_ports(park):
    scene, assets = park
    station = build_station(scene, asset_dir=assets)
    stack = build_follower_stack(scene, station.geometry, station.lidar)
    assert stack.diagram.get_name() == "follower"
    assert port_names(stack.diagram, "in") == {"color_image", "scan", "scan_time",
                                               "wheel_angles"}
    assert {"velocity_command", "pose_estimate", "measurement", "target_estimate",
            "track_status", "target_distance_bearing", "steering", "people",
            "update_source"} <= port_names(stack.diagram, "out")
    # Derived parameters come from one source each.
    p = stack.params
    assert p.tracker.camera_offset_m == station.geometry.camera_xy_B_m
    assert p.vfh.robot_radius_m == station.geometry.footprint_radius_m
    assert p.tracker.period_s == p.controller.period_s == 1.0 / p.detector.rate_hz
    step = scene.time_step_s
    np.testing.assert_allclose([p.tracker.offset_s, p.planner_offset_s, p.controller.offset_s],
                               np.array([1, 2, 3]) * step + p.detector.offset_s)


def test_the_follow_diagram_is_the_station_and_the_stack_as_two_boxes(park):
    scene, assets = park
    follow = build(scene, asset_dir=assets)
    boxes = {s.get_name() for s in follow.diagram.GetSystems() if isinstance(s, Diagram)}
    assert boxes == {"station", "follower"}
    top = follow.diagram.GetGraphvizString(max_depth=1)
    assert top.count("<B>Diagram</B>") == 3  # the root, the station and the follower
    assert follow.meta["robot"]["camera_xyz_B_m"] == list(follow.station.geometry.camera_xyz_B_m)


def test_an_undriven_station_stands_still(park):
    scene, assets = park
    station = build_station(scene, asset_dir=assets)
    simulator = Simulator(station.diagram)
    simulator.AdvanceTo(1.0)
    pose = station.diagram.GetOutputPort("robot.pose_true").Eval(simulator.get_context())
    np.testing.assert_allclose(pose, 0.0, atol=1e-4)
