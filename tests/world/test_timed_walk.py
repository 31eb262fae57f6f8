"""A person on timed samples in the simulated world: at every sample at its time, still
through a stop, heading held while standing.

The body is PD-tracked (no acceleration feed-forward), so it trails its desired pose by about
m a / k_p = 70 kg x a / 1e4 N/m = 7 mm per m/s^2 of acceleration; the one-step lag of the
discrete plant is compensated (:func:`follower.world.walk_path.timed_knots` ``lead_s``). The
walk here accelerates like a person (0.8 m/s^2 along the path, 90 deg turns on 2 m arcs at
up to 1.5 m/s, i.e. up to 1.1 m/s^2 sideways), so the body stays within 1 cm of the samples.
"""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from follower.conventions import wrap_angle
from follower.evaluation.ground_truth import planar_pose
from follower.scene import PathSpec, PersonSpec, RobotSpec, Scene
from follower.trajectories import synthetic_walk
from follower.world.world import add_world

SAMPLE_PERIOD_S = 0.4
STEP_S = 0.01


def walk_samples() -> np.ndarray:
    """Three legs at 0.8-1.5 m/s (one at 1.49 m/s) with a 90 deg turn on an arc, and a 5 s
    stop after which the person turns 90 deg on the spot and sets off the new way."""
    samples = synthetic_walk(np.random.default_rng(22), legs=3, stop_s=(5.0, 5.0),
                             stop_probability=0.5, turn_radius_m=2.0, accel_mps2=0.8,
                             start_s=0.6)
    samples[:, 0] = np.round(samples[:, 0], 9)
    return samples


@pytest.fixture(scope="module")
def walked(tmp_path_factory):
    """Simulates the walker every plant step: (samples, times, true poses, speeds)."""
    samples = walk_samples()
    scene = Scene(robot=RobotSpec(start_xy_m=[-5.0, -5.0]), passers_by=[
        PersonSpec(name="walker", path=PathSpec(samples_txy=samples.tolist()))])
    builder = DiagramBuilder()
    world = add_world(builder, scene, tmp_path_factory.mktemp("assets"))
    simulator = Simulator(builder.Build())
    plant = world.plant
    context = plant.GetMyContextFromRoot(simulator.get_mutable_context())
    torso = plant.GetBodyByName("walker_body", world.people[0].instance)
    times = np.round(np.arange(STEP_S, samples[-1, 0] + 1.0, STEP_S), 9)
    poses, speeds = [], []
    for t in times:
        simulator.AdvanceTo(t)
        poses.append(planar_pose(plant.EvalBodyPoseInWorld(context, torso)))
        velocity = plant.EvalBodySpatialVelocityInWorld(context, torso).translational()
        speeds.append(math.hypot(velocity[0], velocity[1]))
    return samples, times, np.asarray(poses), np.asarray(speeds)


def stops(samples: np.ndarray) -> list[tuple[float, float]]:
    """(first, last) time of each run of equal samples, the end of the walk excluded."""
    still = np.linalg.norm(np.diff(samples[:, 1:], axis=0), axis=1) < 1e-9
    runs, k = [], 0
    while k < len(still):
        if still[k]:
            j = k
            while j < len(still) and still[j]:
                j += 1
            if j < len(still):
                runs.append((samples[k, 0], samples[j, 0]))
            k = j
        k += 1
    return runs


def test_the_walk_has_a_5_s_stop_turns_and_walking_speeds():
    samples = walk_samples()
    # 5 s standing: 4.4-5 s of it between equal samples (the rest between two samples).
    ((first, last),) = stops(samples)
    assert 4.4 - 1e-9 <= last - first <= 5.0
    speed = np.linalg.norm(np.diff(samples[:, 1:], axis=0), axis=1) / SAMPLE_PERIOD_S
    assert 1.45 <= speed.max() <= 1.5


def test_the_body_is_within_1_cm_of_every_sample_at_its_time(walked):
    samples, times, poses, _ = walked
    at = np.searchsorted(times, samples[:, 0] - 1e-9)
    assert np.all(np.abs(times[at] - samples[:, 0]) < 1e-6)  # every sample time is a step
    error = np.linalg.norm(poses[at, :2] - samples[:, 1:], axis=1)
    assert np.max(error) < 0.01, (np.max(error), samples[np.argmax(error)])
    # Not trivially: the samples move up to 0.6 m apart, and uncompensated the one-step
    # lag alone would be 1.5 cm at the top speed.
    assert np.max(np.linalg.norm(np.diff(samples[:, 1:], axis=0), axis=1)) > 0.5


def test_a_5_s_stop_in_the_samples_is_a_stop_in_the_simulation(walked):
    samples, times, poses, speeds = walked
    ((first, last),) = stops(samples)
    # After 0.3 s of settling (the desired acceleration ends in a step at the stop sample),
    # until the person sets off again at the last sample of the stop.
    during = (times >= first + 0.3) & (times <= last)
    assert during.sum() * STEP_S > 4.0
    assert np.max(speeds[during]) < 0.01
    assert np.ptp(poses[during, 0]) < 0.005 and np.ptp(poses[during, 1]) < 0.005
    walking = (times > first - 2.0) & (times < first - 1.0)
    assert np.min(speeds[walking]) > 0.5  # it was walking before


def test_heading_is_held_while_standing_then_turned_at_the_limited_rate(walked):
    samples, times, poses, _ = walked
    ((first, last),) = stops(samples)
    during = (times >= first) & (times <= last)
    yaw = poses[:, 2]
    arrival = math.atan2(*(samples[samples[:, 0] <= first][-1, 1:] -
                           samples[samples[:, 0] <= first][-3, 1:])[::-1])
    np.testing.assert_allclose(wrap_angle(yaw[during] - arrival), 0.0, atol=2e-3)
    # Setting off at 90 deg to the way it came, the body turns at most 180 deg/s (the default)
    # and ends facing the new way.
    after = (times > last) & (times < last + 3.0)
    rate = np.abs(wrap_angle(np.diff(yaw[after]))) / STEP_S
    assert np.max(rate) <= math.radians(180.0) * 1.1
    new_way = samples[samples[:, 0] > last + 2.0][:2, 1:]
    heading = math.atan2(*(new_way[1] - new_way[0])[::-1])
    assert abs(wrap_angle(yaw[np.searchsorted(times, last + 2.5)] - heading)) < 2e-3
    assert abs(wrap_angle(heading - arrival)) == pytest.approx(math.pi / 2, abs=1e-3)
