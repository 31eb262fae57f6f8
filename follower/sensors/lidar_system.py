"""``Lidar2d``: the planar lidar as a Drake LeafSystem around :mod:`follower.sensors.lidar`."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from pydrake.geometry import (
    Box,
    Capsule,
    Convex,
    Cylinder,
    Ellipsoid,
    GeometryId,
    Mesh,
    Role,
    Sphere,
)
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem

from follower.sensors.lidar import (
    LidarParams,
    Primitive,
    RayCaster,
    add_range_noise,
    beam_angles,
    cast_scan,
)


def shape_to_primitive(shape, name: str = "", obb=None):
    """``(Primitive, X_GP)`` for a Drake shape, or None for a shape the lidar ignores.

    ``X_GP`` (4x4) is the primitive's pose in the geometry frame: identity for the
    primitives; for ``Mesh`` / ``Convex`` the shape is approximated by its oriented bounding
    box ``obb`` (from ``SceneGraphInspector.GetObbInGeometryFrame``), if given. ``HalfSpace``
    (the ground) and anything else return None.
    """
    identity = np.eye(4)
    if isinstance(shape, Box):
        return Primitive("box", tuple(shape.size()), name), identity
    if isinstance(shape, Cylinder):
        return Primitive("cylinder", (shape.radius(), shape.length()), name), identity
    if isinstance(shape, Sphere):
        return Primitive("sphere", (shape.radius(),), name), identity
    if isinstance(shape, Capsule):
        return Primitive("capsule", (shape.radius(), shape.length()), name), identity
    if isinstance(shape, Ellipsoid):
        return Primitive("ellipsoid", (shape.a(), shape.b(), shape.c()), name), identity
    if isinstance(shape, Mesh | Convex) and obb is not None:
        return (Primitive("box", tuple(2.0 * np.asarray(obb.half_width())), name),
                obb.pose().GetAsMatrix4())
    return None  # HalfSpace (the ground) and anything else


class Lidar2d(LeafSystem):
    """A planar laser scanner by analytic ray casting against the scene's primitive shapes.

    .. pydrake_system::

        name: Lidar2d
        input_ports:
        - query_object
        output_ports:
        - scan
        - hit_geometry
        - scan_time

    Ports:

    * ``query_object``: the ``QueryObject`` of ``scene_graph`` (poses of the geometries).
    * ``scan``: ``params.num_beams`` ranges [m], one per beam angle of
      :func:`~follower.sensors.lidar.beam_angles` (mount frame L, counter-clockwise from
      +x_L); ``max_range_m`` for a beam without a return.
    * ``hit_geometry``: ``params.num_beams`` values, the hit GeometryId's value
      (``GeometryId.get_value()``) as a float per beam, -1 for none.
    * ``scan_time``: ``[t_s]``, the time the scan in ``scan`` was taken (``k / rate_hz``
      for scan ``k``; -inf before the first). A consumer evaluated at a scan's own time
      may run before the scan's update (all discrete updates at one time read the state
      before any of them, and the plant's reads the commands computed from it): ``scan``
      then still holds the scan before, and so does this stamp. Stamp the data with it,
      never with the clock (``floor(t * rate_hz) / rate_hz`` is a scan too new there).

    At construction, every geometry with the proximity role in ``scene_graph`` (boxes,
    cylinders, spheres, capsules, ellipsoids; meshes as their oriented bounding boxes;
    half-spaces ignored) becomes a :class:`~follower.sensors.lidar.Primitive`, except the
    excluded ones: the robot's own geometry. Foliage is not solid because the scene gives it
    no proximity role. Poses come from the ``query_object`` at every scan (anchored
    geometries are read once). Build the whole scene before constructing this system.

    Args:
        plant: the finalized MultibodyPlant, registered with ``scene_graph``.
        scene_graph: its SceneGraph (``query_object`` must be connected to its query output).
        body: the body carrying the lidar.
        X_BL: pose of the mount frame L in ``body``'s frame (RigidTransform or 4x4); the
            scan lies in L's x-y plane (levelled to the horizontal through L's origin with
            ``params.level_scan``), angle 0 along +x_L, positive to the left.
        params: :class:`~follower.sensors.lidar.LidarParams` (defaults if None).
        excluded_bodies: bodies whose collision geometries are not seen; None (the default)
            excludes every body of ``body``'s model instance (the robot itself), or nothing
            when ``body`` is the world body (a fixed lidar).
        excluded_geometry_ids: further GeometryIds not to see.

    State and update: discrete state ``ranges`` (N), ``hit_geometry`` (N) and ``scan_count``
    (1), updated by a periodic event at ``params.rate_hz`` (offset 0). Scan number ``k``
    (``k = 0, 1, ...``) is ``ranges = clip(r_k + n_k, 0, max_range)`` on beams with a
    return, where ``r_k`` is the exact first-hit distance and ``n_k ~ N(0, std^2)`` is drawn
    from ``numpy.random.default_rng([seed, k])``; beams without a return read ``max_range``.
    Before the first scan, ranges are ``max_range`` and hits -1. The outputs are the state
    (no direct feedthrough).
    """

    def __init__(self, plant, scene_graph, body, X_BL, params: LidarParams | None = None,
                 excluded_bodies: Iterable | None = None,
                 excluded_geometry_ids: Iterable[GeometryId] = ()):
        super().__init__()
        self._params = params if params is not None else LidarParams()
        self._params.validate()
        if not plant.is_finalized():
            raise ValueError("Lidar2d: plant must be finalized")
        X_BL = X_BL if isinstance(X_BL, RigidTransform) else RigidTransform(np.asarray(X_BL))
        self._X_BL = X_BL.GetAsMatrix4()
        self._mount_frame_id = plant.GetBodyFrameIdOrThrow(body.index())
        self._angles = beam_angles(self._params)

        if excluded_bodies is None:
            own = body.model_instance()
            # A lidar fixed to the world must not exclude the world's geometry.
            excluded_bodies = ([] if own == plant.world_body().model_instance()
                               else [plant.get_body(i) for i in plant.GetBodyIndices(own)])
        excluded = set(excluded_geometry_ids)
        for excluded_body in excluded_bodies:
            excluded.update(plant.GetCollisionGeometriesForBody(excluded_body))

        inspector = scene_graph.model_inspector()
        world = inspector.world_frame_id()
        primitives, ids, X_GP, static_pose = [], [], [], []
        for geometry_id in inspector.GetAllGeometryIds(Role.kProximity):
            if geometry_id in excluded or inspector.IsDeformableGeometry(geometry_id):
                continue
            shape = inspector.GetShape(geometry_id)
            obb = (inspector.GetObbInGeometryFrame(geometry_id)
                   if isinstance(shape, Mesh | Convex) else None)
            converted = shape_to_primitive(shape, inspector.GetName(geometry_id), obb)
            if converted is None:
                continue
            primitive, X = converted
            primitives.append(primitive)
            ids.append(geometry_id)
            X_GP.append(X)
            if inspector.GetFrameId(geometry_id) == world:
                X_WG = inspector.GetPoseInFrame(geometry_id).GetAsMatrix4()
                static_pose.append(X_WG @ X)
            else:
                static_pose.append(None)
        self._caster = RayCaster(primitives)
        self._geometry_ids = tuple(ids)
        self._id_values = np.array([g.get_value() for g in ids] + [-1], dtype=float)
        self._poses = np.stack([p if p is not None else np.eye(4) for p in static_pose]
                               ) if ids else np.zeros((0, 4, 4))
        self._dynamic = [(i, ids[i], X_GP[i]) for i, p in enumerate(static_pose) if p is None]

        n = self._params.num_beams
        self._query_object_input = self.DeclareAbstractInputPort(
            "query_object", scene_graph.get_query_output_port().Allocate())
        self._ranges_index = self.DeclareDiscreteState(np.full(n, self._params.max_range_m))
        self._hits_index = self.DeclareDiscreteState(np.full(n, -1.0))
        self._count_index = self.DeclareDiscreteState(1)
        self._scan_output = self.DeclareStateOutputPort("scan", self._ranges_index)
        self._hit_geometry_output = self.DeclareStateOutputPort("hit_geometry",
                                                                self._hits_index)
        self._scan_time_output = self.DeclareVectorOutputPort(
            "scan_time", BasicVector(1), self._calc_scan_time,
            prerequisites_of_calc={self.discrete_state_ticket(self._count_index)})
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=1.0 / self._params.rate_hz, offset_sec=0.0, update=self._update)

    @property
    def params(self) -> LidarParams:
        return self._params

    def scan_angles(self) -> np.ndarray:
        """Beam angles [rad] in the mount frame (see :func:`follower.sensors.lidar.beam_angles`)."""
        return self._angles.copy()

    def geometry_ids(self) -> tuple[GeometryId, ...]:
        """The geometries the lidar sees, in primitive order."""
        return self._geometry_ids

    def primitives(self) -> tuple[Primitive, ...]:
        """The primitives the lidar casts against, in :meth:`geometry_ids` order."""
        return self._caster.primitives

    def compute_scan(self, query_object):
        """Noise-free ``(ranges, hit_geometry_value)`` for the poses in ``query_object``."""
        poses = self._poses.copy()
        for i, geometry_id, X_GP in self._dynamic:
            poses[i] = query_object.GetPoseInWorld(geometry_id).GetAsMatrix4() @ X_GP
        X_WL = query_object.GetPoseInWorld(self._mount_frame_id).GetAsMatrix4() @ self._X_BL
        ranges, hit = cast_scan(self._caster, X_WL, poses, self._params, self._angles)
        return ranges, self._id_values[hit]

    def _calc_scan_time(self, context, output: BasicVector) -> None:
        count = context.get_discrete_state(self._count_index).GetAtIndex(0)
        output.SetAtIndex(0, (count - 1.0) / self._params.rate_hz if count >= 1.0 else -np.inf)

    def _update(self, context, discrete_state):
        query_object = self._query_object_input.Eval(context)
        ranges, hit_values = self.compute_scan(query_object)
        count = int(context.get_discrete_state(self._count_index).GetAtIndex(0))
        p = self._params
        if p.range_noise_std_m > 0.0:
            rng = np.random.default_rng([p.seed, count])
            ranges = add_range_noise(ranges, hit_values, p.range_noise_std_m, p.max_range_m,
                                     rng)
        discrete_state.set_value(self._ranges_index, ranges)
        discrete_state.set_value(self._hits_index, hit_values)
        discrete_state.set_value(self._count_index, [count + 1.0])
