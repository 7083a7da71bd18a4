"""Which command the motors may follow now: the MAS's last line of defence on the link side.

Pure state machine (takes ``now``), used by the daemon and the virtual-time runner alike:

- Nothing moves before the operator enables: at boot, and after every latched stop, the gate
  waits for a *neutral* command (|v|, |omega| near zero) carrying the re-enable flag, which the
  RCS sets only while the operator holds the deadman with the stick at neutral (so a restarted
  or reconnected RCS cannot re-enable the robot while the stick is still pushed).
  Only then do commands drive the motors.
- Only the newest command is applied: the link's anti-replay window tolerates reordering, the
  actuator must not (a command whose sequence is not greater than the last applied is ignored).
- Command watchdog: no accepted command for ``timeout_s`` brings the robot to a controlled stop
  and latches it (``WATCHDOG``); the link returning does not restart anything by itself.
- An e-stop flag latches ``ESTOP``; a lost link latches ``LINK``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

NEUTRAL_V_MPS = 0.02
NEUTRAL_OMEGA_RAD_S = math.radians(2.0)


class Latch(StrEnum):
    NOT_ENABLED = "not_enabled"  # boot: waiting for the first re-enable
    WATCHDOG = "watchdog"
    ESTOP = "estop"
    LINK = "link"
    FAULT = "fault"  # a local fault (sensor, envelope cut-off, loop stall)


@dataclass(frozen=True)
class GateCommand:
    v_mps: float
    omega_rad_s: float
    deadman: bool = True
    estop: bool = False
    reenable: bool = False

    @property
    def neutral(self) -> bool:
        return abs(self.v_mps) <= NEUTRAL_V_MPS and abs(self.omega_rad_s) <= NEUTRAL_OMEGA_RAD_S


@dataclass(frozen=True)
class GateOutput:
    v_mps: float
    omega_rad_s: float
    stopping: bool  # a latched stop is in force: brake at the pitch-safe stop deceleration
    latch: Latch | None


class CommandGate:
    def __init__(self, timeout_s: float = 0.25) -> None:
        if not (math.isfinite(timeout_s) and timeout_s > 0):
            raise ValueError(f"timeout_s: expected a positive number of seconds, got {timeout_s!r}")
        self.timeout_s = timeout_s
        self.latch: Latch | None = Latch.NOT_ENABLED
        self.fault_reason = ""
        self._cmd: GateCommand | None = None
        self._last_seq = -1
        self.last_accepted_t: float | None = None
        self.accepted = 0
        self.rejected_out_of_order = 0
        self.rejected_latched = 0
        self.rejected_bad = 0
        self.watchdog_trips = 0
        self.watchdog_trip_t: float | None = None  # last trip time, for latency measurement

    def offer(self, cmd: GateCommand, seq: int, now: float) -> bool:
        """A command arrived with link sequence ``seq``. True if it is now the one in force."""
        if seq <= self._last_seq:
            self.rejected_out_of_order += 1
            return False
        if not (math.isfinite(cmd.v_mps) and math.isfinite(cmd.omega_rad_s)):
            self.rejected_bad += 1
            return False
        self._last_seq = seq
        self.last_accepted_t = now
        self.accepted += 1
        if cmd.estop:
            self._trip(Latch.ESTOP, now)
            return False
        if self.latch is not None:
            if self.latch is not Latch.FAULT and cmd.neutral and cmd.reenable:
                self.latch = None  # the operator re-enabled from neutral
                self.fault_reason = ""
            else:
                self.rejected_latched += 1
                return False
        self._cmd = cmd
        return True

    def new_session(self) -> None:
        """A new link session: its sequence numbers start again (the latch stays)."""
        self._last_seq = -1

    def link_lost(self, now: float) -> None:
        if self.latch is None:
            self._trip(Latch.LINK, now)

    def fault(self, reason: str, now: float) -> None:
        """A local fault stops the robot and latches until cleared by :meth:`clear_fault`."""
        if self.latch is not Latch.FAULT:
            self._trip(Latch.FAULT, now)
        self.fault_reason = reason

    def clear_fault(self) -> None:
        """The fault's cause is gone: the robot still waits for an operator re-enable."""
        if self.latch is Latch.FAULT:
            self.latch = Latch.NOT_ENABLED
            self.fault_reason = ""

    def output(self, now: float) -> GateOutput:
        """The (v, omega) target the motors may follow now."""
        if (
            self.latch is None
            and self.last_accepted_t is not None
            and now - self.last_accepted_t > self.timeout_s
        ):
            self.watchdog_trips += 1
            self.watchdog_trip_t = now
            self._trip(Latch.WATCHDOG, now)
        if self.latch is not None or self._cmd is None:
            return GateOutput(0.0, 0.0, True, self.latch)
        return GateOutput(self._cmd.v_mps, self._cmd.omega_rad_s, False, None)

    def _trip(self, latch: Latch, now: float) -> None:
        del now
        self.latch = latch
        self._cmd = None
