"""A robot resting on a (slightly sloped) floor in the poses `mas calibrate level` asks for,
and the readings a device mounted at a known rotation and bias gives in each."""

from __future__ import annotations

import math

import numpy as np

from mas.calibrate.level import min_rotation
from mas.inclinometer.attitude import DeviceAttitude
from mas.inclinometer.mount import Mount, MountConfig
from vehicle.frames import FloatArray, roll_pitch_from_rotation, rotation

TRUE_MOUNT = MountConfig(
    roll_deg=1.5, pitch_deg=-2.0, yaw_deg=180.0, roll_offset_deg=0.4, pitch_offset_deg=-0.3
)


def floor_pose(
    slope_x_deg: float = 1.2, slope_y_deg: float = -0.8, heading_deg: float = 30.0
) -> FloatArray:
    """R_WB of the robot resting on a plane with the given gradients, at a heading."""
    n = np.array([math.tan(math.radians(slope_x_deg)), math.tan(math.radians(slope_y_deg)), 1.0])
    n /= np.linalg.norm(n)
    out: FloatArray = min_rotation(np.array([0.0, 0.0, 1.0]), n) @ rotation(
        0.0, 0.0, math.radians(heading_deg)
    )
    return out


def calibration_poses(base: FloatArray | None = None) -> dict[str, FloatArray]:
    """level, nose-up (front on a 5 cm board), left-up, turned 180 deg about the floor normal."""
    r = floor_pose() if base is None else base
    return {
        "level": r,
        "nose-up": r @ rotation(0.0, math.radians(-4.1), 0.0),
        "left-up": r @ rotation(math.radians(5.9), 0.0, 0.0),
        "turned": r @ rotation(0.0, 0.0, math.pi),
    }


def euler(r_wb: FloatArray) -> tuple[float, float, float]:
    """(roll, pitch, yaw) with rotation(roll, pitch, yaw) == r_wb."""
    roll, pitch = roll_pitch_from_rotation(r_wb)
    return roll, pitch, math.atan2(float(r_wb[1, 0]), float(r_wb[0, 0]))


def device_reading(mount: MountConfig, r_wb: FloatArray) -> DeviceAttitude:
    """What a device on ``mount`` reports for a body at r_wb (the emulator's mapping)."""
    return Mount(mount).to_device(*euler(r_wb))
