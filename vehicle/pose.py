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
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

MAX_SLOPE = 4.0  # |dz/dx| of 76 degrees
_TIE_M = 1e-12  # H_c this close to the best crossing: the balanced case
_CHUNK_ELEMENTS = 1 << 20  # poses per pass: at most ~8 MB of work arrays
_WORK_BYTES = 32 << 20  # work arrays kept per thread, one exact-size set per (N, pose count)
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
    reduces short inner axes an order of magnitude slower). Work arrays are kept between calls
    per thread, so solvers may be shared across threads; many poses at once are solved in
    chunks, so the work arrays stay under ~8 MB.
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
        self._inv_den = (1.0 / den)[:, :, None]
        self._rise3 = rise[:, None, None]
        self._inv_rise = (1.0 / rise)[:, None]
        self._inv_fall = (1.0 / fall)[:, None]
        self._xcol = x[None, :, None]
        # the same tables for solve_few's pose-first layout
        self._inv_den_first = 1.0 / den
        self._rise_first = rise[:, None]
        self._inv_rise_first = (1.0 / rise)[None, :]
        self._xrow = x[None, None, :]
        hiw = 0.5 / self.half_width_m
        self._mix = np.array([[0.5, 0.5], [hiw, -hiw]])  # (cL, cR) -> (z0, b)
        self._chunk = max(1, _CHUNK_ELEMENTS // (n * (2 * n - 1) + 2 * c * c))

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
        p = z.shape[2]
        if p > self._chunk:  # bounded memory: solve in chunks of poses
            parts = [self._solve(z[:, :, i : i + self._chunk]) for i in range(0, p, self._chunk)]
            return RestingPose(*(np.concatenate(f) for f in zip(*parts, strict=True)))
        return RestingPose(*self._solve(z))

    def solve_tracks_rocking(self, z_m: FloatArray) -> tuple[RestingPose, RestingPose | None]:
        """:meth:`solve_tracks`, plus the other end of every balanced pose's interval.

        A balanced pose (two diagonal contacts, twisted ground) rests equally low at every
        slope of [a_lo, a_hi]: the vehicle may rock between the two ends. The first result is
        the tie rule's a_hi (what the simulator uses); the second takes a_lo where a pose is
        balanced and equals the first elsewhere, or is None when no pose is balanced. One
        max-plus convolution serves both. For at most one chunk of poses (the terrain model's
        corridor)."""
        z = np.asarray(z_m, dtype=np.float64)
        if z.ndim != 3 or z.shape[:2] != (2, self.n) or z.shape[2] > self._chunk:
            raise ValueError(
                f"RestingSolver.solve_tracks_rocking: z_m must be (2, {self.n}, poses), at "
                f"most {self._chunk} poses"
            )
        hi, lo = self._solve_ends(z, rocking=True)
        return RestingPose(*hi), (RestingPose(*lo) if lo is not None else None)

    def solve_few(self, z_m: FloatArray) -> RestingPose:
        """:meth:`solve_tracks` for a few poses with the pose axis FIRST: heights (P, 2, N),
        [:, 0] left and [:, 1] right track; the result's arrays are (P,).

        The same arithmetic element by element (so bit-identical results), laid out so that the
        inner loops run along the N samples instead of the P poses: for the simulator's few
        poses per motor tick this runs about twice as fast as the pose-last layout, which wins
        for the terrain model's many poses."""
        z = np.asarray(z_m, dtype=np.float64)
        if z.ndim != 3 or z.shape[1:] != (2, self.n):
            raise ValueError(f"RestingSolver.solve_few: z_m must be (poses, 2, {self.n})")
        p = z.shape[0]
        if p == 0:
            return RestingPose(*((np.zeros(0),) * 5))
        c = self._c
        skew, band, cols = _work_buffers_first(self.n, p)
        np.add(z[:, 0, :, None], z[:, 1, None, :], out=band)
        h = skew.max(axis=1)  # (P, 2N-1): H_m
        tmp = np.subtract(h[:, None, c + 1 :], h[:, :c, None])
        tmp *= self._inv_den_first
        cross = np.multiply(tmp, self._rise_first)
        cross += h[:, :c, None]
        flat = cross.reshape(p, c * c)
        best = flat.argmax(axis=1)  # NaN first, as in _solve_ends
        a = tmp.reshape(p, c * c)[cols, best]
        hc = h[:, c]
        balanced = flat[cols, best] <= hc + _TIE_M
        if balanced.any():
            a = np.where(balanced, ((hc[:, None] - h[:, :c]) * self._inv_rise_first).min(axis=1), a)
        np.minimum(np.maximum(a, -MAX_SLOPE, out=a), MAX_SLOPE, out=a)
        # (2, P) contiguous, as _pose has it, so the matrix product takes the same path
        cont = np.ascontiguousarray((z - a[:, None, None] * self._xrow).max(axis=2).T)
        z0, b = self._mix @ cont
        pitch = np.arctan(a)
        np.negative(pitch, out=pitch)
        roll = np.arctan2(b, np.hypot(1.0, a))
        return RestingPose(roll, pitch, z0, a, b)

    def _solve(self, z: FloatArray) -> tuple[FloatArray, ...]:
        """(roll, pitch, z0, a, b) for at most one chunk of poses, heights (2, N, P)."""
        return self._solve_ends(z, rocking=False)[0]

    def _solve_ends(
        self, z: FloatArray, *, rocking: bool
    ) -> tuple[tuple[FloatArray, ...], tuple[FloatArray, ...] | None]:
        """The tie rule's poses, and with ``rocking`` the a_lo poses (None when no pose is
        balanced)."""
        c = self._c
        p = z.shape[2]
        lo: tuple[FloatArray, ...] | None = None
        if p == 0:
            return (np.zeros(0),) * 5, None
        skew, band, cols = _work_buffers(self.n, p)
        # max-plus convolution: band[i, j] is skew[i, i + j]; the rest of skew stays -inf
        np.add(z[0][:, None, :], z[1][None, :, :], out=band)
        h = skew.max(axis=0)  # (2N-1, P): H_m
        # rising line m meets falling line k at slope (H_k - H_m) / den, height H_m + slope r_m
        tmp = np.subtract(h[None, c + 1 :, :], h[:c, None, :])  # fresh arrays come cache-hot
        tmp *= self._inv_den
        cross = np.multiply(tmp, self._rise3)
        cross += h[:c, None, :]
        flat = cross.reshape(c * c, p)
        # NaN heights make NaN crossings, which argmax picks first: an unknown pose gets a NaN
        # slope and so NaN everywhere (tests)
        best = flat.argmax(axis=0)
        a = tmp.reshape(c * c, p)[best, cols]  # the best crossing's slope
        hc = h[c]
        balanced = flat[best, cols] <= hc + _TIE_M
        if balanced.any():
            if rocking:
                # the bottom of the interval: the smallest slope keeping every falling line
                # <= H_c
                a_lo = np.where(balanced, ((h[c + 1 :] - hc) * self._inv_fall).max(axis=0), a)
                lo = self._pose(z, a_lo)
            # the top of the optimal interval: the largest slope keeping every rising line <= H_c
            a = np.where(balanced, ((hc - h[:c]) * self._inv_rise).min(axis=0), a)
        return self._pose(z, a), lo

    def _pose(self, z: FloatArray, a: FloatArray) -> tuple[FloatArray, ...]:
        """(roll, pitch, z0, a, b) resting at slope ``a`` (clamped) on heights (2, N, P)."""
        np.minimum(np.maximum(a, -MAX_SLOPE, out=a), MAX_SLOPE, out=a)
        cont = (z - a * self._xcol).max(axis=1)  # (2, P): contact height under each track centre
        z0, b = self._mix @ cont  # centre height and cross slope
        pitch = np.arctan(a)
        np.negative(pitch, out=pitch)
        roll = np.arctan2(b, np.hypot(1.0, a))
        return roll, pitch, z0, a, b


_local = threading.local()
WorkBuffers = tuple[FloatArray, FloatArray, IntArray]


def _work_buffers(n: int, p: int) -> WorkBuffers:
    """Work arrays for N samples and exactly P poses, kept per thread within a memory budget
    (contiguous exact sizes run ~20 % faster than slices of bigger ones, and solvers built
    later, e.g. by a new terrain model, reuse them): the skewed sum buffer, whose padding is
    -inf and never written, its band view and the column index."""
    work: dict[tuple[int, int], WorkBuffers] | None = getattr(_local, "work", None)
    if work is None:
        work = _local.work = {}
    got = work.get((n, p))
    if got is None:
        size = 8 * p * n * (2 * n - 1)
        used: int = getattr(_local, "work_bytes", 0)
        if used + size > _WORK_BYTES:
            work.clear()
            used = 0
        skew = np.full((n, 2 * n - 1, p), -np.inf)
        s0, s1, s2 = skew.strides
        band = np.ndarray((n, n, p), np.float64, buffer=skew, strides=(s0 + s1, s1, s2))
        got = (skew, band, np.arange(p))
        work[(n, p)] = got
        _local.work_bytes = used + size
    return got


def _work_buffers_first(n: int, p: int) -> WorkBuffers:
    """:func:`_work_buffers` for solve_few's layout: skew (P, N, 2N-1), band[p, i, j] is
    skew[p, i, i + j]."""
    work: dict[tuple[int, int], WorkBuffers] | None = getattr(_local, "work_first", None)
    if work is None:
        work = _local.work_first = {}
    got = work.get((n, p))
    if got is None:
        if len(work) >= 16:  # a few pose counts only (one motor tick's steps + look-ahead)
            work.clear()
        skew = np.full((p, n, 2 * n - 1), -np.inf)
        s0, s1, s2 = skew.strides
        band = np.ndarray((p, n, n), np.float64, buffer=skew, strides=(s0, s1 + s2, s2))
        got = (skew, band, np.arange(p))
        work[(n, p)] = got
    return got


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
