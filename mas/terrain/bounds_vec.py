"""Eq 26 and 28, Table 2 and Table 3 over arrays of attitudes, for ranking many predicted poses.

``vehicle.stability`` is the reference (scalar, ``math``); this is the same algebra in numpy, so a
corridor of 40 poses costs tens of microseconds instead of hundreds. tests/terrain check that the
two agree on every attitude.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vehicle.params import G, VehicleParams

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class BoundsArrays:
    a_lb: FloatArray
    a_ub: FloatArray
    vw_lb: FloatArray
    vw_ub: FloatArray
    omega_lb: FloatArray  # rad/s, eq 29 at each sample's own distance
    omega_ub: FloatArray

    def static_margin(self) -> FloatArray:
        """min of the four margins at a = 0, v*omega = 0, in units of g (vehicle.margins)."""
        return (
            np.minimum(np.minimum(self.a_ub, -self.a_lb), np.minimum(self.vw_ub, -self.vw_lb)) / G
        )


@dataclass(frozen=True)
class StopClasses:
    """Which samples fall in each class that says "stop before arriving" (or hold)."""

    nogo: BoolArray  # statically unstable (DESIGN.md §3 turning-only regions)
    absolute: BoolArray  # Table 2 absolute
    must_decelerate: BoolArray  # Table 2: a_ub < 0
    hold: BoolArray  # Table 2 potential CW: no acceleration
    potential_ccw: BoolArray  # Table 2: cannot brake there
    c1: BoolArray  # Table 3
    c2: BoolArray

    def any_stop(self) -> BoolArray:
        return (
            self.nogo
            | self.absolute
            | self.must_decelerate
            | self.potential_ccw
            | self.c1
            | self.c2
        )


def bounds_arrays(
    p: VehicleParams,
    roll_rad: FloatArray,
    pitch_rad: FloatArray,
    v_mps: float | FloatArray,
    distance_m: FloatArray,
) -> BoundsArrays:
    """Eq 26, 28 and 29 (with the reverse fix) for each (roll, pitch, speed, distance)."""
    cp = np.cos(pitch_rad)
    kx = -np.sin(pitch_rad)
    ky = np.sin(roll_rad) * cp
    kz = np.cos(roll_rad) * cp
    lp = p.track_length_m / (2.0 * p.cg_height_m)
    lr = (p.track_width_m / 2.0) / p.cg_height_m
    a_lb = -G * (lp * kz + kx)
    a_ub = G * (lp * kz - kx)
    vw_lb = -G * (ky + lr * kz)
    vw_ub = -G * (ky - lr * kz)
    v = np.asarray(v_mps, dtype=np.float64)
    fwd = v >= 0
    limit = np.where(fwd, p.v_max_mps, p.v_rev_max_mps)
    s = np.minimum(np.sqrt(v * v + 2.0 * p.a_c_mps2 * np.maximum(distance_m, 0.0)), limit)
    # reversing flips the interval: v*omega in [L, U] -> omega in [-U/s, -L/s]
    w_lb = np.where(fwd, vw_lb, -vw_ub) / s
    w_ub = np.where(fwd, vw_ub, -vw_lb) / s
    return BoundsArrays(a_lb, a_ub, vw_lb, vw_ub, w_lb, w_ub)


def stop_classes(p: VehicleParams, b: BoundsArrays) -> StopClasses:
    """Table 2 and Table 3, first match top to bottom, as boolean masks (vehicle.classify_*)."""
    a_c = p.a_c_mps2
    w_max = p.omega_max_rad_s
    absolute = (b.a_ub < -a_c) | (b.a_lb > a_c)
    must = ~absolute & (b.a_ub < 0)
    hold = ~absolute & ~must & (b.a_ub < a_c)
    ccw = ~absolute & ~must & ~hold & (b.a_lb > -a_c)
    c1 = b.omega_ub < -w_max
    c2 = ~c1 & (b.omega_lb > w_max)
    nogo = (b.a_ub < 0) | (b.a_lb > 0) | (b.vw_ub < 0) | (b.vw_lb > 0)
    return StopClasses(nogo, absolute, must, hold, ccw, c1, c2)
