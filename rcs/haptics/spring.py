"""Reflective force (eq 30-32, Table 4) as DirectX condition parameters, from a supervisor decision.

Logical orientation: Y positive = stick pushed to drive forward, X positive = stick to turn left.
The device's own axis directions are applied afterwards by :func:`oriented` (config).

- Y (v): a one-sided wall above v_d: offset f1(v_d), deadband 10^2, positive side coefficient and
  saturation 10^4, negative side 0 (Table 4 / §5.2).
- X (omega): a channel around [omega_lb, omega_ub]: offset f2, deadband f3, both sides 10^4.
Offsets are clamped to +/-10^4 and deadbands to [0, 10^4]: in C1/C2 eq 31-32 leave that range
(at roll 35 deg and h 0.70, f2 = -15625 and f3 = -5625 with standard g) and a negative deadband
packed into a u16 would wrap to "no force" exactly when a stop is needed.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

from rcs.haptics.matcher import DX_FULL, Matcher


class SpringParams(NamedTuple):
    """One axis of a DirectX condition effect (DICONDITION), DX units."""

    center: float  # lOffset, [-1e4, 1e4]
    deadband: float  # lDeadBand, [0, 1e4]
    right_coeff: float  # lPositiveCoefficient, [-1e4, 1e4]
    left_coeff: float  # lNegativeCoefficient
    right_saturation: float  # dwPositiveSaturation, [0, 1e4]
    left_saturation: float  # dwNegativeSaturation

    def clamped(self) -> SpringParams:
        """Every field inside its DirectX range (Table 4)."""
        return SpringParams(
            _clip(self.center, -DX_FULL, DX_FULL),
            _clip(self.deadband, 0.0, DX_FULL),
            _clip(self.right_coeff, -DX_FULL, DX_FULL),
            _clip(self.left_coeff, -DX_FULL, DX_FULL),
            _clip(self.right_saturation, 0.0, DX_FULL),
            _clip(self.left_saturation, 0.0, DX_FULL),
        )

    def inverted(self) -> SpringParams:
        """The same spring on an axis whose raw direction is reversed: centre negated, the right and
        left coefficients and saturations swapped."""
        return SpringParams(
            -self.center,
            self.deadband,
            self.left_coeff,
            self.right_coeff,
            self.left_saturation,
            self.right_saturation,
        )

    def force(self, q: float) -> float:
        """Eq 30: the force (DX units) at stick position q, what the device computes for a spring.

        Positive q beyond the deadband is pushed back by -k_PC (q - (offset + W)), negative q by
        -k_NC (q - (offset - W)), each limited by its saturation.
        """
        upper = self.center + self.deadband
        lower = self.center - self.deadband
        if q > upper:
            f = -self.right_coeff / DX_FULL * (q - upper)
            return _clip(f, -self.right_saturation, self.right_saturation)
        if q < lower:
            f = -self.left_coeff / DX_FULL * (q - lower)
            return _clip(f, -self.left_saturation, self.left_saturation)
        return 0.0


class AxisSprings(NamedTuple):
    """Condition [0] is the X axis (omega), condition [1] the Y axis (v)."""

    x: SpringParams
    y: SpringParams


# Table 4 values of the paper's §5.2
V_DEADBAND_DX = 100.0
FULL_COEFF_DX = DX_FULL
FULL_SATURATION_DX = DX_FULL


def reflect(
    matcher: Matcher,
    v_d_mps: float,
    omega_lb_rad_s: float,
    omega_ub_rad_s: float,
    *,
    coeff: float = FULL_COEFF_DX,
    saturation: float = FULL_SATURATION_DX,
    v_deadband: float = V_DEADBAND_DX,
) -> AxisSprings:
    """Eq 30-32 for the given bounds, logical orientation, clamped to the DirectX ranges."""
    # SpringParams(...).clamped() of both axes, each field clipped once (no interim tuples)
    f2, f3 = matcher.f2_f3(omega_lb_rad_s, omega_ub_rad_s)
    k = _clip(coeff, -DX_FULL, DX_FULL)
    sat = _clip(saturation, 0.0, DX_FULL)
    x = SpringParams(_clip(f2, -DX_FULL, DX_FULL), _clip(f3, 0.0, DX_FULL), k, k, sat, sat)
    y = SpringParams(
        _clip(matcher.f1(v_d_mps), -DX_FULL, DX_FULL),
        _clip(v_deadband, 0.0, DX_FULL),
        k,
        0.0,
        sat,
        0.0,
    )
    return AxisSprings(x, y)


class HasBounds(Protocol):
    """What the reflective force needs from a supervisor Decision."""

    @property
    def v_d_mps(self) -> float: ...
    @property
    def omega_lb_rad_s(self) -> float: ...
    @property
    def omega_ub_rad_s(self) -> float: ...


def reflect_decision(
    matcher: Matcher,
    decision: HasBounds,
    *,
    coeff: float = FULL_COEFF_DX,
    saturation: float = FULL_SATURATION_DX,
    v_deadband: float = V_DEADBAND_DX,
) -> AxisSprings:
    """The force parameters of a supervisor Decision (anything with v_d_mps, omega_lb_rad_s and
    omega_ub_rad_s). A stop has v_d = 0 and omega in [0, 0]: a wall at neutral and a centring
    spring on X, which doubles as the haptic cue that the robot is being stopped."""
    return reflect(
        matcher,
        decision.v_d_mps,
        decision.omega_lb_rad_s,
        decision.omega_ub_rad_s,
        coeff=coeff,
        saturation=saturation,
        v_deadband=v_deadband,
    )


def oriented(springs: AxisSprings, invert_x: bool, invert_y: bool) -> AxisSprings:
    """Logical -> device orientation. Raw Y is positive when the stick is pulled BACK (evdev and
    DirectX) and raw X positive to the right, so a typical joystick inverts both."""
    return AxisSprings(
        springs.x.inverted() if invert_x else springs.x,
        springs.y.inverted() if invert_y else springs.y,
    )


def _clip(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v
