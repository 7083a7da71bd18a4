"""Rotations between the vehicle body {B} and a level frame, in the shared convention.

R_WB = Rz(yaw) @ Ry(pitch) @ Rx(roll): X-Y-Z fixed angles. With this R, positive pitch puts the
nose down (X_b's z component is -sin(pitch)) and positive roll lifts the left side (Y_b's z
component is sin(roll)cos(pitch)), matching eq 22-24.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def rotation(roll_rad: float, pitch_rad: float, yaw_rad: float = 0.0) -> FloatArray:
    """R_WB: columns are X_b, Y_b, Z_b expressed in the level (world) frame."""
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    out: FloatArray = rz @ ry @ rx
    return out


def roll_pitch_from_rotation(r: FloatArray) -> tuple[float, float]:
    """(roll, pitch) of a body rotation, independent of its yaw (inverse of :func:`rotation`)."""
    pitch = -math.asin(max(-1.0, min(1.0, float(r[2, 0]))))
    roll = math.atan2(float(r[2, 1]), float(r[2, 2]))
    return roll, pitch


def body_to_world(points_b: FloatArray, r_wb: FloatArray, origin_w: FloatArray) -> FloatArray:
    """Points (..., 3) in {B} to the world frame, for a body at ``origin_w`` with rotation ``r_wb``."""
    return np.asarray(points_b, dtype=np.float64) @ r_wb.T + origin_w


def world_to_body(points_w: FloatArray, r_wb: FloatArray, origin_w: FloatArray) -> FloatArray:
    return (np.asarray(points_w, dtype=np.float64) - origin_w) @ r_wb
