"""A fake evdev input device with python-evdev's surface, for tests without /dev/input.

It behaves like the real thing where the code under test can tell: a real file descriptor (so a
read-only open is detectable with fcntl, as on a real device), slot allocation and ENOSPC in
upload_effect, optional old-evdev behaviour that does not write the id back, ENODEV after unplug.
"""

from __future__ import annotations

import asyncio
import ctypes
import errno
import fcntl
import os
import tempfile
from collections.abc import AsyncIterator, Iterator
from typing import Any, NamedTuple

EV_SYN, EV_KEY, EV_ABS, EV_FF = 0x00, 0x01, 0x03, 0x15
ABS_X, ABS_Y = 0x00, 0x01
BTN_TRIGGER, BTN_THUMB = 0x120, 0x121
FF_RUMBLE, FF_CONSTANT, FF_SPRING = 0x50, 0x52, 0x53


class AbsInfo(NamedTuple):
    value: int
    min: int
    max: int
    fuzz: int
    flat: int
    resolution: int


class InputEvent(NamedTuple):
    sec: int
    usec: int
    type: int
    code: int
    value: int


class FakeDevice:
    def __init__(
        self,
        name: str = "Logitech WingMan Force",
        ff: tuple[int, ...] = (FF_SPRING, FF_CONSTANT),
        slots: int = 16,
        writable: bool = True,
        writeback_id: bool = True,
        axes: dict[int, AbsInfo] | None = None,
        buttons: tuple[int, ...] = (BTN_TRIGGER, BTN_THUMB),
    ) -> None:
        fd, self._tmp = tempfile.mkstemp(prefix="fake-event")
        os.close(fd)
        self.fd = os.open(self._tmp, os.O_RDWR if writable else os.O_RDONLY)
        self.path = f"/dev/input/event-fake-{os.getpid()}-{id(self) % 1000}"
        self.name = name
        self.ff_effects_count = slots if ff else 0
        self._ff = ff
        self._writeback = writeback_id
        self.axes = axes or {
            ABS_X: AbsInfo(512, 0, 1023, 0, 16, 0),
            ABS_Y: AbsInfo(512, 0, 1023, 0, 16, 0),
        }
        self.buttons = buttons
        self.held: set[int] = set()  # buttons down now (active_keys)
        self.effects: dict[int, bytes] = {}  # slot -> last uploaded bytes
        self.uploads: list[bytes] = []
        self.writes: list[tuple[int, int, int]] = []
        self.erased: list[int] = []
        self.playing: set[int] = set()
        self.events: asyncio.Queue[InputEvent] | None = None
        self._pending: list[InputEvent] = []
        self.unplugged = False
        self.closed = False

    # --- python-evdev surface ----------------------------------------------------------------

    def capabilities(self, verbose: bool = False, absinfo: bool = True) -> dict[int, list[Any]]:
        caps: dict[int, list[Any]] = {EV_SYN: [0], EV_KEY: list(self.buttons)}
        caps[EV_ABS] = [(c, a) if absinfo else c for c, a in self.axes.items()]
        if self._ff:
            caps[EV_FF] = list(self._ff)
        return caps

    def absinfo(self, axis: int) -> AbsInfo:
        self._check()
        return self.axes[axis]

    def upload_effect(self, effect: Any, writeback_id: bool = True) -> int:
        self._check(write=True)
        data = bytes(memoryview(effect).cast("B"))
        eid = ctypes.c_int16.from_buffer_copy(data, 2).value
        if eid == -1:
            free = [i for i in range(self.ff_effects_count) if i not in self.effects]
            if not free:
                raise OSError(errno.ENOSPC, "No space left on device")
            eid = free[0]
        elif eid not in self.effects:
            raise OSError(errno.EINVAL, "Invalid argument")
        self.effects[eid] = data
        self.uploads.append(data)
        if writeback_id and self._writeback:
            effect.id = eid
        return eid

    def erase_effect(self, ff_id: int) -> None:
        self._check(write=True)
        self.effects.pop(ff_id)
        self.playing.discard(ff_id)
        self.erased.append(ff_id)

    def write(self, etype: int, code: int, value: int) -> None:
        self._check(write=True)
        self.writes.append((etype, code, value))
        if etype == EV_FF and code in self.effects:
            (self.playing.add if value else self.playing.discard)(code)

    def active_keys(self, verbose: bool = False) -> list[int]:
        self._check()
        return sorted(self.held)

    def read(self) -> Iterator[InputEvent]:
        self._check()
        pending, self._pending = self._pending, []
        if not pending:
            raise BlockingIOError(errno.EAGAIN, "Resource temporarily unavailable")
        return iter(pending)

    async def async_read_loop(self) -> AsyncIterator[InputEvent]:
        if self.events is None:
            self.events = asyncio.Queue()
            for ev in self._pending:
                self.events.put_nowait(ev)
            self._pending = []
        while True:
            self._check()
            ev = await self.events.get()
            if ev.type < 0:  # the unplug sentinel
                self._check()
            yield ev

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            os.close(self.fd)
            os.unlink(self._tmp)

    # --- test controls ----------------------------------------------------------------------

    def push(self, etype: int, code: int, value: int) -> None:
        ev = InputEvent(0, 0, etype, code, value)
        if self.events is not None:
            self.events.put_nowait(ev)
        else:
            self._pending.append(ev)

    def move(self, code: int, value: int) -> None:
        info = self.axes[code]
        self.axes[code] = info._replace(value=value)
        self.push(EV_ABS, code, value)
        self.push(EV_SYN, 0, 0)

    def press(self, code: int, down: bool = True) -> None:
        (self.held.add if down else self.held.discard)(code)
        self.push(EV_KEY, code, 1 if down else 0)
        self.push(EV_SYN, 0, 0)

    def unplug(self) -> None:
        self.unplugged = True
        self.effects.clear()  # effects belong to the fd and vanish with the device
        self.playing.clear()
        if self.events is not None:
            self.events.put_nowait(InputEvent(0, 0, -1, 0, 0))

    def _check(self, write: bool = False) -> None:
        if self.unplugged:
            raise OSError(errno.ENODEV, "No such device")
        if self.closed:
            raise OSError(errno.EBADF, "Bad file descriptor")
        if write and fcntl.fcntl(self.fd, fcntl.F_GETFL) & os.O_ACCMODE != os.O_RDWR:
            raise OSError(errno.EBADF, f'no write access to device "{self.path}"')
