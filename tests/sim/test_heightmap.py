"""Heightmap sampling: bilinear inside, NaN outside."""

import numpy as np
import pytest

from sim.heightmap import Heightmap


def test_bilinear_is_exact_on_a_plane():
    """Samples of a tilted plane anywhere on the map equal the plane (bilinear is exact there)."""
    ys, xs = np.mgrid[0:30, 0:40] * 0.05
    hm = Heightmap(0.3 * xs - 0.2 * ys + 1.0, 0.05, (0.0, 0.0))
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 39 * 0.05, 500)
    y = rng.uniform(0, 29 * 0.05, 500)
    assert np.allclose(hm.sample(x, y), 0.3 * x - 0.2 * y + 1.0, atol=1e-12)


def test_cell_centres_and_edges():
    """Cell [iy, ix] sits at origin + (ix, iy) * resolution; the last row and column are on the map."""
    h = np.arange(12.0).reshape(3, 4)
    hm = Heightmap(h, 0.5, (-1.0, 2.0))
    assert float(hm.sample(-1.0 + 3 * 0.5, 2.0 + 2 * 0.5)) == h[2, 3]
    assert float(hm.sample(-1.0, 2.0)) == h[0, 0]
    assert float(hm.sample(-1.0 + 0.25, 2.0)) == pytest.approx(0.5 * (h[0, 0] + h[0, 1]))


def test_off_map_and_nan_give_nan():
    """Points off the map, NaN and infinite coordinates sample as NaN, never a made-up floor."""
    hm = Heightmap(np.zeros((3, 3)), 1.0, (0.0, 0.0))
    z = hm.sample(np.array([-0.01, 2.01, np.nan, np.inf, 1.0]), np.array([1, 1, 1, 1, -0.5]))
    assert np.isnan(z).all()


def test_bad_maps_rejected():
    """A non-2-D, too small or non-finite map, or a non-positive resolution, is refused."""
    with pytest.raises(ValueError):
        Heightmap(np.zeros(5), 0.1, (0, 0))
    with pytest.raises(ValueError):
        Heightmap(np.full((3, 3), np.nan), 0.1, (0, 0))
    with pytest.raises(ValueError):
        Heightmap(np.zeros((3, 3)), 0.0, (0, 0))


def _reference_sample(hm: Heightmap, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The sampler as first written (four flat takes, then np.where): the bit-exact reference."""
    ny, nx = hm.heights_m.shape
    inv = 1.0 / hm.resolution_m
    fx = np.asarray(x, dtype=np.float64) * inv - hm.origin_m[0] * inv
    fy = np.asarray(y, dtype=np.float64) * inv - hm.origin_m[1] * inv
    cx = np.fmax(np.fmin(fx, nx - 1), 0.0)
    cy = np.fmax(np.fmin(fy, ny - 1), 0.0)
    inside = (cx == fx) & (cy == fy)
    ix, iy = cx.astype(np.intp), cy.astype(np.intp)
    tx, ty = cx - ix, cy - iy
    i = iy * nx + ix
    h00, dx, dy, dxy = hm._patches
    z = h00.take(i) + tx * (dx.take(i) + dxy.take(i) * ty) + dy.take(i) * ty
    return np.where(inside, z, np.nan)


@pytest.mark.parametrize("shape", [(3, 2, 36), (7,), (161, 40), (3000,)])
def test_sample_bit_identical_to_reference(shape: tuple[int, ...]) -> None:
    """Both gather paths (few points, many points) give the reference's bits, NaN off the map."""
    rng = np.random.default_rng(7)
    hm = Heightmap(rng.normal(0.0, 0.3, (60, 80)), 0.05, (-1.0, 0.5))
    x_min, x_max, y_min, y_max = hm.extent_m
    for margin in (0.0, 0.2):  # all on the map, then some off it
        x = rng.uniform(x_min - margin, x_max + margin, shape)
        y = rng.uniform(y_min - margin, y_max + margin, shape)
        got, want = hm.sample(x, y), _reference_sample(hm, x, y)
        assert got.shape == want.shape
        assert np.array_equal(got, want, equal_nan=True)
        assert got.tobytes() == want.tobytes()


def test_scalar_sample_is_a_zero_d_array():
    """A scalar point samples to a 0-d array, on the map and off it."""
    hm = Heightmap(np.arange(12.0).reshape(3, 4), 0.5, (0.0, 0.0))
    on, off = hm.sample(0.25, 0.25), hm.sample(-1.0, 0.0)
    assert isinstance(on, np.ndarray) and on.ndim == 0 and float(on) == 2.5  # mean of 0, 1, 4, 5
    assert isinstance(off, np.ndarray) and off.ndim == 0 and np.isnan(off)


@pytest.mark.parametrize("shape", [(3, 2, 36), (5,), (161, 40)])
def test_sample_xy_bit_identical_to_sample(shape: tuple[int, ...]) -> None:
    """sample_xy on stacked (x, y) gives exactly sample(x, y), NaN off the map included."""
    rng = np.random.default_rng(8)
    hm = Heightmap(rng.normal(0.0, 0.3, (50, 70)), 0.04, (0.5, -2.0))
    x_min, x_max, y_min, y_max = hm.extent_m
    for margin in (0.0, 0.3):
        x = rng.uniform(x_min - margin, x_max + margin, shape)
        y = rng.uniform(y_min - margin, y_max + margin, shape)
        got, want = hm.sample_xy(np.stack((x, y))), hm.sample(x, y)
        assert got.shape == want.shape and got.tobytes() == want.tobytes()


def test_sample_xy_rejects_unstacked_input():
    """sample_xy needs the two coordinates on the first axis."""
    hm = Heightmap(np.zeros((3, 3)), 1.0, (0.0, 0.0))
    with pytest.raises(ValueError, match="shape"):
        hm.sample_xy(np.zeros((3, 4)))
