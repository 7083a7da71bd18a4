"""What an inclinometer parser emits: one attitude in the device's own frame, plus parser counters.

MicroStrain devices (3DM-GX1 and the MIP family) report Euler angles in a north-east-down style
frame: X forward, Y right, Z down, roll about X, pitch about Y (positive = nose up), yaw about Z.
:mod:`mas.inclinometer.mount` turns them into {B} (X forward, Y left, Z up; positive pitch = nose
down, positive roll = left side up).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class DeviceAttitude:
    """Euler angles as the device reports them (device frame, radians)."""

    roll_rad: float
    pitch_rad: float  # positive = the device's nose up (NED convention)
    yaw_rad: float
    timer_ticks: int | None = None  # the 3DM-GX1's u16 timer (6.5536 ms per tick); None for MIP


@dataclass
class ParserStats:
    """Counters every parser keeps. Nothing that arrives is lost without being counted."""

    samples: int = 0  # valid attitude samples emitted
    checksum_errors: int = 0  # candidate frames whose checksum failed
    discarded_bytes: int = 0  # bytes dropped while resynchronising
    other_packets: int = 0  # valid frames that carry no attitude (acks, other fields)
    invalid_samples: int = 0  # valid frames whose attitude is flagged invalid or non-finite

    def snapshot(self) -> ParserStats:
        return ParserStats(
            self.samples,
            self.checksum_errors,
            self.discarded_bytes,
            self.other_packets,
            self.invalid_samples,
        )
