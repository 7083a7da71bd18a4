"""A rolling height grid in odometry coordinates that follows the vehicle.

Cell (i, j) of the global lattice is centred at (i * cell, j * cell); the array holds the square
window of cells around the vehicle, plus a one-cell border that always stays unknown, and is
shifted (not resampled) when the vehicle drifts from its centre, so stored heights never move.
Reads outside the window land on the border and come back unknown. Each cell remembers where its
height came from:

    UNKNOWN   never sensed (NaN height)
    MEASURED  a laser point landed in it (newest cycle wins; the highest point within a cycle)
    BRIDGED   interpolated between consecutive line points (never over a MEASURED cell)
    FILLED    assumed from the current attitude (blind zone, footprint); only into UNKNOWN cells
    CREPT     assumed by the creep at a sensing frontier or over a short gap (mas.terrain.creep):
              like FILLED, but while the corridor rests on it the status stays UNKNOWN (crawl)
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

UNKNOWN = 0
MEASURED = 1
BRIDGED = 2
FILLED = 3
CREPT = 4
ASSUMED_MIN = FILLED  # sources >= this are assumed, never sensed


class HeightGrid:
    def __init__(self, cell_m: float, window_m: float) -> None:
        self.cell_m = cell_m
        self._inv = 1.0 / cell_m
        self.n = math.ceil(window_m / cell_m) | 1  # odd: a centre cell
        self._w = self.n + 2  # array side including the border
        self.heights = np.full((self._w, self._w), np.nan)  # [iy, ix]
        self.source = np.zeros((self._w, self._w), np.uint8)
        self.i0 = -(self.n // 2)  # global index of the first interior column
        self.j0 = -(self.n // 2)
        self._recentre_m = window_m / 10.0
        self._flat_h = self.heights.reshape(-1)
        self._flat_s = self.source.reshape(-1)

    # --- geometry ---

    def centre_m(self) -> tuple[float, float]:
        h = self.n // 2
        return (self.i0 + h) * self.cell_m, (self.j0 + h) * self.cell_m

    def follow(self, x_m: float, y_m: float) -> bool:
        """Shift the window when the vehicle has drifted from its centre; True if it moved."""
        cx, cy = self.centre_m()
        if abs(x_m - cx) <= self._recentre_m and abs(y_m - cy) <= self._recentre_m:
            return False
        h = self.n // 2
        ni0 = round(x_m / self.cell_m) - h
        nj0 = round(y_m / self.cell_m) - h
        di, dj = ni0 - self.i0, nj0 - self.j0
        n = self.n
        heights = np.full_like(self.heights, np.nan)
        source = np.zeros_like(self.source)
        if abs(di) < n and abs(dj) < n:
            src_x = slice(1 + max(di, 0), 1 + n + min(di, 0))
            dst_x = slice(1 + max(-di, 0), 1 + n + min(-di, 0))
            src_y = slice(1 + max(dj, 0), 1 + n + min(dj, 0))
            dst_y = slice(1 + max(-dj, 0), 1 + n + min(-dj, 0))
            heights[dst_y, dst_x] = self.heights[src_y, src_x]
            source[dst_y, dst_x] = self.source[src_y, src_x]
        self.heights, self.source = heights, source
        self._flat_h = heights.reshape(-1)
        self._flat_s = source.reshape(-1)
        self.i0, self.j0 = ni0, nj0
        return True

    @property
    def reach_m(self) -> float:
        """Every point within this horizontal distance of the vehicle is inside the window
        (the window recentres before the vehicle drifts farther than a tenth of it)."""
        return self.n // 2 * self.cell_m - self._recentre_m - self.cell_m

    def index(self, x_m: FloatArray, y_m: FloatArray) -> IntArray:
        """Flat index of the cell under each (x, y), which must lie within ``reach_m`` of the
        vehicle (the caller guarantees it; this is the per-cycle fast path)."""
        ix = x_m * self._inv
        ix += 1.5 - self.i0  # the border column plus rounding to the nearest centre
        iy = y_m * self._inv
        iy += 1.5 - self.j0
        out: IntArray = iy.astype(np.intp)
        out *= self._w
        out += ix.astype(np.intp)
        return out

    def flat_index(self, x_m: FloatArray, y_m: FloatArray) -> IntArray:
        """Flat array index of the cell under each finite (x, y); the border when outside."""
        last = float(self.n + 1)
        # +1.5 = the border column plus rounding to the nearest centre (truncation below)
        fx = x_m * self._inv
        fx += 1.5 - self.i0
        np.minimum(np.maximum(fx, 0.0, out=fx), last, out=fx)
        fy = y_m * self._inv
        fy += 1.5 - self.j0
        np.minimum(np.maximum(fy, 0.0, out=fy), last, out=fy)
        out: IntArray = fy.astype(np.intp)
        out *= self._w
        out += fx.astype(np.intp)
        return out

    # --- reading ---

    def sample(self, x_m: FloatArray, y_m: FloatArray) -> tuple[FloatArray, NDArray[np.uint8]]:
        """Height (NaN unknown or outside) and source of the cell under each finite point."""
        idx = self.flat_index(x_m, y_m)
        return self._flat_h[idx], self._flat_s[idx]

    def at(self, idx: IntArray) -> tuple[FloatArray, NDArray[np.uint8]]:
        """Height and source of cells by flat index."""
        return self._flat_h[idx], self._flat_s[idx]

    # --- writing, by flat index inside the window ---

    def write_measured(self, idx: IntArray, z_m: FloatArray) -> None:
        """Laser points: the highest point of this call wins its cell, replacing older content."""
        self._write_highest(idx, z_m, MEASURED)

    def write_bridged(self, idx: IntArray, z_m: FloatArray) -> None:
        """Interpolated heights: into cells not measured (highest of this call wins)."""
        free = self._flat_s[idx] != MEASURED
        self._write_highest(idx[free], z_m[free], BRIDGED)

    def _write_highest(self, idx: IntArray, z_m: FloatArray, source: int) -> None:
        """The highest of this call's heights per cell replaces the cell, marked ``source``."""
        if idx.size == 0:
            return
        self._flat_h[idx] = -np.inf
        np.maximum.at(self._flat_h, idx, z_m)
        self._flat_s[idx] = source

    def write_filled(self, idx: IntArray, z_m: FloatArray, source: int = FILLED) -> None:
        """Assumed heights (``source`` FILLED or CREPT): only into cells never sensed."""
        free = self._flat_s[idx] == UNKNOWN
        self._flat_h[idx[free]] = z_m[free]
        self._flat_s[idx[free]] = source

    def forget(self, source: int) -> None:
        """Every cell of ``source`` becomes unknown again (an assumption found wrong)."""
        drop = self.source == source
        self.heights[drop] = np.nan
        self.source[drop] = UNKNOWN

    def known_fraction(self) -> float:
        inner = self.source[1:-1, 1:-1]
        return float(np.count_nonzero(inner)) / inner.size
