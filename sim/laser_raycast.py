"""Where the laser sheet lands on a heightmap, and which of those points the camera can see.

A fan of rays from the laser origin, spread across the sheet, is marched over the terrain; each
ray stops at its first crossing below the surface (refined linearly between fine march steps). A
hit is visible when the segment from the camera to it stays above the terrain. The renderer
projects the visible hits through the shared camera model; tests use them as ideal line points.

Speed comes from a conservative two-level march (the classic max-mipmap ray march). A coarse
pass steps each ray in segments of about 8 cm and compares the lowest point of the segment with
the highest terrain that any bilinear sample in that segment could touch (a block-max map, dilated
so that it covers the segment). Only segments that could reach the terrain are sampled finely.
The result is the same as marching every ray at the fine step, for a fraction of the samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sim import kernels
from sim.heightmap import Heightmap

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

_COARSE_M = 0.08  # coarse segment length, about four cells of a 2 cm map
_WINDOW_SEGMENTS = 4  # fine-sampled from a ray's first candidate segment on
_END_TOLERANCE_STEPS = 2.0  # ignore terrain this many fine steps from a hit (its own surface)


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
    visible: BoolArray  # (rays,) hit and seen by the camera


class _MaxMap:
    """Block maxima of a heightmap, dilated so that one lookup at a segment's midpoint bounds every
    bilinear sample the segment can take (and the map's lowest height, which bounds how far a
    descending ray can go before it must have hit)."""

    def __init__(self, terrain: Heightmap, segment_m: float) -> None:
        self.terrain = terrain
        res = terrain.resolution_m
        h = terrain.heights_m
        ny, nx = h.shape
        b = max(1, round(segment_m / res))
        self.segment_m = b * res
        # A segment of length b*res centred in a block reaches b/2 cells out, and a bilinear
        # sample one more cell: dilate by enough whole blocks to cover b/2 + 2 cells.
        r = math.ceil((b / 2 + 2) / b)
        nby, nbx = -(-ny // b), -(-nx // b)
        padded = np.full((nby * b, nbx * b), -np.inf)
        padded[:ny, :nx] = h
        blocks = padded.reshape(nby, b, nbx, b).max(axis=(1, 3))
        pad = r + 1  # r blocks of dilation beyond the map, then one -inf border for clamping
        grown = np.full((nby + 2 * pad + 2 * r, nbx + 2 * pad + 2 * r), -np.inf)
        grown[pad + r : pad + r + nby, pad + r : pad + r + nbx] = blocks
        dil = grown[r:-r, r:-r].copy()
        for dy in range(-r, r + 1):
            for dx in range(-r, r + 1):
                if dy or dx:
                    np.maximum(
                        dil, grown[r + dy : dy - r or None, r + dx : dx - r or None], out=dil
                    )
        dil[0, :] = dil[-1, :] = dil[:, 0] = dil[:, -1] = -np.inf
        self._flat = self.flat = dil.ravel()
        self._shape = dil.shape
        # block index (as float) = (x - x0) / (b res) + 0.5 / b + pad
        self._scale = 1.0 / (b * res)
        self._ox = -terrain.origin_m[0] * self._scale + 0.5 / b + pad
        self._oy = -terrain.origin_m[1] * self._scale + 0.5 / b + pad
        self.min_height = float(h.min())
        # the same for sim.kernels: (columns - 1, rows - 1, scale, x and y offsets, segment,
        # lowest height, columns)
        my, mx = dil.shape
        self.params = np.array(
            [mx - 1, my - 1, self._scale, self._ox, self._oy, self.segment_m, self.min_height, mx],
            dtype=np.float64,
        )

    def lookup(self, x: FloatArray, y: FloatArray) -> FloatArray:
        """Upper bound of terrain heights reachable from a segment centred at (x, y)."""
        ny, nx = self._shape
        bx = np.fmax(np.fmin(x * self._scale + self._ox, nx - 1), 0.0).astype(np.intp)
        by = np.fmax(np.fmin(y * self._scale + self._oy, ny - 1), 0.0).astype(np.intp)
        out: FloatArray = self._flat.take(by * nx + bx)
        return out


_cache: list[_MaxMap] = []


def max_map(terrain: Heightmap) -> _MaxMap:
    """The (cached) block-max map of a terrain; a few terrains are kept."""
    for m in _cache:
        if m.terrain is terrain:
            return m
    m = _MaxMap(terrain, _COARSE_M)
    _cache.insert(0, m)
    del _cache[4:]
    return m


def march(
    terrain: Heightmap, origin_w: FloatArray, dirs_w: FloatArray, max_range_m: float, step_m: float
) -> tuple[FloatArray, FloatArray]:
    """First terrain crossing of each ray from ``origin_w`` along unit ``dirs_w``.

    Returns (t, approach): the distance along the ray (NaN where none within range) and the rate
    at which the ray closes on the surface there, -d(clearance)/dt (1 for a ray meeting a
    horizontal surface head-on; it is cos(incidence) times sqrt(1 + slope^2), which the renderer
    uses for shading).

    Each ray in turn (sim.kernels.march_rays): its coarse segments that could reach the terrain
    (the block-max map's bound), then from the first of them a window of _WINDOW_SEGMENTS
    segments sampled at the fine step, until a sample lies on or below the surface; the
    crossing is refined linearly between that sample and the one before. A descending ray is
    below every terrain point once it passes the map's lowest height, so nothing beyond that
    can be its first crossing.
    """
    mm = max_map(terrain)
    seg = mm.segment_m
    k = _WINDOW_SEGMENTS * max(1, math.ceil(seg / step_m))
    table, hp = terrain.kernel_table
    t, approach = kernels.march_rays(
        table,
        hp,
        mm.flat,
        mm.params,
        _vector(origin_w),
        _rows(dirs_w),
        np.array([max_range_m, _WINDOW_SEGMENTS * seg / k]),
        _spacing(_WINDOW_SEGMENTS * seg, k),
    )
    return t, approach


def visible_from(
    terrain: Heightmap, eye_w: FloatArray, points_w: FloatArray, step_m: float
) -> BoolArray:
    """True where the straight segment eye -> point stays above the terrain (the last
    ``2 * step_m`` before the point excepted: that is the point's own surface); False where
    the point is not finite. Each coarse segment that could reach the terrain is sampled at the
    fine step (sim.kernels.visible)."""
    mm = max_map(terrain)
    seg = mm.segment_m
    table, hp = terrain.kernel_table
    out: BoolArray = kernels.visible(
        table,
        hp,
        mm.flat,
        mm.params,
        _vector(eye_w),
        _rows(points_w),
        _END_TOLERANCE_STEPS * step_m,
        _spacing(seg, max(1, math.ceil(seg / step_m))),
    )
    return out


def _vector(v: FloatArray) -> FloatArray:
    out: FloatArray = np.ascontiguousarray(v, dtype=np.float64).reshape(3)
    return out


def _rows(v: FloatArray) -> FloatArray:
    out: FloatArray = np.ascontiguousarray(v, dtype=np.float64).reshape(-1, 3)
    return out


_SPACINGS: dict[tuple[float, int], FloatArray] = {}


def _spacing(length: float, k: int) -> FloatArray:
    """k + 1 evenly spaced offsets over [0, length] (cached)."""
    spacing = _SPACINGS.get((length, k))
    if spacing is None:
        spacing = _SPACINGS.setdefault((length, k), np.linspace(0.0, length, k + 1))
    return spacing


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
    t_hit, _ = march(terrain, o, dirs, fan.max_range_m, fan.step_m)
    points = o + t_hit[:, None] * dirs
    hit = np.isfinite(t_hit)
    cam_w = np.asarray(camera_b) @ r_wb.T + origin_w
    return LaserHits(points, hit & visible_from(terrain, cam_w, points, fan.step_m))
