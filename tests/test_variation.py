"""Scene variants (follower.variation): deterministic per seed, inside their ranges, plain."""

from pathlib import Path

import numpy as np
import pytest

from follower.scene import load_scene, load_scene_text, scene_to_yaml
from follower.variation import draw_variant

PARK = Path(__file__).resolve().parents[1] / "scenes" / "thesis_park.yaml"


@pytest.fixture(scope="module")
def park():
    return load_scene(PARK)


def test_the_same_seed_draws_the_same_variant_and_another_seed_another(park):
    a, b, c = (scene_to_yaml(draw_variant(park, s)) for s in (5, 5, 6))
    assert a == b
    assert a != c


def test_the_base_scene_is_not_changed(park):
    before = scene_to_yaml(park)
    draw_variant(park, 3)
    assert scene_to_yaml(park) == before


@pytest.mark.parametrize("seed", range(40))
def test_every_draw_stays_inside_its_range(park, seed):
    spec = park.variation
    v = draw_variant(park, seed)
    offsets = np.asarray(v.target.path.waypoints_m) - np.asarray(park.target.path.waypoints_m)
    assert np.all(np.abs(offsets) <= spec.target_waypoint_jitter_m)
    scale = v.target.path.speed_mps / park.target.path.speed_mps
    assert spec.target_speed_scale[0] <= scale <= spec.target_speed_scale[1]
    for before, after in zip(park.passers_by, v.passers_by, strict=True):
        shift = after.path.start_time_s - before.path.start_time_s
        assert after.path.start_time_s >= 0.0
        assert abs(shift) <= spec.passer_start_shift_s + 1e-12
    assert abs(v.target.marker.yaw_deg - park.target.marker.yaw_deg) <= spec.marker_yaw_deg
    factors = [a.intensity / b.intensity
               for a, b in zip(v.follow.camera.lights, park.follow.camera.lights, strict=True)]
    assert max(factors) - min(factors) < 1e-12  # one factor for every light
    assert abs(factors[0] - 1.0) <= spec.light_intensity_fraction
    assert v.faults.image_noise_sigma == spec.image_noise_sigma
    assert v.seed == seed and v.variation is None
    # The others (a marker on carol, obstacles, the robot) are untouched.
    assert v.obstacles == park.obstacles and v.robot == park.robot


def test_the_draws_cover_their_ranges(park):
    """Over 200 seeds the speed factor spans most of [0.8, 1.2] (not a constant)."""
    scales = [draw_variant(park, s).target.path.speed_mps / park.target.path.speed_mps
              for s in range(200)]
    assert min(scales) < 0.82 and max(scales) > 1.18
    assert abs(np.mean(scales) - 1.0) < 0.03


def test_a_variant_is_a_plain_scene_that_loads_back_to_itself(park):
    text = scene_to_yaml(draw_variant(park, 11))
    again = load_scene_text(text, filename="variant.yaml")
    assert again.variation is None
    assert scene_to_yaml(again) == text
    assert scene_to_yaml(draw_variant(again, 11)) == text  # no variation: only the seed


def test_variation_null_varies_nothing_but_the_seed(park):
    plain = load_scene_text("variation: null\ntarget:\n  name: a\n  path: {waypoints_m: "
                            "[[1, 0], [3, 0]]}\n  marker: {}\n", filename="plain.yaml")
    v = draw_variant(plain, 4)
    assert v.seed == 4
    v.seed = plain.seed
    assert scene_to_yaml(v) == scene_to_yaml(plain)


def test_a_leader_s_script_drives_the_same_path_faster_or_slower():
    leader = load_scene(PARK.parent / "leader_robot.yaml")
    scales = []
    for seed in range(5):
        v = draw_variant(leader, seed)
        pairs = list(zip(leader.leader.drive, v.leader.drive, strict=True))
        scale = pairs[1][1].v_mps / pairs[1][0].v_mps  # (the first segment stands)
        scales.append(scale)
        assert leader.variation.target_speed_scale[0] <= scale <= \
            leader.variation.target_speed_scale[1]
        for a, b in pairs:  # same distance and turn per segment
            np.testing.assert_allclose(b.v_mps * b.duration_s, a.v_mps * a.duration_s)
            np.testing.assert_allclose(b.omega_radps * b.duration_s,
                                       a.omega_radps * a.duration_s)
    assert len(set(scales)) == 5
