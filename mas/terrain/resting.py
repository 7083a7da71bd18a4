"""The rigid-track resting pose of vehicle.pose, solved exactly without iteration for many poses.

vehicle.pose.resting_pose bisects min_a [max_i(hL_i - a x_i) + max_j(hR_j - a x_j)] in 32 numpy
steps: exact, but ~1 ms for a corridor, the whole cycle budget. The same objective is
F(a) = max_{i,j} (hL_i + hR_j - a (x_i + x_j)); on evenly spaced, centred samples x_i + x_j takes
2N-1 values u_m, so F(a) = max_m (H_m - a u_m) with H_m = max_{i+j=m} (hL_i + hR_j) (a max-plus
convolution). Lines with u_m < 0 rise with a, those with u_m > 0 fall, u_c = 0 is flat; the
minimum is the highest crossing of a rising and a falling line, or H_c where that is higher.
In that last case the vehicle balances on two contacts symmetric about its centre (typically
the front of one track and the rear of the other, on twisted ground) and every slope of an
interval rests equally low. The bisection then ends at the upper end of that interval whenever
the contacts are the track ends (x_0 + x_{N-1} is exactly 0), and so does this solver; for
symmetric interior contacts rounding decides the bisection's end. tests/terrain check that the
two always find the same height and an optimal attitude, the same one wherever it is unique.

Unknown (NaN) heights propagate: any NaN under a track gives a NaN pose.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from vehicle.pose import RestingPose

FloatArray = NDArray[np.float64]
_MAX_SLOPE = 4.0  # as vehicle.pose


class RestingSolver:
    """Precomputed tables for one set of evenly spaced, centred track sample offsets.

    Arrays are laid out with the pose axis last, so every reduction runs over a leading axis
    (numpy reduces short inner axes an order of magnitude slower).
    """

    def __init__(self, x_m: FloatArray) -> None:
        x = np.asarray(x_m, dtype=np.float64)
        n = x.size
        dx = np.diff(x)
        if n < 2 or not np.allclose(dx, dx[0]) or not np.isclose(x[0], -x[-1]):
            raise ValueError("RestingSolver: x_m must be evenly spaced and centred on 0")
        self.x = x
        self.n = n
        c = n - 1
        self._c = c
        step = float(dx[0])
        u = (np.arange(2 * n - 1) - c) * step  # x_i + x_j for i + j = m
        rise = -u[:c]  # |u_m| of the rising lines (m < c)
        fall = u[c + 1 :]  # u_m of the falling lines (m > c)
        den = rise[:, None] + fall[None, :]
        # crossing value of rising line m and falling line k: w_rise H_m + w_fall H_k
        self._w_rise = (fall[None, :] / den)[:, :, None]
        self._w_fall = (rise[:, None] / den)[:, :, None]
        self._inv_den3 = (1.0 / den)[:, :, None]
        self._buf: dict[int, tuple[FloatArray, NDArray[np.intp]]] = {}
        self._inv_rise = (1.0 / rise)[:, None]
        self._inv_fall = (1.0 / fall)[:, None]
        # H_m = max_i (hL_i + hR_{m-i}): row i of the gather reads hR at m - i, padded
        self._gather = np.arange(2 * n - 1)[None, :] - np.arange(n)[:, None] + c  # (n, 2n-1)
        self._xcol = x[None, :, None]

    def solve(
        self, z_m: FloatArray, half_width_m: float
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(roll, pitch, z) for heights ``z_m`` of shape (2, N, P): [0] left, [1] right track."""
        c = self._c
        p = z_m.shape[2]
        buf = self._buffers(p)
        zr_pad = buf[0]
        zr_pad[c : c + self.n] = z_m[1]
        terms = zr_pad[self._gather]  # (N, 2N-1, P): hR_{m-i}, -inf outside the track
        terms += z_m[0][:, None, :]
        h = terms.max(axis=0)  # (2N-1, P)
        hr = h[:c, None, :]  # rising lines
        hf = h[None, c + 1 :, :]  # falling lines
        hc = h[c]
        cross = hr * self._w_rise
        cross += hf * self._w_fall
        cross = cross.reshape(c * c, p)
        best = cross.argmax(axis=0)
        slopes = hf - hr
        slopes *= self._inv_den3
        a = slopes.reshape(c * c, p)[best, buf[1]]
        crest = cross[best, buf[1]] < hc
        if crest.any():
            # balanced: the upper end of the interval where the rising lines stay <= H_c
            a = np.where(crest, ((hc - h[:c]) * self._inv_rise).min(axis=0), a)
        np.minimum(np.maximum(a, -_MAX_SLOPE, out=a), _MAX_SLOPE, out=a)
        cont = (z_m - a * self._xcol).max(axis=1)  # (2, P): contact height under each track
        b = (cont[0] - cont[1]) * (0.5 / half_width_m)
        pitch = -np.arctan(a)
        roll = np.arctan2(b, np.sqrt(1.0 + a * a))
        return roll, pitch, 0.5 * (cont[0] + cont[1])

    def _buffers(self, p: int) -> tuple[FloatArray, NDArray[np.intp]]:
        """Per pose count: the padded right-track buffer and the column index."""
        got = self._buf.get(p)
        if got is None:
            pad = np.full((3 * self.n - 2, p), -np.inf)
            got = self._buf.setdefault(p, (pad, np.arange(p)))
        return got

    def resting_pose(
        self, z_left_m: FloatArray, z_right_m: FloatArray, half_width_m: float
    ) -> RestingPose:
        """The interface of vehicle.pose.resting_pose (for comparisons): z is (..., N)."""
        zl = np.asarray(z_left_m, dtype=np.float64)
        zr = np.asarray(z_right_m, dtype=np.float64)
        shape = zl.shape[:-1]
        z = np.stack((zl.reshape(-1, self.n).T, zr.reshape(-1, self.n).T))
        roll, pitch, z0 = self.solve(z, half_width_m)
        a = -np.tan(pitch)
        b = np.tan(roll) * np.sqrt(1.0 + a * a)
        return RestingPose(
            roll.reshape(shape),
            pitch.reshape(shape),
            z0.reshape(shape),
            a.reshape(shape),
            b.reshape(shape),
        )
