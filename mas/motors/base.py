"""The motor driver interface every backend implements, and its status record.

Contract (what the MAS relies on):

- ``open()`` connects and configures, or raises :class:`MotorError` whose message names the
  device and the fix. Nothing moves at open: the first command is zero.
- After open, no method raises for a device problem. Timeouts, a closed port and refused
  commands become a visible fault (``status.state is MotorState.FAULT``); commands then return
  False. A fault latches: the driver does not reconnect or resume by itself. ``reconnect()``
  is the explicit way back (operator action).
- ``stop()`` (zero speed) and ``emergency_stop()`` are attempted even in the fault state,
  as long as the port is still open: stopping is always worth a try.
- Every command written to the device is reported to the command listeners as
  ``(t, left_rpm, right_rpm)`` with ``t`` the monotonic time of the write, so the MAS can
  measure its watchdog latency at the motor interface.
"""

from __future__ import annotations

import abc
import enum
from collections.abc import Callable
from dataclasses import dataclass

import structlog

from mas.motors.codec import FaultFlags

log = structlog.get_logger(__name__)

CommandListener = Callable[[float, float, float], None]


class MotorError(Exception):
    """Opening or configuring the motor controller failed; the message says what and how to fix."""


class MotorState(enum.Enum):
    CLOSED = "closed"
    READY = "ready"
    FAULT = "fault"


@dataclass(frozen=True)
class MotorStatus:
    state: MotorState
    fault: str | None = None  # one line: what went wrong and what to do
    firmware: str = ""
    echo_active: bool = False  # the controller echoed the last successful exchange
    commands_sent: int = 0
    errors: int = 0  # failed exchanges (timeout, "-", wrong answer) since open
    consecutive_errors: int = 0
    garbage_bytes: int = 0
    last_command: tuple[float, float, float] | None = None  # (t, left_rpm, right_rpm)
    fault_flags: FaultFlags = FaultFlags.NONE  # the last ?FF answer

    @property
    def ok(self) -> bool:
        return self.state is MotorState.READY


class MotorDriver(abc.ABC):
    """Left/right track motors. Speeds are motor RPM, signed per motor (see kinematics)."""

    name: str = "abstract"

    def __init__(self) -> None:
        self._listeners: list[CommandListener] = []

    def add_command_listener(self, listener: CommandListener) -> None:
        self._listeners.append(listener)

    def remove_command_listener(self, listener: CommandListener) -> None:
        self._listeners.remove(listener)

    def _emit_command(self, t: float, left_rpm: float, right_rpm: float) -> None:
        for listener in list(self._listeners):
            try:
                listener(t, left_rpm, right_rpm)
            except Exception:  # a broken listener must not stop the motors being commanded
                log.exception("motor_command_listener_failed", listener=repr(listener))

    @property
    @abc.abstractmethod
    def status(self) -> MotorStatus: ...

    @abc.abstractmethod
    async def open(self) -> None:
        """Connect, configure, command zero. Raises MotorError."""

    @abc.abstractmethod
    async def close(self) -> None:
        """Command zero (best effort) and release the device."""

    @abc.abstractmethod
    async def set_speeds(self, left_rpm: float, right_rpm: float) -> bool:
        """Command both motors; True when the controller acknowledged both."""

    @abc.abstractmethod
    async def read_speeds(self) -> tuple[float, float] | None:
        """Measured (left_rpm, right_rpm), or None when unavailable."""

    @abc.abstractmethod
    async def read_faults(self) -> FaultFlags | None:
        """The controller's fault flags, or None when unavailable."""

    @abc.abstractmethod
    async def stop(self) -> bool:
        """Command zero speed on both motors (the controller ramps down at its deceleration)."""

    @abc.abstractmethod
    async def emergency_stop(self) -> bool:
        """The controller's emergency stop (power stage off) until release_emergency_stop()."""

    @abc.abstractmethod
    async def release_emergency_stop(self) -> bool:
        """Release the emergency stop (an explicit operator action, never automatic)."""

    async def command_and_read(
        self, left_rpm: float, right_rpm: float
    ) -> tuple[bool, tuple[float, float] | None]:
        """One control cycle: command both motors and read the measured speeds.

        Backends may do both in one exchange (the RoboteQ driver writes the two ``!S`` and the
        ``?S`` together). Returns (acknowledged, measured or None)."""
        ok = await self.set_speeds(left_rpm, right_rpm)
        return ok, await self.read_speeds()

    async def reconnect(self) -> None:
        """Close and open again: the explicit way out of a fault. Raises MotorError."""
        await self.close()
        await self.open()

    async def __aenter__(self) -> MotorDriver:
        await self.open()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()
