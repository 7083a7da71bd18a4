"""``mas calibrate WHAT``: calibrate the sensor head, the inclinometer and their time offset,
and check the result on flat ground (docs/calibration.md gives the order of the steps).

Each WHAT is a module with ``add_arguments(parser)`` and ``run(args)`` registered below.
"""

from __future__ import annotations

import argparse
import importlib
from typing import Protocol, cast

SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "intrinsics": ("mas.calibrate.intrinsics_cmd", "camera intrinsics from checkerboard images"),
    "laser-plane": (
        "mas.calibrate.laser_plane_cmd",
        "the laser plane from line images on a flat floor or a board",
    ),
    "extrinsics": (
        "mas.calibrate.extrinsics_cmd",
        "the camera pose in {B} from a board lying on the floor at a measured place",
    ),
    "level": (
        "mas.calibrate.level_cmd",
        "the inclinometer's zero offsets and mount from readings in several poses",
    ),
    "time-offset": (
        "mas.calibrate.time_offset_cmd",
        "the camera-inclinometer time offset from a recorded drive (or by hand)",
    ),
    "check": (
        "mas.calibrate.check_cmd",
        "verify the calibration on a flat floor (predicted attitude, height residual)",
    ),
}


class _Sub(Protocol):
    def add_arguments(self, parser: argparse.ArgumentParser) -> None: ...

    def run(self, args: argparse.Namespace) -> int: ...


def add_arguments(parser: argparse.ArgumentParser) -> None:
    subs = parser.add_subparsers(
        dest="what", metavar="{" + ",".join(SUBCOMMANDS) + "}", required=True
    )
    for name, (module, summary) in SUBCOMMANDS.items():
        sub = subs.add_parser(name, help=summary, description=summary)
        cast(_Sub, importlib.import_module(module)).add_arguments(sub)


def run(args: argparse.Namespace) -> int:
    module = cast(_Sub, importlib.import_module(SUBCOMMANDS[args.what][0]))
    return module.run(args)
