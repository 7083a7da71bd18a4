"""The position-to-velocity matcher M and its exact inverse: the ONE place both live.

The joystick gives a logical position x in [-1, 1] per axis (forward / left positive, after the
device's axis directions are applied). M maps it to V_cmd; its inverse maps velocity bounds back
to the joystick positions where the reflective force's walls go (eq 30-32):

    f1(v_d)          = 10^4 * M_v^-1(v_d)
    f2(w_lb, w_ub)   = 10^4 * (M_w^-1(hi) + M_w^-1(lo)) / 2
    f3(w_lb, w_ub)   = 10^4 * (M_w^-1(hi) - M_w^-1(lo)) / 2
    with hi = min(w_ub, w_max), lo = max(w_lb, -w_max)

With the linear matcher (expo 0, no dead zone) these are exactly eq 31 and 32. M is, in order:
a dead zone (|x| <= dz -> 0, the rest rescaled to [0, 1]: the joystick's calibrated flat zone
belongs here so that the walls land where the stick really commands the bound), the usual RC expo
curve e(q) = (1 - k) q + k q^3 (finer control near neutral, same end points; its inverse is the
real root of a cubic, in closed form), and the scale: v_max forward, v_rev_max in reverse,
omega_max for turning.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

DX_FULL = 10_000.0  # DirectX condition range: positions, offsets and forces in [-1e4, 1e4]


def _expo(q: float, k: float) -> float:
    return (1.0 - k) * q + k * q * q * q


def _expo_inverse(y: float, k: float) -> float:
    """The x with (1 - k) x + k x^3 = y (monotonic, so exactly one real root), to machine precision."""
    if k == 0.0:
        return y
    if k == 1.0:
        return math.copysign(abs(y) ** (1.0 / 3.0), y)
    if k < 1e-4:
        x = y  # nearly linear: the closed form would overflow, Newton from y converges at once
    else:
        # x^3 + p x + q = 0 with p = (1 - k) / k > 0, q = -y / k: the hyperbolic solution
        p = (1.0 - k) / k
        q = -y / k
        x = (
            -2.0
            * math.sqrt(p / 3.0)
            * math.sinh(math.asinh(1.5 * q / p * math.sqrt(3.0 / p)) / 3.0)
        )
    for _ in range(2):  # polish (the closed form loses a few ulps)
        x -= ((1.0 - k) * x + k * x * x * x - y) / ((1.0 - k) + 3.0 * k * x * x)
    return x


@dataclass(frozen=True)
class AxisMatcher:
    """One axis: x in [-1, 1] -> velocity, scaled by ``pos_scale`` for x >= 0, ``neg_scale`` below."""

    pos_scale: float
    neg_scale: float
    expo: float = 0.0
    dead_zone: float = 0.0

    def __post_init__(self) -> None:
        if not (self.pos_scale > 0 and self.neg_scale > 0):
            raise ValueError("scales must be positive")
        if not 0.0 <= self.expo <= 1.0:
            raise ValueError(f"expo must lie in [0, 1], got {self.expo}")
        if not 0.0 <= self.dead_zone < 1.0:
            raise ValueError(f"dead_zone must lie in [0, 1), got {self.dead_zone}")

    def velocity(self, x: float) -> float:
        """M(x). Positions beyond +/-1 are clamped: a stick cannot ask for more than full scale."""
        x = max(-1.0, min(1.0, x))
        dz = self.dead_zone
        if abs(x) <= dz:
            return 0.0
        q = math.copysign((abs(x) - dz) / (1.0 - dz), x)
        e = _expo(q, self.expo)
        return e * (self.pos_scale if e >= 0.0 else self.neg_scale)

    def position(self, v: float) -> float:
        """M^-1(v), exact outside the dead zone (v = 0 maps to the centre). Not clamped:
        velocities beyond full scale map beyond +/-1 (eq 31-32 then leave the DirectX range and
        the caller clamps, DESIGN.md §3)."""
        q = _expo_inverse(v / (self.pos_scale if v >= 0.0 else self.neg_scale), self.expo)
        if q == 0.0:
            return 0.0
        dz = self.dead_zone
        return math.copysign(dz + abs(q) * (1.0 - dz), q)


@dataclass(frozen=True)
class Matcher:
    """Both axes: Y (translational velocity v) and X (rotational velocity omega)."""

    v: AxisMatcher
    omega: AxisMatcher

    @staticmethod
    def for_vehicle(
        v_max_mps: float,
        v_rev_max_mps: float,
        omega_max_rad_s: float,
        *,
        expo: float = 0.0,
        dead_zone_v: float = 0.0,
        dead_zone_omega: float = 0.0,
    ) -> Matcher:
        return Matcher(
            AxisMatcher(v_max_mps, v_rev_max_mps, expo, dead_zone_v),
            AxisMatcher(omega_max_rad_s, omega_max_rad_s, expo, dead_zone_omega),
        )

    def command(self, x_v: float, x_omega: float) -> tuple[float, float]:
        """V_cmd = (v, omega) for logical stick positions."""
        return self.v.velocity(x_v), self.omega.velocity(x_omega)

    def f1(self, v_d: float) -> float:
        """Eq 30's Y-axis offset: the stick position (DX units) that commands v_d."""
        return DX_FULL * self.v.position(v_d)

    def f2_f3(self, omega_lb: float, omega_ub: float) -> tuple[float, float]:
        """Eq 31 and 32 (and their nonlinear form): X-axis offset and deadband, DX units, unclamped."""
        w_max = self.omega.pos_scale
        hi = self.omega.position(min(omega_ub, w_max))
        lo = self.omega.position(max(omega_lb, -w_max))
        return DX_FULL * 0.5 * (hi + lo), DX_FULL * 0.5 * (hi - lo)
