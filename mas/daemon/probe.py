"""A scripted operator station for checking a running MAS: tests, benchmarks, bench-top checks.

``ScriptedStation`` is the RCS side of the real link (protocol.udp client, the real Link and
its handshake) without a supervisor: it streams the command you set every T_s/2, as the RCS
does, and keeps every terrain packet it receives. ``pause()`` stops the command stream (the
link's heartbeats go on: the MAS command watchdog must act); ``close()`` drops the link.

``spawn_mas(...)`` starts ``mas run`` as a child process and reads its ``MAS_LISTENING
HOST:PORT`` line, so a test or a benchmark drives the real daemon exactly as ``rcs demo`` does.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import signal
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from protocol.config import LinkConfig
from protocol.events import Event, MessageReceived
from protocol.link import LinkState
from protocol.messages import Command, CommandFlag, SupervisorMode, Telemetry
from protocol.udp import LinkEndpoint, open_client

READY_PREFIX = "MAS_LISTENING "


@dataclass(frozen=True)
class Received:
    at_s: float  # loop clock on the station
    telemetry: Telemetry


@dataclass
class StationCommand:
    v_mps: float = 0.0
    omega_rad_s: float = 0.0
    deadman: bool = True
    reenable: bool = False
    estop: bool = False


class ScriptedStation:
    def __init__(
        self,
        psk: bytes,
        peer: tuple[str, int],
        *,
        cycle_period_s: float = 0.1,
        supervisor: SupervisorMode = SupervisorMode.FULL,
    ) -> None:
        self._psk = psk
        self.peer = peer
        self.cycle_period_s = cycle_period_s
        self.supervisor = supervisor
        self.command = StationCommand()
        self.received: list[Received] = []
        self.sent: list[tuple[float, int, Command]] = []  # (time, seq, command)
        self.endpoint: LinkEndpoint | None = None
        self._task: asyncio.Task[None] | None = None
        self._paused = False

    async def start(self) -> None:
        self.endpoint = await open_client(
            self._psk,
            self.peer,
            LinkConfig.for_cycle(self.cycle_period_s),
            on_event=self._on_event,
        )
        self._task = asyncio.create_task(self._stream(), name="station-commands")

    def _on_event(self, ev: Event) -> None:
        if isinstance(ev, MessageReceived) and isinstance(ev.message, Telemetry) and ev.newest:
            self.received.append(Received(asyncio.get_running_loop().time(), ev.message))

    def set(
        self,
        v_mps: float = 0.0,
        omega_rad_s: float = 0.0,
        *,
        deadman: bool = True,
        reenable: bool = False,
        estop: bool = False,
    ) -> None:
        self.command = StationCommand(v_mps, omega_rad_s, deadman, reenable, estop)

    def pause(self, paused: bool = True) -> None:
        """Stop (or resume) the command stream; the link itself stays up."""
        self._paused = paused

    @property
    def established(self) -> bool:
        return self.endpoint is not None and self.endpoint.link.state is LinkState.ESTABLISHED

    @property
    def latest(self) -> Telemetry | None:
        return self.received[-1].telemetry if self.received else None

    async def _stream(self) -> None:
        loop = asyncio.get_running_loop()
        period = self.cycle_period_s / 2
        t0 = loop.time()
        i = 0
        while True:
            i += 1
            await asyncio.sleep(max(0.0, t0 + i * period - loop.time()))
            if self._paused or not self.established or self.endpoint is None:
                continue
            c = self.command
            flags = CommandFlag.NONE
            if c.deadman:
                flags |= CommandFlag.DEADMAN
            if c.reenable:
                flags |= CommandFlag.REENABLE
            if c.estop:
                flags |= CommandFlag.ESTOP
            cmd = Command(
                v_mps=c.v_mps,
                omega_rad_s=c.omega_rad_s,
                supervisor=self.supervisor,
                flags=flags,
                terrain_cycle=self.latest.cycle if self.latest is not None else 0,
            )
            seq = self.endpoint.send(cmd)
            if seq is not None:
                self.sent.append((loop.time(), seq, cmd))

    async def wait_for(
        self, predicate: Callable[[], bool], timeout_s: float, what: str = "condition"
    ) -> None:
        loop = asyncio.get_running_loop()
        end = loop.time() + timeout_s
        while not predicate():
            if loop.time() > end:
                raise TimeoutError(f"{what} not reached within {timeout_s} s")
            await asyncio.sleep(0.01)

    async def close(self) -> None:
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
            self._task = None
        if self.endpoint is not None:
            self.endpoint.close()
            self.endpoint = None


@dataclass
class MasProcess:
    """A ``mas run`` child process and the address it listens on."""

    proc: asyncio.subprocess.Process
    address: tuple[str, int]
    stdout_lines: list[str] = field(default_factory=list)

    async def terminate(self, timeout_s: float = 10.0) -> int:
        """SIGTERM, then wait (SIGKILL after ``timeout_s``). Returns the exit status."""
        if self.proc.returncode is None:
            with contextlib.suppress(ProcessLookupError):
                self.proc.send_signal(signal.SIGTERM)
        try:
            return await asyncio.wait_for(self.proc.wait(), timeout_s)
        except TimeoutError:
            with contextlib.suppress(ProcessLookupError):
                self.proc.kill()
            return await self.proc.wait()


def sim_run_args(scenario: Path, key: Path, report: Path, config: Path | None = None) -> list[str]:
    """``mas run`` arguments for a loopback session on an ephemeral port: the simulated
    scenario, the key, the report, JSON logs at warning (the benchmarks' quiet set-up)."""
    cfg = ["--config", str(config)] if config is not None else []
    return [
        "--sim",
        str(scenario),
        *cfg,
        "--listen",
        "127.0.0.1:0",
        "--key",
        str(key),
        "--report",
        str(report),
        "--log-format",
        "json",
        "--log-level",
        "warning",
    ]


async def spawn_mas(
    args: Sequence[str],
    *,
    timeout_s: float = 30.0,
    stderr: int | None = None,
    env: dict[str, str] | None = None,
) -> MasProcess:
    """Start ``python -m mas.cli run ARGS`` and wait for its MAS_LISTENING line."""
    proc = await asyncio.create_subprocess_exec(
        sys.executable,
        "-m",
        "mas.cli",
        "run",
        *args,
        stdout=asyncio.subprocess.PIPE,
        stderr=stderr,
        env={**os.environ, **(env or {})},
    )
    assert proc.stdout is not None
    lines: list[str] = []
    try:
        while True:
            raw = await asyncio.wait_for(proc.stdout.readline(), timeout_s)
            if not raw:
                code = await proc.wait()
                raise RuntimeError(f"mas run exited ({code}) before listening: {lines}")
            line = raw.decode().strip()
            lines.append(line)
            if line.startswith(READY_PREFIX):
                host, _, port = line[len(READY_PREFIX) :].rpartition(":")
                return MasProcess(proc, (host, int(port)), lines)
    except BaseException:
        if proc.returncode is None:
            proc.kill()
            await proc.wait()
        raise
