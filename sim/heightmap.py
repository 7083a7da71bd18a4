"""A terrain heightmap with bilinear sampling (DESIGN.md §6 scenario convention).

Cell [iy, ix] is centred at origin + (ix, iy) * resolution. Outside the map heights are NaN, so a
vehicle or laser ray that leaves it is noticed rather than driving on an invented floor.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

_GATHER_ROWS = 1024  # points from which sample gathers (cells, 4) rows (measured crossover)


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
        """Bilinear heights at world (x, y); NaN outside the map (its edges included)."""
        ny, nx = self.heights_m.shape
        inv = 1.0 / self.resolution_m
        fx = np.asarray(x, dtype=np.float64) * inv - self.origin_m[0] * inv
        fy = np.asarray(y, dtype=np.float64) * inv - self.origin_m[1] * inv
        # Clamp into the map (fmin/fmax also map NaN into it): a point is inside exactly when the
        # clamp left it alone. Cell (ix, iy) holds the bilinear patch from its corner to the next
        # one; the last row and column hold a constant patch so the clamped edge has one too.
        cx = np.fmax(np.fmin(fx, nx - 1), 0.0)
        cy = np.fmax(np.fmin(fy, ny - 1), 0.0)
        inside = (cx == fx) & (cy == fy)
        ix = cx.astype(np.intp)
        iy = cy.astype(np.intp)
        tx = cx - ix
        ty = cy - iy
        i = iy * nx
        i += ix
        z = self._bilinear(i, tx, ty)
        if not inside.all():
            z = np.where(inside, z, np.nan)
        out: FloatArray = np.asarray(z)  # a 0-d array for scalar input, as before
        return out

    def sample_xy(self, xy_m: FloatArray) -> FloatArray:
        """:meth:`sample` for points given as one array (2, ...): [0] x, [1] y; the same
        arithmetic on both coordinates at once (the same bits), fewer numpy calls for a few
        points (the simulator's track samples)."""
        xy = np.asarray(xy_m, dtype=np.float64)
        if xy.ndim < 2 or xy.shape[0] != 2:
            raise ValueError("sample_xy: expected an array of shape (2, ...)")
        origin, upper = self._origin_scaled(xy.ndim)
        f = xy * (1.0 / self.resolution_m) - origin
        c = np.fmax(np.fmin(f, upper), 0.0)
        same = c == f
        ii = c.astype(np.intp)
        t = c - ii
        i = ii[1] * self.heights_m.shape[1]
        i += ii[0]
        z = self._bilinear(i, t[0], t[1])
        if not same.all():
            z = np.where(same[0] & same[1], z, np.nan)
        return z

    def _origin_scaled(self, ndim: int) -> tuple[FloatArray, FloatArray]:
        """(origin / resolution, (nx - 1, ny - 1)) as (2, 1, ...) columns for ``ndim`` axes."""
        got = self._columns.get(ndim)
        if got is None:
            ny, nx = self.heights_m.shape
            inv = 1.0 / self.resolution_m
            shape = (2,) + (1,) * (ndim - 1)
            origin = np.array([self.origin_m[0] * inv, self.origin_m[1] * inv]).reshape(shape)
            upper = np.array([nx - 1, ny - 1], dtype=np.float64).reshape(shape)
            got = self._columns[ndim] = (origin, upper)
        return got

    def _bilinear(self, i: NDArray[np.intp], tx: FloatArray, ty: FloatArray) -> FloatArray:
        """h00 + tx * (dx + dxy * ty) + dy * ty of cells ``i``, in place (the sums and products
        commute exactly, so this is bit-identical to that expression)."""
        if i.size >= _GATHER_ROWS:  # many points: one gather of each cell's four coefficients
            q = self._patch_rows.take(i, axis=0)
            z = q[..., 3] * ty
            z += q[..., 1]
            z *= tx
            z += q[..., 0]
            slope_y = q[..., 2] * ty
        else:  # a few points: four flat takes cost less than the 2-D gather
            h00, dx, dy, dxy = self._patches
            z = dxy.take(i)
            z *= ty
            z += dx.take(i)
            z *= tx
            z += h00.take(i)
            slope_y = dy.take(i)
            slope_y *= ty
        z += slope_y
        out: FloatArray = z
        return out

    @cached_property
    def _patches(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Bilinear coefficients of every cell as four flat arrays: the height at the cell's
        corner, its slopes along x and y, and the twist term."""
        h = np.asarray(self.heights_m, dtype=np.float64)
        e = np.pad(h, ((0, 1), (0, 1)), "edge")
        h00, h01, h10, h11 = e[:-1, :-1], e[:-1, 1:], e[1:, :-1], e[1:, 1:]
        return (
            np.ascontiguousarray(h00).ravel(),
            np.ascontiguousarray(h01 - h00).ravel(),
            np.ascontiguousarray(h10 - h00).ravel(),
            np.ascontiguousarray(h11 - h01 - h10 + h00).ravel(),
        )

    @cached_property
    def kernel_table(self) -> tuple[FloatArray, FloatArray]:
        """(table, hp): this map as sim.kernels takes it: the (cells, 4) bilinear coefficients
        and (nx - 1, ny - 1, 1/resolution, origin x and y times 1/resolution, nx)."""
        ny, nx = self.heights_m.shape
        inv = 1.0 / self.resolution_m
        hp = np.array(
            [nx - 1, ny - 1, inv, self.origin_m[0] * inv, self.origin_m[1] * inv, nx],
            dtype=np.float64,
        )
        return self._patch_rows, hp

    @cached_property
    def _columns(self) -> dict[int, tuple[FloatArray, FloatArray]]:
        return {}

    @cached_property
    def _patch_rows(self) -> FloatArray:
        """:attr:`_patches` as one (cells, 4) array: a gather reads each cell's row at once."""
        return np.ascontiguousarray(np.stack(self._patches, axis=-1))

    def grid(self) -> tuple[FloatArray, FloatArray]:
        """World x and y coordinates of every cell centre, each (ny, nx)."""
        ny, nx = self.heights_m.shape
        xs = self.origin_m[0] + np.arange(nx) * self.resolution_m
        ys = self.origin_m[1] + np.arange(ny) * self.resolution_m
        gx, gy = np.meshgrid(xs, ys)
        return gx, gy
