"""The loopback demo: ``mas run --sim`` as a child on 127.0.0.1, this RCS against it, one report.

1. A private temporary directory (0700) with an ephemeral link key (0600); removed at the end.
2. ``mas run --sim SCENARIO --listen 127.0.0.1:0 --key K --report R`` in its own process group;
   its MAS_LISTENING line gives the port (rcs.daemon.child).
3. The operator side (the scripted operator, armed, or the console) runs for the scenario's
   duration from the moment the link is up, or until the MAS exits by itself (a turnover ends
   its run) or the operator stops (Ctrl-C, q).
4. The MAS gets SIGTERM (SIGKILL after a timeout): it stops its motors and writes its report.
5. The report merges the MAS's truth with the RCS's own figures (rcs.daemon.demo_report).

Teardown runs on every path (a child that dies, a Ctrl-C, an exception); a second Ctrl-C kills
the child at once. If we are killed outright, the kernel's PDEATHSIG stops the child.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import sys
from collections.abc import Awaitable, Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import structlog

from common.files import atomic_write_json
from protocol.keys import load_key
from rcs.config import RcsConfig
from rcs.daemon.app import RcsRun, RunResult
from rcs.daemon.child import ChildError, MasChild, ephemeral_dir, ephemeral_key
from rcs.daemon.demo_report import build_demo_report
from rcs.daemon.haptics_out import HapticsOut
from rcs.daemon.operator import OperatorInput
from rcs.daemon.options import open_recorder
from rcs.daemon.signals import StopSignals

log = structlog.get_logger(__name__)

DEFAULT_MAS_COMMAND = (sys.executable, "-m", "mas.cli")


@dataclass
class DemoSettings:
    scenario_path: Path
    scenario_name: str
    scenario_duration_s: float
    cfg: RcsConfig
    mode: str
    headless: bool
    unsafe: bool = False
    listen: str = "127.0.0.1:0"
    key_file: Path | None = None  # None: an ephemeral key
    record: Path | None = None  # the RCS recording (kept)
    mas_record: Path | None = None  # the MAS recording (kept)
    keep_recordings_for_plots: bool = False  # record into the temp dir when not given
    mas_output: Path | None = None  # the MAS's log (kept); default: in the temp dir
    mas_command: Sequence[str] = DEFAULT_MAS_COMMAND
    ready_timeout_s: float = 60.0
    connect_timeout_s: float = 20.0
    stop_timeout_s: float = 8.0
    extra_mas_args: Sequence[str] = ()


@dataclass
class DemoOutcome:
    report: dict[str, Any]
    interrupted: bool
    error: str | None
    rcs_log: Path | None = None  # recordings still on disk when the drive function returns
    mas_log: Path | None = None
    mas_exit: int | None = None
    mas_log_tail: list[str] = field(default_factory=list)


Drive = Callable[[RcsRun, asyncio.Event, float, float], Awaitable[RunResult]]
MakeInput = Callable[[], tuple[OperatorInput, HapticsOut]]


def mas_argv(s: DemoSettings, key: Path, report: Path, mas_record: Path | None) -> list[str]:
    argv = [
        *s.mas_command,
        "run",
        "--sim",
        str(s.scenario_path),
        "--listen",
        s.listen,
        "--key",
        str(key),
        "--report",
        str(report),
        "--log-format",
        "json",
        "--max-duration-s",
        f"{s.scenario_duration_s + 60.0:g}",
    ]
    if s.unsafe:
        argv.append("--unsafe")
    if mas_record is not None:
        argv += ["--record", str(mas_record)]
    argv += list(s.extra_mas_args)
    return argv


async def run_demo(
    s: DemoSettings,
    make_input: MakeInput,
    drive: Drive,
    after: Callable[[DemoOutcome], None] | None = None,
) -> DemoOutcome:
    """Run the demo; ``after`` sees the outcome while the temporary files still exist."""
    loop = asyncio.get_running_loop()
    stop = asyncio.Event()
    child: MasChild | None = None

    def kill_child() -> None:
        if child is not None:
            child.kill_now()

    signals = StopSignals(loop, stop, on_second=kill_child)
    try:
        with ephemeral_dir() as tmp:
            key = s.key_file or ephemeral_key(tmp)
            psk = load_key(key)
            mas_report_path = tmp / "mas-report.json"
            want = s.keep_recordings_for_plots
            mas_rec = s.mas_record or (tmp / "mas.mcap" if want else None)
            rcs_rec = s.record or (tmp / "rcs.mcap" if want else None)
            mas_out = s.mas_output or tmp / "mas.log"
            argv = mas_argv(s, key, mas_report_path, mas_rec)
            log.info("demo_starting_mas", scenario=s.scenario_name, mode=s.mode)
            start = asyncio.ensure_future(
                MasChild.start(argv, ready_timeout_s=s.ready_timeout_s, log_file=mas_out)
            )
            stopper = asyncio.ensure_future(stop.wait())
            await asyncio.wait({start, stopper}, return_when=asyncio.FIRST_COMPLETED)
            if not start.done():  # Ctrl-C while the MAS starts
                start.cancel()
                with contextlib.suppress(asyncio.CancelledError, ChildError):
                    await start
                stopper.cancel()
                raise KeyboardInterrupt
            stopper.cancel()
            child = start.result()  # ChildError propagates: a UsageError, exit 2
            result, rcs_run, outcome = await _operate(
                s, child, psk, make_input, drive, stop, signals, rcs_rec
            )
            outcome.mas_log = mas_rec
            outcome.rcs_log = rcs_rec
            outcome.report = _report(s, result, rcs_run, outcome, mas_report_path)
            if after is not None:
                after(outcome)
            return outcome
    finally:
        if child is not None and child.returncode is None:
            await child.stop(s.stop_timeout_s)
        signals.close()


async def _operate(  # noqa: PLR0917
    s: DemoSettings,
    child: MasChild,
    psk: bytes,
    make_input: MakeInput,
    drive: Drive,
    stop: asyncio.Event,
    signals: StopSignals,
    rcs_rec: Path | None,
) -> tuple[RunResult, RcsRun, DemoOutcome]:
    assert child.address is not None
    operator, haptics = make_input()
    meta = {
        "command": "rcs demo",
        "scenario": s.scenario_name,
        "scenario_path": str(s.scenario_path.resolve()),
    }
    recorder = open_recorder(rcs_rec, {k: str(v) for k, v in meta.items()})
    rcs_run = RcsRun(
        s.cfg,
        psk,
        child.address,
        operator=operator,
        mode=s.mode,
        start_armed=s.headless,
        haptics=haptics,
        recorder=recorder,
        record_meta=meta,
    )
    exited = asyncio.Event()

    async def watch() -> None:
        await child.wait()
        exited.set()
        stop.set()

    watcher = asyncio.ensure_future(watch())
    error: str | None = None
    try:
        result = await drive(rcs_run, stop, s.scenario_duration_s, s.connect_timeout_s)
    finally:
        watcher.cancel()
    mas_exit = await child.stop(s.stop_timeout_s)
    if result.end_reason == "connect_timeout":
        error = f"no link to the MAS within {s.connect_timeout_s:g} s{child.log_hint()}"
    elif exited.is_set() and mas_exit not in (0, None):
        error = f"the MAS exited with status {mas_exit} during the run{child.log_hint()}"
    out = DemoOutcome(
        report={},
        interrupted=signals.interrupted or signals.terminated,
        error=error,
        mas_exit=mas_exit,
        mas_log_tail=child.log_tail(),
    )
    return result, rcs_run, out


def _report(
    s: DemoSettings, result: RunResult, rcs_run: RcsRun, o: DemoOutcome, mas_report_path: Path
) -> dict[str, Any]:
    mas_report: dict[str, Any] | None = None
    error = o.error
    try:
        loaded = json.loads(mas_report_path.read_text())
        mas_report = loaded if isinstance(loaded, dict) else None
    except (OSError, ValueError) as e:
        why = "it wrote no report" if isinstance(e, FileNotFoundError) else f"bad report: {e}"
        error = error or f"the MAS {why} (exit status {o.mas_exit})"
    reached = result.end_reason == "duration"
    rcs = dict(result.rcs)
    rcs.update(
        end_reason=result.end_reason,
        run_s=round(result.duration_s, 3),
        mas_exit_status=o.mas_exit,
    )
    return build_demo_report(
        scenario=s.scenario_name,
        supervisor=rcs_run.core.mode.value,
        scenario_duration_s=s.scenario_duration_s,
        mas_report=mas_report,
        restricted_s=result.restricted_s,
        stopped_s=result.stopped_s,
        link=result.link,
        rcs=rcs,
        interrupted=o.interrupted,
        reached_duration=reached,
        error=error,
    )


def write_demo_report(path: Path, report: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_json(path, report)
