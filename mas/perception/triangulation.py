"""Laser pixels to 3-D points in {B}, and the paper's eq 7-8 as the special case they are.

The general model (mas.perception.geometry) is a pinhole camera with OpenCV distortion, a
laser plane n . p = d in {C}, ray-plane intersection, then the camera pose (eq 6 or any
rotation). The paper's eq 7 assumes an undistorted camera with one focal length and a laser
sheet that contains Y_c; its parameters are

- u1 = c_x - col (along Y_c, left) and u2 = c_y - row (along Z_c, up): plain pixel offsets
  would mirror the scene;
- b', where the laser plane meets the Z_c axis, and theta_lp, the angle between the plane and
  Z_c, so the sheet is z_c = b' - x_c cot(theta_lp);
- eq 8 gives b' from the baseline b between the laser (on the Z_b axis through the camera)
  and the camera centre, and the camera tilt theta_bc.

:func:`paper_plane_parameters` recovers (theta_lp, b') from a plane and the tests show that
eq 7 and the general model agree to 1e-9 m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mas.perception.geometry import CameraIntrinsics, LaserPlane, SensorHead
from mas.perception.laser_line import LaserLine

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class LinePoints:
    """One frame's laser line in {B}, column by column (rows stay aligned with image columns)."""

    cols: FloatArray  # (W,) image column of each entry
    points_b: FloatArray  # (W, 3) x, y, z in {B}; NaN where the column has no line
    confidence: NDArray[np.float32]  # (W,) from the extractor; 0 where there is no point

    @property
    def valid(self) -> NDArray[np.bool_]:
        return ~np.isnan(self.points_b[:, 0])

    def finite_points(self) -> FloatArray:
        pts: FloatArray = self.points_b[self.valid]
        return pts


def triangulate_line(head: SensorHead, line: LaserLine) -> LinePoints:
    """Every detected column of ``line`` intersected with the laser plane, expressed in {B}."""
    width = head.intrinsics.width_px
    if line.columns != width:
        raise ValueError(
            f"the laser line has {line.columns} columns but the sensor head is calibrated for "
            f"{width}; build the head with SensorHeadConfig.head_for(width, height)"
        )
    cols = np.arange(width, dtype=np.float64)
    points = head.triangulate(cols, line.rows.astype(np.float64))
    confidence = np.where(np.isnan(points[:, 0]), 0.0, line.confidence).astype(np.float32)
    return LinePoints(cols, points, confidence)


def paper_image_coords(
    cols: FloatArray, rows: FloatArray, intrinsics: CameraIntrinsics
) -> tuple[FloatArray, FloatArray]:
    """The paper's (u1, u2): pixel offsets from the principal point along Y_c (left), Z_c (up)."""
    u1 = intrinsics.cx_px - np.asarray(cols, dtype=np.float64)
    u2 = intrinsics.cy_px - np.asarray(rows, dtype=np.float64)
    return u1, u2


def paper_plane_parameters(laser: LaserPlane) -> tuple[float, float]:
    """(theta_lp, b') of eq 7 for a laser sheet containing Y_c: z_c = b' - x_c cot(theta_lp)."""
    nx, ny, nz = (float(v) for v in laser.normal)
    norm = math.sqrt(nx * nx + ny * ny + nz * nz)
    nx, ny, nz, d = nx / norm, ny / norm, nz / norm, laser.offset_m / norm
    if abs(ny) > 1e-9:
        raise ValueError("eq 7 needs a laser sheet that contains Y_c (normal with no Y component)")
    if abs(nz) < 1e-12:
        raise ValueError("eq 7 is undefined for a sheet parallel to Z_c (theta_lp = 0)")
    if nz < 0:  # the same plane with the normal flipped: keep nz > 0 so theta_lp is in (0, pi)
        nx, nz, d = -nx, -nz, -d
    return math.atan2(nz, nx), d / nz


def paper_b_prime(b_m: float, theta_lp_rad: float, theta_bc_rad: float) -> float:
    """Eq 8: b' = b sin(theta_lp - theta_bc) / sin(theta_lp) (law of sines in triangle L C L')."""
    return b_m * math.sin(theta_lp_rad - theta_bc_rad) / math.sin(theta_lp_rad)


def paper_triangulate_c(
    u1: FloatArray, u2: FloatArray, f_px: float, theta_lp_rad: float, b_prime_m: float
) -> FloatArray:
    """Eq 7: [x_c y_c z_c] = b' / (f cot(theta_lp) + u2) [f u1 u2], shape (..., 3)."""
    u1 = np.asarray(u1, dtype=np.float64)
    u2 = np.asarray(u2, dtype=np.float64)
    scale = b_prime_m / (f_px / math.tan(theta_lp_rad) + u2)
    out: FloatArray = np.stack([np.full_like(u1, f_px), u1, u2], axis=-1) * scale[..., None]
    return out
