"""Scene variants for sweeps: one plain scene per variant seed, drawn from ``variation:``.

:func:`draw_variant` returns a copy of a scene with, drawn from
``numpy.random.default_rng([VARIATION_STREAM, variant_seed])`` in this fixed order:

1. the target's path: each waypoint moved by ``U(-j, j)`` in x and in y
   (``j = target_waypoint_jitter_m``; a timed path moves as a whole by one such offset);
2. the target's speed times ``U(low, high)`` (``target_speed_scale``; a timed path's
   clock runs that much faster; a leader robot's script drives the same path that much
   faster);
3. each passer-by's start time plus ``U(-s, s)``, never before 0 (``passer_start_shift_s``);
4. the target marker's yaw on its wearer, ``U(-y, y)`` degrees (``marker_yaw_deg``);
5. one factor ``U(1 - f, 1 + f)`` on every light's intensity (``light_intensity_fraction``);

and ``faults.image_noise_sigma`` set to ``image_noise_sigma``. The variant's ``seed`` is the
variant seed (so the lidar's range noise, and every other draw of the run, differ between
variants), and its ``variation`` is ``null``: it is a plain scene, and ``follower run`` on it
(written with :func:`follower.scene.scene_to_yaml`) reproduces the sweep's run bit for bit.
Draws are made even where they change nothing (no passers-by, a leader), so a variant's
draws do not depend on which parts a scene has.
"""

import copy
import dataclasses

import numpy as np

from follower.scene_spec import Scene

VARIATION_STREAM = 0x56A12
"""First word of every variant's random stream (apart from the run's other draws)."""


def variant_rng(variant_seed: int) -> np.random.Generator:
    return np.random.default_rng([VARIATION_STREAM, int(variant_seed)])


def draw_variant(scene: Scene, variant_seed: int) -> Scene:
    """The variant of ``scene`` for ``variant_seed`` (a new Scene; ``scene`` is unchanged).

    A scene with ``variation: null`` gives itself with only the seed changed.
    """
    if variant_seed < 0:
        raise ValueError(f"variant seed must be >= 0, got {variant_seed}")
    variant = copy.deepcopy(scene)
    variant.seed = int(variant_seed)
    spec = scene.variation
    variant.variation = None
    if spec is None:
        return variant
    rng = variant_rng(variant_seed)
    j = spec.target_waypoint_jitter_m
    target = variant.target
    waypoints = target.path.waypoints_m if target is not None else []
    jitter = rng.uniform(-j, j, size=(max(len(waypoints), 1), 2))
    speed = rng.uniform(*spec.target_speed_scale)
    shifts = rng.uniform(-spec.passer_start_shift_s, spec.passer_start_shift_s,
                         size=len(variant.passers_by))
    marker_yaw = rng.uniform(-spec.marker_yaw_deg, spec.marker_yaw_deg)
    light = rng.uniform(1.0 - spec.light_intensity_fraction, 1.0 + spec.light_intensity_fraction)

    if variant.leader is not None:  # the leader's script, driven faster or slower
        variant.leader.drive = [dataclasses.replace(
            seg, duration_s=seg.duration_s / speed, v_mps=seg.v_mps * speed,
            omega_radps=seg.omega_radps * speed) for seg in variant.leader.drive]
    if target is not None:
        path = target.path
        samples = getattr(path, "samples_txy", None)
        if samples:  # a timed path: moved as a whole, its clock scaled
            t0 = samples[0][0]
            path.samples_txy = [[t0 + (t - t0) / speed, x + jitter[0, 0], y + jitter[0, 1]]
                                for t, x, y in samples]
        else:
            path.waypoints_m = [[float(x + dx), float(y + dy)]
                                for (x, y), (dx, dy) in zip(waypoints, jitter, strict=False)]
            path.speed_mps = float(path.speed_mps * speed)
    for person, shift in zip(variant.passers_by, shifts, strict=True):
        _shift_start(person.path, float(shift))
    placement = variant.target_marker()
    if placement is not None:
        placement.yaw_deg = float(placement.yaw_deg + marker_yaw)
    camera = variant.follow.camera
    camera.lights = [dataclasses.replace(light_params, intensity=light_params.intensity * light)
                     for light_params in camera.lights]
    variant.faults.image_noise_sigma = float(spec.image_noise_sigma)
    return variant


def _shift_start(path, shift_s: float) -> None:
    samples = getattr(path, "samples_txy", None)
    if samples:
        shift_s = max(shift_s, -samples[0][0])
        path.samples_txy = [[t + shift_s, x, y] for t, x, y in samples]
    else:
        path.start_time_s = max(0.0, float(path.start_time_s + shift_s))
