"""Differential-drive kinematics of the tracks and the acceleration limiter on (v, omega). Pure.

Signs follow vehicle/__init__.py: v positive forward, omega positive for a left turn (CCW seen
from above). A left turn slows the left track: v_left = v - omega*W/2, v_right = v + omega*W/2.

Motor side: a track's speed becomes sprocket revolutions (radius r) times the gear ratio (motor
revolutions per sprocket revolution), times the channel's direction (+1 when a positive motor
RPM drives that track forward; a mirrored motor on the other side usually needs -1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


def track_speeds(v_mps: float, omega_rad_s: float, track_width_m: float) -> tuple[float, float]:
    """(v, omega) -> (left, right) track speeds in m/s."""
    half = omega_rad_s * track_width_m / 2.0
    return v_mps - half, v_mps + half


def twist_from_tracks(
    left_mps: float, right_mps: float, track_width_m: float
) -> tuple[float, float]:
    """(left, right) track speeds -> (v in m/s, omega in rad/s); the inverse of track_speeds."""
    return (left_mps + right_mps) / 2.0, (right_mps - left_mps) / track_width_m


@dataclass(frozen=True)
class MotorCommand:
    """Motor shaft speeds for the left and right track, signed for each motor's direction."""

    left_rpm: float
    right_rpm: float
    saturated: bool = False  # True when both were scaled down to fit max_rpm


@dataclass(frozen=True)
class DriveGeometry:
    """Tracks, sprockets, gearbox and motor limits."""

    track_width_m: float = 0.48
    sprocket_radius_m: float = 0.08
    gear_ratio: float = 20.0
    max_rpm: float = 3000.0
    left_direction: int = 1
    right_direction: int = 1

    def __post_init__(self) -> None:
        for name in ("track_width_m", "sprocket_radius_m", "gear_ratio", "max_rpm"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name}: expected a positive finite number, got {value!r}")
        for name in ("left_direction", "right_direction"):
            if getattr(self, name) not in (1, -1):
                raise ValueError(f"{name}: expected 1 or -1, got {getattr(self, name)!r}")

    @property
    def rpm_per_mps(self) -> float:
        """Motor RPM for 1 m/s of track speed."""
        return 60.0 * self.gear_ratio / (2.0 * math.pi * self.sprocket_radius_m)

    @property
    def max_track_speed_mps(self) -> float:
        return self.max_rpm / self.rpm_per_mps

    def track_to_rpm(self, left_mps: float, right_mps: float) -> MotorCommand:
        """Track speeds -> motor RPM. Beyond max_rpm both scale by the same factor, which keeps
        the path's curvature (clipping each alone would change the turn radius)."""
        left = left_mps * self.rpm_per_mps
        right = right_mps * self.rpm_per_mps
        if not (math.isfinite(left) and math.isfinite(right)):
            return MotorCommand(0.0, 0.0, saturated=True)  # stop when in doubt
        peak = max(abs(left), abs(right))
        saturated = peak > self.max_rpm
        if saturated:
            scale = self.max_rpm / peak
            left, right = left * scale, right * scale
        return MotorCommand(
            self.left_direction * left + 0.0, self.right_direction * right + 0.0, saturated
        )

    def rpm_to_track(self, left_rpm: float, right_rpm: float) -> tuple[float, float]:
        """Motor RPM (as commanded or read back) -> track speeds in m/s."""
        return (
            self.left_direction * left_rpm / self.rpm_per_mps,
            self.right_direction * right_rpm / self.rpm_per_mps,
        )

    def motor_command(self, v_mps: float, omega_rad_s: float) -> MotorCommand:
        """(v, omega) -> motor RPM for both tracks."""
        return self.track_to_rpm(*track_speeds(v_mps, omega_rad_s, self.track_width_m))

    def twist(self, left_rpm: float, right_rpm: float) -> tuple[float, float]:
        """Motor RPM read back (``?S``) -> measured (v in m/s, omega in rad/s)."""
        return twist_from_tracks(*self.rpm_to_track(left_rpm, right_rpm), self.track_width_m)

    def ramp_rpm_per_s(self, accel_mps2: float) -> float:
        """A track acceleration in m/s^2 as a motor ramp rate in RPM/s (for ^MAC / ^MDEC)."""
        return accel_mps2 * self.rpm_per_mps


class TwistLimiter:
    """Limits how fast (v, omega) may change: the MAS applies the last valid command through it.

    v rises at most ``accel_mps2`` and falls (towards zero) at most ``decel_mps2`` per second;
    the caller may pass a gentler deceleration for one step (a pitch-safe stop downhill).
    A reversal first brakes to zero and only then accelerates the other way, so braking never
    borrows the acceleration limit. omega changes at most ``omega_accel_rad_s2`` (None: no limit).
    Non-finite targets mean "stop": they are treated as zero.
    """

    def __init__(
        self,
        accel_mps2: float,
        decel_mps2: float | None = None,
        omega_accel_rad_s2: float | None = None,
    ) -> None:
        decel = accel_mps2 if decel_mps2 is None else decel_mps2
        for name, value in (("accel_mps2", accel_mps2), ("decel_mps2", decel)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name}: expected a positive finite number, got {value!r}")
        if omega_accel_rad_s2 is not None and not (
            math.isfinite(omega_accel_rad_s2) and omega_accel_rad_s2 > 0
        ):
            raise ValueError(f"omega_accel_rad_s2: expected positive, got {omega_accel_rad_s2!r}")
        self.accel_mps2 = accel_mps2
        self.decel_mps2 = decel
        self.omega_accel_rad_s2 = omega_accel_rad_s2
        self.v_mps = 0.0
        self.omega_rad_s = 0.0

    def reset(self, v_mps: float = 0.0, omega_rad_s: float = 0.0) -> None:
        """Start from a known state (after a stop, or from the measured speed)."""
        self.v_mps = v_mps if math.isfinite(v_mps) else 0.0
        self.omega_rad_s = omega_rad_s if math.isfinite(omega_rad_s) else 0.0

    def step(
        self,
        v_target_mps: float,
        omega_target_rad_s: float,
        dt_s: float,
        decel_mps2: float | None = None,
    ) -> tuple[float, float]:
        """Move towards the target for one step of ``dt_s`` and return the limited (v, omega)."""
        if not (math.isfinite(dt_s) and dt_s > 0):
            return self.v_mps, self.omega_rad_s
        v_t = v_target_mps if math.isfinite(v_target_mps) else 0.0
        w_t = omega_target_rad_s if math.isfinite(omega_target_rad_s) else 0.0
        decel = self.decel_mps2
        if decel_mps2 is not None and math.isfinite(decel_mps2) and decel_mps2 > 0:
            decel = decel_mps2
        v = self.v_mps
        if v != 0.0 and (v_t * v < 0.0 or abs(v_t) < abs(v)):
            # Braking: towards the target if it has the same sign, otherwise to zero first.
            goal = v_t if v_t * v > 0.0 else 0.0
            v = _towards(v, goal, decel * dt_s)
        else:
            v = _towards(v, v_t, self.accel_mps2 * dt_s)
        w = w_t
        if self.omega_accel_rad_s2 is not None:
            w = _towards(self.omega_rad_s, w_t, self.omega_accel_rad_s2 * dt_s)
        self.v_mps, self.omega_rad_s = v, w
        return v, w


def _towards(value: float, goal: float, max_step: float) -> float:
    if abs(goal - value) <= max_step:
        return goal
    return value + math.copysign(max_step, goal - value)
