"""Terrain model and prediction (sans-IO): ``paper`` (eq 9-16 as written) and ``full`` (a rolling
terrain model evaluated along the whole sensed corridor). Both take one ``update(now, points_b,
v_mps, omega_rad_s, roll_rad, pitch_rad, **extras)`` per cycle and return a
``vehicle.prediction.TerrainPrediction``.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from mas.terrain.config import TerrainConfig
from mas.terrain.full import CorridorProfile, FullTerrainModel
from mas.terrain.health import SensorHealth, from_inclinometer_state
from mas.terrain.paper import PaperTerrainModel
from vehicle.params import VehicleParams
from vehicle.prediction import TerrainPrediction

__all__ = [
    "CorridorProfile",
    "FullTerrainModel",
    "PaperTerrainModel",
    "SensorHealth",
    "TerrainConfig",
    "TerrainModel",
    "from_inclinometer_state",
    "make_terrain_model",
]


class TerrainModel(Protocol):
    mode: str

    def update(  # noqa: PLR0917
        self,
        now: float,
        points_b: NDArray[np.float64],
        v_mps: float,
        omega_rad_s: float,
        roll_rad: float,
        pitch_rad: float,
        *,
        camera: SensorHealth = ...,
        inclinometer: SensorHealth = ...,
    ) -> TerrainPrediction: ...


def make_terrain_model(
    vehicle: VehicleParams,
    cfg: TerrainConfig | None = None,
    *,
    compensation_tau_s: float | None = None,
) -> FullTerrainModel | PaperTerrainModel:
    """The model ``[terrain] mode`` asks for. ``compensation_tau_s`` (full mode only) enables
    the inclinometer's acceleration compensation with that time constant; None disables it."""
    cfg = cfg or TerrainConfig()
    if cfg.mode == "paper":
        return PaperTerrainModel(vehicle)
    return FullTerrainModel(vehicle, cfg, compensation_tau_s=compensation_tau_s)
