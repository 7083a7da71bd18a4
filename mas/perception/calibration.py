"""Calibration maths without OpenCV: laser-plane fitting and the geometry of calibration scenes.

The laser sheet is a plane n . p = d in {C}. Points on it come from laser-line pixels whose
rays meet a surface of known position:

- a flat floor at a known height in {B} (the camera pose in {B} must be configured), or
- a board perpendicular to the optical axis at a known distance along X_c.

One floor height only fixes a line of the sheet (any rotation about that line fits as well),
so the floor method needs either two or more heights or the laser emitter's position, which
then constrains the plane to pass through it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mas.perception.geometry import CameraIntrinsics, Extrinsics, LaserPlane, SensorHead
from mas.perception.laser_line import LaserLine

FloatArray = NDArray[np.float64]

MIN_SPREAD_M = 0.01  # the points must span at least this much across the line they lie on


class CalibrationError(ValueError):
    """The data cannot determine the quantity; the message says what to add or change."""


@dataclass(frozen=True)
class PlaneFit:
    plane: LaserPlane  # unit normal, offset in metres, in the frame of the points
    residuals_m: FloatArray  # signed distance of every used point to the plane
    used: int
    rejected: int  # outliers dropped before the final fit

    @property
    def rms_mm(self) -> float:
        return float(np.sqrt(np.mean(self.residuals_m**2)) * 1e3)

    @property
    def max_mm(self) -> float:
        return float(np.max(np.abs(self.residuals_m)) * 1e3)


def fit_plane(
    points: FloatArray,
    *,
    through: FloatArray | None = None,
    outlier_mm: float = 3.0,
) -> PlaneFit:
    """Least-squares plane (total least squares via SVD) through ``points`` (N, 3).

    With ``through`` the plane is constrained to contain that point. Points farther than
    max(3 rms, ``outlier_mm``) from a first fit are dropped once and the plane refitted.
    Raises CalibrationError when the points do not determine a plane.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)]
    need = 2 if through is not None else 3
    if pts.shape[0] < max(need, 10):
        raise CalibrationError(f"only {pts.shape[0]} laser points; at least 10 are needed")
    plane, resid = _svd_plane(pts, through)
    keep = np.abs(resid) <= max(3.0 * float(np.sqrt(np.mean(resid**2))), outlier_mm * 1e-3)
    rejected = int(pts.shape[0] - keep.sum())
    if rejected and keep.sum() >= max(need, 10):
        plane, resid = _svd_plane(pts[keep], through)
    else:
        rejected = 0
    return PlaneFit(plane, resid, int(pts.shape[0] - rejected), rejected)


def _svd_plane(pts: FloatArray, through: FloatArray | None) -> tuple[LaserPlane, FloatArray]:
    origin = pts.mean(axis=0) if through is None else np.asarray(through, dtype=np.float64)
    centred = pts - origin
    _, s, vt = np.linalg.svd(centred, full_matrices=False)
    if through is None:
        # a plane needs spread in two directions: the second singular value measures the
        # spread across the dominant direction (points on one line leave it ~0)
        spread = s[1] / math.sqrt(pts.shape[0])
        if spread < MIN_SPREAD_M / 3.0:
            raise CalibrationError(
                "the laser points lie on (nearly) one line, which fits infinitely many planes; "
                "add views at other floor heights or board distances, or give the laser origin"
            )
    else:
        spread = s[0] / math.sqrt(pts.shape[0])
        if spread < MIN_SPREAD_M:
            raise CalibrationError("the laser points are too close together to fit a plane")
    normal = vt[-1]
    if normal[2] < 0 or (normal[2] == 0 and normal[0] < 0):
        normal = -normal  # a stable sign: +Z_c (or +X_c) side positive
    offset = float(normal @ origin)
    resid = pts @ normal - offset
    plane = LaserPlane((float(normal[0]), float(normal[1]), float(normal[2])), offset)
    return plane, resid


def floor_points_c(
    head: SensorHead, cols: FloatArray, rows: FloatArray, floor_z_m: float
) -> FloatArray:
    """Where the pixels' rays meet the plane z_b = floor_z_m, expressed in {C} (NaN: no hit)."""
    d_c = head.rays_c(cols, rows)
    r, t = head.extrinsics.r(), head.extrinsics.t()
    d_b = d_c @ r.T  # ray directions in {B}; the camera centre is t
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (floor_z_m - t[2]) / d_b[:, 2]
    s = np.where(np.isfinite(s) & (s > 0), s, np.nan)
    out: FloatArray = d_c * s[:, None]
    return out


def board_points_c(
    intrinsics: CameraIntrinsics, cols: FloatArray, rows: FloatArray, distance_m: float
) -> FloatArray:
    """Where the pixels' rays meet a board perpendicular to the optical axis at x_c = distance."""
    head = SensorHead(intrinsics, Extrinsics(), LaserPlane())
    out: FloatArray = head.rays_c(cols, rows) * distance_m  # rays have X_c component 1
    return out


def normal_angle_deg(a: LaserPlane, b: LaserPlane) -> float:
    """Angle between two planes' normals (orientation-free), degrees."""
    na = np.asarray(a.normal, dtype=np.float64)
    nb = np.asarray(b.normal, dtype=np.float64)
    c = abs(float(na @ nb)) / (float(np.linalg.norm(na)) * float(np.linalg.norm(nb)))
    return math.degrees(math.acos(min(1.0, c)))


def offset_change_mm(a: LaserPlane, b: LaserPlane) -> float:
    """Difference of the planes' distances from the camera centre along their normals, mm."""
    return abs(_distance(a) - _distance(b)) * 1e3


def _distance(p: LaserPlane) -> float:
    return abs(p.offset_m) / float(np.linalg.norm(np.asarray(p.normal, dtype=np.float64)))


def sheet_angle_to_z_c_deg(plane: LaserPlane) -> float:
    """The angle between the sheet and the camera's Z_c axis (the paper's theta_lp), degrees."""
    n = np.asarray(plane.normal, dtype=np.float64)
    n = n / np.linalg.norm(n)
    return math.degrees(math.acos(min(1.0, abs(float(n[2])))))


def ground_hit_m(head: SensorHead) -> float | None:
    """How far ahead (x_b at y_b = 0) the sheet meets flat ground z_b = 0, or None if never."""
    n_b, d_b = head.laser_plane_b()
    if abs(n_b[0]) < 1e-9:
        return None
    x = d_b / n_b[0]
    return float(x) if x > 0 else None


@dataclass(frozen=True)
class ViewPoints:
    """The laser points one calibration image contributed."""

    name: str
    points_c: FloatArray  # (N, 3) in {C}
    columns: int  # image columns with a line


@dataclass(frozen=True)
class LaserPlaneCalibration:
    fit: PlaneFit
    views: list[ViewPoints]
    per_view_rms_mm: list[float]

    @property
    def plane(self) -> LaserPlane:
        return self.fit.plane


MIN_COLUMNS = 20  # per image: fewer line columns means the laser or exposure is wrong


def _view(name: str, line: LaserLine, points_c: FloatArray) -> ViewPoints:
    ok = np.isfinite(points_c).all(axis=1)
    if int(ok.sum()) < MIN_COLUMNS:
        raise CalibrationError(
            f"{name}: the laser line was found in only {int(ok.sum())} columns (need "
            f"{MIN_COLUMNS}); check that the laser is on, in view, and not over-exposed "
            "(try `mas laser-line IMAGE --overlay OUT.png`)"
        )
    return ViewPoints(name, points_c[ok], int(line.valid.sum()))


def laser_plane_from_floor(
    head: SensorHead,
    views: Sequence[tuple[str, LaserLine, float]],
    laser_origin_b: FloatArray | None = None,
) -> LaserPlaneCalibration:
    """Fit the sheet to lines on flat floors: (name, line, floor height z_b in m) per image.

    The camera pose in ``head`` must be right: the floor points are computed in {B}.
    """
    heights = {round(h, 6) for _, _, h in views}
    if laser_origin_b is None and len(heights) < 2:
        raise CalibrationError(
            "a flat floor at one height fixes only a line of the laser plane; give the "
            "emitter position (--laser-origin-m X,Y,Z in {B}, from a tape measure) or images "
            "with the floor at two or more heights (--floor-heights-m)"
        )
    cols_all = np.arange(head.intrinsics.width_px, dtype=np.float64)
    obs = []
    for name, line, z in views:
        ok = line.valid
        pts = floor_points_c(head, cols_all[ok], line.rows[ok].astype(np.float64), z)
        obs.append(_view(name, line, pts))
    through = None if laser_origin_b is None else head.to_camera(np.asarray(laser_origin_b))
    return _fit_views(obs, through)


def laser_plane_from_board(
    intrinsics: CameraIntrinsics, views: Sequence[tuple[str, LaserLine, float]]
) -> LaserPlaneCalibration:
    """Fit the sheet to lines on a board perpendicular to the optical axis at known distances
    (name, line, distance along X_c in m) per image; needs two or more distances."""
    if len({round(d, 6) for _, _, d in views}) < 2:
        raise CalibrationError(
            "the board must be imaged at two or more distances: at one distance the line "
            "fixes only a line of the laser plane"
        )
    cols_all = np.arange(intrinsics.width_px, dtype=np.float64)
    obs = []
    for name, line, d in views:
        if d <= 0:
            raise CalibrationError(f"{name}: the board distance must be positive, got {d}")
        ok = line.valid
        pts = board_points_c(intrinsics, cols_all[ok], line.rows[ok].astype(np.float64), d)
        obs.append(_view(name, line, pts))
    return _fit_views(obs, None)


def _fit_views(obs: list[ViewPoints], through: FloatArray | None) -> LaserPlaneCalibration:
    fit = fit_plane(np.concatenate([v.points_c for v in obs]), through=through)
    n = np.asarray(fit.plane.normal)
    per_view = [
        float(np.sqrt(np.mean((v.points_c @ n - fit.plane.offset_m) ** 2)) * 1e3) for v in obs
    ]
    return LaserPlaneCalibration(fit, obs, per_view)
