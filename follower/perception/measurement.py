"""Range and bearing of a detected marker (SPEC §3.3), numpy/OpenCV only.

Thesis formulas (what table 5.1 was made with), pinhole camera, focal length f [px],
image width w [px]:

    d     = f X / x             X = marker side [m], x = shortest quad side [px]   (3.5)
    alpha = 2 atan(w / (2 f))   horizontal field of view                          (3.6)
    APP   = alpha / w           angle per pixel                                   (3.7)
    phi   = (x_c - x_t) APP     x_c = image centre column, x_t = marker centre    (3.8)

Exact ones: ``phi = atan2(c_x - u, f_x)`` for the marker centre column ``u`` (the diagonal
intersection), and range from the marker pose of ``cv2.solvePnP(..., SOLVEPNP_IPPE_SQUARE)``:
the horizontal distance ``hypot(t_x, t_z)`` of the centre ``t`` in the optical frame C
(camera level: y_C vertical), bearing ``atan2(-t_x, t_z)``.

Bearing sign (:mod:`follower.conventions`): positive = left of the optical axis.
Degenerate quads and non-finite results are rejected (``None``).
"""


import math
from dataclasses import dataclass

import cv2
import numpy as np

from follower.perception.detection import diagonal_intersection
from follower.perception.preprocess import is_valid_quad, side_lengths


@dataclass
class Measurement:
    """Range [m] (horizontal, from the optical centre) and bearing [rad] of the marker."""

    range_m: float
    bearing_rad: float
    rvec: np.ndarray | None = None
    tvec: np.ndarray | None = None


def thesis_range_bearing(corners, size_m: float, fx: float, width_px: int,
                         cx: float | None = None) -> Measurement | None:
    """Eqs. 3.5-3.8. ``cx`` defaults to the thesis's image centre ``w / 2``."""
    corners = np.asarray(corners, dtype=float)
    if not is_valid_quad(corners, 1.0):
        return None
    x = float(np.min(side_lengths(corners)))
    d = fx * size_m / x                                   # (3.5)
    alpha = 2.0 * math.atan(width_px / (2.0 * fx))        # (3.6)
    app = alpha / width_px                                # (3.7)
    x_c = 0.5 * width_px if cx is None else cx
    x_t = float(np.mean(corners[:, 0]))
    phi = (x_c - x_t) * app                               # (3.8)
    if not (math.isfinite(d) and math.isfinite(phi) and d > 0.0):
        return None
    return Measurement(range_m=d, bearing_rad=phi)


def exact_bearing(corners, fx: float, cx: float) -> float:
    """``atan2(c_x - u, f_x)`` of the projected marker centre (diagonal intersection)."""
    u = float(diagonal_intersection(np.asarray(corners, float))[0])
    return math.atan2(cx - u, fx)


def marker_object_points(size_m: float) -> np.ndarray:
    """Corners of the black square in M (top-left, top-right, bottom-right, bottom-left),
    the order ``SOLVEPNP_IPPE_SQUARE`` expects (M: x right, y up, z out of the face)."""
    h = 0.5 * size_m
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


def pnp_pose(corners, size_m: float, camera_matrix: np.ndarray,
             dist_coeffs: np.ndarray | None = None):
    """``(rvec, tvec)`` of M in C by ``solvePnP(SOLVEPNP_IPPE_SQUARE)``, or None.

    ``SOLVEPNP_IPPE_SQUARE`` wants object points with y up in the order above; OpenCV's
    own marker model uses y up too. Returns the marker pose for the x-right/y-up frame;
    ``tvec`` is the centre of the black square in C [m].
    """
    corners = np.asarray(corners, dtype=np.float64).reshape(4, 2)
    if not is_valid_quad(corners, 1.0):
        return None
    dist = np.zeros(5) if dist_coeffs is None else np.asarray(dist_coeffs, float)
    ok, rvec, tvec = cv2.solvePnP(marker_object_points(size_m), corners,
                                  np.asarray(camera_matrix, float), dist,
                                  flags=cv2.SOLVEPNP_IPPE_SQUARE)
    if not ok or not np.all(np.isfinite(tvec)) or not np.all(np.isfinite(rvec)):
        return None
    if tvec[2, 0] <= 0.0:
        return None
    return rvec.ravel(), tvec.ravel()


def exact_range_bearing(corners, size_m: float, camera_matrix: np.ndarray,
                        dist_coeffs: np.ndarray | None = None) -> Measurement | None:
    """Range ``hypot(t_x, t_z)`` and bearing ``atan2(-t_x, t_z)`` from the PnP pose."""
    pose = pnp_pose(corners, size_m, camera_matrix, dist_coeffs)
    if pose is None:
        return None
    rvec, tvec = pose
    d = math.hypot(tvec[0], tvec[2])
    phi = math.atan2(-tvec[0], tvec[2])
    if not (math.isfinite(d) and math.isfinite(phi) and d > 0.0):
        return None
    return Measurement(range_m=d, bearing_rad=phi, rvec=rvec, tvec=tvec)


def range_bearing(corners, size_m: float, camera_matrix: np.ndarray, width_px: int,
                  method: str = "exact") -> Measurement | None:
    """Dispatch: ``method`` is ``"exact"`` (PnP + atan) or ``"thesis"`` (eqs. 3.5-3.8).

    The thesis's image centre ``x_c`` is taken as the principal point ``K[0, 2]`` (255.5
    for 512 px with pixel centres at integers, not ``w / 2``), so a marker on the optical
    axis reads bearing 0 with both formula sets.
    """
    K = np.asarray(camera_matrix, float)
    if method == "exact":
        return exact_range_bearing(corners, size_m, K)
    if method == "thesis":
        return thesis_range_bearing(corners, size_m, K[0, 0], width_px, cx=K[0, 2])
    raise ValueError(f"measurement method must be 'exact' or 'thesis', got {method!r}")
