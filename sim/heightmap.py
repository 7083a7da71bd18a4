"""A terrain heightmap with bilinear sampling (DESIGN.md §6 scenario convention).

Cell [iy, ix] is centred at origin + (ix, iy) * resolution. Outside the map heights are NaN, so a
vehicle or laser ray that leaves it is noticed rather than driving on an invented floor.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Heightmap:
    heights_m: FloatArray  # (ny, nx), Z up
    resolution_m: float
    origin_m: tuple[float, float]  # world (x, y) of the centre of cell [0, 0]

    def __post_init__(self) -> None:
        h = self.heights_m
        if h.ndim != 2 or min(h.shape) < 2:
            raise ValueError("heightmap: expected a 2-D array of at least 2x2 cells")
        if not np.isfinite(h).all():
            raise ValueError("heightmap: every height must be a finite number")
        if not self.resolution_m > 0:
            raise ValueError("resolution_m: must be positive")

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the cell centres."""
        ny, nx = self.heights_m.shape
        x0, y0 = self.origin_m
        return (x0, x0 + (nx - 1) * self.resolution_m, y0, y0 + (ny - 1) * self.resolution_m)

    def contains(self, x: FloatArray | float, y: FloatArray | float) -> NDArray[np.bool_]:
        x_min, x_max, y_min, y_max = self.extent_m
        return np.asarray((x >= x_min) & (x <= x_max) & (y >= y_min) & (y <= y_max))

    def sample(self, x: FloatArray | float, y: FloatArray | float) -> FloatArray:
        """Bilinear heights at world (x, y); NaN outside the map."""
        xa = np.asarray(x, dtype=np.float64)
        ya = np.asarray(y, dtype=np.float64)
        ny, nx = self.heights_m.shape
        fx = (xa - self.origin_m[0]) / self.resolution_m
        fy = (ya - self.origin_m[1]) / self.resolution_m
        inside = (fx >= 0) & (fx <= nx - 1) & (fy >= 0) & (fy <= ny - 1)
        fx = np.clip(np.where(np.isfinite(fx), fx, 0.0), 0, nx - 1.000001)
        fy = np.clip(np.where(np.isfinite(fy), fy, 0.0), 0, ny - 1.000001)
        ix = fx.astype(np.intp)
        iy = fy.astype(np.intp)
        tx = fx - ix
        ty = fy - iy
        h = self.heights_m
        z = (h[iy, ix] * (1 - tx) + h[iy, ix + 1] * tx) * (1 - ty) + (
            h[iy + 1, ix] * (1 - tx) + h[iy + 1, ix + 1] * tx
        ) * ty
        return np.where(inside, z, np.nan)

    def grid(self) -> tuple[FloatArray, FloatArray]:
        """World x and y coordinates of every cell centre, each (ny, nx)."""
        ny, nx = self.heights_m.shape
        xs = self.origin_m[0] + np.arange(nx) * self.resolution_m
        ys = self.origin_m[1] + np.arange(ny) * self.resolution_m
        gx, gy = np.meshgrid(xs, ys)
        return gx, gy
