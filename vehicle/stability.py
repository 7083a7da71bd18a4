"""Quasi-static turnover model: terrain parameters (eq 22-24), bounds (eq 26, 28, 29), stability
margins (eq 25, 27) and the control classification of Table 2 and Table 3.

Every function takes radians and SI units and is exact to the paper's formulas; safety margins
are the caller's business (the supervisor applies them on top).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

from vehicle.params import G, VehicleParams


def terrain_params(roll_rad: float, pitch_rad: float) -> tuple[float, float, float]:
    """(k_Xb, k_Yb, k_Zb): the up vector Z_u expressed in {B} (eq 22-24)."""
    cp = math.cos(pitch_rad)
    return (-math.sin(pitch_rad), math.sin(roll_rad) * cp, math.cos(roll_rad) * cp)


def pitch_bounds(p: VehicleParams, roll_rad: float, pitch_rad: float) -> tuple[float, float]:
    """(a_lb, a_ub) in m/s^2 from eq 26: the accelerations that keep both track ends loaded."""
    kx, _, kz = terrain_params(roll_rad, pitch_rad)
    lever = p.track_length_m / (2.0 * p.cg_height_m)
    return (-G * (lever * kz + kx), G * (lever * kz - kx))


def roll_bounds(p: VehicleParams, roll_rad: float, pitch_rad: float) -> tuple[float, float]:
    """((v*omega)_lb, (v*omega)_ub) in m/s^2 from eq 28: the lateral loads that keep both tracks loaded."""
    _, ky, kz = terrain_params(roll_rad, pitch_rad)
    lever = (p.track_width_m / 2.0) / p.cg_height_m
    return (-G * (ky + lever * kz), -G * (ky - lever * kz))


def reach_speed(p: VehicleParams, v_mps: float, distance_m: float) -> float:
    """s(d) = min(sqrt(v^2 + 2 a_c d), v_limit): the fastest the vehicle can be on arriving at d.

    Eq 29 uses it with d = D_tr; v_limit is v_max forward and v_rev_max in reverse (DESIGN.md §3).
    """
    limit = p.v_max_mps if v_mps >= 0 else p.v_rev_max_mps
    return min(math.sqrt(v_mps * v_mps + 2.0 * p.a_c_mps2 * max(0.0, distance_m)), limit)


def omega_bounds(
    p: VehicleParams, vw_lb: float, vw_ub: float, v_mps: float, distance_m: float | None = None
) -> tuple[float, float]:
    """(omega_lb, omega_ub) in rad/s from eq 29, with the reverse fix of DESIGN.md §3.

    Forward, v*omega in [L, U] gives omega in [L/s, U/s]; in reverse (v < 0) the sign of v flips
    the interval: omega in [-U/s, -L/s]. ``distance_m`` defaults to D_tr as in the paper.
    """
    s = reach_speed(p, v_mps, p.d_tr_m if distance_m is None else distance_m)
    if v_mps >= 0:
        return (vw_lb / s, vw_ub / s)
    return (-vw_ub / s, -vw_lb / s)


class PitchCase(StrEnum):
    """Table 2 cases, named as in the ``rcs bounds`` contract."""

    NONE = "none"
    POTENTIAL_CW = "potential_cw"
    POTENTIAL_CCW = "potential_ccw"
    ABSOLUTE = "absolute"


class PitchAction(StrEnum):
    """What Table 2 asks of v_d when the vehicle will be on that terrain."""

    FREE = "free"  # accelerate, hold or brake at a_c
    HOLD = "hold"  # no acceleration (a_ub < a_c): maintain the current v or slow down
    STOP = "stop"  # stop before arriving


class RollRegion(StrEnum):
    """Table 3 regions."""

    A = "A"
    B1 = "B1"
    B2 = "B2"
    C1 = "C1"
    C2 = "C2"


def classify_pitch(a_lb: float, a_ub: float, a_c: float) -> tuple[PitchCase, PitchAction]:
    """Table 2, first match top to bottom (DESIGN.md §3)."""
    if a_ub < -a_c or a_lb > a_c:
        return PitchCase.ABSOLUTE, PitchAction.STOP
    if a_ub < 0:  # must decelerate: the paper's -a_c <= a_ub < 0 row
        return PitchCase.POTENTIAL_CW, PitchAction.STOP
    if a_ub < a_c:
        return PitchCase.POTENTIAL_CW, PitchAction.HOLD
    if a_lb > -a_c:  # it cannot brake there, so it must not arrive
        return PitchCase.POTENTIAL_CCW, PitchAction.STOP
    return PitchCase.NONE, PitchAction.FREE


def classify_roll(omega_lb: float, omega_ub: float, omega_max: float) -> RollRegion:
    """Table 3, first match top to bottom. Units only need to agree (rad/s or deg/s)."""
    if omega_ub < -omega_max:
        return RollRegion.C1
    if omega_lb > omega_max:
        return RollRegion.C2
    if omega_ub < omega_max:
        return RollRegion.B1
    if omega_lb > -omega_max:
        return RollRegion.B2
    return RollRegion.A


def statically_unstable(a_lb: float, a_ub: float, vw_lb: float, vw_ub: float) -> bool:
    """True where standing still (a = 0, v*omega = 0) is already outside the bounds: no-go terrain."""
    return a_ub < 0 or a_lb > 0 or vw_ub < 0 or vw_lb > 0


@dataclass(frozen=True)
class Bounds:
    """All raw bounds at one attitude, for one speed (the ``rcs bounds`` answer)."""

    a_lb: float
    a_ub: float
    vw_lb: float
    vw_ub: float
    omega_lb_rad_s: float
    omega_ub_rad_s: float
    pitch_case: PitchCase
    pitch_action: PitchAction
    roll_region: RollRegion
    static_nogo: bool


def bounds_at(
    p: VehicleParams,
    roll_rad: float,
    pitch_rad: float,
    v_mps: float,
    distance_m: float | None = None,
) -> Bounds:
    """Eq 26, 28 and 29 at one attitude and speed, classified by Table 2 and Table 3."""
    a_lb, a_ub = pitch_bounds(p, roll_rad, pitch_rad)
    vw_lb, vw_ub = roll_bounds(p, roll_rad, pitch_rad)
    w_lb, w_ub = omega_bounds(p, vw_lb, vw_ub, v_mps, distance_m)
    case, action = classify_pitch(a_lb, a_ub, p.a_c_mps2)
    region = classify_roll(w_lb, w_ub, p.omega_max_rad_s)
    return Bounds(
        a_lb,
        a_ub,
        vw_lb,
        vw_ub,
        w_lb,
        w_ub,
        case,
        action,
        region,
        statically_unstable(a_lb, a_ub, vw_lb, vw_ub),
    )


TURNOVER_KINDS = ("pitch_backward", "pitch_forward", "roll_right", "roll_left")


@dataclass(frozen=True)
class Margins:
    """The four quasi-static inequalities of eq 25 and 27 as margins in units of g (negative = tipping)."""

    pitch_backward: float  # (a_ub - a) / g
    pitch_forward: float  # (a - a_lb) / g
    roll_right: float  # ((v*omega)_ub - v*omega) / g
    roll_left: float  # (v*omega - (v*omega)_lb) / g

    @property
    def minimum(self) -> float:
        return min(self.pitch_backward, self.pitch_forward, self.roll_right, self.roll_left)

    @property
    def worst_kind(self) -> str:
        """The turnover kind of the smallest margin (meaningful when it is negative)."""
        values = (self.pitch_backward, self.pitch_forward, self.roll_right, self.roll_left)
        return TURNOVER_KINDS[values.index(min(values))]


def margins(
    p: VehicleParams, roll_rad: float, pitch_rad: float, a_mps2: float, vw_mps2: float
) -> Margins:
    """Stability margins at a true attitude, acceleration a and lateral load v*omega."""
    a_lb, a_ub = pitch_bounds(p, roll_rad, pitch_rad)
    vw_lb, vw_ub = roll_bounds(p, roll_rad, pitch_rad)
    return Margins(
        (a_ub - a_mps2) / G, (a_mps2 - a_lb) / G, (vw_ub - vw_mps2) / G, (vw_mps2 - vw_lb) / G
    )
