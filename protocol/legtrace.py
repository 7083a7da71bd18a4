"""Per-datagram timestamps of the link adapters, for the loopback latency breakdown.

Off unless the environment names a file: ``TURNOVER_GUARD_LEG_TRACE=/tmp/legs`` makes the
MAS daemon write ``/tmp/legs.mas.json`` and the RCS daemon ``/tmp/legs.rcs.json`` at exit (the
benchmark ``python -m bench.loopback_legs`` sets it and joins the two). Every time is on
``time.monotonic`` (the event loops' clock, shared by all processes of one machine), so the
legs of one terrain packet's round trip can be taken across the two processes:

    MAS  woke -> stamped (packet built) -> sent (sendto returned)
    RCS  kernel arrival -> datagram_received -> decided (decode + supervisor + encode)
         -> sent (sendto returned)
    MAS  kernel arrival -> datagram_received (the answer matched)

Kernel arrival times come from the socket's last-packet timestamp (``SIOCGSTAMPNS``, on
CLOCK_REALTIME, moved onto the monotonic clock); where the ioctl is missing they are None.
When tracing is off nothing here runs: the adapters hold ``None`` and test it once per call.
"""

from __future__ import annotations

import atexit
import fcntl
import json
import os
import socket
import struct
import time
from typing import Any

ENV = "TURNOVER_GUARD_LEG_TRACE"
_SIOCGSTAMPNS = 0x8907  # linux/sockios.h: the last received packet's timestamp, timespec
_MAX_ROWS = 200_000  # about an hour at 50 Hz: bounded whatever the run's length


class LegTrace:
    """Rows of (event, cycle, times...) kept in memory and written once, at exit."""

    def __init__(self, path: str) -> None:
        self.path = path
        self.rows: list[tuple[Any, ...]] = []
        self._stamps = True

    def add(self, event: str, cycle: int, *times: float | None) -> None:
        if len(self.rows) < _MAX_ROWS:
            self.rows.append((event, cycle, *times))

    def kernel_rx_s(self, sock: socket.socket | Any) -> float | None:
        """When the kernel received the socket's last datagram (monotonic clock), or None."""
        if not self._stamps:
            return None
        try:
            raw = fcntl.ioctl(sock.fileno(), _SIOCGSTAMPNS, bytes(16))
        except OSError:  # the first call switches stamping on and may fail; ENOTTY elsewhere
            return None
        sec, nsec = struct.unpack("qq", raw)
        # the two clocks' offset read now, back to back (NTP slews them apart slowly)
        offset = time.monotonic() - time.time()
        return float(sec + nsec * 1e-9 + offset)

    def dump(self) -> None:
        try:
            with open(self.path, "w", encoding="utf-8") as f:
                json.dump({"clock": "monotonic", "rows": self.rows}, f)
        except OSError:  # a diagnostic must never fail the daemon's exit
            pass


def from_env(role: str) -> LegTrace | None:
    """The trace for ``role`` ("mas" or "rcs") when the environment asks for one, else None."""
    prefix = os.environ.get(ENV)
    if not prefix:
        return None
    trace = LegTrace(f"{prefix}.{role}.json")
    atexit.register(trace.dump)
    return trace
