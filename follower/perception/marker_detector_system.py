"""``MarkerDetector``: the Drake LeafSystem around the pure detectors and measurement."""


from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from follower.conventions import MEAS_BEARING, MEAS_RANGE, MEAS_STAMP, MEAS_VALID
from follower.markers import MarkerSpec, marker_core_image
from follower.perception.aruco import ArucoMarkerDetector, ArucoParams
from follower.perception.correlation import CorrelationDetector, CorrelationParams
from follower.perception.measurement import range_bearing
from follower.sensors.camera import CameraParams, camera_matrix

# Discrete state layout: measurement (4) | corners (8) | marker_id | score | detect_time_s.
_CORNERS = slice(4, 12)
_ID, _SCORE, _TIME = 12, 13, 14
_STATE_SIZE = 15


@dataclass(kw_only=True)
class MarkerDetectorParams:
    """Parameters of :class:`MarkerDetector`.

    Attributes:
        detector: ``"aruco"`` or ``"correlation"``.
        measurement: ``"exact"`` (PnP + atan) or ``"thesis"`` (eqs. 3.5-3.8).
        rate_hz: detection rate [Hz] (each event renders one frame); usually the camera's.
        offset_s: time of the first detection [s].
        max_range_m: detections further than this are rejected [m].
        marker: the target marker (dictionary + id, or template picture; size).
        camera: the camera (intrinsics).
        aruco: ArUco detector parameters (its dictionary is taken from ``marker``).
        correlation: correlation detector parameters.
    """

    detector: str = "aruco"
    measurement: str = "exact"
    rate_hz: float = 10.0
    offset_s: float = 0.0
    max_range_m: float = 20.0
    marker: MarkerSpec = field(default_factory=MarkerSpec)
    camera: CameraParams = field(default_factory=CameraParams)
    aruco: ArucoParams = field(default_factory=ArucoParams)
    correlation: CorrelationParams = field(default_factory=CorrelationParams)

    def validate(self) -> None:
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


def make_detector(params: MarkerDetectorParams):
    """The pure detector for ``params`` (target id set from the marker for ArUco)."""
    if params.detector == "aruco":
        if params.marker.template_image:
            raise ValueError("MarkerDetectorParams.detector 'aruco' needs an ArUco marker, "
                             "but marker.template_image is set")
        aruco = ArucoParams(**{**params.aruco.__dict__,
                               "dictionary": params.marker.aruco_dictionary,
                               "target_ids": [int(params.marker.aruco_id)]})
        return ArucoMarkerDetector(aruco)
    return CorrelationDetector(marker_core_image(params.marker), params.correlation)


def select_target(result, params: MarkerDetectorParams):
    """The target detection of a frame (best score; right id for ArUco) or None."""
    candidates = result.detections
    if params.detector == "aruco":
        candidates = [d for d in candidates if d.marker_id == int(params.marker.aruco_id)]
    if not candidates:
        return None
    return max(candidates, key=lambda d: d.score)


class MarkerDetector(LeafSystem):
    """Detects the target marker in the camera's colour image; range and bearing out.

    .. pydrake_system::

        name: MarkerDetector
        input_ports:
        - color_image
        output_ports:
        - measurement
        - corners
        - marker_id
        - score
        - detect_time_s

    Args:
        params: :class:`MarkerDetectorParams`.

    Every ``1 / rate_hz`` s (periodic discrete update) the system evaluates
    ``color_image`` (this renders the frame), runs the detector, keeps only the configured
    target (its id for ArUco; the best score above threshold for correlation), and stores

        measurement = [valid, range_m, bearing_rad, stamp_s]   (follower.conventions)
        corners     = [x0, y0, ..., x3, y3]  (top-left, top-right, bottom-right, bottom-left)
        marker_id   = [id]  (-1 for a template or no detection)
        score       = [Pearson r or 1.0]
        detect_time_s = [wall time of the detector]  (diagnostic only, not deterministic)

    ``stamp_s`` is the time of the frame. When the target is not seen, ``valid = 0`` and
    range, bearing, corners are zeros. Outputs are state: no direct feedthrough.
    """

    def __init__(self, params: MarkerDetectorParams | None = None):
        super().__init__()
        self.params = params or MarkerDetectorParams()
        self.params.validate()
        self._detector = make_detector(self.params)
        self._K = camera_matrix(self.params.camera)
        self.color_image_input = self.DeclareAbstractInputPort(
            "color_image", AbstractValue.Make(ImageRgba8U(self.params.camera.width_px,
                                                          self.params.camera.height_px)))
        initial = np.zeros(_STATE_SIZE)
        initial[_ID] = -1.0
        self._state_index = self.DeclareDiscreteState(initial)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=1.0 / self.params.rate_hz,
                                                offset_sec=self.params.offset_s,
                                                update=self._update)

        def slice_output(name, sl):
            size = len(range(_STATE_SIZE)[sl])

            def calc(context, output):
                output.SetFromVector(context.get_discrete_state(self._state_index)
                                     .get_value()[sl])

            return self.DeclareVectorOutputPort(
                name, BasicVector(size), calc,
                prerequisites_of_calc={self.discrete_state_ticket(self._state_index)})

        self.measurement_output = slice_output("measurement", slice(0, 4))
        self.corners_output = slice_output("corners", _CORNERS)
        self.marker_id_output = slice_output("marker_id", slice(_ID, _ID + 1))
        self.score_output = slice_output("score", slice(_SCORE, _SCORE + 1))
        self.detect_time_output = slice_output("detect_time_s", slice(_TIME, _TIME + 1))

    def detect_frame(self, rgba: np.ndarray, stamp_s: float) -> np.ndarray:
        """The new state vector for one frame (pure; used by the update and by tests)."""
        state = np.zeros(_STATE_SIZE)
        state[_ID] = -1.0
        state[MEAS_STAMP] = stamp_s
        result = self._detector.detect(rgba)
        state[_TIME] = result.time_s
        target = select_target(result, self.params)
        if target is None:
            return state
        m = range_bearing(target.corners, self.params.marker.size_m, self._K,
                          self.params.camera.width_px, self.params.measurement)
        if m is None or not m.range_m <= self.params.max_range_m:
            return state
        state[MEAS_VALID] = 1.0
        state[MEAS_RANGE] = m.range_m
        state[MEAS_BEARING] = m.bearing_rad
        state[_CORNERS] = np.asarray(target.corners, float).ravel()
        state[_ID] = target.marker_id
        state[_SCORE] = target.score
        if not np.all(np.isfinite(state)):
            state = np.zeros(_STATE_SIZE)
            state[_ID] = -1.0
            state[MEAS_STAMP] = stamp_s
        return state

    def _update(self, context, discrete_state):
        image = self.color_image_input.Eval(context)
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(
            self.detect_frame(image.data, context.get_time()))
