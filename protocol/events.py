"""Events the link hands to its owner through ``Link.next_event()`` (small frozen dataclasses)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from protocol.messages import AppMessage

Address = tuple[Any, ...]  # (host, port) or asyncio's IPv6 4-tuple; opaque to the link


@dataclass(frozen=True)
class Connected:
    """A session is established (client: the server answered in it; server: it was confirmed).

    ``replaced_session_id`` is the session this one replaced (a re-handshake, or on the MAS a new
    operator station taking over), else None. The MAS treats a replacement like a link return:
    nothing moves until the operator re-enables.
    """

    session_id: int
    peer: Address
    replaced_session_id: int | None
    at: float


@dataclass(frozen=True)
class ConnectionLost:
    """Nothing valid arrived for ``lost_after_s``: the session's keys are gone."""

    session_id: int
    peer: Address
    silent_s: float
    at: float


@dataclass(frozen=True)
class MessageReceived:
    """An authenticated application message.

    ``seq`` is its datagram counter; ``newest`` is True when ``seq`` is greater than that of every
    earlier message of the same type in this session. The anti-replay window lets reordered
    datagrams through once each; an actuator must act only on ``newest`` ones (DESIGN.md §5).
    """

    message: AppMessage
    seq: int
    session_id: int
    peer: Address
    newest: bool
    at: float


Event = Connected | ConnectionLost | MessageReceived
