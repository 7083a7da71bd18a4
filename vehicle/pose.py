"""Rigid-track resting pose: where a vehicle with two rigid tracks comes to rest on a terrain.

The tracks are two rigid segments at y = +/-W/2 (left, right). Under gravity the body settles so
that the centre (the CG's projection) is as low as it can be while no track point goes below the
terrain. That is the linear programme

    minimise z0  subject to  z0 + a*x_i + b*y_i >= h_i  for every sample under the tracks,

whose optimum rests on the highest terrain points under the tracks (never a least-squares fit:
a rock under one track tilts the whole body). With cL = z0 + b*W/2 and cR = z0 - b*W/2 it splits
into  min_a  max_i(hL_i - a*x_i) + max_j(hR_j - a*x_j), a convex piecewise-linear function of the
slope a, solved here by bisection on its subgradient, vectorised over any number of poses.

Heights are sampled at horizontal distances along and across the heading (small-angle geometry,
the same in the simulator and the MAS terrain model, so the two agree).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

_MAX_SLOPE = 4.0  # |dz/dx| of 76 degrees; steeper is not terrain a tracked robot rests on
_ITERATIONS = 32  # bracket 8 / 2**32: far below any height resolution


@dataclass(frozen=True)
class RestingPose:
    """Arrays broadcast over the pose axes of the input. NaN where any height under a track is NaN."""

    roll_rad: FloatArray  # positive = left side up
    pitch_rad: FloatArray  # positive = nose down
    z_m: FloatArray  # height of the contact plane under the vehicle centre
    slope_x: FloatArray  # dz/dx of the contact plane along the heading
    slope_y: FloatArray  # dz/dy of the contact plane across it (left positive)


def resting_pose(
    x_m: FloatArray, z_left_m: FloatArray, z_right_m: FloatArray, half_width_m: float
) -> RestingPose:
    """Resting pose on height profiles under the left and right tracks.

    ``x_m`` has shape (N,): sample positions along the track relative to the vehicle centre,
    forward positive. ``z_left_m`` and ``z_right_m`` have shape (..., N).
    """
    x = np.asarray(x_m, dtype=np.float64)
    zl = np.asarray(z_left_m, dtype=np.float64)
    zr = np.asarray(z_right_m, dtype=np.float64)
    if x.ndim != 1 or zl.shape[-1] != x.shape[0] or zr.shape != zl.shape:
        raise ValueError(
            "resting_pose: x_m is (N,), z_left_m and z_right_m are (..., N) of one shape"
        )
    if half_width_m <= 0:
        raise ValueError("resting_pose: half_width_m must be positive")
    z = np.stack([zl, zr])  # (2, ..., N)
    unknown = np.isnan(z).any(axis=(0, -1))
    z = np.where(np.isnan(z), 0.0, z)
    shape = zl.shape[:-1]
    lo = np.full(shape, -_MAX_SLOPE)
    hi = np.full(shape, _MAX_SLOPE)
    for _ in range(_ITERATIONS):
        mid = 0.5 * (lo + hi)
        idx = np.argmax(z - mid[..., None] * x, axis=-1)  # (2, ...)
        grad = -(x[idx[0]] + x[idx[1]])  # a subgradient of the objective at mid
        right = grad > 0  # minimum lies left of mid
        hi = np.where(right, mid, hi)
        lo = np.where(right, lo, mid)
    a = 0.5 * (lo + hi)
    c = np.max(z - a[..., None] * x, axis=-1)  # (2, ...): contact heights under each track centre
    z0 = 0.5 * (c[0] + c[1])
    b = (c[0] - c[1]) / (2.0 * half_width_m)
    pitch = -np.arctan(a)
    roll = np.arctan2(b, np.sqrt(1.0 + a * a))
    nan = np.where(unknown, np.nan, 0.0)
    return RestingPose(roll + nan, pitch + nan, z0 + nan, a + nan, b + nan)


def track_sample_offsets(track_length_m: float, spacing_m: float) -> FloatArray:
    """Evenly spaced sample positions along a track, centred on the vehicle, ends included."""
    n = max(2, int(np.ceil(track_length_m / spacing_m)) + 1)
    return np.linspace(-track_length_m / 2.0, track_length_m / 2.0, n)
