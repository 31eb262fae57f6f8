"""People in a planar laser scan (pure numpy): clusters whose size and shape fit a body.

The marker says *who* the target is; the lidar says *where* a person is, every scan,
whichever way they face. A scan is cut into clusters, each judged on its size and shape:

1. **Points.** Beams with a return (``range < max_range_m``) become points in the robot frame
   B through the mount ``(x_L, y_L, yaw_L)``.
2. **Clusters.** Neighbouring beams (in beam order; a full circle wraps) belong to one
   cluster while the gap between their points is at most
   ``max(cluster_gap_m, gap_beams * r * dtheta)``: the second term lets a far surface, whose
   returns are ``r dtheta`` apart, stay one cluster.
3. **A body?** A cluster is a person candidate when it has at least ``min_points`` returns,
   its width (the chord from its first to its last point) is within
   ``[min_width_m, max_width_m]`` (a torso or a pair of legs seen at hip height is 0.2-0.6 m
   wide; a wall or a table is wider, a table leg or a pole narrower), and it is not concave
   towards the sensor: its middle point is no farther than ``max_concavity_m`` behind the
   chord (a body is convex; the inside of a corner is not).
4. **Where.** The candidate's *surface point* is the return nearest the middle of the arc
   (what a follower behind the person sees: the back, where the marker is worn), its
   *centre* that point moved half the width further along the beam.

A simulated person is one cylinder (``radius_m``), so it is seen as one convex arc; on a real
robot legs give two arcs a few centimetres apart, which step 2 joins when ``cluster_gap_m``
exceeds the gap between the legs. Anything person-sized and convex (a pillar as thin as a
person, a bin) is a candidate too: the tracker's gate and the marker decide identity.

Layout of a candidates vector (:func:`pack`, the ``people`` port of
:class:`~follower.perception.lidar_people_system.LidarPeopleDetector`): ``[count, x_0,
y_0, w_0, x_1, y_1, w_1, ...]``: surface points (x, y) in B [m] and widths [m], nearest
first, zero-padded to :data:`MAX_CANDIDATES`.
"""

import math
from dataclasses import dataclass

import numpy as np

MAX_CANDIDATES = 16
CANDIDATE_FIELDS = 3  # x_m, y_m, width_m (in B)
PEOPLE_SIZE = 1 + MAX_CANDIDATES * CANDIDATE_FIELDS


MOTION_POINTS = ("surface", "centre")
"""Which point of a candidate its velocity is measured on (``LidarPeopleParams.motion_point``)."""

PAIRINGS = ("predicted", "nearest")
"""How a candidate is paired with an earlier scan's
(:func:`follower.perception.people_motion.pairs`; ``LidarPeopleParams.motion_pairing``)."""


@dataclass(kw_only=True)
class LidarPeopleParams:
    """Parameters of the lidar person detector.

    Attributes:
        cluster_gap_m: neighbouring returns closer than this are one cluster [m].
        gap_beams: ... or closer than this many beam spacings at their range [1].
        min_points: fewest returns of a candidate [1] (a person 6 m away is 3-4 returns
            wide at 1 degree per beam).
        min_width_m: narrowest candidate [m].
        max_width_m: widest candidate [m].
        max_concavity_m: how far the middle of a cluster may lie behind its chord [m].
        motion_window_s: candidates' velocities are measured against a scan one to two of
            these back (:mod:`follower.perception.people_motion`) [s].
        motion_carry: a candidate that scan does not pair keeps the velocity it had in the
            scan before, if it pairs with itself there (someone seen again after being
            hidden behind another walker; :func:`~follower.perception.people_motion.motion`).
            Off: unknown for a window or two, and the safety layer takes them for standing.
            On (session 13): crowd, 50 variants, runs with some intrusion 4 -> 1, mean abs
            bearing 0.016 -> 0.011 rad, RMSE the same; park and doorway the same;
            person_stops the same to the bit.
        motion_pairing: how a candidate is paired with an earlier scan's
            (:func:`~follower.perception.people_motion.pairs`): "predicted" (one to one,
            the earlier ones moved on along their velocities: two walkers who cross stay
            themselves) or "nearest" (sessions 5-11: the nearest earlier one, whoever).
        motion_point: which point of a candidate its velocity is measured on: "centre"
            (the surface point moved half the width along the beam) or "surface" (sessions
            5-22). A surface point slides round a body the robot drives past, at ``R v / D``
            for a body of radius ``R`` at ``D`` from the sensor passed at ``v``: park variant
            4's pillar (0.25 m, 0.8 m away, at 1.1 m/s) read 0.3 m/s, a walker to rule 3,
            which sped the robot into her stop (0.71 m); its centre read 0.03-0.1 m/s.
            The candidates' positions are their surface points either way. Session 23,
            variants 0-49 (with ``lidar_pair_until_standing``): the park's closest to her
            of all runs 0.713 -> 0.842 m, its medians the same; the crowd's the same, its
            closest to anything 0.019 m less in 40 runs of 50 (not traced), one run more
            with intrusion (variant 28, 1.6 s: fay walks up the robot's back).
    """

    cluster_gap_m: float = 0.12
    gap_beams: float = 2.5
    min_points: int = 3
    min_width_m: float = 0.15
    max_width_m: float = 0.65
    max_concavity_m: float = 0.03
    motion_window_s: float = 0.3
    motion_carry: bool = True
    motion_pairing: str = "predicted"
    motion_point: str = "centre"

    def validate(self) -> None:
        """Raises ValueError naming the field; ranges: the gap, widths and concavity in
        [0, 5] m, ``gap_beams`` in [0, 50], ``min_points`` in [1, 100],
        ``motion_window_s`` in [0.01, 10] s."""
        if self.motion_pairing not in PAIRINGS:
            raise ValueError(f"LidarPeopleParams.motion_pairing must be one of {PAIRINGS}, "
                             f"got {self.motion_pairing!r}")
        if self.motion_point not in MOTION_POINTS:
            raise ValueError(f"LidarPeopleParams.motion_point must be one of {MOTION_POINTS}, "
                             f"got {self.motion_point!r}")
        if not (math.isfinite(self.motion_window_s) and 0.01 <= self.motion_window_s <= 10.0):
            raise ValueError(f"LidarPeopleParams.motion_window_s must be in [0.01, 10], got "
                             f"{self.motion_window_s}")
        for name, high in (("cluster_gap_m", 5.0), ("gap_beams", 50.0), ("min_width_m", 5.0),
                           ("max_width_m", 5.0), ("max_concavity_m", 5.0)):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 <= value <= high):
                raise ValueError(f"LidarPeopleParams.{name} must be in [0, {high:g}], got "
                                 f"{value}")
        if not (int(self.min_points) == self.min_points and 1 <= self.min_points <= 100):
            raise ValueError(f"LidarPeopleParams.min_points must be in [1, 100], got "
                             f"{self.min_points}")
        if not self.min_width_m < self.max_width_m:
            raise ValueError("LidarPeopleParams.min_width_m must be < max_width_m")


@dataclass(frozen=True)
class PersonCandidate:
    """A person-like cluster: surface point and centre in B [m], width [m], returns [1]."""

    surface_xy_m: tuple[float, float]
    centre_xy_m: tuple[float, float]
    width_m: float
    points: int


def scan_points_B(ranges, angles, max_range_m: float,
                  mount_xy_yaw=(0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """(points (N, 2) in B, a mask (N,) of the beams with a return)."""
    ranges = np.asarray(ranges, dtype=float)
    hit = np.isfinite(ranges) & (ranges < max_range_m)
    x_l, y_l, yaw = mount_xy_yaw
    a = np.asarray(angles, dtype=float) + yaw
    points = np.c_[x_l + ranges * np.cos(a), y_l + ranges * np.sin(a)]
    return points, hit


def clusters(ranges, angles, max_range_m: float, params: LidarPeopleParams,
             mount_xy_yaw=(0.0, 0.0, 0.0), full_circle: bool = True) -> list[np.ndarray]:
    """Beam-index arrays of the clusters of returns (step 2 of the module docstring)."""
    points, hit = scan_points_B(ranges, angles, max_range_m, mount_xy_yaw)
    n = len(points)
    if n == 0 or not np.any(hit):
        return []
    dtheta = 2.0 * math.pi / n if full_circle else (
        abs(float(angles[-1] - angles[0])) / max(n - 1, 1))
    r = np.asarray(ranges, dtype=float)
    nxt = np.roll(np.arange(n), -1)
    gap = np.linalg.norm(points[nxt] - points, axis=1)
    limit = np.maximum(params.cluster_gap_m,
                       params.gap_beams * np.minimum(r, r[nxt]) * dtheta)
    joined = hit & hit[nxt] & (gap <= limit)  # beam k joins beam k + 1
    if not full_circle:
        joined[-1] = False
    out, current = [], []
    start = int(np.flatnonzero(~joined)[0]) + 1 if not np.all(joined) else 0
    for step in range(n):
        k = (start + step) % n
        if hit[k]:
            current.append(k)
        if not joined[k]:
            if current:
                out.append(np.array(current))
            current = []
    if current:
        out.append(np.array(current))
    return out


def detect_people(ranges, angles, max_range_m: float, params: LidarPeopleParams,
                  mount_xy_yaw=(0.0, 0.0, 0.0), full_circle: bool = True
                  ) -> list[PersonCandidate]:
    """The person candidates of one scan, nearest first (module docstring)."""
    points, _ = scan_points_B(ranges, angles, max_range_m, mount_xy_yaw)
    sensor = np.asarray(mount_xy_yaw[:2], dtype=float)
    found = []
    for idx in clusters(ranges, angles, max_range_m, params, mount_xy_yaw, full_circle):
        if len(idx) < params.min_points:
            continue
        p = points[idx]
        chord = p[-1] - p[0]
        width = float(np.hypot(*chord))
        if not params.min_width_m <= width <= params.max_width_m:
            continue
        middle = p[len(p) // 2]
        # Signed depth of the middle point behind the chord, seen from the sensor.
        normal = np.array([-chord[1], chord[0]]) / max(width, 1e-9)
        if np.dot(normal, 0.5 * (p[0] + p[-1]) - sensor) < 0:
            normal = -normal
        behind = float(np.dot(middle - 0.5 * (p[0] + p[-1]), normal))
        if behind > params.max_concavity_m:
            continue
        centre = centres_B(middle, width, sensor)[0]
        found.append(PersonCandidate(surface_xy_m=(float(middle[0]), float(middle[1])),
                                     centre_xy_m=(float(centre[0]), float(centre[1])),
                                     width_m=width, points=int(len(idx))))
    found.sort(key=lambda c: math.hypot(*c.surface_xy_m))
    return found


def centres_B(surface_B, widths_m, sensor_xy_m=(0.0, 0.0)) -> np.ndarray:
    """(N, 2) centres of candidates from their surface points (N, 2) and widths (N,): each
    surface point moved half its width further along the beam from the sensor (step 4)."""
    surface = np.asarray(surface_B, dtype=float).reshape(-1, 2)
    ray = surface - np.asarray(sensor_xy_m, dtype=float)
    ray /= np.maximum(np.hypot(ray[:, 0], ray[:, 1]), 1e-9)[:, None]
    return surface + 0.5 * np.asarray(widths_m, dtype=float).reshape(-1, 1) * ray


def pack_rows(rows, fields: int) -> np.ndarray:
    """A ``[count, row_0..., row_1..., ...]`` port vector of ``1 + MAX_CANDIDATES * fields``
    from (N, fields) rows; extra rows are dropped, the rest is zero."""
    rows = np.asarray(rows, dtype=float).reshape(-1, fields)[:MAX_CANDIDATES]
    out = np.zeros(1 + MAX_CANDIDATES * fields)
    out[0] = len(rows)
    out[1:1 + fields * len(rows)] = rows.ravel()
    return out


def unpack_rows(vector, fields: int) -> np.ndarray:
    """Inverse of :func:`pack_rows`: (count, fields); a vector of the wrong size or with a
    non-finite count has none."""
    v = np.asarray(vector, dtype=float).ravel()
    ok = len(v) == 1 + MAX_CANDIDATES * fields and math.isfinite(v[0])
    count = min(max(int(round(v[0])) if ok else 0, 0), MAX_CANDIDATES)
    return v[1:1 + fields * count].reshape(count, fields)


def pack(candidates: list[PersonCandidate]) -> np.ndarray:
    """The port vector of :data:`PEOPLE_SIZE` (module docstring); extra ones are dropped."""
    return pack_rows([[*c.surface_xy_m, c.width_m] for c in candidates], CANDIDATE_FIELDS)


def unpack(vector) -> np.ndarray:
    """(count, 3) array of [x_m, y_m, width_m] in B from a port vector."""
    return unpack_rows(vector, CANDIDATE_FIELDS)
