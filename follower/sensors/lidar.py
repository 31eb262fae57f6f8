"""Planar laser rangefinder by analytic ray casting against primitive shapes (pure numpy).

Drake's ``QueryObject`` has no ray cast, so the scan is computed here, in closed form, against
the primitive shapes the scene is built from. A beam is the ray

    p(t) = o_W + t * u_W,   t >= 0,   u_W = R_WL [cos(a), sin(a), 0]^T,

cast from the lidar mount frame ``L`` (origin ``o_W``, rotation ``R_WL``) at beam angle ``a``
in the mount frame's x-y plane: ``a = 0`` along +x_L (forward), positive counter-clockwise
(to the left), the bearing convention of :mod:`follower.conventions`. By default
(``LidarParams.level_scan``) the mount frame is levelled first, keeping its origin and
heading, so the scan is horizontal at the mount height whatever the chassis's tilt.

Beam angles (:func:`beam_angles`)
--------------------------------
* full circle (``fov_deg == 360``): ``a_k = k * 2 pi / N``, ``k = 0 .. N-1`` -- beam 0 looks
  forward, the beams go counter-clockwise, all in ``[0, 2 pi)``;
* a partial fan: ``a_k = -fov/2 + k * fov / (N - 1)``, from the right edge to the left edge
  (both included), beam ``(N-1)/2`` forward for odd ``N``.

Shapes (Drake's conventions, each in its own geometry frame ``G`` given by a 4x4 ``X_WG``)
-----------------------------------------------------------------------------------------
* ``box``: ``(width_x, depth_y, height_z)`` full side lengths, centred on ``G``;
* ``cylinder``: ``(radius, length)``, axis along z_G, centred;
* ``sphere``: ``(radius,)``;
* ``capsule``: ``(radius, length)``, a cylinder of that length along z_G with hemispherical
  caps (total extent ``length + 2 radius``), centred;
* ``ellipsoid``: ``(a, b, c)`` semi-axes along x_G, y_G, z_G.

Half-spaces (the ground) are not listed: a level scan above the ground never meets them, and a
thin ground box whose top is below the mount height is missed by the ray maths on its own.

Every shape is convex or a union of convex parts, so a ray meets each part in one interval
``[t_in, t_out]``; the part is hit if ``t_out >= max(t_in, 0)`` and the hit distance is
``max(t_in, 0)`` (zero when the mount is inside the solid). The beam's range is the least hit
distance over all primitives, or ``max_range_m`` with hit index -1 when nothing is hit closer.
All primitives of one kind are cast together as ``(P, N)`` arrays.
"""

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

SHAPE_DIMENSIONS = {"box": 3, "cylinder": 2, "sphere": 1, "capsule": 2, "ellipsoid": 3}
"""Number of dimensions each supported shape kind takes (see the module docstring)."""

_TINY = 1e-12  # [1] direction components below this are treated as parallel to a face
_UPRIGHT_TOLERANCE = 1e-12  # [1] 1 - |R_WG[2, 2]| below this: the shape stands upright


@dataclass(kw_only=True)
class LidarParams:
    """Parameters of the planar lidar (:class:`~follower.sensors.lidar_system.Lidar2d`).

    The mount height is that of the mount frame (``X_BL`` given to the system).

    Attributes:
        num_beams: beams per scan [1].
        fov_deg: field of view [deg], in (0, 360]; 360 is a full circle (see
            :func:`beam_angles` for the beam layout).
        max_range_m: maximum range [m]; beams that hit nothing report this value.
        min_range_m: returns closer than this [m] are reported as ``max_range_m`` (no return),
            like a real scanner's blind zone; 0 disables it.
        rate_hz: scans per second [Hz].
        range_noise_std_m: standard deviation [m] of the zero-mean Gaussian noise added to
            every return (not to beams without a return); 0 disables noise.
        seed: seed of the range noise; the same seed gives the same scans.
        level_scan: cast in the horizontal plane through the mount origin, along the mount's
            heading only (a 2-D scanner that ignores the chassis's small pitch and roll, as
            the thesis's scan); False follows the mount frame's tilt.
    """

    num_beams: int = 360
    fov_deg: float = 360.0
    max_range_m: float = 10.0
    min_range_m: float = 0.0
    rate_hz: float = 10.0
    range_noise_std_m: float = 0.01
    seed: int = 0
    level_scan: bool = True

    def validate(self) -> None:
        """Raises ValueError naming the first field that is out of range.

        Ranges: ``num_beams`` 1-3600 (0.1 degree steps round a full circle), ``fov_deg``
        (0, 360], ``max_range_m`` [0.1, 100], ``min_range_m`` [0, max_range_m), ``rate_hz``
        [0.1, 100], ``range_noise_std_m`` [0, 1], ``seed`` [0, 2**32).
        """
        from follower.ranges import Range, check_ranges

        check_ranges(self, "LidarParams", {
            "num_beams": Range(1, 3600, integer=True),
            "max_range_m": Range(0.1, 100.0),
            "rate_hz": Range(0.1, 100.0),
            "range_noise_std_m": Range(0.0, 1.0),
            "seed": Range(0, 2**32 - 1, integer=True),
        })
        if not 0.0 < self.fov_deg <= 360.0:
            raise ValueError(f"LidarParams.fov_deg must be in (0, 360], got {self.fov_deg!r}")
        if self.fov_deg < 360.0 and self.num_beams < 2:
            raise ValueError("LidarParams.num_beams must be >= 2 for a partial fan "
                             f"(fov_deg={self.fov_deg!r})")
        if not (math.isfinite(self.max_range_m) and self.max_range_m > 0.0):
            raise ValueError(f"LidarParams.max_range_m must be positive, got "
                             f"{self.max_range_m!r}")
        if not 0.0 <= self.min_range_m < self.max_range_m:
            raise ValueError(f"LidarParams.min_range_m must be in [0, max_range_m), got "
                             f"{self.min_range_m!r}")
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0.0):
            raise ValueError(f"LidarParams.rate_hz must be positive, got {self.rate_hz!r}")
        if not (math.isfinite(self.range_noise_std_m) and self.range_noise_std_m >= 0.0):
            raise ValueError(f"LidarParams.range_noise_std_m must be >= 0, got "
                             f"{self.range_noise_std_m!r}")
        if int(self.seed) != self.seed or self.seed < 0:
            raise ValueError(f"LidarParams.seed must be a non-negative integer, got "
                             f"{self.seed!r}")


def beam_angles(params: LidarParams) -> np.ndarray:
    """Beam angles [rad] in the mount frame, counter-clockwise from +x (see module docstring)."""
    n = int(params.num_beams)
    if params.fov_deg >= 360.0:
        return np.arange(n) * (2.0 * np.pi / n)
    half = math.radians(params.fov_deg) / 2.0
    return np.linspace(-half, half, n)


def beam_directions(angles: np.ndarray) -> np.ndarray:
    """Unit beam directions ``(N, 3)`` in the mount frame: ``[cos a, sin a, 0]``."""
    angles = np.asarray(angles, dtype=float)
    return np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1)


@dataclass(frozen=True)
class Primitive:
    """One solid the lidar can see: a shape kind, its dimensions and a name (for reports).

    Attributes:
        kind: one of :data:`SHAPE_DIMENSIONS` (``box``, ``cylinder``, ``sphere``,
            ``capsule``, ``ellipsoid``).
        dimensions: the shape's dimensions [m] in the order of the module docstring.
        name: free text, e.g. the geometry's name.
    """

    kind: str
    dimensions: tuple[float, ...]
    name: str = ""

    def __post_init__(self):
        if self.kind not in SHAPE_DIMENSIONS:
            raise ValueError(f"Primitive.kind must be one of {sorted(SHAPE_DIMENSIONS)}, got "
                             f"{self.kind!r}")
        dims = tuple(float(x) for x in self.dimensions)
        if len(dims) != SHAPE_DIMENSIONS[self.kind]:
            raise ValueError(f"Primitive.dimensions of a {self.kind} needs "
                             f"{SHAPE_DIMENSIONS[self.kind]} values, got {dims!r}")
        if not all(math.isfinite(x) and x >= 0.0 for x in dims):
            raise ValueError(f"Primitive.dimensions must be finite and >= 0, got {dims!r}")
        object.__setattr__(self, "dimensions", dims)


def _slab_interval(origin, direction, half_extent):
    """Ray interval ``[t_in, t_out]`` inside ``|x| <= half_extent`` per axis (last axis)."""
    d = np.where(np.abs(direction) < _TINY, np.copysign(_TINY, direction), direction)
    inv = 1.0 / d
    t1 = (-half_extent - origin) * inv
    t2 = (half_extent - origin) * inv
    return np.minimum(t1, t2).max(axis=-1), np.maximum(t1, t2).min(axis=-1)


def _quadratic_interval(a, half_b, c):
    """Roots interval of ``a t^2 + 2 half_b t + c <= 0`` (``a >= 0``); empty as (inf, -inf).

    For ``a`` ~ 0 (ray parallel to the curved surface's axis) the interval is everything when
    ``c <= 0`` (inside) and empty otherwise.
    """
    disc = half_b * half_b - a * c
    ok = disc >= 0.0
    sq = np.sqrt(np.where(ok, disc, 0.0))
    parallel = a < _TINY
    safe_a = np.where(parallel, 1.0, a)
    t_in = np.where(ok, (-half_b - sq) / safe_a, np.inf)
    t_out = np.where(ok, (-half_b + sq) / safe_a, -np.inf)
    inside = c <= 0.0
    t_in = np.where(parallel, np.where(inside, -np.inf, np.inf), t_in)
    t_out = np.where(parallel, np.where(inside, np.inf, -np.inf), t_out)
    return t_in, t_out


def _first_hit(t_in, t_out):
    """Hit distance ``max(t_in, 0)`` where the interval is met ahead, else inf."""
    return np.where(t_out >= np.maximum(t_in, 0.0), np.maximum(t_in, 0.0), np.inf)


def _hit_box(o, d, dims):
    t_in, t_out = _slab_interval(o[:, None, :], d, 0.5 * dims[:, None, :])
    return _first_hit(t_in, t_out)


def _hit_sphere(o, d, dims):
    r = dims[:, 0:1]
    half_b = np.matmul(d, o[:, :, None])[..., 0]
    c = np.sum(o * o, axis=1)[:, None] - r * r
    a = np.ones_like(half_b)
    return _first_hit(*_quadratic_interval(a, half_b, c))


def _hit_ellipsoid(o, d, dims):
    # Scaling by the semi-axes maps the ellipsoid onto the unit sphere; t is unchanged.
    axes = np.maximum(dims, _TINY)
    os = o / axes
    ds = d / axes[:, None, :]
    a = np.sum(ds * ds, axis=2)
    half_b = np.matmul(ds, os[:, :, None])[..., 0]
    c = np.sum(os * os, axis=1)[:, None] - 1.0
    return _first_hit(*_quadratic_interval(a, half_b, c))


def _cylinder_side_interval(o, d, r):
    """Interval inside the infinite cylinder ``x^2 + y^2 <= r^2`` (axis z)."""
    dx, dy = d[..., 0], d[..., 1]
    ox, oy = o[:, 0:1], o[:, 1:2]
    a = dx * dx + dy * dy
    half_b = ox * dx + oy * dy
    c = ox * ox + oy * oy - r * r
    return _quadratic_interval(a, half_b, c)


def _z_slab_interval(o, d, half_length):
    dz = d[..., 2]
    dz = np.where(np.abs(dz) < _TINY, np.copysign(_TINY, dz), dz)
    t1 = (-half_length - o[:, 2:3]) / dz
    t2 = (half_length - o[:, 2:3]) / dz
    return np.minimum(t1, t2), np.maximum(t1, t2)


def _hit_cylinder(o, d, dims):
    r, half_length = dims[:, 0:1], 0.5 * dims[:, 1:2]
    s_in, s_out = _cylinder_side_interval(o, d, r)
    z_in, z_out = _z_slab_interval(o, d, half_length)
    return _first_hit(np.maximum(s_in, z_in), np.minimum(s_out, z_out))


def _hit_capsule(o, d, dims):
    # Union of the finite cylinder and the two end spheres: first hit = least of the three.
    r, half_length = dims[:, 0:1], 0.5 * dims[:, 1:2]
    best = _hit_cylinder(o, d, np.concatenate([r, 2.0 * half_length], axis=1))
    for sign in (-1.0, 1.0):
        centre = np.zeros_like(o)
        centre[:, 2] = sign * half_length[:, 0]
        best = np.minimum(best, _hit_sphere(o - centre, d, r))
    return best


_HIT_FUNCTIONS = {
    "box": _hit_box,
    "cylinder": _hit_cylinder,
    "sphere": _hit_sphere,
    "capsule": _hit_capsule,
    "ellipsoid": _hit_ellipsoid,
}


class RayCaster:
    """Casts a fan of rays from one origin against a fixed list of primitives.

    The primitives (kinds and dimensions) are fixed at construction and grouped by kind;
    their poses are passed to every :meth:`cast`, in the order of ``primitives``.

    Fast path: when every ray is horizontal (a level mount), an *upright* box, cylinder,
    sphere or capsule (its z axis vertical) is cut by the scan plane into a rectangle or a
    disc (or nothing: a table top above the plane, the ground box below it), and the cast
    is done in 2-D. Everything else (tilted shapes, ellipsoids, a tilted mount) takes the
    general 3-D path. Both give the same distances (tests check them against each other).

    Args:
        primitives: the solids; the hit index returned by :meth:`cast` indexes this list.
    """

    def __init__(self, primitives: Sequence[Primitive]):
        self.primitives = tuple(primitives)
        self._groups = []
        for kind in SHAPE_DIMENSIONS:
            index = np.array([i for i, p in enumerate(self.primitives) if p.kind == kind],
                             dtype=np.intp)
            if index.size:
                dims = np.array([self.primitives[i].dimensions for i in index], dtype=float)
                self._groups.append((kind, _HIT_FUNCTIONS[kind], index, dims))
        self._kind = {kind: index for kind, _, index, _ in self._groups}
        self._dims = {kind: dims for kind, _, _, dims in self._groups}
        self.use_fast_path = True

    def __len__(self) -> int:
        return len(self.primitives)

    def cast(self, origin_W, directions_W, poses_W, max_range_m: float):
        """First hits of the rays ``origin_W + t * directions_W[n]``.

        Args:
            origin_W: ray origin ``(3,)`` in the world frame [m].
            directions_W: unit directions ``(N, 3)`` in the world frame.
            poses_W: ``(P, 4, 4)`` homogeneous poses ``X_WG`` of the primitives, in order.
            max_range_m: beams with no hit at or below this distance report it [m].

        Returns:
            ``(ranges, hit_index)``: ``(N,)`` float ranges [m] (``max_range_m`` where nothing
            is hit) and ``(N,)`` int indices into ``primitives`` (-1 where nothing is hit);
            of primitives hit at the same distance, the first in the list is reported.
        """
        origin_W = np.asarray(origin_W, dtype=float).reshape(3)
        directions_W = np.asarray(directions_W, dtype=float).reshape(-1, 3)
        n = directions_W.shape[0]
        ranges = np.full(n, float(max_range_m))
        hit = np.full(n, -1, dtype=np.intp)
        if not self.primitives:
            return ranges, hit
        poses_W = np.asarray(poses_W, dtype=float).reshape(len(self.primitives), 4, 4)
        t_all = np.full((len(self.primitives), n), np.inf)
        done = np.zeros(len(self.primitives), dtype=bool)
        if self.use_fast_path and np.all(np.abs(directions_W[:, 2]) < _TINY):
            self._cast_level(origin_W, directions_W, poses_W, t_all, done)
        for _, hit_function, index, dims in self._groups:
            todo = ~done[index]
            if not todo.any():
                continue
            index, dims = index[todo], dims[todo]
            R_WG = poses_W[index, :3, :3]
            p_WG = poses_W[index, :3, 3]
            # Origin and directions in each primitive's frame: R_GW (o_W - p_WG), R_GW u_W.
            o_G = np.matmul((origin_W[None, :] - p_WG)[:, None, :], R_WG)[:, 0, :]
            d_G = np.matmul(directions_W, R_WG)  # (P, N, 3): row-vector form of R_GW u_W
            t_all[index] = hit_function(o_G, d_G, dims)
        best = np.argmin(t_all, axis=0)
        t_best = t_all[best, np.arange(n)]
        seen = t_best <= max_range_m
        return np.where(seen, t_best, ranges), np.where(seen, best, hit)

    def _cast_level(self, origin_W, directions_W, poses_W, t_all, done):
        """2-D cast against the upright primitives' cuts by the plane z = origin_W[2]."""
        upright = np.abs(poses_W[:, 2, 2]) > 1.0 - _UPRIGHT_TOLERANCE
        dz = np.abs(origin_W[2] - poses_W[:, 2, 3])
        d2 = directions_W[:, :2]
        centres, radii, discs = [], [], []
        for kind in ("cylinder", "sphere", "capsule"):
            index = self._kind.get(kind)
            if index is None:
                continue
            dims = self._dims[kind]
            sel = upright[index]
            index, dims, h = index[sel], dims[sel], dz[index[sel]]
            r = dims[:, 0]
            if kind == "cylinder":
                cut = np.where(h <= 0.5 * dims[:, 1], r, -1.0)
            elif kind == "sphere":
                cut = np.where(h <= r, np.sqrt(np.maximum(r * r - h * h, 0.0)), -1.0)
            else:
                e = np.maximum(h - 0.5 * dims[:, 1], 0.0)
                cut = np.where(e <= r, np.sqrt(np.maximum(r * r - e * e, 0.0)), -1.0)
            done[index] = True  # cut or not, an upright shape is settled here
            present = cut >= 0.0
            discs.append(index[present])
            radii.append(cut[present])
            centres.append(poses_W[index[present], :2, 3])
        if discs and sum(len(i) for i in discs):
            index = np.concatenate(discs)
            rho = np.concatenate(radii)
            c = np.concatenate(centres) - origin_W[None, :2]  # (P, 2) centre - origin
            # |t u - c|^2 = rho^2:  t^2 - 2 (u.c) t + |c|^2 - rho^2 = 0  (|u| = 1).
            uc = c @ d2.T  # (P, N)
            k = (np.sum(c * c, axis=1) - rho * rho)[:, None]
            disc = uc * uc - k
            sq = np.sqrt(np.maximum(disc, 0.0))
            t_in, t_out = uc - sq, uc + sq
            t_all[index] = np.where(disc >= 0.0, _first_hit(t_in, t_out), np.inf)
        index = self._kind.get("box")
        if index is not None:
            dims = self._dims["box"]
            sel = upright[index]
            index, dims = index[sel], dims[sel]
            done[index] = True
            present = dz[index] <= 0.5 * dims[:, 2]
            index, dims = index[present], dims[present]
            if index.size:
                R2 = poses_W[index, :2, :2]  # orthogonal for an upright box
                o_G = np.matmul((origin_W[None, :2] - poses_W[index, :2, 3])[:, None, :],
                                R2)[:, 0, :]
                d_G = np.matmul(d2, R2)  # (P, N, 2)
                t_in, t_out = _slab_interval(o_G[:, None, :], d_G, 0.5 * dims[:, None, :2])
                t_all[index] = _first_hit(t_in, t_out)


def level_pose(X_WL) -> np.ndarray:
    """``X_WL`` (4x4) with its rotation replaced by the yaw about +z_W of its x axis."""
    X = np.array(X_WL, dtype=float)
    yaw = math.atan2(X[1, 0], X[0, 0])
    c, s = math.cos(yaw), math.sin(yaw)
    X[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    return X


def cast_scan(caster: RayCaster, X_WL, poses_W, params: LidarParams, angles=None):
    """A noise-free scan from mount pose ``X_WL`` (4x4): ``(ranges, hit_index)``.

    With ``params.level_scan`` the mount is levelled first (:func:`level_pose`). Returns
    closer than ``params.min_range_m`` are dropped (range ``max_range_m``, index -1).
    """
    X_WL = np.asarray(X_WL, dtype=float)
    if params.level_scan:
        X_WL = level_pose(X_WL)
    if angles is None:
        angles = beam_angles(params)
    directions_W = beam_directions(angles) @ X_WL[:3, :3].T
    ranges, hit = caster.cast(X_WL[:3, 3], directions_W, poses_W, params.max_range_m)
    if params.min_range_m > 0.0:
        blind = ranges < params.min_range_m
        ranges = np.where(blind, params.max_range_m, ranges)
        hit = np.where(blind, -1, hit)
    return ranges, hit


def add_range_noise(ranges, hit_index, std_m: float, max_range_m: float,
                    rng: np.random.Generator) -> np.ndarray:
    """Adds zero-mean Gaussian noise of ``std_m`` [m] to the returns (``hit_index >= 0``).

    One normal draw per beam is taken from ``rng`` whether or not it has a return, so the
    noise sequence does not depend on the scene. Noisy returns are clipped to
    ``[0, max_range_m]``; beams without a return stay at ``max_range_m``.
    """
    ranges = np.asarray(ranges, dtype=float)
    noise = rng.standard_normal(ranges.shape) * float(std_m)
    noisy = np.clip(ranges + noise, 0.0, max_range_m)
    return np.where(np.asarray(hit_index) >= 0, noisy, ranges)
