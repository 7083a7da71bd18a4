"""The link state machine, sans-IO (the aioquic / h11 shape).

The owner feeds it datagrams and time, and drains events and datagrams::

    link.receive_datagram(data, addr, now)     # never raises on bad input
    link.handle_timer(now)                     # when now >= link.get_timer()
    link.send(message, now) -> seq | None      # Telemetry (MAS) / Command (RCS) / EStop (both)
    link.next_event() -> Event | None
    link.datagrams_to_send(now) -> [(bytes, addr)]

It never reads a clock, opens a socket or logs. The RCS is the client (it knows the MAS's address),
the MAS the server (it listens and keeps one operator session at a time).

States: CONNECTING -> ESTABLISHED -> LOST (nothing valid for ``lost_after_s``) -> ESTABLISHED
again only through a new handshake. A client re-handshakes by itself; a server waits for one.

Handshake (see docs/protocol.md)::

    client                                     server
    ClientHello(nonce_c)          --hs key-->  new pending session sid (random), keys derived
                                  <--hs key--  ServerHello(nonce_c, nonce_s, sid, proof_s)
    verify proof_s, derive keys
    ClientConfirm(proof_c)        --sid c2s--> promote pending -> current (old session dropped)
                                  <--sid s2c-- Heartbeat (ack); then telemetry
    first s2c datagram in sid: ESTABLISHED

The established session stays in use until the new one's confirmation verifies, so a replayed or
forged hello can never tear it down.
"""

from __future__ import annotations

import hmac
import os
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import replace
from enum import Enum
from typing import Any, Final, cast

from protocol import auth
from protocol.codec import HEADER_LEN, decode_body, encode_datagram, parse_header
from protocol.config import LinkConfig
from protocol.errors import DecodeError, ProtocolUsageError, RejectReason
from protocol.events import Address, Connected, ConnectionLost, Event, MessageReceived
from protocol.messages import (
    CLIENT_SENDS,
    HOLD_LIMIT_S,
    MESSAGE_TYPES,
    NONCE_LEN,
    SERVER_SENDS,
    AppMessage,
    ClientConfirm,
    ClientHello,
    Command,
    Echo,
    Heartbeat,
    Message,
    MsgType,
    ServerHello,
    Telemetry,
)
from protocol.session import Pending, Session
from protocol.stats import LinkStats, RttEstimator

__all__ = ["APP_TYPES", "Link", "LinkConfig", "LinkState", "Role"]

APP_TYPES: Final = frozenset({MsgType.TELEMETRY, MsgType.COMMAND, MsgType.ESTOP})
MAX_PENDING: Final = 4  # server: concurrent half-open handshakes kept
MAX_OUTSTANDING_HELLOS: Final = 4  # client: hellos whose answer is still accepted
NONCE_MEMORY: Final = 4096  # server: client nonces remembered against hello replays
SENT_MEMORY: Final = 256  # send times kept for RTT matching
REKEY_AFTER: Final = 2**62  # counters never get near 2**64
_ECHOED: Final = frozenset({Telemetry, Command, Heartbeat})  # frozen, no __post_init__


class Role(Enum):
    CLIENT = "client"
    SERVER = "server"


class LinkState(Enum):
    CONNECTING = "connecting"
    ESTABLISHED = "established"
    LOST = "lost"
    CLOSED = "closed"


_ESTABLISHED: Final = LinkState.ESTABLISHED
_CLOSED: Final = LinkState.CLOSED
_HANDSHAKES: Final = frozenset(t for t in MsgType if t.is_handshake)


class Link:
    """One end of the authenticated MAS-RCS link. Build with :meth:`client` or :meth:`server`."""

    def __init__(
        self,
        role: Role,
        psk: bytes,
        config: LinkConfig | None = None,
        *,
        peer: Address | None = None,
        random_bytes: Callable[[int], bytes] = os.urandom,
    ) -> None:
        if role is Role.CLIENT and peer is None:
            raise ProtocolUsageError("a client link needs the server's address (peer)")
        self.role = role
        self.config = config or LinkConfig()
        self._psk = auth.check_psk(psk)
        self._hs_key = auth.handshake_key(psk)
        self._random = random_bytes
        self._peer = peer
        self._sends = CLIENT_SENDS if role is Role.CLIENT else SERVER_SENDS
        # per-datagram tests read these, not Enum class attributes (~0.1 us a lookup)
        self._client = role is Role.CLIENT
        self._accepts = SERVER_SENDS if self._client else CLIENT_SENDS
        self._state = LinkState.CONNECTING
        self._events: deque[Event] = deque()
        self._out: list[tuple[bytes, Address]] = []
        self._current: Session | None = None
        self._last_valid_rx = 0.0
        # client handshake state
        self._next: Session | None = None
        self._next_proof = b""
        self._hellos: deque[bytes] = deque(maxlen=MAX_OUTSTANDING_HELLOS)
        self._handshaking = False
        self._retry_at: float | None = None
        self._backoff = self.config.handshake_retry_s
        self._confirms_sent = 0
        # server handshake state
        self._pending: dict[int, Pending] = {}
        self._seen_nonces: set[bytes] = set()
        self._nonce_order: deque[bytes] = deque()
        # counters
        self._rejected: Counter[RejectReason] = Counter()
        self._sent = self._received = self._accepted = self._unsent = 0
        self._handshakes = self._sessions = self._links_lost = 0
        self._lost_closed = self._reordered_closed = 0
        self._rtt = RttEstimator()

    @classmethod
    def client(
        cls,
        psk: bytes,
        peer: Address,
        config: LinkConfig | None = None,
        *,
        random_bytes: Callable[[int], bytes] = os.urandom,
    ) -> Link:
        return cls(Role.CLIENT, psk, config, peer=peer, random_bytes=random_bytes)

    @classmethod
    def server(
        cls,
        psk: bytes,
        config: LinkConfig | None = None,
        *,
        random_bytes: Callable[[int], bytes] = os.urandom,
    ) -> Link:
        return cls(Role.SERVER, psk, config, random_bytes=random_bytes)

    # ------------------------------------------------------------------ public API

    @property
    def state(self) -> LinkState:
        return self._state

    @property
    def session_id(self) -> int | None:
        return self._current.id if self._current else None

    @property
    def peer(self) -> Address | None:
        return self._current.peer if self._current else self._peer

    def connect(self, now: float) -> None:
        """Client: start the first handshake."""
        if self.role is not Role.CLIENT:
            raise ProtocolUsageError("only the client (RCS) connects; the server listens")
        if self._handshaking or self._current is not None or self._state is LinkState.CLOSED:
            raise ProtocolUsageError("connect() was already called")
        self._start_handshake(now)

    def rehandshake(self, now: float) -> None:
        """Client: derive fresh session keys; the current session runs on until they verify."""
        if self.role is not Role.CLIENT or self._state is not LinkState.ESTABLISHED:
            raise ProtocolUsageError("rehandshake() needs an established client link")
        if not self._handshaking:
            self._start_handshake(now)

    def close(self) -> None:
        """Forget all keys; every later datagram is rejected as ``closed``."""
        self._state = LinkState.CLOSED
        for s in (self._current, self._next):
            if s is not None:
                self._retire(s)
        self._current = self._next = None
        self._pending.clear()
        self._handshaking = False
        self._retry_at = None

    def send(self, message: AppMessage, now: float) -> int | None:
        """Queue an application message; its sequence number, or None without a session.

        Raises ProtocolUsageError if this role never sends that type, EncodeError if a field is
        out of range. The link stamps the ``echo`` field itself.
        """
        msg_type = MESSAGE_TYPES.get(type(message))
        if msg_type not in APP_TYPES or msg_type not in self._sends:
            raise ProtocolUsageError(f"the {self.role.value} cannot send {type(message).__name__}")
        if self._state is not _ESTABLISHED or self._current is None:
            self._unsent += 1
            return None
        return self._send_in(self._current, message, now)

    def next_event(self) -> Event | None:
        return self._events.popleft() if self._events else None

    def datagrams_to_send(self, now: float) -> list[tuple[bytes, Address]]:
        out, self._out = self._out, []
        return out

    def get_timer(self) -> float | None:
        """When handle_timer() must next run (same clock as ``now``), or None."""
        at = self._retry_at  # asked on every event by a runner: no lists
        cur = self._current
        if self._state is _ESTABLISHED and cur is not None:
            lost = self._last_valid_rx + self.config.lost_after_s
            beat = cur.last_tx_at + self.config.heartbeat_interval_s
            first = lost if lost < beat else beat
            if at is None or first < at:
                at = first
        return at

    def handle_timer(self, now: float) -> None:
        cur = self._current
        if self._state is _ESTABLISHED and cur is not None:
            if now >= self._last_valid_rx + self.config.lost_after_s:
                self._lose(cur, now)
            elif now >= cur.last_tx_at + self.config.heartbeat_interval_s:
                self._send_in(cur, Heartbeat(), now)
        if self._retry_at is not None and now >= self._retry_at:
            self._retry_handshake(now)

    def receive_datagram(self, data: bytes, addr: Address, now: float) -> None:
        """Process one datagram. Never raises: bad input is dropped and counted by reason."""
        self._received += 1
        try:
            reason = self._receive(bytes(data), addr, now)
        except Exception:  # a bug here must not take the daemon down; fuzz tests keep it at 0
            reason = RejectReason.INTERNAL_ERROR
        if reason is None:
            self._accepted += 1
        else:
            self._rejected[reason] += 1

    @property
    def rtt_smoothed_s(self) -> float | None:
        """The smoothed round-trip time (``stats().rtt_smoothed_s`` without building the rest)."""
        return self._rtt.smoothed_s

    def stats(self) -> LinkStats:
        live = [s for s in (self._current, self._next) if s is not None]
        return LinkStats(
            role=self.role.value,
            state=self._state.value,
            session_id=self.session_id,
            sent=self._sent,
            received=self._received,
            accepted=self._accepted,
            rejected={r.value: n for r, n in self._rejected.items() if n},
            unsent=self._unsent,
            lost=self._lost_closed + sum(s.lost for s in live),
            reordered=self._reordered_closed + sum(s.reordered for s in live),
            handshakes=self._handshakes,
            sessions=self._sessions,
            links_lost=self._links_lost,
            rtt_last_s=self._rtt.last_s,
            rtt_smoothed_s=self._rtt.smoothed_s,
            rtt_min_s=self._rtt.min_s,
            rtt_p50_s=self._rtt.percentile(50),
            rtt_p99_s=self._rtt.percentile(99),
            rtt_samples=self._rtt.count,
        )

    # ------------------------------------------------------------------ receive path

    def _receive(self, data: bytes, addr: Address, now: float) -> RejectReason | None:
        if self._state is _CLOSED:
            return RejectReason.CLOSED
        try:
            msg_type, session_id, counter = parse_header(data)
        except DecodeError as e:
            return e.reason
        if msg_type not in self._accepts:
            return RejectReason.WRONG_DIRECTION
        body = data[HEADER_LEN : -auth.TAG_LEN]
        if msg_type in _HANDSHAKES:  # MsgType.is_handshake
            if session_id != 0 or counter != 0:
                return RejectReason.BAD_HEADER
            if not auth.verify(self._hs_key, data):
                return RejectReason.BAD_TAG
            try:
                msg = decode_body(msg_type, body)
            except DecodeError as e:
                return e.reason
            if isinstance(msg, ClientHello):
                return self._on_client_hello(msg, addr, now)
            assert isinstance(msg, ServerHello)
            return self._on_server_hello(msg, now)
        sess, pending = self._lookup(session_id, now)
        if sess is None:
            return RejectReason.UNKNOWN_SESSION
        window_reason = sess.window.check(counter)
        if window_reason is not None:
            return window_reason
        if not auth.verify(sess.rx_key, data):
            return RejectReason.BAD_TAG
        sess.window.commit(counter)  # authenticated: this counter is used up, whatever follows
        try:
            msg = decode_body(msg_type, body)
        except DecodeError as e:
            return e.reason
        promoted = False
        if pending is not None:
            if isinstance(msg, ClientConfirm) and not hmac.compare_digest(
                msg.proof, pending.client_proof
            ):
                return RejectReason.BAD_PROOF
            self._promote_server(pending, addr, now)
            promoted = True
        elif sess is self._next:
            self._promote_client(sess, now)
        self._on_session_message(sess, msg, counter, addr, now)
        if not self._client and (promoted or isinstance(msg, ClientConfirm)):
            self._send_in(sess, Heartbeat(), now)  # tells the client the session is live
        return None

    def _lookup(self, session_id: int, now: float) -> tuple[Session | None, Pending | None]:
        if session_id == 0:
            return None, None
        cur = self._current
        if cur is not None and cur.id == session_id:
            return cur, None
        if self._client:
            nxt = self._next
            return (nxt, None) if nxt is not None and nxt.id == session_id else (None, None)
        p = self._pending.get(session_id)
        if p is None or now > p.expires_at:
            return None, None
        return p.session, p

    def _on_session_message(
        self,
        sess: Session,
        msg: Message,
        counter: int,
        addr: Address,
        now: float,
    ) -> None:
        msg_type = MESSAGE_TYPES[type(msg)]
        self._last_valid_rx = now
        sess.rx_unique += 1
        if counter > sess.last_rx_seq:
            sess.last_rx_seq = counter
            sess.last_rx_at = now
            if not self._client:
                sess.peer = addr  # the operator station may change address (DHCP, roaming)
        else:
            sess.reordered += 1
        echo = getattr(msg, "echo", None)
        if isinstance(echo, Echo) and echo.seq > sess.echo_seen:
            sent_at = sess.sent_at.get(echo.seq)
            if sent_at is not None:
                sess.echo_seen = echo.seq
                self._rtt.add(max(0.0, now - sent_at - echo.hold_s))
        if msg_type in APP_TYPES:
            newest = counter > sess.newest.get(msg_type, 0)
            if newest:
                sess.newest[msg_type] = counter
            # MessageReceived(...) without its frozen __init__'s object.__setattr__ per field
            # (the class has no __post_init__; its fields are its __dict__)
            ev = object.__new__(MessageReceived)
            ev.__dict__.update(
                message=msg, seq=counter, session_id=sess.id, peer=sess.peer, newest=newest, at=now
            )
            self._events.append(ev)

    # ------------------------------------------------------------------ server handshake

    def _on_client_hello(self, msg: ClientHello, addr: Address, now: float) -> RejectReason | None:
        if msg.nonce in self._seen_nonces:
            return RejectReason.REPLAY
        self._remember_nonce(msg.nonce)
        for sid in [s for s, p in self._pending.items() if now > p.expires_at]:
            del self._pending[sid]
        sid = self._new_session_id()
        server_nonce = self._random(NONCE_LEN)
        keys = auth.session_keys(self._psk, msg.nonce, server_nonce, sid)
        sess = Session(
            sid,
            tx_key=keys.s2c,
            rx_key=keys.c2s,
            peer=addr,
            window=self.config.replay_window,
            now=now,
        )
        self._pending[sid] = Pending(
            sess, auth.client_proof(keys), now + self.config.handshake_timeout_s
        )
        while len(self._pending) > MAX_PENDING:
            del self._pending[next(iter(self._pending))]
        reply = ServerHello(msg.nonce, server_nonce, sid, auth.server_proof(keys))
        self._out.append((encode_datagram(reply, 0, 0, self._hs_key), addr))
        self._sent += 1
        self._handshakes += 1
        return None

    def _remember_nonce(self, nonce: bytes) -> None:
        self._seen_nonces.add(nonce)
        self._nonce_order.append(nonce)
        if len(self._nonce_order) > NONCE_MEMORY:
            self._seen_nonces.discard(self._nonce_order.popleft())

    def _new_session_id(self) -> int:
        while True:
            sid = int.from_bytes(self._random(4), "big")
            if (
                sid
                and sid not in self._pending
                and (self._current is None or sid != self._current.id)
            ):
                return sid

    def _promote_server(self, pending: Pending, addr: Address, now: float) -> None:
        old = self._current
        if old is not None:
            self._retire(old)
        sess = pending.session
        del self._pending[sess.id]
        sess.peer = addr
        self._establish(sess, old, now)

    # ------------------------------------------------------------------ client handshake

    def _start_handshake(self, now: float) -> None:
        self._handshaking = True
        self._backoff = self.config.handshake_retry_s
        self._send_hello(now)

    def _send_hello(self, now: float) -> None:
        assert self._peer is not None
        nonce = self._random(NONCE_LEN)
        self._hellos.append(nonce)
        self._out.append((encode_datagram(ClientHello(nonce), 0, 0, self._hs_key), self._peer))
        self._sent += 1
        self._handshakes += 1
        self._retry_at = now + self._backoff
        self._backoff = min(2 * self._backoff, self.config.handshake_retry_max_s)

    def _retry_handshake(self, now: float) -> None:
        if self._next is not None and self._confirms_sent < self.config.confirm_attempts:
            self._send_confirm(now)
        elif self._handshaking:
            if self._next is not None:  # no answer in the new session: start over
                self._retire(self._next)
                self._next = None
            self._send_hello(now)
        else:
            self._retry_at = None

    def _on_server_hello(self, msg: ServerHello, now: float) -> RejectReason | None:
        if not self._handshaking or self._next is not None:
            return RejectReason.UNEXPECTED
        if not any(hmac.compare_digest(msg.client_nonce, n) for n in self._hellos):
            return RejectReason.UNEXPECTED  # an old or replayed answer
        keys = auth.session_keys(self._psk, msg.client_nonce, msg.server_nonce, msg.session_id)
        if not hmac.compare_digest(auth.server_proof(keys), msg.proof):
            return RejectReason.BAD_PROOF
        if self._current is not None and self._current.id == msg.session_id:
            return RejectReason.UNEXPECTED
        assert self._peer is not None
        self._hellos.clear()
        self._next = Session(
            msg.session_id,
            tx_key=keys.c2s,
            rx_key=keys.s2c,
            peer=self._peer,
            window=self.config.replay_window,
            now=now,
        )
        self._next_proof = auth.client_proof(keys)
        self._confirms_sent = 0
        self._send_confirm(now)
        return None

    def _send_confirm(self, now: float) -> None:
        assert self._next is not None
        self._send_in(self._next, ClientConfirm(self._next_proof), now)
        self._confirms_sent += 1
        self._retry_at = now + self.config.handshake_retry_s

    def _promote_client(self, sess: Session, now: float) -> None:
        old = self._current
        if old is not None:
            self._retire(old)
        self._next = None
        self._handshaking = False
        self._retry_at = None
        self._establish(sess, old, now)

    # ------------------------------------------------------------------ common

    def _establish(self, sess: Session, old: Session | None, now: float) -> None:
        self._current = sess
        self._state = LinkState.ESTABLISHED
        self._last_valid_rx = now
        self._sessions += 1
        self._events.append(Connected(sess.id, sess.peer, old.id if old else None, now))

    def _lose(self, sess: Session, now: float) -> None:
        self._events.append(ConnectionLost(sess.id, sess.peer, now - self._last_valid_rx, now))
        self._retire(sess)
        self._current = None
        self._state = LinkState.LOST
        self._links_lost += 1
        if self.role is Role.CLIENT:
            if self._next is not None:
                self._retire(self._next)
                self._next = None
            self._start_handshake(now)

    def _retire(self, sess: Session) -> None:
        self._lost_closed += sess.lost
        self._reordered_closed += sess.reordered
        sess.tx_key = sess.rx_key = b""  # old keys gone: nothing of this session verifies again

    def _send_in(self, sess: Session, message: Message, now: float) -> int:
        cls = message.__class__
        if cls in _ECHOED:
            # dataclasses.replace without its per-field work: these classes have no
            # __post_init__ and their fields are their __dict__ (what replace's __init__ builds)
            stamped = object.__new__(cls)
            d = stamped.__dict__
            d.update(message.__dict__)
            d["echo"] = self._echo(sess, now)
            message = stamped
        elif isinstance(getattr(message, "echo", None), Echo):
            message = replace(cast(Any, message), echo=self._echo(sess, now))
        counter = sess.tx_counter + 1
        datagram = encode_datagram(message, sess.id, counter, sess.tx_key)
        sess.tx_counter = counter
        sess.sent_at[counter] = now
        if len(sess.sent_at) > SENT_MEMORY:
            del sess.sent_at[next(iter(sess.sent_at))]
        sess.last_tx_at = now
        self._out.append((datagram, sess.peer))
        self._sent += 1
        if counter >= REKEY_AFTER and self.role is Role.CLIENT and not self._handshaking:
            self._start_handshake(now)
        return counter

    @staticmethod
    def _echo(sess: Session, now: float) -> Echo:
        hold = now - sess.last_rx_at
        if sess.last_rx_seq == 0 or not 0.0 <= hold <= HOLD_LIMIT_S:
            return Echo()
        return Echo(sess.last_rx_seq, hold)
