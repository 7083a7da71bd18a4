"""The emulated RoboteQ controller on a pseudo-terminal, for tests and loopback mode.

    async with PtyMotorController(on_update=vehicle.set_track_rpm) as emu:
        driver = RoboteqDriver(emu.port)      # the pty slave, opened like /dev/ttyACM0

The byte-level behaviour lives in :mod:`sim.emulators.roboteq_model` (pure); this module only
moves bytes between it and the pty master and ticks its clock. Fault injection: ``silence()``
(the controller stops hearing and answering, its watchdog keeps running), ``inject(bytes)``
(line noise towards the host), ``unplug()`` (closes the master: the host sees the device
vanish) and ``replug()`` (a new pty, and the optional symlink is moved to it, as udev would).

The pty code is local for now; sim/emulators/pty.py (another branch) will offer a shared one.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import time
import tty
from collections.abc import Callable
from pathlib import Path

import structlog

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
        self._symlink = Path(symlink) if symlink is not None else None
        self._chunk = reply_chunk_bytes
        self._master: int | None = None
        self._slave: int | None = None
        self._port = ""
        self._loop: asyncio.AbstractEventLoop | None = None
        self._ticker: asyncio.Task[None] | None = None
        self.bytes_received = 0
        self.bytes_sent = 0
        self.dropped_bytes = 0
        self.received_log = bytearray()  # everything the host wrote, for byte-exact checks

    @property
    def port(self) -> str:
        """The path a serial library opens (the symlink when one was asked for)."""
        return str(self._symlink) if self._symlink is not None else self._port

    @property
    def pty_path(self) -> str:
        return self._port

    @property
    def plugged(self) -> bool:
        return self._master is not None

    async def start(self) -> str:
        self._loop = asyncio.get_running_loop()
        self._open_pty()
        self._ticker = asyncio.create_task(self._tick_forever(), name="roboteq-emulator-tick")
        return self.port

    def _open_pty(self) -> None:
        assert self._loop is not None
        master, slave = os.openpty()
        # Raw mode before anyone opens the slave: no local echo, no CR->LF translation. The
        # emulator keeps its slave fd open so the master never sees a hang-up between clients.
        tty.setraw(slave)
        os.set_blocking(master, False)
        self._master, self._slave = master, slave
        self._port = os.ttyname(slave)
        if self._symlink is not None:
            tmp = self._symlink.with_name(self._symlink.name + ".tmp")
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
            tmp.symlink_to(self._port)
            tmp.replace(self._symlink)
        self._loop.add_reader(master, self._readable)
        log.debug("roboteq_emulator_plugged", port=self._port)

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

    def _readable(self) -> None:
        if self._master is None:
            return
        try:
            data = os.read(self._master, 4096)
        except BlockingIOError:
            return
        except OSError:
            self.unplug()
            return
        if not data:
            return
        self.bytes_received += len(data)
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
        if self._master is None:
            return
        try:
            n = os.write(self._master, data)
        except BlockingIOError:
            n = 0  # the host is not reading: like a UART overrun, the bytes are lost
        except OSError:
            return
        self.bytes_sent += n
        self.dropped_bytes += len(data) - n

    # --- fault injection ---------------------------------------------------------------------

    def inject(self, data: bytes) -> None:
        """Send raw bytes (noise, a corrupted reply) to the host."""
        self._write(data)

    def silence(self, silent: bool = True) -> None:
        """Stop (or resume) hearing and answering; the watchdog and motors keep running."""
        self.model.silent = silent

    def unplug(self) -> None:
        """Close the master: the host's reads fail as if the USB cable was pulled."""
        if self._master is None:
            return
        if self._loop is not None:
            self._loop.remove_reader(self._master)
        for fd in (self._master, self._slave):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._master = self._slave = None
        log.debug("roboteq_emulator_unplugged", port=self._port)

    def replug(self) -> str:
        """A fresh pty (a new device node); the symlink, if any, follows it."""
        self.unplug()
        self._open_pty()
        return self.port

    async def close(self) -> None:
        if self._ticker is not None:
            self._ticker.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._ticker
            self._ticker = None
        self.unplug()
        if self._symlink is not None:
            with contextlib.suppress(FileNotFoundError):
                self._symlink.unlink()

    async def __aenter__(self) -> PtyMotorController:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()
