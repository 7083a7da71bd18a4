"""When the next datagram of a periodic stream is due, from the arrivals seen so far (sans-IO).

The MAS sends one terrain packet per cycle k, at its deadline k x T_s plus that cycle's compute
time, so on the receiver's clock the packet of cycle k arrives at k x T_s + phase, where the phase
(the two clocks' offset plus the compute and delivery time) varies by the compute time's jitter,
a millisecond or two. The earliest phase of the recent arrivals, plus the next cycle's k x T_s,
is when the next packet may arrive first: the RCS starts polling for it a little before that
(protocol.busypoll).

The history is dropped when the stream jumps (the sender restarted, its cycle counter went back,
or a phase moved by half a period or more), and a prediction needs ``min_seen`` arrivals after
that. The clocks' rate difference (tens of ppm) moves the phase by microseconds over the kept
history.
"""

from __future__ import annotations

from collections import deque


class ArrivalPredictor:
    """The earliest time the next cycle's datagram has been arriving lately."""

    def __init__(self, period_s: float, *, keep: int = 50, min_seen: int = 3) -> None:
        if not period_s > 0.0:
            raise ValueError(f"period_s must be positive, got {period_s!r}")
        if keep < 1 or min_seen < 1 or min_seen > keep:
            raise ValueError("need 1 <= min_seen <= keep")
        self.period_s = float(period_s)
        self.min_seen = min_seen
        self._phases: deque[float] = deque(maxlen=keep)
        self._last_cycle: int | None = None
        self.resets = 0

    def observe(self, cycle: int, now: float) -> None:
        """The datagram of ``cycle`` was received at ``now`` (on the receiver's clock)."""
        phase = now - cycle * self.period_s
        last = self._last_cycle
        if last is not None and (
            cycle <= last or abs(phase - self._phases[-1]) >= 0.5 * self.period_s
        ):
            self._phases.clear()
            self.resets += 1
        self._phases.append(phase)
        self._last_cycle = cycle

    def next_due(self) -> tuple[int, float] | None:
        """(next cycle, the earliest it may arrive), or None until ``min_seen`` arrivals."""
        if self._last_cycle is None or len(self._phases) < self.min_seen:
            return None
        nxt = self._last_cycle + 1
        return nxt, nxt * self.period_s + min(self._phases)

    def reset(self) -> None:
        """Forget the stream (the link was lost or a new session began)."""
        self._phases.clear()
        self._last_cycle = None


__all__ = ["ArrivalPredictor"]
