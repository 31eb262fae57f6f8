"""The robot's colour camera: a plain ``RgbdSensor`` on a VTK renderer with explicit lights.

The pure helper :func:`intrinsics` needs no pydrake; the builders import it lazily.

Camera optical frame ``C`` (Drake/OpenCV): +z along the optical axis, +x image right,
+y image down (see :mod:`follower.conventions`). Pixel coordinates here are OpenCV's
(pixel centres at integers), principal point at the image centre ``c = (size - 1) / 2``.
Drake's ``CameraInfo`` puts the origin at the top-left corner of the top-left pixel (pixel
centres at +0.5), so the camera is built with ``center = c + 0.5 = size / 2`` (measured: a
centred marker renders centred on OpenCV column 255.5 of 512).
"""


import math
from dataclasses import dataclass, field


@dataclass(kw_only=True)
class LightParams:
    """One light of the renderer.

    Attributes:
        type: ``"directional"`` or ``"point"`` (Drake ``LightParameter.type``).
        frame: ``"world"`` or ``"camera"`` (camera lights move with the camera).
        direction: for directional lights, the direction the light travels, in ``frame``.
        position_m: for point lights, the position in ``frame`` [m].
        intensity: brightness multiplier (1.0 = full white).
    """

    type: str = "directional"
    frame: str = "world"
    direction: list[float] = field(default_factory=lambda: [0.3, 0.2, -1.0])
    position_m: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    intensity: float = 0.6


def _default_lights() -> list[LightParams]:
    # A sun from above (lights the floor) and a soft light from the camera (lights faces
    # towards it, such as the marker on a person's back). Together with the ambient term
    # a frontal white face renders near 230/255 and the floor is not black.
    return [
        LightParams(type="directional", frame="world", direction=[0.3, 0.2, -1.0],
                    intensity=0.55),
        LightParams(type="directional", frame="camera", direction=[0.0, 0.0, 1.0],
                    intensity=0.45),
    ]


@dataclass(kw_only=True)
class CameraParams:
    """The robot's camera (standard conditions: 512 x 512, 60 deg horizontal FOV).

    Attributes:
        width_px: image width [px].
        height_px: image height [px].
        horizontal_fov_deg: horizontal field of view [deg] (square pixels: fy = fx).
        rate_hz: frame rate [Hz] (the detector's periodic event renders a frame; the follow
            diagram takes the detector's, 20 Hz).
        near_clip_m: near clipping plane [m].
        far_clip_m: far clipping plane [m].
        renderer_name: name of the render engine registered with the SceneGraph.
        ambient: ambient light (0..1) applied through the renderer's lights: VTK has no
            separate ambient term here, so it is emulated by a camera-fixed light of this
            intensity added to ``lights``.
        lights: the explicit lights (the default headlight renders a flat floor black).
        background_rgb: clear colour (sky), 0..1.
    """

    width_px: int = 512
    height_px: int = 512
    horizontal_fov_deg: float = 60.0
    rate_hz: float = 20.0
    near_clip_m: float = 0.05
    far_clip_m: float = 60.0
    renderer_name: str = "vtk"
    ambient: float = 0.25
    lights: list[LightParams] = field(default_factory=_default_lights)
    background_rgb: list[float] = field(default_factory=lambda: [0.8, 0.9, 1.0])

    def validate(self) -> None:
        """Raises ValueError naming the field if a value is out of range.

        Ranges: ``width_px``, ``height_px`` 8-2048 (a 512 x 512 frame renders in ~10 ms),
        ``horizontal_fov_deg`` [1, 170], ``rate_hz`` [0.1, 100], ``near_clip_m`` [0.001, 10],
        ``far_clip_m`` (near_clip_m, 1000], ``ambient`` [0, 1], each light's ``intensity``
        [0, 10], ``direction`` (not all zero) and ``position_m`` finite within 1000,
        ``background_rgb`` 3 values in [0, 1].
        """
        from follower.ranges import Range, check_ranges

        check_ranges(self, "CameraParams", {
            "width_px": Range(8, 2048, integer=True),
            "height_px": Range(8, 2048, integer=True),
            "rate_hz": Range(0.1, 100.0),
            "near_clip_m": Range(0.001, 10.0),
            "far_clip_m": Range(0.01, 1000.0),
            "background_rgb": Range(0.0, 1.0),
        })
        for i, light in enumerate(self.lights):
            check_ranges(light, f"CameraParams.lights[{i}]", {
                "intensity": Range(0.0, 10.0),
                "direction": Range(-1000.0, 1000.0),
                "position_m": Range(-1000.0, 1000.0),
            })
            if len(light.direction) != 3 or not any(light.direction):
                raise ValueError(f"CameraParams.lights[{i}].direction must be 3 numbers, not "
                                 f"all zero, got {light.direction}")
            if len(light.position_m) != 3:
                raise ValueError(f"CameraParams.lights[{i}].position_m must be 3 numbers, got "
                                 f"{light.position_m}")
        if not 1.0 <= self.horizontal_fov_deg <= 170.0:
            raise ValueError(
                "CameraParams.horizontal_fov_deg must be in [1, 170], "
                f"got {self.horizontal_fov_deg}"
            )
        if not self.rate_hz > 0.0:
            raise ValueError(f"CameraParams.rate_hz must be > 0, got {self.rate_hz}")
        if not 0.0 < self.near_clip_m < self.far_clip_m:
            raise ValueError(
                "CameraParams.near_clip_m and far_clip_m must satisfy 0 < near < far, "
                f"got {self.near_clip_m}, {self.far_clip_m}"
            )
        if not 0.0 <= self.ambient <= 1.0:
            raise ValueError(f"CameraParams.ambient must be in [0, 1], got {self.ambient}")
        for i, light in enumerate(self.lights):
            if light.type not in ("directional", "point"):
                raise ValueError(
                    f"CameraParams.lights[{i}].type must be 'directional' or 'point', "
                    f"got {light.type!r}"
                )
            if light.frame not in ("world", "camera"):
                raise ValueError(
                    f"CameraParams.lights[{i}].frame must be 'world' or 'camera', "
                    f"got {light.frame!r}"
                )
            if light.intensity < 0.0:
                raise ValueError(f"CameraParams.lights[{i}].intensity must be >= 0")
        if len(self.background_rgb) != 3:
            raise ValueError("CameraParams.background_rgb must have 3 values")


def intrinsics(params: CameraParams) -> tuple[float, float, float, float]:
    """Pinhole intrinsics ``(fx, fy, cx, cy)`` [px] of the camera.

    ``fx = (w / 2) / tan(fov_h / 2)`` (thesis eq. 3.6 inverted), ``fy = fx`` (square pixels),
    ``c = (size - 1) / 2`` in OpenCV pixel coordinates (pixel centres at integers).
    """
    params.validate()
    fx = 0.5 * params.width_px / math.tan(0.5 * math.radians(params.horizontal_fov_deg))
    return fx, fx, 0.5 * (params.width_px - 1), 0.5 * (params.height_px - 1)


def camera_matrix(params: CameraParams):
    """The 3x3 OpenCV camera matrix K of :func:`intrinsics`."""
    import numpy as np

    fx, fy, cx, cy = intrinsics(params)
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


def render_engine_params(params: CameraParams):
    """``RenderEngineVtkParams`` with the explicit lights (and ambient) of ``params``."""
    import numpy as np
    from pydrake.geometry import LightParameter, RenderEngineVtkParams, Rgba

    params.validate()
    lights = []
    if params.ambient > 0.0:
        lights.append(LightParameter(type="directional", frame="camera",
                                     direction=[0.0, 0.0, 1.0], intensity=params.ambient,
                                     color=Rgba(1.0, 1.0, 1.0, 1.0)))
    for light in params.lights:
        kwargs = dict(type=light.type, frame=light.frame, intensity=light.intensity,
                      color=Rgba(1.0, 1.0, 1.0, 1.0))
        if light.type == "directional":
            direction = np.asarray(light.direction, dtype=float)
            norm = np.linalg.norm(direction)
            if not norm > 0.0:
                raise ValueError("CameraParams.lights[].direction must be non-zero")
            kwargs["direction"] = direction / norm
        else:
            kwargs["position"] = np.asarray(light.position_m, dtype=float)
        lights.append(LightParameter(**kwargs))
    return RenderEngineVtkParams(lights=lights,
                                 default_clear_color=np.asarray(params.background_rgb, float))


def add_vtk_renderer(scene_graph, name: str = "vtk", params: CameraParams | None = None) -> str:
    """Adds a VTK render engine called ``name`` with explicit lights; returns ``name``.

    Does nothing if the scene graph already has a renderer of that name.
    """
    from pydrake.geometry import MakeRenderEngineVtk

    params = params or CameraParams()
    if scene_graph.HasRenderer(name):
        return name
    scene_graph.AddRenderer(name, MakeRenderEngineVtk(render_engine_params(params)))
    return name


def make_color_depth_cameras(params: CameraParams):
    """``(ColorRenderCamera, DepthRenderCamera)`` for ``params`` (sensor frame = C)."""
    from pydrake.geometry import (
        ClippingRange,
        ColorRenderCamera,
        DepthRange,
        DepthRenderCamera,
        RenderCameraCore,
    )
    from pydrake.math import RigidTransform
    from pydrake.systems.sensors import CameraInfo

    fx, fy, cx, cy = intrinsics(params)
    info = CameraInfo(width=int(params.width_px), height=int(params.height_px),
                      focal_x=fx, focal_y=fy, center_x=cx + 0.5, center_y=cy + 0.5)
    core = RenderCameraCore(params.renderer_name, info,
                            ClippingRange(params.near_clip_m, params.far_clip_m),
                            RigidTransform())
    color = ColorRenderCamera(core, False)
    depth = DepthRenderCamera(core, DepthRange(params.near_clip_m * 1.01,
                                               params.far_clip_m * 0.99))
    return color, depth


def add_rgbd_camera(builder, scene_graph, parent_frame_id, X_PC, params: CameraParams,
                    name: str = "camera"):
    """Adds a plain ``RgbdSensor`` (renders only when a port is evaluated) to ``builder``.

    Args:
        builder: the ``DiagramBuilder`` holding ``scene_graph``.
        scene_graph: the ``SceneGraph``; a VTK renderer ``params.renderer_name`` is added
            if missing (:func:`add_vtk_renderer`).
        parent_frame_id: ``FrameId`` the camera is rigidly attached to (e.g.
            ``plant.GetBodyFrameIdOrThrow(body.index())``).
        X_PC: pose of the optical frame C in the parent frame.
        params: :class:`CameraParams`.
        name: system name.

    Returns the ``RgbdSensor``; its ``query_object`` input is connected to the scene graph.
    Its ``color_image`` output port is an ``ImageRgba8U``.
    """
    from pydrake.systems.sensors import RgbdSensor

    add_vtk_renderer(scene_graph, params.renderer_name, params)
    color, depth = make_color_depth_cameras(params)
    sensor = builder.AddNamedSystem(name, RgbdSensor(parent_frame_id, X_PC, color, depth))
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    return sensor
