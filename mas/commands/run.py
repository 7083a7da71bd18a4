"""``mas run``: the MAS daemon, on the robot (``--config FILE``) or in loopback (``--sim SCENARIO``).

    mas run --config /etc/turnover-guard/mas.toml                 # the robot, under systemd
    mas run --sim sim/scenarios/path2.toml --listen 127.0.0.1:0 --key link.key --report r.json

On start it prints one line to stdout, ``MAS_LISTENING HOST:PORT`` (the bound port, also for
``--listen HOST:0``), once it accepts a handshake. It exits 0 on SIGTERM / SIGINT after stopping
the motors and writing the report, at the end of a simulated run (turnover, off the map), or
after ``--max-duration-s``; 2 with one line for a bad config, scenario, key or device.
See docs/mas-daemon.md.
"""

from __future__ import annotations

import argparse
import asyncio
import math
from dataclasses import replace
from pathlib import Path

from common.cli import UsageError, add_log_format
from common.logs import configure
from mas.config import load_mas_config
from mas.daemon.daemon import DaemonOptions, MasDaemon, parse_listen
from protocol.keys import load_key


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", metavar="FILE", help="MAS config (TOML); required on the robot")
    parser.add_argument(
        "--sim",
        metavar="SCENARIO",
        help="loopback mode: the scenario's simulated world behind the real drivers (on ptys)",
    )
    parser.add_argument(
        "--listen",
        metavar="HOST:PORT",
        help="UDP address to listen on ([link] listen); port 0 = any",
    )
    parser.add_argument("--key", metavar="FILE", help="link key file ([link] key_file), mode 0600")
    parser.add_argument("--report", metavar="FILE", help="write the run report (JSON) here on exit")
    parser.add_argument(
        "--record",
        metavar="FILE.mcap",
        help="record telemetry (MCAP) here ([daemon] record; default: none with --sim)",
    )
    parser.add_argument(
        "--unsafe",
        action="store_true",
        help="run WITHOUT the robot-side safety envelope (comparisons only; logs a warning "
        "every cycle)",
    )
    parser.add_argument(
        "--max-duration-s",
        type=float,
        metavar="S",
        help="stop (motors first, then the report) after this many seconds",
    )
    add_log_format(parser)


def run(args: argparse.Namespace) -> int:
    configure(args.log_format, args.log_level)
    if args.config is None and args.sim is None:
        raise UsageError(
            "give --config FILE (the robot's configuration, e.g. /etc/turnover-guard/mas.toml) "
            "or --sim SCENARIO (loopback mode)"
        )
    cfg = load_mas_config(args.config)
    link = cfg.link
    if args.listen is not None:
        parse_listen(args.listen)  # one-line error before anything opens
        link = replace(link, listen=args.listen)
    if args.key is not None:
        link = replace(link, key_file=args.key)
    cfg = replace(cfg, link=link)
    parse_listen(cfg.link.listen)
    if args.max_duration_s is not None and not (
        math.isfinite(args.max_duration_s) and args.max_duration_s > 0
    ):
        raise UsageError(f"--max-duration-s: expected a positive number, got {args.max_duration_s}")
    if args.report is not None:
        _check_writable_dir(Path(args.report), "--report")
    if args.record is not None:
        _check_writable_dir(Path(args.record), "--record")
    scenario = None
    if args.sim is not None:
        from sim.scenario import load_scenario  # loopback only: the robot never loads the sim

        scenario = load_scenario(args.sim)
    psk = load_key(cfg.link.key_file)
    opts = DaemonOptions(
        report=args.report,
        record=args.record,
        unsafe=args.unsafe,
        max_duration_s=args.max_duration_s,
    )
    daemon = MasDaemon(cfg, psk, opts, scenario=scenario)
    return asyncio.run(daemon.run())


def _check_writable_dir(path: Path, what: str) -> None:
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError(f"{what} {path}: directory {parent} does not exist; create it first")
