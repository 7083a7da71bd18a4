"""The simulator's compiled kernels against the numpy formulations they replaced.

The ray march, the visibility test, the track heights and the line drawing are the same operations in the same
order as their references (tests/sim/raycast_reference.py, Heightmap.sample), so the results
are bit-identical here; NaN (off the map, no hit) where the references give NaN.
"""

import math

import numpy as np
import pytest

from sim import kernels
from sim.heightmap import Heightmap
from sim.laser_raycast import march, visible_from
from sim.render import LaserRenderer, RenderConditions
from sim.terrain_features import Noise, Ramp, Rock
from sim.vehicle import VehicleSim
from tests.sim.conftest import TERRAINS, make_terrain
from tests.sim.raycast_reference import reference_march, reference_visible_from
from tests.sim.render_reference import reference_draw
from vehicle import VehicleParams


def _fans(rng: np.random.Generator, count: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Random emitter positions (some off the map) and fans of unit rays, mostly downwards,
    some level or upwards (no hit)."""
    out = []
    for _ in range(count):
        o = np.array([rng.uniform(-2.5, 3.0), rng.uniform(-3.2, 3.2), rng.uniform(0.2, 0.8)])
        d = rng.normal(0.0, 1.0, (161, 3))
        d[:, 0] = np.abs(d[:, 0]) + 0.5
        d[:, 2] = -np.abs(d[:, 2]) * rng.uniform(0.0, 1.0)
        d[::17, 2] = rng.uniform(0.0, 0.2, d[::17].shape[0])  # level or rising
        out.append((o, d / np.linalg.norm(d, axis=1, keepdims=True)))
    return out


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.mark.parametrize("name", list(TERRAINS))
def test_march_and_visibility_match_the_numpy_reference(name):
    """march and visible_from give the reference's hit distances, approach rates and
    visibility bit for bit, for rays that miss, start off the map or hit walls."""
    terrain = make_terrain(TERRAINS[name], x=(-2.0, 3.0), y=(-3.0, 3.0))
    rng = np.random.default_rng(3)
    hits = misses = hidden = 0
    for o, d in _fans(rng, 12):
        t, approach = march(terrain, o, d, 4.0, 0.02)
        t_ref, a_ref = reference_march(terrain, o, d, 4.0, 0.02)
        assert _same(t, t_ref) and _same(approach, a_ref)
        hits += int(np.isfinite(t).sum())
        misses += int(np.isnan(t).sum())
        points = o + t[:, None] * d
        eye = o + np.array([-0.4, 0.3, -0.12])  # low and aside: walls hide hits
        seen = visible_from(terrain, eye, points, 0.02)
        assert _same(seen, reference_visible_from(terrain, eye, points, 0.02))
        hidden += int((np.isfinite(t) & ~seen).sum())
    assert hits > 300 and misses > 50 and hidden > 10


def test_no_rays_and_no_points():
    """Empty fans and point sets give empty results."""
    terrain = make_terrain()
    t, a = march(terrain, np.zeros(3), np.zeros((0, 3)), 4.0, 0.02)
    assert t.shape == a.shape == (0,)
    assert visible_from(
        terrain, np.array([0.0, 0.0, 1.0]), np.full((2, 3), np.nan), 0.02
    ).tolist() == [False, False]


def test_heights_match_heightmap_sample_on_and_off_the_map():
    """The bilinear kernel gives Heightmap.sample's heights bit for bit, NaN off the map, on
    its edges' outside and for NaN coordinates."""
    rng = np.random.default_rng(5)
    hm = Heightmap(rng.normal(0, 0.1, (40, 60)), 0.05, (-1.0, 2.0))
    x = rng.uniform(-1.3, 2.3, 5000)
    y = rng.uniform(1.7, 4.3, 5000)
    x[:3] = [-1.0, 1.95, np.nan]  # the edges themselves are inside
    y[:3] = [2.0, 3.95, 3.0]
    table, hp = hm.kernel_table
    got = kernels.heights(table, hp, x, y)
    want = hm.sample(x, y)
    assert _same(got, want)
    assert np.isnan(got).sum() > 1000 and np.isfinite(got[:2]).all() and np.isnan(got[2])


def test_track_heights_match_separate_sampling():
    """The track samples' heights are Heightmap.sample at x0 + off cos - lat sin,
    y0 + off sin + lat cos, bit for bit (as VehicleSim._rest had them)."""
    terrain = make_terrain((Ramp(start_m=(0.5, -1.0), length_m=2.0, slope_deg=12.0),))
    sim = VehicleSim(VehicleParams(), terrain)
    rng = np.random.default_rng(4)
    poses = np.array(
        [rng.uniform(-2.2, 8.2, 9), rng.uniform(-3.2, 3.2, 9), rng.uniform(-math.pi, math.pi, 9)]
    )
    cs = np.stack((np.cos(poses[2]), np.sin(poses[2])))
    off = sim._offsets[None, None, :]
    lat = sim._lat[None, :, None]
    c, s = cs[0][:, None, None], cs[1][:, None, None]
    want = terrain.sample(
        poses[0][:, None, None] + off * c - lat * s, poses[1][:, None, None] + off * s + lat * c
    )
    table, hp = terrain.kernel_table
    got = kernels.track_heights(poses, cs, sim._offsets, sim._lat, table, hp)
    assert _same(got, want)


@pytest.mark.parametrize(
    "conditions",
    [
        RenderConditions(),
        RenderConditions(laser_peak=600.0, line_sigma_px=2.5, speckle=0.3),  # saturates
        RenderConditions(width_px=160, height_px=120, rays=301, speckle=0.0),  # overlaps
    ],
)
def test_line_drawing_matches_the_numpy_reference(conditions):
    """The drawn frames (image and truth rows) equal the former numpy drawing bit for bit
    over a drive across rocks and noise, the renderers' random streams staying in step."""
    terrain = make_terrain(
        (Noise(0.02, 0.2, seed=2), Rock((1.2, 0.25), 0.2, 0.15), Rock((1.6, -0.3), 0.3, 0.1)),
        x=(-2.0, 6.0),
    )
    sim = VehicleSim(VehicleParams(), terrain)
    new = LaserRenderer(terrain, conditions, seed=5)
    old = LaserRenderer(terrain, conditions, seed=5)
    drawn = 0
    for _ in range(25):
        sim.advance(0.5, 0.3, 10)
        geometry = new._line_geometry(sim.state)
        img, truth = new._draw(*geometry)
        ref_img, ref_truth = reference_draw(old, *geometry)
        assert np.array_equal(img, ref_img) and _same(truth, ref_truth)
        drawn += int(np.isfinite(truth).sum())
    assert drawn > 1000
    assert new._rng.bit_generator.state == old._rng.bit_generator.state
