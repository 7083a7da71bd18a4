"""The ``roboteq`` backend: a RoboteQ dual-channel controller over a serial port (115200 8N1).

pyserial-asyncio-fast opens and closes the port in an executor, so the event loop never
blocks on the device. One exchange runs at a time: the command bytes go out in one write
(the monotonic time of that write is what the command listeners get), then the driver waits
for one ``+``/``-`` or answer per command, whether the controller echoes or not.

On open: ``^ECHOF 1`` (optional), ``?FID``, ``^RWD``, ``^MAC``/``^MDEC`` per channel, zero
speed, ``?FF``. The e-stop is never released automatically: if the controller is latched in
emergency stop, it stays so until the operator calls ``release_emergency_stop``.
"""

from __future__ import annotations

import asyncio
import contextlib
import errno
import math
import time
from collections import deque
from collections.abc import Callable, Sequence

import serial
import serial_asyncio_fast
import structlog

from mas.motors import codec
from mas.motors.base import MotorDriver, MotorError, MotorState, MotorStatus
from mas.motors.codec import FaultFlags, Reply, ReplyKind
from mas.motors.config import MotorsConfig
from mas.motors.kinematics import DriveGeometry

log = structlog.get_logger(__name__)

ACK = ""  # expectation: "+" (an answer is expected by its name instead)
OPEN_TIMEOUT_S = 0.5  # configuration right after enumeration can be slower than driving
CLOSE_TIMEOUT_S = 1.0


def describe_open_error(port: str, exc: BaseException) -> str:
    """One line naming the port, the cause and the fix, for a failed open."""
    code = getattr(exc, "errno", None)
    if code is None and isinstance(exc.__cause__, OSError):
        code = exc.__cause__.errno
    if code == errno.ENOENT:
        return (
            f"motor controller port {port} does not exist. Fix: check the controller's USB "
            "cable and power (`ls -l /dev/serial/by-id/`), install "
            "deploy/99-turnover-guard.rules for the /dev/roboteq link, or set [motors] port"
        )
    if code in (errno.EACCES, errno.EPERM):
        return (
            f"permission denied opening motor controller port {port}. Fix: add the service "
            "user to the dialout group (`sudo usermod -aG dialout USER`, then log in again) "
            "or install deploy/99-turnover-guard.rules (`sudo udevadm control --reload`)"
        )
    if code == errno.EBUSY:
        return (
            f"motor controller port {port} is busy. Fix: close the other program using it "
            "(Roborun, a terminal, ModemManager: `sudo systemctl stop ModemManager`)"
        )
    return (
        f"cannot open motor controller port {port}: {exc}. Fix: check the device and [motors] port"
    )


class _Link(asyncio.Protocol):
    def __init__(self, driver: RoboteqDriver) -> None:
        self._driver = driver

    def data_received(self, data: bytes) -> None:
        self._driver._on_bytes(data)

    def connection_lost(self, exc: Exception | None) -> None:
        self._driver._on_lost(exc)


class RoboteqDriver(MotorDriver):
    name = "roboteq"

    def __init__(
        self,
        port: str,
        *,
        baud: int = 115200,
        left_channel: int = 1,
        right_channel: int = 2,
        command_mode: str = "speed",
        max_rpm: float = 3000.0,
        controller_watchdog_ms: int = 350,
        accel_tenths: int | None = None,
        decel_tenths: int | None = None,
        disable_echo: bool = True,
        reply_timeout_s: float = 0.05,
        max_consecutive_errors: int = 3,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        super().__init__()
        if command_mode not in ("speed", "open_loop"):
            raise ValueError(f"command_mode: expected 'speed' or 'open_loop', got {command_mode!r}")
        self.port = port
        self._baud = baud
        self._channels = (left_channel, right_channel)
        self._mode = command_mode
        self._max_rpm = max_rpm
        self._watchdog_ms = controller_watchdog_ms
        self._accel = accel_tenths
        self._decel = decel_tenths
        self._disable_echo = disable_echo
        self._timeout = reply_timeout_s
        self._max_errors = max_consecutive_errors
        self._clock = clock
        self._parser = codec.ReplyParser()
        self._inbox: deque[Reply] = deque()
        self._arrived: asyncio.Event | None = None
        self._lock: asyncio.Lock | None = None
        self._transport: asyncio.Transport | None = None
        self._lost: asyncio.Future[None] | None = None
        self._closing = False
        self._state = MotorState.CLOSED
        self._fault: str | None = None
        self._firmware = ""
        self._echo_active = False
        self._echo_now = False
        self._sent = 0
        self._errors = 0
        self._consecutive = 0
        self._unexpected = 0
        self._last: tuple[float, float, float] | None = None
        self._flags = FaultFlags.NONE

    @classmethod
    def from_config(
        cls,
        config: MotorsConfig,
        *,
        track_width_m: float,
        host_watchdog_s: float,
        clock: Callable[[], float] = time.monotonic,
        **_: object,
    ) -> RoboteqDriver:
        """Build from ``[motors]``; raises ValueError if ^RWD would not outlast the MAS watchdog."""
        config.check_watchdog(host_watchdog_s)
        geometry: DriveGeometry = config.geometry(track_width_m)
        return cls(
            config.port,
            baud=config.baud,
            left_channel=config.left_channel,
            right_channel=config.right_channel,
            command_mode=config.command_mode,
            max_rpm=config.max_rpm,
            controller_watchdog_ms=config.controller_watchdog_ms,
            accel_tenths=codec.ramp_tenths(geometry.ramp_rpm_per_s(config.accel_mps2)),
            decel_tenths=codec.ramp_tenths(geometry.ramp_rpm_per_s(config.decel_mps2)),
            disable_echo=config.disable_echo,
            reply_timeout_s=config.reply_timeout_ms / 1000.0,
            max_consecutive_errors=config.max_consecutive_errors,
            clock=clock,
        )

    # --- status ------------------------------------------------------------------------------

    @property
    def status(self) -> MotorStatus:
        return MotorStatus(
            state=self._state,
            fault=self._fault,
            firmware=self._firmware,
            echo_active=self._echo_active,
            commands_sent=self._sent,
            errors=self._errors,
            consecutive_errors=self._consecutive,
            garbage_bytes=self._parser.garbage_bytes,
            last_command=self._last,
            fault_flags=self._flags,
        )

    # --- transport callbacks -----------------------------------------------------------------

    def _on_bytes(self, data: bytes) -> None:
        for reply in self._parser.feed(data):
            if reply.kind is ReplyKind.ECHO:
                self._echo_now = True
            elif reply.kind is not ReplyKind.GARBAGE:
                self._inbox.append(reply)
        if self._arrived is not None:
            self._arrived.set()

    def _on_lost(self, exc: Exception | None) -> None:
        self._transport = None
        if self._lost is not None and not self._lost.done():
            self._lost.set_result(None)
        if self._arrived is not None:
            self._arrived.set()
        if self._closing:
            return
        self._latch(
            f"serial port {self.port} closed ({exc or 'no reason given'}): unplugged or "
            "powered off? Fix: check the cable and the controller's power, then reconnect"
        )

    def _latch(self, reason: str) -> None:
        if self._state is not MotorState.FAULT:
            log.error("motor_fault", port=self.port, reason=reason)
        self._state = MotorState.FAULT
        self._fault = reason

    # --- open / close ------------------------------------------------------------------------

    async def open(self) -> None:
        if self._state is MotorState.READY:
            return
        if self._transport is not None:  # faulted but still open: start from a clean port
            await self._close_transport()
        loop = asyncio.get_running_loop()
        self._arrived = asyncio.Event()
        self._lock = asyncio.Lock()
        self._lost = loop.create_future()
        self._parser.reset()
        self._inbox.clear()
        self._closing = False
        self._consecutive = 0
        try:
            transport, _ = await serial_asyncio_fast.create_serial_connection(
                loop,
                lambda: _Link(self),
                self.port,
                baudrate=self._baud,
                bytesize=serial.EIGHTBITS,
                parity=serial.PARITY_NONE,
                stopbits=serial.STOPBITS_ONE,
            )
        except (serial.SerialException, OSError, ValueError) as e:
            message = describe_open_error(self.port, e)
            self._state, self._fault = MotorState.FAULT, message
            raise MotorError(message) from None
        self._transport = transport
        self._state = MotorState.READY
        self._fault = None
        try:
            await self._configure()
        except MotorError as e:
            self._state, self._fault = MotorState.FAULT, str(e)
            await self._close_transport()
            raise
        log.info(
            "motor_controller_ready",
            port=self.port,
            firmware=self._firmware,
            watchdog_ms=self._watchdog_ms,
            echo=self._echo_active,
            fault_flags=int(self._flags),
        )

    async def _configure(self) -> None:
        steps: list[tuple[bytes, str]] = []
        if self._disable_echo:
            steps.append((codec.ECHO_OFF, ACK))
        steps.append((codec.QUERY_FIRMWARE, "FID"))
        steps.append((codec.watchdog_config(self._watchdog_ms), ACK))
        for ch in self._channels:
            if self._accel is not None:
                steps.append((codec.acceleration_config(ch, self._accel), ACK))
            if self._decel is not None:
                steps.append((codec.deceleration_config(ch, self._decel), ACK))
        for frame, expect in steps:
            replies = await self._configure_step(frame, expect)
            if expect == "FID":
                self._firmware = replies[0].value
        if not await self._command(0.0, 0.0, timeout_s=OPEN_TIMEOUT_S):
            raise MotorError(self._step_error(b"!S 0 (zero speed)"))
        flags = await self.read_faults()
        if flags:
            log.warning("motor_controller_fault_flags", port=self.port, flags=str(flags))

    async def _configure_step(self, frame: bytes, expect: str) -> list[Reply]:
        # One retry: a stale reply from before we connected can answer the first attempt.
        for _attempt in range(2):
            replies = await self._exchange(frame, (expect,), timeout_s=OPEN_TIMEOUT_S, strict=False)
            if replies is not None:
                return replies
            if self._transport is None:
                break
        raise MotorError(self._step_error(frame))

    def _step_error(self, frame: bytes) -> str:
        what = frame.decode("ascii", "replace").strip()
        return (
            f"motor controller on {self.port} did not accept '{what}' (no '+' within "
            f"{OPEN_TIMEOUT_S * 1000:.0f} ms). Fix: check it is a RoboteQ controller at "
            f"{self._baud} 8N1 (RS232 or USB) and powered, and that nothing else uses the port"
        )

    async def close(self) -> None:
        if self._transport is not None:
            with contextlib.suppress(Exception):
                await self._command(0.0, 0.0, allow_in_fault=True)
        await self._close_transport()
        self._state = MotorState.CLOSED
        self._fault = None

    async def _close_transport(self) -> None:
        self._closing = True
        transport, lost = self._transport, self._lost
        if transport is not None:
            transport.close()
            if lost is not None:
                with contextlib.suppress(asyncio.TimeoutError):
                    await asyncio.wait_for(asyncio.shield(lost), CLOSE_TIMEOUT_S)
        self._transport = None

    # --- exchanges ---------------------------------------------------------------------------

    async def _exchange(
        self,
        payload: bytes,
        expects: Sequence[str],
        *,
        command: tuple[float, float] | None = None,
        allow_in_fault: bool = False,
        timeout_s: float | None = None,
        strict: bool = True,
    ) -> list[Reply] | None:
        """Write ``payload`` and collect one reply per expectation; None on any failure.

        Failures count towards the fault latch when ``strict`` (normal operation)."""
        if self._lock is None or self._arrived is None:
            return None
        async with self._lock:
            transport = self._transport
            if transport is None or transport.is_closing():
                return None
            if self._state is MotorState.FAULT and not allow_in_fault:
                return None
            self._inbox.clear()  # stale replies of an exchange that timed out
            self._echo_now = False
            transport.write(payload)
            t = self._clock()
            self._sent += 1
            if command is not None:
                self._last = (t, command[0], command[1])
                self._emit_command(t, command[0], command[1])
            deadline = asyncio.get_running_loop().time() + (timeout_s or self._timeout)
            replies: list[Reply] = []
            for expect in expects:
                reply = await self._next_reply(expect, deadline)
                if reply is None or reply.kind is ReplyKind.NAK:
                    if strict:
                        self._failure(payload, "refused ('-')" if reply else "no reply")
                    return None
                replies.append(reply)
            self._consecutive = 0
            self._echo_active = self._echo_now
            return replies

    async def _next_reply(self, expect: str, deadline: float) -> Reply | None:
        assert self._arrived is not None
        loop = asyncio.get_running_loop()
        while True:
            while self._inbox:
                reply = self._inbox.popleft()
                if reply.kind is ReplyKind.NAK:
                    return reply
                if expect == ACK and reply.kind is ReplyKind.ACK:
                    return reply
                if reply.kind is ReplyKind.ANSWER and reply.name == expect:
                    return reply
                self._unexpected += 1  # a late reply to an earlier exchange
            if self._transport is None:
                return None
            remaining = deadline - loop.time()
            if remaining <= 0:
                return None
            self._arrived.clear()
            try:
                await asyncio.wait_for(self._arrived.wait(), remaining)
            except TimeoutError:
                if not self._inbox:
                    return None

    def _failure(self, payload: bytes, what: str) -> None:
        self._errors += 1
        self._consecutive += 1
        command = payload.decode("ascii", "replace").replace("\r", " ").strip()
        log.warning(
            "motor_exchange_failed",
            port=self.port,
            command=command,
            problem=what,
            consecutive=self._consecutive,
        )
        if self._consecutive >= self._max_errors:
            self._latch(
                f"motor controller on {self.port}: {what} to '{command}' {self._consecutive} "
                f"times in a row (timeout {self._timeout * 1000:.0f} ms). Fix: check the cable, "
                "power and fault flags, then reconnect"
            )

    # --- commands ----------------------------------------------------------------------------

    def _frames(self, left_rpm: float, right_rpm: float) -> bytes:
        out = b""
        for ch, rpm in zip(self._channels, (left_rpm, right_rpm), strict=True):
            if self._mode == "speed":
                out += codec.speed_command(ch, rpm)
            else:
                out += codec.power_command(ch, rpm / self._max_rpm * codec.POWER_LIMIT)
        return out

    def _clamp(self, rpm: float) -> float:
        if not math.isfinite(rpm):
            return 0.0
        limit = min(self._max_rpm, codec.SPEED_LIMIT)
        return float(round(max(-limit, min(limit, rpm))))

    async def _command(
        self,
        left_rpm: float,
        right_rpm: float,
        *,
        allow_in_fault: bool = False,
        timeout_s: float | None = None,
    ) -> bool:
        left, right = self._clamp(left_rpm), self._clamp(right_rpm)
        replies = await self._exchange(
            self._frames(left, right),
            (ACK, ACK),
            command=(left, right),
            allow_in_fault=allow_in_fault,
            timeout_s=timeout_s,
        )
        return replies is not None

    async def set_speeds(self, left_rpm: float, right_rpm: float) -> bool:
        if not (math.isfinite(left_rpm) and math.isfinite(right_rpm)):
            log.warning("motor_nonfinite_command", left_rpm=left_rpm, right_rpm=right_rpm)
        return await self._command(left_rpm, right_rpm)

    async def stop(self) -> bool:
        return await self._command(0.0, 0.0, allow_in_fault=True)

    async def emergency_stop(self) -> bool:
        replies = await self._exchange(
            codec.EMERGENCY_STOP, (ACK,), command=(0.0, 0.0), allow_in_fault=True
        )
        return replies is not None

    async def release_emergency_stop(self) -> bool:
        return await self._exchange(codec.RELEASE_EMERGENCY_STOP, (ACK,)) is not None

    async def read_speeds(self) -> tuple[float, float] | None:
        replies = await self._exchange(codec.QUERY_SPEEDS, ("S",))
        return None if replies is None else self._speeds(replies[0])

    def _speeds(self, reply: Reply) -> tuple[float, float] | None:
        try:
            values = reply.int_fields()
            left, right = (float(values[ch - 1]) for ch in self._channels)
        except (ValueError, IndexError):
            self._failure(codec.QUERY_SPEEDS, f"malformed answer {reply.text!r}")
            return None
        return left, right

    async def command_and_read(
        self, left_rpm: float, right_rpm: float
    ) -> tuple[bool, tuple[float, float] | None]:
        """``!S``, ``!S`` and ``?S`` in one write: one round trip per control cycle."""
        left, right = self._clamp(left_rpm), self._clamp(right_rpm)
        replies = await self._exchange(
            self._frames(left, right) + codec.QUERY_SPEEDS, (ACK, ACK, "S"), command=(left, right)
        )
        if replies is None:
            return False, None
        return True, self._speeds(replies[2])

    async def read_faults(self) -> FaultFlags | None:
        replies = await self._exchange(codec.QUERY_FAULTS, ("FF",))
        if replies is None:
            return None
        try:
            (bits,) = replies[0].int_fields()
        except ValueError:
            self._failure(codec.QUERY_FAULTS, f"malformed answer {replies[0].text!r}")
            return None
        self._flags = FaultFlags(bits & 0xFF)
        return self._flags

    async def reconnect(self) -> None:
        """Close and open again (operator action after a fault). Raises MotorError."""
        await self._close_transport()
        self._state = MotorState.CLOSED
        self._fault = None
        await self.open()
