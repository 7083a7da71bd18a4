"""The timing budget of eq 1, T_s > T_a + 2 T_d, checked every cycle (pure).

T_a is the MAS's own (frame capture to packet sent), 2 T_d the link's round trip as the MAS
measures it (its packet out, the command's echo back). A single late cycle is noise; the alarm
(FaultFlag.TIMING_BUDGET, logged once per episode) is raised when ``alarm_cycles`` of the last
``window_cycles`` broke the budget, and cleared when a whole window passes without a break.
"""

from __future__ import annotations

from collections import deque


class TimingBudget:
    def __init__(self, period_s: float, *, window_cycles: int = 10, alarm_cycles: int = 3) -> None:
        if alarm_cycles > window_cycles:
            raise ValueError("alarm_cycles must not exceed window_cycles")
        self.period_s = period_s
        self.alarm_cycles = alarm_cycles
        self._window: deque[bool] = deque(maxlen=window_cycles)
        self.active = False
        self.episodes = 0
        self.broken_cycles = 0
        self.last_margin_s: float | None = None  # T_s - (T_a + RTT), negative when broken

    def update(self, ta_s: float, rtt_s: float | None) -> bool:
        """Judge one cycle; returns True when this call *raised* the alarm (a new episode)."""
        used = ta_s + (rtt_s or 0.0)
        self.last_margin_s = self.period_s - used
        broken = used >= self.period_s
        self.broken_cycles += broken
        self._window.append(broken)
        if not self.active and sum(self._window) >= self.alarm_cycles:
            self.active = True
            self.episodes += 1
            return True
        if self.active and len(self._window) == self._window.maxlen and not any(self._window):
            self.active = False
        return False
