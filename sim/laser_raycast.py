"""Where the laser sheet lands on a heightmap, and which of those points the camera can see.

A fan of rays from the laser origin, spread across the sheet, is marched over the terrain; each
ray stops at its first crossing below the surface (refined linearly between march steps). A hit
is visible when the segment from the camera to it stays above the terrain. The renderer projects
the visible hits through the shared camera model; tests use them as ideal line points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sim.heightmap import Heightmap

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class LaserFan:
    """The emitter in {B}: origin, the sheet's central ray direction and its fan angle."""

    origin_b: tuple[float, float, float]
    central_dir_b: tuple[float, float, float]  # in the sheet; across-sheet spread is about Y_b
    fan_deg: float = 60.0
    rays: int = 161
    max_range_m: float = 4.0
    step_m: float = 0.02

    def directions_b(self) -> FloatArray:
        """Unit ray directions (rays, 3) in {B}, spread over the fan within the sheet."""
        c = np.asarray(self.central_dir_b, dtype=np.float64)
        c = c / np.linalg.norm(c)
        across = np.array([0.0, 1.0, 0.0]) - c * c[1]  # Y_b made orthogonal to the central ray
        across = across / np.linalg.norm(across)
        half = math.radians(self.fan_deg) / 2.0
        ang = np.linspace(-half, half, self.rays)
        out: FloatArray = np.cos(ang)[:, None] * c + np.sin(ang)[:, None] * across
        return out


@dataclass(frozen=True)
class LaserHits:
    points_w: FloatArray  # (rays, 3) world hit points; NaN where the ray hit nothing in range
    visible: NDArray[np.bool_]  # (rays,) hit and seen by the camera


def cast_laser(
    terrain: Heightmap,
    fan: LaserFan,
    r_wb: FloatArray,
    origin_w: FloatArray,
    camera_b: FloatArray,
) -> LaserHits:
    """Cast the fan from a body at (r_wb, origin_w) and test each hit against the camera at ``camera_b``."""
    o = np.asarray(fan.origin_b) @ r_wb.T + origin_w
    dirs = fan.directions_b() @ r_wb.T  # (rays, 3)
    ts = np.arange(fan.step_m, fan.max_range_m + fan.step_m, fan.step_m)
    pts = o[None, None, :] + ts[None, :, None] * dirs[:, None, :]  # (rays, steps, 3)
    ground = terrain.sample(pts[..., 0], pts[..., 1])
    below = pts[..., 2] - ground  # > 0 above the terrain
    under = below <= 0  # NaN compares False: off-map never counts as a hit
    first = np.argmax(under, axis=1)
    hit = under[np.arange(len(first)), first]
    # linear refinement between the last step above and the first step below
    i1 = np.maximum(first, 1)
    rows = np.arange(len(first))
    d0 = below[rows, i1 - 1]
    d1 = below[rows, i1]
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.where(first > 0, d0 / (d0 - d1), 0.0)
    t_hit = np.where(first > 0, ts[i1 - 1] + frac * fan.step_m, ts[0])
    points = o + t_hit[:, None] * dirs
    points[~hit] = np.nan
    cam_w = np.asarray(camera_b) @ r_wb.T + origin_w
    return LaserHits(points, hit & _visible_from(terrain, cam_w, points, fan.step_m))


def _visible_from(
    terrain: Heightmap, eye_w: FloatArray, points_w: FloatArray, step_m: float
) -> NDArray[np.bool_]:
    """True where the straight segment eye -> point stays above the terrain (small tolerance at the end)."""
    seg = points_w - eye_w
    length = np.linalg.norm(seg, axis=1)
    n = int(np.nanmax(length) / step_m) + 2 if np.isfinite(length).any() else 2
    s = np.linspace(0.0, 1.0, n)[None, :, None]
    probe = eye_w + s * seg[:, None, :]  # (rays, n, 3)
    clearance = probe[..., 2] - terrain.sample(probe[..., 0], probe[..., 1])
    near_end = (1.0 - s[..., 0]) * length[:, None] < 2.0 * step_m
    ok = (clearance > -1e-3) | near_end | np.isnan(clearance)
    return np.asarray(ok.all(axis=1) & np.isfinite(length))
