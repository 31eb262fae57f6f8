"""``MeshcatOverlays``: what the robot thinks, drawn in Meshcat under ``/follower/``.

Paths (each one a folder with a visibility toggle in the Meshcat controls):

* ``/follower/trails/robot``, ``/follower/trails/target``: the true paths of the robot and of
  the target marker, in short finished segments (:class:`~follower.visualization.
  overlay_geometry.TrailBuffer`);
* ``/follower/estimate``: the tracker's estimate, a cross and its 2-sigma ellipse, coloured
  by the track status (green tracking, orange coasting, red lost, grey waiting);
* ``/follower/scan``: the lidar returns of the latest scan;
* ``/follower/steering``: the planner's chosen direction from the robot, as long as its
  speed factor (1 m = full speed), green when the way to the target is free, orange when
  VFH+ steers round something;
* ``/follower/camera``: the camera's field of view (to ``camera_range_m``).

The replay: Meshcat's recording (``StaticHtml``) animates transforms and properties only, not
new geometry. So the overlays that change shape are *flipbooks*: every update adds a new
object (``/follower/scan/00042``) and keys its ``visible`` property (hidden at time 0, shown
from its time until the next one's), with ``time_in_recording`` so the recording carries it;
the ones that only move (the steering frame, the camera) key their transform, like
``MeshcatVisualizer``. Live, the same calls show the latest one. Both use the simulation
time; while the visualizer records with ``set_visualizations_while_recording=False``,
nothing but new objects reaches the live view (as for the bodies).

Drawn where the robot truly is (its true pose), so they sit on the robot's body; the
estimate is in W as the robot believes it (odometry), placed in S with ``X_SW``.
"""

import math
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Rgba
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.framework import LeafSystem

from follower.conventions import (
    POSE_SIZE,
    TARGET_ESTIMATE_SIZE,
    TRACK_STATUS_SIZE,
)
from follower.visualization.overlay_geometry import (
    TrailBuffer,
    arrow_segments,
    estimate_segments,
    frustum,
    point_to_scene,
    pose_to_scene,
    status_rgba,
)

OVERLAY_PATHS = ("trails/robot", "trails/target", "estimate", "scan", "steering", "camera")
"""The overlays, under the prefix (``/follower``)."""

STEERING_SIZE = 3  # [direction_rad, free_way, speed_factor], the follower stack's ``steering``


@dataclass(kw_only=True)
class OverlaySettings:
    """What the overlays need to know of the scene, the robot and the stack's timing.

    Attributes:
        X_SW: the world frame W in the scene frame S, ``(x_m, y_m, yaw_rad)``.
        camera_xyz_B_m, camera_rpy_B_rad: the camera's optical frame C in B.
        camera_horizontal_fov_deg: its horizontal field of view [deg].
        camera_aspect: image height / width.
        camera_range_m: how far the drawn field of view reaches [m].
        lidar_xyz_B_m, lidar_yaw_B_rad: the lidar mount in B.
        beam_angles_rad: the beams' angles in the mount frame [rad].
        lidar_max_range_m: a beam at this range has no return [m].
        lidar_period_s: scan period [s]; ``scan_offset_s`` when a fresh scan is read (after
            the lidar's update) [s].
        frame_period_s, frame_offset_s: when the estimate and the steering are read (after
            the tracker's and the planner's updates) [s].
        visual_period_s: the visualizer's period (trails, moving frames) [s].
        n_sigma: the estimate ellipse's size in standard deviations.
        arrow_length_m: the steering arrow's length at speed factor 1 [m].
        trail_min_spacing_m, trail_segment_s: see :class:`TrailBuffer`.
        prefix: the Meshcat folder of every overlay.
    """

    X_SW: tuple[float, float, float] = (0.0, 0.0, 0.0)
    camera_xyz_B_m: tuple[float, float, float] = (0.0, 0.0, 1.0)
    camera_rpy_B_rad: tuple[float, float, float] = (-math.pi / 2, 0.0, -math.pi / 2)
    camera_horizontal_fov_deg: float = 60.0
    camera_aspect: float = 1.0
    camera_range_m: float = 3.0
    lidar_xyz_B_m: tuple[float, float, float] = (0.0, 0.0, 0.2)
    lidar_yaw_B_rad: float = 0.0
    beam_angles_rad: tuple[float, ...] = ()
    lidar_max_range_m: float = 10.0
    lidar_period_s: float = 0.1
    scan_offset_s: float = 0.01
    frame_period_s: float = 0.1
    frame_offset_s: float = 0.03
    visual_period_s: float = 1.0 / 30.0
    n_sigma: float = 2.0
    arrow_length_m: float = 1.0
    trail_min_spacing_m: float = 0.03
    trail_segment_s: float = 0.5
    prefix: str = "/follower"


def overlay_settings(scene, geometry, lidar, stack_params, visual_period_s: float
                     ) -> OverlaySettings:
    """:class:`OverlaySettings` of a follow diagram: the scene's start pose and camera, the
    robot's measured mounts (``RobotGeometry``), the station's lidar and the stack's timing
    (``StackParams``). The estimate and the steering are read half a plant step after the
    controller's update, the scan half a step after the lidar's: between plant steps, so
    an event time never falls a rounding error away from an update's (Drake 1.51 then skips
    one of them: a period-0.1 event at offset 0.03 never fires at 0.33 s)."""
    from follower.sensors.lidar import beam_angles

    camera = scene.follow.camera
    step = scene.time_step_s
    return OverlaySettings(
        X_SW=(float(scene.robot.start_xy_m[0]), float(scene.robot.start_xy_m[1]),
              math.radians(scene.robot.start_yaw_deg)),
        camera_xyz_B_m=tuple(geometry.camera_xyz_B_m),
        camera_rpy_B_rad=tuple(geometry.camera_rpy_B_rad),
        camera_horizontal_fov_deg=camera.horizontal_fov_deg,
        camera_aspect=camera.height_px / camera.width_px,
        lidar_xyz_B_m=tuple(geometry.lidar_xyz_B_m), lidar_yaw_B_rad=geometry.lidar_yaw_B_rad,
        beam_angles_rad=tuple(float(a) for a in beam_angles(lidar)),
        lidar_max_range_m=lidar.max_range_m, lidar_period_s=1.0 / lidar.rate_hz,
        scan_offset_s=0.5 * step, frame_period_s=stack_params.tracker.period_s,
        frame_offset_s=stack_params.controller.offset_s + 0.5 * step,
        visual_period_s=visual_period_s)


def _xyz(xy, z: float) -> np.ndarray:
    """``(N, 2)`` points at height ``z`` as Meshcat's ``(3, N)``."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    return np.vstack([xy.T, np.full(len(xy), z)])


def _planar_transform(pose_S, z: float = 0.0) -> RigidTransform:
    return RigidTransform(RotationMatrix.MakeZRotation(float(pose_S[2])),
                          [float(pose_S[0]), float(pose_S[1]), z])


class _Flipbook:
    """Objects ``<path>/<k>`` shown one at a time: each hidden at time 0 and shown from its
    time until the next one's (keyed with ``time_in_recording``)."""

    def __init__(self, meshcat, path: str):
        self._meshcat = meshcat
        self.path = path
        self.count = 0

    def next_path(self) -> str:
        return f"{self.path}/{self.count:05d}"

    def shown(self, time_s: float) -> None:
        """Call after setting the object at :meth:`next_path`."""
        new = self.next_path()
        self._meshcat.SetProperty(new, "visible", False, 0.0)
        self._meshcat.SetProperty(new, "visible", True, time_s)
        if self.count:
            previous = f"{self.path}/{self.count - 1:05d}"
            self._meshcat.SetProperty(previous, "visible", False, time_s)
            # Untimed too: a recording without live updates still shows only the latest.
            self._meshcat.SetProperty(previous, "visible", False)
        self.count += 1


class MeshcatOverlays(LeafSystem):
    """Draws the robot's trail, the target's, the tracker's estimate, the lidar returns, the
    planner's steering and the camera's field of view in Meshcat (module docstring).

    .. pydrake_system::

        name: MeshcatOverlays
        input_ports:
        - robot.pose_true
        - target.marker.pose_true
        - target_estimate
        - target_covariance
        - track_status
        - steering
        - robot.scan

    Ports (layouts of :mod:`follower.conventions`; named after the ports that feed them):

    * ``robot.pose_true``, ``target.marker.pose_true``: ``[x_m, y_m, heading_rad]`` in W.
    * ``target_estimate``: ``[x_m, y_m, vx_mps, vy_mps]`` in W; ``target_covariance`` its
      4x4 covariance, row-major [m^2 ...].
    * ``track_status``: ``[status]`` (:class:`~follower.conventions.TrackStatus`).
    * ``steering``: ``[direction_rad, free_way, speed_factor]`` (direction in B).
    * ``robot.scan``: ranges [m] at ``settings.beam_angles_rad``.

    Args:
        meshcat: the Meshcat to draw in (the MeshcatVisualizer's).
        settings: :class:`OverlaySettings`.

    Publish-only (no state, no outputs): at initialization it clears ``settings.prefix`` and
    draws the static objects; every ``visual_period_s`` the trails and the moving frames;
    every ``frame_period_s`` (at ``frame_offset_s``) the estimate and the steering; every
    ``lidar_period_s`` the scan. Like ``MeshcatVisualizer`` it keeps what it has drawn
    (trail buffers, flipbook counters) in the system, reset at initialization: one
    simulation at a time.
    """

    def __init__(self, meshcat, settings: OverlaySettings | None = None):
        super().__init__()
        self._meshcat = meshcat
        self._settings = settings if settings is not None else OverlaySettings()
        s = self._settings
        self._beam_angles = np.asarray(s.beam_angles_rad, dtype=float)
        self._robot_pose_input = self.DeclareVectorInputPort("robot.pose_true", POSE_SIZE)
        self._target_pose_input = self.DeclareVectorInputPort("target.marker.pose_true",
                                                              POSE_SIZE)
        self._target_estimate_input = self.DeclareVectorInputPort("target_estimate",
                                                                  TARGET_ESTIMATE_SIZE)
        self._target_covariance_input = self.DeclareVectorInputPort(
            "target_covariance", TARGET_ESTIMATE_SIZE * TARGET_ESTIMATE_SIZE)
        self._track_status_input = self.DeclareVectorInputPort("track_status",
                                                               TRACK_STATUS_SIZE)
        self._steering_input = self.DeclareVectorInputPort("steering", STEERING_SIZE)
        self._scan_input = self.DeclareVectorInputPort("robot.scan", len(self._beam_angles))
        self.DeclareInitializationPublishEvent(self._initialize)
        self.DeclarePeriodicPublishEvent(period_sec=s.visual_period_s, offset_sec=0.0,
                                         publish=self._publish_motion)
        self.DeclarePeriodicPublishEvent(period_sec=s.frame_period_s,
                                         offset_sec=s.frame_offset_s,
                                         publish=self._publish_frame)
        self.DeclarePeriodicPublishEvent(period_sec=s.lidar_period_s,
                                         offset_sec=s.scan_offset_s, publish=self._publish_scan)
        self._trails = {}
        self._flipbooks = {}
        self._reset()

    @property
    def settings(self) -> OverlaySettings:
        return self._settings

    def path(self, name: str) -> str:
        """The Meshcat path of overlay ``name`` (one of :data:`OVERLAY_PATHS`)."""
        return f"{self._settings.prefix}/{name}"

    def _reset(self) -> None:
        s = self._settings
        self._trails = {name: TrailBuffer(s.trail_min_spacing_m, s.trail_segment_s)
                        for name in ("robot", "target")}
        self._trail_counts = dict.fromkeys(self._trails, 0)
        self._flipbooks = {name: _Flipbook(self._meshcat, self.path(name))
                           for name in ("estimate", "scan", "steering")}

    # -- events ---------------------------------------------------------------------------

    def _initialize(self, context):
        s = self._settings
        self._reset()
        self._meshcat.Delete(s.prefix)
        vertices, faces = frustum(math.radians(s.camera_horizontal_fov_deg), s.camera_aspect,
                                  s.camera_range_m)
        fov = self.path("camera") + "/fov"
        self._meshcat.SetTriangleMesh(fov + "/faces", vertices.T, faces.T.astype(np.int32),
                                      Rgba(1.0, 0.9, 0.2, 0.08))
        start, end = np.zeros((4, 3)), vertices[1:]
        ring = vertices[[1, 2, 3, 4]], vertices[[2, 3, 4, 1]]
        self._meshcat.SetLineSegments(fov + "/edges", np.c_[start.T, ring[0].T],
                                      np.c_[end.T, ring[1].T], 1.0, Rgba(0.8, 0.6, 0.0, 0.9))
        self._publish_motion(context)

    def _robot_pose_S(self, context) -> np.ndarray:
        return pose_to_scene(self._settings.X_SW, self._robot_pose_input.Eval(context))

    def _publish_motion(self, context):
        """Trails (finished segments), and the steering and camera frames on the robot."""
        s = self._settings
        t = context.get_time()
        robot_S = self._robot_pose_S(context)
        X_SB = _planar_transform(robot_S)
        self._meshcat.SetTransform(self.path("steering"), X_SB, t)
        X_BC = RigidTransform(RollPitchYaw(*s.camera_rpy_B_rad), list(s.camera_xyz_B_m))
        self._meshcat.SetTransform(self.path("camera"), X_SB @ X_BC, t)
        target_S = point_to_scene(s.X_SW, self._target_pose_input.Eval(context)[:2])
        for name, xy, rgba, z in (("robot", robot_S[:2], Rgba(0.1, 0.1, 0.1, 1.0), 0.02),
                                  ("target", target_S, Rgba(0.1, 0.35, 0.9, 1.0), 0.03)):
            segment = self._trails[name].add(t, xy)
            if segment is None:
                continue
            path = f"{self.path('trails/' + name)}/{self._trail_counts[name]:05d}"
            self._trail_counts[name] += 1
            self._meshcat.SetLine(path, _xyz(segment, z), 2.0, rgba)
            self._meshcat.SetProperty(path, "visible", False, 0.0)
            self._meshcat.SetProperty(path, "visible", True, t)

    def _publish_frame(self, context):
        """The estimate (cross + ellipse, status colour) and the steering arrow."""
        s = self._settings
        t = context.get_time()
        estimate = self._target_estimate_input.Eval(context)
        covariance = np.asarray(self._target_covariance_input.Eval(context)).reshape(4, 4)
        if np.all(np.isfinite(estimate[:2])):
            R = RotationMatrix.MakeZRotation(s.X_SW[2]).matrix()[:2, :2]
            centre = point_to_scene(s.X_SW, estimate[:2])
            start, end = estimate_segments(centre, R @ covariance[:2, :2] @ R.T, s.n_sigma)
            book = self._flipbooks["estimate"]
            rgba = Rgba(*status_rgba(self._track_status_input.Eval(context)[0]))
            self._meshcat.SetLineSegments(book.next_path(), _xyz(start, 0.03),
                                          _xyz(end, 0.03), 2.0, rgba)
            book.shown(t)
        direction, free_way, speed_factor = self._steering_input.Eval(context)
        if np.isfinite(direction) and np.isfinite(speed_factor):
            start, end = arrow_segments(float(direction),
                                        max(0.05, s.arrow_length_m * float(speed_factor)))
            book = self._flipbooks["steering"]
            rgba = Rgba(0.1, 0.75, 0.2, 1.0) if free_way > 0.5 else Rgba(1.0, 0.5, 0.0, 1.0)
            self._meshcat.SetLineSegments(book.next_path(), _xyz(start, 0.35),
                                          _xyz(end, 0.35), 3.0, rgba)
            book.shown(t)

    def _publish_scan(self, context):
        """The returns of the latest scan, in S (flipbook)."""
        from pydrake.perception import PointCloud

        s = self._settings
        ranges = np.asarray(self._scan_input.Eval(context), dtype=float)
        keep = np.isfinite(ranges) & (ranges < s.lidar_max_range_m)
        a = self._beam_angles[keep] + s.lidar_yaw_B_rad
        r = ranges[keep]
        points_B = np.c_[s.lidar_xyz_B_m[0] + r * np.cos(a), s.lidar_xyz_B_m[1] + r * np.sin(a)]
        robot_S = self._robot_pose_S(context)
        points_S = point_to_scene(robot_S, points_B)
        cloud = PointCloud(len(points_S))
        cloud.mutable_xyzs()[:] = _xyz(points_S, s.lidar_xyz_B_m[2])
        book = self._flipbooks["scan"]
        self._meshcat.SetObject(book.next_path(), cloud, 0.05, Rgba(0.9, 0.1, 0.1, 1.0))
        book.shown(context.get_time())


__all__ = ["MeshcatOverlays", "OverlaySettings", "OVERLAY_PATHS", "overlay_settings"]
