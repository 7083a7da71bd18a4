"""The creep planner: frontiers, short gaps the tracks span, and longer gaps it never fills."""

import numpy as np
import pytest
from numpy.typing import NDArray

from mas.terrain.creep import CreepPlanner
from mas.terrain.grid import CREPT, MEASURED, UNKNOWN, HeightGrid

CELL = 0.02
HW = 0.24  # half the distance between the track centre lines
L = 0.70  # track length
POSE = (0.0, 0.0, 0.0, 0.0)  # x, y, yaw, z: at the origin facing +x


def slope(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """The sensed ground: a 10 % climb along x."""
    return 0.1 * x


def sensed_grid(x_end: float, gap: tuple[float, float] | None = None) -> HeightGrid:
    """Ground sensed from 0.5 m behind to ``x_end`` ahead, across both tracks, except ``gap``
    (x from, x to) under the left track."""
    g = HeightGrid(CELL, 4.0)
    xs = np.arange(-0.5, x_end + 1e-9, CELL)
    ys = np.arange(-0.4, 0.4 + 1e-9, CELL)
    x, y = (a.ravel() for a in np.meshgrid(xs, ys))
    keep = np.ones(x.shape, bool)
    if gap is not None:
        keep = ~((x >= gap[0]) & (x < gap[1]) & (y > 0.1))
    g.write_measured(g.index(x[keep], y[keep]), slope(x[keep]))
    return g


def planner() -> CreepPlanner:
    return CreepPlanner(L, HW, CELL, 1.2)


def left_track(
    g: HeightGrid, x0: float, x1: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.uint8]]:
    """Heights and sources along the left track's centre line between x0 and x1."""
    x = np.arange(x0, x1, CELL / 2)
    z, src = g.sample(x, np.full(x.shape, HW))
    return x, z, src


def test_ground_sensed_to_the_reach_is_no_frontier():
    """Sensed ground all the way to the planner's reach: nothing for the creep."""
    f = planner().ground_end(sensed_grid(2.0), 0.0, 0.0, 0.0, 0.0)
    assert f.kind == "none" and f.gaps == (None, None)


def test_end_of_the_sensed_ground_is_a_frontier():
    """Sensed ground ending 0.6 m ahead with nothing beyond is a frontier there."""
    f = planner().ground_end(sensed_grid(0.6), 0.0, 0.0, 0.0, 0.0)
    assert f.kind == "frontier" and f.end_m == pytest.approx(0.6, abs=0.03)
    assert all(g is not None and g.resume is None for g in f.gaps)


def test_short_gap_is_spanned_by_the_line_between_its_sides():
    """A 0.2 m gap under one track (shorter than half the track) is spanned: its cells take the
    straight line between the sensed ground either side (CREPT); the other track is untouched."""
    g = sensed_grid(2.0, gap=(0.5, 0.7))
    p = planner()
    f = p.ground_end(g, 0.0, 0.0, 0.0, 0.0)
    assert f.kind == "span" and f.end_m == pytest.approx(0.5, abs=0.03)
    assert f.gaps[1] is None and f.gaps[0] is not None and f.gaps[0].resume is not None
    p.span(g, POSE, 0.0, f)
    x, z, src = left_track(g, 0.52, 0.68)
    assert np.all(src == CREPT)
    assert z == pytest.approx(slope(x), abs=0.01)  # the chord of a plane is the plane
    _, right = g.sample(x, np.full(x.shape, -HW))
    assert np.all(right == MEASURED)


def test_gap_longer_than_half_the_track_blocks_and_stays_unknown():
    """A 0.45 m gap (a ditch the tracks could drop into) is never filled: the creep is blocked."""
    g = sensed_grid(2.0, gap=(0.5, 0.95))
    p = planner()
    f = p.ground_end(g, 0.0, 0.0, 0.0, 0.0)
    assert f.kind == "blocked"
    p.span(g, POSE, 0.0, f)
    _, z, src = left_track(g, 0.52, 0.93)
    assert np.all(src == UNKNOWN) and np.all(np.isnan(z))


def test_a_frontier_on_one_track_wins_over_a_short_gap_on_the_other():
    """A frontier under one track and a short gap under the other report the frontier; the gap
    is still spanned so the frontier fill can follow it."""
    g = sensed_grid(0.9, gap=(0.4, 0.6))
    p = planner()
    f = p.ground_end(g, 0.0, 0.0, 0.0, 0.0)
    assert f.kind == "frontier" and f.end_m == pytest.approx(0.4, abs=0.03)
    p.span(g, POSE, 0.0, f)
    _, _, src = left_track(g, 0.42, 0.58)
    assert np.all(src == CREPT)


def _r_wb_on(slope_x: float) -> NDArray[np.float64]:
    """The body's rotation resting on the plane z = slope_x * x (pitched nose up)."""
    a = np.arctan(slope_x)
    return np.array([[np.cos(a), 0.0, -np.sin(a)], [0.0, 1.0, 0.0], [np.sin(a), 0.0, np.cos(a)]])


def test_frontier_on_a_rising_face_is_refused():
    """The line ending on a face rising above the contact plane (hazardous-1-011's rock) is no
    crest: the ground behind it is unbounded, so frontier_rises refuses the creep there."""
    g = sensed_grid(0.6)
    xs = np.arange(0.5, 0.6 + 1e-9, CELL)
    x, y = (a.ravel() for a in np.meshgrid(xs, np.arange(-0.3, -0.18, CELL)))
    g.write_measured(g.index(x, y), slope(x) + 0.5 * (x - 0.45))  # a face rising under the right
    p = planner()
    f = p.ground_end(g, 0.0, 0.0, 0.0, 0.0)
    assert f.kind == "frontier"
    assert p.frontier_rises(g, POSE, _r_wb_on(0.1), 0.0, f, tol_m=0.04)
    plain = sensed_grid(0.6)  # the same frontier on the plane itself: a crest, creep allowed
    f2 = p.ground_end(plain, 0.0, 0.0, 0.0, 0.0)
    assert f2.kind == "frontier"
    assert not p.frontier_rises(plain, POSE, _r_wb_on(0.1), 0.0, f2, tol_m=0.04)
