"""Ray casting maths of follower.sensors.lidar against closed-form distances."""

import math

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed

from follower.sensors.lidar import (
    LidarParams,
    Primitive,
    RayCaster,
    add_range_noise,
    beam_angles,
    beam_directions,
    cast_scan,
)


def pose(p=(0.0, 0.0, 0.0), yaw=0.0, roll=0.0):
    """X (4x4) = translation p, rotation Rz(yaw) Rx(roll)."""
    cz, sz = math.cos(yaw), math.sin(yaw)
    cx, sx = math.cos(roll), math.sin(roll)
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    X = np.eye(4)
    X[:3, :3] = Rz @ Rx
    X[:3, 3] = p
    return X


def cast_one(primitive, X_WG, origin, direction, max_range=100.0):
    caster = RayCaster([primitive])
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    ranges, hit = caster.cast(origin, d[None, :], X_WG[None], max_range)
    return ranges[0], hit[0]


def test_beam_layout_full_circle_and_fan():
    full = beam_angles(LidarParams(num_beams=8))
    np.testing.assert_allclose(full, np.arange(8) * np.pi / 4)
    fan = beam_angles(LidarParams(num_beams=5, fov_deg=90.0))
    np.testing.assert_allclose(fan, np.radians([-45, -22.5, 0, 22.5, 45]))
    d = beam_directions(full)
    np.testing.assert_allclose(d[2], [0.0, 1.0, 0.0], atol=1e-15)  # 90 deg = to the left


@pytest.mark.parametrize("yaw", [0.0, 0.3, -1.1, math.pi / 2])
@pytest.mark.parametrize("distance", [1.0, 4.5])
def test_box_face_and_corner_distances(yaw, distance):
    size = (0.6, 1.0, 2.0)
    box = Primitive("box", size)
    # Box rotated by yaw, centre at distance along a beam direction theta.
    theta = 0.7
    centre = np.array([distance * math.cos(theta), distance * math.sin(theta), 0.5])
    X = pose(centre, yaw)
    origin = np.array([0.0, 0.0, 0.3])
    # Ray towards the centre along -x_G of the box: its face is at half width from the centre.
    x_G = X[:3, 0]
    start = centre - 3.0 * x_G
    start[2] = 0.3
    r, h = cast_one(box, X, start, x_G)
    np.testing.assert_allclose(r, 3.0 - size[0] / 2, rtol=1e-12)
    assert h == 0
    # Ray at the centre from the origin: the distance is where the ray leaves the box's
    # projected rectangle's boundary; check the hit point lies on the box surface.
    direction = centre - origin
    direction[2] = 0.0
    r, h = cast_one(box, X, origin, direction)
    u = direction / np.linalg.norm(direction)
    p_G = X[:3, :3].T @ (origin + r * u - centre)
    half = np.array(size) / 2
    assert h == 0
    np.testing.assert_allclose(np.max(np.abs(p_G[:2]) / half[:2]), 1.0, rtol=1e-12)
    # The point just before the hit is outside.
    p_before = X[:3, :3].T @ (origin + (r - 1e-6) * u - centre)
    assert np.max(np.abs(p_before[:2]) / half[:2]) > 1.0


def test_box_below_or_above_the_scan_plane_is_missed():
    ground = Primitive("box", (20.0, 20.0, 0.1))
    shelf = Primitive("box", (1.0, 1.0, 0.2))
    caster = RayCaster([ground, shelf])
    poses = np.stack([pose((0, 0, -0.05)), pose((2, 0, 1.5))])
    ranges, hit = cast_scan(caster, pose((0, 0, 0.3)), poses, LidarParams(num_beams=36))
    np.testing.assert_array_equal(hit, -1)
    np.testing.assert_allclose(ranges, 10.0)


@pytest.mark.parametrize("roll", [0.0, math.pi / 2])
def test_cylinder_side_and_cap(roll):
    cyl = Primitive("cylinder", (0.25, 1.2))
    if roll == 0.0:
        # Upright trunk: a horizontal ray through the axis hits the side at d - r.
        X = pose((3.0, 2.0, 0.6), yaw=0.4)
        origin = np.array([0.0, 0.0, 0.3])
        direction = np.array([3.0, 2.0, 0.0])
        r, h = cast_one(cyl, X, origin, direction)
        np.testing.assert_allclose(r, math.hypot(3.0, 2.0) - 0.25, rtol=1e-12)
        # Off-axis by lateral offset e: chord distance sqrt(d^2 - e^2) - sqrt(r^2 - e^2).
        e = 0.15
        centre = np.array([4.0, 0.0])
        X = pose((4.0, 0.0, 0.6))
        origin = np.array([0.0, e, 0.3])
        r, _ = cast_one(cyl, X, origin, (1.0, 0.0, 0.0))
        np.testing.assert_allclose(r, centre[0] - math.sqrt(0.25**2 - e**2), rtol=1e-12)
        r, h = cast_one(cyl, X, (0.0, 0.26, 0.3), (1.0, 0.0, 0.0))
        assert h == -1
    else:
        # Lying cylinder, axis along world y: a ray along y hits the flat cap at d - L/2.
        X = pose((0.0, 5.0, 0.3), roll=roll)
        r, h = cast_one(cyl, X, (0.0, 0.0, 0.3), (0.0, 1.0, 0.0))
        np.testing.assert_allclose(r, 5.0 - 0.6, rtol=1e-12)
        # A ray along x through the axis hits the curved side at d - radius.
        X = pose((5.0, 0.0, 0.3), roll=roll)
        r, h = cast_one(cyl, X, (0.0, 0.0, 0.3), (1.0, 0.0, 0.0))
        np.testing.assert_allclose(r, 5.0 - 0.25, rtol=1e-12)
        # Above the lying cylinder's top (z > 0.55): missed.
        r, h = cast_one(cyl, X, (0.0, 0.0, 0.6), (1.0, 0.0, 0.0))
        assert h == -1


def test_cylinder_parallel_ray_inside_and_outside():
    cyl = Primitive("cylinder", (0.5, 1.0))
    X = pose((0.0, 0.0, 2.0))
    r, h = cast_one(cyl, X, (0.1, 0.0, 0.0), (0.0, 0.0, 1.0))
    np.testing.assert_allclose(r, 1.5, rtol=1e-12)
    r, h = cast_one(cyl, X, (0.6, 0.0, 0.0), (0.0, 0.0, 1.0))
    assert h == -1


@pytest.mark.parametrize("height", [0.3, 0.6])
def test_sphere_chord(height):
    sphere = Primitive("sphere", (0.5,))
    X = pose((3.0, -1.0, 0.4))
    dz = height - 0.4
    radius_at_plane = math.sqrt(0.25 - dz * dz)
    origin = np.array([0.0, -1.0, height])
    r, h = cast_one(sphere, X, origin, (1.0, 0.0, 0.0))
    np.testing.assert_allclose(r, 3.0 - radius_at_plane, rtol=1e-12)
    assert h == 0


def test_capsule_side_caps_and_between():
    cap = Primitive("capsule", (0.2, 1.0))  # spans z in [-0.7, 0.7] about its centre
    X = pose((2.0, 0.0, 0.9))  # standing person: z in [0.2, 1.6]
    # Through the cylindrical part.
    r, _ = cast_one(cap, X, (0.0, 0.0, 1.0), (1.0, 0.0, 0.0))
    np.testing.assert_allclose(r, 1.8, rtol=1e-12)
    # Through the lower hemisphere at z = 0.3 (0.1 above its bottom tip, 0.5 below the joint).
    dz = 0.3 - (0.9 - 0.5)
    r, _ = cast_one(cap, X, (0.0, 0.0, 0.3), (1.0, 0.0, 0.0))
    np.testing.assert_allclose(r, 2.0 - math.sqrt(0.04 - dz * dz), rtol=1e-12)
    # Below the tip: missed.
    r, h = cast_one(cap, X, (0.0, 0.0, 0.15), (1.0, 0.0, 0.0))
    assert h == -1
    # Lying capsule along x (axis rotated by roll about y is equivalent: use yaw+roll).
    X = pose((4.0, 0.0, 0.3), yaw=math.pi / 2, roll=math.pi / 2)  # axis along world x
    r, _ = cast_one(cap, X, (0.0, 0.0, 0.3), (1.0, 0.0, 0.0))
    np.testing.assert_allclose(r, 4.0 - 0.5 - 0.2, rtol=1e-12)


def test_ellipsoid_along_axes():
    ell = Primitive("ellipsoid", (0.5, 0.3, 1.0))
    X = pose((0.0, 0.0, 0.0), yaw=math.pi / 2)  # a along world y, b along world -x
    r, _ = cast_one(ell, X, (0.0, -5.0, 0.0), (0.0, 1.0, 0.0))
    np.testing.assert_allclose(r, 4.5, rtol=1e-12)
    r, _ = cast_one(ell, X, (5.0, 0.0, 0.0), (-1.0, 0.0, 0.0))
    np.testing.assert_allclose(r, 4.7, rtol=1e-12)


def test_origin_inside_reports_zero_and_behind_is_missed():
    box = Primitive("box", (1.0, 1.0, 1.0))
    r, h = cast_one(box, pose((0.0, 0.0, 0.0)), (0.1, 0.1, 0.0), (1.0, 0.0, 0.0))
    assert r == 0.0 and h == 0
    r, h = cast_one(box, pose((-3.0, 0.0, 0.0)), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0))
    assert h == -1 and r == 100.0


def test_nearest_of_several_and_max_range():
    prims = [Primitive("sphere", (0.5,)), Primitive("box", (0.2, 2.0, 2.0)),
             Primitive("cylinder", (0.3, 2.0))]
    poses = np.stack([pose((5.0, 0.0, 0.0)), pose((3.0, 0.0, 0.0)), pose((20.0, 0.0, 0.0))])
    caster = RayCaster(prims)
    d = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    ranges, hit = caster.cast(np.zeros(3), d, poses, 10.0)
    np.testing.assert_allclose(ranges, [2.9, 10.0])
    np.testing.assert_array_equal(hit, [1, -1])
    # The cylinder at 19.7 m is beyond range even alone.
    r, h = caster.cast(np.zeros(3), d[:1], np.stack([poses[0], pose((0, 50, 0)), poses[2]]),
                       10.0)
    np.testing.assert_array_equal(h, [0])


def test_random_scenes_against_per_beam_brute_force():
    """Vectorized cast agrees with marching along each beam (independent reference)."""
    rng = np.random.default_rng(5)
    kinds = ["box", "cylinder", "sphere", "capsule", "ellipsoid"]
    dims = {"box": (0.8, 0.4, 2.0), "cylinder": (0.3, 2.0), "sphere": (0.6,),
            "capsule": (0.25, 1.0), "ellipsoid": (0.5, 0.3, 1.5)}
    prims = [Primitive(k, dims[k]) for k in kinds for _ in range(2)]
    poses = np.stack([pose((*rng.uniform(-6, 6, 2), 0.5), rng.uniform(-np.pi, np.pi))
                      for _ in prims])
    params = LidarParams(num_beams=72, max_range_m=10.0)
    X_WL = pose((0.0, 0.0, 0.5), 0.2)
    ranges, hit = cast_scan(RayCaster(prims), X_WL, poses, params)

    def inside(k, p_W):
        """Membership of points (T, 3) in primitive k (vectorized over the points)."""
        X = poses[k]
        p = (p_W - X[:3, 3]) @ X[:3, :3]
        d = np.array(prims[k].dimensions)
        kind = prims[k].kind
        if kind == "box":
            return np.all(np.abs(p) <= d / 2, axis=1)
        if kind == "cylinder":
            return (p[:, 0] ** 2 + p[:, 1] ** 2 <= d[0] ** 2) & (np.abs(p[:, 2]) <= d[1] / 2)
        if kind == "sphere":
            return np.sum(p * p, axis=1) <= d[0] ** 2
        if kind == "capsule":
            z = np.clip(p[:, 2], -d[1] / 2, d[1] / 2)
            return p[:, 0] ** 2 + p[:, 1] ** 2 + (p[:, 2] - z) ** 2 <= d[0] ** 2
        return np.sum((p / d) ** 2, axis=1) <= 1.0

    step = 0.002
    ts = np.arange(0.0, 10.0, step)
    directions = beam_directions(beam_angles(params)) @ X_WL[:3, :3].T
    assert np.count_nonzero(hit >= 0) > 10  # the scene is not empty
    for n, u in enumerate(directions):
        points = X_WL[:3, 3] + ts[:, None] * u
        first_t, first_k = np.inf, -1
        for k in range(len(prims)):
            idx = np.flatnonzero(inside(k, points))
            if idx.size and ts[idx[0]] < first_t:
                first_t, first_k = ts[idx[0]], k
        assert hit[n] == first_k
        if first_k < 0:
            assert ranges[n] == 10.0
        else:
            assert first_t - step <= ranges[n] <= first_t + 1e-12


def test_noise_is_seeded_and_only_on_returns():
    ranges = np.array([1.0, 10.0, 9.999, 0.001])
    hit = np.array([0, -1, 2, 1])
    a = add_range_noise(ranges, hit, 0.05, 10.0, np.random.default_rng(3))
    b = add_range_noise(ranges, hit, 0.05, 10.0, np.random.default_rng(3))
    np.testing.assert_array_equal(a, b)
    assert a[1] == 10.0
    assert np.all((a >= 0.0) & (a <= 10.0))
    expected = np.clip(ranges + 0.05 * np.random.default_rng(3).standard_normal(4), 0, 10)
    np.testing.assert_allclose(a[[0, 2, 3]], expected[[0, 2, 3]])
    # Statistics on many draws: std and mean of the noise.
    big = np.full(20000, 5.0)
    noisy = add_range_noise(big, np.zeros(20000, int), 0.01, 10.0, np.random.default_rng(1))
    np.testing.assert_allclose(np.std(noisy - big), 0.01, rtol=0.03)
    np.testing.assert_allclose(np.mean(noisy - big), 0.0, atol=3e-4)


def test_min_range_drops_close_returns():
    caster = RayCaster([Primitive("sphere", (0.5,))])
    params = LidarParams(num_beams=4, min_range_m=0.6)
    ranges, hit = cast_scan(caster, pose((0, 0, 0)), pose((1.0, 0, 0))[None], params)
    assert hit[0] == -1 and ranges[0] == 10.0
    ranges, hit = cast_scan(caster, pose((0, 0, 0)), pose((1.2, 0, 0))[None], params)
    np.testing.assert_allclose(ranges[0], 0.7)


@pytest.mark.parametrize("field,value", [("num_beams", 0), ("fov_deg", 400.0),
                                         ("max_range_m", -1.0), ("rate_hz", 0.0),
                                         ("range_noise_std_m", -0.1), ("min_range_m", 20.0),
                                         ("seed", -2)])
def test_bad_params_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        LidarParams(**{field: value}).validate()


def test_bad_primitive_and_yaml_loading():
    with pytest.raises(ValueError, match="kind"):
        Primitive("cone", (1.0,))
    with pytest.raises(ValueError, match="dimensions"):
        Primitive("box", (1.0, 2.0))
    p = yaml_load_typed(schema=LidarParams, data="num_beams: 180\nmax_range_m: 8.0\n")
    assert p.num_beams == 180 and p.max_range_m == 8.0 and p.rate_hz == 10.0


def test_level_fast_path_agrees_with_the_general_path():
    """Upright shapes cut in 2-D give the 3-D path's distances, at heights through every
    part of them (capsule caps, sphere rims, above and below boxes)."""
    rng = np.random.default_rng(9)
    kinds = [("box", (0.8, 0.4, 1.0)), ("cylinder", (0.3, 1.0)), ("sphere", (0.6,)),
             ("capsule", (0.25, 0.8)), ("ellipsoid", (0.5, 0.3, 0.7))]
    prims = [Primitive(k, d) for k, d in kinds for _ in range(3)]
    params = LidarParams(num_beams=180)
    for _ in range(6):
        poses = []
        for _ in prims:
            flip = math.pi if rng.random() < 0.3 else 0.0  # upside down is still upright
            poses.append(pose((*rng.uniform(-5, 5, 2), rng.uniform(0.0, 1.0)),
                              rng.uniform(-np.pi, np.pi), roll=flip))
        poses = np.stack(poses)
        X_WL = pose((rng.uniform(-1, 1), rng.uniform(-1, 1), 0.5), rng.uniform(-3, 3))
        fast = RayCaster(prims)
        slow = RayCaster(prims)
        slow.use_fast_path = False
        r_fast, h_fast = cast_scan(fast, X_WL, poses, params)
        r_slow, h_slow = cast_scan(slow, X_WL, poses, params)
        np.testing.assert_allclose(r_fast, r_slow, rtol=1e-9, atol=1e-9)
        np.testing.assert_array_equal(h_fast, h_slow)
        assert np.count_nonzero(h_fast >= 0) > 20


def test_level_scan_ignores_mount_tilt_unless_asked():
    wall = Primitive("box", (0.2, 20.0, 4.0))
    poses = pose((3.1, 0.0, 2.0))[None]  # face at x = 3.0
    pitch = 0.1  # nose down: rotation about y
    X_WL = np.eye(4)
    c, s = math.cos(pitch), math.sin(pitch)
    X_WL[:3, :3] = [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
    X_WL[:3, 3] = (0.0, 0.0, 1.0)
    params = LidarParams(num_beams=4)
    level, _ = cast_scan(RayCaster([wall]), X_WL, poses, params)
    np.testing.assert_allclose(level[0], 3.0, rtol=1e-12)
    params.level_scan = False
    tilted, _ = cast_scan(RayCaster([wall]), X_WL, poses, params)
    np.testing.assert_allclose(tilted[0], 3.0 / math.cos(pitch), rtol=1e-12)
