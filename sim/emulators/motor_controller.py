"""The emulated RoboteQ controller on a pseudo-terminal, for tests and loopback mode.

    async with PtyMotorController(on_update=vehicle.set_track_rpm) as emu:
        driver = RoboteqDriver(emu.port)      # the pty slave, opened like /dev/ttyACM0

The byte-level behaviour lives in :mod:`sim.emulators.roboteq_model` (pure); this module only
moves bytes between it and the pty master and ticks its clock. Fault injection: ``silence()``
(the controller stops hearing and answering, its watchdog keeps running), ``inject(bytes)``
(line noise towards the host), ``unplug()`` (closes the master: the host sees the device
vanish) and ``replug()`` (a new pty, and the optional symlink is moved to it, as udev would).
The pty itself is the shared :class:`sim.emulators.pty.PtyPort`, as for the inclinometer.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections.abc import Callable
from pathlib import Path

import structlog

from sim.emulators.pty import PtyPort
from sim.emulators.roboteq_model import RoboteqModel

log = structlog.get_logger(__name__)

UpdateCallback = Callable[[float, tuple[float, ...], tuple[float, ...]], None]


class PtyMotorController:
    """A RoboteqModel served on a pty. ``on_update(now, commanded_rpm, actual_rpm)`` runs every
    tick, so a simulator can drive its vehicle with the emulated motor speeds."""

    def __init__(
        self,
        model: RoboteqModel | None = None,
        *,
        tick_s: float = 0.005,
        clock: Callable[[], float] = time.monotonic,
        on_update: UpdateCallback | None = None,
        symlink: str | Path | None = None,
        reply_chunk_bytes: int | None = None,
    ) -> None:
        self.model = model if model is not None else RoboteqModel()
        self._tick_s = tick_s
        self._clock = clock
        self._on_update = on_update
        self._chunk = reply_chunk_bytes
        self._pty = PtyPort(self._received, link=Path(symlink) if symlink is not None else None)
        self._loop: asyncio.AbstractEventLoop | None = None
        self._ticker: asyncio.Task[None] | None = None
        self.received_log = bytearray()  # everything the host wrote, for byte-exact checks

    @property
    def port(self) -> str:
        """The path a serial library opens (the symlink when one was asked for)."""
        return self._pty.path

    @property
    def pty_path(self) -> str:
        return self._pty.slave_path

    @property
    def plugged(self) -> bool:
        return self._pty.plugged

    @property
    def bytes_received(self) -> int:
        return self._pty.stats.rx_bytes

    @property
    def bytes_sent(self) -> int:
        return self._pty.stats.tx_bytes

    @property
    def dropped_bytes(self) -> int:
        """Replies lost: the host not reading (a UART overrun) or the cable unplugged."""
        return self._pty.stats.dropped_bytes

    async def start(self) -> str:
        self._loop = asyncio.get_running_loop()
        self._pty.open(self._loop)
        log.debug("roboteq_emulator_plugged", port=self.pty_path)
        self._ticker = asyncio.create_task(self._tick_forever(), name="roboteq-emulator-tick")
        return self.port

    async def _tick_forever(self) -> None:
        while True:
            now = self._clock()
            self.model.advance(now)
            if self._on_update is not None:
                try:
                    self._on_update(now, self.model.commanded_rpm, self.model.actual_rpm)
                except Exception:
                    log.exception("roboteq_emulator_update_failed")
            await asyncio.sleep(self._tick_s)

    def _received(self, data: bytes) -> None:
        self.received_log += data
        reply = self.model.receive(data, self._clock())
        if reply:
            self._send(reply)

    def _send(self, data: bytes) -> None:
        if self._chunk is None or self._loop is None:
            self._write(data)
            return
        # Deliver in small pieces a little apart, so the host sees split reads.
        for i in range(0, len(data), self._chunk):
            self._loop.call_later(
                0.002 * (i // self._chunk), self._write, data[i : i + self._chunk]
            )

    def _write(self, data: bytes) -> None:
        self._pty.write(data)  # what the host does not take is lost, as in a UART overrun

    # --- fault injection ---------------------------------------------------------------------

    def inject(self, data: bytes) -> None:
        """Send raw bytes (noise, a corrupted reply) to the host."""
        self._write(data)

    def silence(self, silent: bool = True) -> None:
        """Stop (or resume) hearing and answering; the watchdog and motors keep running."""
        self.model.silent = silent

    def unplug(self) -> None:
        """Close the master: the host's reads fail as if the USB cable was pulled."""
        if self._pty.plugged:
            self._pty.unplug()
            log.debug("roboteq_emulator_unplugged", port=self.pty_path)

    def replug(self) -> str:
        """A fresh pty (a new device node); the symlink, if any, follows it."""
        self.unplug()
        self._pty.replug()
        log.debug("roboteq_emulator_plugged", port=self.pty_path)
        return self.port

    async def close(self) -> None:
        if self._ticker is not None:
            self._ticker.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._ticker
            self._ticker = None
        self.unplug()
        self._pty.close()

    async def __aenter__(self) -> PtyMotorController:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()
