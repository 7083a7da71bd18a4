"""``restricted_s`` and ``stopped_s`` of a real-time run, from the RCS's own decisions.

DESIGN.md §6 defines them per control cycle: restricted_s = T_s x the cycles in which the
supervisor's output differs from what `none` would output from the same state (beyond 1e-3 m/s
or 0.1 deg/s; the ramp and the vehicle limits do not count), stopped_s the same for stops by a
watchdog, the deadman or the e-stop. In real time the decisions come every T_s/2 and on every
terrain packet, and packets can be lost, so counting decisions would depend on the link. We
integrate over time instead: each decision holds until the next one, and the time it holds is
restricted (or stopped) when it is. Over a run this equals T_s x the cycles whose decision was
restricted, independently of the decision rate.
"""

from __future__ import annotations

from dataclasses import dataclass

from rcs.supervisor import Decision


@dataclass
class RunAccounting:
    """Integrates decision states over time from ``start_s`` (the run's start on the RCS clock)."""

    start_s: float
    restricted_s: float = 0.0
    stopped_s: float = 0.0
    decisions: int = 0
    _t: float | None = None
    _restricted: bool = False
    _stopped: bool = True  # before the first decision nothing moves

    def on_decision(self, d: Decision) -> None:
        self._advance(d.t_s)
        self._restricted = d.restricted
        self._stopped = d.stop is not None
        self.decisions += 1

    def finish(self, now: float) -> None:
        """Account the time up to ``now`` (the end of the run)."""
        self._advance(now)

    def _advance(self, t: float) -> None:
        t0 = self.start_s if self._t is None else self._t
        if t <= t0:
            if self._t is None:
                self._t = t0
            return
        dt = t - t0
        if self._restricted:
            self.restricted_s += dt
        if self._stopped:
            self.stopped_s += dt
        self._t = t

    @property
    def elapsed_s(self) -> float:
        return 0.0 if self._t is None else self._t - self.start_s
