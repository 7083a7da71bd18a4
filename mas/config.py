"""The MAS configuration file (TOML), validated into typed sections."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from common.config import load_config
from mas.calibrate.sync_config import SensorSyncConfig
from mas.camera.config import CameraConfig
from mas.daemon.config import DaemonConfig
from mas.inclinometer.config import InclinometerConfig
from mas.motors.config import MotorsConfig
from mas.perception.laser_line import LaserLineConfig
from mas.perception.sensor_head import SensorHeadConfig
from mas.safety.config import EnvelopeConfig
from mas.terrain.config import TerrainConfig
from mas.terrain.mapping import check_fits
from protocol.config import DaemonLinkConfig
from vehicle import VehicleParams


@dataclass(frozen=True)
class MasLinkConfig(DaemonLinkConfig):
    """``[link]`` on the MAS: the shared key and timing, and the address it listens on."""

    listen: str = field(default="0.0.0.0:47800", metadata={"help": "HOST:PORT the MAS listens on"})


@dataclass(frozen=True)
class WatchdogConfig:
    """The MAS's own stops (DESIGN.md §5)."""

    command_timeout_s: float = field(
        default=0.25,
        metadata={
            "gt": 0.02,
            "le": 5.0,
            "help": "no valid command for this long: controlled stop, latched",
        },
    )
    stop_margin_g: float = field(
        default=0.05,
        metadata={
            "ge": 0.0,
            "le": 1.0,
            "help": "margin kept from the pitch bound while braking, in g",
        },
    )
    motor_period_s: float = field(
        default=0.02,
        metadata={"gt": 0.001, "le": 0.5, "help": "how often the motor command is refreshed"},
    )
    sensor_loss_stop_s: float = field(
        default=1.0,
        metadata={
            "gt": 0,
            "le": 60.0,
            "help": "camera or inclinometer lost this long: local fault stop, latched",
        },
    )
    loop_stall_s: float = field(
        default=0.2,
        metadata={
            "ge": 0.05,
            "le": 10.0,
            "help": "the daemon's event loop blocked this long: LOOP_STALL fault stop, latched",
        },
    )
    fault_recover_s: float = field(
        default=1.0,
        metadata={
            "ge": 0,
            "le": 600.0,
            "help": "a local fault's cause gone this long: the stop waits for a re-enable",
        },
    )


@dataclass(frozen=True)
class MasConfig:
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    link: MasLinkConfig = field(default_factory=MasLinkConfig)
    watchdog: WatchdogConfig = field(default_factory=WatchdogConfig)
    motors: MotorsConfig = field(default_factory=MotorsConfig)
    inclinometer: InclinometerConfig = field(default_factory=InclinometerConfig)
    terrain: TerrainConfig = field(default_factory=TerrainConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    laser_line: LaserLineConfig = field(default_factory=LaserLineConfig)
    sensor_head: SensorHeadConfig = field(default_factory=SensorHeadConfig)
    envelope: EnvelopeConfig = field(default_factory=EnvelopeConfig)
    sensor_sync: SensorSyncConfig = field(default_factory=SensorSyncConfig)
    daemon: DaemonConfig = field(default_factory=DaemonConfig)

    def __post_init__(self) -> None:
        check_fits(self.vehicle, self.terrain)  # the corridor must fit the terrain window


def load_mas_config(path: str | Path | None) -> MasConfig:
    """The config at ``path``, or the built-in defaults when no file is given."""
    return MasConfig() if path is None else load_config(MasConfig, path)
