"""Ground truth for evaluation only: planar poses of bodies in the world frame W.

The robot itself never reads these (it knows its pose from odometry, SPEC §2.2); they feed
the loggers and the metrics.
"""

import math

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem


def planar_pose(X_WB: RigidTransform) -> np.ndarray:
    """[x, y, yaw] of a RigidTransform (yaw of the body's +x projected on the ground)."""
    R = X_WB.rotation().matrix()
    p = X_WB.translation()
    return np.array([p[0], p[1], math.atan2(R[1, 0], R[0, 0])])


class PlanarPoseOfBodies(LeafSystem):
    """Planar poses of a list of bodies, expressed in W.

    .. pydrake_system::

        name: PlanarPoseOfBodies
        input_ports:
        - body_poses
        output_ports:
        - poses

    ``body_poses`` is the plant's ``body_poses`` output (poses in the scene frame S);
    ``poses`` is ``[x_0, y_0, yaw_0, x_1, ...]`` of each body in W, ``X_WB = X_SW^-1 X_SB``;
    with ``points`` given, the position is that of the point ``p_BQ`` fixed in the body
    (e.g. the marker's centre) and the yaw is still the body's.

    Args:
        bodies: the bodies (e.g. the robot's chassis, each person's torso).
        X_SW: the world frame W (the robot's start pose) in the scene frame S.
        points: optional ``p_BQ`` per body [m] (None = the body origin).
    """

    def __init__(self, bodies, X_SW: RigidTransform, points=None):
        super().__init__()
        self._indices = [int(b.index()) for b in bodies]
        self._points = [np.zeros(3) if p is None else np.asarray(p, dtype=float)
                        for p in (points or [None] * len(self._indices))]
        self._X_WS = X_SW.inverse()
        self._input = self.DeclareAbstractInputPort(
            "body_poses", _abstract_body_poses())
        self.DeclareVectorOutputPort("poses", 3 * len(self._indices), self._calc)

    def _calc(self, context, output: BasicVector):
        poses = self._input.Eval(context)
        out = []
        for i, p_BQ in zip(self._indices, self._points, strict=True):
            X_WB = self._X_WS @ poses[i]
            pose = planar_pose(X_WB)
            pose[:2] = (X_WB @ p_BQ)[:2]
            out.append(pose)
        output.SetFromVector(np.concatenate(out))


def _abstract_body_poses():
    from pydrake.common.value import Value

    return Value([RigidTransform()])
