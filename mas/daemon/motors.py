"""The motor task: every ``[watchdog] motor_period_s``, the core's (v, omega) to the tracks.

    v, omega = core.motor_output(now, dt)          # command gate, watchdog, a_c ramp, stops
    rpm      = geometry.motor_command(v, omega)    # mas.motors.kinematics
    ok, meas = await driver.command_and_read(...)  # one serial exchange: !S, !S, ?S

The measured speeds (``?S`` readback, as (v, omega)) feed the next sensing cycle. The driver's
command listener gives the time each command reached the port: the watchdog latency is measured
there, from the last accepted command to the first decreasing command written after a trip
(DESIGN.md §5). A driver in its fault state is reported to the daemon (``fault`` property),
which latches a local fault; the driver never reconnects by itself.

Deadlines are absolute (start + i * period, no drift); a late tick integrates the real elapsed
time (bounded), so a hiccup never makes the ramp jump. The command that answers a terrain
packet does not wait for the next deadline: the UDP adapter calls :meth:`MotorLoop.kick` when
it arrives, the tick runs at once and the schedule follows the answers (one exchange per
answer, as before one per period); without answers it ticks every period again.
"""

from __future__ import annotations

import asyncio
import math
from dataclasses import dataclass

import structlog

from mas.core import MasCore
from mas.daemon.samples import SampleStats
from mas.motors.base import MotorDriver, MotorState
from mas.motors.kinematics import DriveGeometry

log = structlog.get_logger(__name__)

# After a kicked tick the next scheduled one waits this fraction of a period longer: the next
# answer normally comes first (answers jitter by a millisecond or two), and without answers
# the schedule returns to one tick per period after one longer gap.
KICK_GRACE = 0.25


def _wake_up(fut: asyncio.Future[None]) -> None:
    if not fut.done():
        fut.set_result(None)


@dataclass(frozen=True)
class Readback:
    v_mps: float
    omega_rad_s: float
    t_s: float  # when it was read (loop clock)


class MotorLoop:
    def __init__(
        self,
        core: MasCore,
        driver: MotorDriver,
        geometry: DriveGeometry,
        period_s: float,
    ) -> None:
        self.core = core
        self.driver = driver
        self.geometry = geometry
        self.period_s = period_s
        self.readback: Readback | None = None
        self.output = (0.0, 0.0)  # the last (v, omega) sent to the driver
        self.ticks = 0
        self.failed_exchanges = 0
        self.last_tick_s: float | None = None
        self.latency_ms = SampleStats()  # watchdog latency at the motor interface
        self.writes = 0
        self.last_write: tuple[float, float, float] | None = None  # (t, left_rpm, right_rpm)
        self._core_trips = 0
        self._pending_ref: float | None = None  # last accepted command of a trip being timed
        self.last_trip_ref_s: float | None = None  # that time, for the last trip timed
        self._stopping = asyncio.Event()
        self._last_t: float | None = None
        self._kicked = False
        self._wake: asyncio.Future[None] | None = None
        driver.add_command_listener(self._on_command)

    # --- the port side -----------------------------------------------------------------------

    def _on_command(self, t: float, left_rpm: float, right_rpm: float) -> None:
        self.writes += 1
        self.last_write = (t, left_rpm, right_rpm)
        if self._pending_ref is not None:
            # the first write after the core's first decreasing output since a trip
            self.latency_ms.add((t - self._pending_ref) * 1e3)
            self.last_trip_ref_s = self._pending_ref
            self._pending_ref = None

    @property
    def fault(self) -> str | None:
        """The driver's latched fault, one line, or None while it is ready."""
        st = self.driver.status
        if st.state is MotorState.FAULT:
            return st.fault or "the motor driver is in its fault state"
        return None

    # --- the task ----------------------------------------------------------------------------

    async def tick(self, now: float) -> None:
        """One motor refresh at ``now`` (loop clock)."""
        dt = self.period_s if self._last_t is None else now - self._last_t
        dt = min(max(dt, 0.0), 5 * self.period_s)
        self._last_t = now
        core = self.core
        v, w = core.motor_output(now, dt)
        lat = core.stats.watchdog_latency_ms
        if len(lat) > self._core_trips:
            # the core just produced the first decreasing output after a trip: time it at the port
            self._pending_ref = now - lat[-1] / 1e3
        self._core_trips = len(lat)
        self.output = (v, w)
        cmd = self.geometry.motor_command(v, w)
        ok, measured = await self.driver.command_and_read(cmd.left_rpm, cmd.right_rpm)
        self.ticks += 1
        self.last_tick_s = now
        if not ok:
            self.failed_exchanges += 1
        if measured is not None:
            mv, mw = self.geometry.twist(*measured)
            if math.isfinite(mv) and math.isfinite(mw):
                self.readback = Readback(mv, mw, asyncio.get_running_loop().time())

    async def run(self, start_s: float) -> None:
        """Tick at start + i * period until :meth:`stop`; a :meth:`kick` ticks at once and moves
        the schedule to follow it."""
        loop = asyncio.get_running_loop()
        next_t = start_s
        while not self._stopping.is_set():
            now = loop.time()
            if now < next_t and not self._kicked:
                await self._sleep_until(loop, next_t)
                if self._stopping.is_set():
                    return
            kicked, self._kicked = self._kicked, False
            t = loop.time()
            await self.tick(t)
            if kicked:
                # phase-locked to the answers: the next one is due about a period from now; the
                # grace keeps its jitter from adding a scheduled tick just before it
                next_t = t + self.period_s * (1.0 + KICK_GRACE)
            else:
                next_t += self.period_s
                if t > next_t:
                    next_t = t + self.period_s  # held up: skip, never burst

    async def _sleep_until(self, loop: asyncio.AbstractEventLoop, when: float) -> None:
        wake = self._wake = loop.create_future()
        timer = loop.call_at(when, _wake_up, wake)
        try:
            await wake
        finally:
            timer.cancel()
            self._wake = None

    def kick(self) -> None:
        """A command answering a terrain packet was just accepted: send it to the motors now
        rather than at the next scheduled tick (up to a motor period later)."""
        self._kicked = True
        if self._wake is not None:
            _wake_up(self._wake)

    def stop(self) -> None:
        self._stopping.set()
        if self._wake is not None:
            _wake_up(self._wake)

    async def zero(self, timeout_s: float = 0.5) -> bool:
        """Command zero and wait for the controller's acknowledgement (best effort)."""
        try:
            return await asyncio.wait_for(self.driver.stop(), timeout_s)
        except (TimeoutError, Exception) as e:  # stopping must never raise into shutdown
            log.error("motor zero command failed", error=str(e) or type(e).__name__)
            return False
