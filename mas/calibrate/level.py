"""Inclinometer mount calibration from readings in known robot poses (pure maths, no I/O).

An inclinometer measures the direction of gravity in its own frame. Its zero offsets (sensor
bias and the tilt of its mount) are what it reads on level ground, but a floor is never quite
level, and the floor's slope reads exactly like an offset. Turning the robot 180 degrees on the
same spot flips the slope's contribution and leaves the device's: the mean of the two up vectors
(in the device frame) is the body's Z axis, their difference the slope. That fixes the device's
tilt relative to {B} (two angles); its heading on the robot (the mount yaw) is invisible to
gravity while the body is level, so it comes from the configuration, or from two more poses
with a known tilt:

- ``nose-up``: the front of the tracks raised on a block (the body pitches nose UP, negative
  pitch in {B}). The rotation from the level reading to this one is about Y_b, which fixes the
  device's heading and shows a reversed or swapped axis.
- ``left-up``: the left track raised (positive roll). It is a rotation about X_b; with nose-up
  it shows whether the device's axes form a mirrored frame (a sign flipped in its output).

The result is written as the mount rotation ``[inclinometer.mount]`` roll/pitch/yaw (the
device's forward-left-up axes in {B}); the zero offsets are folded into it (exact for a tilted
mount, and to first order for a sensor bias), so the offsets are reset to 0.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mas.inclinometer.attitude import DeviceAttitude
from mas.inclinometer.mount import Mount, MountConfig
from vehicle.frames import FloatArray, roll_pitch_from_rotation, rotation

STEPS = ("level", "turned", "nose-up", "left-up")
MAX_SPREAD_DEG = 0.3  # readings of one pose varying more than this: the robot was moving
MIN_TILT_DEG = 2.0  # a nose-up or left-up pose must tilt at least this much
MAX_AXIS_ERROR_DEG = 10.0  # the tilt axis may deviate this much from the expected body axis
MAX_AXIS_CHANGE_DEG = 10.0  # a larger change of the device's axes needs explicit consent


class LevelError(ValueError):
    """The readings cannot give a trustworthy calibration; the message says what to redo."""


def up_vector(a: DeviceAttitude) -> FloatArray:
    """World up in the device's forward-left-up frame D, from a device (NED-style) reading."""
    r_wd = rotation(a.roll_rad, -a.pitch_rad, -a.yaw_rad)
    out: FloatArray = r_wd[2, :].copy()  # R_WD^T e_z
    return out


@dataclass(frozen=True)
class PoseReading:
    """One pose's readings reduced to a mean up vector in D."""

    step: str
    up_d: FloatArray
    samples: int
    spread_deg: float  # RMS angle of the samples around the mean


def reduce_pose(step: str, samples: Sequence[DeviceAttitude]) -> PoseReading:
    """Mean up vector of one pose; refuses too few samples or a robot that moved."""
    if len(samples) < 5:
        raise LevelError(
            f"{step}: only {len(samples)} inclinometer readings; at least 5 are needed "
            "(check the port, or read for longer with --seconds)"
        )
    ups = np.array([up_vector(s) for s in samples])
    if not np.all(np.isfinite(ups)):
        raise LevelError(f"{step}: the readings contain non-finite angles")
    mean = ups.mean(axis=0)
    mean /= np.linalg.norm(mean)
    angles = np.degrees(np.arccos(np.clip(ups @ mean, -1.0, 1.0)))
    spread = float(np.sqrt(np.mean(angles**2)))
    if spread > MAX_SPREAD_DEG:
        raise LevelError(
            f"{step}: the readings varied by {spread:.2f} deg RMS (limit {MAX_SPREAD_DEG}); the "
            "robot or the floor moved while reading: keep it still and repeat this pose"
        )
    return PoseReading(step, mean, len(samples), spread)


@dataclass(frozen=True)
class LevelResult:
    mount: MountConfig  # the new [inclinometer.mount]
    r_bd: FloatArray  # device axes in {B}
    floor_roll_deg: float  # the floor's slope at the spot, in {B} at the first pose
    floor_pitch_deg: float
    old_level_reading_deg: tuple[float, float]  # what the old config read on level ground
    yaw_source: str  # "nose-up" (measured) or "config" (kept)
    handedness_checked: bool
    nose_up_deg: float | None
    left_up_deg: float | None
    axis_change_deg: float  # angle between the old and the new device axes
    notes: tuple[str, ...]


def _unit(v: FloatArray) -> FloatArray:
    out: FloatArray = v / np.linalg.norm(v)
    return out


def min_rotation(a: FloatArray, b: FloatArray) -> FloatArray:
    """The smallest rotation taking unit vector a to unit vector b (Rodrigues)."""
    axis = np.cross(a, b)
    s, c = float(np.linalg.norm(axis)), float(a @ b)
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        # opposite vectors: a half turn about any axis perpendicular to a
        perp = _unit(np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0]))
        out: FloatArray = 2.0 * np.outer(perp, perp) - np.eye(3)
        return out
    k = axis / s
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    out = np.eye(3) + s * kx + (1 - c) * (kx @ kx)
    return out


def mount_angles(r_bd: FloatArray) -> tuple[float, float, float]:
    """(roll, pitch, yaw) in degrees with rotation(roll, pitch, yaw) == r_bd."""
    roll, pitch = roll_pitch_from_rotation(r_bd)
    yaw = math.atan2(float(r_bd[1, 0]), float(r_bd[0, 0]))
    return math.degrees(roll), math.degrees(pitch), math.degrees(yaw)


def _r_bd(cfg: MountConfig) -> FloatArray:
    return rotation(
        math.radians(cfg.roll_deg), math.radians(cfg.pitch_deg), math.radians(cfg.yaw_deg)
    )


def _tilt_axis(step: str, base: FloatArray, tilted: FloatArray) -> tuple[FloatArray, float]:
    """Unit rotation axis (in D) and angle (deg) taking the base up vector to the tilted one."""
    angle = math.degrees(math.acos(min(1.0, max(-1.0, float(base @ tilted)))))
    if angle < MIN_TILT_DEG:
        raise LevelError(
            f"{step}: the robot tilted only {angle:.2f} deg from the level pose (need "
            f"{MIN_TILT_DEG}); use a thicker block (about 5 cm under a 0.7 m track gives 4 deg)"
        )
    return _unit(np.cross(base, tilted)), angle


def _angle_deg(a: FloatArray, b: FloatArray) -> float:
    return math.degrees(math.acos(min(1.0, max(-1.0, float(_unit(a) @ _unit(b))))))


def calibrate_level(
    readings: dict[str, PoseReading],
    configured: MountConfig,
    *,
    allow_axis_change: bool = False,
) -> LevelResult:
    """The mount from the poses in ``readings`` (keys from STEPS; level and turned required)."""
    for need in ("level", "turned"):
        if need not in readings:
            raise LevelError(f"the {need!r} pose is required")
    u1, u2 = readings["level"].up_d, readings["turned"].up_d
    turn_sum = u1 + u2
    if np.linalg.norm(turn_sum) < 1e-6:
        raise LevelError("the level and turned readings point opposite ways; check the device")
    z_d = _unit(turn_sum)  # body Z in D
    notes: list[str] = []
    r_bd_old = _r_bd(configured)
    nose = readings.get("nose-up")
    left = readings.get("left-up")
    nose_deg = left_deg = None
    handed = False
    if nose is not None:
        y_axis, nose_deg = _tilt_axis("nose-up", u1, nose.up_d)  # nose up: rotation about +Y_b
        y_d = _unit(y_axis - (y_axis @ z_d) * z_d)
        off = _angle_deg(y_axis, y_d)
        if off > MAX_AXIS_ERROR_DEG:
            raise LevelError(
                f"nose-up: the tilt was {off:.1f} deg away from a pure pitch; raise the FRONT of "
                "both tracks evenly (a board across the robot's width), on the same spot"
            )
        x_d = np.cross(y_d, z_d)
        r_db = np.column_stack([x_d, y_d, z_d])  # body axes in D
        r_bd = r_db.T
        yaw_source = "nose-up"
        if left is not None:
            x_axis, left_deg = _tilt_axis("left-up", u1, left.up_d)
            x_meas = -x_axis  # left side up: rotation about +X_b takes up towards +Y_b
            if float(x_meas @ x_d) < -math.cos(math.radians(MAX_AXIS_ERROR_DEG)):
                raise LevelError(
                    "left-up: the roll axis is mirrored relative to pitch: the device's axes "
                    "form a left-handed frame (one of its angles has the wrong sign). Check "
                    "[inclinometer] protocol and the device's own axis settings; a mount "
                    "rotation cannot fix this"
                )
            err = _angle_deg(x_meas, x_d)
            if err > MAX_AXIS_ERROR_DEG:
                raise LevelError(
                    f"left-up: the roll axis is {err:.1f} deg from the one nose-up implies; "
                    "raise the LEFT track only (seen from behind), on the same spot"
                )
            handed = True
        else:
            notes.append("no left-up pose: a mirrored roll axis would not be detected")
    else:
        # keep the configured heading: the smallest change that puts body Z where it is measured
        r_db_old = r_bd_old.T
        r_db = min_rotation(r_db_old @ np.array([0.0, 0.0, 1.0]), z_d) @ r_db_old
        r_bd = r_db.T
        yaw_source = "config"
        notes.append(
            "no nose-up pose: the mount yaw is kept from the config and a reversed or swapped "
            "axis would not be detected"
        )
    change = _rotation_angle_deg(r_bd @ r_bd_old.T)
    if change > MAX_AXIS_CHANGE_DEG and not allow_axis_change:
        dx = r_bd[:, 0]  # the device's forward axis in {B}
        raise LevelError(
            f"the device's axes differ by {change:.0f} deg from [inclinometer.mount] "
            f"(its X axis points ({dx[0]:+.2f}, {dx[1]:+.2f}, {dx[2]:+.2f}) in {{B}}: X forward, "
            "Y left, Z up). If the device really is mounted that way re-run with "
            "--allow-axis-change; otherwise check which end of the robot was raised"
        )
    roll, pitch, yaw = mount_angles(r_bd)
    new = MountConfig(roll_deg=round(roll, 4), pitch_deg=round(pitch, 4), yaw_deg=round(yaw, 4))
    up_b = r_bd @ u1
    floor_roll, floor_pitch = _attitude_of_up(up_b)
    # what a truly level body reads through the old config
    old_roll, old_pitch = Mount(configured).to_body(_device_reading_for(r_bd, 0.0, 0.0))
    if math.hypot(floor_roll, floor_pitch) > 5.0:
        notes.append(
            f"the floor slopes {math.hypot(floor_roll, floor_pitch):.1f} deg here: an imprecise "
            "180 deg turn matters more on a slope; a flatter spot gives a better result"
        )
    return LevelResult(
        mount=new,
        r_bd=r_bd,
        floor_roll_deg=floor_roll,
        floor_pitch_deg=floor_pitch,
        old_level_reading_deg=(math.degrees(old_roll), math.degrees(old_pitch)),
        yaw_source=yaw_source,
        handedness_checked=handed,
        nose_up_deg=nose_deg,
        left_up_deg=left_deg,
        axis_change_deg=change,
        notes=tuple(notes),
    )


def _rotation_angle_deg(r: FloatArray) -> float:
    return math.degrees(math.acos(min(1.0, max(-1.0, (float(np.trace(r)) - 1.0) / 2.0))))


def _attitude_of_up(up_b: FloatArray) -> tuple[float, float]:
    """(roll, pitch) in degrees of a body whose world-up vector, in {B}, is up_b."""
    # rotation(roll, pitch)[2, :] = (-sin p, sin r cos p, cos r cos p)
    pitch = -math.asin(max(-1.0, min(1.0, float(up_b[0]))))
    roll = math.atan2(float(up_b[1]), float(up_b[2]))
    return math.degrees(roll), math.degrees(pitch)


def _device_reading_for(r_bd: FloatArray, roll_rad: float, pitch_rad: float) -> DeviceAttitude:
    """The device reading of a body at (roll, pitch), yaw 0, for a device mounted at r_bd."""
    r_wd = rotation(roll_rad, pitch_rad, 0.0) @ r_bd
    roll_d, pitch_d = roll_pitch_from_rotation(r_wd)
    yaw_d = math.atan2(float(r_wd[1, 0]), float(r_wd[0, 0]))
    return DeviceAttitude(roll_d, -pitch_d, -yaw_d)
