"""The creep inside the full model: the crawl lasts while the corridor rests on what the creep
assumed, and the inclinometer refutes an assumption the vehicle does not rest as predicted on."""

import math

import numpy as np

from mas.terrain import FullTerrainModel
from mas.terrain.grid import CREPT, FILLED, MEASURED
from tests.terrain import harness as H
from vehicle.prediction import TerrainPrediction, TerrainStatus

P = H.PARAMS
CELL = 0.02


def line_b(x_m: float = 1.0) -> np.ndarray:
    """A flat laser line across the path, ``x_m`` ahead in {B}."""
    y = np.linspace(0.45, -0.45, 120)
    return np.stack([np.full_like(y, x_m), y, np.zeros_like(y)], axis=1)


def at_frontier(sensed_to_m: float = 0.1) -> FullTerrainModel:
    """A model standing on flat ground sensed from 1 m behind to ``sensed_to_m`` ahead of its
    centre, both tracks, nothing sensed beyond but the current line 1 m ahead: a frontier (a
    crest the line jumped over). The start-up fill is undone: it is the paper's assumption 2,
    not the creep."""
    m = FullTerrainModel(P)
    m.update(0.0, line_b(), 0.0, 0.0, 0.0, 0.0)
    g = m.grid
    g.forget(FILLED)
    xs = np.arange(-1.0, sensed_to_m + 1e-9, CELL)
    ys = np.arange(-0.4, 0.4 + 1e-9, CELL)
    x, y = (a.ravel() for a in np.meshgrid(xs, ys))
    g.write_measured(g.index(x, y), np.zeros(x.shape))
    return m


def n_crept(m: FullTerrainModel) -> int:
    return int(np.count_nonzero(m.grid.source == CREPT))


def step(m: FullTerrainModel, t: float, v: float = 0.0, roll_deg: float = 0.0) -> TerrainPrediction:
    return m.update(t, line_b(), v, 0.0, math.radians(roll_deg), 0.0)


def test_standing_at_a_frontier_the_creep_fills_and_crawls():
    """Standing before a frontier the creep fills the front of the tracks (CREPT) and the
    status is UNKNOWN: the supervisor crawls."""
    m = at_frontier()
    p = step(m, 0.1)
    assert n_crept(m) > 0
    assert p.status == TerrainStatus.UNKNOWN and p.unknown_distance_m > 0.0


def test_the_crawl_lasts_while_the_corridor_rests_on_creep_ground():
    """Above the creep speed the planner no longer fills, but the poses ahead still rest on
    what it assumed: the status stays UNKNOWN (hazardous-1-013 drove on at 0.49 m/s over it
    and rolled over on a side slope the line never showed)."""
    m = at_frontier()
    step(m, 0.1)
    p = step(m, 0.2, v=0.3)
    assert m.cfg.creep_speed_mps < 0.3
    assert p.unknown_distance_m > 0.0  # known, but only thanks to the creep
    assert p.status == TerrainStatus.UNKNOWN


def test_measured_attitude_refutes_the_creep_and_blocks_it_until_backing_off():
    """On creep ground, an attitude 8 degrees off the map's pose there refutes the assumption:
    the CREPT cells are forgotten (the corridor ends at the sensed ground: stop), the creep
    stays off while the vehicle stands there, and comes back once it has backed off."""
    m = at_frontier()
    step(m, 0.1)
    assert n_crept(m) > 0
    p = step(m, 0.2, roll_deg=8.0)
    assert m.stats.creep_refuted == 1 and n_crept(m) == 0
    assert p.unknown_distance_m < 0.1
    for k in range(3):  # standing there again: no new creep
        step(m, 0.3 + 0.1 * k, roll_deg=8.0)
        assert n_crept(m) == 0
    t = 0.6
    for _ in range(12):  # back off 0.3 m
        m.update(t, line_b(), -0.25, 0.0, 0.0, 0.0, reverse=True)
        t += 0.1
    m.update(t, line_b(), 0.0, 0.0, 0.0, 0.0, reverse=False)
    m.update(t + 0.1, line_b(), 0.0, 0.0, 0.0, 0.0, reverse=False)
    assert n_crept(m) > 0


def test_an_attitude_that_agrees_keeps_the_creep():
    """Within the tolerance (2 degrees of map error) the creep goes on."""
    m = at_frontier()
    step(m, 0.1)
    p = step(m, 0.2, roll_deg=2.0)
    assert m.stats.creep_refuted == 0 and n_crept(m) > 0
    assert p.status == TerrainStatus.UNKNOWN and p.unknown_distance_m > 0.0


def test_sensed_cells_are_never_forgotten():
    """A refutation drops the creep's cells only, never sensed ground."""
    m = at_frontier()
    step(m, 0.1)
    sensed = int(np.count_nonzero(m.grid.source == MEASURED))
    step(m, 0.2, roll_deg=8.0)
    assert int(np.count_nonzero(m.grid.source == MEASURED)) >= sensed
