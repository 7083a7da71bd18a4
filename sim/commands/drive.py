"""``python -m sim drive SCENARIO.toml --report OUT.json [--record OUT.npz] [--plots DIR]``

Drives the scenario open-loop with the `none` behaviour (sim.drive) and writes the DESIGN.md §6
report, atomically. Exit 0 whatever happened to the vehicle, 2 for bad input, 130 when
interrupted (the report is still written).
"""

from __future__ import annotations

import argparse
import json
import sys

import structlog

from common.cli import EXIT_INTERRUPTED, EXIT_OK, UsageError, add_log_format
from common.logs import configure
from sim.drive import drive
from sim.report import write_report
from sim.scenario import load_scenario

log = structlog.get_logger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="scenario TOML file")
    parser.add_argument("--report", help="write the JSON report here (default: print it)")
    parser.add_argument("--record", help="also save the per-cycle record (.npz)")
    parser.add_argument("--plots", help="also draw the Fig. 21-23 plots into this directory")
    parser.add_argument(
        "--cycle-period-s", type=float, default=0.1, help="control cycle T_s (default 0.1)"
    )
    add_log_format(parser)


def run(args: argparse.Namespace) -> int:
    configure(args.log_format, args.log_level)
    if not 0.005 <= args.cycle_period_s <= 1.0:
        raise UsageError(f"--cycle-period-s must be within 0.005..1.0, got {args.cycle_period_s}")
    scenario = load_scenario(args.scenario)
    result = drive(scenario, cycle_period_s=args.cycle_period_s)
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
    log.info(
        "drive finished",
        scenario=scenario.name,
        end_reason=result.outcome.end_reason,
        turnover=result.report["turnover_kind"],
        min_margin=result.report["min_margin"],
    )
    if result.outcome.end_reason == "interrupted":
        print("python -m sim drive: interrupted; report written", file=sys.stderr)
        return EXIT_INTERRUPTED
    return EXIT_OK
