"""A byte-exact MicroStrain inclinometer on a pty: the 3DM-GX1 (0x0E polls, continuous mode) or
a MIP device (3DM-GX3/4/5, streaming filter Euler angles).

The attitude comes from a callable returning the vehicle's (roll, pitch, yaw) in {B} radians,
so the simulator feeds the attitude its sensor model indicates (sim.tilt_sensor on the shared
vehicle.inclinometer model); the emulator turns it into device-frame angles through the
mount and encodes them exactly as the device does. Faults: Gaussian noise, garbage bytes,
corrupted checksums, silence and unplug / replug.

It runs in the asyncio loop: the pty master is serviced by ``loop.add_reader`` and continuous
output by a task (see sim.emulators.pty).
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import random
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from mas.inclinometer import gx1, mip
from mas.inclinometer.mount import Mount
from sim.emulators.pty import PtyPort

Attitude = Callable[[], tuple[float, float, float]]  # {B} roll, pitch, yaw in radians
_TICK_S = 0.0065536  # the 3DM-GX1 timer period


@dataclass
class EmulatorStats:
    polls: int = 0  # 0x0E commands answered
    replies: int = 0  # attitude frames sent (polled + streamed)
    corrupted: int = 0  # frames sent with a wrong checksum
    garbage_bytes: int = 0
    unknown_bytes: int = 0  # command bytes the emulator does not implement
    mode_changes: int = 0


class InclinometerEmulator:
    def __init__(
        self,
        attitude: Attitude,
        *,
        protocol: Literal["gx1", "mip"] = "gx1",
        mount: Mount | None = None,
        rate_hz: float = 100.0,
        noise_std_deg: float = 0.0,
        seed: int = 0,
        link: str | Path | None = None,
        stream_on_start: bool | None = None,
    ) -> None:
        self._attitude = attitude
        self.protocol = protocol
        self._mount = mount or Mount()
        self._period = 1.0 / rate_hz
        self._noise = math.radians(noise_std_deg)
        self._rng = random.Random(seed)
        self.port = PtyPort(self._on_bytes, link=link)
        # a GX1 powers up polled; a MIP device is normally configured to stream at start-up
        self.streaming = (protocol == "mip") if stream_on_start is None else stream_on_start
        self.silent = False
        self._corrupt = 0
        self._cmd = bytearray()
        self._task: asyncio.Task[None] | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self.stats = EmulatorStats()

    # ------------------------------------------------------------------ lifecycle

    async def start(self) -> None:
        self._loop = asyncio.get_running_loop()
        self.port.open(self._loop)
        self._task = asyncio.create_task(self._stream(), name="inclinometer-emulator")

    async def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
            self._task = None
        self.port.close()

    @property
    def path(self) -> str:
        return self.port.path

    # ------------------------------------------------------------------ faults

    def inject_garbage(self, data: bytes | int) -> None:
        """Send raw bytes (or that many random ones) between frames."""
        raw = (
            data
            if isinstance(data, bytes)
            else bytes(self._rng.randrange(256) for _ in range(data))
        )
        self.stats.garbage_bytes += len(raw)
        self.port.write(raw)

    def corrupt_next(self, frames: int = 1) -> None:
        """The next ``frames`` attitude frames go out with a wrong checksum."""
        self._corrupt += frames

    def silence(self, on: bool = True) -> None:
        """Stop answering and streaming (a hung device), or resume."""
        self.silent = on

    def unplug(self) -> None:
        self.port.unplug()

    def replug(self) -> None:
        """Power-cycled: a new pty behind the same link, back in its power-up mode."""
        self.port.replug()
        self.streaming = self.protocol == "mip"
        self._cmd.clear()

    # ------------------------------------------------------------------ device

    def frame(self) -> bytes:
        """The attitude frame the device would send now."""
        roll, pitch, yaw = self._attitude()
        dev = self._mount.to_device(roll, pitch, yaw)
        r, p, y = (
            a + (self._rng.gauss(0.0, self._noise) if self._noise else 0.0)
            for a in (dev.roll_rad, dev.pitch_rad, dev.yaw_rad)
        )
        if self.protocol == "gx1":
            now = self._loop.time() if self._loop is not None else 0.0
            out = gx1.encode_euler(r, p, y, int(now / _TICK_S))
        else:
            out = mip.encode_euler(r, p, y)
        if self._corrupt:
            self._corrupt -= 1
            self.stats.corrupted += 1
            out = out[:-1] + bytes([out[-1] ^ 0x5A])
        return out

    def _send_frame(self) -> None:
        self.stats.replies += 1
        self.port.write(self.frame())

    async def _stream(self) -> None:
        while True:
            await asyncio.sleep(self._period)
            if self.streaming and not self.silent and self.port.plugged:
                self._send_frame()

    def _on_bytes(self, data: bytes) -> None:
        if self.silent:
            return
        if self.protocol == "gx1":
            self._gx1(data)
        else:
            self._mip(data)

    def _gx1(self, data: bytes) -> None:
        for byte in data:
            if self._cmd:  # inside a 0x10 continuous-mode command
                self._cmd.append(byte)
                if len(self._cmd) == 3:
                    cmd = bytes(self._cmd)
                    self._cmd.clear()
                    if cmd == gx1.START_CONTINUOUS:
                        self.streaming = True
                        self.stats.mode_changes += 1
                    elif cmd == gx1.STOP_CONTINUOUS:
                        self.streaming = False
                        self.stats.mode_changes += 1
                    else:
                        self.stats.unknown_bytes += 3
            elif byte == gx1.CMD_GYRO_EULER:
                self.stats.polls += 1
                self._send_frame()
            elif byte == 0x10:
                self._cmd.append(byte)
            else:
                self.stats.unknown_bytes += 1

    def _mip(self, data: bytes) -> None:
        self._cmd += data
        while True:
            head = self._cmd.find(mip.SYNC)
            if head < 0 or len(self._cmd) - head < 4:
                return
            total = 4 + self._cmd[head + 3] + 2
            if len(self._cmd) - head < total:
                return
            packet = bytes(self._cmd[head : head + total])
            del self._cmd[: head + total]
            if packet == mip.RESUME:
                self.streaming = True
                self.stats.mode_changes += 1
                self.port.write(mip.encode_ack(mip.CMD_RESUME))
            elif packet == mip.IDLE:
                self.streaming = False
                self.stats.mode_changes += 1
                self.port.write(mip.encode_ack(mip.CMD_IDLE))
            else:
                self.stats.unknown_bytes += len(packet)
