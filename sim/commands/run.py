"""``python -m sim run SCENARIO.toml --supervisor MODE [--envelope {off,on}] --report OUT.json
[--plots DIR]`` (DESIGN.md §6): the real MAS and RCS cores and link in virtual time.

Exit 0 whatever happened to the vehicle, 2 for bad input, 130 when interrupted (the report is
still written, once, atomically).
"""

from __future__ import annotations

import argparse
import json
import sys

import structlog

from common.cli import EXIT_INTERRUPTED, EXIT_OK, UsageError, add_log_format
from common.logs import configure
from protocol.faults import FaultConfig
from rcs.supervisor import MODES
from sim.report import write_report
from sim.runner import RunOptions, run_scenario
from sim.scenario import load_scenario

log = structlog.get_logger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="scenario TOML file")
    parser.add_argument("--supervisor", choices=MODES, default="full", help="RCS supervisor mode")
    parser.add_argument(
        "--envelope",
        choices=("off", "on"),
        default="off",
        help="the robot-side safety envelope (off by default here: the modes are measured alone)",
    )
    parser.add_argument("--report", help="write the JSON report here (default: print it)")
    parser.add_argument("--record", help="also save the per-cycle record (.npz)")
    parser.add_argument("--plots", help="also draw the Fig. 21-23 plots into this directory")
    parser.add_argument(
        "--link-loss", type=float, default=0.0, help="simulated datagram loss, 0..1"
    )
    parser.add_argument("--link-delay-ms", type=float, default=0.0, help="simulated one-way delay")
    parser.add_argument("--cycle-period-s", type=float, default=0.1, help="T_s (default 0.1)")
    add_log_format(parser)


def options(args: argparse.Namespace) -> RunOptions:
    if not 0.0 <= args.link_loss < 1.0:
        raise UsageError(f"--link-loss must be within 0..1, got {args.link_loss}")
    if not 0.0 <= args.link_delay_ms <= 5000.0:
        raise UsageError(f"--link-delay-ms must be within 0..5000, got {args.link_delay_ms}")
    if not 0.005 <= args.cycle_period_s <= 1.0:
        raise UsageError(f"--cycle-period-s must be within 0.005..1.0, got {args.cycle_period_s}")
    link = None
    if args.link_loss > 0 or args.link_delay_ms > 0:
        link = FaultConfig(drop=args.link_loss, delay_s=args.link_delay_ms / 1e3)
    return RunOptions(
        supervisor=args.supervisor,
        envelope=args.envelope == "on",
        link=link,
        cycle_period_s=args.cycle_period_s,
    )


def run(args: argparse.Namespace) -> int:
    configure(args.log_format, args.log_level)
    opts = options(args)
    scenario = load_scenario(args.scenario)
    result = run_scenario(scenario, opts)
    if args.report:
        write_report(args.report, result.report)
    else:
        print(json.dumps(result.report))
    if args.record:
        result.record.save(args.record)
    if args.plots:
        from sim.plots import write_plots

        paths = write_plots(result.record, scenario.terrain, args.plots)
        log.info("plots written", files=[str(p) for p in paths])
    rep = result.report
    log.info(
        "run finished",
        scenario=scenario.name,
        supervisor=opts.supervisor,
        end_reason=rep["end_reason"],
        turnover=rep["turnover_kind"],
        min_margin=rep["min_margin"],
        restricted_s=rep["restricted_s"],
    )
    if rep["end_reason"] == "interrupted":
        print("python -m sim run: interrupted; report written", file=sys.stderr)
        return EXIT_INTERRUPTED
    return EXIT_OK
