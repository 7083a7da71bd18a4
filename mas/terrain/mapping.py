"""Map-writing helpers of the full mode (pure functions on the height grid and arrays).

- :func:`connected_points`: drops line points not in a piece of line three points long (noise);
- :func:`bridge_points`: the strip a line swept since the last cycle, interpolated;
- :func:`anchored_height`: the vehicle's height from the sensed cells under its tracks;
- :func:`blind_zone_cells`: body (x, y) of the ground between the tracks and the line;
- :func:`rotation`: vehicle.frames.rotation in closed form (one array, for the cycle's hot path);
- :func:`check_fits`: the corridor must fit the grid window.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mas.terrain.config import TerrainConfig
from mas.terrain.grid import BRIDGED, MEASURED, HeightGrid, IntArray
from vehicle.params import VehicleParams

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

NO_POINTS = np.empty((0, 3))
CONTACT_BAND_M = 0.01  # cells this close to the highest above the body plane are in contact
ANCHOR_MIN_CELLS = 10  # fewer sensed cells under the tracks: keep dead reckoning
ANCHOR_MAX_JUMP_M = 0.10  # a larger correction is not the map: keep dead reckoning

_T_CACHE: dict[int, FloatArray] = {}

LINE_NEIGHBOUR_COLUMNS = 2  # a point needs a neighbour this many columns away at most ...
LINE_NEIGHBOUR_GAP_M = 0.05  # ... and this close in 3-D (columns ~3 mm apart at 1 m)


def connected_points(pts: FloatArray, valid: BoolArray) -> BoolArray:
    """``valid`` less the points that do not belong to a piece of line at least three points
    long, where consecutive points of a piece lie at most LINE_NEIGHBOUR_COLUMNS columns and
    LINE_NEIGHBOUR_GAP_M apart. The laser line is continuous across columns; a lone detection,
    or two of them side by side, is noise passing the contrast test (the dark vignetted image
    corners, where the line is absent; a camera's fixed-pattern noise repeats the same pair
    frame after frame), which triangulates to a point 10-25 cm above the ground nearer the
    vehicle. Written as MEASURED it would hold a track up on a false rock. A real line end
    keeps its neighbours; a piece of line shorter than three points is lost (unknown, the
    safe side).

    A point is in a piece of three or more exactly when it has two neighbours, or its one
    neighbour has two (a piece of two is the only connected set where neither holds)."""
    n = pts.shape[0]
    gap2 = LINE_NEIGHBOUR_GAP_M * LINE_NEIGHBOUR_GAP_M
    links: list[tuple[int, BoolArray]] = []
    degree = np.zeros(n, dtype=np.int64)
    for k in range(1, min(LINE_NEIGHBOUR_COLUMNS, n - 1) + 1):
        d = pts[k:] - pts[:-k]
        near = (d * d).sum(axis=1) < gap2  # NaN compares False
        near &= valid[k:]
        near &= valid[:-k]
        degree[k:] += near
        degree[:-k] += near
        links.append((k, near))
    core = degree >= 2
    kept = core.copy()
    for k, near in links:
        kept[k:] |= near & core[:-k]
        kept[:-k] |= near & core[k:]
    kept &= valid
    return kept


def bridge_points(
    prev: FloatArray | None,
    prev_valid: BoolArray,
    world: FloatArray,
    valid: BoolArray,
    *,
    stride: int,
    cfg: TerrainConfig,
    up: FloatArray | None = None,
) -> FloatArray:
    """(M, 3) points every cell along the strip the line swept since the last cycle: the same
    camera column in consecutive lines, joined where the segment is shorter than
    ``bridge_max_m`` and flatter than ``bridge_max_dz_m``. Longer or steeper segments are
    occlusions or jumps and stay unknown. Only every ``stride``-th column is joined (columns
    closer than ~0.7 cell sweep the same cells).

    "Flatter" is measured across the vehicle's contact plane (``up``, its world normal) when
    given: on a 16 degree incline a 0.15 m stretch of smooth slope rises 4 cm in the world but
    not at all across the plane, while an occlusion edge is steep in either frame."""
    if prev is None or prev.shape != world.shape:
        return NO_POINTS
    cols = np.flatnonzero(valid & prev_valid)[::stride]
    if cols.size == 0:
        return NO_POINTS
    a = prev[cols]
    d = world[cols]
    d -= a
    l2 = d[:, 0] * d[:, 0]
    l2 += d[:, 1] * d[:, 1]
    dz = d[:, 2] if up is None else d @ up
    ok = (l2 > cfg.cell_m * cfg.cell_m) & (l2 <= cfg.bridge_max_m**2)
    ok &= np.abs(dz) <= cfg.bridge_max_dz_m
    if not ok.any():
        return NO_POINTS
    a, d = a[ok], d[ok]
    k = math.ceil(math.sqrt(float(l2[ok].max())) / cfg.cell_m)
    t = _T_CACHE.get(k)
    if t is None:
        t = _T_CACHE.setdefault(k, np.linspace(0.0, 1.0, k + 1)[1:-1, None])
    out: FloatArray = (a[:, None, :] + t * d[:, None, :]).reshape(-1, 3)
    return out


def anchored_height(
    grid: HeightGrid, r_wb: FloatArray, idx: IntArray, foot_b: FloatArray
) -> float | None:
    """The vehicle's height from the sensed cells ``idx`` under its tracks (body (x, y) in
    ``foot_b``), or None when too few are sensed.

    Dead reckoning (dz = -ds sin(pitch)) misses the rise and fall of the centre while the body
    pivots about a track end (onto a ramp, over a crest), and every line written meanwhile would
    carry that error as a false step. With the attitude known, the body rests on the cells whose
    height above its plane is greatest; the mean of those within CONTACT_BAND_M of the greatest
    is the height (a mean, not the max, so sensor noise does not ratchet the map upward).
    """
    z, src = grid.at(idx)
    sensed = (src == MEASURED) | (src == BRIDGED)
    if int(np.count_nonzero(sensed)) < ANCHOR_MIN_CELLS:
        return None
    resid = z[sensed] - r_wb[2, :2] @ foot_b[:, sensed]
    top = float(resid.max())
    return float(resid[resid >= top - CONTACT_BAND_M].mean())


BLIND_ZONE_PLANE_TOL_M = 0.04  # a line point this close to the contact plane continues it
BLIND_ZONE_MAX_GAP_M = 0.06  # never interpolate the fill across a longer gap along the line


def blind_zone_cells(
    line_b: FloatArray,
    valid: BoolArray,
    track_length_m: float,
    cell_m: float,
    *,
    plane_tol_m: float | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Body (x, y) every 0.7 cell from the rear of the tracks up to the line, across the line's
    width: the ground the camera cannot see under and in front of the vehicle.

    With ``plane_tol_m``, only where the line lies within that height of the contact plane
    (Z_b = 0): a line point below the plane is farther than the nominal hit because the ground
    dropped somewhere on the way (a ditch, a crest, a step down), and the ground it jumped over
    is a hole, not a blind zone. Such columns, and gaps along the line longer than
    BLIND_ZONE_MAX_GAP_M between the columns kept, get no fill.
    """
    keep = valid
    if plane_tol_m is not None:
        keep = valid & (np.abs(line_b[:, 2]) <= plane_tol_m)
    yl = line_b[keep, 1]
    xl = line_b[keep, 0]
    if yl.size < 2:
        return NO_POINTS[:, 0], NO_POINTS[:, 0]
    order = np.argsort(yl)
    yl, xl = yl[order], xl[order]
    ys = np.arange(yl[0], yl[-1] + 1e-9, 0.7 * cell_m)
    x_end = np.interp(ys, yl, xl)
    if plane_tol_m is not None:  # no fill across the line's breaks
        j = np.clip(np.searchsorted(yl, ys), 1, yl.size - 1)
        gap = yl[j] - yl[j - 1]
        x_end = np.where(gap <= BLIND_ZONE_MAX_GAP_M, x_end, -np.inf)
    xs = np.arange(-track_length_m / 2.0, float(x_end.max()) + 1e-9, 0.7 * cell_m)
    gx, gy = np.meshgrid(xs, ys)
    inside = gx < x_end[:, None]
    return gx[inside], gy[inside]


def rotation(roll: float, pitch: float, yaw: float) -> FloatArray:
    """vehicle.frames.rotation (Rz Ry Rx) in closed form: one array instead of five."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def check_fits(vehicle: VehicleParams, cfg: TerrainConfig) -> None:
    """The corridor must lie inside the grid window: ValueError("terrain.key: problem; fix")."""
    reach = HeightGrid(cfg.cell_m, cfg.window_m).reach_m
    need = max(cfg.max_ahead_m, cfg.max_behind_m) + vehicle.track_length_m / 2
    need += vehicle.track_width_m / 2
    if need > reach:
        raise ValueError(
            f"terrain.max_ahead_m: the corridor reaches {need:.2f} m from the vehicle but a "
            f"{cfg.window_m} m window holds {reach:.2f} m; enlarge terrain.window_m or shorten "
            "terrain.max_ahead_m / max_behind_m"
        )
