"""``rcs console``: the operator's live terminal UI, driving with the joystick or the keyboard.

``--input auto`` (the default) uses the configured joystick when one is present and falls back
to keyboard driving otherwise (arrows / WASD, space stops). Quit with q or Ctrl-C: the robot
gets a zero command before the console exits. Log lines go above the display, or to
``--log-file``.
"""

from __future__ import annotations

import argparse
import asyncio
from pathlib import Path
from typing import Any

import structlog

from common.cli import EXIT_FAIL, EXIT_INTERRUPTED, EXIT_OK, UsageError
from common.logs import configure
from rcs.config import RcsConfig
from rcs.console.app import CurrentStderr, run_console
from rcs.daemon.app import RcsRun, RunResult
from rcs.daemon.haptics_out import HapticsOut
from rcs.daemon.operator import JoystickInput, KeyboardInput, OperatorInput
from rcs.daemon.options import (
    add_common_arguments,
    check_unsafe,
    joystick_session,
    keyboard_for,
    link_key,
    load_config,
    open_recorder,
    peer_address,
)
from rcs.daemon.signals import StopSignals

log = structlog.get_logger(__name__)


def add_input_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--input",
        choices=("auto", "joystick", "keyboard"),
        default="auto",
        help="auto: the joystick if one is present, else the keyboard",
    )
    parser.add_argument("--log-file", help="write the log here instead of above the display")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_input_argument(parser)
    parser.add_argument("--duration-s", type=float, help="end the session after this long")
    add_common_arguments(parser)


def configure_console_logs(args: argparse.Namespace) -> Any:
    """Logs above the live display (through the current stderr) or into --log-file."""
    if args.log_file:
        try:
            stream: Any = Path(args.log_file).open("a", buffering=1)  # noqa: SIM115
        except OSError as e:
            raise UsageError(
                f"--log-file {args.log_file}: {e.strerror}; choose a writable path"
            ) from None
        configure("json" if args.log_format == "auto" else args.log_format, args.log_level, stream)
        return stream
    configure(args.log_format, args.log_level, CurrentStderr())  # type: ignore[arg-type]
    return None


def choose_input(kind: str, cfg: RcsConfig) -> tuple[OperatorInput, HapticsOut, str]:
    """The operator input for ``--input`` and a note on why (shown in the log)."""
    if kind in ("auto", "joystick"):
        try:
            session = joystick_session(cfg)
        except UsageError as e:
            if kind == "joystick":
                raise
            return KeyboardInput(keyboard_for(cfg)), HapticsOut(None), f"no joystick ({e})"
        return JoystickInput(session), HapticsOut(session), "joystick"
    return KeyboardInput(keyboard_for(cfg)), HapticsOut(None), "keyboard chosen"


def run(args: argparse.Namespace) -> int:
    stream = configure_console_logs(args)
    try:
        cfg = load_config(args)
        mode = cfg.supervisor.mode
        check_unsafe(mode, args.unsafe)
        peer = peer_address(args, cfg)
        psk = link_key(args, cfg)
        operator, haptics, why = choose_input(args.input, cfg)
        log.info("console_input", input=operator.kind, why=why)
        meta = {"command": "rcs console", "supervisor": mode, "peer": f"{peer[0]}:{peer[1]}"}
        recorder = open_recorder(args.record, meta)
        rcs_run = RcsRun(
            cfg,
            psk,
            peer,
            operator=operator,
            haptics=haptics,
            recorder=recorder,
            record_meta=dict(meta),
        )
        result, signals = asyncio.run(_drive(rcs_run, args.duration_s))
    finally:
        if stream is not None:
            stream.close()
    if signals.interrupted:
        return EXIT_INTERRUPTED
    return EXIT_OK if result.end_reason != "input_failed" else EXIT_FAIL


async def _drive(rcs_run: RcsRun, duration: float | None) -> tuple[RunResult, StopSignals]:
    stop = asyncio.Event()
    signals = StopSignals(asyncio.get_running_loop(), stop)
    try:
        result = await run_console(rcs_run, stop, duration_s=duration)
    finally:
        signals.close()
    return result, signals
