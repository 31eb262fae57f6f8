"""Track management around the constant-velocity filter (SPEC §3.4, design rules 1-2).

The filter is the thesis's constant-velocity Kalman filter, or (the default) the IMM of two
of them, a walking and a manoeuvring one (:mod:`follower.estimation.imm`,
``manoeuvre_acceleration_sigma_mps2`` > 0): every prediction and update below acts on both
models, and ``mean`` / ``covariance`` (the outputs, the gates) are their combination.

One track, one target, never switched (rule 1): a Mahalanobis gate rejects measurements
inconsistent with the track (another marker, a reflection); while the marker is not seen the
filter predicts only; the track is declared lost when its position uncertainty passes a bound
or it has coasted too long, and is then re-acquired from the next measurement anywhere
(rule 2: the robot finds the target again once it comes back into view).

The gate, for a measurement ``z`` (in ``W``) with covariance ``R`` and innovation
``y = z - H x``: accept if ``|y| <= gate_min_radius_m`` (a manoeuvring target lags the
constant-velocity prediction) or if ``y^T (cap(H P H^T) + R)^-1 y <= gate_mahalanobis_sq``,
where ``cap`` clips the track's position variance at ``gate_max_track_sigma_m^2`` so the gate
of a coasting track stops growing (it is "near the prediction"); the filter's own ``P`` is not
capped.

Status machine (:class:`follower.conventions.TrackStatus`, numeric values are part of
the output contract)::

    WAITING  --first usable measurement-------------------------------> TRACKING
    TRACKING --measurement accepted by the gate----------------------> TRACKING
    TRACKING --no measurement, or rejected by the gate---------------> COASTING
    COASTING --measurement accepted by the gate (near the prediction)-> TRACKING
    TRACKING or COASTING, carried by the lidar since the last marker confirmation
             --the marker gated out marker_override_frames in a row--> TRACKING, re-initialised
               (consistent among themselves)                            at the marker
    COASTING --sqrt(lambda_max(P_xy)) > lost_position_sigma_m
               or time since last accepted > max_coast_time_s---------> LOST
    LOST     --any usable measurement (re-initialise at it)-----------> TRACKING

A *measurement* there is the marker's, or, while the marker gives none accepted, a lidar
person candidate (``people_W``): a live track (TRACKING or COASTING) whose last marker
confirmation is at most ``max_lidar_only_s`` old is updated from the candidate near its
prediction, when exactly one lies within ``lidar_ambiguity_radius_m`` and it passes the gate
(with ``R = lidar_sigma_m^2 I``). Two candidates there (a passer-by beside the target) give
no update, and neither does a lone candidate in front of the prediction on its line of
sight (``lidar_occluder_margin_m`` nearer, within ``lidar_occluder_half_width_m`` of the
line: a passer-by stepping between robot and target hides the target from the lidar as from
the camera, and would otherwise be the one candidate near the prediction). With the candidates'
velocities (``people_velocity_W``, :mod:`follower.perception.people_motion`): a coasting
track (not updated at the last step) is picked up again only by a candidate that moves like
it, within ``lidar_velocity_gate_mps`` of its velocity (a passer-by crossing its way after
hiding the target is not it; a track updated at every step follows the target through a
turn on the spot, whose velocity reverses); and of two or more candidates near the
prediction of a track walking at ``lidar_static_min_speed_mps`` or more, those slower than
``lidar_standing_speed_mps`` are not it (a pillar as thin as a person, someone standing by
the path: walking past them is not ambiguous). Two candidates there within
``lidar_merge_gap_m`` of each other may merge into one cluster (a passer-by walking
through her place): for ``lidar_merge_hold_s`` after, one candidate there is no lidar
update. A candidate that continues the last lidar update's (moved back along its
velocity) is that body: no occluder, not velocity-gated (``lidar_continues_marker``: the
last marker's too).
With ``lidar_velocity_sigma_mps`` > 0 the update measures the candidate's velocity too.
The lidar never starts or re-acquires a track: identity comes only from the marker. Past
``max_lidar_only_s`` without the marker the track coasts and is lost as above. And when the
marker, seen again, is gated out of a track the lidar has carried, a few frames in a row and
in one place, the lidar has followed someone else (a passer-by walking through the target's
place while hiding her marker): the marker re-initialises the track
(``marker_override_frames``), with the velocity of those frames.
``TrackState.source`` says which sensor updated the track at each step (UpdateSource).

While WAITING the estimate sits ``reference_distance_m`` straight ahead of the robot with
zero velocity, so the controller sees zero distance error and zero bearing: a robot that has
not seen the target yet stays put. When the track is lost, the estimate falls back to the
last accepted position moved ``lost_extrapolation_s`` along the last velocity, and holds
there with zero velocity (the robot searches where the target was last seen); the
covariance is frozen.

A measurement is usable when ``valid`` is set, its stamp is finite and newer than the last
stamp used (one frame is never used twice, whether it was accepted or gated out), and range
and bearing are finite with ``range > 0``. A NaN or infinite measurement is rejected without
touching the filter. Each measurement is converted into ``W`` with the robot pose at its
stamp (linear interpolation between the pose stored at the previous step and the current
one), the filter is predicted to the stamp, updated, and predicted on to the step time.

Pure module: numpy only, no pydrake. (No ``from __future__ import annotations`` here:
``pydrake.common.yaml.yaml_load_typed`` reads ``dataclasses.fields(...).type``, which that
import turns into strings, and then fails on ``list[float]`` fields.)
"""

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from follower.conventions import (
    MEAS_BEARING,
    MEAS_RANGE,
    MEAS_STAMP,
    MEAS_VALID,
    MEASUREMENT_SIZE,
    TrackStatus,  # defined in conventions; importable from here too
    UpdateSource,
)
from follower.estimation import imm, kalman
from follower.estimation.lidar_candidates import (  # noqa: F401 (standing_and_off: the API)
    close_pair,
    finite_candidates,
    merge_held,
    note_ambiguity,
    occluders,
    same_body,
    standing_and_off,
    velocity_fits,
)
from follower.estimation.target_geometry import (
    interpolate_pose,
    measurement_to_world,
    point_ahead,
    target_distance_bearing,
)
from follower.estimation.track_state import StepReport, TrackState  # noqa: F401 (the API)
from follower.estimation.tracker_params import TrackerParams  # noqa: F401 (part of the API)

#: Slack on time comparisons, so accumulated round-off in periodic times does not decide.
_TIME_TOLERANCE_S = 1e-9


def _is_finite(values) -> bool:
    return bool(np.all(np.isfinite(np.asarray(values, dtype=float))))


class TrackManager:
    """The tracker's step function over a :class:`TrackState` (pure; see module docstring)."""

    def __init__(self, params: TrackerParams | None = None):
        self.params = params if params is not None else TrackerParams()
        self.params.validate()

    # -- construction -------------------------------------------------------------------
    def initial_state(self, pose: Sequence[float] = (0.0, 0.0, 0.0), time_s: float = 0.0):
        """A WAITING track: estimate ``reference_distance_m`` straight ahead of ``pose``."""
        p = self.params
        state = TrackState(
            mean=np.zeros(4),
            covariance=self._waiting_covariance(),
            status=TrackStatus.WAITING,
            distance_bearing=np.array([p.reference_distance_m, 0.0]),
            filter_time_s=float(time_s),
        )
        state.mean[:2] = point_ahead(pose, p.reference_distance_m)
        return state

    def _waiting_covariance(self) -> np.ndarray:
        p = self.params
        return np.diag(
            [p.lost_position_sigma_m**2] * 2 + [p.initial_velocity_sigma_mps**2] * 2
        )

    def measurement_covariance(self, range_m: float, direction_rad: float) -> np.ndarray:
        """``R`` in ``W`` for a measurement at ``range_m`` in world direction ``direction_rad``."""
        p = self.params
        return kalman.polar_measurement_covariance(
            range_m, direction_rad, p.range_sigma(range_m), p.bearing_sigma_rad
        )

    # -- the step -----------------------------------------------------------------------
    def step(
        self,
        state: TrackState,
        *,
        time_s: float,
        pose: Sequence[float],
        measurement: Sequence[float],
        people_W=None,
        people_velocity_W=None,
    ) -> tuple[TrackState, StepReport]:
        """Advances the track to ``time_s`` using ``measurement`` (conventions layout).

        ``pose`` is the robot pose ``[x, y, h]`` at ``time_s``. ``people_W`` (optional, (N, 2))
        are the lidar's person candidates in ``W`` at ``time_s``: while the marker gives no
        accepted measurement, a live track is updated from the one candidate near its
        prediction (module docstring); ``people_velocity_W`` (optional, (N, 2), NaN rows
        unknown) are their velocities. Returns a new state (the input is not modified) and
        a report of what happened to the measurement.
        """
        p = self.params
        s = dataclasses.replace(
            state,
            mean=np.array(state.mean, dtype=float),
            covariance=np.array(state.covariance, dtype=float),
            distance_bearing=np.array(state.distance_bearing, dtype=float),
            pose=np.array(state.pose, dtype=float),
            model_means=np.array(state.model_means, dtype=float),
            model_covariances=np.array(state.model_covariances, dtype=float),
            mode_probabilities=np.array(state.mode_probabilities, dtype=float),
        )
        time_s = float(time_s)
        pose_now = np.asarray(pose, dtype=float)
        pose_ok = pose_now.shape == (3,) and _is_finite(pose_now)
        if not pose_ok:
            # A broken pose must not corrupt the track: fall back to the last good one.
            pose_now = s.pose.copy()

        report = StepReport("none")
        s.source = UpdateSource.NONE
        z = None  # usable measurement: (stamp, world xy, R)
        m = np.asarray(measurement, dtype=float).ravel()
        if m.shape == (MEASUREMENT_SIZE,) and m[MEAS_VALID] > 0.5:
            stamp = float(m[MEAS_STAMP])
            if not math.isfinite(stamp):
                report = StepReport("invalid")
            elif stamp <= s.last_stamp_s:
                report = StepReport("stale")
            else:
                s.last_stamp_s = stamp  # consumed now, whatever happens to it next
                range_m, bearing = float(m[MEAS_RANGE]), float(m[MEAS_BEARING])
                if not (pose_ok and math.isfinite(range_m) and math.isfinite(bearing)
                        and range_m > 0.0):
                    report = StepReport("invalid")
                else:
                    t_meas = min(stamp, time_s)
                    pose_meas = interpolate_pose(
                        t_meas, s.pose_time_s, s.pose, time_s, pose_now
                    )
                    xy = measurement_to_world(range_m, bearing, pose_meas, p.camera_offset_m)
                    R = self.measurement_covariance(range_m, pose_meas[2] + bearing)
                    if _is_finite(xy) and _is_finite(R):
                        z = (t_meas, xy, R)
                    else:
                        report = StepReport("invalid")

        if s.status in (TrackStatus.WAITING, TrackStatus.LOST):
            if z is not None:
                self._start(s, *z)
                report = StepReport("initialized")
                self._predict_to(s, time_s)
            elif s.status == TrackStatus.WAITING:
                s.mean = np.zeros(4)
                s.mean[:2] = point_ahead(pose_now, p.reference_distance_m)
                s.covariance = self._waiting_covariance()
                s.filter_time_s = time_s
            else:  # LOST: hold position, zero velocity, frozen covariance.
                s.mean[2:] = 0.0
                s.filter_time_s = time_s
        else:
            accepted = False
            if z is not None:
                t_meas, xy, R = z
                self._predict_to(s, t_meas)
                y, d2 = self.gate_distance(s, xy, R)
                if self.in_gate(y, d2):
                    self._update(s, xy, R)
                    s.last_seen_s = t_meas
                    s.last_marker_s = t_meas
                    s.last_seen_state = s.mean.copy()
                    s.source = UpdateSource.MARKER
                    s.gated_count = 0
                    accepted = True
                    report = StepReport("accepted", d2)
                elif self._marker_overrides(s, t_meas, xy):
                    self._start(s, t_meas, xy, R, restart=True)
                    accepted = True
                    report = StepReport("reinitialized", d2)
                else:
                    report = StepReport("gated", d2)
            self._predict_to(s, time_s)
            if people_W is not None and p.lidar_updates:
                note_ambiguity(s, np.asarray(people_W, dtype=float), time_s, p,
                               people_velocity_W)
            if not accepted and people_W is not None and p.lidar_updates and \
                    time_s - s.last_marker_s <= p.max_lidar_only_s + _TIME_TOLERANCE_S:
                accepted = self._lidar_update(s, np.asarray(people_W, dtype=float), time_s,
                                              pose_now[:2], people_velocity_W)
            if accepted:
                s.status = TrackStatus.TRACKING
            elif (
                time_s - s.last_seen_s > p.max_coast_time_s + _TIME_TOLERANCE_S
                or s.position_sigma_m() > p.lost_position_sigma_m
            ):
                s.status = TrackStatus.LOST
                seen = s.last_seen_state
                lead = min(p.lost_extrapolation_s, max(0.0, time_s - s.last_seen_s))
                s.mean = np.array([seen[0] + seen[2] * lead, seen[1] + seen[3] * lead, 0.0, 0.0])
                self._reset_models(s)
            else:
                s.status = TrackStatus.COASTING

        # Reported only: the models, the mix's position and covariance are untouched.
        if p.manoeuvre_velocity and self._imm() and s.status in (
                TrackStatus.TRACKING, TrackStatus.COASTING):
            s.mean[2:] = s.model_means[imm.MANOEUVRING][2:]
        if s.status == TrackStatus.WAITING:
            s.distance_bearing = np.array([p.reference_distance_m, 0.0])
        else:
            s.distance_bearing = np.array(target_distance_bearing(s.mean[:2], pose_now))
        if pose_ok:
            s.pose = pose_now.copy()
            s.pose_time_s = time_s
        return s, report

    def gate_distance(
        self, state: TrackState, z: np.ndarray, R: np.ndarray
    ) -> tuple[np.ndarray, float]:
        """Innovation ``y = z - H x`` and its squared Mahalanobis distance for the gate.

        ``d^2 = y^T (cap(H P H^T) + R)^-1 y`` where ``cap`` clips the eigenvalues of the
        track's position covariance at ``gate_max_track_sigma_m^2``.
        """
        y = np.asarray(z, dtype=float) - state.mean[:2]
        w, V = np.linalg.eigh(state.covariance[:2, :2])
        P_capped = (V * np.minimum(w, self.params.gate_max_track_sigma_m**2)) @ V.T
        return y, kalman.mahalanobis_squared(y, P_capped + R)

    def in_gate(self, innovation: np.ndarray, mahalanobis_sq: float) -> bool:
        """The gate: ``|y| <= gate_min_radius_m or d^2 <= gate_mahalanobis_sq``."""
        p = self.params
        if float(np.hypot(innovation[0], innovation[1])) <= p.gate_min_radius_m:
            return True
        return mahalanobis_sq <= p.gate_mahalanobis_sq

    def _start(self, s: TrackState, t_meas: float, xy, R, restart: bool = False) -> None:
        """(Re-)initialises the track at a marker measurement ``xy`` (stamp ``t_meas``).

        A fresh track (``restart`` False) starts at rest with ``initial_velocity_sigma_mps``.
        A restart by the marker override (:meth:`_marker_overrides`) takes the velocity of
        the gated frames, from the first to this one, with the covariance of that
        difference (``2 R / dt^2``, at most the fresh track's).
        """
        p = self.params
        velocity, velocity_cov = np.zeros(2), np.eye(2) * p.initial_velocity_sigma_mps**2
        dt = t_meas - s.gated_first_s
        if restart and dt > 0.0:
            velocity = (np.asarray(xy, dtype=float) - s.gated_first_xy) / dt
            w, V = np.linalg.eigh(2.0 * np.asarray(R, dtype=float) / dt**2)
            velocity_cov = (V * np.minimum(w, p.initial_velocity_sigma_mps**2)) @ V.T
        s.mean = np.array([xy[0], xy[1], *velocity])
        s.covariance = np.zeros((4, 4))
        s.covariance[:2, :2] = R
        s.covariance[2:, 2:] = velocity_cov
        self._reset_models(s)
        s.filter_time_s = t_meas
        s.last_seen_s = t_meas
        s.last_marker_s = t_meas
        s.last_seen_state = s.mean.copy()
        s.last_lidar_s = -math.inf  # the lidar's body so far is not to be continued
        s.last_close_pair_s = -math.inf
        s.gated_count = 0
        s.status = TrackStatus.TRACKING
        s.source = UpdateSource.MARKER

    def _marker_overrides(self, s: TrackState, t_meas: float, xy) -> bool:
        """Counts a marker frame gated out of the track; True when it is the
        ``marker_override_frames``-th in a row, each within ``marker_override_radius_m`` of
        the one before and at most two periods after it, and the lidar has carried the
        track since the marker last confirmed it (:class:`TrackerParams`)."""
        p = self.params
        xy = np.asarray(xy, dtype=float)
        follows = (s.gated_count > 0
                   and t_meas - s.gated_last_s <= 2.0 * p.period_s + _TIME_TOLERANCE_S
                   and float(np.linalg.norm(xy - s.gated_last_xy))
                   <= p.marker_override_radius_m)
        if not follows:
            s.gated_count, s.gated_first_s, s.gated_first_xy = 0, t_meas, xy.copy()
        s.gated_count += 1
        s.gated_last_s, s.gated_last_xy = t_meas, xy.copy()
        return (p.marker_override_frames > 0 and s.gated_count >= p.marker_override_frames
                and s.last_lidar_s > s.last_marker_s)

    def _lidar_update(self, s: TrackState, people_W: np.ndarray, time_s: float,
                      robot_xy: np.ndarray, people_velocity_W=None) -> bool:
        """Updates ``s`` (predicted to ``time_s``) from the one lidar candidate near it."""
        p = self.params
        if people_W.size == 0:
            return False
        people_W, velocity = finite_candidates(people_W, people_velocity_W)
        close = np.linalg.norm(people_W - s.mean[:2], axis=1) <= p.lidar_ambiguity_radius_m
        standing, off = standing_and_off(velocity, s.mean[2:], p)
        same = same_body(people_W, velocity, time_s, s, p)
        if s.status == TrackStatus.COASTING:
            close &= ~off | same  # picked up again after a gap: it must move like the track
        if np.count_nonzero(close) > 1:
            close &= ~standing  # walking past a pillar or someone standing: not them
        if np.count_nonzero(close) != 1:  # none, or ambiguous: identity from the marker only
            return False
        if merge_held(time_s, s, p, _TIME_TOLERANCE_S):
            return False  # two bodies there a moment ago, one now: merged, whoever it is
        near, near_velocity = people_W[close][0], velocity[close][0]
        if not same[close][0] and occluders(near[None, :], s.mean[:2], robot_xy,
                                            p.lidar_occluder_margin_m,
                                            p.lidar_occluder_half_width_m)[0]:
            return False  # someone in front of the target, hiding it: not the target
        R = np.eye(2) * p.lidar_sigma_m**2
        y, d2 = self.gate_distance(s, near, R)
        if not self.in_gate(y, d2):
            return False
        if p.lidar_velocity_sigma_mps > 0.0 and velocity_fits(
                near, near_velocity, time_s - s.last_lidar_s, s.last_lidar_xy, s.mean[2:],
                s.covariance[2:, 2:], p):
            R4 = np.diag([p.lidar_sigma_m**2] * 2 + [p.lidar_velocity_sigma_mps**2] * 2)
            self._update(s, np.r_[near, near_velocity], R4, np.eye(4))
        else:
            self._update(s, near, R)
        s.last_seen_s = time_s
        s.last_seen_state = s.mean.copy()
        s.last_lidar_s, s.last_lidar_xy = time_s, near.copy()
        s.source = UpdateSource.LIDAR
        return True

    # -- the filter: one constant-velocity model, or the IMM of two ------------------------
    def _imm(self) -> bool:
        return self.params.manoeuvre_acceleration_sigma_mps2 > 0.0

    def _reset_models(self, s: TrackState) -> None:
        """Both models start at the track's estimate, equally likely."""
        s.model_means = np.tile(s.mean, (imm.MODELS, 1))
        s.model_covariances = np.tile(s.covariance, (imm.MODELS, 1, 1))
        s.mode_probabilities = np.full(imm.MODELS, 1.0 / imm.MODELS)

    def _predict_to(self, s: TrackState, time_s: float) -> None:
        dt = time_s - s.filter_time_s
        if dt > 0.0:
            p = self.params
            if self._imm():
                s.model_means, s.model_covariances, s.mode_probabilities = imm.predict(
                    s.model_means, s.model_covariances, s.mode_probabilities, dt,
                    (p.acceleration_sigma_mps2, p.manoeuvre_acceleration_sigma_mps2),
                    (p.walking_mode_s, p.manoeuvre_mode_s))
                s.mean, s.covariance = imm.combine(s.model_means, s.model_covariances,
                                                   s.mode_probabilities)
            else:
                s.mean, s.covariance = kalman.predict(s.mean, s.covariance, dt,
                                                      p.acceleration_sigma_mps2)
            s.filter_time_s = time_s

    def _update(self, s: TrackState, z, R, h=kalman.H) -> None:
        if self._imm():
            s.model_means, s.model_covariances, s.mode_probabilities = imm.update(
                s.model_means, s.model_covariances, s.mode_probabilities, z, R, h)
            s.mean, s.covariance = imm.combine(s.model_means, s.model_covariances,
                                               s.mode_probabilities)
        else:
            s.mean, s.covariance = kalman.update(s.mean, s.covariance, z, R, h)
