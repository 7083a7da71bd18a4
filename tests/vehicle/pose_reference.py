"""The numpy formulation of vehicle.pose's exact solver that the compiled kernel replaced
(vehicle.kernels.resting_poses), kept as the reference the kernel is tested against.

Pose axis last, whole-array operations: the max-plus convolution through a skewed buffer, every
crossing of a rising and a falling line at once, argmax (NaN first), the tie rule.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

MAX_SLOPE = 4.0
TIE_M = 1e-12


def reference_poses(
    x: FloatArray, half_width_m: float, z: FloatArray
) -> tuple[tuple[FloatArray, ...], tuple[FloatArray, ...] | None]:
    """Heights z (2, N, P): the tie rule's (roll, pitch, z0, a, b) and the a_lo poses (None
    when no pose is balanced)."""
    n = x.size
    c = n - 1
    p = z.shape[2]
    step = float(x[1] - x[0])
    u = (np.arange(2 * n - 1) - c) * step
    rise, fall = -u[:c], u[c + 1 :]
    inv_den = (1.0 / (rise[:, None] + fall[None, :]))[:, :, None]
    skew = np.full((n, 2 * n - 1, p), -np.inf)
    s0, s1, s2 = skew.strides
    band = np.ndarray((n, n, p), np.float64, buffer=skew, strides=(s0 + s1, s1, s2))
    np.add(z[0][:, None, :], z[1][None, :, :], out=band)
    h = skew.max(axis=0)  # (2N-1, P): H_m
    tmp = (h[None, c + 1 :, :] - h[:c, None, :]) * inv_den
    cross = tmp * rise[:, None, None] + h[:c, None, :]
    flat = cross.reshape(c * c, p)
    best = flat.argmax(axis=0)
    cols = np.arange(p)
    a = tmp.reshape(c * c, p)[best, cols]
    hc = h[c]
    balanced = flat[best, cols] <= hc + TIE_M
    lo = None
    if balanced.any():
        a_lo = np.where(balanced, ((h[c + 1 :] - hc) * (1.0 / fall)[:, None]).max(axis=0), a)
        lo = _pose(x, half_width_m, z, a_lo)
        a = np.where(balanced, ((hc - h[:c]) * (1.0 / rise)[:, None]).min(axis=0), a)
    return _pose(x, half_width_m, z, a), lo


def _pose(
    x: FloatArray, half_width_m: float, z: FloatArray, a: FloatArray
) -> tuple[FloatArray, ...]:
    a = np.minimum(np.maximum(a, -MAX_SLOPE), MAX_SLOPE)
    cont = (z - a * x[None, :, None]).max(axis=1)  # (2, P)
    hiw = 0.5 / half_width_m
    z0, b = np.array([[0.5, 0.5], [hiw, -hiw]]) @ cont
    return np.arctan2(b, np.hypot(1.0, a)), -np.arctan(a), z0, a, b
