"""``python -m sim plot RECORD.npz --scenario SCENARIO.toml --out DIR``: Fig. 21-23 from a record."""

from __future__ import annotations

import argparse

from common.cli import EXIT_OK, UsageError
from sim.record import RunRecord
from sim.scenario import load_scenario


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("record", help="a record saved with --record (.npz)")
    parser.add_argument("--scenario", required=True, help="the scenario it ran (for the terrain)")
    parser.add_argument("--out", required=True, help="directory for signals.png and path.png")


def run(args: argparse.Namespace) -> int:
    from sim.plots import write_plots

    try:
        record = RunRecord.load(args.record)
    except (OSError, ValueError, KeyError) as e:
        raise UsageError(f"{args.record}: not a run record ({e}); save one with --record") from None
    for path in write_plots(record, load_scenario(args.scenario).terrain, args.out):
        print(path)
    return EXIT_OK
