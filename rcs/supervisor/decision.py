"""The supervisor's output for one step: the command V_d, its bounds, and why."""

from __future__ import annotations

import math
from enum import StrEnum
from typing import NamedTuple

from vehicle.limits import Constraint, Limits, Reason

# restricted_s counts a cycle when the output differs from `none` by more than this (DESIGN.md §6)
RESTRICTED_V_MPS = 1e-3
RESTRICTED_OMEGA_RAD_S = math.radians(0.1)


class StopKind(StrEnum):
    """Why the command is a stop regardless of terrain (counted in ``stopped_s``, not restricted)."""

    FAULT = "fault"  # bad input (NaN, infinity, out of range); latched until neutral
    ESTOP = "estop"
    DEADMAN = "deadman"
    INPUT = "input"  # the operator's input device is missing
    LINK = "link"  # no live authenticated link
    WATCHDOG = "watchdog"  # terrain packets stopped arriving


_STOP_TEXT = {
    StopKind.FAULT: "fault",
    StopKind.ESTOP: "stop: e-stop latched",
    StopKind.DEADMAN: "stop: deadman released",
    StopKind.INPUT: "stop: input device lost",
    StopKind.LINK: "stop: link lost",
    StopKind.WATCHDOG: "stop: terrain packets stopped",
}


class Decision(NamedTuple):
    """One supervisor step.

    ``v_mps``/``omega_rad_s`` is V_d, the command to send: the turnover-free motion closest to the
    operator's (``target_*``: V_cmd clipped to [v_lb, v_d] x [omega_lb, omega_ub]) after the
    acceleration ramp. ``none_*`` is what mode ``none`` targets from the same inputs (V_cmd
    clipped to the vehicle's limits), for the simulator's ``restricted_s``.
    """

    t_s: float
    mode: str
    v_mps: float
    omega_rad_s: float
    v_d_mps: float  # forward bound (the paper's v_d), >= 0
    v_lb_mps: float  # reverse bound, <= 0
    omega_lb_rad_s: float
    omega_ub_rad_s: float
    target_v_mps: float
    target_omega_rad_s: float
    none_v_mps: float
    none_omega_rad_s: float
    reason: Reason  # the constraint that binds (FREE when none does)
    stop: StopKind | None = None
    fault: str = ""  # for StopKind.FAULT: what was wrong
    alarms: tuple[str, ...] = ()
    limits: Limits | None = None  # the full set the mode computed (None when stopped)
    cg_height_m: float = 0.0  # the CG height the bounds used
    degraded: bool = False  # timing budget broken: latency stretched

    @property
    def restricted(self) -> bool:
        """True if the terrain rules changed the operator's command (ramp and vehicle limits aside)."""
        if self.stop is not None:
            return False
        return (
            abs(self.target_v_mps - self.none_v_mps) > RESTRICTED_V_MPS
            or abs(self.target_omega_rad_s - self.none_omega_rad_s) > RESTRICTED_OMEGA_RAD_S
        )

    def describe(self) -> str:
        """One line for the console and the log: ``fault: state.roll_rad is NaN``, ``free``, ..."""
        if self.stop is StopKind.FAULT:
            return f"fault: {self.fault}"
        if self.stop is not None:
            return _STOP_TEXT[self.stop]
        return self.reason.describe()

    @property
    def binding(self) -> Constraint:
        return self.reason.constraint


def events(prev: Decision | None, cur: Decision) -> list[tuple[str, str, dict[str, object]]]:
    """What changed between two consecutive decisions, as (level, event, fields) for the log.

    The core does not log; the daemon calls this after each step and logs the result, so a fault
    or an alarm is logged once when it starts and once when it ends, not every cycle.
    """
    out: list[tuple[str, str, dict[str, object]]] = []
    was_stop = prev.stop if prev is not None else None
    if cur.stop is not was_stop:
        if cur.stop is StopKind.FAULT:
            out.append(("error", "supervisor_fault", {"fault": cur.fault}))
        elif cur.stop is not None:
            out.append(("warning", "supervisor_stop", {"kind": cur.stop.value}))
        if was_stop is not None and cur.stop is None:
            out.append(("info", "supervisor_resumed", {"after": was_stop.value}))
    before = set(prev.alarms) if prev is not None else set()
    now = set(cur.alarms)
    for a in sorted(now - before):
        out.append(("warning", "alarm_raised", {"alarm": a}))
    for a in sorted(before - now):
        out.append(("info", "alarm_cleared", {"alarm": a}))
    if prev is not None and abs(prev.cg_height_m - cur.cg_height_m) >= 0.005:
        out.append(("info", "cg_height_changed", {"cg_height_m": cur.cg_height_m}))
    return out
