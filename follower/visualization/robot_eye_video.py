"""``RobotEyeVideo``: what the robot's camera saw, with the detection drawn, as an MP4.

One frame per detector period, the very frame the detector used: the system evaluates the
same ``color_image`` port at the detector's event time, before the detector's update in the
same step (a publish at t runs before the discrete updates at t, on the same context). The
camera's (and the noise's) output is cached in the context, so the detector's update reuses
that render instead of rendering again. The quad, id/score, range and bearing come from the
detector's own pure function (:func:`follower.perception.marker_detection.detect_frame`,
same parameters) on that frame, checked against the detector's ``measurement`` output; the
track status is read after the tracker's update (1.5 plant steps later), when the frame is
written. OpenCV's ``VideoWriter`` (``mp4v``), at the detector rate.
"""

from pathlib import Path

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from follower.conventions import MEASUREMENT_SIZE, TRACK_STATUS_SIZE
from follower.perception.marker_detection import (
    FRAME_MEASUREMENT,
    MarkerDetectorParams,
    detect_frame,
    make_detector,
)
from follower.sensors.camera import camera_matrix
from follower.visualization.frame_annotation import annotate_frame

FOURCC = "mp4v"


class RobotEyeVideo(LeafSystem):
    """Writes the robot's camera frames, annotated, to an MP4 file.

    .. pydrake_system::

        name: RobotEyeVideo
        input_ports:
        - robot.color_image
        - measurement
        - track_status

    Ports:

    * ``robot.color_image``: the ``ImageRgba8U`` the detector reads [px].
    * ``measurement``: the detector's ``[valid, range_m, bearing_rad, stamp_s]``.
    * ``track_status``: the tracker's ``[status]``.

    Args:
        path: the ``.mp4`` file to write (its folder must exist).
        detector: the detector's parameters as the stack runs them (rate, offset, camera,
            marker): the video's rate and frame times are its.
        write_delay_s: how long after a frame it is written [s]: after the detector's and
            the tracker's updates (1.5 plant steps), between plant steps.

    Every ``1 / rate_hz`` s from ``offset_s`` (publish) it grabs the frame and detects on
    it; ``write_delay_s`` later (publish) it writes it with the status. :meth:`close` ends
    the file (call it when the simulation ends). Keeps the open writer and the pending frame
    in the system, like ``MeshcatVisualizer``: one simulation at a time.
    """

    def __init__(self, path: str | Path, detector: MarkerDetectorParams, *,
                 write_delay_s: float = 0.015):
        super().__init__()
        self._path = Path(path)
        self._params = detector
        self._detector = make_detector(detector)
        self._K = camera_matrix(detector.camera)
        width, height = detector.camera.width_px, detector.camera.height_px
        self._size = (width, height)
        self._color_image_input = self.DeclareAbstractInputPort(
            "robot.color_image", AbstractValue.Make(ImageRgba8U(width, height)))
        self._measurement_input = self.DeclareVectorInputPort("measurement", MEASUREMENT_SIZE)
        self._track_status_input = self.DeclareVectorInputPort("track_status",
                                                               TRACK_STATUS_SIZE)
        period = 1.0 / detector.rate_hz
        # The grab is a discrete update at the detector's: both read the same context (the
        # one after the step's unrestricted updates: the plant's), so the camera renders
        # once for both. Its state counts the frames grabbed.
        self._grabbed_index = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=period,
                                                offset_sec=detector.offset_s,
                                                update=self._grab)
        self.DeclarePeriodicPublishEvent(period_sec=period,
                                         offset_sec=detector.offset_s + write_delay_s,
                                         publish=self._write)
        self._writer = None
        self._pending = None
        self.frames_written = 0
        self.mismatches = 0  # frames whose detection differed from the detector's output

    @property
    def path(self) -> Path:
        return self._path

    def _grab(self, context, discrete_state):
        t = context.get_time()
        rgba = np.array(self._color_image_input.Eval(context).data, copy=True)
        result = detect_frame(rgba, t, detector=self._detector, params=self._params,
                              camera_matrix=self._K)
        self._pending = (t, rgba, result)
        grabbed = context.get_discrete_state(self._grabbed_index).get_value()[0]
        discrete_state.get_mutable_vector(self._grabbed_index).SetAtIndex(0, grabbed + 1.0)

    def _write(self, context):
        if self._pending is None:
            return
        t, rgba, result = self._pending
        self._pending = None
        measurement = np.asarray(self._measurement_input.Eval(context))
        if not np.allclose(measurement, result[FRAME_MEASUREMENT], rtol=0.0, atol=1e-9):
            self.mismatches += 1  # not the detector's frame: should never happen
        status = float(self._track_status_input.Eval(context)[0])
        frame = annotate_frame(rgba, result, time_s=t, status=status)
        if self._writer is None:
            import cv2

            self._path.parent.mkdir(parents=True, exist_ok=True)
            self._writer = cv2.VideoWriter(str(self._path), cv2.VideoWriter_fourcc(*FOURCC),
                                           float(self._params.rate_hz), self._size)
            if not self._writer.isOpened():
                raise RuntimeError(f"cannot write a video to {self._path}")
        self._writer.write(frame)
        self.frames_written += 1

    def close(self) -> int:
        """Ends the file; returns the number of frames written."""
        if self._writer is not None:
            self._writer.release()
            self._writer = None
        return self.frames_written
