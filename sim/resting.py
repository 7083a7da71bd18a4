"""The rigid-track resting pose of ``vehicle.pose.resting_pose``, solved in one shot for speed.

Same linear programme, same result (tests check them against each other), different algorithm:
``vehicle.pose`` bisects on the slope (32 rounds of small numpy calls, ~0.8 ms per batch), which
is most of a simulation step. Here, with contact heights cL = max_i(hL_i - a x_i) and
cR = max_j(hR_j - a x_j),

    min_a cL + cR = min_a max_{i,j} (hL_i + hR_j - a (x_i + x_j))

is the upper concave envelope of the points (x_i + x_j, hL_i + hR_j) evaluated at 0. On the
uniform offsets of ``track_sample_offsets`` the sums x_i + x_j fall on a grid, so the envelope
needs only the max-plus convolution H_m = max_{i+j=m} (hL_i + hR_j) and the best chord of H that
spans m = N - 1 (the vehicle centre). The optimal slope is that chord's. When the centre is a
vertex of the envelope the slope is not unique; like the bisection, take the top of the range.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from vehicle.pose import RestingPose

FloatArray = NDArray[np.float64]


class RestingSolver:
    """Resting poses for height profiles sampled at fixed, uniform, centred track offsets."""

    def __init__(self, x_m: FloatArray, half_width_m: float) -> None:
        x = np.asarray(x_m, dtype=np.float64)
        n = x.size
        if n < 2 or half_width_m <= 0:
            raise ValueError("RestingSolver: need at least two offsets and a positive half width")
        dx = (x[-1] - x[0]) / (n - 1)
        if not (np.allclose(np.diff(x), dx) and abs(x[0] + x[-1]) < 1e-9 * max(1.0, abs(x[0]))):
            raise ValueError("RestingSolver: offsets must be uniform and centred on the vehicle")
        self.x = x
        self.half_width_m = half_width_m
        self._n = n
        m = np.arange(2 * n - 1)
        i = np.arange(n)
        j = m[None, :] - i[:, None]  # (n, 2n-1): the partner of i on anti-diagonal m
        self._diag = np.where((j >= 0) & (j < n), i[:, None] * n + np.clip(j, 0, n - 1), n * n)
        mc = n - 1
        p, q = np.meshgrid(np.arange(mc + 1), np.arange(mc, 2 * n - 1), indexing="ij")
        chord = p < q
        self._p, self._q = p[chord], q[chord]
        span = (self._q - self._p).astype(np.float64)
        self._wq = (mc - self._p) / span  # weight of H_q in the chord's value at the centre
        self._wp = 1.0 - self._wq
        self._run = span * dx
        self._left = np.arange(mc)  # grid points left of the centre, for the vertex case
        self._left_run = (mc - self._left) * dx
        self._mc = mc

    def solve(self, z_left_m: FloatArray, z_right_m: FloatArray) -> RestingPose:
        """Like ``resting_pose(x, z_left, z_right, half_width)`` for (P, N) height arrays."""
        zl = np.asarray(z_left_m, dtype=np.float64)
        zr = np.asarray(z_right_m, dtype=np.float64)
        n = self._n
        if zl.ndim != 2 or zl.shape[1] != n or zr.shape != zl.shape:
            raise ValueError("RestingSolver.solve: heights must be (poses, samples), one shape")
        poses = zl.shape[0]
        unknown = np.isnan(zl).any(axis=1) | np.isnan(zr).any(axis=1)
        if unknown.any():
            zl = np.where(np.isnan(zl), 0.0, zl)
            zr = np.where(np.isnan(zr), 0.0, zr)
        # sums[i*n + j, pose] = hL_i + hR_j, then a -inf row for the anti-diagonals' padding
        sums = np.empty((n * n + 1, poses))
        np.add(zl.T[:, None, :], zr.T[None, :, :], out=sums[:-1].reshape(n, n, poses))
        sums[-1] = -np.inf
        h = sums[self._diag].max(axis=0)  # (2n-1, poses): the max-plus convolution
        value = h[self._p] * self._wp[:, None] + h[self._q] * self._wq[:, None]
        k = np.argmax(value, axis=0)
        cols = np.arange(poses)
        best = value[k, cols]
        a = (h[self._q[k], cols] - h[self._p[k], cols]) / self._run[k]
        # The centre itself on the envelope: every slope in a range is optimal; take its top.
        centre = h[self._mc]
        vertex = centre >= best - 1e-12
        if vertex.any():
            top = ((centre - h[self._left]) / self._left_run[:, None]).min(axis=0)
            a = np.where(vertex, top, a)
        c_left = (zl - a[:, None] * self.x).max(axis=1)
        c_right = (zr - a[:, None] * self.x).max(axis=1)
        z0 = 0.5 * (c_left + c_right)
        b = (c_left - c_right) / (2.0 * self.half_width_m)
        pitch = -np.arctan(a)
        roll = np.arctan2(b, np.sqrt(1.0 + a * a))
        if unknown.any():
            nan = np.where(unknown, np.nan, 0.0)
            return RestingPose(roll + nan, pitch + nan, z0 + nan, a + nan, b + nan)
        return RestingPose(roll, pitch, z0, a, b)
