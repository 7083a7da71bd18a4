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
