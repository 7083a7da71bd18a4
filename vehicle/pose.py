"""Rigid-track resting pose: where a vehicle with two rigid tracks comes to rest on a terrain.

The tracks are two rigid segments at y = +/-W/2 (left, right). Under gravity the body settles so
that the centre (the CG's projection) is as low as it can be while no track point goes below the
terrain. That is the linear programme

    minimise z0  subject to  z0 + a*x_i + b*y_i >= h_i  for every sample under the tracks,

whose optimum rests on the highest terrain points under the tracks (never a least-squares fit:
a rock under one track tilts the whole body). With cL = z0 + b*W/2 and cR = z0 - b*W/2 it splits
into  min_a F(a),  F(a) = max_i(hL_i - a*x_i) + max_j(hR_j - a*x_j) = max_{i,j}(hL_i + hR_j -
a*(x_i + x_j)), a convex piecewise-linear function of the slope a.

Solved exactly, without iterating. On evenly spaced samples centred on the vehicle the sums
x_i + x_j take 2N-1 values u_m = (m - c)*dx (c = N-1), so F(a) = max_m (H_m - a*u_m) with
H_m = max_{i+j=m} (hL_i + hR_j), a max-plus convolution. Lines with u_m < 0 rise with a, those
with u_m > 0 fall, u_c = 0 is flat: the minimum is the highest crossing of a rising and a falling
line (its slope is the optimal a), or H_c where that is at least as high.

Tie-breaking (one rule for every user). In the H_c case the vehicle balances on two contacts
symmetric about its centre (typically the front of one track and the rear of the other, on
twisted ground) and every slope of an interval [a_lo, a_hi] rests equally low. The solver takes
a_hi, the top of the interval: the most nose-up of the equally low rests. H_c within 1e-12 m of
the best crossing counts as this case. Slopes are clamped to |a| <= 4 (76 degrees; steeper is
not terrain a tracked robot rests on).

Heights are sampled at horizontal distances along and across the heading (small-angle geometry,
the same in the simulator and the MAS terrain model, so the two agree). Unknown (NaN) heights
propagate: any NaN under either track makes that whole pose NaN, never flat.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import as_strided
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

MAX_SLOPE = 4.0  # |dz/dx| of 76 degrees
_TIE_M = 1e-12  # H_c this close to the best crossing: the balanced case
_MAX_WORK = 16  # work-buffer sets kept per solver (one per pose count seen)
_MAX_SOLVERS = 8  # solvers cached per thread by resting_pose


@dataclass(frozen=True)
class RestingPose:
    """Arrays broadcast over the pose axes of the input. NaN where any height under a track is NaN."""

    roll_rad: FloatArray  # positive = left side up
    pitch_rad: FloatArray  # positive = nose down
    z_m: FloatArray  # height of the contact plane under the vehicle centre
    slope_x: FloatArray  # dz/dx of the contact plane along the heading
    slope_y: FloatArray  # dz/dy of the contact plane across it (left positive)


class RestingSolver:
    """Resting poses for one set of track sample offsets, with its tables precomputed.

    ``x_m`` (N,) are the sample positions along each track relative to the vehicle centre,
    forward positive; they must be evenly spaced and centred (``track_sample_offsets``).
    Arrays run with the pose axis last, so every reduction runs over a leading axis (numpy
    reduces short inner axes an order of magnitude slower). A solver keeps work buffers between
    calls: use one per thread.
    """

    def __init__(self, x_m: FloatArray, half_width_m: float) -> None:
        x = np.asarray(x_m, dtype=np.float64)
        if x.ndim != 1 or x.size < 2:
            raise ValueError("RestingSolver: x_m must be (N,) with at least two offsets")
        if not half_width_m > 0:
            raise ValueError("RestingSolver: half_width_m must be positive")
        n = x.size
        step = np.diff(x)
        if not (
            step[0] > 0 and np.allclose(step, step[0]) and abs(x[0] + x[-1]) <= 1e-9 * abs(x[0])
        ):
            raise ValueError(
                "RestingSolver: x_m must be evenly spaced, increasing and centred on the vehicle "
                "(use track_sample_offsets)"
            )
        self.x = x
        self.half_width_m = float(half_width_m)
        self.n = n
        c = n - 1
        self._c = c
        u = (np.arange(2 * n - 1) - c) * float(step[0])  # x_i + x_j for i + j = m
        rise = -u[:c]  # |u_m| of the rising lines (m < c)
        fall = u[c + 1 :]  # u_m of the falling lines (m > c)
        den = rise[:, None] + fall[None, :]
        # crossing of rising line m and falling line k, at u = 0: w_rise H_m + w_fall H_k
        self._w_rise = (fall[None, :] / den)[:, :, None]
        self._w_fall = (rise[:, None] / den)[:, :, None]
        self._inv_den = (1.0 / den).ravel()  # slope of that crossing: (H_k - H_m) / den
        self._inv_rise = (1.0 / rise)[:, None]
        self._xcol = x[None, :, None]
        self._half_inv_w = 0.5 / self.half_width_m
        self._work: dict[int, tuple[FloatArray, FloatArray, FloatArray, FloatArray, IntArray]] = {}

    def solve(self, z_left_m: FloatArray, z_right_m: FloatArray) -> RestingPose:
        """Resting poses for heights under the left and right tracks, each of shape (..., N)."""
        zl = np.asarray(z_left_m, dtype=np.float64)
        zr = np.asarray(z_right_m, dtype=np.float64)
        if zl.ndim < 1 or zl.shape[-1] != self.n or zr.shape != zl.shape:
            raise ValueError(
                f"RestingSolver.solve: z_left_m and z_right_m must be (..., {self.n}) of one shape"
            )
        shape = zl.shape[:-1]
        z = np.stack((zl.reshape(-1, self.n).T, zr.reshape(-1, self.n).T))
        p = self.solve_tracks(z)
        return RestingPose(
            p.roll_rad.reshape(shape),
            p.pitch_rad.reshape(shape),
            p.z_m.reshape(shape),
            p.slope_x.reshape(shape),
            p.slope_y.reshape(shape),
        )

    def solve_tracks(self, z_m: FloatArray) -> RestingPose:
        """The fast path: heights ``z_m`` of shape (2, N, P), [0] left and [1] right track, the
        pose axis last; the result's arrays are (P,)."""
        z = np.asarray(z_m, dtype=np.float64)
        if z.ndim != 3 or z.shape[:2] != (2, self.n):
            raise ValueError(f"RestingSolver.solve_tracks: z_m must be (2, {self.n}, poses)")
        c = self._c
        p = z.shape[2]
        if p == 0:
            empty = np.zeros(0)
            return RestingPose(empty, empty, empty, empty, empty)
        skew, band, cross, tmp, cols = self._buffers(p)
        # max-plus convolution: band[i, j] is skew[i, i + j]; the rest of skew stays -inf
        np.add(z[0][:, None, :], z[1][None, :, :], out=band)
        h = skew.max(axis=0)  # (2N-1, P): H_m
        np.multiply(h[:c, None, :], self._w_rise, out=cross)
        np.multiply(h[None, c + 1 :, :], self._w_fall, out=tmp)
        cross += tmp
        flat = cross.reshape(c * c, p)
        best = flat.argmax(axis=0)
        a = h[best % c + (c + 1), cols]
        a -= h[best // c, cols]
        a *= self._inv_den[best]
        hc = h[c]  # every height enters H_c, so it is NaN exactly when the pose is unknown
        balanced = flat[best, cols] <= hc + _TIE_M
        if balanced.any():
            # the top of the optimal interval: the largest slope keeping every rising line <= H_c
            a = np.where(balanced, ((hc - h[:c]) * self._inv_rise).min(axis=0), a)
        a[np.isnan(hc)] = np.nan
        np.clip(a, -MAX_SLOPE, MAX_SLOPE, out=a)
        cont = (z - a * self._xcol).max(axis=1)  # (2, P): contact height under each track centre
        b = cont[0] - cont[1]
        b *= self._half_inv_w
        pitch = -np.arctan(a)
        roll = np.arctan2(b, np.sqrt(1.0 + a * a))
        return RestingPose(roll, pitch, 0.5 * (cont[0] + cont[1]), a, b)

    def _buffers(self, p: int) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, IntArray]:
        """Work arrays for P poses: the skewed sum buffer (its padding is -inf and never
        written), its band view, the crossing tables and the column index."""
        got = self._work.get(p)
        if got is None:
            if len(self._work) >= _MAX_WORK:
                self._work.clear()
            n, c = self.n, self._c
            skew = np.full((n, 2 * n - 1, p), -np.inf)
            s0, s1, s2 = skew.strides
            band: FloatArray = as_strided(skew, shape=(n, n, p), strides=(s0 + s1, s1, s2))
            got = (skew, band, np.empty((c, c, p)), np.empty((c, c, p)), np.arange(p))
            self._work[p] = got
        return got


_local = threading.local()


def resting_pose(
    x_m: FloatArray, z_left_m: FloatArray, z_right_m: FloatArray, half_width_m: float
) -> RestingPose:
    """Resting pose on height profiles under the left and right tracks.

    ``x_m`` has shape (N,): evenly spaced, centred sample positions along the track relative to
    the vehicle centre, forward positive (``track_sample_offsets``). ``z_left_m`` and
    ``z_right_m`` have shape (..., N). The convenience form of ``RestingSolver``: solvers are
    cached per thread by offsets and half width, so repeated calls cost no set-up.
    """
    x = np.asarray(x_m, dtype=np.float64)
    key = (x.tobytes(), float(half_width_m))
    cache: dict[tuple[bytes, float], RestingSolver] | None = getattr(_local, "solvers", None)
    if cache is None:
        cache = _local.solvers = {}
    solver = cache.get(key)
    if solver is None:
        solver = RestingSolver(x, half_width_m)
        if len(cache) >= _MAX_SOLVERS:
            cache.clear()
        cache[key] = solver
    return solver.solve(z_left_m, z_right_m)


def track_sample_offsets(track_length_m: float, spacing_m: float) -> FloatArray:
    """Evenly spaced sample positions along a track, centred on the vehicle, ends included."""
    n = max(2, int(np.ceil(track_length_m / spacing_m)) + 1)
    return np.linspace(-track_length_m / 2.0, track_length_m / 2.0, n)
