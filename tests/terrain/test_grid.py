"""The rolling height grid: indexing, write precedence and shifting without losing heights."""

import numpy as np

from mas.terrain.grid import BRIDGED, FILLED, MEASURED, UNKNOWN, HeightGrid


def test_index_matches_clamped_index_inside_the_window():
    """The fast index equals the clamped one for points within reach."""
    g = HeightGrid(0.02, 5.0)
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-g.reach_m, g.reach_m, (2, 500))
    assert np.array_equal(g.index(x, y), g.flat_index(x, y))


def test_outside_the_window_reads_unknown():
    """A point beyond the window samples as unknown, never as some edge cell."""
    g = HeightGrid(0.02, 5.0)
    z, src = g.sample(np.array([10.0]), np.array([0.0]))
    assert np.isnan(z[0]) and src[0] == UNKNOWN


def test_write_precedence():
    """Measured beats bridged beats filled; fill only enters unknown cells; the highest
    point of one write wins its cell."""
    g = HeightGrid(0.02, 5.0)
    i = g.index(np.array([0.10, 0.10, 0.30]), np.array([0.0, 0.0, 0.0]))
    g.write_filled(i[[0]], np.array([1.0]))
    g.write_bridged(i[[0]], np.array([2.0]))
    g.write_measured(i[:2], np.array([3.0, 4.0]))  # two points in one cell
    g.write_bridged(i[[0]], np.array([9.0]))  # cannot overwrite a measured cell
    g.write_filled(i[[0, 2]], np.array([9.0, 5.0]))
    z, src = g.at(i)
    assert z[0] == 4.0 and src[0] == MEASURED
    assert z[2] == 5.0 and src[2] == FILLED
    g.write_bridged(i[[2]], np.array([6.0]))
    assert g.at(i[[2]])[1][0] == BRIDGED


def test_follow_keeps_heights_in_place():
    """After the window shifts, every stored height is still at its world position."""
    g = HeightGrid(0.02, 5.0)
    xs = np.linspace(-1.0, 1.5, 60)
    ys = np.linspace(-0.5, 0.5, 60)
    g.write_measured(g.index(xs, ys), xs + 10 * ys)
    assert g.follow(1.2, 0.3)
    z, src = g.sample(xs, ys)
    assert np.allclose(z, xs + 10 * ys) and (src == MEASURED).all()
    assert not g.follow(1.25, 0.3)  # small drift: no shift
