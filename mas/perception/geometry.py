"""The sensor head's geometry: camera intrinsics with OpenCV distortion, the laser plane, and the
camera's pose in the base frame {B}. One model, used by triangulation on the MAS and by the
laser-image renderer in the simulator, so the two cannot drift apart.

Frames (DESIGN.md §3):
- {B}: X_b forward, Y_b left, Z_b up; origin on the ground plane under the CG.
- {C} (the paper's camera frame): X_c along the optical axis, Y_c left, Z_c up.
  OpenCV's camera frame (x right, y down, z forward) maps to {C} as (z, -x, -y).
- Pixels: ``col`` counts from the left, ``row`` from the top, both at pixel centres (row 0 is the
  first image row). The paper's image coordinates are u1 = c_x - col, u2 = c_y - row.

The distortion model is OpenCV's (k1, k2, p1, p2, k3) implemented in numpy, so the core stays
free of cv2; tests check it against cv2.projectPoints / cv2.undistortPoints.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

# {C} <- OpenCV camera frame: p_C = CV_TO_C @ p_cv
CV_TO_C = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


@dataclass(frozen=True)
class CameraIntrinsics:
    width_px: int = field(default=320, metadata={"gt": 0, "le": 8192})
    height_px: int = field(default=240, metadata={"gt": 0, "le": 8192})
    fx_px: float = field(default=300.0, metadata={"gt": 0})
    fy_px: float = field(default=300.0, metadata={"gt": 0})
    cx_px: float = field(
        default=159.5, metadata={"help": "principal point column (pixel centres from 0)"}
    )
    cy_px: float = field(
        default=119.5, metadata={"help": "principal point row (pixel centres from 0)"}
    )
    distortion: tuple[float, float, float, float, float] = field(
        default=(0.0, 0.0, 0.0, 0.0, 0.0), metadata={"help": "OpenCV k1, k2, p1, p2, k3"}
    )

    def matrix(self) -> FloatArray:
        return np.array(
            [[self.fx_px, 0.0, self.cx_px], [0.0, self.fy_px, self.cy_px], [0.0, 0.0, 1.0]]
        )

    def scaled(self, width_px: int, height_px: int) -> CameraIntrinsics:
        """The same lens at another resolution (for 640x480 runs of the 320x240 calibration)."""
        sx, sy = width_px / self.width_px, height_px / self.height_px
        return CameraIntrinsics(
            width_px,
            height_px,
            self.fx_px * sx,
            self.fy_px * sy,
            (self.cx_px + 0.5) * sx - 0.5,
            (self.cy_px + 0.5) * sy - 0.5,
            self.distortion,
        )

    # --- OpenCV's distortion model on normalised coordinates (x right, y down) ---

    def distort(self, x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
        k1, k2, p1, p2, k3 = self.distortion
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
        yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        return xd, yd

    def undistort(
        self, xd: FloatArray, yd: FloatArray, iterations: int = 20
    ) -> tuple[FloatArray, FloatArray]:
        """Invert distort() by fixed-point iteration (OpenCV's undistortPoints method)."""
        if not any(self.distortion):
            return xd, yd
        k1, k2, p1, p2, k3 = self.distortion
        x, y = xd.copy(), yd.copy()
        for _ in range(iterations):
            r2 = x * x + y * y
            radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
            dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
            dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
            x = (xd - dx) / radial
            y = (yd - dy) / radial
        return x, y


@dataclass(frozen=True)
class LaserPlane:
    """The laser sheet in {C}: points p with normal . p = offset_m (normal is a unit vector)."""

    normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    offset_m: float = 0.0

    def __post_init__(self) -> None:
        n = math.sqrt(sum(c * c for c in self.normal))
        if not math.isfinite(n) or n < 1e-9:
            raise ValueError(
                "normal: the laser plane normal must be a non-zero vector; check the calibration"
            )


@dataclass(frozen=True)
class Extrinsics:
    """Camera pose in {B}: p_B = rotation @ p_C + translation_m."""

    rotation: tuple[
        tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]
    ] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    translation_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @staticmethod
    def from_paper(theta_bc_rad: float, l_bc_m: float, h_bc_m: float) -> Extrinsics:
        """Eq 6: a rotation theta_bc about Y_b (positive tilts the optical axis down) and (l_bc, 0, h_bc)."""
        c, s = math.cos(theta_bc_rad), math.sin(theta_bc_rad)
        return Extrinsics(((c, 0.0, s), (0.0, 1.0, 0.0), (-s, 0.0, c)), (l_bc_m, 0.0, h_bc_m))

    def r(self) -> FloatArray:
        return np.array(self.rotation, dtype=np.float64)

    def t(self) -> FloatArray:
        return np.array(self.translation_m, dtype=np.float64)


@dataclass(frozen=True)
class SensorHead:
    """Camera, laser and mount together: pixels <-> points in {B}."""

    intrinsics: CameraIntrinsics
    extrinsics: Extrinsics
    laser: LaserPlane

    def rays_c(self, cols: FloatArray, rows: FloatArray) -> FloatArray:
        """Direction (not normalised, X_c component 1) of the camera ray through each pixel, in {C}."""
        k = self.intrinsics
        xd = (np.asarray(cols, dtype=np.float64) - k.cx_px) / k.fx_px
        yd = (np.asarray(rows, dtype=np.float64) - k.cy_px) / k.fy_px
        x, y = k.undistort(xd, yd)
        return np.stack([np.ones_like(x), -x, -y], axis=-1)

    def triangulate_c(self, cols: FloatArray, rows: FloatArray) -> FloatArray:
        """Ray-plane intersection in {C}; NaN where the ray is parallel to or behind the laser plane."""
        d = self.rays_c(cols, rows)
        n = np.asarray(self.laser.normal, dtype=np.float64)
        denom = d @ n
        with np.errstate(divide="ignore", invalid="ignore"):
            t = self.laser.offset_m / denom
        t = np.where((np.abs(denom) > 1e-12) & (t > 0), t, np.nan)
        return d * t[..., None]

    def triangulate(self, cols: FloatArray, rows: FloatArray) -> FloatArray:
        """3-D points in {B} (shape (..., 3)) for laser pixels; NaN rows where there is no intersection."""
        p_c = self.triangulate_c(cols, rows)
        return p_c @ self.extrinsics.r().T + self.extrinsics.t()

    def to_camera(self, points_b: FloatArray) -> FloatArray:
        """Points in {B} expressed in {C}."""
        return (np.asarray(points_b, dtype=np.float64) - self.extrinsics.t()) @ self.extrinsics.r()

    def project(self, points_b: FloatArray) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
        """Pixel (col, row) of points in {B}, and whether each lies in front of the camera and in the image."""
        p_c = self.to_camera(points_b)
        k = self.intrinsics
        front = p_c[..., 0] > 1e-6
        with np.errstate(divide="ignore", invalid="ignore"):
            x = -p_c[..., 1] / p_c[..., 0]
            y = -p_c[..., 2] / p_c[..., 0]
        xd, yd = k.distort(x, y)
        cols = k.fx_px * xd + k.cx_px
        rows = k.fy_px * yd + k.cy_px
        inside = (
            front
            & (cols > -0.5)
            & (cols < k.width_px - 0.5)
            & (rows > -0.5)
            & (rows < k.height_px - 0.5)
        )
        return cols, rows, inside

    def laser_plane_b(self) -> tuple[FloatArray, float]:
        """The laser plane in {B}: (unit normal, offset) with normal . p_B = offset."""
        n_c = np.asarray(self.laser.normal, dtype=np.float64)
        n_c = n_c / np.linalg.norm(n_c)
        d_c = self.laser.offset_m / float(np.linalg.norm(np.asarray(self.laser.normal)))
        n_b = self.extrinsics.r() @ n_c
        return n_b, float(d_c + n_b @ self.extrinsics.t())


def laser_plane_through(
    origin_b: FloatArray, ground_hit_x_m: float, extrinsics: Extrinsics
) -> LaserPlane:
    """A horizontal-fan laser at ``origin_b`` in {B}, tilted to hit flat ground at x = ground_hit_x_m,
    expressed in {C}. The fan spans Y_b, so the plane contains Y_b and the ray to the hit point."""
    o = np.asarray(origin_b, dtype=np.float64)
    along = np.array([ground_hit_x_m, 0.0, 0.0]) - o
    n_b = np.cross(np.array([0.0, 1.0, 0.0]), along)
    n_b = n_b / np.linalg.norm(n_b)
    r, t = extrinsics.r(), extrinsics.t()
    n_c = r.T @ n_b
    d_c = float(n_b @ o - n_b @ t)
    return LaserPlane((float(n_c[0]), float(n_c[1]), float(n_c[2])), d_c)


# The default head: camera 0.55 m up and 0.25 m forward of the CG, looking 34 deg down; laser
# 0.25 m up, aimed at 1.05 m ahead on flat ground (beyond D_tr = 0.68 m, as the paper requires).
DEFAULT_CAMERA_PITCH_DEG = 34.0
DEFAULT_CAMERA_POSITION_M = (0.25, 0.0, 0.55)
DEFAULT_LASER_ORIGIN_M = (0.30, 0.0, 0.25)
DEFAULT_LASER_GROUND_HIT_M = 1.05


def default_sensor_head(width_px: int = 320, height_px: int = 240) -> SensorHead:
    intr = (
        CameraIntrinsics().scaled(width_px, height_px)
        if (width_px, height_px) != (320, 240)
        else CameraIntrinsics()
    )
    ext = Extrinsics.from_paper(
        math.radians(DEFAULT_CAMERA_PITCH_DEG),
        DEFAULT_CAMERA_POSITION_M[0],
        DEFAULT_CAMERA_POSITION_M[2],
    )
    laser = laser_plane_through(np.array(DEFAULT_LASER_ORIGIN_M), DEFAULT_LASER_GROUND_HIT_M, ext)
    return SensorHead(intr, ext, laser)
