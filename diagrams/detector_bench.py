"""The detector bench: the thesis's table 5.1 (max / stable distance and yaw, ms per frame).

The robot's camera (its mount read from the robot model: optical centre 1.0 m above the
ground, looking along +x) looks at a 0.10 m marker on a torso-like backing board at 1.1 m
height. No dynamics: the marker is a free body whose pose is set in the context, then the
camera port is evaluated. Each pose is rendered several times with a small seeded jitter of
the pose (position, yaw, roll) and of the lighting (a photometric gain/offset and sensor
noise applied to the rendered frame, since the renderer's lights are fixed at construction).

A frame counts as detected only when a reported target (any correlation match; the target
id for ArUco) *is* the true marker: its centre (diagonal intersection) lies within
``max(centre_tolerance_px, centre_tolerance_fraction * side)`` of the true projected centre
and its mean side within ``side_tolerance_fraction`` of the true projected mean side (so the
outline of the quiet zone, 1.4 times wider, does not count). Every other reported target
is a false detection; they are counted per detector (``false_detections``, and the frames
holding one, ``false_detection_frames``).

Timing: each detector's own ``time_s`` per frame (median in the table). The detectors run
on the same frame one after the other in an order that rotates every frame, because the
first one after a render runs ~0.5 ms slower (measured: cold caches and CPU clock).

``follower bench-detectors [--quick] [--out DIR]`` writes ``results.json``, ``table.md``
(thesis numbers beside ours) and ``detection_rate.png``.
"""


import argparse
import json
import math
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from diagrams.detector_table import (  # noqa: F401 (re-exported)
    THESIS_TABLE,
    max_limit,
    stable_limit,
    table_markdown,
)
from follower.markers import MarkerSpec
from follower.perception.detection import diagonal_intersection
from follower.perception.preprocess import side_lengths
from follower.sensors.camera import CameraParams, intrinsics

MARKER_HEIGHT_M = 1.1



@dataclass(kw_only=True)
class BenchParams:
    """The bench's sweep.

    Attributes:
        distances_m: camera-to-marker distances of the distance sweep (marker facing) [m].
        yaws_deg: marker yaws of the yaw sweep [deg] (about the vertical through its centre).
        yaw_sweep_distance_m: distance of the yaw sweep [m].
        frames_per_pose: frames per pose, each with its own jitter.
        jitter_position_m: standard deviation of the marker position jitter [m].
        jitter_angle_deg: standard deviation of the marker yaw/roll jitter [deg].
        jitter_gain: standard deviation of the photometric gain (1 + N(0, s)).
        jitter_offset: standard deviation of the photometric offset [grey levels].
        noise_sigma: sensor noise standard deviation [grey levels].
        stable_rate: detection rate that counts as stable (at a pose and all easier ones).
        centre_tolerance_px: smallest centre tolerance of a true detection [px].
        centre_tolerance_fraction: centre tolerance as a fraction of the true mean side
            (the larger of the two applies).
        side_tolerance_fraction: a true detection's mean side is within this fraction of
            the true projected mean side.
        seed: seed of all jitter.
    """

    distances_m: list[float] = field(
        default_factory=lambda: [round(0.5 + 0.25 * i, 2) for i in range(31)])
    yaws_deg: list[float] = field(default_factory=lambda: [float(y) for y in range(0, 90, 5)])
    yaw_sweep_distance_m: float = 1.5
    frames_per_pose: int = 10
    jitter_position_m: float = 0.01
    jitter_angle_deg: float = 1.0
    jitter_gain: float = 0.08
    jitter_offset: float = 6.0
    noise_sigma: float = 2.0
    stable_rate: float = 0.95
    centre_tolerance_px: float = 3.0
    centre_tolerance_fraction: float = 0.25
    side_tolerance_fraction: float = 0.25
    seed: int = 0


def quick_params() -> BenchParams:
    """A coarse sweep for CI (``--quick``)."""
    return BenchParams(
        distances_m=[0.5, 1.0, 2.0, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0, 7.0, 8.0],
        yaws_deg=[0.0, 20.0, 40.0, 55.0, 60.0, 65.0, 70.0, 75.0, 80.0, 85.0],
        frames_per_pose=4,
    )


def marker_pose_in_world(distance_m: float, yaw_rad: float = 0.0, lateral_m: float = 0.0,
                         roll_rad: float = 0.0):
    """``X_WM`` of a marker ``distance_m`` in front of the camera, facing it, then yawed.

    World = robot base frame B. Facing the camera: z_M = -x_W, y_M = +z_W (as on a
    person's back), x_M = y_M x z_M = -y_W. ``yaw_rad`` turns the marker about +z_W
    through its centre, ``roll_rad`` about its own normal.
    """
    from pydrake.math import RigidTransform, RotationMatrix

    R_facing = RotationMatrix(np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]))
    R = RotationMatrix.MakeZRotation(yaw_rad) @ R_facing @ RotationMatrix.MakeZRotation(roll_rad)
    camera = camera_position_B_m()
    p = [camera[0] + distance_m, camera[1] + lateral_m, MARKER_HEIGHT_M]
    return RigidTransform(R, p)


def camera_position_B_m() -> list[float]:
    """The robot's camera mount in B (the model's ``camera_optical`` frame) [m]."""
    from follower.world.robot_model import model_geometry

    return list(model_geometry().camera_xyz_B_m)


def camera_pose_in_world():
    """``X_WC``: the robot model's optical frame (z_C = +x_W, x_C = -y_W, y_C = -z_W)."""
    from pydrake.math import RigidTransform, RollPitchYaw

    from follower.world.robot_model import model_geometry

    geometry = model_geometry()
    return RigidTransform(RollPitchYaw(geometry.camera_rpy_B_rad), geometry.camera_xyz_B_m)


class BenchDiagram:
    """The built bench: diagram, context, and handles to set a pose and grab a frame."""

    def __init__(self, diagram, plant, camera, body, distractor_body, mesh_dir):
        self.diagram = diagram
        self.plant = plant
        self.camera = camera
        self.body = body
        self.distractor_body = distractor_body
        self._mesh_dir = mesh_dir  # keeps a TemporaryDirectory alive
        self.context = diagram.CreateDefaultContext()
        self._plant_context = plant.GetMyContextFromRoot(self.context)
        self._camera_context = camera.GetMyContextFromRoot(self.context)
        self.set_distractor_pose(None)

    def set_marker_pose(self, X_WM) -> None:
        self.plant.SetFreeBodyPose(self._plant_context, self.body, X_WM)

    def set_distractor_pose(self, X_WM) -> None:
        """Puts the second (non-target) marker at X_WM, or far behind the camera if None."""
        if self.distractor_body is None:
            return
        if X_WM is None:
            X_WM = marker_pose_in_world(-50.0)
        self.plant.SetFreeBodyPose(self._plant_context, self.distractor_body, X_WM)

    def render_rgba(self) -> np.ndarray:
        """Renders and returns a copy of the colour image (H, W, 4) uint8."""
        image = self.camera.color_image_output_port().Eval(self._camera_context)
        return np.array(image.data, copy=True)


def build(*, camera: CameraParams | None = None, marker: MarkerSpec | None = None,
          distractor: MarkerSpec | None = None, mesh_dir: str | Path | None = None):
    """Builds the bench diagram; returns a :class:`BenchDiagram` (its ``.diagram`` is a Diagram).

    Args:
        camera: camera parameters (standard conditions by default).
        marker: the target marker (DICT_4X4_50 id 0, 0.10 m by default).
        distractor: an optional second marker on its own body (e.g. another id).
        mesh_dir: where to write marker meshes (a temporary directory if None).
    """
    from pydrake.geometry import Box, GeometryInstance, MakePhongIllustrationProperties
    from pydrake.math import RigidTransform
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.multibody.tree import SpatialInertia
    from pydrake.systems.framework import DiagramBuilder

    from follower.sensors.camera import add_rgbd_camera
    from follower.world.marker import add_marker_visual

    camera = camera or CameraParams()
    marker = marker or MarkerSpec()
    keep = None
    if mesh_dir is None:
        keep = tempfile.TemporaryDirectory(prefix="follower_bench_")
        mesh_dir = keep.name
    mesh_dir = Path(mesh_dir)

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)

    def add_board(name: str, spec: MarkerSpec, colour):
        body = plant.AddRigidBody(name, SpatialInertia.SolidBoxWithMass(1.0, 0.3, 0.3, 0.02))
        add_marker_visual(plant, body, RigidTransform(), spec, mesh_dir, f"{name}_marker")
        # Backing board (a torso's back) 1 mm behind the printed face.
        board = GeometryInstance(RigidTransform([0.0, 0.0, -0.011]), Box(0.4, 0.5, 0.02),
                                 f"{name}_board")
        props = MakePhongIllustrationProperties(np.asarray(colour, float))
        board.set_illustration_properties(props)
        from pydrake.geometry import PerceptionProperties

        perception = PerceptionProperties()
        perception.AddProperty("phong", "diffuse", props.GetProperty("phong", "diffuse"))
        board.set_perception_properties(perception)
        plant.RegisterVisualGeometry(body, board)
        return body

    body = add_board("target", marker, [0.25, 0.3, 0.45, 1.0])
    distractor_body = None
    if distractor is not None:
        distractor_body = add_board("distractor", distractor, [0.45, 0.3, 0.25, 1.0])
    plant.RegisterVisualGeometry(plant.world_body(), RigidTransform([0.0, 0.0, -0.05]),
                                 Box(60.0, 60.0, 0.1), "ground",
                                 np.array([0.55, 0.55, 0.5, 1.0]))
    plant.Finalize()
    sensor = add_rgbd_camera(builder, scene_graph, scene_graph.world_frame_id(),
                             camera_pose_in_world(), camera, "camera")
    builder.ExportOutput(sensor.color_image_output_port(), "color_image")
    diagram = builder.Build()
    diagram.set_name("detector_bench")
    return BenchDiagram(diagram, plant, sensor, body, distractor_body, keep or mesh_dir)


def _jitter_frame(rgba: np.ndarray, rng: np.random.Generator, params: BenchParams):
    """Photometric jitter: gain, offset and Gaussian sensor noise on the RGB channels."""
    gain = 1.0 + params.jitter_gain * rng.standard_normal()
    offset = params.jitter_offset * rng.standard_normal()
    rgb = rgba[:, :, :3].astype(np.float32) * gain + offset
    rgb += params.noise_sigma * rng.standard_normal(rgb.shape).astype(np.float32)
    out = rgba.copy()
    out[:, :, :3] = np.clip(np.round(rgb), 0, 255).astype(np.uint8)
    return out


def project_corners(X_WM, camera: CameraParams, size_m: float) -> np.ndarray:
    """True image corners (4, 2) [px] of the black square at ``X_WM``, documented order
    (top-left, top-right, bottom-right, bottom-left of the printed marker)."""
    X_CM = camera_pose_in_world().inverse() @ X_WM
    h = 0.5 * size_m
    fx, fy, cx, cy = intrinsics(camera)
    corners = []
    for p_M in ([-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]):
        p = X_CM.multiply(np.array(p_M))
        corners.append([cx + fx * p[0] / p[2], cy + fy * p[1] / p[2]])
    return np.array(corners)


def matches_truth(corners, true_corners, params: BenchParams) -> bool:
    """True if a reported quad is the true marker (centre and size, see the module doc)."""
    corners = np.asarray(corners, float)
    true_corners = np.asarray(true_corners, float)
    if corners.shape != (4, 2) or not np.all(np.isfinite(corners)):
        return False
    true_side = float(np.mean(side_lengths(true_corners)))
    side = float(np.mean(side_lengths(corners)))
    tolerance = max(params.centre_tolerance_px, params.centre_tolerance_fraction * true_side)
    offset = np.linalg.norm(diagonal_intersection(corners) - diagonal_intersection(
        true_corners))
    return bool(offset <= tolerance and abs(side / true_side - 1.0)
                <= params.side_tolerance_fraction)


def make_detectors(marker: MarkerSpec):
    """The two detectors of the bench, tuned, for ``marker``."""
    from follower.markers import marker_core_image
    from follower.perception.aruco import ArucoMarkerDetector, ArucoParams
    from follower.perception.correlation import CorrelationDetector

    return {
        "correlation": CorrelationDetector(marker_core_image(marker)),
        "aruco": ArucoMarkerDetector(ArucoParams(dictionary=marker.aruco_dictionary,
                                                 target_ids=[marker.aruco_id])),
    }


def score_frame(result, name: str, marker: MarkerSpec, true_corners,
                params: BenchParams) -> tuple[bool, int]:
    """``(detected, false)``: whether a reported target is the true marker, and how many
    reported targets are not (ArUco: only the target id is a reported target)."""
    detected, false = False, 0
    for d in result.detections:
        if name == "aruco" and d.marker_id != marker.aruco_id:
            continue
        if matches_truth(d.corners, true_corners, params):
            detected = True
        else:
            false += 1
    return detected, false


def sweep(bench: BenchDiagram, params: BenchParams, marker: MarkerSpec,
          camera: CameraParams, detectors=None) -> dict:
    """Runs both sweeps; returns per-detector rates, limits and timings."""
    detectors = detectors or make_detectors(marker)
    rng = np.random.default_rng(params.seed)
    rates = {name: {"distance": [], "yaw": []} for name in detectors}
    times = {name: [] for name in detectors}
    render_times = []
    poses = [("distance", d, 0.0) for d in params.distances_m]
    poses += [("yaw", params.yaw_sweep_distance_m, y) for y in params.yaws_deg]
    counts = {}
    frame_index = 0
    false = dict.fromkeys(detectors, 0)
    false_frames = dict.fromkeys(detectors, 0)
    for kind, distance, yaw_deg in poses:
        hits = dict.fromkeys(detectors, 0)
        for _ in range(params.frames_per_pose):
            j = params.jitter_position_m * rng.standard_normal(3)
            a = np.radians(params.jitter_angle_deg) * rng.standard_normal(2)
            X_WM = marker_pose_in_world(distance + j[0], np.radians(yaw_deg) + a[0],
                                        j[1], a[1])
            X_WM.set_translation(X_WM.translation() + [0.0, 0.0, j[2]])
            bench.set_marker_pose(X_WM)
            start = time.perf_counter()
            rgba = bench.render_rgba()
            render_times.append(time.perf_counter() - start)
            frame = _jitter_frame(rgba, rng, params)
            truth = project_corners(X_WM, camera, marker.size_m)
            # The detector that runs first after a render pays ~0.5 ms more (cold caches,
            # CPU clock): the order rotates every frame so each pays it equally often.
            names = list(detectors)
            shift = frame_index % len(names)
            frame_index += 1
            for name in names[shift:] + names[:shift]:
                detector = detectors[name]
                result = detector.detect(frame)
                times[name].append(result.time_s)
                detected, wrong = score_frame(result, name, marker, truth, params)
                hits[name] += detected
                false[name] += wrong
                false_frames[name] += wrong > 0
        for name in detectors:
            rates[name][kind].append(hits[name] / params.frames_per_pose)
        counts[(kind, distance, yaw_deg)] = hits
    results = {}
    for name in detectors:
        d_rates, y_rates = rates[name]["distance"], rates[name]["yaw"]
        results[name] = {
            "max_distance_m": max_limit(params.distances_m, d_rates),
            "stable_distance_m": stable_limit(params.distances_m, d_rates, params.stable_rate),
            "max_yaw_deg": max_limit(params.yaws_deg, y_rates),
            "stable_yaw_deg": stable_limit(params.yaws_deg, y_rates, params.stable_rate),
            "ms_per_frame": 1e3 * float(np.median(times[name])),
            "ms_per_frame_mean": 1e3 * float(np.mean(times[name])),
            "false_detections": int(false[name]),
            "false_detection_frames": int(false_frames[name]),
            "frames": len(times[name]),
            "distance_rates": d_rates,
            "yaw_rates": y_rates,
        }
    return {"detectors": results, "render_ms_per_frame": 1e3 * float(np.median(render_times)),
            "distances_m": list(params.distances_m), "yaws_deg": list(params.yaws_deg)}


def plot(results: dict, path: Path) -> None:
    """Fig. 5.1's rate curves (:func:`follower.analysis.bench_figures.plot_detection_rates`)
    as a PNG."""
    from follower.analysis.bench_figures import plot_detection_rates

    plot_detection_rates(results).savefig(path, format="png", dpi=100)


def run_bench(params: BenchParams, out_dir: Path, *, camera: CameraParams | None = None,
              marker: MarkerSpec | None = None) -> dict:
    """Builds the bench, sweeps, writes results.json, table.md, detection_rate.png."""
    camera = camera or CameraParams()
    marker = marker or MarkerSpec()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    bench = build(camera=camera, marker=marker)
    start = time.perf_counter()
    results = sweep(bench, params, marker, camera)
    results["wall_time_s"] = time.perf_counter() - start
    results["params"] = asdict(params)
    results["marker"] = asdict(marker)
    results["thesis"] = THESIS_TABLE

    def clean(value):
        if isinstance(value, float) and not math.isfinite(value):
            return None
        if isinstance(value, dict):
            return {k: clean(v) for k, v in value.items()}
        if isinstance(value, list):
            return [clean(v) for v in value]
        return value

    results = clean(results)
    (out_dir / "results.json").write_text(json.dumps(results, indent=1))
    (out_dir / "table.md").write_text(table_markdown(results))
    plot(results, out_dir / "detection_rate.png")
    return results


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--quick", action="store_true", help="coarse sweep for CI (< 2 min)")
    parser.add_argument("--out", default="out/bench_detectors", help="output directory")
    parser.add_argument("--seed", type=int, default=0, help="jitter seed")


def run(args) -> int:
    params = quick_params() if args.quick else BenchParams()
    params.seed = int(args.seed)
    results = run_bench(params, Path(args.out))
    print(table_markdown(results))
    print(f"wrote {args.out}/results.json, table.md, detection_rate.png "
          f"({results['wall_time_s']:.1f} s)")
    return 0
