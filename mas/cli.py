"""The ``mas`` executable: a thin dispatcher over lazily imported subcommands."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from common.cli import dispatch

COMMANDS: dict[str, tuple[str, str]] = {
    "run": ("mas.commands.run", "the MAS daemon: the robot (--config) or loopback (--sim)"),
    "motors": ("mas.commands.motors", "check the track motor controller (read-only)"),
    "laser-line": ("mas.commands.laser_line", "find the laser line in one image (rows, overlay)"),
    "calibrate": ("mas.commands.calibrate", "calibrate the camera, laser and inclinometer"),
    "doctor": ("mas.commands.doctor", "check this robot's devices, files and timing (read-only)"),
}


def main(argv: Sequence[str] | None = None) -> int:
    return dispatch(
        "mas", "Mobile agent system: the robot-side daemon and its tools.", COMMANDS, argv
    )


if __name__ == "__main__":
    sys.exit(main())
