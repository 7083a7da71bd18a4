"""The measured-attitude cut-off: the envelope's last resort. Pure.

Every bound of the envelope is a prediction; this check looks only at what the inclinometer
measures now. It trips when

- the measured attitude is already past a static limit (standing still there tips the robot:
  a_ub < 0, a_lb > 0, (v omega)_ub < 0 or (v omega)_lb > 0 at rest), or
- a roll or pitch rate at least ``roll_rate_dps`` / ``pitch_rate_dps`` would carry the attitude
  past one within ``lookahead_s``: tip onset.

The rates are the inclinometer's (acceleration-compensated) angles differentiated per reading
and low-pass filtered with ``rate_tau_s``. The trip latches; the core turns it into a local
fault (motors stopped, ``Latch.FAULT``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from mas.safety.config import CutoffConfig
from mas.safety.reasons import EnvelopeReason
from vehicle.params import G, VehicleParams
from vehicle.stability import pitch_bounds, roll_bounds


class Trip(NamedTuple):
    reason: EnvelopeReason  # CUTOFF_STATIC or CUTOFF_RATE
    text: str  # one line for the log and the gate's fault reason


def static_margin_g(p: VehicleParams, roll_rad: float, pitch_rad: float) -> float:
    """The smallest of the four eq 25/27 margins at rest (a = 0, v omega = 0), in g."""
    a_lb, a_ub = pitch_bounds(p, roll_rad, pitch_rad)
    vw_lb, vw_ub = roll_bounds(p, roll_rad, pitch_rad)
    return min(a_ub, -a_lb, vw_ub, -vw_lb) / G


class AttitudeCutoff:
    def __init__(self, cfg: CutoffConfig) -> None:
        self.cfg = cfg
        self._thr_roll = math.radians(cfg.roll_rate_dps)
        self._thr_pitch = math.radians(cfg.pitch_rate_dps)
        self._last: tuple[float, float, float] | None = None  # (t, roll, pitch)
        self.roll_rate_rad_s = 0.0
        self.pitch_rate_rad_s = 0.0
        self.tripped: Trip | None = None
        # the run's extremes, for choosing thresholds (docs/envelope.md)
        self.peak_roll_rate_rad_s = 0.0
        self.peak_pitch_rate_rad_s = 0.0
        self.min_margin_g = math.inf
        self.min_ahead_margin_g = math.inf  # margin extrapolated at the rates, whatever they are

    def reset_rates(self) -> None:
        """No usable reading (inclinometer stale or faulty): restart the rate estimate."""
        self._last = None
        self.roll_rate_rad_s = self.pitch_rate_rad_s = 0.0

    def clear(self) -> None:
        """Forget a trip (after the operator dealt with it); the rate estimate restarts."""
        self.tripped = None
        self.reset_rates()

    def update(
        self, now: float, roll_rad: float, pitch_rad: float, p: VehicleParams
    ) -> Trip | None:
        """One inclinometer reading; returns the trip when it happens (once; it then latches)."""
        if not (math.isfinite(now) and math.isfinite(roll_rad) and math.isfinite(pitch_rad)):
            self.reset_rates()
            return None
        self._rates(now, roll_rad, pitch_rad)
        if self.tripped is not None:
            return None
        cfg = self.cfg
        margin = static_margin_g(p, roll_rad, pitch_rad)
        self.min_margin_g = min(self.min_margin_g, margin)
        if margin < -cfg.past_limit_g:
            return self._trip(
                EnvelopeReason.CUTOFF_STATIC,
                f"envelope cut-off: measured attitude past a static limit (roll "
                f"{math.degrees(roll_rad):.1f} deg, pitch {math.degrees(pitch_rad):.1f} deg, "
                f"margin {margin:.3f} g)",
            )
        rr, pr = self.roll_rate_rad_s, self.pitch_rate_rad_s
        t = cfg.lookahead_s
        self.min_ahead_margin_g = min(
            self.min_ahead_margin_g, static_margin_g(p, roll_rad + rr * t, pitch_rad + pr * t)
        )
        fast_roll = abs(rr) >= self._thr_roll
        fast_pitch = abs(pr) >= self._thr_pitch
        if (fast_roll or fast_pitch) and margin < cfg.onset_margin_g:
            ahead = static_margin_g(
                p,
                roll_rad + (rr * t if fast_roll else 0.0),
                pitch_rad + (pr * t if fast_pitch else 0.0),
            )
            if ahead < -cfg.past_limit_g and ahead < margin:
                return self._trip(
                    EnvelopeReason.CUTOFF_RATE,
                    f"envelope cut-off: tip onset (roll rate {math.degrees(rr):.0f} deg/s, "
                    f"pitch rate {math.degrees(pr):.0f} deg/s, margin {margin:.3f} g now, "
                    f"{ahead:.3f} g in {t:g} s)",
                )
        return None

    def _rates(self, now: float, roll: float, pitch: float) -> None:
        last = self._last
        self._last = (now, roll, pitch)
        if last is None:
            return
        dt = now - last[0]
        if dt <= 0.0 or dt > self.cfg.max_gap_s:
            self.roll_rate_rad_s = self.pitch_rate_rad_s = 0.0
            return
        raw_r = (roll - last[1]) / dt
        raw_p = (pitch - last[2]) / dt
        tau = self.cfg.rate_tau_s
        k = 1.0 if tau <= 0.0 else 1.0 - math.exp(-dt / tau)
        self.roll_rate_rad_s += k * (raw_r - self.roll_rate_rad_s)
        self.pitch_rate_rad_s += k * (raw_p - self.pitch_rate_rad_s)
        self.peak_roll_rate_rad_s = max(self.peak_roll_rate_rad_s, abs(self.roll_rate_rad_s))
        self.peak_pitch_rate_rad_s = max(self.peak_pitch_rate_rad_s, abs(self.pitch_rate_rad_s))

    def _trip(self, reason: EnvelopeReason, text: str) -> Trip:
        self.tripped = Trip(reason, text)
        return self.tripped
