"""``rcs run --headless [--script SCENARIO]``: the operator daemon without a UI.

With ``--script`` the scenario's ``[[operator]]`` steps drive (armed from the start, timed from
the moment the link comes up) for the scenario's duration, then the robot gets a zero command
and the daemon exits. Without it the joystick drives until SIGTERM / Ctrl-C (as the systemd
user service does); with no usable joystick it refuses and says why. Exit 0 on a normal end,
1 when the MAS never answered, 2 for bad input, 130 on Ctrl-C.
"""

from __future__ import annotations

import argparse
import asyncio

import structlog

from common.cli import EXIT_FAIL, EXIT_INTERRUPTED, EXIT_OK, UsageError
from common.files import atomic_write_json
from common.logs import configure
from common.sdnotify import SystemdNotifier
from rcs.daemon.app import RcsRun, RunResult
from rcs.daemon.haptics_out import HapticsOut
from rcs.daemon.operator import JoystickInput, OperatorInput, ScriptedInput
from rcs.daemon.options import (
    add_common_arguments,
    check_unsafe,
    joystick_session,
    link_key,
    load_config,
    open_recorder,
    peer_address,
)
from rcs.daemon.signals import StopSignals

log = structlog.get_logger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--headless",
        action="store_true",
        default=True,
        help="no UI (the only mode of rcs run; for the console use rcs console)",
    )
    parser.add_argument(
        "--script", metavar="SCENARIO", help="drive the scenario's [[operator]] steps"
    )
    parser.add_argument(
        "--duration-s", type=float, help="stop after this long (default: the script's duration)"
    )
    parser.add_argument(
        "--connect-timeout-s",
        type=float,
        help="give up if the MAS does not answer in this time (default: 30 s with --script, "
        "else keep trying)",
    )
    parser.add_argument("--report", help="write the RCS side's JSON report here on exit")
    add_common_arguments(parser)


def run(args: argparse.Namespace) -> int:
    configure(args.log_format, args.log_level)
    cfg = load_config(args)
    mode = cfg.supervisor.mode
    check_unsafe(mode, args.unsafe)
    peer = peer_address(args, cfg)
    psk = link_key(args, cfg)
    duration = args.duration_s
    if duration is not None and not duration > 0:
        raise UsageError(f"--duration-s must be positive, got {duration}")
    connect_timeout = args.connect_timeout_s
    operator: OperatorInput
    haptics = HapticsOut(None)
    meta = {"command": "rcs run", "supervisor": mode, "peer": f"{peer[0]}:{peer[1]}"}
    if args.script:
        from sim.scenario import load_scenario

        scenario = load_scenario(args.script)
        if not scenario.operator:
            raise UsageError(f"{args.script}: no [[operator]] steps to drive; add some")
        operator = ScriptedInput(scenario.operator)
        duration = duration if duration is not None else scenario.duration_s
        connect_timeout = 30.0 if connect_timeout is None else connect_timeout
        meta.update(scenario=scenario.name, scenario_path=str(args.script))
    else:
        try:
            session = joystick_session(cfg)
        except UsageError as e:
            raise UsageError(
                f"no joystick to drive with ({e}); connect one (see [joystick] device / name), "
                "or drive a scenario's operator script with --script SCENARIO"
            ) from None
        operator = JoystickInput(session)
        haptics = HapticsOut(session)
    recorder = open_recorder(args.record, meta)
    rcs_run = RcsRun(
        cfg,
        psk,
        peer,
        operator=operator,
        start_armed=isinstance(operator, ScriptedInput),
        haptics=haptics,
        recorder=recorder,
        record_meta=dict(meta),
        notifier=SystemdNotifier(),
    )
    result, signals = asyncio.run(_drive(rcs_run, duration, connect_timeout))
    if args.report:
        atomic_write_json(args.report, rcs_report(rcs_run, result))
    if result.end_reason == "connect_timeout":
        log.error("mas_no_answer", peer=rcs_run.peer_text, timeout_s=connect_timeout)
        return EXIT_FAIL
    if signals.interrupted:
        return EXIT_INTERRUPTED
    return EXIT_OK


async def _drive(
    rcs_run: RcsRun, duration: float | None, connect_timeout: float | None
) -> tuple[RunResult, StopSignals]:
    stop = asyncio.Event()
    signals = StopSignals(asyncio.get_running_loop(), stop)
    try:
        result = await rcs_run.run(stop, duration_s=duration, connect_timeout_s=connect_timeout)
    finally:
        signals.close()
    return result, signals


def rcs_report(rcs_run: RcsRun, result: RunResult) -> dict[str, object]:
    """What the operator side knows of a run (the robot's truth is in the MAS's report)."""
    return {
        "supervisor": rcs_run.core.mode.value,
        "peer": rcs_run.peer_text,
        "end_reason": result.end_reason,
        "started": result.started,
        "duration_s": round(result.duration_s, 3),
        "restricted_s": round(result.restricted_s, 3),
        "stopped_s": round(result.stopped_s, 3),
        "link": result.link,
        "rcs": result.rcs,
    }
