"""One sensing cycle, every T_s: sensors -> core.sense -> core.publish -> UDP, then the checks.

Per cycle, in order:
1. the motor readback (the commanded output stands in, flagged MOTOR_STALE, when it is missing);
2. the sensors (:class:`mas.daemon.sensors.SensorHub`) and the local-fault causes: a sensor lost
   for longer than ``sensor_loss_stop_s``, a latched motor driver;
3. ``core.sense`` and ``core.publish``, with the daemon's own flags (loop stall, timing budget,
   motor stale) in ``core.extra_faults``; the datagrams leave at once;
4. T_a and the timing budget (eq 1), the --unsafe warning, the recording.

An exception in a cycle never kills the task: it is logged, counted, and latches an
``internal`` local fault (stop when in doubt).
"""

from __future__ import annotations

import asyncio
from typing import TYPE_CHECKING

import structlog

from mas.config import MasConfig
from mas.core import MasCore
from mas.daemon.budget import TimingBudget
from mas.daemon.faults import LocalFaults
from mas.daemon.motors import MotorLoop
from mas.daemon.recording import MasRecording, cycle_message
from mas.daemon.samples import SampleStats
from mas.daemon.scheduler import CycleScheduler, Tick
from mas.daemon.sensors import SensorHub, Snapshot
from mas.daemon.udp import MasLinkAdapter
from protocol.messages import FaultFlag

if TYPE_CHECKING:
    from mas.daemon.loopback import Loopback

log = structlog.get_logger(__name__)

_TA_KEEP = 256  # core.stats.ta_ms is trimmed to this (the daemon keeps bounded stats)
_MOTOR_GRACE_S = 0.5  # no MOTOR_STALE right after start-up


class SensingCycle:
    def __init__(
        self,
        cfg: MasConfig,
        core: MasCore,
        *,
        sensors: SensorHub,
        motors: MotorLoop,
        faults: LocalFaults,
        udp: MasLinkAdapter,
        start_s: float,
        unsafe: bool = False,
        recording: MasRecording | None = None,
        loopback: Loopback | None = None,
    ) -> None:
        self.cfg = cfg
        self.core = core
        self.sensors = sensors
        self.motors = motors
        self.faults = faults
        self.udp = udp
        self.start_s = start_s
        self.unsafe = unsafe
        self.recording = recording
        self.loopback = loopback
        self.scheduler = CycleScheduler(cfg.link.cycle_period_s, start_s, spin_s=cfg.daemon.spin_s)
        self.budget = TimingBudget(
            cfg.link.cycle_period_s,
            window_cycles=cfg.daemon.budget_window_cycles,
            alarm_cycles=cfg.daemon.budget_alarm_cycles,
        )
        self.ta_ms = SampleStats()
        self.compute_ms = SampleStats()  # cycle start to packet sent
        self.response_ms = SampleStats()  # packet sent to the first command answering it
        self.deadline_misses = 0
        self.errors = 0
        self.last_cycle_s: float | None = None
        self._budget_logged = False
        self._trips_seen = 0

    async def run(self) -> None:
        miss_s = self.cfg.daemon.deadline_miss_fraction * self.cfg.link.cycle_period_s
        while True:
            tick = await self.scheduler.next()
            # this task's own context: every log line of the cycle carries its number
            structlog.contextvars.bind_contextvars(cycle=tick.k)
            if tick.lateness_s > miss_s:
                self.deadline_misses += 1
            try:
                self.step(tick)
            except Exception as e:  # never die from one bad cycle; stop the robot instead
                self.errors += 1
                log.exception("cycle failed")
                self.faults.raise_("internal", f"internal: cycle failed ({e})", tick.woke_s)

    def step(self, tick: Tick) -> None:
        core, motors, faults, cfg = self.core, self.motors, self.faults, self.cfg
        now = tick.woke_s
        rb = motors.readback
        stale_motor = rb is None or now - rb.t_s > cfg.daemon.motor_stale_s
        # no readback: the commanded output is the best odometry there is (and it is flagged)
        v, w = motors.output if stale_motor or rb is None else (rb.v_mps, rb.omega_rad_s)
        snap = self.sensors.read(now, v, w, motors.driver.status.ok)
        for cause, reason in self.sensors.losses(now).items():
            if reason is None:
                faults.clear(cause, now)
            else:
                faults.raise_(cause, reason, now)
        motor_fault = motors.fault
        if motor_fault is not None:
            faults.raise_("motor", f"motor: {motor_fault}", now)
        faults.update(now)
        core.sense(now, snap.inputs)
        extra = faults.flags()
        if stale_motor and now - self.start_s > _MOTOR_GRACE_S:
            extra |= FaultFlag.MOTOR_STALE
        if self.budget.active:
            extra |= FaultFlag.TIMING_BUDGET
        core.extra_faults = extra
        loop = asyncio.get_running_loop()
        stamped = loop.time()  # the packet's mas_time_s and the end of its T_a
        core.publish(stamped)
        built = loop.time()
        self.udp.flush(stamped)
        # the answer's response time (and this cycle's compute) count from the moment the
        # packet has left: its encode, HMAC and sendto are the MAS's compute, not the link's
        sent = loop.time()
        core.packet_left(sent)
        self.udp.await_answer(sent)  # the answer comes within a millisecond: poll for it
        trace = self.udp.trace
        if trace is not None and core.last_telemetry is not None:
            trace.add("mas_tx", core.last_telemetry.cycle, now, stamped, built, sent)
        self.compute_ms.add((sent - now) * 1e3)
        self.last_cycle_s = now
        self._timing()
        if self.unsafe:
            log.warning("safety envelope disabled (--unsafe)")
        self._note_watchdog_stop()
        if self.recording is not None:
            self._record(tick, snap)

    def collect_responses(self) -> None:
        """Move the core's response times (terrain packet -> its answer) into bounded stats."""
        answered = self.core.stats.response_ms
        for ms in answered:
            self.response_ms.add(ms)
        answered.clear()

    def _timing(self) -> None:
        core = self.core
        self.collect_responses()
        ta = core.stats.ta_ms
        ta_ms = ta[-1] if ta else 0.0
        self.ta_ms.add(ta_ms)
        if len(ta) > 2 * _TA_KEEP:
            del ta[:-_TA_KEEP]
        rtt = core.link.stats().rtt_smoothed_s
        if self.budget.update(ta_ms / 1e3, rtt):
            log.error(
                "timing budget broken: T_s > T_a + 2 T_d (eq 1) fails repeatedly",
                cycle_period_ms=round(self.cfg.link.cycle_period_s * 1e3, 2),
                ta_ms=round(ta_ms, 2),
                rtt_ms=None if rtt is None else round(rtt * 1e3, 2),
            )
            self._budget_logged = True
        elif not self.budget.active and self._budget_logged:
            log.info("timing budget met again")
            self._budget_logged = False

    def _note_watchdog_stop(self) -> None:
        lb, motors = self.loopback, self.motors
        n = motors.latency_ms.count
        if lb is not None and n > self._trips_seen and motors.last_trip_ref_s is not None:
            lb.note_watchdog_stop(motors.last_trip_ref_s)
        self._trips_seen = n

    def _record(self, tick: Tick, snap: Snapshot) -> None:
        core, rec = self.core, self.recording
        assert rec is not None
        frame_t = snap.frame.t_capture_s if snap.frame is not None else None
        line = core.last_line
        if line is not None and frame_t is not None and snap.new_frame:
            rec.line(frame_t, line.rows)
        latch = core.gate.latch
        rec.cycle(
            tick.woke_s,
            cycle_message(
                t_s=tick.woke_s,
                lateness_s=tick.lateness_s,
                telemetry=core.last_telemetry,
                frame_t_s=frame_t,
                imu=snap.imu,
                command=core.last_command,
                motor=self.motors.output,
                latch=latch.value if latch is not None else None,
                truth=self.loopback.truth() if self.loopback is not None else None,
            ),
        )
