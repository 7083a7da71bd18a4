"""The inclinometer's asyncio serial driver: a thin adapter around the sans-IO parsers.

It opens the port (pyserial-asyncio-fast: opening and flushing run in an executor), polls with
0x0E or starts continuous mode, feeds every byte to the parser and publishes the newest sample
with its arrival time. It reports its state:

    ok         a valid sample arrived within stale_timeout_s
    stale      connected, but no valid sample for stale_timeout_s (continuous mode is
               re-requested once per timeout, in case the device was power-cycled)
    unplugged  the port is not open: missing, no permission, or it closed / failed a read

and reconnects with doubling back-off. It never raises into its caller for device problems;
``last_error`` holds one line naming the port and the fix.
"""

from __future__ import annotations

import asyncio
import contextlib
import errno
import math
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import structlog

from mas.inclinometer import gx1, mip
from mas.inclinometer.attitude import DeviceAttitude, ParserStats
from mas.inclinometer.config import InclinometerConfig
from mas.inclinometer.gx1 import Gx1Parser
from mas.inclinometer.mip import MipParser
from mas.inclinometer.mount import Mount

log = structlog.get_logger(__name__)

OpenSerial = Callable[..., Awaitable[tuple[asyncio.StreamReader, asyncio.StreamWriter]]]
UDEV_RULE = "deploy/99-turnover-guard.rules"


class InclinometerState(StrEnum):
    OK = "ok"
    STALE = "stale"
    UNPLUGGED = "unplugged"


@dataclass(frozen=True)
class InclinometerReading:
    t_s: float  # event-loop time (monotonic) when the sample's last byte arrived
    roll_rad: float  # {B}, mount and zero offsets applied; not acceleration-compensated
    pitch_rad: float
    yaw_rad: float  # the device's heading, as reported
    device: DeviceAttitude


@dataclass
class DriverStats:
    connects: int = 0
    disconnects: int = 0
    open_failures: int = 0
    stale_events: int = 0
    last_error: str | None = None
    parser: ParserStats = field(default_factory=ParserStats)  # summed over every session


def describe_open_error(port: str, exc: BaseException) -> str:
    """One line saying why ``port`` cannot be opened and how to fix it."""
    code = getattr(exc, "errno", None)
    if code == errno.ENOENT or isinstance(exc, FileNotFoundError):
        return (
            f"inclinometer port {port} does not exist: plug the device in, check "
            f"[inclinometer] port (ls /dev/serial/by-id/), or install the udev rules {UDEV_RULE} for a "
            "stable name (/dev/inclinometer)"
        )
    if code in (errno.EACCES, errno.EPERM) or isinstance(exc, PermissionError):
        return (
            f"permission denied opening inclinometer port {port}: add the service user to the "
            "dialout group (sudo usermod -aG dialout USER, then log in again) or install the udev rules "
            f"{UDEV_RULE}"
        )
    if code == errno.EBUSY:
        return f"inclinometer port {port} is busy: another program has it open; stop it"
    return f"cannot open inclinometer port {port}: {exc}; check the cable and [inclinometer] port"


def _sum(a: ParserStats, b: ParserStats) -> ParserStats:
    return ParserStats(
        a.samples + b.samples,
        a.checksum_errors + b.checksum_errors,
        a.discarded_bytes + b.discarded_bytes,
        a.other_packets + b.other_packets,
        a.invalid_samples + b.invalid_samples,
    )


class InclinometerDriver:
    def __init__(
        self,
        cfg: InclinometerConfig,
        *,
        open_serial: OpenSerial | None = None,
        on_reading: Callable[[InclinometerReading], None] | None = None,
    ) -> None:
        self.cfg = cfg
        self._mount = Mount(cfg.mount)
        self._open = open_serial
        self._on_reading = on_reading
        self.latest: InclinometerReading | None = None
        self.stats = DriverStats()
        self._session: Gx1Parser | MipParser | None = None
        self._connected = False
        self._stopping = asyncio.Event()
        self._writer: asyncio.StreamWriter | None = None
        self.updated = asyncio.Event()  # set on every new reading (clear it to wait again)

    # ------------------------------------------------------------------ state

    def state(self, now: float | None = None) -> InclinometerState:
        if not self._connected:
            return InclinometerState.UNPLUGGED
        t = asyncio.get_running_loop().time() if now is None else now
        if self.latest is None or t - self.latest.t_s > self.cfg.stale_timeout_s:
            return InclinometerState.STALE
        return InclinometerState.OK

    @property
    def parser_stats(self) -> ParserStats:
        """Counters over all sessions so far, including the current one."""
        if self._session is None:
            return self.stats.parser.snapshot()
        return _sum(self.stats.parser, self._session.stats)

    # ------------------------------------------------------------------ run

    async def run(self) -> None:
        """Connect, read, reconnect; returns after stop()."""
        delay = self.cfg.reconnect_min_s
        while not self._stopping.is_set():
            try:
                reader, writer = await self._connect()
            except (OSError, ValueError) as exc:  # SerialException is an OSError
                self._note_error(describe_open_error(self.cfg.port, exc))
                self.stats.open_failures += 1
                if await self._sleep(delay):
                    return
                delay = min(delay * 2.0, self.cfg.reconnect_max_s)
                continue
            delay = self.cfg.reconnect_min_s
            await self._session_loop(reader, writer)
            if self._stopping.is_set():
                return
            if await self._sleep(self.cfg.reconnect_min_s):
                return

    async def stop(self) -> None:
        self._stopping.set()
        writer = self._writer
        if writer is not None and self.cfg.mode == "continuous" and self.cfg.protocol == "gx1":
            with contextlib.suppress(Exception):
                writer.write(gx1.STOP_CONTINUOUS)  # leave the device quiet, as found
                await asyncio.wait_for(writer.drain(), 0.2)
        if writer is not None:
            writer.close()

    async def _connect(self) -> tuple[asyncio.StreamReader, asyncio.StreamWriter]:
        opener = self._open
        if opener is None:
            import serial_asyncio_fast  # lazily: the I/O library stays out of the core

            opener = serial_asyncio_fast.open_serial_connection
        reader, writer = await opener(**open_kwargs(self.cfg))
        self._connected = True
        self.stats.connects += 1
        if self.stats.last_error is not None:
            log.info("inclinometer_connected", port=self.cfg.port)
        self.stats.last_error = None
        return reader, writer

    async def _session_loop(
        self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter
    ) -> None:
        self._writer = writer
        self._session = Gx1Parser() if self.cfg.protocol == "gx1" else MipParser()
        self.latest = None  # a sample from before the reconnect is not fresh evidence
        tasks = [asyncio.create_task(self._read(reader), name="inclinometer-read")]
        tasks.append(asyncio.create_task(self._command(writer), name="inclinometer-command"))
        try:
            done, _ = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
            for t in done:
                exc = t.exception()
                if exc is not None and not isinstance(exc, asyncio.CancelledError):
                    self._note_error(
                        f"inclinometer port {self.cfg.port} failed: {exc}; reconnecting"
                    )
        finally:
            for t in tasks:
                t.cancel()
            for t in tasks:
                with contextlib.suppress(BaseException):
                    await t
            self._connected = False
            self.stats.disconnects += 1
            self.stats.parser = _sum(self.stats.parser, self._session.stats)
            self._session = None
            self._writer = None
            with contextlib.suppress(Exception):
                writer.close()

    async def _read(self, reader: asyncio.StreamReader) -> None:
        loop = asyncio.get_running_loop()
        while True:
            data = await reader.read(512)
            if not data:
                raise ConnectionError("the port closed (device unplugged?)")
            assert self._session is not None
            for sample in self._session.feed(data):
                self._publish(loop.time(), sample)

    async def _command(self, writer: asyncio.StreamWriter) -> None:
        """Polls, or (re)starts continuous mode whenever the data goes stale."""
        cfg = self.cfg
        loop = asyncio.get_running_loop()
        if cfg.mode == "polled":
            while True:
                writer.write(gx1.POLL_EULER)
                await writer.drain()
                await asyncio.sleep(cfg.poll_period_s)
        start = gx1.START_CONTINUOUS if cfg.protocol == "gx1" else mip.RESUME
        while True:
            writer.write(start)
            await writer.drain()
            await asyncio.sleep(cfg.stale_timeout_s)
            while self.latest is not None and loop.time() - self.latest.t_s <= cfg.stale_timeout_s:
                await asyncio.sleep(cfg.stale_timeout_s / 2)
            self.stats.stale_events += 1

    def _publish(self, t: float, sample: DeviceAttitude) -> None:
        roll, pitch = self._mount.to_body(sample)
        if not (math.isfinite(roll) and math.isfinite(pitch)):
            return
        reading = InclinometerReading(t, roll, pitch, -sample.yaw_rad, sample)
        self.latest = reading
        self.updated.set()
        if self._on_reading is not None:
            self._on_reading(reading)

    def _note_error(self, message: str) -> None:
        if message != self.stats.last_error:
            log.warning("inclinometer_error", port=self.cfg.port, error=message)
        self.stats.last_error = message

    async def _sleep(self, delay: float) -> bool:
        """Sleep unless stopped; True if stop() was called."""
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(self._stopping.wait(), delay)
        return self._stopping.is_set()


def open_kwargs(cfg: InclinometerConfig) -> dict[str, Any]:
    """The pyserial settings of the port (38400 8N1 for the 3DM-GX1)."""
    return {"url": cfg.port, "baudrate": cfg.baud, "bytesize": 8, "parity": "N", "stopbits": 1}
