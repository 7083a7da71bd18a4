"""What the MAS terrain model tells the supervisor each cycle: predicted vehicle attitudes ahead.

This is the payload of the terrain packet (protocol.messages encodes it within the 200-byte cap)
and the input of both the RCS supervisor and the MAS safety envelope.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum, IntFlag

MAX_SAMPLES = 8  # per packet; the codec quantises to fit the cap


class SampleFlag(IntFlag):
    NONE = 0
    CURRENT = 1  # the footprint the vehicle stands on now
    REMEMBERED = 2  # from hazard memory: no longer in the laser's view
    BEHIND = 4  # on the reverse path, behind the vehicle
    FILLED = 8  # blind zone filled with the current attitude (paper assumption 2), not sensed


class TerrainStatus(IntEnum):
    OK = 0
    UNKNOWN = 1  # no usable line points yet, or the path ahead was never sensed
    STALE = 2  # camera or inclinometer data too old
    FAULT = 3  # a sensor reports a fault


@dataclass(frozen=True)
class TerrainSample:
    """The attitude the vehicle will rest at after driving ``distance_m`` along its path."""

    distance_m: float  # signed path distance from the current pose; negative = behind
    roll_rad: float  # absolute ({U}-referenced) roll there, positive = left side up
    pitch_rad: float  # absolute pitch there, positive = nose down
    flags: SampleFlag = SampleFlag.NONE

    def is_finite(self) -> bool:
        return all(math.isfinite(v) for v in (self.distance_m, self.roll_rad, self.pitch_rad))


@dataclass(frozen=True)
class TerrainPrediction:
    """A cycle's prediction. Unknown terrain is explicit: never silently flat."""

    status: TerrainStatus
    samples: tuple[TerrainSample, ...] = ()
    unknown_distance_m: float = 0.0  # path distance ahead to the first terrain never sensed
    sensed_distance_m: float = 0.0  # farthest sensed path distance ahead
    known_behind_m: float = 0.0  # how far back along the reverse path the terrain is known

    def __post_init__(self) -> None:
        if len(self.samples) > MAX_SAMPLES:
            raise ValueError(
                f"samples: at most {MAX_SAMPLES} per prediction, got {len(self.samples)}"
            )

    @property
    def usable(self) -> bool:
        return self.status == TerrainStatus.OK

    @staticmethod
    def unknown(status: TerrainStatus = TerrainStatus.UNKNOWN) -> TerrainPrediction:
        return TerrainPrediction(status=status)
