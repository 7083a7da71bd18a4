"""``rcs plot LOG.mcap --out DIR [--mas-log MAS.mcap] [--scenario SCENARIO]``: the simulator's
plots (Fig. 22/23 panels, and the path over the terrain) from an RCS recording.

The RCS does not know the vehicle's truth: without ``--mas-log`` those curves are empty and the
path plot is left out. The terrain for the path plot comes from ``--scenario``, or from the
scenario the recording names (``rcs demo`` records its path).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from common.cli import EXIT_OK, UsageError, add_log_format
from common.logs import configure
from rcs.daemon.plotting import load_run_record, write_run_plots
from sim.heightmap import Heightmap


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("log", help="RCS recording (.mcap, from --record)")
    parser.add_argument("--out", required=True, help="directory for the PNG files")
    parser.add_argument("--mas-log", help="the MAS recording of the same run (mas/cycle)")
    parser.add_argument("--scenario", help="scenario TOML, for the terrain of the path plot")
    add_log_format(parser)


def run(args: argparse.Namespace) -> int:
    configure(args.log_format, args.log_level)
    for name, path in (("LOG", args.log), ("--mas-log", args.mas_log)):
        if path is not None and not Path(path).is_file():
            raise UsageError(f"{name} {path}: no such file; give the path of a recording")
    record, meta = load_run_record(args.log, args.mas_log)
    terrain: Heightmap | None = None
    scenario_path = args.scenario or meta.get("scenario_path")
    if isinstance(scenario_path, str) and scenario_path:
        from sim.scenario import load_scenario

        if args.scenario is None and not Path(scenario_path).is_file():
            scenario_path = None  # recorded elsewhere: no terrain, said below
        else:
            terrain = load_scenario(scenario_path).terrain
    paths, note = write_run_plots(record, terrain, args.out)
    for p in paths:
        print(f"wrote {p}")
    if note:
        print(note)
    return EXIT_OK
