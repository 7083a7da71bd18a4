"""Link statistics: the RTT estimator and the frozen snapshot returned by ``Link.stats()``."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import asdict, dataclass, field
from typing import Any


class RttEstimator:
    """Round-trip samples: last, smoothed (RFC 6298 alpha 1/8), min, and recent percentiles."""

    def __init__(self, keep: int = 1024) -> None:
        self._recent: deque[float] = deque(maxlen=keep)
        self.count = 0
        self.last_s: float | None = None
        self.smoothed_s: float | None = None
        self.min_s: float | None = None

    def add(self, rtt_s: float) -> None:
        self.count += 1
        self.last_s = rtt_s
        self.smoothed_s = (
            rtt_s if self.smoothed_s is None else self.smoothed_s + (rtt_s - self.smoothed_s) / 8
        )
        self.min_s = rtt_s if self.min_s is None else min(self.min_s, rtt_s)
        self._recent.append(rtt_s)

    def percentile(self, p: float) -> float | None:
        """Nearest-rank percentile over the recent samples (p in 0..100)."""
        if not self._recent:
            return None
        ordered = sorted(self._recent)
        rank = max(1, math.ceil(p / 100 * len(ordered)))
        return ordered[rank - 1]


@dataclass(frozen=True)
class LinkStats:
    """A snapshot for reports and the console. Times in seconds; counts since the link was made."""

    role: str
    state: str
    session_id: int | None
    sent: int  # datagrams queued for sending (all types)
    received: int  # datagrams handed to receive_datagram
    accepted: int  # received datagrams that authenticated and decoded
    rejected: dict[str, int] = field(default_factory=dict)  # by RejectReason value
    unsent: int = 0  # send() calls refused because no session was established
    lost: int = 0  # estimated peer datagrams never received (gaps in counters)
    reordered: int = 0  # accepted datagrams older than the newest one already received
    handshakes: int = 0  # client: hellos sent; server: hellos answered
    sessions: int = 0  # sessions established
    links_lost: int = 0
    rtt_last_s: float | None = None
    rtt_smoothed_s: float | None = None
    rtt_min_s: float | None = None
    rtt_p50_s: float | None = None
    rtt_p99_s: float | None = None
    rtt_samples: int = 0

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["rejected_total"] = self.rejected_total
        return d

    def report(self) -> dict[str, Any]:
        """The ``link`` object of the demo report (DESIGN.md §6), plus the per-reason breakdown
        the MAS report carries as ``packets_rejected``."""

        def ms(s: float | None) -> float | None:
            return None if s is None else round(s * 1000, 3)

        return {
            "rtt_ms_p50": ms(self.rtt_p50_s),
            "rtt_ms_p99": ms(self.rtt_p99_s),
            "sent": self.sent,
            "received": self.received,
            "rejected": self.rejected_total,
            "packets_rejected": dict(sorted(self.rejected.items())),
        }
