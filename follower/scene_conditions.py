"""How a run departs from its scene (typed data): the variation a sweep draws each variant
from, and the sensor faults injected into a run. Part of the scene schema
(:mod:`follower.scene_spec` re-exports both); :mod:`follower.variation` draws the variants and
the station injects the faults.
"""

import math
from dataclasses import dataclass, field


@dataclass(kw_only=True)
class VariationSpec:
    """How ``follower sweep`` varies a scene, each run drawing from its own variant seed
    (:mod:`follower.variation`). ``follower run`` never varies a scene; a drawn variant is a
    plain scene (``variation: null``) that reproduces its run.

    Attributes:
        target_waypoint_jitter_m: each waypoint of the target's path moves by up to this in
            x and in y, uniformly (timed samples move as a whole) [m].
        target_speed_scale: [low, high] of the uniform factor on the target's speed.
        passer_start_shift_s: each passer-by's start time shifts by up to this either way
            (never before 0) [s].
        marker_yaw_deg: the target marker's yaw on its wearer, uniform in +-this [deg].
        light_intensity_fraction: every light's intensity scales by one uniform factor in
            1 +- this.
        image_noise_sigma: Gaussian camera noise of the variant, in grey levels (0 = off;
            it sets ``faults.image_noise_sigma``).
    """

    target_waypoint_jitter_m: float = 0.3
    target_speed_scale: list[float] = field(default_factory=lambda: [0.8, 1.2])
    passer_start_shift_s: float = 1.0
    marker_yaw_deg: float = 10.0
    light_intensity_fraction: float = 0.2
    image_noise_sigma: float = 0.0

    def validate(self) -> None:
        for name, high in (("target_waypoint_jitter_m", 2.0), ("passer_start_shift_s", 30.0),
                           ("marker_yaw_deg", 60.0), ("light_intensity_fraction", 0.9),
                           ("image_noise_sigma", 100.0)):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 <= value <= high):
                raise ValueError(f"{name} must be in [0, {high:g}], got {value}")
        low, high = (self.target_speed_scale + [math.nan, math.nan])[:2]
        if len(self.target_speed_scale) != 2 or not (0.1 <= low <= high <= 5.0):
            raise ValueError("target_speed_scale must be [low, high] with 0.1 <= low <= high "
                             f"<= 5, got {self.target_speed_scale}")


@dataclass(kw_only=True)
class FaultsSpec:
    """Sensor faults injected into a run, every draw from the scene's seed
    (:mod:`follower.sensors.faults`; the station puts them between each sensor and its
    port). All zero or empty (the default): no fault system is built and a run is exactly
    the fault-free one.

    Attributes:
        camera_blackouts_s: ``[[t0, t1], ...]``: the camera delivers no image from t0 to
            t1 [s] (0 <= t0 < t1 <= 3600; at most 100 windows; a cable pulled, the lens
            covered). Each missing frame reaches the detector as an all-black frame.
        frame_drop_probability: each frame is independently lost with this probability
            [0, 1] (a USB or network camera missing frames); a lost frame is black.
        image_noise_sigma: Gaussian noise added to every camera frame, in grey levels of
            0-255, [0, 100] (0 = off).
        lidar_beam_dropout_probability: each beam of each scan independently returns
            nothing (reads ``max_range_m``, like a beam on glass or black cloth) with this
            probability [0, 1].
        lidar_extra_noise_sigma_m: Gaussian range noise added to every return on top of the
            lidar's own ``range_noise_std_m``, [0, 1] m; a return stays within
            [0, max_range_m].
        encoder_noise_rad: Gaussian noise on every wheel-angle reading (each wheel, each
            reading independently, not accumulated), [0, 0.1] rad (a 4096-count encoder
            quantises to 0.0015 rad).
        wheel_slip_fraction: the wheels turn this fraction more than the ground they cover
            (drive slip), so the odometry reads every wheel's travel this much long: the
            encoders report ``(1 + f)`` times the wheel angle, [-0.5, 0.5] (negative: the
            wheels skid and read short). A straight drive of length L then ends with an
            odometry error of ``f L``.
    """

    camera_blackouts_s: list[list[float]] = field(default_factory=list)
    frame_drop_probability: float = 0.0
    image_noise_sigma: float = 0.0
    lidar_beam_dropout_probability: float = 0.0
    lidar_extra_noise_sigma_m: float = 0.0
    encoder_noise_rad: float = 0.0
    wheel_slip_fraction: float = 0.0

    MAX_BLACKOUTS = 100

    def validate(self) -> None:
        from follower.ranges import Range, check_ranges

        check_ranges(self, "FaultsSpec", {
            "frame_drop_probability": Range(0.0, 1.0),
            "image_noise_sigma": Range(0.0, 100.0),
            "lidar_beam_dropout_probability": Range(0.0, 1.0),
            "lidar_extra_noise_sigma_m": Range(0.0, 1.0),
            "encoder_noise_rad": Range(0.0, 0.1),
            "wheel_slip_fraction": Range(-0.5, 0.5),
        })
        if len(self.camera_blackouts_s) > self.MAX_BLACKOUTS:
            raise ValueError(f"camera_blackouts_s: at most {self.MAX_BLACKOUTS} windows, got "
                             f"{len(self.camera_blackouts_s)}")
        for i, window in enumerate(self.camera_blackouts_s):
            if not (len(window) == 2 and all(math.isfinite(t) for t in window)
                    and 0.0 <= window[0] < window[1] <= 3600.0):
                raise ValueError(f"camera_blackouts_s[{i}] must be [t0, t1] with 0 <= t0 < t1 "
                                 f"<= 3600 s, got {window}")

    def camera(self) -> bool:
        """True if a camera fault is set (blackouts or frame drops; noise is apart)."""
        return bool(self.camera_blackouts_s) or self.frame_drop_probability > 0.0

    def lidar(self) -> bool:
        """True if a lidar fault is set."""
        return self.lidar_beam_dropout_probability > 0.0 or self.lidar_extra_noise_sigma_m > 0.0

    def encoders(self) -> bool:
        """True if an encoder fault is set."""
        return self.encoder_noise_rad > 0.0 or self.wheel_slip_fraction != 0.0
