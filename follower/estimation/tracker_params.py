"""Parameters of the target tracker (:mod:`follower.estimation.target_tracker`).

Pure module. (No ``from __future__ import annotations``: ``yaml_load_typed`` needs real
types.)
"""

import math
from dataclasses import dataclass, field


@dataclass(kw_only=True)
class TrackerParams:
    """Parameters of the target tracker (filter noise, gate and track management).

    Range noise grows with range like the pinhole range of eq. 3.5 (``d = f X / x``, a pixel
    error ``sigma_px`` on the side ``x`` gives ``sigma_d = d^2 sigma_px / (f X)``):
    ``sigma_range = range_sigma_m + range_sigma_coeff_per_m * range^2``. The defaults are
    fitted to the detections of the standard 512 px, 60 deg camera and 0.10 m ArUco marker
    (2 230 detections of five park, crowd and person_stops runs against the true marker
    pose): range RMS 0.009 m at 0.8 m, 0.011 at 1.2, 0.015 at 1.6, 0.028 at 2.2 and 0.036 at
    3 m, i.e. ``0.006 + 0.005 r^2`` (the coefficient is a corner error of ``0.22 px / (443 px
    * 0.10 m)``); bearing 0.001-0.003 rad (1 sigma), 0.003 where the marker turns. A
    filter told the noise is larger than it is smooths more than it needs to: with the
    former ``0.01 + 0.011 r^2`` and 0.005 rad the velocity lagged a brisk stop by 0.3 s.

    Attributes:
        period_s: update period [s] (the camera rate).
        offset_s: time of the first update [s]: one plant step after the detector's, so the
            tracker uses the frame of the same period rather than the one before (a period
            of latency).
        camera_offset_m: (x, y) of the camera's optical centre in B [m]; the follow diagram
            sets it from the robot model's ``camera_optical`` frame (a scene cannot).
        range_sigma_m: range noise floor [m] (1 sigma).
        range_sigma_coeff_per_m: quadratic range-noise coefficient [1/m]: adds
            ``coeff * range^2`` to the range sigma.
        bearing_sigma_rad: bearing noise [rad] (1 sigma); becomes ``range * sigma`` across
            the line of sight.
        acceleration_sigma_mps2: target acceleration noise [m/s^2] (1 sigma, discrete
            white-noise acceleration) of the walking model.
        manoeuvre_acceleration_sigma_mps2: the same of the manoeuvring model of the IMM
            (:mod:`follower.estimation.imm`) [m/s^2]; 0: one model, the plain
            constant-velocity filter. With 3.0 the velocity follows a brisk stop within
            ~0.1 s, where the walking model alone is ~0.3 s late (a robot following at
            1 m then ends closer than 0.85 m behind her), while a track coasting through an
            occlusion keeps the walking model's smooth velocity.
        walking_mode_s: how long the walking model lasts on average [s] (the IMM's mode
            chain).
        manoeuvre_mode_s: how long a manoeuvre (a stop, a start, a turn) lasts on
            average [s].
        manoeuvre_velocity: the estimate reports the manoeuvring model's velocity (its
            position stays the IMM's mix; the filter itself is unchanged). At 20 Hz and
            ~1 cm of noise a stop hardly tells the models apart (a 1 m/s^2 deceleration
            moves her 1.3 mm a frame off the constant-velocity prediction), so the
            manoeuvring model's probability stays ~0.1 through it and the mix's velocity
            follows the walking model's, ~0.09 m/s too fast while she slows; the
            manoeuvring model's is half as late (replayed detections of person_stops and
            park runs: bias while she slows +0.088 -> +0.043 m/s, while she starts
            -0.087 -> -0.060 m/s, walking steadily the same +0.003 m/s, its noise 0.061 ->
            0.073 m/s). The feed-forward and the braking cap follow her stops with it,
            and the follow law's ``reaction_time_s`` is 0.24 s with it (0.27 without):
            park, 50 variants, mean distance 1.1215 -> 1.1149 m (40 better, 10 worse) and
            the closest to her 0.875 -> 0.881 m (median); person_stops 1.111 -> 1.097 m, the
            closest in each run 0.893 -> 0.915 m (median), of all 50 0.858 -> 0.854 m.
        initial_velocity_sigma_mps: velocity uncertainty [m/s] (1 sigma) of a newly
            (re-)initialised track.
        gate_mahalanobis_sq: gate on the squared Mahalanobis distance of the innovation
            (chi-square, 2 dof: 13.8 = 99.9 %, 9.21 = 99 %) [1].
        gate_min_radius_m: a measurement this close [m] to the prediction is always
            accepted (a manoeuvring target lags a constant-velocity model; the Mahalanobis
            test alone would reject it when the measurement noise is small).
        gate_max_track_sigma_m: for the gate only, the track's own position uncertainty
            (``H P H^T``) is capped at this standard deviation [m]: a coasting track's gate
            stops growing, so it cannot jump to another marker 1-2 m away; the covariance
            itself still grows until the track is lost, and a lost track is re-acquired
            anywhere.
        lost_position_sigma_m: the track is lost when the largest position standard
            deviation exceeds this [m].
        max_coast_time_s: the track is lost after this long [s] without an accepted
            measurement.
        lost_extrapolation_s: when the track is lost, its estimate falls back to the last
            accepted position moved this long [s] along the last velocity, and holds there
            (a constant-velocity coast of ``max_coast_time_s`` lands metres off when the
            target turned while unseen; where it was last seen is where a search finds it
            again).
        reference_distance_m: where the estimate sits (straight ahead of the robot) before
            the first detection [m].
        lidar_updates: while the marker is not seen, update a live track from the lidar's
            person candidate near the prediction (:mod:`follower.perception.lidar_people`).
        lidar_sigma_m: position noise of a lidar candidate [m] (1 sigma; it is the body's
            surface, which can be a body radius off the marker when the person turns).
        lidar_ambiguity_radius_m: a lidar update needs exactly one candidate this close to
            the prediction [m]; two (a passer-by beside the target, a pillar) give none.
        max_lidar_only_s: the lidar keeps the track up to this long [s] after the last
            marker confirmation; then the track coasts and is lost (identity comes only from
            the marker).
        lidar_occluder_margin_m: a candidate at least this much nearer the robot than the
            prediction, within ``lidar_occluder_half_width_m`` of its line of sight, is
            someone passing in front of the target (who hides it from the lidar too): no
            lidar update that step [m].
        lidar_static_min_speed_mps: a track moving at least this fast is none of the
            standing candidates (a pillar as thin as a person, someone standing): they are
            left out of its lidar update and do not make the gate ambiguous [m/s]. 0.25
            (``lidar_standing_speed_mps``: a track that walks is none of those that stand):
            at 0.4, park variant 49 lost her where she slowed into the corner at (9, -6.5)
            with carol and the tree trunk 0.7 m away (no lidar update for a second, then
            she turned while the track coasted); 50 park variants: 49 -> 50 successes,
            1.207 -> 1.203 m; crowd, u_turn, person_stops, doorway, empty and leader_robot
            (10 variants each) the same.
        lidar_standing_speed_mps: a candidate slower than this stands [m/s].
        lidar_velocity_sigma_mps: a lidar update with the candidate's velocity known also
            measures the velocity, with this noise (1 sigma) [m/s]; 0: position only. The
            measured velocity is the average over 0.3-0.6 s (people_motion), a few cm/s
            noisy but late in a turn: 0.3 m/s. Without it a person who turns round on the
            spot is lost (the prediction runs on; tests/estimation/test_tracker_lidar.py).
        lidar_velocity_gate_mps: a candidate whose velocity differs from the track's by
            more than this is someone else (a passer-by crossing its way) [m/s]. 0.8 (16
            crowd variants: 1.2 let a diagonal crosser 0.9 m/s off take a coasting track;
            park, u_turn and doorway the same either way).
        lidar_occluder_half_width_m: how far from the line of sight a body still hides the
            target [m] (two body radii: bob's 0.25 m covers half of alice's 0.4 m width).
        lidar_continuity_m: a candidate that, moved back along its own velocity, lies this
            close to the candidate of the last lidar update (at most 0.5 s before) is the
            same body [m]: it is neither an occluder nor too fast for the velocity gate (a
            person turning back towards the robot comes nearer on the line of sight, and
            faster than the constant-velocity track can turn). 0: no continuity.
        lidar_continues_marker: a candidate that continues the last accepted marker
            measurement likewise (moved back to its stamp, within ``lidar_continuity_m`` of
            the estimate then) is the same body too (off: only the last lidar update's; the
            first lidar update after the marker turns away with her, in a turn, is then
            velocity-gated against a track that has not turned: doorway variant 19, lost
            for 8.6 s, RMSE 1.92 m; with it 0.11 m). Session 15, 50 variants: doorway p95
            RMSE 0.93 -> 0.66 m (2 runs better, the rest the same to the bit); crowd, park
            (50), person_stops (20) and u_turn (10 against HEAD) the same to the bit.
        lidar_velocity_check_m: a candidate's velocity is measured only if, moved back along
            it, the candidate lands this close to the last lidar update's (at most 0.5 s
            before) [m]: a body missed in the earlier scan of the velocity's pair is paired
            with something else (2.4 m/s off in a park run). 0.12 m allows 1.2 m/s between
            the window's average and the last 0.1 s. 0: no check. With no lidar update
            before, the velocity must pass the gate on the track's velocity instead.
        lidar_merge_gap_m: two candidates within ``lidar_ambiguity_radius_m`` of the
            prediction and this close to each other [m] may merge into one cluster (a
            passer-by walking through her place, park variant 3), whose centre may be
            either's (or into one too wide for a person: none), or one may hide the other
            from the lidar. 0: no merges. 1.6, twice ``lidar_ambiguity_radius_m``: any two
            there (crowd variant 11: fay, 0.84 m from alice in the last scan with both,
            then hid her; her velocity paired her with alice's earlier place, and the
            track went off with her at 0.7, the distance at which two bodies touch).
        lidar_merge_hold_s: for this long after such a close pair [s], one candidate near
            the prediction gives no lidar update (the track coasts on its own velocity, or
            follows the marker): a merge lasts while one walks through the other (0.8 s
            for two walkers crossing at 1 m/s).
        lidar_pair_until_standing: a close pair with members of unknown velocity (just
            seen) holds only until they are measured standing
            (:func:`~follower.estimation.lidar_candidates.note_ambiguity`): a door's jamb
            end, seen first as she walks past it, is no one who could merge with her. Off
            (sessions 21-22): any pair holds (doorway variant 21 loses her for 3.7 s, RMSE
            1.0 m; on: 0.14 m, the doorway's p95 RMSE over variants 0-49 0.21 -> 0.18 m).
        marker_override_frames: the marker, seen this many frames in a row (each within
            ``marker_override_radius_m`` of the one before, at most a frame missed between
            them) and gated out of a track the lidar has carried since the marker last
            confirmed it, re-initialises the track there: the lidar does not know whom it
            follows, the marker does (a passer-by who walks through the target's place
            while hiding her marker takes the lidar's track along; park variant 3, crowd
            variant 17). A track only coasting since its last confirmation keeps its gate
            (another marker in view does not capture it). 0: never.
        marker_override_radius_m: how far one gated marker position may lie from the one
            a frame before and still count as the same marker [m] (a 1.5 m/s walker
            moves 0.15 m a frame, the range noise at 5 m is 0.3 m).
    """

    period_s: float = 0.1
    offset_s: float = 0.0
    camera_offset_m: list[float] = field(default_factory=lambda: [0.0, 0.0])
    range_sigma_m: float = 0.006
    range_sigma_coeff_per_m: float = 0.005
    bearing_sigma_rad: float = 0.003
    acceleration_sigma_mps2: float = 0.7
    manoeuvre_acceleration_sigma_mps2: float = 3.0
    walking_mode_s: float = 5.0
    manoeuvre_mode_s: float = 1.0
    manoeuvre_velocity: bool = True
    initial_velocity_sigma_mps: float = 1.0
    gate_mahalanobis_sq: float = 13.8
    gate_min_radius_m: float = 0.5
    gate_max_track_sigma_m: float = 0.3
    lost_position_sigma_m: float = 1.0
    max_coast_time_s: float = 3.0
    lost_extrapolation_s: float = 0.5
    reference_distance_m: float = 1.0
    lidar_updates: bool = True
    lidar_sigma_m: float = 0.1
    lidar_ambiguity_radius_m: float = 0.8
    max_lidar_only_s: float = 10.0
    lidar_occluder_margin_m: float = 0.35
    lidar_occluder_half_width_m: float = 0.4
    lidar_static_min_speed_mps: float = 0.25
    lidar_standing_speed_mps: float = 0.25
    lidar_velocity_gate_mps: float = 0.8
    lidar_velocity_sigma_mps: float = 0.3
    lidar_continuity_m: float = 0.25
    lidar_continues_marker: bool = True
    lidar_velocity_check_m: float = 0.12
    lidar_merge_gap_m: float = 1.6
    lidar_merge_hold_s: float = 1.0
    lidar_pair_until_standing: bool = True
    marker_override_frames: int = 3
    marker_override_radius_m: float = 0.4

    def validate(self) -> None:
        """Raises ValueError naming the first bad field.

        Ranges: ``period_s`` [1e-3, 10], ``offset_s`` [0, 10], ``range_sigma_m``
        [1e-4, 10], ``range_sigma_coeff_per_m`` [0, 1], ``bearing_sigma_rad`` [1e-5, 1],
        ``acceleration_sigma_mps2`` and ``manoeuvre_acceleration_sigma_mps2`` [0, 20],
        ``walking_mode_s`` and ``manoeuvre_mode_s`` [0.01, 3600],
        ``initial_velocity_sigma_mps`` [1e-3, 20],
        ``gate_mahalanobis_sq`` [0.01, 1e9] (1e9: no gate), ``gate_min_radius_m`` [0, 10],
        ``gate_max_track_sigma_m`` [1e-3, 10], ``lost_position_sigma_m`` [1e-3, 100],
        ``max_coast_time_s`` [0.01, 3600], ``lost_extrapolation_s`` [0, 60],
        ``reference_distance_m`` [0.1, 10], ``camera_offset_m`` within 10 m,
        ``lidar_sigma_m`` [1e-3, 10], ``lidar_ambiguity_radius_m`` [0, 10],
        ``max_lidar_only_s`` [0, 600], ``lidar_occluder_margin_m`` and
        ``lidar_occluder_half_width_m``, ``lidar_static_min_speed_mps``,
        ``lidar_standing_speed_mps``, ``lidar_velocity_gate_mps``,
        ``lidar_velocity_sigma_mps``, ``lidar_continuity_m``, ``lidar_velocity_check_m`` and
        ``marker_override_radius_m`` [0, 10], ``marker_override_frames`` an integer in
        [0, 100], ``lidar_merge_gap_m`` [0, 10], ``lidar_merge_hold_s`` [0, 60].
        """
        from follower.ranges import Range, check_ranges

        check_ranges(self, "TrackerParams", {
            "period_s": Range(1e-3, 10.0), "offset_s": Range(0.0, 10.0),
            "range_sigma_m": Range(1e-4, 10.0),
            "range_sigma_coeff_per_m": Range(0.0, 1.0),
            "bearing_sigma_rad": Range(1e-5, 1.0),
            "acceleration_sigma_mps2": Range(0.0, 20.0),
            "manoeuvre_acceleration_sigma_mps2": Range(0.0, 20.0),
            "walking_mode_s": Range(0.01, 3600.0),
            "manoeuvre_mode_s": Range(0.01, 3600.0),
            "initial_velocity_sigma_mps": Range(1e-3, 20.0),
            "gate_mahalanobis_sq": Range(0.01, 1e9),
            "gate_min_radius_m": Range(0.0, 10.0),
            "gate_max_track_sigma_m": Range(1e-3, 10.0),
            "lost_position_sigma_m": Range(1e-3, 100.0),
            "max_coast_time_s": Range(0.01, 3600.0),
            "lost_extrapolation_s": Range(0.0, 60.0),
            "reference_distance_m": Range(0.1, 10.0),
            "camera_offset_m": Range(-10.0, 10.0),
            "lidar_sigma_m": Range(1e-3, 10.0),
            "lidar_ambiguity_radius_m": Range(0.0, 10.0),
            "max_lidar_only_s": Range(0.0, 600.0),
            "lidar_occluder_margin_m": Range(0.0, 10.0),
            "lidar_occluder_half_width_m": Range(0.0, 10.0),
            "lidar_static_min_speed_mps": Range(0.0, 10.0),
            "lidar_standing_speed_mps": Range(0.0, 10.0),
            "lidar_velocity_gate_mps": Range(0.0, 10.0),
            "lidar_continuity_m": Range(0.0, 10.0),
            "lidar_velocity_check_m": Range(0.0, 10.0),
            "lidar_velocity_sigma_mps": Range(0.0, 10.0),
            "marker_override_radius_m": Range(0.0, 10.0),
            "lidar_merge_gap_m": Range(0.0, 10.0),
            "lidar_merge_hold_s": Range(0.0, 60.0),
            "marker_override_frames": Range(0, 100, integer=True),
        })
        positive = (
            "period_s",
            "range_sigma_m",
            "bearing_sigma_rad",
            "initial_velocity_sigma_mps",
            "gate_mahalanobis_sq",
            "gate_max_track_sigma_m",
            "lost_position_sigma_m",
            "max_coast_time_s",
            "reference_distance_m",
            "lidar_sigma_m",
            "lidar_ambiguity_radius_m",
            "walking_mode_s",
            "manoeuvre_mode_s",
        )
        non_negative = ("range_sigma_coeff_per_m", "acceleration_sigma_mps2",
                        "manoeuvre_acceleration_sigma_mps2", "gate_min_radius_m",
                        "offset_s", "lost_extrapolation_s", "max_lidar_only_s")
        for name in positive + non_negative:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"TrackerParams.{name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"TrackerParams.{name} must be finite, got {value!r}")
            if name in positive and not value > 0.0:
                raise ValueError(f"TrackerParams.{name} must be > 0, got {value!r}")
            if name in non_negative and value < 0.0:
                raise ValueError(f"TrackerParams.{name} must be >= 0, got {value!r}")
        offset = self.camera_offset_m
        if (
            not isinstance(offset, list | tuple)
            or len(offset) != 2
            or not all(isinstance(v, int | float) and math.isfinite(v) for v in offset)
        ):
            raise ValueError(
                f"TrackerParams.camera_offset_m must be two finite numbers [x, y], got {offset!r}"
            )

    def range_sigma(self, range_m: float) -> float:
        """Range standard deviation [m] at ``range_m``."""
        return self.range_sigma_m + self.range_sigma_coeff_per_m * range_m**2
