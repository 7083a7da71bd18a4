"""``mas calibrate WHAT``: calibrate the sensor head from images and write ``[sensor_head]``.

Each WHAT is a module with ``add_arguments(parser)`` and ``run(args)`` registered below; a new
calibration (a later issue adds ``extrinsics``, ``level`` and ``check``) is one more line.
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
