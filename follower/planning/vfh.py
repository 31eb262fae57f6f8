"""VFH+ obstacle avoidance (SPEC §4.1.2; Ulrich & Borenstein 1998) in vectorized numpy.

Everything is in the robot frame ``B`` (+x forward, +y left, angles counter-clockwise from
+x, positive = left; :mod:`follower.conventions`). Sector ``k`` (``k = 0 .. n-1``,
``n = 360 / alpha``) is centred on the direction ``k * alpha``; sector 0 is straight ahead.

The steps, as in the thesis, with its loose ends fixed:

0. *Target exclusion* (design rule 3): returns within ``target_exclusion_radius_m`` of the
   target's estimated position are removed first, so the followed person never blocks the
   way to themself; so are those near people crossing the way (``crossing_B``).
1. *Local grid*: square cells of ``cell_size_m`` centred on the robot, the active window is
   the disc of radius ``r_map = map_radius_m``. The certainty ``c_ij`` of a cell is the number
   of scan returns in it, capped at ``certainty_max`` (one scan, no memory).
2. *Direction and magnitude* of an occupied cell at ``(x_i, y_j)`` seen from the robot at
   the origin: ``beta_ij = atan2(y_j - 0, x_i - 0)`` (4.1, pointing from the robot to the
   cell) and ``m_ij = c_ij^2 (a - b d_ij^2)`` (4.2), with ``a - b r_map^2 = 1`` (4.3 with the
   square that VFH+ has and the thesis dropped), so ``b = (a - 1) / r_map^2`` and the edge
   of the window weighs ``c^2``.
3. *Enlargement*: ``gamma_ij = arcsin((r_rob + d_safety) / d_ij)`` (``pi / 2`` when the cell
   is closer than ``r_rob + d_safety``).
4. *Primary polar histogram*: ``H_k = sum m_ij`` over the cells with
   ``|wrap(k alpha - beta_ij)| <= gamma_ij`` (4.4-4.5).
5. *Binary histogram with hysteresis*: ``1`` (blocked) if ``H_k > tau_high``, ``0`` (free) if
   ``H_k < tau_low``, else the previous value (4.6; all free before the first step).
6. *Valleys* = circular runs of free sectors, from the right border sector ``k_r`` to the
   left border ``k_l`` (counter-clockwise). In sector units the free arc spans
   ``[k_r - 1/2, k_l + 1/2]``. A valley narrower than ``s_max`` sectors is *narrow*: one
   candidate, its centre ``(k_r + k_l) / 2`` (4.7). A *wide* one gets ``c_r = k_r - 1/2 +
   s_max / 2`` and ``c_l = k_l + 1/2 - s_max / 2`` (``s_max/2`` sectors in from each edge of the
   free arc, the same point when the width is exactly ``s_max``), and the target direction
   ``k_t`` if it lies between them (4.8). With every sector free the only candidate is
   ``k_t``. Candidates are real numbers in sector units; ``k_t = phi_t / alpha`` is exact.
7. *Cost*: ``g(c) = mu1 D(c, k_t) + mu2 D(c, k_h) + mu3 D(c, k_prev)`` with ``mu1 > mu2 + mu3``
   (4.9-4.10), ``D`` the circular distance in sectors, ``k_h = 0`` (the current heading: the
   histogram is in the robot frame, so the thesis's ``h / alpha`` is sector 0) and ``k_prev``
   the previous choice (0 if none). The least-cost candidate is chosen.

Outputs besides the direction: ``free_way`` (no return, after exclusion, within
``r_rob + d_safety`` of the straight segment from the robot to the target), and a
``speed_factor`` for the valley the robot drives through: 1 in a wide valley,
``max(min_speed_factor, width / s_max)`` in a narrow one (the thesis's robot slowed between
the tree and the passer-by), 0 when every sector is blocked (then the direction is the
previous choice, or 0). With a free way the robot heads straight for the target, so the
valley is the one holding the target's sector in the histogram of the returns nearer than
the target (plus the exclusion radius): what flanks the way, not what stands behind the
target (``min_speed_factor`` if that sector itself is blocked). Otherwise it is the chosen
candidate's valley.
"""

import math
from dataclasses import dataclass, field

import numpy as np

_ANGLE_TOLERANCE = 1e-9  # [rad] a sector centre exactly on beta +- gamma counts as covered


@dataclass(kw_only=True)
class VfhParams:
    """Parameters of the VFH+ planner (see the module docstring for the symbols).

    Attributes:
        map_radius_m: r_map, radius of the active window around the robot [m].
        cell_size_m: side of a grid cell [m].
        sector_deg: alpha, sector width [deg], dividing 360. 5 (thesis: 15): 15 deg sectors
            miss an enlarged 1 m door (doorway sweep: 58 % -> 100 % success).
        robot_radius_m: r_rob, radius of the robot's footprint [m]; the follow diagram sets it
            from the robot model (a scene cannot).
        safety_distance_m: d_safety, extra clearance added to the robot radius [m].
        magnitude_a: a in m = c^2 (a - b d^2); b follows from a - b r_map^2 = 1 [1].
        certainty_max: cap on a cell's certainty (returns counted per cell) [1].
        tau_low: lower hysteresis threshold on H_k (below: free) [1].
        tau_high: upper hysteresis threshold on H_k (above: blocked) [1].
        s_max_sectors: s_max, valleys this wide are wide [sectors]. 6 (30 deg; thesis 90
            swung far round the park's table; 10: park RMSE 0.333 against 0.300 m, docs/).
        mu1: cost weight of the distance to the target direction [1].
        mu2: cost weight of the distance to the current heading [1].
        mu3: cost weight of the distance to the previous choice [1]; mu1 > mu2 + mu3.
        target_exclusion_radius_m: returns this close to the target estimate are removed [m].
            0.4 (``robot_radius_m + safety_distance_m``): a 0.2 m body's returns all lie
            within 0.39 m of a back-worn marker that can be read, and nothing left outside
            the circle leaves a gap the way's corridor fits through (0.5 cleared one in the
            park's table face she walks into; park, held-out: 1.11 -> 1.08 m, mean bearing
            -0.0062 -> -0.0085 rad; docs/experiments.md, session 22).
        crossing_exclusion_radius_m: returns this close to a person crossing the robot's way
            are removed too (:mod:`follower.planning.crossing`; 0: plan round them) [m].
        crossing_speed_mps: a person moving this fast across the line of sight crosses [m/s].
        min_speed_factor: the lowest speed factor in a narrow valley [1]. 1: no slowing (the
            thesis's 0.3 costs distance: park 1.36 -> 1.47 m, doorway 1.06 -> 1.30 m).
    """

    map_radius_m: float = 3.0
    cell_size_m: float = 0.1
    sector_deg: float = 5.0
    robot_radius_m: float = 0.3
    safety_distance_m: float = 0.1
    magnitude_a: float = 10.0
    certainty_max: int = 3
    tau_low: float = 40.0
    tau_high: float = 80.0
    s_max_sectors: int = 6
    mu1: float = 5.0
    mu2: float = 2.0
    mu3: float = 2.0
    target_exclusion_radius_m: float = 0.4
    crossing_exclusion_radius_m: float = 0.4
    crossing_speed_mps: float = 0.4
    min_speed_factor: float = 1.0

    def validate(self) -> None:
        """Raises ValueError naming the first field that is out of range.

        Ranges: ``map_radius_m`` [0.1, 20], ``cell_size_m`` [0.01, 1] with at most 200 cells
        per map radius (a 401 x 401 grid), ``sector_deg`` [1, 120] dividing 360,
        ``robot_radius_m`` [0.01, 2], ``safety_distance_m`` and the exclusion radii [0, 5],
        ``crossing_speed_mps`` [0, 10], ``magnitude_a`` [1, 1000], ``certainty_max`` 1-100,
        ``tau_low`` [1e-3, 1e6], ``tau_high`` [tau_low, 1e6], ``s_max_sectors`` 1-number of
        sectors, ``mu1..3`` [0, 1000] with mu1 > mu2 + mu3, ``min_speed_factor`` [0, 1].
        """
        from follower.ranges import Range, check_ranges

        check_ranges(self, "VfhParams", {
            "map_radius_m": Range(0.1, 20.0), "cell_size_m": Range(0.01, 1.0),
            "sector_deg": Range(1.0, 120.0), "robot_radius_m": Range(0.01, 2.0),
            "safety_distance_m": Range(0.0, 5.0),
            "target_exclusion_radius_m": Range(0.0, 5.0),
            "crossing_exclusion_radius_m": Range(0.0, 5.0),
            "crossing_speed_mps": Range(0.0, 10.0),
            "magnitude_a": Range(1.0, 1000.0),
            "certainty_max": Range(1, 100, integer=True),
            "tau_low": Range(1e-3, 1e6),
            "tau_high": Range(0.0, 1e6, open_low=True),
            "s_max_sectors": Range(1, 360, integer=True),
            "mu1": Range(0.0, 1000.0), "mu2": Range(0.0, 1000.0), "mu3": Range(0.0, 1000.0),
            "min_speed_factor": Range(0.0, 1.0),
        })
        if self.map_radius_m / self.cell_size_m > 200.0:
            raise ValueError(f"VfhParams.cell_size_m must give at most 200 cells per "
                             f"map_radius_m, got {self.cell_size_m!r} for {self.map_radius_m!r}")
        n = 360.0 / self.sector_deg
        if abs(n - round(n)) > 1e-9 or round(n) < 3:
            raise ValueError(f"VfhParams.sector_deg must divide 360 into >= 3 sectors, got "
                             f"{self.sector_deg!r}")
        if self.cell_size_m >= self.map_radius_m:
            raise ValueError(f"VfhParams.cell_size_m must be below map_radius_m, got "
                             f"{self.cell_size_m!r}")
        if not (math.isfinite(self.magnitude_a) and self.magnitude_a >= 1.0):
            raise ValueError(f"VfhParams.magnitude_a must be >= 1 (a - b r_map^2 = 1 with "
                             f"b >= 0), got {self.magnitude_a!r}")
        if not (math.isfinite(self.tau_high) and self.tau_high >= self.tau_low):
            raise ValueError(f"VfhParams.tau_high must be >= tau_low, got {self.tau_high!r}")
        if (int(self.s_max_sectors) != self.s_max_sectors or self.s_max_sectors < 1
                or self.s_max_sectors > round(n)):
            raise ValueError(f"VfhParams.s_max_sectors must be an integer in [1, "
                             f"{round(n)}], got {self.s_max_sectors!r}")
        if not (math.isfinite(self.mu1) and self.mu1 > self.mu2 + self.mu3):
            raise ValueError(f"VfhParams.mu1 must exceed mu2 + mu3 (eq. 4.10), got mu1="
                             f"{self.mu1!r}, mu2={self.mu2!r}, mu3={self.mu3!r}")

    @property
    def num_sectors(self) -> int:
        return int(round(360.0 / self.sector_deg))

    @property
    def sector_rad(self) -> float:
        return math.radians(self.sector_deg)

    @property
    def enlargement_radius_m(self) -> float:
        """r_rob + d_safety [m]."""
        return self.robot_radius_m + self.safety_distance_m

    @property
    def magnitude_b(self) -> float:
        """b = (a - 1) / r_map^2 [1/m^2] (eq. 4.3 with the square)."""
        return (self.magnitude_a - 1.0) / self.map_radius_m**2

    @property
    def grid_half_cells(self) -> int:
        """Cells from the centre cell to the edge of the square grid."""
        return int(math.ceil(self.map_radius_m / self.cell_size_m))


@dataclass
class Valley:
    """A run of free sectors, counter-clockwise from ``right`` to ``right + width - 1``."""

    right: int
    width: int

    @property
    def left(self) -> int:
        """The left border sector, unwrapped (may exceed n - 1)."""
        return self.right + self.width - 1


@dataclass
class VfhResult:
    """One VFH+ step (angles in the robot frame, positive left; sectors as in the module)."""

    direction_rad: float
    free_way: bool
    speed_factor: float
    blocked: bool
    target_bearing_rad: float
    target_sector: float
    chosen_sector: float
    primary_histogram: np.ndarray
    target_B: np.ndarray
    binary_histogram: np.ndarray
    valleys: list[Valley] = field(default_factory=list)
    candidates: np.ndarray = field(default_factory=lambda: np.zeros(0))
    candidate_costs: np.ndarray = field(default_factory=lambda: np.zeros(0))
    candidate_valleys: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    certainty_grid: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    points_B: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    removed_points_B: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))


def scan_to_points(ranges, angles, max_range_m: float, mount_xy_yaw=(0.0, 0.0, 0.0)):
    """Returns of a planar scan as points ``(K, 2)`` in the robot frame [m].

    Beams at or beyond ``max_range_m`` (no return) are dropped. ``mount_xy_yaw`` is the
    lidar mount's planar pose in B: ``p_B = p_mount + R(yaw) r [cos a, sin a]``.
    """
    ranges = np.asarray(ranges, dtype=float)
    angles = np.asarray(angles, dtype=float)
    keep = np.isfinite(ranges) & (ranges < max_range_m)
    r, a = ranges[keep], angles[keep] + float(mount_xy_yaw[2])
    return np.stack([mount_xy_yaw[0] + r * np.cos(a), mount_xy_yaw[1] + r * np.sin(a)], axis=1)


def exclude_target(points_B, target_B, radius_m: float):
    """Splits points into ``(kept, removed)``: removed = within ``radius_m`` of the target
    (or of any of several, ``target_B`` (M, 2))."""
    points_B = np.asarray(points_B, dtype=float).reshape(-1, 2)
    centres = np.asarray(target_B, dtype=float).reshape(-1, 2)
    delta = points_B[:, None, :] - centres[None, :, :]
    near = np.any(np.einsum("ijk,ijk->ij", delta, delta) <= radius_m * radius_m, axis=1)
    return points_B[~near], points_B[near]


def certainty_grid(points_B, params: VfhParams) -> np.ndarray:
    """Cell certainties ``(G, G)``, ``G = 2 grid_half_cells + 1``, robot in the centre cell.

    Cell ``[i, j]`` is centred on ``((i - h) s, (j - h) s)`` (``h`` = half cells, ``s`` = cell
    size): first index along x_B, second along y_B. Cells outside the window disc are empty.
    """
    h = params.grid_half_cells
    g = 2 * h + 1
    points_B = np.asarray(points_B, dtype=float).reshape(-1, 2)
    idx = np.rint(points_B / params.cell_size_m).astype(np.int64)
    inside = np.all(np.abs(idx) <= h, axis=1)
    window_cells = params.map_radius_m / params.cell_size_m
    inside &= np.einsum("ij,ij->i", idx, idx) <= window_cells**2 + 1e-9
    idx = idx[inside] + h
    counts = np.bincount(idx[:, 0] * g + idx[:, 1], minlength=g * g).reshape(g, g)
    return np.minimum(counts, int(params.certainty_max))


def cell_vectors(grid, params: VfhParams):
    """Occupied cells: ``(certainty, beta, distance)`` arrays (eq. 4.1 direction)."""
    h = params.grid_half_cells
    i, j = np.nonzero(grid)
    x = (i - h) * params.cell_size_m
    y = (j - h) * params.cell_size_m
    return grid[i, j].astype(float), np.arctan2(y, x), np.hypot(x, y)


def primary_histogram(grid, params: VfhParams) -> np.ndarray:
    """``H_k``, ``k = 0 .. n-1`` (eqs. 4.2-4.5)."""
    c, beta, d = cell_vectors(grid, params)
    n = params.num_sectors
    if c.size == 0:
        return np.zeros(n)
    m = c * c * (params.magnitude_a - params.magnitude_b * d * d)
    ratio = np.divide(params.enlargement_radius_m, d, out=np.full_like(d, 2.0), where=d > 0)
    gamma = np.arcsin(np.minimum(ratio, 1.0))
    sector_angles = np.arange(n) * params.sector_rad
    diff = np.abs(np.mod(sector_angles[None, :] - beta[:, None] + np.pi, 2 * np.pi) - np.pi)
    covered = diff <= gamma[:, None] + _ANGLE_TOLERANCE
    return m @ covered


def binary_histogram(primary, previous, tau_low: float, tau_high: float) -> np.ndarray:
    """Hysteresis (eq. 4.6): 1 above tau_high, 0 below tau_low, else ``previous`` (int)."""
    primary = np.asarray(primary, dtype=float)
    previous = (np.zeros(primary.shape, dtype=int) if previous is None
                else np.asarray(previous).astype(int))
    return np.where(primary > tau_high, 1, np.where(primary < tau_low, 0, previous))


def find_valleys(binary) -> list[Valley]:
    """Circular runs of free (0) sectors, each from its right border counter-clockwise.

    Every sector free gives one valley of the full width starting at sector 0.
    """
    binary = np.asarray(binary).astype(int)
    n = binary.size
    free = binary == 0
    if free.all():
        return [Valley(0, n)]
    if not free.any():
        return []
    # Rotate so that the sequence starts just after a blocked sector, then scan runs.
    shift = int(np.flatnonzero(~free)[0]) + 1
    rolled = np.roll(free, -shift).astype(np.int8)
    edges = np.diff(np.concatenate([[0], rolled, [0]]))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1)
    return [Valley(int((s + shift) % n), int(e - s)) for s, e in zip(starts, ends, strict=True)]


def circular_sector_distance(a, b, n: int):
    """``D(a, b) = min(|a - b| mod n, n - |a - b| mod n)`` in sectors (eq. 4.10)."""
    d = np.mod(np.asarray(a, dtype=float) - np.asarray(b, dtype=float), n)
    return np.minimum(d, n - d)


def valley_candidates(valleys, target_sector: float, params: VfhParams):
    """Candidate sectors (float) and the index of the valley of each (eqs. 4.7-4.8)."""
    n = params.num_sectors
    s_max = params.s_max_sectors
    candidates, owners = [], []
    for v_index, valley in enumerate(valleys):
        if valley.width >= n:
            found = [target_sector % n]
        elif valley.width < s_max:
            found = [valley.right + (valley.width - 1) / 2.0]
        else:
            c_r = valley.right - 0.5 + s_max / 2.0
            c_l = valley.left + 0.5 - s_max / 2.0
            found = [c_r] if c_l - c_r < 1e-9 else [c_r, c_l]
            # Target sector unwrapped into the valley's range, relative to its right edge.
            k_t = valley.right - 0.5 + np.mod(target_sector - (valley.right - 0.5), n)
            if c_r < k_t < c_l:
                found.append(k_t)
        candidates.extend(np.mod(found, n))
        owners.extend([v_index] * len(found))
    return np.asarray(candidates, dtype=float), np.asarray(owners, dtype=int)


def candidate_costs(candidates, target_sector: float, previous_sector: float,
                    params: VfhParams):
    """``g = mu1 D(c, k_t) + mu2 D(c, 0) + mu3 D(c, k_prev)`` (eq. 4.9)."""
    n = params.num_sectors
    return (params.mu1 * circular_sector_distance(candidates, target_sector, n)
            + params.mu2 * circular_sector_distance(candidates, 0.0, n)
            + params.mu3 * circular_sector_distance(candidates, previous_sector, n))


def direct_way_is_free(points_B, target_B, half_width_m: float) -> bool:
    """No point within ``half_width_m`` of the segment from the robot (origin) to the target."""
    points_B = np.asarray(points_B, dtype=float).reshape(-1, 2)
    target_B = np.asarray(target_B, dtype=float).reshape(2)
    if points_B.shape[0] == 0:
        return True
    length = float(np.hypot(*target_B))
    if length < 1e-9:
        dist = np.hypot(points_B[:, 0], points_B[:, 1])
    else:
        u = target_B / length
        s = np.clip(points_B @ u, 0.0, length)
        dist = np.hypot(points_B[:, 0] - s * u[0], points_B[:, 1] - s * u[1])
    return bool(np.all(dist > half_width_m))


def _valley_speed_factor(width: int, params: VfhParams) -> float:
    if width >= params.s_max_sectors:
        return 1.0
    return max(params.min_speed_factor, width / params.s_max_sectors)


def _target_valley_speed_factor(binary, target_sector: float, params: VfhParams) -> float:
    """Speed factor of the valley holding the target's sector (min if it is blocked)."""
    n = params.num_sectors
    k_t = int(round(target_sector)) % n
    if binary[k_t]:
        return float(params.min_speed_factor)
    # A free sector always lies in exactly one valley.
    valley = next(v for v in find_valleys(binary) if (k_t - v.right) % n < v.width)
    return _valley_speed_factor(valley.width, params)


def vfh_step(points_B, target_B, params: VfhParams, previous_binary=None,
             previous_direction_rad: float | None = None, crossing_B=None) -> VfhResult:
    """One VFH+ step from scan returns ``points_B`` (K, 2) and the target ``target_B`` (2,).

    Args:
        points_B: scan returns in the robot frame [m] (see :func:`scan_to_points`).
        target_B: the target's estimated position in the robot frame [m].
        params: :class:`VfhParams`.
        previous_binary: the previous binary histogram (hysteresis), None = all free.
        previous_direction_rad: the previous choice in the robot frame now [rad], None = 0.
        crossing_B: (M, 2) people crossing the robot's way, in B [m]: their returns are
            removed as the target's are (``crossing_exclusion_radius_m``).

    Returns:
        A :class:`VfhResult`.
    """
    n = params.num_sectors
    alpha = params.sector_rad
    target_B = np.asarray(target_B, dtype=float).reshape(2)
    kept, removed = exclude_target(points_B, target_B, params.target_exclusion_radius_m)
    if crossing_B is not None and np.size(crossing_B) and params.crossing_exclusion_radius_m > 0:
        kept, passing = exclude_target(kept, crossing_B, params.crossing_exclusion_radius_m)
        removed = np.r_[removed, passing]
    grid = certainty_grid(kept, params)
    primary = primary_histogram(grid, params)
    binary = binary_histogram(primary, previous_binary, params.tau_low, params.tau_high)
    valleys = find_valleys(binary)

    target_bearing = (math.atan2(target_B[1], target_B[0])
                      if np.hypot(*target_B) > 1e-9 else 0.0)
    target_sector = float(np.mod(target_bearing / alpha, n))
    previous_sector = (0.0 if previous_direction_rad is None
                       else float(np.mod(previous_direction_rad / alpha, n)))
    candidates, owners = valley_candidates(valleys, target_sector, params)
    free_way = direct_way_is_free(kept, target_B, params.enlargement_radius_m)

    if candidates.size == 0:
        direction = 0.0 if previous_direction_rad is None else float(previous_direction_rad)
        return VfhResult(direction_rad=direction, free_way=free_way, speed_factor=0.0,
                         blocked=True, target_bearing_rad=target_bearing,
                         target_sector=target_sector, chosen_sector=math.nan,
                         primary_histogram=primary, target_B=target_B,
                         binary_histogram=binary, valleys=valleys, certainty_grid=grid,
                         points_B=kept, removed_points_B=removed)

    costs = candidate_costs(candidates, target_sector, previous_sector, params)
    best = int(np.argmin(costs))
    chosen = float(candidates[best])
    direction = float(np.pi - np.mod(np.pi - chosen * alpha, 2 * np.pi))
    if free_way:
        # Only what lies nearer than the target flanks the way to it.
        reach = float(np.hypot(*target_B)) + params.target_exclusion_radius_m
        near = kept[np.einsum("ij,ij->i", kept, kept) < reach * reach]
        near_binary = binary_histogram(primary_histogram(certainty_grid(near, params), params),
                                       binary, params.tau_low, params.tau_high)
        speed = _target_valley_speed_factor(near_binary, target_sector, params)
    else:
        speed = _valley_speed_factor(valleys[owners[best]].width, params)
    return VfhResult(direction_rad=direction, free_way=free_way, speed_factor=float(speed),
                     blocked=False, target_bearing_rad=target_bearing,
                     target_sector=target_sector, chosen_sector=chosen,
                     primary_histogram=primary, target_B=target_B,
                     binary_histogram=binary, valleys=valleys,
                     candidates=candidates, candidate_costs=costs, candidate_valleys=owners,
                     certainty_grid=grid, points_B=kept, removed_points_B=removed)
