"""``rcs demo --scenario FILE [--headless] [--report FILE] [--supervisor MODE] [--unsafe]``:
the real two-process system over 127.0.0.1 in real time (DESIGN.md §6 loopback demo run).

The MAS runs as a child (``mas run --sim``) with an ephemeral key; this process is the operator
station: the scenario's scripted operator with ``--headless``, else the console (joystick or
keyboard). It prints a summary from the report it writes (``--report``), and with ``--plots DIR``
draws the run's plots from both recordings. ``--supervisor none`` is allowed here (it is a
simulator); ``--unsafe`` also turns the robot-side envelope off in the MAS child.

Exit 0 when the run completed (whatever happened to the vehicle), 1 when it failed (the MAS
died or never answered; the report says why), 2 for bad input, 130 on Ctrl-C (report written).
"""

from __future__ import annotations

import argparse
import asyncio
import dataclasses
import shlex
from pathlib import Path

import structlog

from common.cli import EXIT_FAIL, EXIT_INTERRUPTED, EXIT_OK, UsageError, add_log_format
from common.logs import configure
from rcs.commands.console import add_input_argument, choose_input, configure_console_logs
from rcs.daemon.app import RcsRun, RunResult
from rcs.daemon.demo import (
    DEFAULT_MAS_COMMAND,
    DemoOutcome,
    DemoSettings,
    run_demo,
    write_demo_report,
)
from rcs.daemon.demo_report import summary_lines
from rcs.daemon.haptics_out import HapticsOut
from rcs.daemon.operator import OperatorInput, ScriptedInput
from rcs.daemon.options import load_config
from rcs.supervisor import MODES

log = structlog.get_logger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", required=True, help="scenario TOML (sim/scenarios/...)")
    parser.add_argument(
        "--headless", action="store_true", help="no console: the scenario's scripted operator"
    )
    parser.add_argument("--report", help="write the demo report (JSON) here")
    parser.add_argument("--plots", metavar="DIR", help="draw the run's plots into DIR")
    parser.add_argument("--config", help="RCS config TOML (the vehicle comes from the scenario)")
    parser.add_argument("--supervisor", choices=MODES, help="supervisor mode (default: full)")
    parser.add_argument(
        "--unsafe", action="store_true", help="also run the MAS without its robot-side envelope"
    )
    parser.add_argument(
        "--peer",
        default="127.0.0.1:0",
        help="where the MAS child listens (default 127.0.0.1:0, a free port)",
    )
    parser.add_argument("--key", help="use this key file instead of an ephemeral one")
    parser.add_argument("--record", metavar="FILE.mcap", help="keep the RCS recording here")
    parser.add_argument("--mas-record", metavar="FILE.mcap", help="keep the MAS recording here")
    parser.add_argument("--mas-output", metavar="FILE", help="keep the MAS's log here")
    parser.add_argument(
        "--mas-command",
        default=shlex.join(DEFAULT_MAS_COMMAND),
        help="how to start the MAS (default: this Python's mas); 'run --sim ...' is appended",
    )
    parser.add_argument(
        "--ready-timeout-s", type=float, default=60.0, help="wait this long for MAS_LISTENING"
    )
    add_input_argument(parser)
    add_log_format(parser)


def settings(args: argparse.Namespace) -> DemoSettings:
    from sim.scenario import load_scenario

    path = Path(args.scenario)
    if not path.is_file():
        raise UsageError(f"--scenario {path}: no such file; e.g. sim/scenarios/path2.toml")
    scenario = load_scenario(path)
    if args.headless and not scenario.operator:
        raise UsageError(f"{path}: no [[operator]] steps for --headless; add some or drop it")
    cfg = load_config(args)
    cfg = dataclasses.replace(cfg, vehicle=scenario.vehicle)  # the simulated robot's vehicle
    for name in ("record", "mas_record"):
        p = getattr(args, name)
        if p is not None and Path(p).exists():
            raise UsageError(f"--{name.replace('_', '-')} {p} exists; recordings never overwrite")
    if not args.ready_timeout_s > 0:
        raise UsageError("--ready-timeout-s must be positive")
    command = shlex.split(args.mas_command)
    if not command:
        raise UsageError("--mas-command is empty")
    return DemoSettings(
        scenario_path=path,
        scenario_name=scenario.name or path.stem,
        scenario_duration_s=scenario.duration_s,
        cfg=cfg,
        mode=cfg.supervisor.mode,
        headless=args.headless,
        unsafe=args.unsafe,
        listen=args.peer,
        key_file=Path(args.key) if args.key else None,
        record=Path(args.record) if args.record else None,
        mas_record=Path(args.mas_record) if args.mas_record else None,
        keep_recordings_for_plots=bool(args.plots),
        mas_output=Path(args.mas_output) if args.mas_output else None,
        mas_command=command,
        ready_timeout_s=args.ready_timeout_s,
    )


def run(args: argparse.Namespace) -> int:
    stream = None
    if args.headless:
        configure(args.log_format, args.log_level)
    else:
        stream = configure_console_logs(args)
    try:
        s = settings(args)
        return _run(args, s)
    finally:
        if stream is not None:
            stream.close()


def _run(args: argparse.Namespace, s: DemoSettings) -> int:
    from sim.scenario import load_scenario

    scenario = load_scenario(s.scenario_path)

    def make_input() -> tuple[OperatorInput, HapticsOut]:
        if args.headless:
            return ScriptedInput(scenario.operator), HapticsOut(None)
        operator, haptics, why = choose_input(args.input, s.cfg)
        log.info("console_input", input=operator.kind, why=why)
        return operator, haptics

    async def drive(
        rcs_run: RcsRun, stop: asyncio.Event, duration_s: float, connect_timeout_s: float
    ) -> RunResult:
        if args.headless:
            return await rcs_run.run(
                stop, duration_s=duration_s, connect_timeout_s=connect_timeout_s
            )
        from rcs.console.app import run_console

        return await run_console(
            rcs_run, stop, duration_s=duration_s, connect_timeout_s=connect_timeout_s
        )

    notes: list[str] = []

    def after(outcome: DemoOutcome) -> None:
        if args.plots and outcome.rcs_log is not None:
            notes.extend(_plots(outcome, scenario.terrain, args.plots))

    try:
        outcome = asyncio.run(run_demo(s, make_input, drive, after))
    except KeyboardInterrupt:  # Ctrl-C while the MAS was starting: no run to report on
        if args.report:
            write_demo_report(Path(args.report), _not_started(s))
        print("rcs demo: interrupted before the run started", flush=True)
        return EXIT_INTERRUPTED
    if args.report:
        write_demo_report(Path(args.report), outcome.report)
    for line in summary_lines(outcome.report):
        print(line)
    if args.report:
        print(f"report: {args.report}")
    for note in notes:
        print(note)
    if outcome.interrupted:
        return EXIT_INTERRUPTED
    return EXIT_FAIL if outcome.error else EXIT_OK


def _not_started(s: DemoSettings) -> dict[str, object]:
    from rcs.daemon.demo_report import build_demo_report

    return build_demo_report(
        scenario=s.scenario_name,
        supervisor=s.mode,
        scenario_duration_s=s.scenario_duration_s,
        mas_report=None,
        restricted_s=0.0,
        stopped_s=0.0,
        link={},
        rcs={},
        interrupted=True,
        reached_duration=False,
        error="interrupted before the run started",
    )


def _plots(outcome: DemoOutcome, terrain: object, out_dir: str) -> list[str]:
    from rcs.daemon.plotting import load_run_record, write_run_plots
    from sim.heightmap import Heightmap

    assert outcome.rcs_log is not None
    lines: list[str] = []
    try:
        try:
            record, _meta = load_run_record(outcome.rcs_log, outcome.mas_log)
        except UsageError as e:
            if outcome.mas_log is None:
                raise
            lines.append(f"the MAS recording is not usable ({e}): plotting the RCS side only")
            record, _meta = load_run_record(outcome.rcs_log, None)
        paths, note = write_run_plots(
            record, terrain if isinstance(terrain, Heightmap) else None, out_dir
        )
    except UsageError as e:
        return [*lines, f"no plots: {e}"]
    lines.append(f"plots: {', '.join(str(p) for p in paths)}")
    if note:
        lines.append(note)
    return lines
