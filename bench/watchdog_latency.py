"""The MAS command watchdog over repeated command cut-offs, at the motor interface.

``python -m bench.watchdog_latency [--cutoffs N] [--out FILE]``: the real ``mas run --sim``
process on flat ground, the scripted station driving at 0.86 m/s and then stopping its command
stream N times (default 25). Prints latency p50/p99/max (last accepted command -> first
decreasing command written to the RoboteQ port) and the stop distances on the simulated
truth. The ``watchdog`` part of bench.mas_daemon.
"""

from __future__ import annotations

from typing import Any

from bench.mas_daemon import main
from bench.mas_daemon import run as _run


def run(quick: bool = False, cutoffs: int = 25) -> dict[str, Any]:
    return _run(quick, ("watchdog",), cutoffs)


if __name__ == "__main__":
    main(("watchdog",), "bench.watchdog_latency")
