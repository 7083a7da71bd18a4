"""Timing of the link (``LinkConfig``); validated, and usable as a TOML config section.

``DaemonLinkConfig`` is what the MAS's and the RCS's ``[link]`` sections share (key file and
timing); each daemon's section adds its address (``listen`` on the MAS, ``peer`` on the RCS).
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class LinkConfig:
    """Timing of the link. ``lost_after_s`` = ``lost_after_cycles`` x ``cycle_period_s``."""

    cycle_period_s: float = field(default=0.1, metadata={"gt": 0.0, "le": 10.0, "help": "T_s"})
    lost_after_cycles: int = field(
        default=10, metadata={"ge": 2, "le": 1000, "help": "cycles without a valid datagram"}
    )
    heartbeat_interval_s: float = field(
        default=0.1, metadata={"gt": 0.0, "le": 10.0, "help": "send a heartbeat when idle"}
    )
    handshake_retry_s: float = field(default=0.25, metadata={"gt": 0.0, "le": 10.0})
    handshake_retry_max_s: float = field(default=2.0, metadata={"gt": 0.0, "le": 60.0})
    handshake_timeout_s: float = field(default=5.0, metadata={"gt": 0.0, "le": 600.0})
    confirm_attempts: int = field(default=4, metadata={"ge": 1, "le": 100})
    replay_window: int = field(default=64, metadata={"ge": 1, "le": 4096})

    def __post_init__(self) -> None:
        for name in ("cycle_period_s", "heartbeat_interval_s", "handshake_retry_s"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0 < v < float("inf")):
                raise ValueError(f"{name}: must be a positive finite number of seconds, got {v!r}")
        if self.lost_after_cycles < 2:
            raise ValueError("lost_after_cycles: must be >= 2; use 10 for 1 s at T_s = 0.1 s")
        if self.heartbeat_interval_s >= self.lost_after_s:
            raise ValueError(
                "heartbeat_interval_s: must be shorter than lost_after_cycles x cycle_period_s"
            )
        if self.handshake_retry_max_s < self.handshake_retry_s:
            raise ValueError("handshake_retry_max_s: must be >= handshake_retry_s")

    @property
    def lost_after_s(self) -> float:
        return self.lost_after_cycles * self.cycle_period_s

    @classmethod
    def for_cycle(cls, cycle_period_s: float, lost_after_cycles: int = 10) -> LinkConfig:
        """The usual config for a daemon's ``[link]`` section: heartbeats every T_s."""
        return cls(
            cycle_period_s=cycle_period_s,
            lost_after_cycles=lost_after_cycles,
            heartbeat_interval_s=cycle_period_s,
        )


@dataclass(frozen=True)
class DaemonLinkConfig:
    """The part of a daemon's ``[link]`` section common to the MAS and the RCS."""

    key_file: str = field(
        default="/etc/turnover-guard/link.key",
        metadata={"help": "pre-shared 32-byte key, mode 0600"},
    )
    cycle_period_s: float = field(default=0.1, metadata={"gt": 0.005, "le": 1.0, "help": "T_s"})
    lost_after_cycles: int = field(
        default=10,
        metadata={
            "ge": 2,
            "le": 1000,
            "help": "link lost after this many T_s without a valid datagram",
        },
    )
    busy_poll_s: float = field(
        default=0.003,
        metadata={
            "ge": 0.0,
            "le": 0.05,
            "help": "poll the socket this long at most per cycle where a datagram is due, "
            "instead of sleeping (lower latency for a little CPU; at most T_s/4); 0 = off",
        },
    )

    @property
    def poll_window_s(self) -> float:
        """``busy_poll_s``, at most a quarter of T_s (a short cycle keeps most of its time)."""
        return min(self.busy_poll_s, self.cycle_period_s / 4.0)

    def link_config(self) -> LinkConfig:
        """The link timing for this section: heartbeats every T_s (``LinkConfig.for_cycle``)."""
        return LinkConfig.for_cycle(self.cycle_period_s, self.lost_after_cycles)
