"""A seeded network fault model, sans-IO: what netem would do to one direction of a link.

``FaultModel.process(datagram, now)`` returns the copies to deliver and when: none (dropped), one,
or two (duplicated), each possibly delayed, jittered, held back (reordered) or bit-flipped
(corrupted). The fault proxy (protocol.faultproxy) and the in-memory network
(protocol.virtualnet) both drive it, so a seeded test or simulation is repeatable exactly.
"""

from __future__ import annotations

import math
import random
from dataclasses import asdict, dataclass, field


@dataclass(frozen=True)
class FaultConfig:
    """One direction's impairments. Probabilities are per datagram, times in seconds."""

    drop: float = field(default=0.0, metadata={"ge": 0.0, "le": 1.0})
    delay_s: float = field(default=0.0, metadata={"ge": 0.0, "le": 60.0})
    jitter_s: float = field(default=0.0, metadata={"ge": 0.0, "le": 60.0})  # uniform +/-
    duplicate: float = field(default=0.0, metadata={"ge": 0.0, "le": 1.0})
    reorder: float = field(default=0.0, metadata={"ge": 0.0, "le": 1.0})
    reorder_s: float = field(default=0.02, metadata={"ge": 0.0, "le": 60.0})  # extra hold
    corrupt: float = field(default=0.0, metadata={"ge": 0.0, "le": 1.0})  # flips 1-3 bits

    def __post_init__(self) -> None:
        for name in ("drop", "duplicate", "reorder", "corrupt"):
            p = getattr(self, name)
            if not (isinstance(p, (int, float)) and 0.0 <= p <= 1.0):
                raise ValueError(f"{name}: a probability in [0, 1], got {p!r}")
        for name in ("delay_s", "jitter_s", "reorder_s"):
            t = getattr(self, name)
            if not (isinstance(t, (int, float)) and math.isfinite(t) and 0.0 <= t <= 60.0):
                raise ValueError(f"{name}: seconds in [0, 60], got {t!r}")


@dataclass(frozen=True)
class FaultCounts:
    seen: int = 0
    dropped: int = 0  # includes blacked_out
    blacked_out: int = 0
    duplicated: int = 0
    reordered: int = 0
    corrupted: int = 0
    delivered: int = 0  # copies handed on (duplicates count twice)

    def to_dict(self) -> dict[str, int]:
        return asdict(self)


class FaultModel:
    """Seeded impairments for one direction. Pure: the caller supplies ``now`` and delivers."""

    def __init__(self, config: FaultConfig | None = None, seed: int = 0) -> None:
        self.config = config or FaultConfig()
        self._rng = random.Random(seed)
        self._blackout_until = -math.inf
        self._c = {k: 0 for k in FaultCounts().to_dict()}

    def blackout(self, until: float) -> None:
        """Drop everything offered before ``until`` (a total outage, e.g. a ``link_drop`` fault)."""
        self._blackout_until = until

    def process(self, datagram: bytes, now: float) -> list[tuple[float, bytes]]:
        """The (deliver_at, bytes) copies of one datagram, in delivery order."""
        cfg, rng, c = self.config, self._rng, self._c
        c["seen"] += 1
        if now < self._blackout_until:
            c["dropped"] += 1
            c["blacked_out"] += 1
            return []
        if rng.random() < cfg.drop:
            c["dropped"] += 1
            return []
        copies = 1
        if rng.random() < cfg.duplicate:
            copies = 2
            c["duplicated"] += 1
        out: list[tuple[float, bytes]] = []
        for _ in range(copies):
            data = datagram
            if datagram and rng.random() < cfg.corrupt:
                data = self._flip_bits(datagram)
                c["corrupted"] += 1
            delay = cfg.delay_s
            if cfg.jitter_s:
                delay = max(0.0, delay + rng.uniform(-cfg.jitter_s, cfg.jitter_s))
            if rng.random() < cfg.reorder:
                delay += cfg.reorder_s
                c["reordered"] += 1
            out.append((now + delay, data))
        c["delivered"] += len(out)
        out.sort(key=lambda item: item[0])
        return out

    def counts(self) -> FaultCounts:
        return FaultCounts(**self._c)

    def _flip_bits(self, datagram: bytes) -> bytes:
        b = bytearray(datagram)
        for _ in range(self._rng.randint(1, 3)):
            i = self._rng.randrange(len(b) * 8)
            b[i // 8] ^= 1 << (i % 8)
        return bytes(b)


def directional_models(
    c2s: FaultConfig, s2c: FaultConfig, seed: int
) -> tuple[FaultModel, FaultModel]:
    """Independent, seeded models for the two directions (client->server, server->client)."""
    return FaultModel(c2s, 2 * seed), FaultModel(s2c, 2 * seed + 1)
