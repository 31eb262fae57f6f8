"""Geometry of the Meshcat overlays (pure numpy): the estimate's ellipse, trails, scan
points, the steering arrow and the camera's field of view.

Frames (:mod:`follower.conventions`): the robot stack works in W (the robot's start pose);
Meshcat draws the simulator's frame S, where W sits at ``X_SW = (x, y, yaw)``. A planar
point goes ``p_S = [x, y] + R(yaw) p_W``; a planar pose adds ``yaw`` to its heading.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from follower.conventions import TrackStatus, rotation_2d

STATUS_RGBA = {
    TrackStatus.WAITING: (0.6, 0.6, 0.6, 1.0),
    TrackStatus.TRACKING: (0.1, 0.75, 0.2, 1.0),
    TrackStatus.COASTING: (1.0, 0.65, 0.0, 1.0),
    TrackStatus.LOST: (0.9, 0.1, 0.1, 1.0),
}
"""Colour of the estimate per track status: grey waiting, green tracking, orange coasting,
red lost."""


def status_rgba(status: float) -> tuple[float, float, float, float]:
    """:data:`STATUS_RGBA` of a ``track_status`` value (grey for an unknown one)."""
    try:
        return STATUS_RGBA[TrackStatus(int(round(float(status))))]
    except ValueError:
        return STATUS_RGBA[TrackStatus.WAITING]


def point_to_scene(X_SW, xy_W) -> np.ndarray:
    """Planar points ``(..., 2)`` in W -> S (module docstring)."""
    x, y, yaw = X_SW
    return np.asarray(xy_W, dtype=float) @ rotation_2d(yaw).T + [x, y]


def pose_to_scene(X_SW, pose_W) -> np.ndarray:
    """A planar pose ``[x, y, heading]`` in W -> S."""
    pose_W = np.asarray(pose_W, dtype=float)
    return np.r_[point_to_scene(X_SW, pose_W[:2]), pose_W[2] + X_SW[2]]


def covariance_ellipse(covariance_xy, n_sigma: float = 2.0) -> tuple[float, float, float]:
    """``(a, b, angle)``: semi-axes [m] (a >= b) and the direction of ``a`` [rad] of the
    ``n_sigma`` ellipse of a 2x2 position covariance, ``{p : p^T C^-1 p = n_sigma^2}``;
    ``a = n_sigma sqrt(lambda_max)``. A non-finite or negative part counts as zero."""
    C = np.asarray(covariance_xy, dtype=float).reshape(2, 2)
    if not np.all(np.isfinite(C)):
        return 0.0, 0.0, 0.0
    C = 0.5 * (C + C.T)
    values, vectors = np.linalg.eigh(C)  # ascending
    values = np.clip(values, 0.0, None)
    major = vectors[:, 1]
    return (n_sigma * math.sqrt(values[1]), n_sigma * math.sqrt(values[0]),
            math.atan2(major[1], major[0]))


def ellipse_points(centre_xy, a: float, b: float, angle: float, num: int = 48) -> np.ndarray:
    """``num + 1`` points ``(x, y)`` round an ellipse (the first repeated last, closed)."""
    s = np.linspace(0.0, 2.0 * math.pi, num + 1)
    local = np.stack([a * np.cos(s), b * np.sin(s)], axis=1)
    return local @ rotation_2d(angle).T + np.asarray(centre_xy, dtype=float)


def polyline_segments(points) -> tuple[np.ndarray, np.ndarray]:
    """``(start, end)`` ``(N-1, k)`` of the consecutive pairs of a polyline ``(N, k)``."""
    points = np.asarray(points, dtype=float)
    return points[:-1], points[1:]


def estimate_segments(centre_xy, covariance_xy, n_sigma: float = 2.0, cross_m: float = 0.08,
                      num: int = 32) -> tuple[np.ndarray, np.ndarray]:
    """Line segments ``(start, end)`` ``(N, 2)`` of the estimate: its ``n_sigma`` ellipse
    and a cross of half-size ``cross_m`` on its centre."""
    a, b, angle = covariance_ellipse(covariance_xy, n_sigma)
    start, end = polyline_segments(ellipse_points(centre_xy, a, b, angle, num))
    c = np.asarray(centre_xy, dtype=float)
    cross_start = c + [[-cross_m, 0.0], [0.0, -cross_m]]
    cross_end = c + [[cross_m, 0.0], [0.0, cross_m]]
    return np.r_[start, cross_start], np.r_[end, cross_end]


def arrow_segments(direction_rad: float, length_m: float, head_m: float = 0.12
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Segments ``(start, end)`` ``(3, 2)`` of an arrow from the origin along
    ``direction_rad`` (positive left) with a two-stroke head."""
    tip = length_m * np.array([math.cos(direction_rad), math.sin(direction_rad)])
    head = min(head_m, 0.5 * length_m)
    back = [tip - head * np.array([math.cos(direction_rad + s), math.sin(direction_rad + s)])
            for s in (-0.5, 0.5)]
    return np.array([[0.0, 0.0], tip, tip]), np.array([tip, back[0], back[1]])


def frustum(horizontal_fov_rad: float, aspect_h_over_w: float, range_m: float
            ) -> tuple[np.ndarray, np.ndarray]:
    """The camera's field of view as a pyramid in the optical frame C (+z forward, +x right,
    +y down): ``(vertices (5, 3), faces (4, 3))``; vertex 0 is the optical centre, 1-4 the
    corners at ``range_m`` (top-left, top-right, bottom-right, bottom-left)."""
    tx = math.tan(0.5 * horizontal_fov_rad)
    ty = tx * aspect_h_over_w
    r = range_m
    vertices = np.array([[0.0, 0.0, 0.0], [-tx * r, -ty * r, r], [tx * r, -ty * r, r],
                         [tx * r, ty * r, r], [-tx * r, ty * r, r]])
    faces = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]])
    return vertices, faces


@dataclass
class TrailBuffer:
    """A path drawn as short finished segments that never change (so a replay can reveal
    each one at its time with a visibility key, and nothing is redrawn).

    :meth:`add` keeps a point once it is ``min_spacing_m`` from the last kept one; a
    segment is finished once it spans ``segment_s`` (and holds two points); the next one
    starts at its last point, so the trail has no gaps.

    Attributes:
        min_spacing_m: smallest distance between kept points [m].
        segment_s: time spanned by a finished segment [s].
    """

    min_spacing_m: float = 0.03
    segment_s: float = 0.5
    _points: list = field(default_factory=list)
    _start_s: float | None = None

    def clear(self) -> None:
        self._points = []
        self._start_s = None

    def add(self, time_s: float, xy) -> np.ndarray | None:
        """Adds a sample; returns the segment ``(N, 2)`` it finished, else None."""
        xy = np.asarray(xy, dtype=float)[:2]
        if not np.all(np.isfinite(xy)):
            return None
        if self._start_s is None:
            self._start_s = time_s
        if not self._points or np.hypot(*(xy - self._points[-1])) >= self.min_spacing_m:
            self._points.append(xy)
        if len(self._points) >= 2 and time_s - self._start_s >= self.segment_s - 1e-9:
            segment = np.array(self._points)
            self._points = [self._points[-1]]
            self._start_s = time_s
            return segment
        return None
