"""The sensing cycle's clock: deadlines at start + k * T_s, never drifting.

asyncio timers wake 0.2-1.5 ms late (epoll rounds to whole milliseconds), so the scheduler
sleeps until ``spin_s`` before the deadline and then yields with ``asyncio.sleep(0)`` until it
arrives (DESIGN.md §4: p99 lateness about 0.03 ms, for about 10 % of a core at T_s = 20 ms).
Other callbacks (datagrams, the motor task) run during those yields.

When the loop was held up for longer than a period, the cycles whose deadlines passed are
skipped (counted in ``skipped``), never run in a burst: the next cycle is the next deadline.
Lateness (wake-up time minus deadline) is kept for every cycle that ran (``lateness_ms``).
"""

from __future__ import annotations

import asyncio
import math
from collections.abc import Callable
from dataclasses import dataclass

from mas.daemon.samples import SampleStats


@dataclass(frozen=True)
class Tick:
    k: int  # cycle index since start (skipped indices are never returned)
    deadline_s: float  # start + k * period
    woke_s: float  # when the cycle actually began
    lateness_s: float  # woke - deadline (>= 0)


class CycleScheduler:
    def __init__(
        self,
        period_s: float,
        start_s: float,
        *,
        spin_s: float = 0.002,
        clock: Callable[[], float] | None = None,
    ) -> None:
        if not (math.isfinite(period_s) and period_s > 0):
            raise ValueError(f"period_s: expected a positive number of seconds, got {period_s!r}")
        self.period_s = period_s
        self.start_s = start_s
        self.spin_s = max(0.0, spin_s)
        self._clock = clock
        self._k = 0
        self.skipped = 0
        self.lateness_ms = SampleStats()

    def _now(self) -> float:
        return self._clock() if self._clock is not None else asyncio.get_running_loop().time()

    def deadline(self, k: int) -> float:
        return self.start_s + k * self.period_s

    async def next(self) -> Tick:
        """Wait for the next cycle deadline and return its tick."""
        now = self._now()
        k = self._k
        if now > self.deadline(k) + self.period_s:
            # held up past a whole period: jump to the newest deadline already passed
            k_now = math.floor((now - self.start_s) / self.period_s)
            self.skipped += k_now - k
            k = k_now
        deadline = self.deadline(k)
        early = deadline - self.spin_s - now
        if early > 0:
            await asyncio.sleep(early)
        while self._now() < deadline:
            await asyncio.sleep(0)
        woke = self._now()
        self._k = k + 1
        late = max(0.0, woke - deadline)
        self.lateness_ms.add(late * 1e3)
        return Tick(k, deadline, woke, late)
