"""One session's keys and per-direction state (internal to protocol.link)."""

from __future__ import annotations

from dataclasses import dataclass

from protocol import auth
from protocol.events import Address
from protocol.messages import MsgType


class Session:
    """One session's keys and per-direction state, on one side."""

    def __init__(
        self,
        session_id: int,
        *,
        tx_key: bytes,
        rx_key: bytes,
        peer: Address,
        window: int,
        now: float,
    ) -> None:
        self.id = session_id
        self.tx_key = tx_key
        self.rx_key = rx_key
        self.peer = peer
        self.tx_counter = 0
        self.window = auth.ReplayWindow(window)
        self.rx_unique = 0
        self.reordered = 0
        self.last_rx_seq = 0
        self.last_rx_at = now
        self.last_tx_at = now
        self.sent_at: dict[int, float] = {}
        self.newest: dict[MsgType, int] = {}
        self.echo_seen = 0

    @property
    def lost(self) -> int:
        return self.window.highest - self.rx_unique


@dataclass
class Pending:
    session: Session
    client_proof: bytes
    expires_at: float
