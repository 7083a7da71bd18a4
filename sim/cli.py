"""``python -m sim``: a thin dispatcher over lazily imported subcommands (common.cli)."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from common.cli import dispatch

COMMANDS: dict[str, tuple[str, str]] = {
    "run": ("sim.commands.run", "run a scenario on the real MAS and RCS cores in virtual time"),
    "batch": (
        "sim.commands.batch",
        "run scenarios x supervisor modes in virtual time: reports + CSV",
    ),
    "drive": ("sim.commands.drive", "ground-truth run of a scenario with the `none` behaviour"),
    "check": ("sim.commands.check", "validate scenario files and summarise them"),
    "render": ("sim.commands.render", "render the laser camera frame at a scenario pose"),
    "generate": ("sim.commands.generate", "write seeded random scenarios of a family"),
    "plot": ("sim.commands.plot", "draw the Fig. 21-23 plots from a saved run record"),
}


def main(argv: Sequence[str] | None = None) -> int:
    return dispatch(
        "python -m sim", "Simulator: scenarios, ground truth, rendering, plots.", COMMANDS, argv
    )


if __name__ == "__main__":
    sys.exit(main())
