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

from common import jit
from vehicle import kernels

FloatArray = NDArray[np.float64]

MAX_SLOPE = kernels.MAX_SLOPE  # |dz/dx| of 76 degrees
_CHUNK_ELEMENTS = 1 << 20  # sets RestingSolver._chunk (the former work arrays' bound)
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
    forward positive; they must be evenly spaced and centred (``track_sample_offsets``). The
    solve is a compiled kernel (vehicle.kernels, pose by pose, a few µs a pose), warmed up when
    the first solver is built; solvers hold no per-call state and may be shared across threads.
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
        self.x = np.ascontiguousarray(x)
        self.half_width_m = float(half_width_m)
        self.n = n
        c = n - 1
        u = (np.arange(2 * n - 1) - c) * float(step[0])  # x_i + x_j for i + j = m
        self._rise = np.ascontiguousarray(-u[:c])  # |u_m| of the rising lines (m < c)
        self._fall = np.ascontiguousarray(u[c + 1 :])  # u_m of the falling lines (m > c)
        self._inv_den = 1.0 / (self._rise[:, None] + self._fall[None, :])
        # the most poses solve_tracks_rocking takes (the bound of the former work arrays; the
        # terrain model decides by it which of the two it calls)
        self._chunk = max(1, _CHUNK_ELEMENTS // (n * (2 * n - 1) + 2 * c * c))
        jit.warm_up("vehicle.kernels")  # once per process: no compile in a later cycle

    def solve(self, z_left_m: FloatArray, z_right_m: FloatArray) -> RestingPose:
        """Resting poses for heights under the left and right tracks, each of shape (..., N)."""
        zl = np.asarray(z_left_m, dtype=np.float64)
        zr = np.asarray(z_right_m, dtype=np.float64)
        if zl.ndim < 1 or zl.shape[-1] != self.n or zr.shape != zl.shape:
            raise ValueError(
                f"RestingSolver.solve: z_left_m and z_right_m must be (..., {self.n}) of one shape"
            )
        shape = zl.shape[:-1]
        z = np.stack((zl.reshape(-1, self.n), zr.reshape(-1, self.n)), axis=1)
        out = self._solve(z, rocking=False)[0][0]
        return RestingPose(*(f.reshape(shape) for f in out))

    def solve_tracks(self, z_m: FloatArray) -> RestingPose:
        """Heights ``z_m`` of shape (2, N, P), [0] left and [1] right track, the pose axis
        last (the terrain model's layout); the result's arrays are (P,)."""
        z = np.asarray(z_m, dtype=np.float64)
        if z.ndim != 3 or z.shape[:2] != (2, self.n):
            raise ValueError(f"RestingSolver.solve_tracks: z_m must be (2, {self.n}, poses)")
        return RestingPose(*self._solve(z.transpose(2, 0, 1), rocking=False)[0][0])

    def solve_tracks_rocking(self, z_m: FloatArray) -> tuple[RestingPose, RestingPose | None]:
        """:meth:`solve_tracks`, plus the other end of every balanced pose's interval.

        A balanced pose (two diagonal contacts, twisted ground) rests equally low at every
        slope of [a_lo, a_hi]: the vehicle may rock between the two ends. The first result is
        the tie rule's a_hi (what the simulator uses); the second takes a_lo where a pose is
        balanced and equals the first elsewhere, or is None when no pose is balanced. One
        max-plus convolution serves both. For at most ``_chunk`` poses (the terrain model's
        corridor)."""
        z = np.asarray(z_m, dtype=np.float64)
        if z.ndim != 3 or z.shape[:2] != (2, self.n) or z.shape[2] > self._chunk:
            raise ValueError(
                f"RestingSolver.solve_tracks_rocking: z_m must be (2, {self.n}, poses), at "
                f"most {self._chunk} poses"
            )
        out, balanced = self._solve(z.transpose(2, 0, 1), rocking=True)
        return RestingPose(*out[0]), (RestingPose(*out[1]) if balanced else None)

    def solve_few(self, z_m: FloatArray) -> RestingPose:
        """:meth:`solve_tracks` with the pose axis FIRST: heights (P, 2, N), [:, 0] left and
        [:, 1] right track (the simulator's layout); the result's arrays are (P,)."""
        z = np.asarray(z_m, dtype=np.float64)
        if z.ndim != 3 or z.shape[1:] != (2, self.n):
            raise ValueError(f"RestingSolver.solve_few: z_m must be (poses, 2, {self.n})")
        return RestingPose(*self._solve(z, rocking=False)[0][0])

    def _solve(self, z: FloatArray, *, rocking: bool) -> tuple[FloatArray, int]:
        """The kernel on heights (P, 2, N): ((2, 5, P) poses, balanced count)."""
        out: tuple[FloatArray, int] = kernels.resting_poses(
            np.ascontiguousarray(z),
            self.x,
            self._rise,
            self._fall,
            self._inv_den,
            self.half_width_m,
            rocking,
        )
        return out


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
