"""Inclinometer error under acceleration, and its compensation (DESIGN.md §3).

An accelerometer-referenced inclinometer measures the direction of the specific force
f = a_B + g Z_u (body frame), not of Z_u itself. For a tracked vehicle a_B = (a, v*omega, 0):
longitudinal acceleration along X_b and centripetal acceleration along Y_b (left when turning
left forward). Braking at a_c = 1.5 m/s^2 reads about 8.7 deg too far nose-down; v*omega =
1.35 m/s^2 reads about 7.8 deg too far left-side-up. Gyro stabilisation filters this with a time
constant; callers filter a and v*omega with the same constant before compensating.
"""

from __future__ import annotations

import math

from vehicle.params import G


def apparent_attitude(
    roll_rad: float, pitch_rad: float, a_mps2: float, vw_mps2: float
) -> tuple[float, float]:
    """What an unfiltered accelerometer inclinometer reads at the true attitude under acceleration."""
    cp = math.cos(pitch_rad)
    fx = -G * math.sin(pitch_rad) + a_mps2
    fy = G * math.sin(roll_rad) * cp + vw_mps2
    fz = G * math.cos(roll_rad) * cp
    n = math.sqrt(fx * fx + fy * fy + fz * fz)
    return math.atan2(fy, fz), -math.asin(max(-1.0, min(1.0, fx / n)))


def compensate_attitude(
    roll_rad: float, pitch_rad: float, a_mps2: float, vw_mps2: float
) -> tuple[float, float]:
    """The true (roll, pitch) from a reading taken under acceleration: the exact inverse of
    :func:`apparent_attitude`.

    The reading gives the unit direction u of f; f = lam * u with |f - a_B| = g fixes lam > 0
    (the larger root of lam^2 - 2 lam (u . a_B) + |a_B|^2 - g^2 = 0), then Z_u = (f - a_B) / g.
    If no such lam exists (|a_B| > g with u pointing away) the reading is returned unchanged.
    """
    cp = math.cos(pitch_rad)
    ux, uy, uz = -math.sin(pitch_rad), math.sin(roll_rad) * cp, math.cos(roll_rad) * cp
    ua = ux * a_mps2 + uy * vw_mps2
    disc = ua * ua - (a_mps2 * a_mps2 + vw_mps2 * vw_mps2) + G * G
    if disc < 0.0:
        return roll_rad, pitch_rad
    lam = ua + math.sqrt(disc)
    kx = (lam * ux - a_mps2) / G
    ky = (lam * uy - vw_mps2) / G
    kz = lam * uz / G
    return math.atan2(ky, kz), -math.asin(max(-1.0, min(1.0, kx)))
