"""Compiled kernels of the resting-pose solver (common.jit; vehicle.pose calls them).

``resting_poses`` is the exact max-plus solve of vehicle.pose's docstring, pose by pose: the
convolution H, the crossings of rising and falling lines, the tie rule and the pose at the chosen
slope, with the same operations in the same order as the numpy formulation it replaced
(tests/vehicle/pose_reference.py keeps that as the reference). For the simulator's 2-3 poses of
36 samples a call takes a few µs instead of ~100 (numpy's per-call cost on small arrays was most
of it), and the terrain model's ~27 poses of 11 samples about as little.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from common.jit import kernel

FloatArray = NDArray[np.float64]

MAX_SLOPE = 4.0  # |dz/dx| of 76 degrees (vehicle.pose.MAX_SLOPE)
TIE_M = 1e-12  # H_c this close to the best crossing: the balanced case (vehicle.pose)


@kernel
def _pose_at(
    z: FloatArray, q: int, x: FloatArray, a: float, hiw: float, out: FloatArray, end: int
) -> None:
    """out[end, :, q] = (roll, pitch, z0, a, b) of pose q resting at slope ``a`` (clamped)."""
    a = min(max(a, -MAX_SLOPE), MAX_SLOPE)
    n = x.shape[0]
    c_left = -np.inf
    c_right = -np.inf
    for i in range(n):  # contact height under each track centre
        c_left = max(c_left, z[q, 0, i] - a * x[i])
        c_right = max(c_right, z[q, 1, i] - a * x[i])
    b = hiw * c_left - hiw * c_right
    out[end, 0, q] = math.atan2(b, math.hypot(1.0, a))
    out[end, 1, q] = -math.atan(a)
    out[end, 2, q] = 0.5 * c_left + 0.5 * c_right
    out[end, 3, q] = a
    out[end, 4, q] = b


@kernel
def resting_poses(
    z: FloatArray,
    x: FloatArray,
    rise: FloatArray,
    fall: FloatArray,
    inv_den: FloatArray,
    half_width_m: float,
    rocking: bool,
) -> tuple[FloatArray, int]:
    """Resting poses on heights ``z`` (P, 2, N) ([:, 0] left, [:, 1] right track) at offsets
    ``x`` (N,); ``rise``/``fall`` (N-1,) are |u_m| of the rising and falling lines, ``inv_den``
    (N-1, N-1) is 1 / (rise_m + fall_k).

    Returns (out, balanced): out (2, 5, P) holds [0] the tie rule's poses (a_hi) and, with
    ``rocking``, [1] the a_lo end of each balanced pose (the a_hi pose elsewhere; without
    ``rocking`` [1] is not written); rows roll, pitch, z0, a, b. ``balanced`` counts the
    balanced poses. A NaN height makes its whole pose NaN."""
    p = z.shape[0]
    n = x.shape[0]
    c = n - 1
    out = np.empty((2, 5, p))
    h = np.empty(2 * n - 1)
    hiw = 0.5 / half_width_m
    balanced = 0
    for q in range(p):
        unknown = False
        for t in range(2):
            for i in range(n):
                if math.isnan(z[q, t, i]):
                    unknown = True
        if unknown:
            out[:, :, q] = np.nan
            continue
        # max-plus convolution: H_m = max_{i+j=m} (hL_i + hR_j)
        h[:] = -np.inf
        for i in range(n):
            zl = z[q, 0, i]
            for j in range(n):
                h[i + j] = max(h[i + j], zl + z[q, 1, j])
        # the highest crossing of rising line m and falling line k (the first on ties)
        best = -np.inf
        a = 0.0
        for m in range(c):
            hm = h[m]
            r = rise[m]
            for k in range(c):
                slope = (h[c + 1 + k] - hm) * inv_den[m, k]
                cross = slope * r + hm
                if cross > best:
                    best = cross
                    a = slope
        hc = h[c]
        a_hi = a
        a_lo = a
        if best <= hc + TIE_M:
            balanced += 1
            # the top of the optimal interval: the largest slope keeping every rising line
            # <= H_c; the bottom: the smallest keeping every falling line <= H_c
            a_hi = np.inf
            for m in range(c):
                a_hi = min(a_hi, (hc - h[m]) * (1.0 / rise[m]))
            if rocking:
                a_lo = -np.inf
                for k in range(c):
                    a_lo = max(a_lo, (h[c + 1 + k] - hc) * (1.0 / fall[k]))
        _pose_at(z, q, x, a_hi, hiw, out, 0)
        if rocking:
            _pose_at(z, q, x, a_lo, hiw, out, 1)
    return out, balanced


def warm_up() -> None:
    """Every kernel once on the argument types vehicle.pose passes (common.jit.warm_up)."""
    x = np.array([-0.5, 0.0, 0.5])
    rise = np.array([1.0, 0.5])
    fall = rise[::-1].copy()
    inv_den = 1.0 / (rise[:, None] + fall[None, :])
    resting_poses(np.zeros((1, 2, 3)), x, rise, fall, inv_den, 0.25, True)
