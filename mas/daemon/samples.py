"""Bounded sample statistics for a daemon that runs for hours (pure).

Every value counts towards ``count`` and ``max``; the values themselves are kept up to
``capacity`` (8 bytes each), after which a uniform reservoir (Vitter's algorithm R, seeded)
stands in for the whole run, so percentiles stay representative and memory stays fixed.
"""

from __future__ import annotations

import math
import random
from array import array


class SampleStats:
    def __init__(self, capacity: int = 1 << 20, *, seed: int = 0) -> None:
        if capacity < 1:
            raise ValueError("capacity must be at least 1")
        self.capacity = capacity
        self._values = array("d")
        self._rng = random.Random(seed)
        self.count = 0
        self.max: float | None = None
        self.last: float | None = None

    def add(self, value: float) -> None:
        if not math.isfinite(value):
            return
        self.count += 1
        self.last = value
        self.max = value if self.max is None else max(self.max, value)
        if len(self._values) < self.capacity:
            self._values.append(value)
        else:
            j = self._rng.randrange(self.count)
            if j < self.capacity:
                self._values[j] = value

    def __len__(self) -> int:
        return self.count

    def values(self) -> list[float]:
        return list(self._values)

    def percentile(self, p: float) -> float | None:
        """Nearest-rank percentile (p in 0..100), None without samples."""
        if not self._values:
            return None
        ordered = sorted(self._values)
        rank = max(1, math.ceil(p / 100 * len(ordered)))
        return ordered[min(rank, len(ordered)) - 1]

    def summary(self, prefix: str, scale: float = 1.0, nd: int = 3) -> dict[str, float | None]:
        """``{prefix_p50, prefix_p99, prefix_max}`` scaled (e.g. 1e3 for s -> ms), rounded."""

        def r(x: float | None) -> float | None:
            return None if x is None else round(x * scale, nd)

        return {
            f"{prefix}_p50": r(self.percentile(50)),
            f"{prefix}_p99": r(self.percentile(99)),
            f"{prefix}_max": r(self.max),
        }
