"""The RCS configuration file (TOML), validated into typed sections."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from common.config import load_config
from protocol.config import DaemonLinkConfig
from rcs.haptics.config import HapticsConfig
from rcs.input.config import JoystickConfig
from rcs.supervisor.config import SupervisorConfig
from vehicle import VehicleParams


@dataclass(frozen=True)
class RcsLinkConfig(DaemonLinkConfig):
    """``[link]`` on the RCS: the shared key and timing, and the MAS's address."""

    peer: str = field(default="127.0.0.1:47800", metadata={"help": "the MAS's HOST:PORT"})


@dataclass(frozen=True)
class RcsConfig:
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    link: RcsLinkConfig = field(default_factory=RcsLinkConfig)
    supervisor: SupervisorConfig = field(default_factory=SupervisorConfig)
    joystick: JoystickConfig = field(default_factory=JoystickConfig)
    haptics: HapticsConfig = field(default_factory=HapticsConfig)


def load_rcs_config(path: str | Path | None) -> RcsConfig:
    """The config at ``path``, or the built-in defaults when no file is given."""
    return RcsConfig() if path is None else load_config(RcsConfig, path)
