"""The robot's geometry, read once from its model (``follower/models/follower_robot.sdf``).

Every stage that needs a dimension of the robot (the drive's and the odometry's wheel radius
and half track, the tracker's camera offset, the planner's lidar mount and footprint) gets it
from :class:`RobotGeometry`, which :func:`read_robot_geometry` measures on the finalized
plant; ``meta.json`` carries it (:meth:`RobotGeometry.to_dict`) so analysis code never
hard-codes a mount either. Nothing else in the project states these numbers.

Frame ``B`` (:mod:`follower.conventions`): the chassis frame, midway between the wheel
centres on the ground, +x forward, +y left, +z up.
"""

import functools
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

ROBOT_SDF = Path(__file__).resolve().parent.parent / "models" / "follower_robot.sdf"
"""The robot model: chassis, two wheels (``left_wheel_joint``, ``right_wheel_joint``), a
caster, the frames ``camera_optical`` and ``lidar_mount``."""

CHASSIS = "chassis"
WHEEL_JOINTS = ("left_wheel_joint", "right_wheel_joint")
CAMERA_FRAME = "camera_optical"
LIDAR_FRAME = "lidar_mount"


@dataclass(frozen=True, kw_only=True)
class RobotGeometry:
    """Kinematic dimensions of the robot, as measured on its model.

    Attributes:
        wheel_radius_m: r_k of SPEC eq. 5.1 (the wheels' contact spheres) [m].
        half_track_m: r_r of SPEC eq. 5.1, half the distance between the wheel centres [m].
        camera_xyz_B_m: the camera's optical centre in B [m].
        camera_rpy_B_rad: the optical frame C's roll-pitch-yaw in B [rad] (+z_C along the
            optical axis).
        lidar_xyz_B_m: the lidar mount L in B [m].
        lidar_yaw_B_rad: the mount's yaw in B [rad] (beam angle 0 along +x_L).
        footprint_radius_m: radius of the smallest circle about B's origin that covers every
            collision shape of the robot, seen from above [m].
    """

    wheel_radius_m: float
    half_track_m: float
    camera_xyz_B_m: tuple[float, float, float]
    camera_rpy_B_rad: tuple[float, float, float]
    lidar_xyz_B_m: tuple[float, float, float]
    lidar_yaw_B_rad: float
    footprint_radius_m: float

    @property
    def camera_xy_B_m(self) -> list[float]:
        """(x, y) of the camera's optical centre in B [m] (what the tracker needs)."""
        return [float(self.camera_xyz_B_m[0]), float(self.camera_xyz_B_m[1])]

    def to_dict(self) -> dict:
        """JSON-ready dict (``meta.json``'s ``robot`` block)."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}

    @staticmethod
    def from_dict(data: dict) -> "RobotGeometry":
        """Inverse of :meth:`to_dict`."""
        return RobotGeometry(**{k: (tuple(v) if isinstance(v, list) else v)
                                for k, v in data.items()})


def _planar_reach(shape, X_BG) -> float:
    """Largest horizontal distance from B's origin of a shape posed at X_BG [m]."""
    from pydrake.geometry import Box, Cylinder, Sphere

    p = X_BG.translation()
    if isinstance(shape, Box):
        half = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1)
                            for sz in (-1, 1)]) * half
        points = (X_BG.rotation().matrix() @ corners.T).T + p
        return float(np.max(np.hypot(points[:, 0], points[:, 1])))
    if isinstance(shape, Sphere):
        return float(math.hypot(p[0], p[1]) + shape.radius())
    if isinstance(shape, Cylinder):  # bounded by its circumscribed sphere
        return float(math.hypot(p[0], p[1]) + math.hypot(shape.radius(),
                                                        0.5 * shape.length()))
    raise ValueError(f"robot model: unsupported collision shape {type(shape).__name__}")


def read_robot_geometry(plant, scene_graph, instance) -> RobotGeometry:
    """Measures :class:`RobotGeometry` on a finalized plant's robot ``instance``.

    The wheel radius is the radius of each wheel's collision sphere (they must agree), the
    half track half the distance between the wheel bodies' origins, the mounts the fixed
    poses of the ``camera_optical`` and ``lidar_mount`` frames in the chassis.
    """
    from pydrake.geometry import Sphere
    from pydrake.math import RigidTransform, RollPitchYaw

    inspector = scene_graph.model_inspector()
    context = plant.CreateDefaultContext()
    chassis = plant.GetBodyByName(CHASSIS, instance)
    B = chassis.body_frame()
    if chassis.is_floating_base_body():  # measure in B, free of the start pose's round-off
        plant.SetFreeBodyPose(context, chassis, RigidTransform())

    radii, wheel_y = [], []
    for joint_name in WHEEL_JOINTS:
        wheel = plant.GetJointByName(joint_name, instance).child_body()
        spheres = [inspector.GetShape(g) for g in plant.GetCollisionGeometriesForBody(wheel)]
        spheres = [s for s in spheres if isinstance(s, Sphere)]
        if len(spheres) != 1:
            raise ValueError(f"robot model: {wheel.name()} needs one collision sphere")
        radii.append(spheres[0].radius())
        wheel_y.append(plant.CalcRelativeTransform(context, B, wheel.body_frame())
                       .translation()[1])
    if radii[0] != radii[1]:
        raise ValueError(f"robot model: wheel radii differ: {radii}")

    reach = 0.0
    for index in plant.GetBodyIndices(instance):
        body = plant.get_body(index)
        X_BBody = plant.CalcRelativeTransform(context, B, body.body_frame())
        for g in plant.GetCollisionGeometriesForBody(body):
            reach = max(reach, _planar_reach(inspector.GetShape(g),
                                             X_BBody @ inspector.GetPoseInFrame(g)))

    X_BC = plant.GetFrameByName(CAMERA_FRAME, instance).GetFixedPoseInBodyFrame()
    X_BL = plant.GetFrameByName(LIDAR_FRAME, instance).GetFixedPoseInBodyFrame()
    return RobotGeometry(
        wheel_radius_m=float(radii[0]),
        half_track_m=float(0.5 * abs(wheel_y[0] - wheel_y[1])),
        camera_xyz_B_m=tuple(float(v) for v in X_BC.translation()),
        camera_rpy_B_rad=tuple(float(v) for v in RollPitchYaw(X_BC.rotation()).vector()),
        lidar_xyz_B_m=tuple(float(v) for v in X_BL.translation()),
        lidar_yaw_B_rad=float(RollPitchYaw(X_BL.rotation()).yaw_angle()),
        footprint_radius_m=reach,
    )


@functools.cache
def model_geometry() -> RobotGeometry:
    """:class:`RobotGeometry` of the robot model on its own (parsed once into a throwaway
    plant), for code that has no plant of its own: benchmarks, the detector bench."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    (instance,) = Parser(plant).AddModels(str(ROBOT_SDF))
    plant.Finalize()
    return read_robot_geometry(plant, scene_graph, instance)
