"""One RCS run: the composition of the core, the UDP endpoint, the operator's input, the forces,
the recording, the run accounting and the alarms. Every ``rcs`` daemon command builds one.

    run = RcsRun(cfg, psk, peer, operator=ScriptedInput(steps), start_armed=True)
    result = await run.run(stop, duration_s=14.0)

The run starts when the link is first established (a script's clock starts there, and the
accounting of restricted_s / stopped_s). A refresh task at ~10 Hz recomputes the alarms (logged
once when raised and once when cleared), pings the systemd watchdog while the loop is healthy
and calls ``on_refresh`` (the console redraws there). On the way out the operator's hands come
off (zero command, no deadman) for two command periods so the robot stops at once instead of
by its watchdog, then the socket, the recording and the joystick are closed.
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import structlog

from common.recorder import Recorder
from common.sdnotify import SystemdNotifier
from protocol.link import LinkState
from rcs.config import RcsConfig
from rcs.core import RcsCore, Received
from rcs.daemon.accounting import RunAccounting
from rcs.daemon.cycle_record import CHANNEL, META_CHANNEL, cycle_message
from rcs.daemon.endpoint import RcsEndpoint, open_endpoint
from rcs.daemon.haptics_out import HapticsOut
from rcs.daemon.operator import OperatorInput
from rcs.daemon.status import Alarm, StatusTracker, alarm_changes
from rcs.supervisor import Decision, Intent, events

log = structlog.get_logger(__name__)

_HANDS_OFF = Intent(0.0, 0.0, deadman=False)


@dataclass
class RunResult:
    """How a run went, for reports and exit codes."""

    end_reason: str  # "duration", "stopped" (stop event), "connect_timeout", "input_failed"
    started: bool  # the link came up at least once
    duration_s: float  # from the start of the run (link up) to its end; 0 if never started
    restricted_s: float
    stopped_s: float
    link: dict[str, Any]
    rcs: dict[str, Any] = field(default_factory=dict)


class RcsRun:
    def __init__(
        self,
        cfg: RcsConfig,
        psk: bytes,
        peer: tuple[str, int],
        *,
        operator: OperatorInput,
        mode: str | None = None,
        start_armed: bool = False,
        haptics: HapticsOut | None = None,
        recorder: Recorder | None = None,
        record_meta: dict[str, Any] | None = None,
        notifier: SystemdNotifier | None = None,
        random_bytes: Callable[[int], bytes] = os.urandom,
    ) -> None:
        self.cfg = cfg
        self.peer = peer
        self.peer_text = f"{peer[0]}:{peer[1]}"
        self.core = RcsCore(
            cfg, psk, peer, mode=mode, random_bytes=random_bytes, start_armed=start_armed
        )
        self.core.on_decision = self._on_decision
        self.operator = operator
        self.haptics = haptics or HapticsOut(None)
        self.recorder = recorder
        self.notifier = notifier
        self.status = StatusTracker(
            cfg.link.cycle_period_s,
            budget_violations=cfg.supervisor.budget_violations,
            input_kind=operator.kind,
        )
        self.endpoint: RcsEndpoint | None = None
        self.opened_s: float | None = None
        self.started_s: float | None = None
        self.accounting: RunAccounting | None = None
        self.alarms: list[Alarm] = []
        self.now_s = 0.0
        self.refreshes = 0
        self._closing = False
        self._last_rx: Received | None = None
        self._prev_decision: Decision | None = None
        self._pending: list[Decision] = []  # decisions whose bookkeeping waits for the send
        self._log = log.bind(peer=self.peer_text, mode=self.core.mode.value)
        if recorder is not None:
            p = cfg.vehicle
            meta = {
                "supervisor": self.core.mode.value,
                "cycle_period_s": cfg.link.cycle_period_s,
                "cg_height_m": p.cg_height_m,
                "d_tr_m": p.d_tr_m,
                "peer": self.peer_text,
                "input": operator.kind,
            }
            meta.update(record_meta or {})
            recorder.write(META_CHANNEL, time.time_ns(), meta)
            recorder.flush()

    # --- hooks the endpoint runs around every core call ---------------------------------------

    def _before(self, now: float) -> None:
        self.now_s = now
        intent = _HANDS_OFF if self._closing else self.operator.intent(now)
        self.core.set_intent(intent)  # the core holds zero until the robot is enabled

    def _after(self, now: float) -> None:
        """After the call's datagrams left: the decisions' bookkeeping, then the run's start."""
        pending, self._pending = self._pending, []
        for d in pending:
            self._account(d)
        if self.started_s is None and self.core.link.state is LinkState.ESTABLISHED:
            self.started_s = now
            self.accounting = RunAccounting(now)
            self.operator.started(now)
            self._log.info("run_started", after_s=round(now - (self.opened_s or now), 3))

    def _on_decision(self, d: Decision) -> None:
        # called inside the core's step, before its command is encoded and sent: keep it to a
        # list append, and do the rest in _after (haptics, accounting, logs, status, recording)
        self._pending.append(d)

    def _account(self, d: Decision) -> None:
        core = self.core
        self.haptics.apply(d)
        if self.accounting is not None and not self._closing:
            self.accounting.on_decision(d)
        for level, event, fields in events(self._prev_decision, d):
            getattr(self._log, level)(event, **fields)
        self._prev_decision = d
        rx = core.latest
        if rx is not None and rx is not self._last_rx:
            self._last_rx = rx
            self.status.on_packet(rx.telemetry, core.link.stats().rtt_last_s)
            if self.recorder is not None:
                start = self.started_s if self.started_s is not None else d.t_s
                self.recorder.write(CHANNEL, time.time_ns(), cycle_message(core, d.t_s, start))
                self.recorder.flush()

    # --- the run ------------------------------------------------------------------------------

    @property
    def ever_connected(self) -> bool:
        return self.started_s is not None

    def refresh(self, now: float) -> None:
        """Recompute the alarms (log the changes) and tell systemd we are alive."""
        core = self.core
        rx = core.latest
        new = self.status.alarms(
            link_established=core.link_ok,
            ever_connected=self.ever_connected,
            connecting_s=now - (self.opened_s if self.opened_s is not None else now),
            peer=self.peer_text,
            decision=core.decision,
            telemetry=rx.telemetry if rx is not None else None,
            operator_alarms=self.operator.alarms,
        )
        raised, cleared = alarm_changes(self.alarms, new)
        for a in raised:
            lvl = "info" if a.level == "info" else a.level
            getattr(self._log, lvl)("alarm", alarm=a.key, text=a.text, remedy=a.remedy)
        for a in cleared:
            self._log.info("alarm_cleared", alarm=a.key)
        self.alarms = new
        self.refreshes += 1
        n = self.notifier
        if n is not None and n.enabled:
            n.watchdog()
            if self.refreshes % 10 == 1:
                n.status(self.status_line())

    def status_line(self) -> str:
        core = self.core
        st = core.link.stats()
        rtt = "?" if st.rtt_smoothed_s is None else f"{1e3 * st.rtt_smoothed_s:.1f} ms"
        d = core.decision
        what = d.describe() if d is not None else "no decision yet"
        worst = self.alarms[0].key if self.alarms else "no alarms"
        return f"link {core.link.state.value}, rtt {rtt}, {what}, {worst}"

    async def run(
        self,
        stop: asyncio.Event,
        *,
        duration_s: float | None = None,
        connect_timeout_s: float | None = None,
        on_refresh: Callable[[RcsRun], None] | None = None,
        refresh_s: float = 0.1,
    ) -> RunResult:
        """Drive until ``stop`` is set, ``duration_s`` after the start, or no link in time."""
        loop = asyncio.get_running_loop()
        self.endpoint = await open_endpoint(
            self.core,
            self.peer,
            before=self._before,
            after=self._after,
            poll_window_s=self.cfg.link.poll_window_s,
        )
        self.opened_s = self.endpoint.start()
        self._log.info("rcs_connecting", input=self.operator.kind)
        if self.notifier is not None:
            self.notifier.ready(f"connecting to {self.peer_text}")
        input_task = asyncio.ensure_future(self.operator.run(stop))
        # everything built so far lives until exit: out of the collector's way, so a full
        # collection while driving scans only what the run allocates (as the MAS does)
        gc.collect()
        gc.freeze()
        end_reason = "stopped"
        try:
            while not stop.is_set():
                now = loop.time()
                self.refresh(now)
                if on_refresh is not None:
                    on_refresh(self)
                if (
                    connect_timeout_s is not None
                    and self.started_s is None
                    and now - self.opened_s > connect_timeout_s
                ):
                    end_reason = "connect_timeout"
                    break
                if (
                    duration_s is not None
                    and self.started_s is not None
                    and now - self.started_s >= duration_s
                ):
                    end_reason = "duration"
                    break
                if input_task.done():
                    error = None if input_task.cancelled() else input_task.exception()
                    if error is not None:
                        self._log.error("input_failed", error=str(error))
                        end_reason = "input_failed"
                        break
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(stop.wait(), refresh_s)
        finally:
            end = loop.time()
            if self.accounting is not None:
                self.accounting.finish(end)
            self._closing = True  # from here on: hands off, and nothing more is accounted
            await self._shutdown(input_task)
        return self.result(end_reason, end)

    async def _shutdown(self, input_task: asyncio.Future[None]) -> None:
        self._closing = True
        if self.notifier is not None:
            self.notifier.stopping("stopping: commanding zero")
        if self.core.link_ok:  # let the command stream carry a zero, no-deadman command
            with contextlib.suppress(asyncio.CancelledError):
                await asyncio.sleep(2.2 * self.core.command_period_s)
        if self.endpoint is not None:
            self.endpoint.close()
        input_task.cancel()
        with contextlib.suppress(asyncio.CancelledError, Exception):
            await input_task
        self.operator.close()
        if self.recorder is not None:
            self.recorder.close()
        self._log.info("rcs_stopped", **self.core.link.stats().report())

    def result(self, end_reason: str, end_s: float) -> RunResult:
        acc = self.accounting
        return RunResult(
            end_reason=end_reason,
            started=self.started_s is not None,
            duration_s=0.0 if self.started_s is None else end_s - self.started_s,
            restricted_s=acc.restricted_s if acc is not None else 0.0,
            stopped_s=acc.stopped_s if acc is not None else 0.0,
            link=self.core.link.stats().report(),
            rcs=self.counters(),
        )

    def counters(self) -> dict[str, Any]:
        s = self.core.stats
        env = self.status.envelope
        ep = self.endpoint
        out: dict[str, Any] = {
            "decisions": s.decisions,
            "commands_sent": s.commands_sent,
            "telemetry_received": s.telemetry_received,
            "link_losses": s.link_losses,
            "budget_broken_packets": self.status.budget_broken_packets,
            "envelope_episodes_seen": env.episodes,
            "envelope_packets_seen": env.packets,
            "haptic_cues": self.haptics.cues,
            "socket_errors": ep.socket_errors if ep is not None else 0,
            "internal_errors": ep.internal_errors if ep is not None else 0,
            "busy_poll": (
                ep.poll_stats.report() if ep is not None and ep.poll_stats is not None else None
            ),
        }
        return out
