"""Who crosses the robot's way (pure maths): people the planner leaves to the safety layer.

VFH+ plans round what the scan shows as if it stood still. A person crossing between the
robot and the target is gone a second later, but steering round them takes a valley beside
them, far off the target's direction: the robot leaves its way and the target leaves the
camera's view (crowd sweeps: the start of most failures). A follower does what a person
does: it keeps its line and lets them pass. The safety layer's yielding
(:mod:`follower.control.safety`, rule 3) slows it so that the two never meet.

A lidar candidate (:mod:`follower.perception.people_motion`, in W) is *crossing* when its
velocity across the line of sight from the robot is at least ``speed_mps`` and larger than
its velocity towards the robot: walking across, or slanting away. Someone walking at the
robot (the safety layer gives way), straight along its way (the robot overtakes round them)
or standing stays on the planner's map, as does anyone whose velocity is unknown.
"""

import numpy as np


def crossing_people(motion_W, robot_xy, speed_mps: float) -> np.ndarray:
    """(M, 2) positions in W of the crossing candidates among ``motion_W`` ((N, 4) rows
    ``[x, y, vx, vy]``; NaN velocity: unknown, not crossing) seen from ``robot_xy``."""
    rows = np.asarray(motion_W, dtype=float).reshape(-1, 4)
    rows = rows[np.all(np.isfinite(rows), axis=1)]
    if len(rows) == 0 or not np.isfinite(speed_mps):
        return np.zeros((0, 2))
    sight = rows[:, :2] - np.asarray(robot_xy, dtype=float).reshape(1, 2)
    length = np.hypot(sight[:, 0], sight[:, 1])
    unit = sight / np.maximum(length, 1e-9)[:, None]
    towards = -np.einsum("ij,ij->i", rows[:, 2:], unit)
    across = np.abs(rows[:, 2] * unit[:, 1] - rows[:, 3] * unit[:, 0])
    crossing = (length > 1e-9) & (across >= speed_mps) & (across > towards)
    return rows[crossing, :2]
