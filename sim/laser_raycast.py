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
        self._flat = dil.ravel()
        self._shape = dil.shape
        # block index (as float) = (x - x0) / (b res) + 0.5 / b + pad
        self._scale = 1.0 / (b * res)
        self._ox = -terrain.origin_m[0] * self._scale + 0.5 / b + pad
        self._oy = -terrain.origin_m[1] * self._scale + 0.5 / b + pad
        self.min_height = float(h.min())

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


def _candidates(
    mm: _MaxMap, origin: FloatArray, direction: FloatArray, length: FloatArray
) -> BoolArray:
    """(rays, segments) mask of the coarse segments along origin + t*direction, t in
    [0, length], that could touch the terrain."""
    seg = mm.segment_m
    longest = float(length.max()) if length.size else 0.0
    n = max(1, math.ceil(longest / seg))
    t0 = np.arange(n) * seg
    mid = t0 + 0.5 * seg
    px = origin[0] + direction[:, 0:1] * mid
    py = origin[1] + direction[:, 1:2] * mid
    dz = direction[:, 2:3]
    z_low = origin[2] + dz * t0 + np.fmin(dz, 0.0) * seg
    cand: BoolArray = (z_low <= mm.lookup(px, py)) & (t0 < length[:, None])
    return cand


_SPACINGS: dict[tuple[float, int], FloatArray] = {}


def _fine_clearance(
    terrain: Heightmap,
    *,
    origin: FloatArray,
    direction: FloatArray,
    t_begin: FloatArray,
    seg: float,
    k: int,
) -> tuple[FloatArray, FloatArray]:
    """Clearance above the terrain at k + 1 evenly spaced points over [t_begin, t_begin + seg]
    of each ray (one row per ray of ``direction``)."""
    spacing = _SPACINGS.get((seg, k))
    if spacing is None:
        spacing = _SPACINGS.setdefault((seg, k), np.linspace(0.0, seg, k + 1))
    ts = t_begin[:, None] + spacing
    clearance: FloatArray = (origin[2] + ts * direction[:, 2:3]) - terrain.sample(
        origin[0] + ts * direction[:, 0:1], origin[1] + ts * direction[:, 1:2]
    )
    return clearance, ts


def march(
    terrain: Heightmap, origin_w: FloatArray, dirs_w: FloatArray, max_range_m: float, step_m: float
) -> tuple[FloatArray, FloatArray]:
    """First terrain crossing of each ray from ``origin_w`` along unit ``dirs_w``.

    Returns (t, approach): the distance along the ray (NaN where none within range) and the rate
    at which the ray closes on the surface there, -d(clearance)/dt (1 for a ray meeting a
    horizontal surface head-on; it is cos(incidence) times sqrt(1 + slope^2), which the renderer
    uses for shading).
    """
    mm = max_map(terrain)
    rays = dirs_w.shape[0]
    o = np.asarray(origin_w, dtype=np.float64)
    # A descending ray is below every terrain point once it passes the map's lowest height, so
    # nothing beyond that can be its first crossing.
    dz = dirs_w[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        floor_t = np.where(dz < 0, (o[2] - mm.min_height) / -dz + mm.segment_m, np.inf)
    todo = _candidates(mm, o, dirs_w, np.minimum(floor_t, max_range_m))
    seg = mm.segment_m
    k = _WINDOW_SEGMENTS * max(1, math.ceil(seg / step_m))
    dt = _WINDOW_SEGMENTS * seg / k
    t_hit = np.full(rays, np.nan)
    approach = np.full(rays, np.nan)
    window = np.arange(_WINDOW_SEGMENTS)
    # Each round samples, for every unresolved ray, a window of a few segments from its next
    # candidate: one round resolves almost every ray.
    while True:
        live = np.nonzero(todo.any(axis=1))[0]
        if live.size == 0:
            break
        first_seg = np.argmax(todo[live], axis=1)
        clear, ts = _fine_clearance(
            terrain,
            origin=o,
            direction=dirs_w[live],
            t_begin=first_seg * seg,
            seg=_WINDOW_SEGMENTS * seg,
            k=k,
        )
        todo[live[:, None], np.minimum(first_seg[:, None] + window, todo.shape[1] - 1)] = False
        first = np.argmax(clear <= 0, axis=1)  # NaN (off the map) never counts as a hit
        rows = np.arange(live.size)
        c1 = clear[rows, first]
        hit = c1 <= 0
        if not hit.any():
            continue
        c0 = clear[rows, np.maximum(first - 1, 0)]
        ok = (first > 0) & (c0 > 0)  # else the window starts under the surface: no refinement
        drop = np.where(ok, c0 - c1, 1.0)
        t = ts[rows, first] - np.where(ok, dt * -c1 / drop, 0.0)
        done = live[hit]
        t_hit[done] = t[hit]
        approach[done] = np.where(ok, drop / dt, np.nan)[hit]
        todo[done] = False
    far = t_hit > max_range_m
    t_hit[far] = np.nan
    approach[far] = np.nan
    return t_hit, approach


def visible_from(
    terrain: Heightmap, eye_w: FloatArray, points_w: FloatArray, step_m: float
) -> BoolArray:
    """True where the straight segment eye -> point stays above the terrain (the last
    ``2 * step_m`` before the point excepted: that is the point's own surface)."""
    seg_vec = points_w - eye_w
    length = np.sqrt(np.add.reduce(seg_vec * seg_vec, axis=1))  # linalg.norm's arithmetic
    out = np.zeros(points_w.shape[0], dtype=bool)
    idx = np.nonzero(np.isfinite(length))[0]
    if idx.size == 0:
        return out
    dirs = seg_vec[idx] / np.maximum(length[idx], 1e-12)[:, None]
    reach = np.maximum(length[idx] - _END_TOLERANCE_STEPS * step_m, 0.0)
    eye = np.asarray(eye_w, dtype=np.float64)
    mm = max_map(terrain)
    cand = _candidates(mm, eye, dirs, reach)
    ray_idx, seg_idx = np.nonzero(cand)
    out[idx] = True
    if ray_idx.size:
        seg = mm.segment_m
        k = max(1, math.ceil(seg / step_m))
        clear, ts = _fine_clearance(
            terrain,
            origin=eye,
            direction=dirs[ray_idx],
            t_begin=(seg_idx * seg).astype(np.float64),
            seg=seg,
            k=k,
        )
        bad = ((clear <= -1e-3) & (ts < reach[ray_idx, None])).any(axis=1)
        out[idx[ray_idx[bad]]] = False
    return out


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
