"""Clearance between the robot and everything solid around it (evaluation only)."""

import numpy as np
from pydrake.geometry import QueryObject
from pydrake.systems.framework import BasicVector, LeafSystem


class ClearanceMonitor(LeafSystem):
    """Smallest signed distance from the robot's geometry to obstacles and people.

    .. pydrake_system::

        name: ClearanceMonitor
        input_ports:
        - query_object
        output_ports:
        - clearance

    ``clearance`` is ``[min_distance_m, in_contact]``: the minimum over the pairs (robot
    proximity geometry, other proximity geometry) of the signed distance (negative when
    penetrating; capped at ``max_distance_m``), and 1.0 when it is <= ``contact_tolerance_m``.
    The ground and the robot's own geometry are not counted.

    Args:
        robot_ids: the robot's proximity GeometryIds (``plant.GetCollisionGeometriesForBody``).
        other_ids: the obstacles' and people's proximity GeometryIds.
        max_distance_m: distances beyond this are reported as this.
        contact_tolerance_m: a distance at or below this counts as a collision.
    """

    def __init__(self, robot_ids, other_ids, *, max_distance_m: float = 10.0,
                 contact_tolerance_m: float = 0.0):
        super().__init__()
        self._pairs = [(a, b) for a in robot_ids for b in other_ids]
        self._max = float(max_distance_m)
        self._tol = float(contact_tolerance_m)
        self._query = self.DeclareAbstractInputPort(
            "query_object", _abstract_query_object())
        self.DeclareVectorOutputPort("clearance", 2, self._calc)

    def _calc(self, context, output: BasicVector):
        query: QueryObject = self._query.Eval(context)
        best = self._max
        for a, b in self._pairs:
            distance = query.ComputeSignedDistancePairClosestPoints(a, b).distance
            best = min(best, distance)
        output.SetFromVector([best, 1.0 if best <= self._tol else 0.0])


def _abstract_query_object():
    from pydrake.common.value import Value

    return Value(QueryObject())


def count_contact_onsets(in_contact: np.ndarray) -> int:
    """Number of separate contact events in a 0/1 series (rising edges, counting t=0)."""
    c = np.asarray(in_contact, dtype=float) > 0.5
    if c.size == 0:
        return 0
    return int(c[0]) + int(np.count_nonzero(c[1:] & ~c[:-1]))
