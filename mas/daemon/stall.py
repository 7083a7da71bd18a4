"""Event-loop stall detection: a thread watches a heartbeat the loop updates every ~20 ms.

A blocked event loop runs no cycle, no motor refresh and no watchdog: the motors keep the last
command until the RoboteQ's own ``^RWD`` stops them. The monitor thread notices a heartbeat older
than ``threshold_s`` while the stall is still going on (it logs it at once, from its thread);
when the loop runs again, its heartbeat task calls :meth:`LoopStallMonitor.beat`, which returns
the stall that just ended so the daemon latches a LOOP_STALL local fault and stops. Meanwhile
the systemd WATCHDOG ping (sent from the loop) has not gone out, so systemd kills a loop that
stays hung.

The heartbeat also measures its own gap, so a stall is caught even if the thread was starved.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import structlog

log = structlog.get_logger(__name__)


@dataclass(frozen=True)
class Stall:
    started_s: float  # the last heartbeat before the stall
    duration_s: float  # from that heartbeat to the one that ended it
    seen_by_thread: bool  # the monitor thread saw it while it lasted


class LoopStallMonitor:
    def __init__(
        self,
        threshold_s: float = 0.2,
        *,
        poll_s: float | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if threshold_s <= 0:
            raise ValueError("threshold_s must be positive")
        self.threshold_s = threshold_s
        self.poll_s = poll_s if poll_s is not None else min(0.05, threshold_s / 4)
        self._clock = clock
        self._lock = threading.Lock()
        self._last = clock()
        self._seen_at: float | None = None  # set by the thread during a stall
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.stalls = 0
        self.longest_s = 0.0

    def start(self) -> None:
        with self._lock:
            self._last = self._clock()
        if self._thread is None:
            self._thread = threading.Thread(
                target=self._watch, name="mas-loop-stall-monitor", daemon=True
            )
            self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None

    def beat(self) -> Stall | None:
        """Called from the loop every heartbeat; the stall that just ended, if any."""
        now = self._clock()
        with self._lock:
            gap = now - self._last
            started = self._last
            seen = self._seen_at is not None
            self._last = now
            self._seen_at = None
        if gap <= self.threshold_s and not seen:
            return None
        self.stalls += 1
        self.longest_s = max(self.longest_s, gap)
        return Stall(started, gap, seen)

    def _watch(self) -> None:
        while not self._stop.wait(self.poll_s):
            now = self._clock()
            with self._lock:
                gap = now - self._last
                fresh = gap > self.threshold_s and self._seen_at is None
                if fresh:
                    self._seen_at = now
            if fresh:
                with contextlib.suppress(Exception):  # a broken log sink must not kill the watch
                    log.error(
                        "event loop stalled",
                        blocked_ms=round(gap * 1e3, 1),
                        threshold_ms=round(self.threshold_s * 1e3, 1),
                    )
