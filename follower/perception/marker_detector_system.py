"""``MarkerDetector``: the Drake LeafSystem around :mod:`follower.perception.marker_detection`."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from follower.conventions import CORNERS_SIZE, MEASUREMENT_SIZE, SCALAR_SIZE
from follower.perception.marker_detection import (
    FRAME_CORNERS,
    FRAME_DETECT_TIME,
    FRAME_MARKER_ID,
    FRAME_MEASUREMENT,
    FRAME_SCORE,
    MarkerDetectorParams,
    detect_frame,
    make_detector,
    no_detection,
)
from follower.sensors.camera import camera_matrix

__all__ = ["MarkerDetector", "MarkerDetectorParams"]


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

    Ports (layouts of :mod:`follower.conventions` and
    :mod:`follower.perception.marker_detection`):

    * ``color_image``: ``ImageRgba8U`` of ``params.camera.width_px`` x ``height_px`` [px].
    * ``measurement``: ``[valid, range_m, bearing_rad, stamp_s]`` of the target marker, seen
      from the camera (bearing positive to the left); ``valid`` 1.0 or 0.0.
    * ``corners``: ``[x0_px, y0_px, ..., x3_px, y3_px]`` (top-left, top-right, bottom-right,
      bottom-left of the printed marker), image pixels.
    * ``marker_id``: ``[id]``, -1 for a template or no detection.
    * ``score``: ``[r]``, the Pearson correlation [1] (correlation detector) or 1.0 (ArUco).
    * ``detect_time_s``: ``[t_s]``, the detector's wall time [s] (diagnostic only, not
      deterministic).

    Args:
        params: :class:`~follower.perception.marker_detection.MarkerDetectorParams`
            (defaults if None).

    Every ``1 / rate_hz`` s from ``offset_s`` (periodic discrete update) the system evaluates
    ``color_image`` (this renders the frame) and stores

        state = detect_frame(color_image, t)   (follower.perception.marker_detection)

    i.e. runs the detector, keeps only the configured target (its id for ArUco; the best score
    above threshold for correlation) and measures its range and bearing; ``stamp_s = t``, the
    time of the frame. When the target is not seen, ``valid = 0`` and range, bearing, corners
    are zeros. The outputs are slices of the state: no direct feedthrough.
    """

    def __init__(self, params: MarkerDetectorParams | None = None):
        super().__init__()
        self._params = params if params is not None else MarkerDetectorParams()
        self._params.validate()
        self._detector = make_detector(self._params)
        self._K = camera_matrix(self._params.camera)

        self._color_image_input = self.DeclareAbstractInputPort(
            "color_image", AbstractValue.Make(ImageRgba8U(self._params.camera.width_px,
                                                          self._params.camera.height_px)))
        self._state_index = self.DeclareDiscreteState(no_detection(0.0))
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=1.0 / self._params.rate_hz,
                                                offset_sec=self._params.offset_s,
                                                update=self._update)

        def slice_output(name, size, part):
            def calc(context, output):
                output.SetFromVector(context.get_discrete_state(self._state_index)
                                     .get_value()[part])

            return self.DeclareVectorOutputPort(
                name, BasicVector(size), calc,
                prerequisites_of_calc={self.discrete_state_ticket(self._state_index)})

        self._measurement_output = slice_output("measurement", MEASUREMENT_SIZE,
                                                FRAME_MEASUREMENT)
        self._corners_output = slice_output("corners", CORNERS_SIZE, FRAME_CORNERS)
        self._marker_id_output = slice_output(
            "marker_id", SCALAR_SIZE, slice(FRAME_MARKER_ID, FRAME_MARKER_ID + 1))
        self._score_output = slice_output("score", SCALAR_SIZE,
                                          slice(FRAME_SCORE, FRAME_SCORE + 1))
        self._detect_time_s_output = slice_output(
            "detect_time_s", SCALAR_SIZE, slice(FRAME_DETECT_TIME, FRAME_DETECT_TIME + 1))

    @property
    def params(self) -> MarkerDetectorParams:
        return self._params

    def detect_frame(self, rgba: np.ndarray, stamp_s: float) -> np.ndarray:
        """The new state for one frame (pure; see :mod:`follower.perception.marker_detection`)."""
        return detect_frame(rgba, stamp_s, detector=self._detector, params=self._params,
                            camera_matrix=self._K)

    def _update(self, context, discrete_state):
        image = self._color_image_input.Eval(context)
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(
            self.detect_frame(image.data, context.get_time()))
