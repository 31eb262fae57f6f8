"""TargetTracker: the Drake LeafSystem around :mod:`follower.estimation.target_tracker`."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from follower.conventions import MEASUREMENT_SIZE, POSE_SIZE, SCALAR_SIZE
from follower.estimation.target_tracker import TrackerParams, TrackManager, TrackState
from follower.perception.people_motion import PEOPLE_MOTION_SIZE, unpack

__all__ = ["TargetTracker", "TrackerParams"]


class TargetTracker(LeafSystem):
    """World-frame constant-velocity Kalman tracker of the followed target (SPEC §3.4).

    .. pydrake_system::

        name: TargetTracker
        input_ports:
        - measurement
        - pose_estimate
        - people_motion (optional)
        output_ports:
        - target_estimate
        - target_covariance
        - track_status
        - target_distance_bearing
        - update_source

    Ports (layouts of :mod:`follower.conventions`):

    * ``measurement``: ``[valid, range_m, bearing_rad, stamp_s]`` from the marker detector.
    * ``pose_estimate``: ``[x_m, y_m, heading_rad]`` of ``B`` in ``W`` (odometry).
    * ``people_motion`` (optional): the lidar's person candidates in ``W`` with their
      velocities, ``[count, x_m, y_m, vx_mps, vy_mps, ...]``
      (:class:`~follower.perception.people_motion_system.PeopleMotion`). Unconnected: the
      marker alone updates the track.
    * ``target_estimate``: ``[x_m, y_m, vx_mps, vy_mps]`` of the target in ``W`` (the
      IMM's mix; the velocity the manoeuvring model's with ``manoeuvre_velocity``).
    * ``target_covariance``: the 4x4 covariance of the IMM's mix, row-major (16)
      [m^2, m^2/s, m^2/s^2].
    * ``track_status``: ``[status]``, a :class:`~follower.conventions.TrackStatus`
      (0 waiting, 1 tracking, 2 coasting, 3 lost).
    * ``target_distance_bearing``: ``[distance_m, bearing_rad]`` for the controller: the
      forward distance ``d = |r| cos(phi)`` [m] and the bearing ``phi`` [rad] of eqs.
      3.20-3.21 (positive to the left), from the estimate and the pose at the last update.
    * ``update_source``: ``[source]``, a :class:`~follower.conventions.UpdateSource` (0 none,
      1 marker, 2 lidar): what updated the track at the last update.

    Args:
        params: :class:`~follower.estimation.target_tracker.TrackerParams` (defaults if None).

    Update law, every ``params.period_s`` seconds (from ``params.offset_s``), with ``m`` and
    ``p`` the input values at the update time ``t``::

        state[n+1] = TrackManager(params).step(state[n], time_s=t, pose=p, measurement=m)

    i.e. the measurement (if fresh, finite and inside the Mahalanobis gate) is converted into
    ``W`` with the pose at its stamp, the filter is predicted to the stamp
    (``x = F x, P = F P F^T + Q``), updated (``H = [I 0]``) and predicted on to ``t``; see
    :mod:`follower.estimation.target_tracker` for the status rules. The initial state is
    WAITING with the estimate ``reference_distance_m`` straight ahead of the origin pose.
    All outputs are discrete state (``DeclareStateOutputPort``): no direct feedthrough, so the
    tracker is safe inside the control loop; outputs at time ``t`` hold the result of the
    last update at or before ``t``.
    """

    def __init__(self, params: TrackerParams | None = None):
        super().__init__()
        self._params = params if params is not None else TrackerParams()
        self._params.validate()
        self._manager = TrackManager(self._params)
        initial = self._manager.initial_state()

        self._measurement_input = self.DeclareVectorInputPort(
            "measurement", BasicVector(MEASUREMENT_SIZE))
        self._pose_estimate_input = self.DeclareVectorInputPort(
            "pose_estimate", BasicVector(POSE_SIZE))
        self._people_motion_input = self.DeclareVectorInputPort(
            "people_motion", BasicVector(PEOPLE_MOTION_SIZE))

        self._mean_index = self.DeclareDiscreteState(initial.mean)
        self._covariance_index = self.DeclareDiscreteState(initial.covariance.ravel())
        self._status_index = self.DeclareDiscreteState(np.array([float(initial.status)]))
        self._distance_bearing_index = self.DeclareDiscreteState(initial.distance_bearing)
        self._bookkeeping_index = self.DeclareDiscreteState(initial.bookkeeping())
        self._models_index = self.DeclareDiscreteState(initial.models_vector())

        self._target_estimate_output = self.DeclareStateOutputPort(
            "target_estimate", self._mean_index)
        self._target_covariance_output = self.DeclareStateOutputPort(
            "target_covariance", self._covariance_index)
        self._track_status_output = self.DeclareStateOutputPort(
            "track_status", self._status_index)
        self._target_distance_bearing_output = self.DeclareStateOutputPort(
            "target_distance_bearing", self._distance_bearing_index)
        self._update_source_output = self.DeclareVectorOutputPort(
            "update_source", BasicVector(SCALAR_SIZE),
            lambda context, out: out.SetFromVector(
                [context.get_discrete_state(self._bookkeeping_index).value()[-1]]),
            prerequisites_of_calc={self.discrete_state_ticket(self._bookkeeping_index)})

        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=self._params.period_s, offset_sec=self._params.offset_s,
            update=self._update)

    @property
    def params(self) -> TrackerParams:
        return self._params

    def read_state(self, context) -> TrackState:
        """The pure :class:`TrackState` held in ``context`` (a copy)."""
        return TrackState.from_vectors(
            context.get_discrete_state(self._mean_index).value(),
            context.get_discrete_state(self._covariance_index).value(),
            context.get_discrete_state(self._status_index).value(),
            context.get_discrete_state(self._distance_bearing_index).value(),
            context.get_discrete_state(self._bookkeeping_index).value(),
            context.get_discrete_state(self._models_index).value(),
        )

    def _people_motion(self, context) -> np.ndarray | None:
        if not self._people_motion_input.HasValue(context):
            return None
        return unpack(self._people_motion_input.Eval(context))

    def _update(self, context, discrete_state):
        state = self.read_state(context)
        pose = self._pose_estimate_input.Eval(context)
        people = self._people_motion(context)
        new_state, _ = self._manager.step(
            state,
            time_s=context.get_time(),
            pose=pose,
            measurement=self._measurement_input.Eval(context),
            people_W=None if people is None else people[:, :2],
            people_velocity_W=None if people is None else people[:, 2:],
        )
        discrete_state.get_mutable_vector(self._mean_index).SetFromVector(new_state.mean)
        discrete_state.get_mutable_vector(self._covariance_index).SetFromVector(
            new_state.covariance.ravel()
        )
        discrete_state.get_mutable_vector(self._status_index).SetFromVector(
            [float(new_state.status)]
        )
        discrete_state.get_mutable_vector(self._distance_bearing_index).SetFromVector(
            new_state.distance_bearing
        )
        discrete_state.get_mutable_vector(self._bookkeeping_index).SetFromVector(
            new_state.bookkeeping()
        )
        discrete_state.get_mutable_vector(self._models_index).SetFromVector(
            new_state.models_vector()
        )
