"""The followed marker in one frame: detector choice, target selection, range and bearing.

Pure module (numpy/OpenCV, no pydrake); :class:`~follower.perception.marker_detector_system.
MarkerDetector` wraps it in a LeafSystem. One frame gives one result vector, the detector
system's state and outputs::

    [valid, range_m, bearing_rad, stamp_s | x0_px, y0_px, ..., x3_px, y3_px | marker_id |
     score | detect_time_s]

``measurement`` (the first :data:`~follower.conventions.MEASUREMENT_SIZE` entries) has the
layout of :mod:`follower.conventions`; ``corners`` the corner order of
:mod:`follower.perception.detection`; ``marker_id`` is -1 for a template or no detection;
``score`` the Pearson correlation (correlation detector) or 1.0 (ArUco); ``detect_time_s``
the detector's own wall time [s] (a diagnostic, not deterministic).

When the target is not seen (or its range is beyond ``max_range_m``, or a value is not
finite) ``valid = 0`` and range, bearing, corners and score are zeros.
"""

from dataclasses import dataclass, field

import numpy as np

from follower.conventions import (
    CORNERS_SIZE,
    MEAS_BEARING,
    MEAS_RANGE,
    MEAS_STAMP,
    MEAS_VALID,
    MEASUREMENT_SIZE,
)
from follower.markers import MarkerSpec, marker_core_image
from follower.perception.aruco import ArucoMarkerDetector, ArucoParams
from follower.perception.correlation import CorrelationDetector, CorrelationParams
from follower.perception.detection import Detection, DetectionResult
from follower.perception.measurement import range_bearing
from follower.sensors.camera import CameraParams

# Layout of a frame result (module docstring).
FRAME_MEASUREMENT = slice(0, MEASUREMENT_SIZE)
FRAME_CORNERS = slice(MEASUREMENT_SIZE, MEASUREMENT_SIZE + CORNERS_SIZE)
FRAME_MARKER_ID = MEASUREMENT_SIZE + CORNERS_SIZE
FRAME_SCORE = FRAME_MARKER_ID + 1
FRAME_DETECT_TIME = FRAME_SCORE + 1
FRAME_RESULT_SIZE = FRAME_DETECT_TIME + 1


@dataclass(kw_only=True)
class MarkerDetectorParams:
    """Parameters of :class:`~follower.perception.marker_detector_system.MarkerDetector`.

    Attributes:
        detector: ``"aruco"`` or ``"correlation"``.
        measurement: ``"exact"`` (PnP + atan) or ``"thesis"`` (eqs. 3.5-3.8).
        rate_hz: detection rate [Hz] (each event renders one frame); the camera's, the
            tracker's and the follow law's too. 20 (thesis: not given; it was 10): the
            tracker sees a stop ~0.1 s sooner, so the braking cap's ``reaction_time_s``
            is 0.1 s shorter and the robot follows closer (10 variants: empty 1.066 ->
            1.013 m, RMSE 0.112 -> 0.082 m; person_stops 1.175 -> 1.112 m, closest
            0.870 -> 0.855 m at tau 0.3). A run takes ~1.5x as long (the render).
        offset_s: time of the first detection [s].
        max_range_m: detections further than this are rejected [m].
        marker: the target marker (dictionary + id, or template picture; size).
        camera: the camera (intrinsics).
        aruco: ArUco detector parameters (its dictionary is taken from ``marker``).
        correlation: correlation detector parameters.
    """

    detector: str = "aruco"
    measurement: str = "exact"
    rate_hz: float = 20.0
    offset_s: float = 0.0
    max_range_m: float = 20.0
    marker: MarkerSpec = field(default_factory=MarkerSpec)
    camera: CameraParams = field(default_factory=CameraParams)
    aruco: ArucoParams = field(default_factory=ArucoParams)
    correlation: CorrelationParams = field(default_factory=CorrelationParams)

    def validate(self) -> None:
        """Raises ValueError naming the first bad field.

        Ranges: ``rate_hz`` [0.1, 100], ``offset_s`` [0, 10], ``max_range_m`` [0.1, 100]; the
        marker, camera, ArUco and correlation parameters as their own ``validate()``.
        """
        from follower.ranges import Range, check_ranges

        check_ranges(self, "MarkerDetectorParams", {
            "rate_hz": Range(0.1, 100.0), "offset_s": Range(0.0, 10.0),
            "max_range_m": Range(0.1, 100.0),
        })
        self.aruco.validate()
        self.correlation.validate()
        if self.detector not in ("aruco", "correlation"):
            raise ValueError("MarkerDetectorParams.detector must be 'aruco' or 'correlation', "
                             f"got {self.detector!r}")
        if self.measurement not in ("exact", "thesis"):
            raise ValueError("MarkerDetectorParams.measurement must be 'exact' or 'thesis', "
                             f"got {self.measurement!r}")
        if not self.rate_hz > 0.0:
            raise ValueError(f"MarkerDetectorParams.rate_hz must be > 0, got {self.rate_hz}")
        if not self.max_range_m > 0.0:
            raise ValueError("MarkerDetectorParams.max_range_m must be > 0")
        self.marker.validate()
        self.camera.validate()
        if self.detector == "aruco" and self.marker.template_image:
            raise ValueError("MarkerDetectorParams.detector 'aruco' needs an ArUco marker, "
                             "but marker.template_image is set")


def make_detector(params: MarkerDetectorParams) -> ArucoMarkerDetector | CorrelationDetector:
    """The pure detector for ``params`` (for ArUco: the marker's dictionary, its id the target)."""
    if params.detector == "aruco":
        aruco = ArucoParams(**{**params.aruco.__dict__,
                               "dictionary": params.marker.aruco_dictionary,
                               "target_ids": [int(params.marker.aruco_id)]})
        return ArucoMarkerDetector(aruco)
    return CorrelationDetector(marker_core_image(params.marker), params.correlation)


def select_target(result: DetectionResult, params: MarkerDetectorParams) -> Detection | None:
    """The target detection of a frame (best score; right id for ArUco) or None."""
    candidates = result.detections
    if params.detector == "aruco":
        candidates = [d for d in candidates if d.marker_id == int(params.marker.aruco_id)]
    if not candidates:
        return None
    return max(candidates, key=lambda d: d.score)


def no_detection(stamp_s: float) -> np.ndarray:
    """The frame result of a frame taken at ``stamp_s`` in which the target is not seen."""
    result = np.zeros(FRAME_RESULT_SIZE)
    result[FRAME_MARKER_ID] = -1.0
    result[MEAS_STAMP] = stamp_s
    return result


def detect_frame(rgba: np.ndarray, stamp_s: float, *, detector, params: MarkerDetectorParams,
                 camera_matrix: np.ndarray) -> np.ndarray:
    """The frame result (module docstring) of image ``rgba`` taken at ``stamp_s``.

    Args:
        rgba: the frame (RGBA as rendered by Drake; grey or BGR work too).
        stamp_s: time the frame was taken [s].
        detector: :func:`make_detector` of ``params``.
        params: :class:`MarkerDetectorParams`.
        camera_matrix: 3x3 intrinsics of ``params.camera``
            (:func:`follower.sensors.camera.camera_matrix`).
    """
    result = no_detection(stamp_s)
    found = detector.detect(rgba)
    result[FRAME_DETECT_TIME] = found.time_s
    target = select_target(found, params)
    if target is None:
        return result
    m = range_bearing(target.corners, params.marker.size_m, camera_matrix,
                      params.camera.width_px, params.measurement)
    if m is None or not m.range_m <= params.max_range_m:
        return result
    result[MEAS_VALID] = 1.0
    result[MEAS_RANGE] = m.range_m
    result[MEAS_BEARING] = m.bearing_rad
    result[FRAME_CORNERS] = np.asarray(target.corners, float).ravel()
    result[FRAME_MARKER_ID] = target.marker_id
    result[FRAME_SCORE] = target.score
    if not np.all(np.isfinite(result)):
        return no_detection(stamp_s)
    return result
