"""What a detector returns (shared by the correlation and ArUco detectors).

Corner order (documented once, used everywhere): image pixel coordinates ``[x, y]``
(x right, y down, pixel centres at integers), of the marker's black square, in the order
**top-left, top-right, bottom-right, bottom-left of the printed marker** (its image up is
+y_M). That is OpenCV's ArUco order; for a marker facing the camera upright it runs
clockwise in the image.
"""


from dataclasses import dataclass, field

import numpy as np


@dataclass
class Detection:
    """One detected marker.

    Attributes:
        corners: (4, 2) float64 corners in the documented order [px].
        marker_id: dictionary id (ArUco), or -1 for a template match.
        score: Pearson correlation (correlation detector) or 1.0 (ArUco).
    """

    corners: np.ndarray
    marker_id: int = -1
    score: float = 1.0

    def centre(self) -> np.ndarray:
        """Intersection of the diagonals [px]: the projection of the square's centre."""
        return diagonal_intersection(self.corners)


@dataclass
class DetectionResult:
    """All detections in one frame and the detector's own run time [s]."""

    detections: list[Detection] = field(default_factory=list)
    time_s: float = 0.0


def diagonal_intersection(corners: np.ndarray) -> np.ndarray:
    """Intersection of the diagonals 0-2 and 1-3 of a quad (projective centre) [px]."""
    p = np.asarray(corners, dtype=float)
    d1, d2 = p[2] - p[0], p[3] - p[1]
    denom = d1[0] * d2[1] - d1[1] * d2[0]
    if abs(denom) < 1e-12:
        return p.mean(axis=0)
    r = p[1] - p[0]
    t = (r[0] * d2[1] - r[1] * d2[0]) / denom
    return p[0] + t * d1
