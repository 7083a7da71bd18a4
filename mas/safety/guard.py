"""The robot-side safety envelope: what MasCore calls (issue 9). Pure: ``now`` comes in.

- :meth:`SafetyEnvelope.sense`, once per MAS cycle after the terrain update: remembers the MAS's
  own ``full`` prediction, the measured speed and the (acceleration-compensated) attitude, and
  runs the measured-attitude cut-off, whose trip the core turns into a latched local fault;
- :meth:`SafetyEnvelope.motor`, every motor step while the gate passes a command: computes the
  bounds with ``vehicle.limits.envelope`` (the RCS ``full`` supervisor's own function) on that
  prediction, aged to this instant, with the live CG height, and clamps the command
  (mas.safety.clamp);
- :meth:`SafetyEnvelope.take_cycle_report`, once per terrain packet: whether the envelope
  changed the command since the last packet, why, and to what (``Telemetry.envelope``).

Counting: ``stats.interventions`` is the number of MAS cycles (terrain packets) in which the
envelope changed the command at least once; ``stats.active_s`` the motor time with a change in
force; ``stats.episodes`` the runs of consecutive changed motor steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

from mas.safety.clamp import Clamp, CommandClamp
from mas.safety.config import EnvelopeConfig
from mas.safety.cutoff import AttitudeCutoff, Trip
from mas.safety.reasons import EnvelopeReason
from vehicle.limits import Constraint, LimitOptions, Limits, MotionState, Reason, envelope
from vehicle.params import VehicleParams
from vehicle.prediction import SampleFlag, TerrainPrediction, TerrainStatus

_NEVER_S = 1e6  # age of "no prediction yet": far beyond stale
_EPS_V = 1e-3  # as vehicle.limits: the intended direction is reverse below -1 mm/s


@dataclass
class EnvelopeStats:
    interventions: int = 0  # MAS cycles with at least one changed command
    active_s: float = 0.0  # motor time with a changed command
    episodes: int = 0  # runs of consecutive changed motor steps
    steps: int = 0  # changed motor steps
    cutoffs: int = 0  # measured-attitude cut-off trips
    by_reason: dict[str, int] = field(default_factory=dict)  # changed motor steps per reason


class CycleReport(NamedTuple):
    """What the next terrain packet says about the envelope (``Telemetry.envelope``)."""

    active: bool  # changed the command since the last packet (or the cut-off is latched)
    reason: EnvelopeReason
    v_mps: float  # the command as the envelope let it through (0 after a cut-off)
    omega_rad_s: float


_QUIET = CycleReport(False, EnvelopeReason.NONE, 0.0, 0.0)


class SafetyEnvelope:
    def __init__(
        self,
        params: VehicleParams,
        cfg: EnvelopeConfig | None = None,
        *,
        age_step_s: float = 0.05,
    ) -> None:
        self.params = params
        self.cfg = cfg or EnvelopeConfig()
        self._opts = self.cfg.limit_options()
        self._stock = LimitOptions()  # the RCS `full` supervisor's defaults
        self.clamp = CommandClamp(self.cfg)
        self.cutoff = AttitudeCutoff(self.cfg.cutoff)
        self.stats = EnvelopeStats()
        self.limits: Limits | None = None  # the last motor step's bounds
        self._p_h = params
        # before the first cycle there is no prediction at all: no motion (as a sensor fault)
        self._pred = TerrainPrediction.unknown(TerrainStatus.FAULT)
        self._sense_t: float | None = None
        self._v = 0.0
        self._att = (0.0, 0.0)
        self._in_episode = False
        self._cycle: CycleReport = _QUIET
        self._age_step_s = age_step_s
        self._cache: dict[tuple[bool, bool, int], Limits] = {}

    @property
    def tripped(self) -> Trip | None:
        """The latched cut-off, if it tripped."""
        return self.cutoff.tripped

    # --- per MAS cycle --------------------------------------------------------------------------

    def sense(
        self,
        now: float,
        prediction: TerrainPrediction,
        v_mps: float,
        attitude: tuple[float, float] | None,
        cg_height_m: float,
    ) -> Trip | None:
        """Remember this cycle's prediction and state; returns the cut-off's trip when it trips.

        ``attitude`` is the inclinometer's reading, or None when it gave none this cycle. The
        prediction's CURRENT sample, when measured, carries the acceleration-compensated
        attitude the terrain model used; that is what the bounds and the cut-off use.
        """
        if cg_height_m != self._p_h.cg_height_m:
            self._p_h = self.params.with_cg_height(cg_height_m)
        self._pred = prediction if _finite(prediction) else _GARBAGE
        self._sense_t = now
        self._cache.clear()
        self._v = v_mps if math.isfinite(v_mps) else 0.0
        att = _compensated(prediction, attitude)
        if att is None:
            self.cutoff.reset_rates()
            return None
        self._att = att
        trip = self.cutoff.update(now, att[0], att[1], self._p_h)
        if trip is not None:
            self.stats.cutoffs += 1
        return trip

    def take_cycle_report(self) -> CycleReport:
        """The envelope's part of the terrain packet being sent; starts the next cycle's."""
        trip = self.cutoff.tripped
        if trip is not None:
            return CycleReport(True, trip.reason, 0.0, 0.0)
        rep, self._cycle = self._cycle, _QUIET
        if rep.active:
            self.stats.interventions += 1
        return rep

    # --- per motor step -------------------------------------------------------------------------

    def bounds(self, now: float, v_intended_mps: float, *, stock: bool = False) -> Limits:
        """The envelope's limits for a motor step at ``now`` (``stock``: with the RCS
        supervisor's default options, the second analysis).

        The prediction is aged to the end of the current age slot (``age_step_s``, half a
        cycle by default: the step at the sense itself is aged 0, (0, q] is aged q, (q, 2q]
        2q, ...), so one computation covers every motor step in the slot, conservatively by at
        most one slot; the bounds depend on the intended speed only through its
        direction. Cached per cycle, slot, direction and analysis.
        """
        reverse = v_intended_mps < -_EPS_V
        if self._sense_t is None:
            slot, age = -1, _NEVER_S
        else:
            slot = max(0, math.ceil((now - self._sense_t) / self._age_step_s - 1e-9))
            age = slot * self._age_step_s
        key = (stock, reverse, slot)
        lim = self._cache.get(key)
        if lim is None:
            roll, pitch = self._att
            state = MotionState(self._v, roll, pitch, v_intended_mps, age)
            lim = envelope(self._p_h, self._pred, state, self._stock if stock else self._opts)
            self._cache[key] = lim
        return lim

    def motor(self, now: float, dt_s: float, v_cmd: float, w_cmd: float, v_out: float) -> Clamp:
        """Clamp the gate's command for a ramp whose output is ``v_out`` now."""
        lim = self.bounds(now, v_cmd)
        if not _finite_limits(lim):  # never let a NaN bound wave a command through
            lim = _stop_limits(self._p_h.a_c_mps2)
        self.limits = lim
        c = self.clamp.apply(
            self._p_h,
            lim,
            dt_s,
            v_cmd,
            w_cmd,
            v_out,
            lambda: self.bounds(now, v_cmd, stock=True),
        )
        st = self.stats
        if c.changed:
            st.steps += 1
            st.active_s += max(0.0, dt_s)
            label = c.reason.label
            st.by_reason[label] = st.by_reason.get(label, 0) + 1
            if not self._in_episode:
                st.episodes += 1
            self._cycle = CycleReport(True, c.reason, c.report_v_mps, c.report_omega_rad_s)
        self._in_episode = c.changed
        return c

    def idle(self) -> None:
        """The gate passes no command (stopped or stopping): nothing to clamp."""
        self.clamp.reset()
        self._in_episode = False


_GARBAGE = TerrainPrediction.unknown(TerrainStatus.FAULT)  # a prediction with non-finite values


def _finite(p: TerrainPrediction) -> bool:
    return all(
        math.isfinite(x) for x in (p.unknown_distance_m, p.sensed_distance_m, p.known_behind_m)
    ) and all(s.is_finite() for s in p.samples)


def _finite_limits(lim: Limits) -> bool:
    return all(math.isfinite(x) for x in lim[:6])


def _stop_limits(a_c: float) -> Limits:
    """Stop, no turning, braking at a_c (as vehicle.limits does for a terrain fault)."""
    fault = Reason(Constraint.TERRAIN_FAULT)
    return Limits(0.0, 0.0, 0.0, 0.0, -a_c, a_c, fault, fault, fault, fault)


def _compensated(
    prediction: TerrainPrediction, attitude: tuple[float, float] | None
) -> tuple[float, float] | None:
    if attitude is None:
        return None
    s = prediction.samples[0] if prediction.samples else None
    if s is not None and s.flags & SampleFlag.CURRENT and not s.flags & SampleFlag.REMEMBERED:
        return s.roll_rad, s.pitch_rad
    return attitude
