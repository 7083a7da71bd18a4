"""Device frame -> {B}: the inclinometer's mount rotation and zero offsets.

The device reports NED-style Euler angles (X forward, Y right, Z down). Flipping Y and Z gives a
forward-left-up device frame D whose attitude is ``rotation(roll_dev, -pitch_dev, -yaw_dev)``
(vehicle.frames convention), so with the device aligned to the body, roll_B = roll_dev and
pitch_B = -pitch_dev (DESIGN.md §3). A device mounted at a rotation R_BD (its D axes expressed
in {B}) gives R_WB = R_WD @ R_BD^T; roll and pitch are read back from R_WB. Zero offsets, measured
on level ground, are subtracted last.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from mas.inclinometer.attitude import DeviceAttitude
from vehicle.frames import FloatArray, roll_pitch_from_rotation, rotation


@dataclass(frozen=True)
class MountConfig:
    """How the inclinometer sits on the vehicle (angles of its forward-left-up axes in {B})."""

    roll_deg: float = field(
        default=0.0, metadata={"ge": -180, "le": 180, "help": "device roll in {B}"}
    )
    pitch_deg: float = field(
        default=0.0,
        metadata={"ge": -90, "le": 90, "help": "device pitch in {B}, positive = its nose down"},
    )
    yaw_deg: float = field(
        default=0.0,
        metadata={
            "ge": -180,
            "le": 180,
            "help": "device yaw in {B}: 0 = its X axis forward, 90 = pointing left",
        },
    )
    roll_offset_deg: float = field(
        default=0.0,
        metadata={"ge": -30, "le": 30, "help": "roll_B read on level ground, subtracted"},
    )
    pitch_offset_deg: float = field(
        default=0.0,
        metadata={"ge": -30, "le": 30, "help": "pitch_B read on level ground, subtracted"},
    )


class Mount:
    """The precomputed transform for one mount."""

    def __init__(self, cfg: MountConfig | None = None) -> None:
        self.cfg = cfg or MountConfig()
        c = self.cfg
        self._r_bd: FloatArray = rotation(
            math.radians(c.roll_deg), math.radians(c.pitch_deg), math.radians(c.yaw_deg)
        )
        # exactly aligned only: allclose took mounts of up to ~1e-5 rad as aligned in to_body
        # while to_device applied them, so the two were not inverses
        self._identity = c.roll_deg == c.pitch_deg == c.yaw_deg == 0.0
        self._roll0 = math.radians(c.roll_offset_deg)
        self._pitch0 = math.radians(c.pitch_offset_deg)

    def to_body(self, a: DeviceAttitude) -> tuple[float, float]:
        """(roll_B, pitch_B) in radians from a device sample."""
        if self._identity:
            roll, pitch = a.roll_rad, -a.pitch_rad
        else:
            r_wd = rotation(a.roll_rad, -a.pitch_rad, -a.yaw_rad)
            roll, pitch = roll_pitch_from_rotation(r_wd @ self._r_bd.T)
        return roll - self._roll0, pitch - self._pitch0

    def to_device(self, roll_rad: float, pitch_rad: float, yaw_rad: float = 0.0) -> DeviceAttitude:
        """The device-frame angles a vehicle at this {B} attitude makes the device report (emulator)."""
        r_wb = rotation(roll_rad + self._roll0, pitch_rad + self._pitch0, yaw_rad)
        r_wd = r_wb @ self._r_bd
        roll_d, pitch_d = roll_pitch_from_rotation(r_wd)
        yaw_d = math.atan2(float(r_wd[1, 0]), float(r_wd[0, 0]))
        return DeviceAttitude(roll_d, -pitch_d, -yaw_d)
