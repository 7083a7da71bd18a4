"""Test oracle for vehicle.pose: the resting-pose LP solved by plain bisection.

Slow (32 rounds of numpy calls) and obviously correct: F(a) = max_i(hL_i - a x_i) +
max_j(hR_j - a x_j) is convex in the slope a, so bisecting on the sign of a subgradient finds its
minimum. Any offsets work, even uneven ones. On a flat optimal interval (a balanced rest) it
ends near the interval's top when the contacts are the track ends, as the exact solver does by
rule; elsewhere rounding decides, so tests compare heights there, not attitudes.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from vehicle.pose import MAX_SLOPE, RestingPose

FloatArray = NDArray[np.float64]
_ITERATIONS = 32  # bracket 8 / 2**32: far below any height resolution


def bisection_resting_pose(
    x_m: FloatArray, z_left_m: FloatArray, z_right_m: FloatArray, half_width_m: float
) -> RestingPose:
    """The resting pose of ``vehicle.pose.resting_pose`` by bisection; z are (..., N)."""
    x = np.asarray(x_m, dtype=np.float64)
    zl = np.asarray(z_left_m, dtype=np.float64)
    zr = np.asarray(z_right_m, dtype=np.float64)
    assert x.ndim == 1 and zl.shape[-1] == x.shape[0] and zr.shape == zl.shape
    z = np.stack([zl, zr])  # (2, ..., N)
    unknown = np.isnan(z).any(axis=(0, -1))
    z = np.where(np.isnan(z), 0.0, z)
    shape = zl.shape[:-1]
    lo = np.full(shape, -MAX_SLOPE)
    hi = np.full(shape, MAX_SLOPE)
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


def lp_objective(x_m: FloatArray, zl: FloatArray, zr: FloatArray, slope: FloatArray) -> FloatArray:
    """The LP value for (P, N) heights at given slopes: the sum of the contact heights (lower
    is a better rest)."""
    out: FloatArray = np.max(zl - slope[:, None] * x_m, axis=1) + np.max(
        zr - slope[:, None] * x_m, axis=1
    )
    return out
