"""The ``[sensor_sync]`` config section: the time offset between camera and inclinometer.

Camera frames carry their capture time and inclinometer readings the time their last byte
arrived, both on the MAS's monotonic clock, but each device has its own latency (exposure and
transfer; the inclinometer's filter and serial link). ``imu_delay_s`` is how much later the
inclinometer's time stamp is than the camera's for the same physical instant: the attitude at a
frame captured at ``t`` is the inclinometer reading stamped ``t + imu_delay_s``
(:func:`imu_time_for_frame`). ``mas calibrate time-offset`` estimates it from a recorded drive
or sets it by hand. Pure: no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class SensorSyncConfig:
    imu_delay_s: float = field(
        default=0.0,
        metadata={
            "ge": -1.0,
            "le": 1.0,
            "help": "inclinometer time stamp minus camera time stamp of the same instant "
            "(`mas calibrate time-offset`)",
        },
    )

    def imu_time_for_frame(self, frame_t_s: float) -> float:
        """The inclinometer time stamp that describes the instant a frame was captured."""
        return frame_t_s + self.imu_delay_s
