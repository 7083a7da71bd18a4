"""The numpy formulation of sim.laser_raycast's march and visibility test that the compiled
kernels (sim.kernels.march_rays, visible) replaced, kept as the reference they are tested
against: every ray at once, in rounds of fine windows.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from sim.heightmap import Heightmap
from sim.laser_raycast import (
    _END_TOLERANCE_STEPS,
    _WINDOW_SEGMENTS,
    _MaxMap,
    max_map,
)

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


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


def reference_march(
    terrain: Heightmap, origin_w: FloatArray, dirs_w: FloatArray, max_range_m: float, step_m: float
) -> tuple[FloatArray, FloatArray]:
    """The numpy march ``sim.laser_raycast.march`` replaced: same contract (see there)."""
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


def reference_visible_from(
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
