"""The MAS configuration file (TOML), validated into typed sections."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from common.config import load_config
from mas.inclinometer.config import InclinometerConfig
from mas.motors.config import MotorsConfig
from mas.terrain.config import TerrainConfig
from mas.terrain.mapping import check_fits
from protocol.config import DaemonLinkConfig
from vehicle import VehicleParams


@dataclass(frozen=True)
class MasLinkConfig(DaemonLinkConfig):
    """``[link]`` on the MAS: the shared key and timing, and the address it listens on."""

    listen: str = field(default="0.0.0.0:47800", metadata={"help": "HOST:PORT the MAS listens on"})


@dataclass(frozen=True)
class MasConfig:
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    link: MasLinkConfig = field(default_factory=MasLinkConfig)
    motors: MotorsConfig = field(default_factory=MotorsConfig)
    inclinometer: InclinometerConfig = field(default_factory=InclinometerConfig)
    terrain: TerrainConfig = field(default_factory=TerrainConfig)

    def __post_init__(self) -> None:
        check_fits(self.vehicle, self.terrain)  # the corridor must fit the terrain window


def load_mas_config(path: str | Path | None) -> MasConfig:
    """The config at ``path``, or the built-in defaults when no file is given."""
    return MasConfig() if path is None else load_config(MasConfig, path)
