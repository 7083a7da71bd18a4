"""``python -m sim check SCENARIO.toml ...``: validate files and print one summary line each."""

from __future__ import annotations

import argparse

from common.cli import EXIT_OK
from sim.scenario import load_scenario


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenarios", nargs="+", help="scenario TOML files")


def run(args: argparse.Namespace) -> int:
    for path in args.scenarios:
        s = load_scenario(path)
        x0, x1, y0, y1 = s.terrain.extent_m
        h = s.terrain.heights_m
        print(
            f"{path}: ok  name={s.name} duration={s.duration_s:g}s "
            f"map=x {x0:.2f}..{x1:.2f} y {y0:.2f}..{y1:.2f} @ {s.terrain.resolution_m:g} m "
            f"heights {h.min():.3f}..{h.max():.3f} m  features={len(s.features)} "
            f"operator_steps={len(s.operator)} faults={len(s.faults)} "
            f"cg_height={s.vehicle.cg_height_m:g} m"
        )
    return EXIT_OK
