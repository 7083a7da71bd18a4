"""Clamping a received command to the envelope's limits, at the motor rate. Pure.

The gate's command is the TARGET the a_c ramp (mas.motors.kinematics.TwistLimiter) drives the
tracks towards; this module bounds that target and the ramp's rates with one
:class:`~vehicle.limits.Limits` (the envelope's bounds at this instant):

- speed: v in [v_lb, v_ub]. The RCS ramps its own command down in steps (every T_s/2, one link
  delay late), so a command above the bound is let through while it stays under a braking
  curve that starts ``grace_s * brake`` above the output (or the bound) when the command first
  exceeds the bound, and falls at the allowed braking rate; beyond the curve it is clamped to
  it. The curve lives until it has reached the bound and the command is back inside, so a
  command that hops in and out cannot restart it to creep upwards. An unsupervised command that
  holds its speed is braked ``grace_s`` after crossing the bound (``latency_s`` covers it);
- turn rate: omega in [omega_lb, omega_ub] (widened by ``omega_tolerance_dps``);
- rates (the pitch bounds of the terrain underfoot: Limits.accel_lb/ub): speeding up, |v| may
  not exceed a ceiling that rises at the allowed acceleration and never lies more than
  ``accel * grace_s`` above the output (the RCS's steps pass; a sustained demand is held to
  the bound); slowing down, the ramp brakes at the allowed rate strictly, so neither the
  operator's stop nor the envelope's own braking pitches the robot over downhill, and a
  command below a floor falling at that rate from ``brake * grace_s`` under the output counts
  as changed.

A command that the stock ``full`` analysis of the same data (the RCS supervisor's default
options, ``alternative``) allows is not changed: that analysis's bounds and rates apply to it.
The two analyses are not nested: with tighter margins a marginal sample becomes no-go, the
robot is to stop before it, and what lies beyond is ignored, which can allow a faster turn or
acceleration than the looser analysis. A command is accepted when one complete analysis allows
it, never by mixing the bounds of two.

"Changed" (an intervention) means the target differs from the command by more than 1e-3 m/s or
0.1 deg/s, or the command is beyond the rate ceiling / floor by more than 1e-3 m/s.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

from mas.safety.config import EnvelopeConfig
from mas.safety.reasons import EnvelopeReason, reason_code
from vehicle.limits import Limits
from vehicle.params import VehicleParams

CHANGE_V_MPS = 1e-3  # the DESIGN.md §6 thresholds, as for restricted_s
CHANGE_OMEGA_RAD_S = math.radians(0.1)
_EPS_V = 1e-3  # below this |v| counts as standing (as vehicle.limits)
_NONE = EnvelopeReason.NONE


class Clamp(NamedTuple):
    """One motor step's envelope: the ramp's target and braking rate, and what was changed."""

    v_mps: float  # target for the ramp (bounded, and rate-limited when accelerating)
    omega_rad_s: float
    decel_mps2: float  # braking rate for the ramp this step
    reason: EnvelopeReason  # NONE unless ``changed``
    changed: bool
    report_v_mps: float  # what the telemetry reports: the clamped target, or for a rate
    report_omega_rad_s: float  # limit the speed the motors are held at


class _Rates(NamedTuple):
    accel: float  # fastest |v| may grow, m/s^2
    brake: float  # fastest |v| may fall


class CommandClamp:
    """The speed/turn clamp with its braking-curve state (one per MAS)."""

    def __init__(self, cfg: EnvelopeConfig) -> None:
        self._grace = cfg.grace_s
        self._w_tol = math.radians(cfg.omega_tolerance_dps)
        self._min_brake = cfg.min_brake_mps2
        self._hi_curve: float | None = None  # braking curves while the command is out of bounds
        self._lo_curve: float | None = None
        # rate budget: (ceiling, floor) on |v| for speeding up / slowing down
        self._budget = (math.inf, -math.inf)

    def reset(self) -> None:
        """No command to clamp (the gate is stopping): forget the braking curves."""
        self._hi_curve = self._lo_curve = None
        self._budget = (math.inf, -math.inf)

    def apply(  # noqa: PLR0917 (one positional per input)
        self,
        p: VehicleParams,
        lim: Limits,
        dt_s: float,
        v_cmd: float,
        w_cmd: float,
        v_out: float,
        alternative: Callable[[], Limits] | None = None,
    ) -> Clamp:
        """Bound the command (v_cmd, w_cmd) for a ramp whose output is now ``v_out``.

        ``alternative`` (called only when ``lim`` would bind) gives the stock analysis of the
        same data; a command inside its speed and turn bounds passes under its rates.
        """
        rates = self._rates(p, lim, v_cmd, v_out)
        hi_c, v_t, v_why = self._upper(lim, rates.brake, dt_s, v_cmd, v_out)
        lo_c, v_t, lo_why = self._lower(lim, rates.brake, dt_s, v_cmd, v_t, v_out)
        v_why = lo_why if lo_why is not _NONE else v_why
        w_t, w_why = self._turn(lim, w_cmd)
        v_changed = abs(v_t - v_cmd) > CHANGE_V_MPS
        w_changed = abs(w_t - w_cmd) > CHANGE_OMEGA_RAD_S
        a_c = p.a_c_mps2
        ramped, budget = self._ramp(rates, a_c, dt_s, v_t, w_t, v_out)
        if alternative is not None and (v_changed or w_changed or ramped.changed):
            alt = alternative()
            w_tol = self._w_tol + CHANGE_OMEGA_RAD_S
            if alt.v_lb_mps - CHANGE_V_MPS <= v_cmd <= alt.v_ub_mps + CHANGE_V_MPS and (
                alt.omega_lb_rad_s - w_tol <= w_cmd <= alt.omega_ub_rad_s + w_tol
            ):
                self._hi_curve = self._lo_curve = None  # inside: no episode
                alt_rates = self._rates(p, alt, v_cmd, v_out)
                out, self._budget = self._ramp(alt_rates, a_c, dt_s, v_cmd, w_cmd, v_out)
                return out
        self._hi_curve, self._lo_curve, self._budget = hi_c, lo_c, budget
        if v_changed or w_changed:
            why = v_why if v_changed else w_why
            return Clamp(ramped.v_mps, w_t, rates.brake, why, True, v_t, w_t)
        return ramped

    # --- pieces ---------------------------------------------------------------------------------

    def _rates(self, p: VehicleParams, lim: Limits, v_cmd: float, v_out: float) -> _Rates:
        a_c = p.a_c_mps2
        reverse = v_out < -_EPS_V or (v_out <= _EPS_V and v_cmd < -_EPS_V)
        if reverse:  # travel-frame rates: braking in reverse is dv/dt > 0
            accel, brake = -lim.accel_lb_mps2, lim.accel_ub_mps2
        else:
            accel, brake = lim.accel_ub_mps2, -lim.accel_lb_mps2
        return _Rates(min(a_c, max(0.0, accel)), min(a_c, max(self._min_brake, brake)))

    def _upper(
        self, lim: Limits, brake: float, dt_s: float, v_cmd: float, v_out: float
    ) -> tuple[float | None, float, EnvelopeReason]:
        """The forward bound with its braking curve: (new curve, target, reason)."""
        hi = lim.v_ub_mps
        above = v_cmd > hi + CHANGE_V_MPS  # within the threshold counts as inside
        c = self._hi_curve
        if c is not None:
            c -= brake * dt_s
            if c <= hi and not above:
                c = None
        if not above:
            return c, v_cmd, _NONE
        if c is None:
            c = max(v_out, hi) + brake * self._grace
        allow = c if c > hi else hi
        if v_cmd > allow:
            return c, allow, reason_code(lim.v_reason)
        return c, v_cmd, _NONE

    def _lower(  # noqa: PLR0917
        self, lim: Limits, brake: float, dt_s: float, v_cmd: float, v_t: float, v_out: float
    ) -> tuple[float | None, float, EnvelopeReason]:
        """The reverse bound, mirrored."""
        lo = lim.v_lb_mps
        below = v_cmd < lo - CHANGE_V_MPS
        c = self._lo_curve
        if c is not None:
            c += brake * dt_s
            if c >= lo and not below:
                c = None
        if not below:
            return c, v_t, _NONE
        if c is None:
            c = min(v_out, lo) - brake * self._grace
        allow = c if c < lo else lo
        if v_t < allow:
            return c, allow, reason_code(lim.v_rev_reason)
        return c, v_t, _NONE

    def _turn(self, lim: Limits, w_cmd: float) -> tuple[float, EnvelopeReason]:
        w_lb, w_ub = lim.omega_lb_rad_s - self._w_tol, lim.omega_ub_rad_s + self._w_tol
        if w_cmd > w_ub:
            return w_ub, reason_code(lim.omega_ub_reason)
        if w_cmd < w_lb:
            return w_lb, reason_code(lim.omega_lb_reason)
        return w_cmd, _NONE

    def _ramp(  # noqa: PLR0917
        self, rates: _Rates, a_c: float, dt_s: float, v_t: float, w_t: float, v_out: float
    ) -> tuple[Clamp, tuple[float, float]]:
        """The rates on a target the bounds let through, and the new rate budget.

        Speeding up: the ramp runs at a_c, but |v| may not exceed a ceiling that rises at the
        allowed acceleration and never lies more than ``accel * grace_s`` above the output, so
        the RCS's half-cycle steps pass while a sustained demand is held to ``accel``. Slowing
        down: the ramp brakes at the allowed rate, strictly (hard braking downhill is the
        pitch-forward turnover); a command below a floor that falls at that rate from
        ``brake * grace_s`` under the output is flagged as changed.
        """
        accel, brake = rates
        speed = abs(v_out)
        up_prev, down_prev = self._budget
        grace = self._grace
        up = min(up_prev + accel * dt_s, speed + accel * grace)
        down = max(down_prev - brake * dt_s, speed - brake * grace)
        budget = (max(up, speed), min(down, speed))
        if v_t > v_out >= 0.0 or v_t < v_out <= 0.0:  # speeding up
            ceiling = budget[0]
            if abs(v_t) > ceiling and accel < a_c:
                target = math.copysign(ceiling, v_t)
                changed = abs(v_t) - ceiling > CHANGE_V_MPS
                why = EnvelopeReason.ACCEL_PITCH if changed else _NONE
                return Clamp(target, w_t, brake, why, changed, target, w_t), budget
        elif v_out != 0.0 and brake < a_c:  # slowing down (or reversing: to zero first)
            goal = abs(v_t) if v_t * v_out > 0.0 else 0.0
            if budget[1] - goal > CHANGE_V_MPS:
                held = v_out - math.copysign(min(speed - goal, brake * dt_s), v_out)
                why = EnvelopeReason.BRAKE_PITCH
                return Clamp(v_t, w_t, brake, why, True, held, w_t), budget
        return Clamp(v_t, w_t, brake, _NONE, False, v_t, w_t), budget
