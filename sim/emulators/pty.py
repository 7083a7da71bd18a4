"""The device end of an emulated serial cable: a pty master serviced in the asyncio loop.

A driver opens the slave side by path exactly as it would open /dev/ttyUSB0 (pyserial works on
ptys). Give ``link`` to keep that path stable across unplug and replug, as a udev by-id link
does: it is a symlink re-pointed at each new pty. Closing the master is an unplug: the driver's
next read fails.

Generic: the device logic is a callback ``on_bytes(data)`` for what the driver sent, and
``write(data)`` for what the device sends back (motor controllers, inclinometers, ...).
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import tty
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path


@dataclass
class PtyStats:
    rx_bytes: int = 0  # from the driver to the device
    tx_bytes: int = 0  # from the device to the driver
    dropped_bytes: int = (
        0  # device output lost: nobody reading and the pty buffer full, or unplugged
    )
    unplugs: int = 0


class PtyPort:
    def __init__(
        self,
        on_bytes: Callable[[bytes], None],
        *,
        link: str | Path | None = None,
    ) -> None:
        self._on_bytes = on_bytes
        self._link = Path(link) if link is not None else None
        self._master: int | None = None
        self._slave: int | None = None
        self._slave_name = ""
        self._loop: asyncio.AbstractEventLoop | None = None
        self.stats = PtyStats()

    # ------------------------------------------------------------------ lifecycle

    def open(self, loop: asyncio.AbstractEventLoop | None = None) -> None:
        """Create the pty and start serving it in ``loop`` (default: the running loop)."""
        self._loop = loop or asyncio.get_running_loop()
        self._plug()

    def unplug(self) -> None:
        """Pull the cable: the master closes, the driver's reads fail, writes are dropped."""
        if self._master is None:
            return
        assert self._loop is not None
        self._loop.remove_reader(self._master)
        for fd in (self._master, self._slave):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._master = self._slave = None
        self.stats.unplugs += 1

    def replug(self) -> None:
        """A new pty (a new device node, as after a real replug); ``link`` follows it."""
        self.unplug()
        self._plug()

    def close(self) -> None:
        self.unplug()
        if self._link is not None:
            with contextlib.suppress(FileNotFoundError):
                self._link.unlink()

    @property
    def path(self) -> str:
        """What a driver opens: the stable link if one was given, else the slave's name."""
        return str(self._link) if self._link is not None else self._slave_name

    @property
    def slave_path(self) -> str:
        """The current pty slave's own name (changes at every replug)."""
        return self._slave_name

    @property
    def plugged(self) -> bool:
        return self._master is not None

    # ------------------------------------------------------------------ data

    def write(self, data: bytes) -> int:
        """Send bytes to the driver; returns how many went out (the rest is counted dropped)."""
        if self._master is None:
            self.stats.dropped_bytes += len(data)
            return 0
        try:
            n = os.write(self._master, data)
        except BlockingIOError:
            n = 0
        except OSError:
            n = 0
        self.stats.tx_bytes += n
        self.stats.dropped_bytes += len(data) - n
        return n

    def _plug(self) -> None:
        master, slave = os.openpty()
        # raw: binary bytes pass untouched (no echo, no CR/LF translation) even before the
        # driver configures the port
        tty.setraw(slave)
        os.set_blocking(master, False)
        self._master, self._slave = master, slave  # keeping the slave open: no EIO when idle
        self._slave_name = os.ttyname(slave)
        if self._link is not None:
            tmp = self._link.with_name(self._link.name + ".new")
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
            os.symlink(self._slave_name, tmp)
            os.replace(tmp, self._link)
        assert self._loop is not None
        self._loop.add_reader(master, self._readable)

    def _readable(self) -> None:
        if self._master is None:
            return
        try:
            data = os.read(self._master, 4096)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            return  # no slave open at the moment (EIO): nothing to read
        if data:
            self.stats.rx_bytes += len(data)
            self._on_bytes(data)
