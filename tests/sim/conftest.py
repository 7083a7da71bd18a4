"""Shared helpers for the simulator tests: small terrains and scenario files in tmp dirs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sim.heightmap import Heightmap
from sim.terrain_features import Feature, Noise, Ramp, Rock, Step, feature_heights

# rough ground, a wall and a ditch edge: the ray-cast tests' terrains (occlusion, grazing rays)
TERRAINS = {
    "rough": (
        Noise(0.03, 0.3, seed=1),
        Rock((1.0, 0.2), 0.15, 0.12),
        Ramp((1.3, 0), 1.0, slope_deg=20),
    ),
    "wall": (Step((0.8, 0.0), 0.4, edge_m=0.02, width_m=0.3),),
    "ditch_edge": (Step((0.9, 0.0), -0.3),),
}


def make_terrain(
    features: tuple[Feature, ...] = (),
    *,
    x: tuple[float, float] = (-2.0, 8.0),
    y: tuple[float, float] = (-3.0, 3.0),
    res: float = 0.02,
    seed: int = 0,
) -> Heightmap:
    """A heightmap over [x0, x1] x [y0, y1] built from features (flat without)."""
    nx = round((x[1] - x[0]) / res) + 1
    ny = round((y[1] - y[0]) / res) + 1
    hm = Heightmap(np.zeros((ny, nx)), res, (x[0], y[0]))
    if not features:
        return hm
    gx, gy = hm.grid()
    return Heightmap(feature_heights(features, gx, gy, seed), res, hm.origin_m)


@pytest.fixture
def write_scenario(tmp_path: Path):
    """Write a scenario TOML (and optional .npy) into tmp_path; returns its path."""

    def _write(text: str, npy: dict[str, np.ndarray] | None = None, name: str = "s.toml") -> Path:
        for fname, arr in (npy or {}).items():
            np.save(tmp_path / fname, arr)
        p = tmp_path / name
        p.write_text(text)
        return p

    return _write
