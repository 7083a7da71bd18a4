"""The MAS composition root: builds the drivers, the core and the tasks, runs, shuts down safely.

Tasks on one asyncio loop (plus the camera's capture thread and the stall monitor's thread):

    cycle     at k * T_s: sensors -> core.sense -> core.publish -> UDP; checks; recording
    motors    at i * motor_period_s: core.motor_output -> driver (command_and_read)
    heartbeat every ~20 ms: loop-stall detection (a stall latches a LOOP_STALL local fault)
    notify    systemd WATCHDOG (only while healthy) and STATUS
    world     loopback mode only: the simulated world in real time

Shutdown (SIGTERM / SIGINT, the end of a simulated run, --max-duration-s): the motors first
(a "shutdown" local fault brakes them at the pitch-safe rate, then a zero command is sent and
acknowledged), then the drivers and the socket close, the report is written, exit 0. A second
signal skips the braking: a best-effort zero at once, the report, exit 130.
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import signal
import sys
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import structlog

from common.cli import UsageError
from common.files import atomic_write_json
from common.netaddr import parse_hostport
from mas.camera import CameraError, FrameSource, open_camera
from mas.command_gate import Latch
from mas.config import MasConfig
from mas.core import MasCore
from mas.daemon.cycle import SensingCycle
from mas.daemon.faults import LocalFaults
from mas.daemon.motors import MotorLoop
from mas.daemon.notify import ServiceNotifier
from mas.daemon.recording import MasRecording, expand_path, fault_names
from mas.daemon.report import DaemonTotals, build_mas_report
from mas.daemon.sensors import SensorHub
from mas.daemon.stall import LoopStallMonitor
from mas.daemon.udp import MasLinkAdapter, open_mas_socket
from mas.inclinometer.driver import InclinometerDriver
from mas.motors import create_driver
from mas.motors.base import MotorDriver, MotorError

if TYPE_CHECKING:  # the simulator is imported only in loopback mode
    from mas.daemon.loopback import Loopback
    from sim.scenario import Scenario

log = structlog.get_logger(__name__)

EXIT_OK = 0
EXIT_INTERNAL = 1
EXIT_FORCED = 130
_TA_KEEP = 256  # core.stats.ta_ms is trimmed to this (the daemon keeps bounded stats)


@dataclass(frozen=True)
class DaemonOptions:
    report: str | None = None
    record: str | None = None
    unsafe: bool = False
    max_duration_s: float | None = None
    ready_line: bool = True  # print MAS_LISTENING HOST:PORT on stdout when ready


def envelope_kwargs(unsafe: bool) -> tuple[dict[str, Any], str]:
    """MasCore keyword arguments for --unsafe, and the envelope state for the report."""
    return ({"envelope": False}, "off") if unsafe else ({"envelope": True}, "on")


class MasDaemon:
    def __init__(
        self,
        cfg: MasConfig,
        psk: bytes,
        opts: DaemonOptions,
        *,
        scenario: Scenario | None = None,
        notifier: ServiceNotifier | None = None,
    ) -> None:
        self.cfg = cfg
        self._psk = psk
        self.opts = opts
        self.scenario = scenario
        self.loopback: Loopback | None = None
        if scenario is not None:
            from mas.daemon.loopback import Loopback

            self.loopback = Loopback(scenario, period_s=cfg.watchdog.motor_period_s)
        self.notifier = notifier or ServiceNotifier(status_interval_s=cfg.daemon.status_interval_s)
        self.core: MasCore | None = None
        self.udp: MasLinkAdapter | None = None
        self.camera: FrameSource | None = None
        self.imu: InclinometerDriver | None = None
        self.driver: MotorDriver | None = None
        self.motors: MotorLoop | None = None
        self.sensors: SensorHub | None = None
        self.faults: LocalFaults | None = None
        self.recording: MasRecording | None = None
        self.monitor = LoopStallMonitor(cfg.watchdog.loop_stall_s)
        self.cycle: SensingCycle | None = None
        self.listening: tuple[str, int] | None = None
        self.ready = asyncio.Event()
        self.envelope_state = "absent"
        self._stop = asyncio.Event()
        self._end_reason = "interrupted"
        self._exit = EXIT_OK
        self._forced = False
        self._signals = 0
        self._tasks: list[asyncio.Task[Any]] = []
        self._t_ready: float | None = None
        self._t_end: float | None = None
        self._imu_task: asyncio.Task[None] | None = None
        self._motor_task: asyncio.Task[None] | None = None

    # --- public control --------------------------------------------------------------------------

    def request_stop(self, reason: str = "interrupted", *, exit_code: int = EXIT_OK) -> None:
        if not self._stop.is_set():
            self._end_reason = reason
            self._exit = exit_code
            self._stop.set()

    def on_signal(self, signame: str) -> None:
        self._signals += 1
        if self._signals == 1:
            log.info("signal: stopping the motors, then exiting", signal=signame)
            self.request_stop("interrupted")
        else:
            log.warning("second signal: zero the motors and exit now", signal=signame)
            self._forced = True
            self._exit = EXIT_FORCED
            self._stop.set()

    # --- run -------------------------------------------------------------------------------------

    async def run(self) -> int:
        loop = asyncio.get_running_loop()
        installed: list[signal.Signals] = []
        for sig in (signal.SIGTERM, signal.SIGINT):
            with contextlib.suppress(NotImplementedError, RuntimeError, ValueError):
                loop.add_signal_handler(sig, self.on_signal, sig.name)
                installed.append(sig)
        switch = sys.getswitchinterval()
        sys.setswitchinterval(self.cfg.daemon.gil_switch_interval_s)
        try:
            await self._start()
            await self._stop.wait()
            await self._shutdown()
        finally:
            for sig in installed:
                loop.remove_signal_handler(sig)
            sys.setswitchinterval(switch)
            await self._close_everything()
        return self._exit

    async def _start(self) -> None:
        cfg = self.cfg
        loop = asyncio.get_running_loop()
        lb = self.loopback
        if lb is not None:
            cfg = self.cfg = await lb.start(cfg)
        kwargs, self.envelope_state = envelope_kwargs(self.opts.unsafe)
        core = self.core = MasCore(cfg, self._psk, **kwargs)
        self.faults = LocalFaults(core, cfg.watchdog.fault_recover_s)
        if lb is not None:
            lb.attach(core)
        self._check_camera_rate(cfg)
        # the socket first: a taken port fails before any device is touched
        listen = parse_listen(cfg.link.listen)
        self.udp = await open_mas_socket(
            core,
            listen,
            blocked=lb.link_blocked if lb is not None else None,
            poll_window_s=cfg.link.poll_window_s,
        )
        host, port = self.udp.local_address[:2]
        self.listening = (str(host), int(port))
        record = self.opts.record if self.opts.record is not None else cfg.daemon.record
        if record:
            self.recording = MasRecording(expand_path(record), self._metadata())
        try:
            self.camera = open_camera(cfg.camera, render=lb.render if lb is not None else None)
            self.camera.start()
        except (CameraError, ValueError) as e:
            raise UsageError(f"[camera]: {e}") from None
        if cfg.inclinometer.backend == "sim" and lb is None:
            raise UsageError(
                "[inclinometer] backend = 'sim' is the simulator's emulator: use mas run --sim "
                "SCENARIO, or set backend = 'serial' and the device's port"
            )
        rec = self.recording
        self.imu = InclinometerDriver(
            cfg.inclinometer, on_reading=rec.imu if rec is not None else None
        )
        self._imu_task = asyncio.create_task(self.imu.run(), name="mas-inclinometer")
        try:
            self.driver = create_driver(
                cfg.motors,
                track_width_m=cfg.vehicle.track_width_m,
                host_watchdog_s=cfg.watchdog.command_timeout_s,
            )
            await self.driver.open()
        except (ValueError, MotorError) as e:
            raise UsageError(f"[motors]: {e}") from None
        geometry = cfg.motors.geometry(cfg.vehicle.track_width_m)
        self.motors = MotorLoop(core, self.driver, geometry, cfg.watchdog.motor_period_s)
        self.udp.on_answer = self.motors.kick  # the answer to a terrain packet goes out at once
        t0 = loop.time()
        self._t_ready = t0
        self.sensors = SensorHub(
            self.camera, self.imu, loss_stop_s=cfg.watchdog.sensor_loss_stop_s, start_s=t0
        )
        self.cycle = SensingCycle(
            cfg,
            core,
            sensors=self.sensors,
            motors=self.motors,
            faults=self.faults,
            udp=self.udp,
            start_s=t0,
            unsafe=self.opts.unsafe,
            recording=rec,
            loopback=lb,
        )
        self.monitor.start()
        self._spawn(self.cycle.run(), "mas-cycle")
        self._motor_task = self._spawn(self.motors.run(t0), "mas-motors")
        self._spawn(self._heartbeat_task(), "mas-heartbeat")
        self._spawn(self._notify_task(), "mas-notify")
        if lb is not None:
            self._spawn(lb.run(t0), "mas-world")
            self._spawn(self._watch_world(lb), "mas-world-end")
        if self.opts.max_duration_s is not None:
            loop.call_later(self.opts.max_duration_s, self.request_stop, "duration")
        where = f"{self.listening[0]}:{self.listening[1]}"
        self.notifier.ready(f"listening on {where}")
        log.info(
            "MAS ready",
            listen=where,
            mode="loopback" if lb is not None else "robot",
            scenario=self.scenario.name if self.scenario is not None else None,
            cycle_period_s=cfg.link.cycle_period_s,
            envelope=self.envelope_state,
            recording=str(rec.path) if rec is not None else None,
        )
        if self.opts.unsafe:
            log.warning("safety envelope disabled (--unsafe): nothing on the robot limits commands")
        # everything built so far lives until exit: out of the collector's way, so a full
        # collection while running scans only what the cycles allocate (shorter GC pauses)
        gc.collect()
        gc.freeze()
        if self.opts.ready_line:
            try:
                print(f"MAS_LISTENING {where}", flush=True)
            except OSError as e:  # a parent that closed our stdout must not stop the robot
                log.warning("cannot print the ready line", error=str(e))
        self.ready.set()

    def _spawn(self, coro: Any, name: str) -> asyncio.Task[Any]:
        task = asyncio.create_task(coro, name=name)
        task.add_done_callback(self._task_done)
        self._tasks.append(task)
        return task

    def _task_done(self, task: asyncio.Task[Any]) -> None:
        if task.cancelled() or self._stop.is_set():
            return
        exc = task.exception()
        if exc is not None:
            log.error(
                "internal error: a daemon task died; stopping",
                task=task.get_name(),
                error=f"{type(exc).__name__}: {exc}",
                exc_info=exc,
            )
            self.request_stop("internal_error", exit_code=EXIT_INTERNAL)

    def _check_camera_rate(self, cfg: MasConfig) -> None:
        t_s = cfg.link.cycle_period_s
        if cfg.camera.backend != "file" and cfg.camera.fps * t_s < 1.0:
            log.warning(
                "camera slower than the cycle: some cycles reuse the previous frame",
                camera_fps=cfg.camera.fps,
                cycle_period_s=t_s,
            )

    def _metadata(self) -> dict[str, str]:
        cfg = self.cfg
        return {
            "program": "mas run",
            "mode": "loopback" if self.loopback is not None else "robot",
            "scenario": self.scenario.name if self.scenario is not None else "",
            "cycle_period_s": str(cfg.link.cycle_period_s),
            "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "clock": "monotonic",
        }

    # --- heartbeat, systemd ----------------------------------------------------------------------

    async def _heartbeat_task(self) -> None:
        loop = asyncio.get_running_loop()
        period = self.cfg.daemon.heartbeat_s
        while True:
            await asyncio.sleep(period)
            stall = self.monitor.beat()
            if stall is not None and self.faults is not None:
                now = loop.time()
                ms = round(stall.duration_s * 1e3)
                self.faults.raise_("loop", f"loop stall: event loop blocked {ms} ms", now)
                self.faults.clear("loop", now)

    def healthy(self, now: float) -> bool:
        """Loop, cycle and motor tasks alive and on time (gates the systemd WATCHDOG ping)."""
        cfg = self.cfg
        last_cycle = self.cycle.last_cycle_s if self.cycle is not None else None
        if last_cycle is None or self.motors is None or self.motors.last_tick_s is None:
            return self._t_ready is not None and now - self._t_ready < 1.0
        cycle_ok = now - last_cycle <= max(3 * cfg.link.cycle_period_s, 0.3)
        motor_ok = now - self.motors.last_tick_s <= max(5 * cfg.watchdog.motor_period_s, 0.3)
        return cycle_ok and motor_ok and all(not t.done() for t in self._tasks)

    def status_line(self) -> tuple[str, str]:
        core = self.core
        if core is None:
            return "starting", "starting"
        st = core.link.stats()
        latch = core.gate.latch
        tm = core.last_telemetry
        names = ",".join(fault_names(tm.faults)) if tm is not None else ""
        stop = "enabled" if latch is None else f"stopped: {latch.value}"
        if latch is Latch.FAULT and core.gate.fault_reason:
            stop += f" ({core.gate.fault_reason})"
        key = f"{st.state}|{core.mode.label}|{stop}|{names}"
        rtt = "-" if st.rtt_smoothed_s is None else f"{st.rtt_smoothed_s * 1e3:.1f} ms"
        last_ta = self.cycle.ta_ms.last if self.cycle is not None else None
        ta = "-" if last_ta is None else f"{last_ta:.1f} ms"
        text = (
            f"link {st.state} rtt {rtt} | {core.mode.label} | T_a {ta} | {stop} | "
            f"faults: {names or 'none'}"
        )
        return key, text

    async def _notify_task(self) -> None:
        loop = asyncio.get_running_loop()
        while True:
            now = loop.time()
            key, text = self.status_line()
            self.notifier.tick(now, healthy=self.healthy(now), key=key, text=text)
            await asyncio.sleep(self.notifier.poll_s)

    async def _watch_world(self, lb: Loopback) -> None:
        await lb.ended.wait()
        self.request_stop(lb.world.end_reason or "duration")

    # --- shutdown --------------------------------------------------------------------------------

    async def _shutdown(self) -> None:
        loop = asyncio.get_running_loop()
        self._t_end = loop.time()
        self.notifier.stopping(f"stopping ({self._end_reason}): motors to zero")
        log.info("MAS stopping", reason=self._end_reason)
        motors, faults = self.motors, self.faults
        if motors is not None and faults is not None and self.core is not None:
            world_over = self.loopback is not None and self.loopback.world.ended
            if not self._forced and not world_over:
                faults.raise_("shutdown", f"shutdown: {self._end_reason}", loop.time())
                await self._brake(motors)
            motors.stop()
            if self._motor_task is not None:
                with contextlib.suppress(BaseException):
                    await asyncio.wait_for(self._motor_task, 0.3)
            ok = await motors.zero(0.2 if self._forced else 0.5)
            log.info("motors at zero" if ok else "motor zero not acknowledged", acknowledged=ok)
        for task in self._tasks:
            task.cancel()
        for task in self._tasks:
            with contextlib.suppress(BaseException):
                await task
        self._write_report()

    async def _brake(self, motors: MotorLoop) -> None:
        """Let the motor task ramp the output to zero at the pitch-safe deceleration."""
        loop = asyncio.get_running_loop()
        end = loop.time() + self.cfg.daemon.shutdown_ramp_s
        while loop.time() < end and not self._forced:
            if motors.output == (0.0, 0.0) and motors.ticks > 0:
                return
            if self._motor_task is not None and self._motor_task.done():
                return
            await asyncio.sleep(self.cfg.watchdog.motor_period_s / 2)

    async def _close_everything(self) -> None:
        self.monitor.stop()
        if self.driver is not None:
            with contextlib.suppress(Exception):
                await asyncio.wait_for(self.driver.close(), 1.0)
        if self.imu is not None:
            with contextlib.suppress(Exception):
                await asyncio.wait_for(self.imu.stop(), 0.5)
        if self._imu_task is not None:
            self._imu_task.cancel()
            with contextlib.suppress(BaseException):
                await self._imu_task
        if self.camera is not None:
            cam = self.camera
            with contextlib.suppress(Exception):
                await asyncio.wait_for(asyncio.to_thread(cam.close), 0.5 if self._forced else 3.0)
        if self.udp is not None:
            self.udp.close()
        if self.core is not None:
            self.core.link.close()
        if self.recording is not None:
            with contextlib.suppress(Exception):
                self.recording.close()
        if self.loopback is not None:
            await self.loopback.close()
        self.notifier.close()

    # --- the report ------------------------------------------------------------------------------

    def _poll_report(self) -> dict[str, Any] | None:
        """What polling for the answers caught and cost; None while it is off."""
        udp = self.udp
        if udp is None or udp.poll_stats is None:
            return None
        return udp.poll_stats.report()

    def totals(self) -> DaemonTotals:
        core, motors, cycle = self.core, self.motors, self.cycle
        assert core is not None and motors is not None and cycle is not None
        sched = cycle.scheduler
        cycle.collect_responses()
        loop_now = asyncio.get_running_loop().time()
        t_end = self._t_end if self._t_end is not None else loop_now
        st = core.link.stats()
        accepted_any = core.gate.accepted > 0 or st.received > 0
        extra: dict[str, Any] = {
            "loop_stalls": self.monitor.stalls,
            "loop_stall_ms_max": round(self.monitor.longest_s * 1e3, 1),
            "local_faults": [
                {
                    "t_s": round(e.t_s - (self._t_ready or 0.0), 3),
                    "cause": e.cause,
                    "reason": e.reason,
                }
                for e in (self.faults.events if self.faults is not None else ())
            ],
            "timing_budget_episodes": cycle.budget.episodes,
            "timing_budget_broken_cycles": cycle.budget.broken_cycles,
            "cycle_errors": cycle.errors,
            **cycle.compute_ms.summary("cycle_compute_ms"),
            **cycle.response_ms.summary("response_ms"),
            "responses": cycle.response_ms.count,
            "motor": {
                "ticks": motors.ticks,
                "writes": motors.writes,
                "failed_exchanges": motors.failed_exchanges,
                "fault": motors.fault,
            },
            "camera": {
                "frames_used": self.sensors.frames_used if self.sensors else 0,
                "frames_reused": self.sensors.frames_reused if self.sensors else 0,
            },
            "inclinometer": {
                "samples": self.imu.parser_stats.samples if self.imu else 0,
                "checksum_errors": self.imu.parser_stats.checksum_errors if self.imu else 0,
                "reconnects": max(0, self.imu.stats.connects - 1) if self.imu else 0,
            },
            "udp": {
                "dropped_by_fault_in": self.udp.dropped_in if self.udp else 0,
                "dropped_by_fault_out": self.udp.dropped_out if self.udp else 0,
                "busy_poll": self._poll_report(),
            },
            "systemd": {"watchdog_pings": self.notifier.pings, "withheld": self.notifier.withheld},
        }
        if self.loopback is not None:
            extra["stop_distances"] = [
                {"t_s": s.t_s, "v_mps": s.v_mps, "distance_m": s.distance_m}
                for s in self.loopback.stops
            ]
        return DaemonTotals(
            runner="loopback" if self.loopback is not None else "robot",
            end_reason=self._end_reason,
            supervisor=core.mode.label if accepted_any else None,
            envelope=self.envelope_state,
            cycle_period_s=self.cfg.link.cycle_period_s,
            duration_s=t_end - (self._t_ready or t_end),
            cycles=core.stats.cycles,
            commands_accepted=core.gate.accepted,
            link=st.report(),
            watchdog_trips=core.gate.watchdog_trips,
            watchdog_latency_ms=motors.latency_ms,
            ta_ms=cycle.ta_ms,
            lateness_ms=sched.lateness_ms,
            deadline_misses=cycle.deadline_misses + sched.skipped,
            skipped_cycles=sched.skipped,
            envelope_interventions=core.stats.envelope_interventions,
            envelope_active_s=core.stats.envelope_active_s,
            extra=extra,
        )

    def report(self) -> dict[str, Any] | None:
        if self.core is None or self.motors is None or self.cycle is None:
            return None
        totals = self.totals()
        if self.loopback is None or self.scenario is None:
            return build_mas_report(totals)
        reason = (
            self._end_reason if self._end_reason in ("duration", "interrupted") else "interrupted"
        )
        return build_mas_report(
            totals,
            scenario=self.scenario.name,
            scenario_duration_s=self.scenario.duration_s,
            outcome=self.loopback.outcome(reason),
        )

    def _write_report(self) -> None:
        if self.opts.report is None:
            return
        report = self.report()
        if report is None:
            return
        try:
            atomic_write_json(self.opts.report, report)
            log.info("report written", path=self.opts.report)
        except (OSError, ValueError) as e:
            log.error("cannot write the report", path=self.opts.report, error=str(e))


def parse_listen(text: str) -> tuple[str, int]:
    try:
        return parse_hostport(text, what="listen address")
    except ValueError as e:
        raise UsageError(f"--listen / [link] listen: {e}") from None
