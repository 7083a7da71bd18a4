"""The ``rcs`` executable: a thin dispatcher over lazily imported subcommands."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from common.cli import dispatch

COMMANDS: dict[str, tuple[str, str]] = {
    "bounds": ("rcs.commands.bounds", "what-if: turnover bounds at one attitude and speed"),
    "keygen": ("rcs.commands.keygen", "write a new pre-shared link key file (mode 0600)"),
    "doctor": ("rcs.commands.doctor", "check the joystick, key file and link to the MAS"),
    "console": ("rcs.commands.console", "the operator console: drive with joystick or keyboard"),
    "run": ("rcs.commands.run", "the operator daemon without a UI (joystick or --script)"),
    "demo": ("rcs.commands.demo", "loopback demo: a simulated MAS child and this RCS"),
    "plot": ("rcs.commands.plot", "plots of a recorded run (Fig. 22/23 panels, the path)"),
}


def main(argv: Sequence[str] | None = None) -> int:
    return dispatch(
        "rcs", "Remote control station for turnover-safe teleoperation.", COMMANDS, argv
    )


if __name__ == "__main__":
    sys.exit(main())
