"""The supervisor: operator command + terrain prediction + measured state -> command V_d.

Sans-IO: ``step`` takes ``now`` and values and returns a :class:`Decision`; it reads no clock,
touches no device and does not log (structlog pulls in asyncio): the daemon logs what
:func:`rcs.supervisor.decision.events` reports between consecutive decisions. It keeps the little
state a controller needs: the last command (for the acceleration ramp), the timing-budget
counter, the inclinometer filter and the fault latch.
"""

from __future__ import annotations

import math

from rcs.supervisor.config import Mode, SupervisorConfig
from rcs.supervisor.decision import Decision, StopKind
from rcs.supervisor.inputs import Intent, Measured, check_inputs
from vehicle.inclinometer import AttitudeCompensator
from vehicle.limits import Constraint, Limits, MotionState, Reason, envelope
from vehicle.params import VehicleParams
from vehicle.prediction import SampleFlag, TerrainPrediction, TerrainSample
from vehicle.tables import paper_sample, table_limits

_FREE = Reason(Constraint.FREE)
_NEUTRAL_V_MPS = 1e-3
_NEUTRAL_OMEGA_RAD_S = math.radians(0.1)


class Supervisor:
    """One supervisor per RCS; call :meth:`step` on each terrain packet (and on input changes)."""

    def __init__(
        self,
        mode: Mode | str,
        params: VehicleParams,
        options: SupervisorConfig | None = None,
        *,
        cycle_s: float = 0.1,
    ) -> None:
        self.mode = Mode(mode)
        self._full = self.mode is Mode.FULL
        self._mode_value = self.mode.value  # Enum .value is a property: ~0.5 us a read
        self.params = params
        self.options = options or SupervisorConfig()
        self.cycle_s = cycle_s
        self._params_h = params  # params with the live CG height, rebuilt only when it changes
        self._w_max = params.omega_max_rad_s
        self._v_prev = 0.0  # the last command sent: the ramp starts from it (0 at start-up)
        self._t_prev: float | None = None
        self._budget_bad = 0
        self._budget_good = 0
        self._degraded = False
        # the inclinometer's acceleration error, through its own filter (vehicle.inclinometer),
        # removed once per new reading (steps between packets reuse it)
        self._compensator = AttitudeCompensator(self.options.inclinometer_tau_s)
        self._reading: tuple[float, float, float, float, float | None] | None = None
        self._reading_t = 0.0
        self._attitude_now = (0.0, 0.0)
        self._fault: str | None = None  # latched fault, cleared by a neutral command
        self._last_terrain: TerrainPrediction | None = None

    @property
    def fault(self) -> str | None:
        """The latched fault, if any (cleared when the operator returns to neutral)."""
        return self._fault

    def step(
        self,
        now: float,
        intended: Intent,
        terrain: TerrainPrediction | None,
        state: Measured,
    ) -> Decision:
        """One decision; never raises on bad input (that is a fault that commands zero)."""
        problem = check_inputs(self.params, now, intended, terrain, state)
        if problem is None and self._t_prev is not None and now < self._t_prev:
            problem = f"now = {now:g} is before the previous step ({self._t_prev:g})"
        if problem is not None:
            self._fault = problem
            t = now if isinstance(now, (int, float)) and math.isfinite(now) else self._t_prev
            return self._stopped(t or 0.0, StopKind.FAULT, problem, ())
        dt = self.cycle_s if self._t_prev is None else min(now - self._t_prev, self.cycle_s)
        self._t_prev = now
        if self._fault is not None:
            if (
                abs(intended.v_mps) > _NEUTRAL_V_MPS
                or abs(intended.omega_rad_s) > _NEUTRAL_OMEGA_RAD_S
            ):
                return self._stopped(
                    now, StopKind.FAULT, f"{self._fault} (latched: return to neutral)", ()
                )
            self._fault = None
        if terrain is not self._last_terrain:  # count the budget per packet, not per step
            self._last_terrain = terrain
            self._update_budget(state)
        alarms: tuple[str, ...] = ("timing_budget",) if self._degraded else ()
        p = self._vehicle(state.cg_height_m)
        stop = self._stop_kind(intended, terrain, state)
        if stop is not None:
            if stop in (StopKind.WATCHDOG, StopKind.LINK):
                alarms = (*alarms, stop.value)
            return self._stopped(now, stop, "", alarms, p)
        assert terrain is not None  # _stop_kind stops without a prediction
        w_max = self._w_max
        none_v = _clip(intended.v_mps, -p.v_rev_max_mps, p.v_max_mps)
        none_w = _clip(intended.omega_rad_s, -w_max, w_max)
        limits = self._limits(p, terrain, state, none_v, now)
        target_v = _clip(none_v, limits.v_lb_mps, limits.v_ub_mps)
        path_w = none_w * _path_share(target_v, none_v, state.v_mps) if self._full else none_w
        # A paper-mode interval can be empty (C1/C2): clip to hi, then to the vehicle's range.
        target_w = _clip(_clip(path_w, limits.omega_lb_rad_s, limits.omega_ub_rad_s), -w_max, w_max)
        if self._full:
            acc_lb, acc_ub = limits.accel_lb_mps2, limits.accel_ub_mps2
        else:
            acc_lb, acc_ub = -p.a_c_mps2, p.a_c_mps2
        v_out = _clip(target_v, self._v_prev + acc_lb * dt, self._v_prev + acc_ub * dt)
        self._v_prev = v_out
        return Decision(
            now,
            self._mode_value,
            v_out,
            target_w,
            limits.v_ub_mps,
            limits.v_lb_mps,
            limits.omega_lb_rad_s,
            limits.omega_ub_rad_s,
            target_v,
            target_w,
            none_v,
            none_w,
            _binding(limits, none_v, none_w, target_v, target_w),
            None,
            "",
            alarms,
            limits,
            p.cg_height_m,
            self._degraded,
        )

    # --- pieces ------------------------------------------------------------------------------

    def _limits(
        self, p: VehicleParams, terrain: TerrainPrediction, m: Measured, v_cmd: float, now: float
    ) -> Limits:
        if self._full:
            roll, pitch = self._attitude(m, now)
            ms = MotionState(
                m.v_mps,
                roll,
                pitch,
                v_cmd,
                m.terrain_age_s,
                m.ta_s + m.rtt_s,
                self._degraded,
            )
            return envelope(p, terrain, ms, self.options)
        mode = self.mode
        if mode is Mode.PAPER:
            return table_limits(p, paper_sample(p, terrain), m.v_mps)
        if mode is Mode.INCLINOMETER:
            here = TerrainSample(0.0, m.roll_rad, m.pitch_rad, SampleFlag.CURRENT)
            return table_limits(p, here, m.v_mps)
        w = p.omega_max_rad_s
        return Limits(-p.v_rev_max_mps, p.v_max_mps, -w, w, -p.a_c_mps2, p.a_c_mps2)

    def _attitude(self, m: Measured, now: float) -> tuple[float, float]:
        """The inclinometer attitude with its acceleration error removed (DESIGN.md §3).

        The MAS sends the raw reading (its own terrain model compensates its copy), so this is
        the one compensation on the RCS side. It runs once per new reading: the steps between
        two packets see the same reading and reuse the result. Without a measured a it takes
        dv/dt between consecutive readings, as the MAS does from odometry."""
        if not self.options.compensate_inclinometer:
            return m.roll_rad, m.pitch_rad
        reading = (m.v_mps, m.omega_rad_s, m.roll_rad, m.pitch_rad, m.a_mps2)
        prev = self._reading
        if reading == prev:
            return self._attitude_now
        dt = now - self._reading_t if prev is not None else 0.0
        a = m.a_mps2
        if a is None:
            a = (m.v_mps - prev[0]) / dt if prev is not None and dt > 1e-6 else 0.0
        vw = m.v_mps * m.omega_rad_s
        self._attitude_now = self._compensator.compensate(dt, m.roll_rad, m.pitch_rad, a, vw)
        self._reading, self._reading_t = reading, now
        return self._attitude_now

    def _vehicle(self, cg_height_m: float | None) -> VehicleParams:
        h = self.params.cg_height_m if cg_height_m is None else cg_height_m
        if h != self._params_h.cg_height_m:
            self._params_h = self.params.with_cg_height(h)
            self._w_max = self._params_h.omega_max_rad_s
        return self._params_h

    def _stop_kind(
        self, intended: Intent, terrain: TerrainPrediction | None, m: Measured
    ) -> StopKind | None:
        if intended.estop:
            return StopKind.ESTOP
        if not intended.input_ok:
            return StopKind.INPUT
        if not m.link_ok:
            return StopKind.LINK
        if terrain is None or m.terrain_age_s > self.options.terrain_timeout_s:
            return StopKind.WATCHDOG
        if not intended.deadman:
            return StopKind.DEADMAN
        return None

    def _update_budget(self, m: Measured) -> None:
        """Eq 1: T_s > T_a + 2 T_d. Broken repeatedly -> degrade until it holds again for a while."""
        if m.ta_s + m.rtt_s >= self.cycle_s:
            self._budget_bad += 1
            self._budget_good = 0
            if not self._degraded and self._budget_bad >= self.options.budget_violations:
                self._degraded = True
        else:
            self._budget_good += 1
            self._budget_bad = 0
            if self._degraded and self._budget_good >= self.options.budget_recover:
                self._degraded = False

    def _stopped(
        self,
        now: float,
        kind: StopKind,
        fault: str,
        alarms: tuple[str, ...],
        p: VehicleParams | None = None,
    ) -> Decision:
        """Command zero now; the MAS brings the vehicle to rest under its pitch-safe deceleration."""
        self._v_prev = 0.0
        h = (p or self._params_h).cg_height_m
        return Decision(
            now,
            self._mode_value,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            _FREE,
            kind,
            fault,
            alarms,
            None,
            h,
            self._degraded,
        )


_PATH_MIN_V = 0.05  # m/s: slower commands are turns on the spot, not a path to keep


def _path_share(v: float, v_path: float, v_now: float) -> float:
    """The share of ``v_path`` that ``v`` is, for slowing down along the same path: full mode
    scales omega with it, so a speed limit keeps the operator's curvature.

    Clipping v alone would tighten the turn (omega / v grows as v falls): the corridor the MAS
    evaluates on that tighter arc curls further out of the camera's view, the known distance
    shrinks, v is cut again, and the robot spirals to a stop on benign ground. Commands slower
    than _PATH_MIN_V are turns on the spot and keep their omega. A cut to v = 0 brakes along the
    path (no turn while moving, ``v_now``); once standing, the closest safe motion to the
    operator's is the turn on the spot, which also brings new ground into view (without it the
    robot would wait for ever before a hole in the map)."""
    if abs(v_path) < _PATH_MIN_V:
        return 1.0
    share = v / v_path
    if share >= 1.0:
        return 1.0
    if share <= 0.0:
        return 1.0 if abs(v_now) < _PATH_MIN_V else 0.0
    return share


def _clip(x: float, lo: float, hi: float) -> float:
    """min(max(x, lo), hi) without the builtin calls (hot path); hi wins if lo > hi."""
    x = lo if x < lo else x
    return hi if x > hi else x


def _binding(lim: Limits, none_v: float, none_w: float, target_v: float, target_w: float) -> Reason:
    """The limit that changed the command (v first), or FREE when the command passed unchanged."""
    if target_v < none_v:
        return lim.v_reason
    if target_v > none_v:
        return lim.v_rev_reason
    if target_w < none_w:
        return lim.omega_ub_reason
    if target_w > none_w:
        return lim.omega_lb_reason
    return _FREE
