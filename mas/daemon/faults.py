"""The daemon's local-fault causes and the command gate's FAULT latch.

A cause (``camera``, ``inclinometer``, ``loop``, ``motor``, ``internal``, ``shutdown``) that
appears latches ``MasCore.local_fault``: the robot brakes at the pitch-safe rate and stays
stopped. When every cause the daemon raised has been gone for ``recover_s``, the latch drops
to "not enabled": the robot still does not move until the operator re-enables from neutral
(the command gate's rule), so nothing restarts by itself. A FAULT latched by someone else (the
safety envelope's cut-off) is never cleared here: the daemon only releases a latch it took and
whose reason is still its own.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import structlog

from mas.command_gate import Latch
from mas.core import MasCore
from protocol.messages import FaultFlag

log = structlog.get_logger(__name__)

NEVER_RECOVER = frozenset({"motor", "shutdown", "internal"})  # need an operator / a restart


@dataclass(frozen=True)
class FaultEvent:
    t_s: float
    cause: str
    reason: str


class LocalFaults:
    def __init__(self, core: MasCore, recover_s: float = 1.0) -> None:
        self.core = core
        self.recover_s = recover_s
        self.active: dict[str, str] = {}  # cause -> reason, while the cause lasts
        self._gone_since: float | None = None
        self._owned = False
        self._reason: str | None = None
        self._latched: set[str] = set()  # causes behind the latch now held
        self.events: deque[FaultEvent] = deque(maxlen=200)
        self.count = 0

    def raise_(self, cause: str, reason: str, now: float) -> None:
        """The cause is present now (call every cycle while it lasts; logs on change only)."""
        new = self.active.get(cause) is None
        self.active[cause] = reason
        self._gone_since = None
        gate = self.core.gate
        if new:
            self.count += 1
            self.events.append(FaultEvent(now, cause, reason))
            emit = log.info if cause == "shutdown" else log.error
            emit("local fault: stopping", cause=cause, reason=reason)
        if gate.latch is not Latch.FAULT:
            self._owned = True
            self._latched = set()
        if self._owned and (new or gate.latch is not Latch.FAULT):
            self.core.local_fault(reason, now)
            self._reason = gate.fault_reason
        self._latched.add(cause)

    def clear(self, cause: str, now: float) -> None:
        """The cause is gone now."""
        if self.active.pop(cause, None) is not None:
            log.info("local fault cause gone", cause=cause)
            if not self.active:
                self._gone_since = now

    def update(self, now: float) -> None:
        """Release the latch once every cause has been gone for recover_s."""
        gate = self.core.gate
        if gate.latch is not Latch.FAULT:
            self._owned = False
            self._latched = set()
            return
        if not self._owned or self.active or self._latched & NEVER_RECOVER:
            return
        if self._gone_since is None or now - self._gone_since < self.recover_s:
            return
        if gate.fault_reason != self._reason:
            self._owned = False  # someone else latched a fault since: theirs to clear
            return
        gate.clear_fault()
        log.info(
            "local fault cleared: waiting for the operator to re-enable",
            causes=sorted(self._latched),
        )
        self._owned = False
        self._latched = set()

    def flags(self) -> FaultFlag:
        """Flags only the daemon knows (OR'ed into the core's telemetry flags)."""
        f = FaultFlag.NONE
        if "loop" in self._latched:
            f |= FaultFlag.LOOP_STALL
        return f
