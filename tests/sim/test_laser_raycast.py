"""The two-level laser march finds the same hits and visibility as marching every fine step."""

import numpy as np
import pytest

from mas.perception.geometry import DEFAULT_CAMERA_POSITION_M, DEFAULT_LASER_ORIGIN_M
from sim.heightmap import Heightmap
from sim.laser_raycast import LaserFan, LaserHits, cast_laser, visible_from
from sim.terrain_features import Noise, Rock, Step
from tests.sim.conftest import TERRAINS, make_terrain
from vehicle.frames import rotation

ORIGIN = np.array(DEFAULT_LASER_ORIGIN_M)
FAN = LaserFan(tuple(ORIGIN), tuple(np.array([1.05, 0.0, 0.0]) - ORIGIN))
CAMERA = np.array(DEFAULT_CAMERA_POSITION_M)


def brute_force(
    terrain: Heightmap, fan: LaserFan, r_wb: np.ndarray, origin_w: np.ndarray, camera_b: np.ndarray
) -> LaserHits:
    """Reference: sample every ray at every fine step (the first, slow implementation)."""
    o = np.asarray(fan.origin_b) @ r_wb.T + origin_w
    dirs = fan.directions_b() @ r_wb.T
    ts = np.arange(fan.step_m, fan.max_range_m + fan.step_m, fan.step_m)
    pts = o[None, None, :] + ts[None, :, None] * dirs[:, None, :]
    below = pts[..., 2] - terrain.sample(pts[..., 0], pts[..., 1])
    under = below <= 0
    first = np.argmax(under, axis=1)
    hit = under[np.arange(len(first)), first]
    rows = np.arange(len(first))
    i1 = np.maximum(first, 1)
    d0, d1 = below[rows, i1 - 1], below[rows, i1]
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.where(first > 0, d0 / (d0 - d1), 0.0)
    t_hit = np.where(first > 0, ts[i1 - 1] + frac * fan.step_m, ts[0])
    points = o + t_hit[:, None] * dirs
    points[~hit] = np.nan
    eye = np.asarray(camera_b) @ r_wb.T + origin_w
    seg = points - eye
    length = np.linalg.norm(seg, axis=1)
    n = int(np.nanmax(length) / fan.step_m) + 2
    s = np.linspace(0.0, 1.0, n)[None, :, None]
    probe = eye + s * seg[:, None, :]
    clearance = probe[..., 2] - terrain.sample(probe[..., 0], probe[..., 1])
    near_end = (1.0 - s[..., 0]) * length[:, None] < 2.0 * fan.step_m
    ok = (clearance > -1e-3) | near_end | np.isnan(clearance)
    return LaserHits(points, hit & ok.all(axis=1) & np.isfinite(length))


@pytest.mark.parametrize("name", sorted(TERRAINS))
@pytest.mark.parametrize("pose", [(0.0, 0.0, 0.0), (0.1, -0.1, 0.3), (0.0, 0.3, -0.5)])
def test_matches_the_fine_march(name, pose):
    """Hit points agree to 1e-9 m and visibility flags exactly, on rough and occluding terrain."""
    terrain = make_terrain(TERRAINS[name], x=(-2, 6), y=(-3, 3), seed=1)
    r = rotation(*pose)
    origin = np.array([0.0, 0.0, 0.05])
    fast = cast_laser(terrain, FAN, r, origin, CAMERA)
    ref = brute_force(terrain, FAN, r, origin, CAMERA)
    assert np.array_equal(np.isnan(fast.points_w), np.isnan(ref.points_w))
    assert np.nanmax(np.abs(fast.points_w - ref.points_w), initial=0.0) < 1e-9
    assert np.array_equal(fast.visible, ref.visible)


def test_flat_ground_line_is_where_the_mount_aims():
    """On flat ground the line lies at x = 1.05 m ahead, across +/-0.46 m, all visible."""
    hits = cast_laser(make_terrain(), FAN, np.eye(3), np.zeros(3), CAMERA)
    assert np.allclose(hits.points_w[:, 0], 1.05)
    assert np.allclose(hits.points_w[:, 2], 0.0, atol=1e-12)
    assert hits.visible.all()
    assert np.nanmax(hits.points_w[:, 1]) == pytest.approx(0.79 * np.tan(np.radians(30)), rel=0.01)


def _brute_visible(
    terrain: Heightmap, eye: np.ndarray, points: np.ndarray, step: float
) -> np.ndarray:
    seg = points - eye
    length = np.linalg.norm(seg, axis=1)
    n = int(np.nanmax(length) / step) * 4 + 2
    s = np.linspace(0.0, 1.0, n)[None, :, None]
    probe = eye + s * seg[:, None, :]
    clearance = probe[..., 2] - terrain.sample(probe[..., 0], probe[..., 1])
    near_end = (1.0 - s[..., 0]) * length[:, None] < 2.0 * step
    out: np.ndarray = ((clearance > -1e-3) | near_end | np.isnan(clearance)).all(axis=1)
    return out


def test_visibility_matches_dense_sampling_where_occlusion_is_common():
    """From a low eye over rough ground with rocks, visible_from agrees with dense sampling."""
    terrain = make_terrain(
        (Noise(0.04, 0.4, seed=2), Rock((1.0, 0.3), 0.2, 0.25), Rock((1.5, -0.4), 0.15, 0.3)),
        x=(-1, 4),
        y=(-2, 2),
    )
    rng = np.random.default_rng(5)
    x = rng.uniform(0.3, 3.0, 400)
    y = rng.uniform(-1.5, 1.5, 400)
    points = np.stack([x, y, terrain.sample(x, y)], axis=1)
    eye = np.array([0.0, 0.0, 0.15])
    fast = visible_from(terrain, eye, points, 0.02)
    ref = _brute_visible(terrain, eye, points, 0.02)
    assert 50 < int(fast.sum()) < 350  # both outcomes are well represented
    # dense sampling at a quarter step can find grazing contacts the fine step misses
    assert (fast != ref).sum() <= 4


def test_wall_hides_the_ground_behind_it():
    """Points behind a wall taller than the eye are hidden, points in front are seen."""
    terrain = make_terrain(
        (Step((1.0, 0.0), 0.6, edge_m=0.02, width_m=4.0), Step((1.2, 0.0), -0.6))
    )
    eye = np.array([0.0, 0.0, 0.5])
    pts = np.array([[0.8, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 0.5, 0.0]])
    assert visible_from(terrain, eye, pts, 0.02).tolist() == [True, False, False]


def test_off_map_rays_hit_nothing():
    """A fan that points off the map hits nothing and sees nothing."""
    small = make_terrain(x=(-1, 0.9), y=(-1, 1))
    none = cast_laser(small, FAN, np.eye(3), np.zeros(3), CAMERA)
    assert np.isnan(none.points_w).all() and not none.visible.any()
