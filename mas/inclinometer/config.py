"""The ``[inclinometer]`` section of the MAS config."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from mas.inclinometer.mount import MountConfig
from vehicle.inclinometer import GYRO_STABILISATION_TAU_S


@dataclass(frozen=True)
class InclinometerConfig:
    backend: Literal["serial", "sim"] = field(
        default="serial",
        metadata={"help": "serial = a real device on `port`; sim = the pty emulator (loopback)"},
    )
    port: str = field(
        default="/dev/ttyUSB0",
        metadata={"help": "serial device path (the udev rule in deploy/ adds a stable name)"},
    )
    protocol: Literal["gx1", "mip"] = field(
        default="gx1", metadata={"help": "gx1 = 3DM-GX1 0x0E Euler; mip = 3DM-GX3/4/5 MIP"}
    )
    mode: Literal["polled", "continuous"] = field(
        default="continuous",
        metadata={"help": "polled = send 0x0E every poll_period_s; continuous = device streams"},
    )
    baud: int = field(default=38400, metadata={"gt": 0, "le": 4_000_000, "help": "bit rate"})
    poll_period_s: float = field(
        default=0.02, metadata={"gt": 0.002, "le": 1.0, "help": "polled mode request period"}
    )
    stale_timeout_s: float = field(
        default=0.3,
        metadata={"gt": 0, "le": 10.0, "help": "no valid sample for this long = stale"},
    )
    reconnect_min_s: float = field(
        default=0.2, metadata={"gt": 0, "le": 60, "help": "first reconnect delay"}
    )
    reconnect_max_s: float = field(
        default=5.0, metadata={"gt": 0, "le": 600, "help": "reconnect delay cap (doubling)"}
    )
    compensate_acceleration: bool = field(
        default=True,
        metadata={"help": "remove the error acceleration causes (full terrain mode)"},
    )
    filter_tau_s: float = field(
        default=GYRO_STABILISATION_TAU_S,
        metadata={
            "ge": 0,
            "le": 60,
            "help": "the device's gyro-stabilisation time constant (0 = plain accelerometer)",
        },
    )
    mount: MountConfig = field(default_factory=MountConfig)

    def __post_init__(self) -> None:
        if self.protocol == "mip" and self.mode == "polled":
            raise ValueError(
                'mode: MIP devices stream their data; set mode = "continuous" with protocol = "mip"'
            )
        if self.reconnect_max_s < self.reconnect_min_s:
            raise ValueError(
                "reconnect_max_s: must be at least reconnect_min_s; raise it or lower reconnect_min_s"
            )
