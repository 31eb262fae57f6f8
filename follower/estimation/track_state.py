"""The tracker's state (:class:`TrackState`) and step report (:class:`StepReport`): plain
numbers carried from one step of :class:`follower.estimation.target_tracker.TrackManager` to
the next, and their layout as Drake discrete-state vectors.

Pure module. (No ``from __future__ import annotations``: ``yaml_load_typed`` needs real
types.)
"""

import math
from dataclasses import dataclass, field

import numpy as np

from follower.conventions import TrackStatus, UpdateSource
from follower.estimation import imm


@dataclass
class TrackState:
    """Everything the tracker carries from one step to the next (all numbers).

    ``pose`` / ``pose_time_s`` are the robot pose and time of the previous step, used to
    convert a measurement taken between two steps with the pose at its stamp.
    """

    mean: np.ndarray  # [x, y, vx, vy] in W
    covariance: np.ndarray  # 4x4
    status: TrackStatus
    distance_bearing: np.ndarray  # [d_m, phi_rad] for the controller (eqs. 3.20-3.21)
    filter_time_s: float  # time the mean refers to
    last_stamp_s: float = -math.inf  # stamp of the last measurement consumed
    last_seen_s: float = -math.inf  # stamp of the last accepted measurement
    pose_time_s: float = -math.inf
    pose: np.ndarray = field(default_factory=lambda: np.zeros(3))
    last_seen_state: np.ndarray = field(default_factory=lambda: np.zeros(4))
    """The filtered [x, y, vx, vy] right after the last accepted measurement."""
    last_marker_s: float = -math.inf  # stamp of the last accepted marker measurement
    last_lidar_s: float = -math.inf  # time of the last lidar update
    last_lidar_xy: np.ndarray = field(default_factory=lambda: np.zeros(2))
    """The candidate (in W) of the last lidar update."""
    source: UpdateSource = UpdateSource.NONE  # what updated the track at this step
    gated_count: int = 0
    """Marker frames in a row gated out of the track (``marker_override_frames``)."""
    gated_first_s: float = -math.inf  # stamp and position (in W) of the first of them
    gated_first_xy: np.ndarray = field(default_factory=lambda: np.zeros(2))
    gated_last_s: float = -math.inf  # ... and of the last
    gated_last_xy: np.ndarray = field(default_factory=lambda: np.zeros(2))
    last_close_pair_s: float = -math.inf
    """When two candidates near the prediction were last close (``lidar_merge_gap_m``)."""
    pending_pair_s: float = -math.inf
    """When such a pair was last noted with members of unknown velocity
    (``lidar_pair_until_standing``; -inf: none, or they were since measured standing)."""
    pending_known: int = 0  # the pending pair's members of known velocity
    pending_xy: np.ndarray = field(default_factory=lambda: np.full(4, np.nan))
    """The pending pair's members of unknown velocity, (x, y) twice in W (NaN: none, or
    measured standing since)."""
    model_means: np.ndarray = field(default_factory=lambda: np.zeros((imm.MODELS, 4)))
    model_covariances: np.ndarray = field(
        default_factory=lambda: np.tile(np.eye(4), (imm.MODELS, 1, 1)))
    mode_probabilities: np.ndarray = field(
        default_factory=lambda: np.full(imm.MODELS, 1.0 / imm.MODELS))
    """The IMM's models (walking, manoeuvring) and their probabilities; ``mean`` and
    ``covariance`` are their combination (unused with one model)."""

    def bookkeeping(self) -> np.ndarray:
        """Timers and the stored pose as one vector (for a Drake discrete-state group).

        30 values: filter, stamp, seen and pose times; pose x, y, h; last seen state x, y,
        vx, vy; the last marker time; the last lidar update's time and candidate x, y; the
        gated marker frames' count, first stamp, x, y and last stamp, x, y; the last
        close pair's time; the pending pair's time, known count and two x, y; the update
        source (last).
        """
        return np.array(
            [self.filter_time_s, self.last_stamp_s, self.last_seen_s, self.pose_time_s,
             *np.asarray(self.pose, dtype=float),
             *np.asarray(self.last_seen_state, dtype=float),
             self.last_marker_s, self.last_lidar_s,
             *np.asarray(self.last_lidar_xy, dtype=float),
             float(self.gated_count), self.gated_first_s,
             *np.asarray(self.gated_first_xy, dtype=float), self.gated_last_s,
             *np.asarray(self.gated_last_xy, dtype=float), self.last_close_pair_s,
             self.pending_pair_s, float(self.pending_known),
             *np.asarray(self.pending_xy, dtype=float), float(self.source)]
        )

    def models_vector(self) -> np.ndarray:
        """The IMM's models as one vector: the means, the covariances, the probabilities."""
        return np.r_[np.ravel(self.model_means), np.ravel(self.model_covariances),
                     np.ravel(self.mode_probabilities)]

    @classmethod
    def from_vectors(cls, mean, covariance_flat, status, distance_bearing, bookkeeping,
                     models=None):
        """Inverse of (mean, covariance.ravel(), [status], distance_bearing, bookkeeping(),
        models_vector())."""
        b = np.asarray(bookkeeping, dtype=float)
        extra = {}
        if models is not None:
            m = np.asarray(models, dtype=float)
            n = imm.MODELS
            extra = dict(model_means=m[:4 * n].reshape(n, 4).copy(),
                         model_covariances=m[4 * n:20 * n].reshape(n, 4, 4).copy(),
                         mode_probabilities=m[20 * n:21 * n].copy())
        return cls(**extra,
            mean=np.array(mean, dtype=float),
            covariance=np.array(covariance_flat, dtype=float).reshape(4, 4),
            status=TrackStatus(int(round(float(np.asarray(status).ravel()[0])))),
            distance_bearing=np.array(distance_bearing, dtype=float),
            filter_time_s=float(b[0]),
            last_stamp_s=float(b[1]),
            last_seen_s=float(b[2]),
            pose_time_s=float(b[3]),
            pose=b[4:7].copy(),
            last_seen_state=b[7:11].copy(),
            last_marker_s=float(b[11]),
            last_lidar_s=float(b[12]),
            last_lidar_xy=b[13:15].copy(),
            gated_count=int(round(b[15])),
            gated_first_s=float(b[16]),
            gated_first_xy=b[17:19].copy(),
            gated_last_s=float(b[19]),
            gated_last_xy=b[20:22].copy(),
            last_close_pair_s=float(b[22]),
            pending_pair_s=float(b[23]),
            pending_known=int(round(b[24])),
            pending_xy=b[25:29].copy(),
            source=UpdateSource(int(round(b[29]))),
        )

    def position_sigma_m(self) -> float:
        """Largest position standard deviation [m]: sqrt of the top eigenvalue of ``P_xy``."""
        return math.sqrt(max(float(np.linalg.eigvalsh(self.covariance[:2, :2])[-1]), 0.0))


@dataclass
class StepReport:
    """What one step did with its measurement (for tests, logs and benchmarks)."""

    outcome: str  # "none", "stale", "invalid", "initialized", "accepted", "gated",
    # "reinitialized" (the marker override)
    mahalanobis_sq: float = math.nan
